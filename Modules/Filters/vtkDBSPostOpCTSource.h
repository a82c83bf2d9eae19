// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSPostOpCTSource
 * @brief   Post-operative CT phantom: implanted metal leads added to a CT in
 *          Hounsfield units, with blooming, streaks and noise, and the ground
 *          truth of every lead.
 *
 * Input port 0 is the pre-operative CT (signed short or any scalar type, HU,
 * any grid; normally port 1 of vtkDBSHeadPhantomSource, whose CT is reused
 * as it is). Output port 0 is the same grid (signed short, HU) with the
 * leads burnt in. Geometry is in the input image's world millimetres
 * (origin, spacing and direction matrix).
 *
 * Each lead (AddLead) is a catalogue model (vtkDBSElectrodeModel) along a
 * smooth bent path: with T the tip (distal end), E the entry and B the bow
 * (its part normal to E - T), the centre line is
 *   c(u) = T + u (E - T) + 4 u (1 - u) B,   0 <= u <= 1,
 * continued straight along its tangent at E for ExtracranialLength mm. The
 * bow's size is the centre line's largest distance from the straight line.
 * Arc length s from the tip places the catalogue's contacts along the curve;
 * the angle about the curve uses vtkDBSLead's frame (anterior projected on
 * the plane normal to the local tangent, turned by the rotation).
 *
 * The metal density (HU above tissue) is ContactHU inside the contacts,
 * ShaftHU in the shaft from the first contact upwards (the wires), TipHU in
 * the insulated tip below the first contact, and MarkerHU in the orientation
 * marker of a directional model (SegmentsPerRing > 1): an arc of MarkerArc
 * degrees centred on angle 0 (the direction that the lead's rotation turns
 * the reference direction to) from MarkerGap mm above the last contact, for
 * MarkerLength mm. The marker is not in the catalogue; vtkDBSLeadReconstruction
 * uses the same defaults.
 *
 * Imaging model: the solid is sampled every 0.1 mm along s (36 points per
 * cross-section), and each sample spreads as a Gaussian point-spread
 * function with in-plane FWHM InPlaneFWHM and FWHM SliceFWHM along the third
 * image axis (0: the slice spacing), plus the voxel's box averaging
 * (variance h^2 / 12 per axis) — the partial-volume blooming of very dense
 * metal. Streaks: in every slice (third image axis) a lead crosses, thin
 * alternating bright and dark lines of amplitude StreakHU radiate from the
 * crossing at pseudo-random angles, decaying as 10 mm / (10 mm + rho).
 * Added Gaussian noise NoiseHU. Values are clamped to [-1024, MaximumHU].
 * All random numbers are counter-based (dbsCounterRandom.h): bit-identical
 * whatever the number of threads.
 *
 * Ground truth (valid after AddLead, independent of the image): tip, centre
 * line points, tangents, contact centres (on the centre line at mid-contact),
 * and the marker direction (unit, normal to the tangent at the marker).
 *
 * Setters refuse a value outside their range with an error and keep the
 * old value.
 *
 * @warning The artefact model is a phantom, not a CT simulator: no beam
 * hardening cupping, no photon starvation between two leads, streaks only in
 * planes of the third image axis.
 */

#ifndef vtkDBSPostOpCTSource_h
#define vtkDBSPostOpCTSource_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

#include <memory> // For the leads
#include <vector> // For the leads

class vtkPoints;

