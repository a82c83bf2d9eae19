// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Groups of metal voxels in a CT: the candidates of vtkDBSLeadReconstruction.
// Private to DBS::Filters.
#ifndef dbsMetalComponents_h
#define dbsMetalComponents_h

#include "dbsImageFrame.h"

#include <vector>

namespace dbs
{
/// The voxels (offsets in the scalar array) of one group.
struct MetalComponent
{
  std::vector<vtkIdType> Voxels;
};

/// Groups of metal voxels (v >= threshold) in which every voxel lies within
/// `gap` mm of another of its group: 26-connected components, bridged across
/// the short gaps where a thin shaft passes between voxel centres (the gap is
/// measured in world mm with the image's spacing).
std::vector<MetalComponent> LabelMetalComponents(
  const ImageFrame& frame, const std::vector<float>& v, double threshold, double gap);
}

#endif
