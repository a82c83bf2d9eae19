// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMultiVolumeReferenceRenderer.h"

#include "dbsMultiVolumeRayCast.h"
#include "dbsMultiVolumeScene.h"
#include "dbsMultiVolumeSceneBuilder.h"
#include "vtkDBSMultiVolumeMapper.h"

#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkRenderer.h"
#include "vtkSMPTools.h"

#include <glm/glm.hpp>

vtkStandardNewMacro(vtkDBSMultiVolumeReferenceRenderer);

using dbs::multivolume::Scene;

struct vtkDBSMultiVolumeReferenceRenderer::Internals
{
  dbs::multivolume::SceneBuilder Builder;
};

vtkDBSMultiVolumeReferenceRenderer::vtkDBSMultiVolumeReferenceRenderer()
  : Internal(new Internals)
{
}

vtkDBSMultiVolumeReferenceRenderer::~vtkDBSMultiVolumeReferenceRenderer() = default;

void vtkDBSMultiVolumeReferenceRenderer::SetDepthImage(vtkImageData* depth)
{
  this->Depth = depth;
  this->Modified();
}

vtkImageData* vtkDBSMultiVolumeReferenceRenderer::GetDepthImage()
{
  return this->Depth;
}

vtkImageData* vtkDBSMultiVolumeReferenceRenderer::Render(vtkDBSMultiVolumeMapper* mapper,
  vtkRenderer* renderer, vtkVolume* volume, int width, int height)
{
  if (!mapper || !renderer || !volume)
  {
    vtkErrorMacro("Render needs a mapper, a renderer and a volume");
    return nullptr;
  }
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
  {
    vtkErrorMacro("image size " << width << " x " << height << " is outside 1..16384");
    return nullptr;
  }
  const float* depth = nullptr;
  if (this->Depth)
  {
    int dims[3];
    this->Depth->GetDimensions(dims);
    vtkFloatArray* values = vtkFloatArray::SafeDownCast(this->Depth->GetPointData()->GetScalars());
    if (!values || dims[0] != width || dims[1] != height)
    {
      vtkErrorMacro("the depth image must be float and " << width << " x " << height << " (is "
                                                         << dims[0] << " x " << dims[1] << ")");
      return nullptr;
    }
    depth = values->GetPointer(0);
  }
  Scene scene;
  const double step = this->SampleDistance > 0.0 ? this->SampleDistance : mapper->GetSampleDistance();
  if (!this->Internal->Builder.Build(mapper, renderer, volume, step, scene))
  {
    return nullptr;
  }
  // The camera for this image's aspect ratio.
  scene.NDCToWorld = dbs::multivolume::NDCToWorld(renderer, static_cast<double>(width) / height);

  this->Output = vtkSmartPointer<vtkImageData>::New();
  this->Output->SetDimensions(width, height, 1);
  vtkNew<vtkFloatArray> rgba;
  rgba->SetName("RGBA");
  rgba->SetNumberOfComponents(4);
  rgba->SetNumberOfTuples(static_cast<vtkIdType>(width) * height);
  float* out = rgba->GetPointer(0);
  vtkSMPTools::For(0, height, [&](vtkIdType first, vtkIdType last) {
    for (vtkIdType y = first; y < last; ++y)
    {
      for (int x = 0; x < width; ++x)
      {
        const size_t pixel = static_cast<size_t>(y) * width + x;
        const glm::vec2 texCoord((x + 0.5f) / width, (y + 0.5f) / height);
        const glm::vec4 c = dbs::multivolume::CastRay(scene, texCoord, depth ? depth[pixel] : 1.0f);
        for (int k = 0; k < 4; ++k)
        {
          out[4 * pixel + k] = c[k];
        }
      }
    }
  });
  this->Output->GetPointData()->SetScalars(rgba);
  return this->Output;
}

bool vtkDBSMultiVolumeReferenceRenderer::PickFirstHit(vtkDBSMultiVolumeMapper* mapper,
  vtkRenderer* renderer, vtkVolume* volume, double x, double y, double point[3], double normal[3])
{
  if (!mapper || !renderer || !volume)
  {
    vtkErrorMacro("PickFirstHit needs a mapper, a renderer and a volume");
    return false;
  }
  Scene scene;
  const double step = this->SampleDistance > 0.0 ? this->SampleDistance : mapper->GetSampleDistance();
  if (!this->Internal->Builder.Build(mapper, renderer, volume, step, scene))
  {
    return false;
  }
  return dbs::multivolume::PickFirstHit(this, scene, renderer, x, y, point, normal);
}

void vtkDBSMultiVolumeReferenceRenderer::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "SampleDistance: " << this->SampleDistance << " mm (0: the mapper's)\n";
  os << indent << "DepthImage: " << (this->Depth ? "set" : "none") << "\n";
}
