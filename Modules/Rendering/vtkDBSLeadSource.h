// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadSource
 * @brief   Watertight triangle mesh of one lead in world mm, with a part per cell.
 *
 * The surface is a surface of revolution about the lead axis (see vtkDBSLead
 * for the frame: s along the axis from the tip end, angle about it):
 *  - the hemispherical tip, Resolution/4 latitude rings from the pole at s = 0
 *    to the equator at s = r (ring at polar angle phi: s = r (1 - cos phi),
 *    radius r sin phi);
 *  - the cylinder of radius r from s = r to the entry at s = |Entry - Target|,
 *    with a ring at every contact boundary of the catalogue;
 *  - a flat disc closing the shaft at the entry.
 * Every ring has the same angles: Resolution uniform angles merged with every
 * segment edge of the model (an angle within 1e-6 degrees of an edge is
 * replaced by the edge). Because every contact boundary is a ring and every
 * segment edge an angle, no triangle straddles two parts, and contact k spans
 * exactly [start_k, end_k] along the axis (up to rounding of the world
 * coordinates), whatever the lead's orientation.
 *
 * Output: triangles sharing their points (each edge is used by exactly two
 * triangles, in opposite directions; outward orientation), point normals
 * "Normals" from the analytic surface (the entry disc's rim keeps the
 * cylinder normal), the cell array "Part" (0 = insulation, k + 1 = contact k)
 * and the field array "PartNames" (indexed by part).
 *
 * The enclosed volume converges to pi r^2 (L - r) + 2/3 pi r^3 with error
 * O(Resolution^-2): the inscribed polygon's area deficit is
 * 1 - sin(2 pi / N) / (2 pi / N) ~ (2 pi / N)^2 / 6 for N angles.
 *
 * @warning The mesh follows the lead's Target and Entry; the lead must pass
 * vtkDBSLead::Validate(), otherwise RequestData reports its message and fails.
 */

#ifndef vtkDBSLeadSource_h
#define vtkDBSLeadSource_h

#include "vtkDBSRenderingModule.h" // For export macro
#include "vtkPolyDataAlgorithm.h"

class vtkDBSLead;

class VTKDBSRENDERING_EXPORT vtkDBSLeadSource : public vtkPolyDataAlgorithm
{
public:
  static vtkDBSLeadSource* New();
  vtkTypeMacro(vtkDBSLeadSource, vtkPolyDataAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The lead to mesh (changes to the lead re-execute the source).
  void SetLead(vtkDBSLead* lead);
  vtkGetObjectMacro(Lead, vtkDBSLead);
  ///@}

  ///@{
  /// Number of uniform angles around the lead (segment edges are added).
  vtkSetClampMacro(Resolution, int, 8, 1024);
  vtkGetMacro(Resolution, int);
  ///@}

  /// Includes the lead's and its model's modification times.
  vtkMTimeType GetMTime() override;

protected:
  vtkDBSLeadSource();
  ~vtkDBSLeadSource() override;

  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSLeadSource(const vtkDBSLeadSource&) = delete;
  void operator=(const vtkDBSLeadSource&) = delete;

  vtkDBSLead* Lead = nullptr;
  int Resolution = 48;
};

#endif
