// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSMultiVolumeReferenceRenderer
 * @brief   CPU reference of vtkDBSMultiVolumeMapper: the same rays, samples,
 *          fused rule, tables and blend modes in C++ (GLM), for tests.
 *
 * Render() builds the mapper's scene for the given renderer, volume and image
 * size with the same scene builder as the mapper (its inputs, properties,
 * transforms and settings; a private unit of the module, so the two never
 * call each other) and casts one ray per pixel centre, exactly as the
 * composed fragment shader (vtkDBSMultiVolumeShaderComposer) does: trilinear samples
 * with clamp-to-edge at voxel centres, tables looked up linearly between
 * entries, opacity correction a = 1 - (1 - a0)^(s / s0), front-to-back
 * compositing with termination at A >= 0.995, maximum intensity and first-hit
 * iso-surface. The CPU functions carry the shader functions' names.
 * The output is a float RGBA image (premultiplied colour over transparent
 * black) of the requested size; an optional window-depth image (one float
 * per pixel in [0, 1], 1 = no geometry) ends rays like the leads' depth does.
 *
 * @warning Differences from the GPU image come from float rounding, the GPU's
 * fixed-point texture filtering weights (8 bits on llvmpipe) and rays that
 * graze a threshold; the tests state their tolerances.
 */
#ifndef vtkDBSMultiVolumeReferenceRenderer_h
#define vtkDBSMultiVolumeReferenceRenderer_h

#include "vtkDBSRenderingModule.h" // for export macro
#include "vtkObject.h"
#include "vtkSmartPointer.h" // for the output

#include <memory> // for std::unique_ptr

class vtkDBSMultiVolumeMapper;
class vtkImageData;
class vtkRenderer;
class vtkVolume;

class VTKDBSRENDERING_EXPORT vtkDBSMultiVolumeReferenceRenderer : public vtkObject
{
public:
  static vtkDBSMultiVolumeReferenceRenderer* New();
  vtkTypeMacro(vtkDBSMultiVolumeReferenceRenderer, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Step in mm; 0 uses the mapper's SampleDistance.
  vtkSetClampMacro(SampleDistance, double, 0.0, 100.0);
  vtkGetMacro(SampleDistance, double);
  ///@}

  ///@{
  /// Optional window depth per pixel (float, width x height, 1 = far).
  void SetDepthImage(vtkImageData* depth);
  vtkImageData* GetDepthImage();
  ///@}

  /**
   * Renders the mapper's scene seen by `renderer`'s camera at width x height
   * pixels; nullptr (with an error) when the scene cannot be built.
   */
  vtkImageData* Render(vtkDBSMultiVolumeMapper* mapper, vtkRenderer* renderer,
    vtkVolume* volume, int width, int height);

  /**
   * The first hit of the ray through window pixel (x, y) of `renderer` (its
   * viewport and camera as the mapper sees them): the first sample whose
   * contributing MRI or CT value reaches that input's iso value (the
   * property's first iso-surface value), refined by 12 bisection steps
   * between that sample and the one before, so the point lies within
   * step / 4096 of the crossing along the ray. `normal` is the outward unit
   * normal (minus the normalised central-difference gradient). Opaque
   * geometry does not end the ray. False when nothing is hit.
   */
  bool PickFirstHit(vtkDBSMultiVolumeMapper* mapper, vtkRenderer* renderer, vtkVolume* volume,
    double x, double y, double point[3], double normal[3]);

protected:
  vtkDBSMultiVolumeReferenceRenderer();
  ~vtkDBSMultiVolumeReferenceRenderer() override;

  double SampleDistance = 0.0;
  vtkSmartPointer<vtkImageData> Depth;
  vtkSmartPointer<vtkImageData> Output;

private:
  vtkDBSMultiVolumeReferenceRenderer(const vtkDBSMultiVolumeReferenceRenderer&) = delete;
  void operator=(const vtkDBSMultiVolumeReferenceRenderer&) = delete;
  struct Internals;
  std::unique_ptr<Internals> Internal;
};

#endif
