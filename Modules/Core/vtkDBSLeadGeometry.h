// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadGeometry
 * @brief   The solid of one lead in world mm: inside test, the piece and the
 *          label at a point, the radius along the axis, the pieces and the
 *          label layout, as the voxelizer, the mesher and the field use them.
 *
 * Build(lead, labelBase) takes a snapshot of a valid vtkDBSLead (its frame,
 * its length and its vtkDBSElectrodeModel); change the lead, build again.
 *
 * The solid (after the design thesis's shaft test): with r the model's
 * radius, a the unit axis, P1 = Target + r a the centre of the tip
 * hemisphere and L = |Entry - Target|, a point p is inside when, with
 * d = p - P1 and t = d.a,
 *  - 0 <= t <= L - r and |d - t a| <= r (the shaft, a cylinder up to the
 *    entry), or
 *  - t < 0 and |d| <= r (the hemispherical tip).
 * Its radius at axial position s = (p - Target).a is sqrt(r^2 - (r - s)^2)
 * on the tip (0 <= s < r), r on the shaft (r <= s <= L) and 0 elsewhere.
 *
 * Axial position s and angle about the axis are those of vtkDBSLead's frame
 * (reference direction e1, second direction e2, angle counter-clockwise seen
 * from the entry, in [0, 360) degrees).
 *
 * Label layout (the label images and meshes of DBSPlan): 0 outside, 1 brain,
 * then per lead a block of 1 + n labels from the lead's base: the insulation
 * is base, contact k is base + 1 + k. The first lead's base is
 * FirstLeadLabel, the next lead's base is this lead's GetLastLabel() + 1.
 * GetLabelAt(p) is the label of the contact whose axial interval and arc
 * (closed) hold the point's (s, angle), else the insulation's.
 *
 * Pieces: the connected parts of the solid with one label. The catalogue's
 * contact boundaries (and 0 and L) cut the axis into intervals: the tip
 * below the first contact, contacts, gaps, the shaft above the last contact.
 * Where a ring is segmented, its interval is cut further at the segments'
 * edge angles into the segments and the insulation between them. Each piece
 * has its interval [s0, s1], its arc [a0, a1] (a0 in [0, 360),
 * a0 < a1 <= a0 + 360; [0, 360] for a whole ring), its kind (the insulated
 * tip, insulation, a contact), its contact index (-1 for insulation) and its
 * label. GetPieceCentre() is a point well inside a piece: mid-interval, half
 * the radius there, mid-arc.
 *
 * @warning A snapshot: Build() again after changing the lead or its model.
 */

#ifndef vtkDBSLeadGeometry_h
#define vtkDBSLeadGeometry_h

#include "vtkDBSCoreModule.h" // For export macro
#include "vtkObject.h"
#include "vtkSmartPointer.h" // For the model

#include <string> // For std::string
#include <vector> // For the pieces

class vtkCollection;
class vtkDBSElectrodeModel;
class vtkDBSLead;

class VTKDBSCORE_EXPORT vtkDBSLeadGeometry : public vtkObject
{
public:
  static vtkDBSLeadGeometry* New();
  vtkTypeMacro(vtkDBSLeadGeometry, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Fixed labels of the label layout.
  enum Label
  {
    OutsideLabel = 0,
    BrainLabel = 1,
    FirstLeadLabel = 2
  };

  /// Kinds of piece.
  enum PieceKind
  {
    TipPiece = 0,        ///< insulation from the tip end (s = 0) to the first contact
    InsulationPiece = 1, ///< insulation elsewhere: gaps, between segments, the shaft
    ContactPiece = 2     ///< a contact (an active tip too)
  };

  /// Takes a snapshot of `lead` (frame, length, model) with its insulation
  /// labelled `labelBase`. An invalid lead (vtkDBSLead::Validate) or a
  /// negative base is an error: false, and the geometry is empty.
  bool Build(vtkDBSLead* lead, int labelBase);

  /// Whether the last Build() succeeded.
  bool IsBuilt() const { return this->Built; }

  ///@{
  /// The lead's name and its electrode model (at the last Build()).
  const char* GetLeadName() const { return this->LeadName.c_str(); }
  vtkDBSElectrodeModel* GetModel() const;
  int GetNumberOfContacts() const { return this->NumberOfContacts; }
  ///@}

  ///@{
  /// The label layout: the insulation's label (the base), contact k's label
  /// base + 1 + k (contact -1: the insulation; -1 when k is out of range),
  /// the last label of this lead (base + n), and the name of a label as the
  /// label tables write it ("<lead>/insulation", "<lead>/contact <name>").
  int GetLabelBase() const { return this->LabelBase; }
  int GetLabel(int contact) const;
  int GetLastLabel() const { return this->LabelBase + this->NumberOfContacts; }
  std::string GetLabelName(int contact);
  ///@}

  /// The label of contact `contact` (-1: insulation) of lead `lead` of
  /// `leads` (vtkDBSLead items) when the leads follow one another from
  /// FirstLeadLabel; -1 when an index is out of range.
  static int GetLabel(vtkCollection* leads, int lead, int contact);

  ///@{
  /// The frame (world mm, unit vectors): target (s = 0), axis, reference and
  /// second direction, and the tip hemisphere's centre P1 = Target + r a.
  void GetTarget(double target[3]) const;
  void GetAxis(double axis[3]) const;
  void GetReferenceDirection(double e1[3]) const;
  void GetSecondDirection(double e2[3]) const;
  void GetTipCentre(double p1[3]) const;
  ///@}

  ///@{
  /// Radius r, length L = |Entry - Target| and shaft length L - r (mm); the
  /// solid's volume pi r^2 (L - r) + 2/3 pi r^3 (mm^3).
  double GetRadius() const { return this->Radius; }
  double GetLength() const { return this->Length; }
  double GetShaftLength() const { return this->ShaftLength; }
  double GetVolume() const;
  ///@}

  /// The solid's radius at axial position s (mm; 0 outside [0, L]).
  double GetRadiusAt(double s) const;

  /// World box (xmin, xmax, ymin, ymax, zmin, zmax) holding the solid grown
  /// by `margin` mm: the capsule of radius r + margin around P1 .. P1 + (L - r) a.
  void GetBounds(double margin, double bounds[6]) const;

  ///@{
  /// World point <-> (s, distance from the axis, angle in degrees [0, 360)),
  /// and the point on the solid's surface at (s, angle).
  void WorldToLead(const double point[3], double lead[3]) const;
  void LeadToWorld(const double lead[3], double point[3]) const;
  void GetSurfacePoint(double s, double angleDegrees, double point[3]) const;
  ///@}

  /// Whether a world point is inside the solid (closed).
  bool IsInside(const double point[3]) const;

  /// A ball of radius `radius` around `centre`: -1 when it is certainly
  /// outside the solid, +1 certainly inside, 0 when it may cross the surface.
  int ClassifyBall(const double centre[3], double radius) const;

  /// The label at a world point inside the solid; -1 outside it.
  int GetLabelAt(const double point[3]) const;

  ///@{
  /// The pieces (see the class description); index 0 .. n-1.
  int GetNumberOfPieces() const { return static_cast<int>(this->Pieces.size()); }
  double GetPieceStart(int piece) const;
  double GetPieceEnd(int piece) const;
  double GetPieceAngleStart(int piece) const;
  double GetPieceAngleEnd(int piece) const;
  int GetPieceKind(int piece) const;
  int GetPieceContact(int piece) const;
  int GetPieceLabel(int piece) const;
  void GetPieceCentre(int piece, double point[3]) const;
  ///@}

  /// Whether piece `piece`, widened by `axialMargin` mm along the axis and
  /// (unless it is a whole ring) by `angleMargin` degrees at both sides,
  /// holds axial position s and angle (degrees).
  bool PieceContains(
    int piece, double s, double angleDegrees, double axialMargin, double angleMargin) const;

  /// The piece holding a world point (of the point's label where the point
  /// lies on a boundary); -1 outside the solid.
  int FindPiece(const double point[3]) const;

protected:
  vtkDBSLeadGeometry();
  ~vtkDBSLeadGeometry() override;

private:
  vtkDBSLeadGeometry(const vtkDBSLeadGeometry&) = delete;
  void operator=(const vtkDBSLeadGeometry&) = delete;

  struct Piece
  {
    double S0 = 0.0, S1 = 0.0; // axial interval (mm from the tip)
    double A0 = 0.0, A1 = 360.0; // arc (degrees), A0 < A1 <= A0 + 360
    int Kind = InsulationPiece;
    int Contact = -1;
    int Label = 0;
  };
  void Clear();
  void BuildPieces();
  int ContactAt(double s, double angleDegrees) const;
  bool CheckPiece(int piece, const char* what) const;

  bool Built = false;
  std::string LeadName;
  vtkSmartPointer<vtkDBSElectrodeModel> Model;
  int NumberOfContacts = 0;
  int LabelBase = FirstLeadLabel;
  double Target[3] = { 0.0, 0.0, 0.0 };
  double Axis[3] = { 0.0, 0.0, 1.0 };
  double E1[3] = { 1.0, 0.0, 0.0 };
  double E2[3] = { 0.0, 1.0, 0.0 };
  double P1[3] = { 0.0, 0.0, 0.0 };
  double Radius = 0.0;
  double Length = 0.0;
  double ShaftLength = 0.0;
  std::vector<Piece> Pieces;
};

#endif
