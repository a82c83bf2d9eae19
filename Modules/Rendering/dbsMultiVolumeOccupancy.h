// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Private header of DBS::Rendering (not wrapped, not installed): the
// occupancy grid of vtkDBSMultiVolumeMapper's empty-space skipping.
#ifndef dbsMultiVolumeOccupancy_h
#define dbsMultiVolumeOccupancy_h

#include "dbsMultiVolumeScene.h"

#include <glm/glm.hpp>

#include <vector>

namespace dbs
{
namespace multivolume
{

/**
 * A world-aligned grid of cubic cells over the scene's bounds, 1 where some
 * input, parametric field or label may contribute to the composite integral
 * and 0 where none can. Each input's value range per block of `blockSize`
 * voxels (each block sharing its last voxel with the next, so the range
 * bounds the trilinear values in its cells) is tested against its table and
 * thresholds (the MRI above the brain threshold, the CT at or above the bone
 * threshold, the label per integer label); a block that may contribute marks
 * the cells its world box touches. Parametric fields mark the box of the
 * sphere rho = table end. Cells are blockSize voxels of the finest input, at
 * most 128 per axis. A ray may leap over a 0 cell to its next sample, so the
 * image is the one without skipping.
 *
 * The grid is rebuilt only when what it depends on changes (data, tables,
 * thresholds, geometry, parametric fields, block size); the block ranges only
 * when the data or the block size change.
 */
class OccupancyGrid
{
public:
  /// Fills scene.SkipOrigin, SkipCell, SkipDims and SkipOccupancy.
  void Build(Scene& scene, int blockSize);
  /// Increases whenever the grid changed (the GPU texture is uploaded again then).
  int GetVersion() const { return this->Version; }

private:
  std::vector<double> Key;
  glm::vec3 Origin{ 0.0f };
  float Cell = 1.0f;
  glm::ivec3 Dims{ 0 };
  std::vector<float> Occupancy;
  int Version = 0;
  // Per input: value range of each block of BlockSize voxels.
  std::vector<glm::vec2> BlockRanges[Scene::NumberOfChannels];
  glm::ivec3 Blocks[Scene::NumberOfChannels];
  int BlockSize[Scene::NumberOfChannels] = { 0, 0, 0, 0 };
  vtkMTimeType BlockTime[Scene::NumberOfChannels] = { 0, 0, 0, 0 };
};

} // namespace multivolume
} // namespace dbs

#endif
