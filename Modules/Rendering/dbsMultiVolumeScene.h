// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Private header of DBS::Rendering (not wrapped, not installed): the scene
// of a vtkDBSMultiVolumeMapper as its GPU path and the CPU reference
// (vtkDBSMultiVolumeReferenceRenderer) see it, so both march the same rays
// through the same data with the same tables. dbs::multivolume::SceneBuilder
// builds it from the mapper's inputs and settings; the occupancy grid
// (dbsMultiVolumeOccupancy.h) fills its Skip* members for the GPU path.
#ifndef dbsMultiVolumeScene_h
#define dbsMultiVolumeScene_h

#include "vtkType.h" // for vtkMTimeType

#include <glm/glm.hpp>

#include <array>
#include <string>
#include <vector>

namespace dbs
{
namespace multivolume
{

/// One input volume, converted to float, as the shader sees it.
struct Channel
{
  bool Present = false;
  std::string Name;            // "mri", "ct", "field", "label": the prefix of its GLSL uniforms
  glm::ivec3 Dimensions{ 0 };
  glm::mat4 WorldToIndex{ 1.0f }; // world mm -> continuous voxel index (column vector convention)
  const float* Values = nullptr;  // x fastest, Dimensions.x * .y * .z values
  vtkMTimeType ValuesTime = 0;    // when Values were last converted (the image's MTime then)
  std::vector<glm::vec4> Table;   // colour (rgb) and scalar opacity (a), evenly spaced
  glm::vec2 TableRange{ 0.0f, 1.0f };
  float UnitDistance = 1.0f; // scalar opacity unit distance s0 (mm)
  float IsoValue = 0.0f;
  // Composite mode only: gradient opacity (a table of |grad| in value/mm)
  // and shading (ambient, diffuse, specular, specular power), from the property.
  bool GradientOpacity = false;
  std::vector<glm::vec4> GradientTable; // the factor in every component
  glm::vec2 GradientRange{ 0.0f, 1.0f };
  bool Shade = false;
  glm::vec4 Lighting{ 1.0f, 0.0f, 0.0f, 1.0f };
  // Label volume: nearest-neighbour lookup, one table entry per integer label
  // TableRange.x .. TableRange.x + Table.size() - 1.
  bool Nearest = false;
};

/// A lead corridor of brain mode: the segment A-B with radius R (mm).
struct Corridor
{
  glm::vec3 A{ 0.0f };
  glm::vec3 B{ 0.0f };
  float Radius = 0.0f;
};

struct Scene
{
  enum Blend
  {
    Composite = 0,
    Maximum = 1,
    IsoSurface = 2,
    FirstHitPoint = 3,
    FirstHitNormal = 4
  };
  enum ChannelIndex
  {
    MRI = 0,
    CT = 1,
    Field = 2,
    Label = 3
  };
  static constexpr int NumberOfChannels = 4;
  std::array<Channel, NumberOfChannels> Channels;
  int BlendMode = Composite;
  float StepMM = 1.0f;
  int MaximumSteps = 4096;
  float BrainThreshold = 0.0f;
  float BoneThreshold = 0.0f;
  std::vector<glm::vec4> ClipPlanes; // keep n.p + w >= 0
  std::vector<Corridor> Corridors;
  std::vector<glm::mat4> Blobs;      // world mm -> unit-sphere coordinates of each parametric field
  std::vector<glm::vec4> BlobTable;  // colour and opacity against the normalised radius rho
  glm::vec2 BlobTableRange{ 0.0f, 1.0f };
  float BlobUnitDistance = 1.0f;
  glm::vec3 Shading{ 0.2f, 0.7f, 0.2f }; // ambient, diffuse, specular
  float SpecularPower = 20.0f;
  // Empty-space skipping (composite, GPU only): a world-aligned grid of
  // cubic cells, 1 where some input may contribute, 0 where none can.
  bool Skipping = false;
  glm::vec3 SkipOrigin{ 0.0f };
  float SkipCell = 1.0f; // mm
  glm::ivec3 SkipDims{ 0 };
  std::vector<float> SkipOccupancy; // x fastest
  glm::vec3 BoundsMin{ 0.0f }; // world box of the inputs: the first-hit point encoding
  glm::vec3 BoundsMax{ 1.0f };
  glm::mat4 NDCToWorld{ 1.0f };
};

} // namespace multivolume
} // namespace dbs

#endif
