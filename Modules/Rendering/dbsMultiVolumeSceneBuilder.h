// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Private header of DBS::Rendering (not wrapped, not installed): builds the
// scene (dbsMultiVolumeScene.h) of a vtkDBSMultiVolumeMapper from its inputs,
// properties, transforms and settings. The GPU mapper and the CPU reference
// (vtkDBSMultiVolumeReferenceRenderer) both build their scene here, so they
// see the same data, tables and geometry; neither calls the other.
#ifndef dbsMultiVolumeSceneBuilder_h
#define dbsMultiVolumeSceneBuilder_h

#include "dbsMultiVolumeScene.h"

#include "vtkType.h" // for vtkMTimeType

#include <glm/glm.hpp>

#include <vector>

class vtkDBSMultiVolumeMapper;
class vtkImageData;
class vtkRenderer;
class vtkVolume;

namespace dbs
{
namespace multivolume
{

/**
 * Builds a Scene from a mapper. The inputs' scalars are converted to float
 * (NaN to the lowest float, so it fails every threshold) and kept until the
 * image changes; Channel::Values points into this builder, so a scene lives
 * no longer than its builder. Errors are reported by the mapper
 * (vtkErrorWithObjectMacro) and make Build return false.
 */
class SceneBuilder
{
public:
  /**
   * The scene of `mapper` for `volume` (its matrix and property) seen by
   * `renderer`'s camera at the renderer's tiled aspect ratio, sampled every
   * `sampleDistance` mm. Empty-space skipping is left off (Scene::Skipping
   * false, see dbsMultiVolumeOccupancy.h).
   */
  bool Build(vtkDBSMultiVolumeMapper* mapper, vtkRenderer* renderer, vtkVolume* volume,
    double sampleDistance, Scene& scene);

private:
  /// Channel `port` of the scene from the mapper's input, property and
  /// transform and the volume's matrix; false (with an error) on bad input.
  bool BuildChannel(vtkDBSMultiVolumeMapper* mapper, vtkVolume* volume, int port, Scene& scene);

  std::vector<float> Values[Scene::NumberOfChannels];
  vtkMTimeType ValuesTime[Scene::NumberOfChannels] = { 0, 0, 0, 0 };
  vtkImageData* ValuesImage[Scene::NumberOfChannels] = { nullptr, nullptr, nullptr, nullptr };
};

/// NDC -> world mm for `renderer`'s active camera at the given aspect ratio.
glm::mat4 NDCToWorld(vtkRenderer* renderer, double aspect);

} // namespace multivolume
} // namespace dbs

#endif
