// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Private header of DBS::Rendering (not wrapped, not installed): the ray
// caster of vtkDBSMultiVolumeMapper on the CPU. Its functions carry the names
// of the fragment shader's (Modules/Rendering/Shaders/vtkDBSMultiVolume*.glsl)
// and compute the same thing in C++ (GLM): the oracle of the GPU image
// (vtkDBSMultiVolumeReferenceRenderer) and the mapper's PickFirstHit.
#ifndef dbsMultiVolumeRayCast_h
#define dbsMultiVolumeRayCast_h

#include "dbsMultiVolumeScene.h"

#include <glm/glm.hpp>

class vtkObject;
class vtkRenderer;

namespace dbs
{
namespace multivolume
{

/**
 * The colour (premultiplied RGBA) of the ray through texCoord ([0, 1]^2 over
 * the viewport, through scene.NDCToWorld), ended at the window depth `depth`
 * (in [0, 1], 1 = no geometry), as the fragment shader computes it for the
 * scene's blend mode. Empty-space skipping does not change the image, so it
 * is not done here.
 */
glm::vec4 CastRay(const Scene& scene, glm::vec2 texCoord, float depth);

/**
 * The first hit (as the first-hit blend modes define it, whatever the
 * scene's blend mode) of the ray through window pixel (x, y) of `renderer`
 * (its viewport; scene.NDCToWorld for its tiled aspect ratio): the first
 * sample whose contributing MRI or CT value reaches that input's iso value,
 * refined by 12 bisection steps towards the crossing; `normal` is the
 * outward unit normal (the cutting plane's on a cut face). Opaque geometry
 * does not end the ray. False when nothing is hit (point and normal
 * untouched) or, with an error reported by `reporter`, when the scene has
 * no MRI or CT or the renderer no pixels.
 */
bool PickFirstHit(vtkObject* reporter, const Scene& scene, vtkRenderer* renderer, double x,
  double y, double point[3], double normal[3]);

} // namespace multivolume
} // namespace dbs

#endif
