// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadReconstruction
 * @brief   Finds the implanted leads in a post-operative CT: trajectory,
 *          tip, electrode model, contacts and (directional leads) rotation.
 *
 * Input port 0: a 3-D CT in Hounsfield units (any scalar type, one
 * component, world mm through origin, spacing and direction matrix).
 * Output port 0: vtkPolyData, one polyline per lead found, the fitted centre
 * line from the tip outwards every 1 mm (point array "ArcLength", mm from
 * the tip; cell array "Lead", the lead index). Per-lead results are read
 * with the getters after Update().
 *
 * Steps (RequestData; Documentation/Reconstruction.md gives the details):
 *  1. Units: the image must be a CT in HU — more than 5 % of its voxels
 *     below -200 HU (the test vtkDBSSkullStrip uses to refuse a CT, shared
 *     in dbsTissueStatistics.h); otherwise an error, nothing found.
 *  2. Metal threshold, adaptive to the scanner: with B the 99th percentile
 *     of the voxels above 300 HU (bone) and M the image maximum,
 *     T = B + MetalFraction (M - B). When M - B < MinimumMetalContrast
 *     there is no metal: no lead, GetStatusMessage() says so. A positive
 *     MetalThreshold replaces T.
 *  3. Components: groups of the voxels >= T, each voxel within
 *     MergeDistance mm of another of its group (26-connectivity bridged
 *     across the gaps of a thin shaft between voxel centres). A component
 *     is a lead when it is at least MinimumLength mm long along its
 *     principal axis and its equivalent radius sqrt(volume / (pi length))
 *     is at most MaximumRadius mm (skull spots, frame posts and bolts fail).
 *     The deep end is the end nearer the head's centroid (voxels > -200 HU).
 *     A component cut by the image border at its deep end is rejected (no
 *     tip); cut at the other end it is kept and flagged.
 *  4. Trajectory (after PaCER, Husch et al., NeuroImage: Clinical 17:80-89,
 *     2018, section 2.2): start from slab centroids along the principal
 *     axis; then Iterations times: stations every SampleStep mm of arc
 *     length, the intensity-weighted centroid (weights I - T, I >= T) of
 *     the cross-section of radius CrossSectionRadius normal to the current
 *     tangent, and a least-squares polynomial of degree PolynomialDegree in
 *     arc length through the centroids. Only the intracranial part (up to
 *     5 mm past the skull, where the CT 5 mm around the curve stops being
 *     bone) is fitted: leads bend sharply outside the burr hole.
 *  5. Tip: the intensity profile along the curve (continued straight past
 *     the deep end) falls to half-way between the distal contact's peak and
 *     the tissue beyond: the artefact's end, sub-voxel by interpolation.
 *  6. Model and contacts: the profile is fitted by each catalogue model's
 *     pattern (contacts, shaft and insulated tip as three regressors plus a
 *     constant, blurred by a Gaussian along the lead of width searched in
 *     [0.3, 1.2] mm) over tip positions within 1.5 mm of the artefact's end
 *     less the model's insulated tip; the model (when ModelName is empty)
 *     and the tip position are those of the least relative residual. The
 *     contacts lie at their catalogue arc lengths along the curve.
 *  7. Orientation of a directional model: the first angular harmonic of the
 *     cross-section at the marker (MarkerGap mm above the last contact,
 *     MarkerLength long, as vtkDBSPostOpCTSource draws it), less the mean of
 *     shaft stations above it, gives the marker's direction and the lead's
 *     rotation (vtkDBSLead's convention). It is reported as resolved only
 *     when the in-plane spacing is at most MaximumOrientationSpacing and the
 *     harmonic is 3 times the spread of the shaft stations'.
 *
 * Progress is reported per lead; AbortExecute stops after the lead in
 * progress (RequestData then fails with an error saying "aborted").
 * Setters refuse a value outside their range with an error.
 *
 * @warning Leads touching each other in the image merge into one component
 * and are then rejected (too thick) — bilateral leads are far apart, but
 * two leads through one burr hole are not separated. The orientation marker
 * is a generic half ring (the catalogue holds no marker geometry).
 */

#ifndef vtkDBSLeadReconstruction_h
#define vtkDBSLeadReconstruction_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkPolyDataAlgorithm.h"

#include "vtkSmartPointer.h" // For the candidate models

#include <string> // For the model name
#include <vector> // For the results

class vtkDataArray;
class vtkDBSElectrodeModel;
class vtkImageData;
class vtkPolyData;

class VTKDBSFILTERS_EXPORT vtkDBSLeadReconstruction : public vtkPolyDataAlgorithm
{
public:
  static vtkDBSLeadReconstruction* New();
  vtkTypeMacro(vtkDBSLeadReconstruction, vtkPolyDataAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The electrode model of every lead; "" (the default) chooses per lead
  /// the catalogue model whose contact pattern fits best.
  void SetModelName(const char* name);
  const char* GetModelName() const { return this->ModelName.c_str(); }
  ///@}

  ///@{
  /// A fixed metal threshold in HU ([0, 100000]; 0, the default: automatic).
  void SetMetalThreshold(double value);
  vtkGetMacro(MetalThreshold, double);
  /// The automatic threshold's place between bone and the maximum, [0.01, 0.9]. Default 0.1.
  void SetMetalFraction(double value);
  vtkGetMacro(MetalFraction, double);
  /// Least maximum - bone difference (HU) that counts as metal, [100, 100000]. Default 1000.
  void SetMinimumMetalContrast(double value);
  vtkGetMacro(MinimumMetalContrast, double);
  ///@}

  ///@{
  /// Component tests: least length (mm, [2, 500], default 10) and largest
  /// equivalent radius (mm, [0.5, 20], default 3).
  void SetMinimumLength(double value);
  vtkGetMacro(MinimumLength, double);
  void SetMaximumRadius(double value);
  vtkGetMacro(MaximumRadius, double);
  /// Metal voxels this close (mm, [0, 10], default 2.5) join one component
  /// (a thin shaft passing between voxel centres breaks 26-connectivity).
  void SetMergeDistance(double value);
  vtkGetMacro(MergeDistance, double);
  ///@}

  ///@{
  /// Trajectory fit: polynomial degree ([1, 6], default 3), iterations
  /// ([1, 10], default 3), station step (mm, [0.1, 5], default 0.5) and
  /// cross-section radius (mm, [0.5, 10], default 2.5).
  void SetPolynomialDegree(int value);
  vtkGetMacro(PolynomialDegree, int);
  void SetIterations(int value);
  vtkGetMacro(Iterations, int);
  void SetSampleStep(double value);
  vtkGetMacro(SampleStep, double);
  void SetCrossSectionRadius(double value);
  vtkGetMacro(CrossSectionRadius, double);
  ///@}

  ///@{
  /// Orientation marker (as vtkDBSPostOpCTSource: gap above the last
  /// contact and length, mm, [0, 10] and [0.1, 10], defaults 1.5 and 1.5;
  /// arc, degrees, [10, 350], default 180),
  /// and the largest in-plane spacing (mm, [0.1, 5], default 0.8) at which
  /// an orientation is reported as resolved.
  void SetMarkerGap(double value);
  vtkGetMacro(MarkerGap, double);
  void SetMarkerLength(double value);
  vtkGetMacro(MarkerLength, double);
  void SetMarkerArc(double value);
  vtkGetMacro(MarkerArc, double);
  void SetMaximumOrientationSpacing(double value);
  vtkGetMacro(MaximumOrientationSpacing, double);
  ///@}

  ///@{
  /// After Update(): the threshold used (HU), the bone level B (HU), and a
  /// line saying what was found ("2 leads", "no metal: ...").
  vtkGetMacro(MetalThresholdUsed, double);
  vtkGetMacro(BoneLevel, double);
  const char* GetStatusMessage() const { return this->StatusMessage.c_str(); }
  ///@}

  /// Number of leads found.
  int GetNumberOfLeads() const { return static_cast<int>(this->Leads.size()); }

  ///@{
  /// Lead `lead` (0 .. n-1; out of range reports an error and gives NaN,
  /// "" or false): the tip (distal end), the unit axis over the contacts
  /// (tip outwards), the point where the fitted part ends (past the skull,
  /// or the image border), the arc length of the fitted part, the artefact's
  /// end along the curve (mm from the tip), the model and its relative
  /// residual (0 perfect .. 1 no fit), contact k's centre on the curve, the
  /// rotation (deg) and whether it was resolved, whether the lead leaves the
  /// image, and a note (what was assumed or not resolved).
  void GetTip(int lead, double tip[3]) const;
  void GetAxis(int lead, double axis[3]) const;
  void GetEnd(int lead, double end[3]) const;
  double GetTrajectoryLength(int lead) const;
  double GetArtefactEnd(int lead) const;
  const char* GetLeadModel(int lead) const;
  double GetModelResidual(int lead) const;
  int GetNumberOfContacts(int lead) const;
  void GetContactCentre(int lead, int contact, double centre[3]) const;
  double GetRotation(int lead) const;
  bool GetOrientationResolved(int lead) const;
  bool GetLeavesImage(int lead) const;
  const char* GetLeadNote(int lead) const;
  ///@}

  ///@{
  /// Metal components that were not leads, with the reason.
  int GetNumberOfRejected() const { return static_cast<int>(this->Rejected.size()); }
  const char* GetRejectedNote(int k) const;
  ///@}

protected:
  vtkDBSLeadReconstruction();
  ~vtkDBSLeadReconstruction() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  std::string ModelName;
  double MetalThreshold = 0.0;
  double MetalFraction = 0.1;
  double MinimumMetalContrast = 1000.0;
  double MinimumLength = 10.0;
  double MaximumRadius = 3.0;
  double MergeDistance = 2.5;
  int PolynomialDegree = 3;
  int Iterations = 3;
  double SampleStep = 0.5;
  double CrossSectionRadius = 2.5;
  double MarkerGap = 1.5;
  double MarkerLength = 1.5;
  double MarkerArc = 180.0;
  double MaximumOrientationSpacing = 0.8;

  double MetalThresholdUsed = 0.0;
  double BoneLevel = 0.0;
  double ImageMaximum = 0.0;
  double SaturatedFraction = 0.0;
  std::string StatusMessage;

public:
  /// One lead found (public for the implementation's helpers).
  struct Result
  {
    double Tip[3], Axis[3], End[3];
    double Length = 0.0, ArtefactEnd = 0.0, Residual = 1.0, Rotation = 0.0;
    bool Resolved = false, LeavesImage = false;
    std::string Model, Note;
    std::vector<double> Contacts; // 3 per contact
    std::vector<double> Trajectory; // 3 per point, every 1 mm from the tip
  };

private:
  vtkDBSLeadReconstruction(const vtkDBSLeadReconstruction&) = delete;
  void operator=(const vtkDBSLeadReconstruction&) = delete;

  const Result* CheckLead(int lead) const;
  // The steps of RequestData (the lead itself: ReconstructLead in the .cxx).
  int LoadAndCheckUnits(vtkImageData* input, vtkDataArray* scalars, std::vector<float>& values);
  int ChooseThreshold(const std::vector<float>& values);
  std::vector<vtkSmartPointer<vtkDBSElectrodeModel>> CandidateModels() const;
  void BuildOutput(vtkPolyData* output) const;

  std::vector<Result> Leads;
  std::vector<std::string> Rejected;
};

#endif
