// Private header of DBS::Rendering (not wrapped, not installed): the scene a
// vtkDBSMultiVolumeMapper hands to its GPU path and to the CPU reference
// (vtkDBSMultiVolumeReferenceRenderer), so both march the same rays through
// the same data with the same tables.
#ifndef vtkDBSMultiVolumeScene_h
#define vtkDBSMultiVolumeScene_h

#include <glm/glm.hpp>

#include <array>
#include <string>
#include <vector>

/// One input volume, converted to float, as the shader sees it.
struct vtkDBSMultiVolumeChannel
{
  bool Present = false;
  std::string Name;            // "mri", "ct", "field": the prefix of its GLSL uniforms
  glm::ivec3 Dimensions{ 0 };
  glm::mat4 WorldToIndex{ 1.0f }; // world mm -> continuous voxel index (column vector convention)
  const float* Values = nullptr;  // x fastest, Dimensions.x * .y * .z values
  std::vector<glm::vec4> Table;   // colour (rgb) and scalar opacity (a), evenly spaced
  glm::vec2 TableRange{ 0.0f, 1.0f };
  float UnitDistance = 1.0f; // scalar opacity unit distance s0 (mm)
  float IsoValue = 0.0f;
};

/// A lead corridor of brain mode: the segment A-B with radius R (mm).
struct vtkDBSMultiVolumeCorridor
{
  glm::vec3 A{ 0.0f };
  glm::vec3 B{ 0.0f };
  float Radius = 0.0f;
};

struct vtkDBSMultiVolumeScene
{
  enum Blend
  {
    Composite = 0,
    Maximum = 1,
    IsoSurface = 2
  };
  enum ChannelIndex
  {
    MRI = 0,
    CT = 1,
    Field = 2
  };
  std::array<vtkDBSMultiVolumeChannel, 3> Channels;
  int BlendMode = Composite;
  float StepMM = 1.0f;
  int MaximumSteps = 4096;
  float BrainThreshold = 0.0f;
  float BoneThreshold = 0.0f;
  std::vector<glm::vec4> ClipPlanes; // keep n.p + w >= 0
  std::vector<vtkDBSMultiVolumeCorridor> Corridors;
  std::vector<glm::mat4> Blobs;      // world mm -> unit-sphere coordinates of each parametric field
  std::vector<glm::vec4> BlobTable;  // colour and opacity against the normalised radius rho
  glm::vec2 BlobTableRange{ 0.0f, 1.0f };
  float BlobUnitDistance = 1.0f;
  glm::vec3 Shading{ 0.2f, 0.7f, 0.2f }; // ambient, diffuse, specular
  float SpecularPower = 20.0f;
  glm::mat4 NDCToWorld{ 1.0f };
};

#endif
