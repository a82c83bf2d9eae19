// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadVoxelizer
 * @brief   Labels the voxels of an image that lie inside leads (contacts,
 *          insulation), on top of brain / outside from the input mask.
 *
 * Input: any single-component image (typically the brain mask): a non-zero
 * voxel is brain. Leads: AddLead(). The lead solid is vtkDBSLeadGeometry's,
 * after the reference's equations: with P1 the centre of the tip hemisphere
 * (Target + r a) and P2 the entry point, a voxel centre p is in the shaft
 * when U = (p - P1).(P2 - P1) / |P2 - P1|^2 lies in [0, 1] and its distance
 * to the axis, |p - P1 - U (P2 - P1)|, is at most r; in the tip when
 * |p - P1| <= r (the hemisphere beyond P1). A voxel inside a lead gets the
 * label of the contact holding its axial position s = (p - Target).a and its
 * angle about the axis (vtkDBSLead's frame), else the lead's insulation label
 * (vtkDBSLeadGeometry::GetLabelAt).
 *
 * Output port 0 (unsigned short, the input's grid: extent, spacing, origin,
 * direction): vtkDBSLeadGeometry's label layout: 0 outside, 1 brain, then per
 * lead in the order added a block of 1 + n labels: insulation, contact
 * 0 .. n-1. The label table is the field
 * array "LabelNames" (indexed by label value: "outside", "brain",
 * "<lead>/insulation", "<lead>/contact <name>"). Where leads overlap, the lead
 * added last wins.
 *
 * Output port 1 (float): the fraction of each voxel inside any lead,
 * estimated from SuperSampling^3 sub-voxel sample points on a regular grid
 * (error O(h / SuperSampling) per boundary voxel, averaging out over a lead;
 * SuperSampling 1 reproduces the centre test of port 0). Voxels whose
 * circumscribed sphere lies wholly inside or outside the solid are not
 * sub-sampled. Overlapping leads keep the larger fraction.
 *
 * Only the voxels in each lead's bounding box (the capsule around P1..P2 of
 * radius r, mapped to index space through the direction matrix) are visited;
 * GetNumberOfVisitedVoxels() reports how many. A lead entirely outside the
 * image, or one whose solid holds no voxel centre, draws a warning naming it
 * and labels nothing. An invalid lead (vtkDBSLead::Validate) is an error.
 *
 * @warning Labels are by voxel centre: a 1.27 mm lead at 1 mm voxels has a
 * jagged label volume (use port 1 for volumes). The number of labels is
 * limited to 65535.
 */

#ifndef vtkDBSLeadVoxelizer_h
#define vtkDBSLeadVoxelizer_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkDBSLeadGeometry.h"  // For the label layout
#include "vtkImageAlgorithm.h"

#include <vector> // For the per-lead counts

class vtkDBSLead;
class vtkCollection;

class VTKDBSFILTERS_EXPORT vtkDBSLeadVoxelizer : public vtkImageAlgorithm
{
public:
  static vtkDBSLeadVoxelizer* New();
  vtkTypeMacro(vtkDBSLeadVoxelizer, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Output ports.
  enum OutputPort
  {
    LabelPort = 0,
    PartialVolumePort = 1
  };

  /// Fixed labels (vtkDBSLeadGeometry's label layout).
  enum Label
  {
    Outside = vtkDBSLeadGeometry::OutsideLabel,
    Brain = vtkDBSLeadGeometry::BrainLabel,
    FirstLeadLabel = vtkDBSLeadGeometry::FirstLeadLabel
  };

  ///@{
  /// The leads to label (kept by reference; changes re-execute the filter).
  void AddLead(vtkDBSLead* lead);
  void RemoveAllLeads();
  int GetNumberOfLeads();
  vtkDBSLead* GetLead(int index);
  ///@}

  /// Label of lead `lead`'s insulation and of its contact k (-1 for k means
  /// insulation); -1 when out of range (vtkDBSLeadGeometry::GetLabel).
  int GetLabel(int lead, int contact);

  ///@{
  /// Sub-samples per axis for the partial-volume output (1 .. 8).
  vtkSetClampMacro(SuperSampling, int, 1, 8);
  vtkGetMacro(SuperSampling, int);
  ///@}

  ///@{
  /// Results of the last execution: voxels visited (sum over the leads'
  /// bounding boxes) and voxels labelled per lead.
  vtkIdType GetNumberOfVisitedVoxels() const { return this->VisitedVoxels; }
  vtkIdType GetNumberOfLabelledVoxels(int lead) const;
  ///@}

  /// Outputs, by port.
  vtkImageData* GetLabelOutput() { return this->GetOutput(LabelPort); }
  vtkImageData* GetPartialVolumeOutput() { return this->GetOutput(PartialVolumePort); }

  /// Includes the leads' modification times.
  vtkMTimeType GetMTime() override;

protected:
  vtkDBSLeadVoxelizer();
  ~vtkDBSLeadVoxelizer() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSLeadVoxelizer(const vtkDBSLeadVoxelizer&) = delete;
  void operator=(const vtkDBSLeadVoxelizer&) = delete;

  vtkCollection* Leads;
  int SuperSampling = 4;
  vtkIdType VisitedVoxels = 0;
  std::vector<vtkIdType> LabelledVoxels;
};

#endif
