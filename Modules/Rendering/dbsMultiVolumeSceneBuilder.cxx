// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsMultiVolumeSceneBuilder.h"

#include "vtkDBSMultiVolumeMapper.h"

#include "vtkAlgorithm.h"
#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkContourValues.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPlaneCollection.h"
#include "vtkPointData.h"
#include "vtkRenderer.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace dbs
{
namespace multivolume
{

namespace
{
constexpr int TableSize = 1024;
// A label table has one texel per integer label; this bounds its width.
constexpr int MaximumLabels = 4096;
const char* const PortNames[Scene::NumberOfChannels] = { "mri", "ct", "field", "label" };
const char* const PortLabels[Scene::NumberOfChannels] = { "MRI", "CT", "field", "label" };

glm::mat4 ToGLM(vtkMatrix4x4* m)
{
  glm::mat4 g(1.0f);
  for (int row = 0; row < 4; ++row)
  {
    for (int column = 0; column < 4; ++column)
    {
      g[column][row] = static_cast<float>(m->GetElement(row, column));
    }
  }
  return g;
}

template <typename T>
void ToFloat(const T* in, vtkIdType n, float* out)
{
  for (vtkIdType i = 0; i < n; ++i)
  {
    const float v = static_cast<float>(in[i]);
    // NaN becomes the lowest float: it fails every threshold and table range.
    out[i] = std::isnan(v) ? -FLT_MAX : v;
  }
}

/// The colour and scalar opacity functions as a table of TableSize entries
/// over the union of their ranges; false when one is missing.
bool Table(vtkVolumeProperty* property, std::vector<glm::vec4>& table, glm::vec2& range)
{
  vtkColorTransferFunction* colour = property->GetRGBTransferFunction(0);
  vtkPiecewiseFunction* opacity = property->GetScalarOpacity(0);
  if (!colour || !opacity || opacity->GetSize() == 0)
  {
    return false;
  }
  double r[2];
  opacity->GetRange(r);
  if (colour->GetSize() > 0)
  {
    const double* c = colour->GetRange();
    r[0] = std::min(r[0], c[0]);
    r[1] = std::max(r[1], c[1]);
  }
  if (!(r[1] > r[0]))
  {
    r[1] = r[0] + 1.0; // one point: a constant table
  }
  std::vector<double> rgb(3 * TableSize), a(TableSize);
  colour->GetTable(r[0], r[1], TableSize, rgb.data());
  opacity->GetTable(r[0], r[1], TableSize, a.data());
  table.resize(TableSize);
  for (int i = 0; i < TableSize; ++i)
  {
    table[i] = glm::vec4(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], std::clamp(a[i], 0.0, 1.0));
  }
  range = glm::vec2(r[0], r[1]);
  return true;
}

/// One entry per integer label from first to last: the colour and scalar
/// opacity functions evaluated at the label itself.
bool LabelTable(vtkVolumeProperty* property, double first, double last,
  std::vector<glm::vec4>& table, glm::vec2& range)
{
  vtkColorTransferFunction* colour = property->GetRGBTransferFunction(0);
  vtkPiecewiseFunction* opacity = property->GetScalarOpacity(0);
  if (!colour || !opacity || opacity->GetSize() == 0)
  {
    return false;
  }
  table.clear();
  for (double label = first; label <= last; label += 1.0)
  {
    double rgb[3];
    colour->GetColor(label, rgb);
    table.emplace_back(rgb[0], rgb[1], rgb[2], std::clamp(opacity->GetValue(label), 0.0, 1.0));
  }
  range = glm::vec2(first, last);
  return true;
}

/// The gradient opacity function as a table over its own range.
void GradientTable(vtkPiecewiseFunction* function, std::vector<glm::vec4>& table, glm::vec2& range)
{
  double r[2];
  function->GetRange(r);
  if (!(r[1] > r[0]))
  {
    r[1] = r[0] + 1.0;
  }
  std::vector<double> a(TableSize);
  function->GetTable(r[0], r[1], TableSize, a.data());
  table.resize(TableSize);
  for (int i = 0; i < TableSize; ++i)
  {
    table[i] = glm::vec4(static_cast<float>(std::max(a[i], 0.0)));
  }
  range = glm::vec2(r[0], r[1]);
}

/// The scene's blend mode for the mapper's; false (with an error) when it has none.
bool BlendMode(vtkDBSMultiVolumeMapper* mapper, int& blend)
{
  switch (mapper->GetBlendMode())
  {
    case vtkVolumeMapper::COMPOSITE_BLEND:
      blend = Scene::Composite;
      break;
    case vtkVolumeMapper::MAXIMUM_INTENSITY_BLEND:
      blend = Scene::Maximum;
      break;
    case vtkVolumeMapper::ISOSURFACE_BLEND:
      blend = Scene::IsoSurface;
      break;
    case vtkDBSMultiVolumeMapper::FIRST_HIT_POINT_BLEND:
      blend = Scene::FirstHitPoint;
      break;
    case vtkDBSMultiVolumeMapper::FIRST_HIT_NORMAL_BLEND:
      blend = Scene::FirstHitNormal;
      break;
    default:
      vtkErrorWithObjectMacro(mapper,
        "blend mode " << mapper->GetBlendMode()
        << " is not supported: use composite (0), maximum intensity (1), "
           "iso-surface (5), first-hit point (16) or first-hit normal (17)");
      return false;
  }
  return true;
}

/// The mapper's clipping planes and its clip box (six planes) as n.p + w >= 0.
bool ClipPlanes(vtkDBSMultiVolumeMapper* mapper, Scene& scene)
{
  scene.ClipPlanes.clear();
  if (mapper->GetClippingPlanes())
  {
    for (int i = 0; i < mapper->GetClippingPlanes()->GetNumberOfItems(); ++i)
    {
      vtkPlane* plane = mapper->GetClippingPlanes()->GetItem(i);
      double n[3], o[3];
      plane->GetNormal(n);
      plane->GetOrigin(o);
      if (vtkMath::Normalize(n) == 0.0)
      {
        vtkErrorWithObjectMacro(mapper, "clipping plane " << i << " has a zero normal");
        return false;
      }
      scene.ClipPlanes.emplace_back(n[0], n[1], n[2], -vtkMath::Dot(n, o));
    }
  }
  if (mapper->GetClipBoxEnabled())
  {
    const double* b = mapper->GetClipBox();
    scene.ClipPlanes.emplace_back(1, 0, 0, -b[0]);
    scene.ClipPlanes.emplace_back(-1, 0, 0, b[1]);
    scene.ClipPlanes.emplace_back(0, 1, 0, -b[2]);
    scene.ClipPlanes.emplace_back(0, -1, 0, b[3]);
    scene.ClipPlanes.emplace_back(0, 0, 1, -b[4]);
    scene.ClipPlanes.emplace_back(0, 0, -1, b[5]);
  }
  return true;
}

/// Brain mode's lead corridors (only where there is a CT to remove).
void Corridors(vtkDBSMultiVolumeMapper* mapper, Scene& scene)
{
  scene.Corridors.clear();
  if (mapper->GetBrainMode() && scene.Channels[Scene::CT].Present)
  {
    for (int i = 0; i < mapper->GetNumberOfLeadCorridors(); ++i)
    {
      double entry[3], target[3], radius;
      mapper->GetLeadCorridor(i, entry, target, radius);
      Corridor corridor;
      corridor.A = glm::vec3(entry[0], entry[1], entry[2]);
      corridor.B = glm::vec3(target[0], target[1], target[2]);
      corridor.Radius = static_cast<float>(radius);
      scene.Corridors.push_back(corridor);
    }
  }
}

/// The parametric fields (composite only): world -> unit-sphere matrices and
/// the field property's table; false (with an error) without a property.
bool ParametricFields(vtkDBSMultiVolumeMapper* mapper, Scene& scene)
{
  scene.Blobs.clear();
  if (mapper->GetNumberOfFields() > 0 && scene.BlendMode == Scene::Composite)
  {
    vtkVolumeProperty* property = mapper->GetFieldProperty();
    if (!property || !Table(property, scene.BlobTable, scene.BlobTableRange))
    {
      vtkErrorWithObjectMacro(mapper,
        "parametric fields need SetFieldProperty(property) with a colour and a scalar "
        "opacity function of rho (rho = 1 on the field's surface)");
      return false;
    }
    scene.BlobUnitDistance = static_cast<float>(property->GetScalarOpacityUnitDistance(0));
    for (int i = 0; i < mapper->GetNumberOfFields(); ++i)
    {
      double centre[3], axis[3], along, across;
      mapper->GetField(i, centre, axis, along, across);
      const glm::vec3 blobCentre(centre[0], centre[1], centre[2]);
      const float blobAlong = static_cast<float>(along);
      const float blobAcross = static_cast<float>(across);
      // World -> unit sphere: translate to the centre, rotate the axis to z,
      // divide by the radii.
      glm::vec3 z = glm::normalize(glm::vec3(axis[0], axis[1], axis[2]));
      glm::vec3 helper = std::abs(z.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
      glm::vec3 x = glm::normalize(glm::cross(helper, z));
      glm::vec3 y = glm::cross(z, x);
      glm::mat4 m(1.0f);
      for (int c = 0; c < 3; ++c)
      {
        m[c][0] = x[c] / blobAcross;
        m[c][1] = y[c] / blobAcross;
        m[c][2] = z[c] / blobAlong;
      }
      m[3] = glm::vec4(-glm::vec3(m * glm::vec4(blobCentre, 0.0f)), 1.0f);
      scene.Blobs.push_back(m);
    }
  }
  return true;
}
} // namespace

glm::mat4 NDCToWorld(vtkRenderer* renderer, double aspect)
{
  vtkMatrix4x4* worldToNDC =
    renderer->GetActiveCamera()->GetCompositeProjectionTransformMatrix(aspect, -1, 1);
  vtkNew<vtkMatrix4x4> ndcToWorld;
  vtkMatrix4x4::Invert(worldToNDC, ndcToWorld);
  return ToGLM(ndcToWorld);
}

bool SceneBuilder::Build(vtkDBSMultiVolumeMapper* mapper, vtkRenderer* renderer,
  vtkVolume* volume, double sampleDistance, Scene& scene)
{
  if (!renderer || !volume)
  {
    vtkErrorWithObjectMacro(mapper, "a renderer and a volume are needed to build the scene");
    return false;
  }
  if (!BlendMode(mapper, scene.BlendMode))
  {
    return false;
  }
  scene.StepMM = static_cast<float>(sampleDistance);
  const double* shading = mapper->GetShading();
  scene.BrainThreshold = static_cast<float>(mapper->GetBrainThreshold());
  scene.BoneThreshold = static_cast<float>(mapper->GetBoneThreshold());
  scene.Shading = glm::vec3(shading[0], shading[1], shading[2]);
  scene.SpecularPower = static_cast<float>(mapper->GetSpecularPower());

  bool anyInput = false;
  for (int port = 0; port < Scene::NumberOfChannels; ++port)
  {
    Channel& channel = scene.Channels[port];
    channel = Channel();
    channel.Name = PortNames[port];
    // Labels are composited only.
    const bool used = mapper->GetNumberOfInputConnections(port) > 0 &&
      (port != Scene::Label || scene.BlendMode == Scene::Composite);
    if (used && !this->BuildChannel(mapper, volume, port, scene))
    {
      return false;
    }
    anyInput = anyInput || channel.Present;
  }
  if (!anyInput)
  {
    vtkErrorWithObjectMacro(mapper, "no input: set an MRI, CT or field volume");
    return false;
  }
  if (scene.BlendMode != Scene::Composite && !scene.Channels[Scene::MRI].Present &&
    !scene.Channels[Scene::CT].Present)
  {
    vtkErrorWithObjectMacro(
      mapper, "maximum intensity, iso-surface and first-hit blends need an MRI or CT input");
    return false;
  }
  // The first-hit point encoding's box: the vtkVolume's world bounds.
  const double* box = volume->GetBounds();
  scene.BoundsMin = glm::vec3(box[0], box[2], box[4]);
  scene.BoundsMax = glm::vec3(box[1], box[3], box[5]);
  for (int axis = 0; axis < 3; ++axis)
  {
    if (!(scene.BoundsMax[axis] > scene.BoundsMin[axis]))
    {
      scene.BoundsMax[axis] = scene.BoundsMin[axis] + 1.0f;
    }
  }
  // A safety bound on the loop: twice the world box diagonal in steps.
  const double* world = mapper->GetBounds();
  const double diagonal = std::sqrt(std::pow(world[1] - world[0], 2) +
    std::pow(world[3] - world[2], 2) + std::pow(world[5] - world[4], 2));
  scene.MaximumSteps = static_cast<int>(std::min(1e6, 2.0 * diagonal / sampleDistance + 16.0));

  if (!ClipPlanes(mapper, scene))
  {
    return false;
  }
  Corridors(mapper, scene);
  if (!ParametricFields(mapper, scene))
  {
    return false;
  }
  scene.Skipping = false;
  scene.NDCToWorld = NDCToWorld(renderer, renderer->GetTiledAspectRatio());
  return true;
}

bool SceneBuilder::BuildChannel(
  vtkDBSMultiVolumeMapper* mapper, vtkVolume* volume, int port, Scene& scene)
{
  Channel& channel = scene.Channels[port];
  mapper->GetInputAlgorithm(port, 0)->Update();
  vtkImageData* image = mapper->GetInputImage(port);
  if (!image)
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input (port " << port << ") is not a vtkImageData");
    return false;
  }
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input has dimensions " << dims[0] << " x " << dims[1]
      << " x " << dims[2] << "; at least 2 voxels per axis are needed");
    return false;
  }
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  if (!scalars || scalars->GetNumberOfComponents() != 1)
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input needs single-component point scalars (has "
      << (scalars ? scalars->GetNumberOfComponents() : 0) << " components)");
    return false;
  }
  const double* spacing = image->GetSpacing();
  if (!(spacing[0] > 0 && spacing[1] > 0 && spacing[2] > 0))
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input has spacing (" << spacing[0] << ", " << spacing[1]
      << ", " << spacing[2] << "); it must be positive");
    return false;
  }
  vtkVolumeProperty* property = mapper->GetInputProperty(port);
  if (!property && port == Scene::MRI)
  {
    property = volume->GetProperty();
  }
  bool haveTable = false;
  if (property && port == Scene::Label)
  {
    // Labels are integers: one entry per label over the image's finite
    // range (NaN voxels read as the lowest float: no label, transparent).
    double r[2];
    scalars->GetFiniteRange(r, 0);
    const double first = std::floor(r[0] + 0.5), last = std::floor(r[1] + 0.5);
    if (!std::isfinite(first) || !std::isfinite(last) || last - first + 1 > MaximumLabels)
    {
      vtkErrorWithObjectMacro(mapper,
        "the label input's values span " << r[0] << " .. " << r[1] << "; at most " << MaximumLabels
        << " consecutive integer labels are supported");
      return false;
    }
    haveTable = LabelTable(property, first, last, channel.Table, channel.TableRange);
    channel.Nearest = true;
  }
  else if (property)
  {
    haveTable = Table(property, channel.Table, channel.TableRange);
  }
  if (!haveTable)
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input (port " << port
      << ") has no transfer functions: call SetInputProperty(" << port
      << ", property) with a colour and a scalar opacity function");
    return false;
  }
  channel.UnitDistance = static_cast<float>(property->GetScalarOpacityUnitDistance(0));
  if (port == Scene::MRI || port == Scene::CT)
  {
    // Used by the iso-surface and first-hit modes and by PickFirstHit.
    // vtkVolumeProperty always has at least one iso value (0 by default).
    channel.IsoValue = static_cast<float>(property->GetIsoSurfaceValues()->GetValue(0));
  }
  if (scene.BlendMode == Scene::Composite && port != Scene::Label)
  {
    // HasGradientOpacity before GetGradientOpacity: the getter creates a
    // default (constant 1) function when none was set.
    channel.GradientOpacity =
      property->HasGradientOpacity(0) && !property->GetDisableGradientOpacity(0);
    if (channel.GradientOpacity)
    {
      GradientTable(property->GetGradientOpacity(0), channel.GradientTable, channel.GradientRange);
    }
    channel.Shade = property->GetShade(0) != 0;
    channel.Lighting = glm::vec4(property->GetAmbient(0), property->GetDiffuse(0),
      property->GetSpecular(0), property->GetSpecularPower(0));
  }

  // Values as float, converted again only when the image changes.
  if (this->ValuesImage[port] != image || this->ValuesTime[port] < image->GetMTime() ||
    this->Values[port].size() != static_cast<size_t>(image->GetNumberOfPoints()))
  {
    this->Values[port].resize(image->GetNumberOfPoints());
    switch (scalars->GetDataType())
    {
      vtkTemplateMacro(ToFloat(static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)),
        image->GetNumberOfPoints(), this->Values[port].data()));
      default:
        vtkErrorWithObjectMacro(mapper,
          "the " << PortLabels[port] << " input has scalar type " << scalars->GetDataTypeAsString()
          << ", which cannot be read");
        return false;
    }
    this->ValuesImage[port] = image;
    this->ValuesTime[port] = image->GetMTime();
  }
  channel.Values = this->Values[port].data();
  channel.ValuesTime = this->ValuesTime[port];
  channel.Dimensions = glm::ivec3(dims[0], dims[1], dims[2]);

  // Continuous index (from the extent's first voxel) -> world.
  vtkNew<vtkMatrix4x4> indexToWorld;
  indexToWorld->DeepCopy(image->GetIndexToPhysicalMatrix());
  const int* extent = image->GetExtent();
  vtkNew<vtkMatrix4x4> shift;
  for (int axis = 0; axis < 3; ++axis)
  {
    shift->SetElement(axis, 3, extent[2 * axis]);
  }
  vtkMatrix4x4::Multiply4x4(indexToWorld, shift, indexToWorld);
  if (vtkMatrix4x4* m = mapper->GetInputTransform(port))
  {
    vtkMatrix4x4::Multiply4x4(m, indexToWorld, indexToWorld);
  }
  vtkMatrix4x4::Multiply4x4(volume->GetMatrix(), indexToWorld, indexToWorld);
  if (std::abs(indexToWorld->Determinant()) < 1e-30)
  {
    vtkErrorWithObjectMacro(mapper,
      "the " << PortLabels[port] << " input's index-to-world matrix is singular "
      << "(check its direction matrix and transform)");
    return false;
  }
  vtkNew<vtkMatrix4x4> worldToIndex;
  vtkMatrix4x4::Invert(indexToWorld, worldToIndex);
  channel.WorldToIndex = ToGLM(worldToIndex);
  channel.Present = true;
  return true;
}

} // namespace multivolume
} // namespace dbs
