// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsMultiVolumeOccupancy.h"

#include "vtkSMPTools.h"

#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace dbs
{
namespace multivolume
{

namespace
{
/// Value range of every block of b voxels (each block shares its last voxel
/// with the next, so the range bounds the trilinear values in its cells).
void ComputeBlockRanges(
  const float* v, glm::ivec3 dims, int b, std::vector<glm::vec2>& out, glm::ivec3& blocks)
{
  blocks = (dims - 2) / b + 1; // ceil((dims - 1) / b) blocks of cells per axis
  out.assign(static_cast<size_t>(blocks.x) * blocks.y * blocks.z, glm::vec2(0.0f));
  vtkSMPTools::For(0, blocks.z, [&](vtkIdType first, vtkIdType last) {
    for (vtkIdType bz = first; bz < last; ++bz)
    {
      for (int by = 0; by < blocks.y; ++by)
      {
        for (int bx = 0; bx < blocks.x; ++bx)
        {
          float lo = FLT_MAX, hi = -FLT_MAX;
          const int z1 = std::min(static_cast<int>(bz + 1) * b, dims.z - 1);
          const int y1 = std::min((by + 1) * b, dims.y - 1);
          const int x1 = std::min((bx + 1) * b, dims.x - 1);
          for (int z = static_cast<int>(bz) * b; z <= z1; ++z)
          {
            for (int y = by * b; y <= y1; ++y)
            {
              const float* row = v + (static_cast<size_t>(z) * dims.y + y) * dims.x;
              for (int x = bx * b; x <= x1; ++x)
              {
                lo = std::min(lo, row[x]);
                hi = std::max(hi, row[x]);
              }
            }
          }
          out[(static_cast<size_t>(bz) * blocks.y + by) * blocks.x + bx] = glm::vec2(lo, hi);
        }
      }
    }
  });
}

/// Whether any table entry a value in [lo, hi] can reach (linear between
/// entries, clamped at the ends) has non-zero opacity.
bool AnyOpacity(const std::vector<glm::vec4>& table, glm::vec2 range, float lo, float hi)
{
  const float n = static_cast<float>(table.size() - 1);
  const float u0 = std::clamp((lo - range.x) / (range.y - range.x), 0.0f, 1.0f);
  const float u1 = std::clamp((hi - range.x) / (range.y - range.x), 0.0f, 1.0f);
  const int i0 = static_cast<int>(std::floor(u0 * n));
  const int i1 = std::min(static_cast<int>(std::ceil(u1 * n)), static_cast<int>(n));
  for (int i = i0; i <= i1; ++i)
  {
    if (table[i].a > 0.0f)
    {
      return true;
    }
  }
  return false;
}

/// Marks the cells of the occupancy grid that the world box [lo, hi] touches.
void MarkBox(Scene& scene, glm::vec3 lo, glm::vec3 hi)
{
  // A small pad: the GPU's sample points carry float rounding.
  const float pad = 1e-3f * scene.SkipCell + 1e-4f;
  const glm::ivec3 c0 = glm::clamp(glm::ivec3(glm::floor((lo - pad - scene.SkipOrigin) / scene.SkipCell)),
    glm::ivec3(0), scene.SkipDims - 1);
  const glm::ivec3 c1 = glm::clamp(glm::ivec3(glm::floor((hi + pad - scene.SkipOrigin) / scene.SkipCell)),
    glm::ivec3(0), scene.SkipDims - 1);
  for (int z = c0.z; z <= c1.z; ++z)
  {
    for (int y = c0.y; y <= c1.y; ++y)
    {
      for (int x = c0.x; x <= c1.x; ++x)
      {
        scene.SkipOccupancy[(static_cast<size_t>(z) * scene.SkipDims.y + y) * scene.SkipDims.x + x] =
          1.0f;
      }
    }
  }
}

/// The world box of the index box [lo, hi] through indexToWorld.
void WorldBox(const glm::mat4& indexToWorld, glm::vec3 lo, glm::vec3 hi, glm::vec3& wlo, glm::vec3& whi)
{
  wlo = glm::vec3(FLT_MAX);
  whi = glm::vec3(-FLT_MAX);
  for (int corner = 0; corner < 8; ++corner)
  {
    const glm::vec3 c((corner & 1) ? hi.x : lo.x, (corner & 2) ? hi.y : lo.y, (corner & 4) ? hi.z : lo.z);
    const glm::vec3 w = glm::vec3(indexToWorld * glm::vec4(c, 1.0f));
    wlo = glm::min(wlo, w);
    whi = glm::max(whi, w);
  }
}
} // namespace

void OccupancyGrid::Build(Scene& scene, int blockSize)
{
  const int b = blockSize;
  std::vector<double> key{ static_cast<double>(b), scene.BrainThreshold, scene.BoneThreshold,
    scene.BoundsMin.x, scene.BoundsMin.y, scene.BoundsMin.z, scene.BoundsMax.x, scene.BoundsMax.y,
    scene.BoundsMax.z, scene.BlobTableRange.y };
  for (int port = 0; port < Scene::NumberOfChannels; ++port)
  {
    const Channel& channel = scene.Channels[port];
    key.push_back(channel.Present ? static_cast<double>(channel.ValuesTime) : -1.0);
    if (!channel.Present)
    {
      continue;
    }
    key.insert(key.end(), glm::value_ptr(channel.WorldToIndex), glm::value_ptr(channel.WorldToIndex) + 16);
    key.push_back(channel.TableRange.x);
    key.push_back(channel.TableRange.y);
    for (const glm::vec4& entry : channel.Table)
    {
      key.push_back(entry.a);
    }
  }
  for (const glm::mat4& blob : scene.Blobs)
  {
    key.insert(key.end(), glm::value_ptr(blob), glm::value_ptr(blob) + 16);
  }
  if (key == this->Key)
  {
    scene.SkipOrigin = this->Origin;
    scene.SkipCell = this->Cell;
    scene.SkipDims = this->Dims;
    scene.SkipOccupancy = this->Occupancy;
    return;
  }
  // Cells of b voxels of the finest input, at most 128 per axis.
  float finest = FLT_MAX;
  for (const Channel& channel : scene.Channels)
  {
    if (channel.Present)
    {
      const glm::mat3 indexToWorld = glm::inverse(glm::mat3(channel.WorldToIndex));
      for (int axis = 0; axis < 3; ++axis)
      {
        finest = std::min(finest, glm::length(indexToWorld[axis]));
      }
    }
  }
  const glm::vec3 extent = scene.BoundsMax - scene.BoundsMin;
  scene.SkipCell = std::max(b * finest, std::max(extent.x, std::max(extent.y, extent.z)) / 127.0f);
  scene.SkipOrigin = scene.BoundsMin;
  scene.SkipDims = glm::ivec3(glm::floor(extent / scene.SkipCell)) + 1;
  scene.SkipOccupancy.assign(
    static_cast<size_t>(scene.SkipDims.x) * scene.SkipDims.y * scene.SkipDims.z, 0.0f);
  for (int port = 0; port < Scene::NumberOfChannels; ++port)
  {
    const Channel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    if (this->BlockSize[port] != b || this->BlockTime[port] != channel.ValuesTime ||
      this->BlockRanges[port].empty())
    {
      ComputeBlockRanges(
        channel.Values, channel.Dimensions, b, this->BlockRanges[port], this->Blocks[port]);
      this->BlockSize[port] = b;
      this->BlockTime[port] = channel.ValuesTime;
    }
    const glm::mat4 indexToWorld = glm::inverse(channel.WorldToIndex);
    const glm::ivec3 blocks = this->Blocks[port];
    for (int bz = 0; bz < blocks.z; ++bz)
    {
      for (int by = 0; by < blocks.y; ++by)
      {
        for (int bx = 0; bx < blocks.x; ++bx)
        {
          glm::vec2 r = this->BlockRanges[port][(static_cast<size_t>(bz) * blocks.y + by) * blocks.x + bx];
          bool opaque = false;
          switch (port)
          {
            case Scene::MRI: // contributes only above the brain threshold
              opaque = r.y > scene.BrainThreshold &&
                AnyOpacity(channel.Table, channel.TableRange, std::max(r.x, scene.BrainThreshold), r.y);
              break;
            case Scene::CT: // only bone (corridors only remove)
              opaque = r.y >= scene.BoneThreshold &&
                AnyOpacity(channel.Table, channel.TableRange, std::max(r.x, scene.BoneThreshold), r.y);
              break;
            case Scene::Label:
            {
              const int n = static_cast<int>(channel.Table.size());
              // Clamped as floats first: a NaN voxel reads as -FLT_MAX.
              const int e0 = static_cast<int>(
                std::clamp(std::floor(r.x + 0.5f) - channel.TableRange.x, 0.0f, float(n)));
              const int e1 = static_cast<int>(
                std::clamp(std::floor(r.y + 0.5f) - channel.TableRange.x, -1.0f, float(n - 1)));
              for (int e = e0; e <= e1 && !opaque; ++e)
              {
                opaque = channel.Table[e].a > 0.0f;
              }
              break;
            }
            default:
              opaque = AnyOpacity(channel.Table, channel.TableRange, r.x, r.y);
          }
          if (!opaque)
          {
            continue;
          }
          const glm::vec3 lo = glm::vec3(bx, by, bz) * static_cast<float>(b);
          const glm::vec3 hi = glm::min(lo + static_cast<float>(b), glm::vec3(channel.Dimensions - 1));
          glm::vec3 wlo, whi;
          WorldBox(indexToWorld, lo, hi, wlo, whi);
          MarkBox(scene, wlo, whi);
        }
      }
    }
  }
  // Parametric fields: the box of the sphere rho = table end in unit coordinates.
  const float rho = scene.BlobTableRange.y;
  for (const glm::mat4& blob : scene.Blobs)
  {
    glm::vec3 wlo, whi;
    WorldBox(glm::inverse(blob), glm::vec3(-rho), glm::vec3(rho), wlo, whi);
    MarkBox(scene, wlo, whi);
  }
  this->Key = std::move(key);
  this->Origin = scene.SkipOrigin;
  this->Cell = scene.SkipCell;
  this->Dims = scene.SkipDims;
  this->Occupancy = scene.SkipOccupancy;
  ++this->Version;
}

} // namespace multivolume
} // namespace dbs