class VTKDBSFILTERS_EXPORT vtkDBSPostOpCTSource : public vtkImageAlgorithm
{
public:
  static vtkDBSPostOpCTSource* New();
  vtkTypeMacro(vtkDBSPostOpCTSource, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Adds a lead of catalogue model `model` from tip `tip` to `entry` (world
  /// mm) bowed by `bow` (mm, the part normal to the lead is used), rotated
  /// by `rotationDeg` about its axis ([-360, 360]). Returns its index, or -1
  /// with an error for an unknown model, a non-finite value, a lead shorter
  /// than 20 mm or a bow larger than a quarter of its length.
  int AddLead(const char* model, const double tip[3], const double entry[3], const double bow[3],
    double rotationDeg);

  /// Removes every lead.
  void RemoveAllLeads();

  /// Number of leads.
  int GetNumberOfLeads() const { return static_cast<int>(this->Leads.size()); }

  ///@{
  /// Ground truth of lead `lead` (an index out of range reports an error and
  /// gives NaN / nothing): model name, tip, the total arc length (to the end
  /// of the extracranial part), the centre-line point and unit tangent at arc
  /// length s (clamped to the lead), the centre line from the tip outwards
  /// every `step` mm, contact k's centre on the centre line, the unit marker
  /// direction (zero for a model without segments) and the rotation (deg).
  const char* GetLeadModel(int lead) const;
  void GetTip(int lead, double tip[3]) const;
  double GetLeadLength(int lead) const;
  void GetCentreLinePoint(int lead, double s, double point[3], double tangent[3]) const;
  void GetCentreLine(int lead, double step, vtkPoints* points) const;
  void GetContactCentre(int lead, int contact, double centre[3]) const;
  void GetMarkerDirection(int lead, double direction[3]) const;
  double GetLeadRotation(int lead) const;
  ///@}

  ///@{
  /// Metal density above tissue in HU: contacts, shaft (wires), insulated
  /// tip and the orientation marker, each [0, 100000]. Defaults 20000, 6000,
  /// 300, 20000.
  void SetContactHU(double value);
  vtkGetMacro(ContactHU, double);
  void SetShaftHU(double value);
  vtkGetMacro(ShaftHU, double);
  void SetTipHU(double value);
  vtkGetMacro(TipHU, double);
  void SetMarkerHU(double value);
  vtkGetMacro(MarkerHU, double);
  ///@}

  ///@{
  /// Orientation marker of directional leads: gap above the last contact,
  /// length (mm, [0.1, 10]) and arc (degrees, [10, 350]). Defaults 1.5, 1.5, 180.
  void SetMarkerGap(double value);
  vtkGetMacro(MarkerGap, double);
  void SetMarkerLength(double value);
  vtkGetMacro(MarkerLength, double);
  void SetMarkerArc(double value);
  vtkGetMacro(MarkerArc, double);
  ///@}

  ///@{
  /// Point-spread function FWHM (mm) in the image plane ([0.05, 5], default
  /// 0.7) and along the third axis ([0, 10]; 0, the default: the spacing).
  void SetInPlaneFWHM(double value);
  vtkGetMacro(InPlaneFWHM, double);
  void SetSliceFWHM(double value);
  vtkGetMacro(SliceFWHM, double);
  ///@}

  ///@{
  /// Streak amplitude (HU, [0, 2000], default 150), added noise (HU
  /// standard deviation, [0, 500], default 15), the largest stored value
  /// (HU, [1000, 32767], default 24000: an extended-range scanner; 3071 for
  /// a 12-bit one), the straight part beyond the entry (mm, [0, 100],
  /// default 20; it applies to the leads added after it is set) and the
  /// seed.
  void SetStreakHU(double value);
  vtkGetMacro(StreakHU, double);
  void SetNoiseHU(double value);
  vtkGetMacro(NoiseHU, double);
  void SetMaximumHU(double value);
  vtkGetMacro(MaximumHU, double);
  void SetExtracranialLength(double value);
  vtkGetMacro(ExtracranialLength, double);
  vtkSetMacro(Seed, unsigned int);
  vtkGetMacro(Seed, unsigned int);
  ///@}

protected:
  vtkDBSPostOpCTSource();
  ~vtkDBSPostOpCTSource() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  double ContactHU = 20000.0;
  double ShaftHU = 6000.0;
  double TipHU = 300.0;
  double MarkerHU = 20000.0;
  double MarkerGap = 1.5;
  double MarkerLength = 1.5;
  double MarkerArc = 180.0;
  double InPlaneFWHM = 0.7;
  double SliceFWHM = 0.0;
  double StreakHU = 150.0;
  double NoiseHU = 15.0;
  double MaximumHU = 24000.0;
  double ExtracranialLength = 20.0;
  unsigned int Seed = 1;

public:
  /// One lead's path and model (private; public for the implementation's helpers).
  struct LeadPath;

private:
  vtkDBSPostOpCTSource(const vtkDBSPostOpCTSource&) = delete;
  void operator=(const vtkDBSPostOpCTSource&) = delete;

  const LeadPath* CheckLead(int lead) const;
  std::vector<std::shared_ptr<LeadPath>> Leads;
};

#endif
