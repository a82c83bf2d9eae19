// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSVoxelTetraMesher
 * @brief   Labelled tetrahedral mesh of a label image: every voxel becomes
 *          six tetrahedra (Kuhn/Freudenthal subdivision of the voxel cube).
 *
 * Nodes are the voxel corners (continuous index i +- 1/2 mapped to world mm
 * through the image's origin, spacing and direction matrix), so the mesh
 * covers exactly the voxels kept and the label interfaces are the voxel
 * faces. Every cube is split along the same diagonal (corner 0 to corner 7)
 * into the six tetrahedra of the axis permutations, which makes neighbouring
 * cubes share their face triangulations (a conforming mesh). Each tetrahedron
 * carries its voxel's label in the integer cell array "label" (the mesher's
 * convention for vtkDBSFieldSolver); the input's field data (e.g. the lead
 * voxelizer's "LabelNames") is passed on. Nodes not used are dropped.
 *
 * This is the structured mesher of the field solver's analytic tests and
 * benchmark: nested uniform refinement with a known h, which observed
 * convergence orders need (a CGAL mesh is neither nested nor uniform). Leads
 * in a case are meshed by vtkDBSTetraMesher (DBS::Meshing, exact lead
 * geometry; dbsplan.field). Points may be moved afterwards (e.g. mapped
 * radially onto a spherical shell) as long as no tetrahedron inverts.
 *
 * @warning Interfaces are staircases of voxel faces (first-order geometry):
 * a curved electrode is resolved only to the voxel size. Six tetrahedra per
 * voxel: 1e6 voxels give 6e6 cells.
 */
#ifndef vtkDBSVoxelTetraMesher_h
#define vtkDBSVoxelTetraMesher_h

#include "vtkDBSTestingSupportModule.h" // For export macro
#include "vtkUnstructuredGridAlgorithm.h"

class VTKDBSTESTINGSUPPORT_EXPORT vtkDBSVoxelTetraMesher : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkDBSVoxelTetraMesher* New();
  vtkTypeMacro(vtkDBSVoxelTetraMesher, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Voxels with this label are left out (default -1: keep every voxel;
  /// 0 drops the lead voxelizer's "outside").
  vtkSetClampMacro(ExcludedLabel, int, -1, 65535);
  vtkGetMacro(ExcludedLabel, int);
  ///@}

protected:
  vtkDBSVoxelTetraMesher();
  ~vtkDBSVoxelTetraMesher() override = default;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSVoxelTetraMesher(const vtkDBSVoxelTetraMesher&) = delete;
  void operator=(const vtkDBSVoxelTetraMesher&) = delete;

  int ExcludedLabel = -1;
};

#endif
