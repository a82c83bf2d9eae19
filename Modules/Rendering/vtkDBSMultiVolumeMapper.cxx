#include "vtkDBSMultiVolumeMapper.h"

#include "vtkDBSMultiVolumeScene.h"
#include "vtkDBSMultiVolumeShaders.h" // generated from Resources/Shaders at build time

#include "vtkAlgorithm.h"
#include "vtkAlgorithmOutput.h"
#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkContourValues.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkObjectFactory.h"
#include "vtkOpenGLQuadHelper.h"
#include "vtkOpenGLRenderWindow.h"
#include "vtkOpenGLShaderCache.h"
#include "vtkOpenGLState.h"
#include "vtkOpenGLVertexArrayObject.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPlane.h"
#include "vtkPlaneCollection.h"
#include "vtkPointData.h"
#include "vtkRenderer.h"
#include "vtkShaderProgram.h"
#include "vtkSmartPointer.h"
#include "vtkTextureObject.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtk_glew.h"

#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <map>
#include <sstream>

vtkStandardNewMacro(vtkDBSMultiVolumeMapper);

namespace
{
constexpr int NumberOfPorts = 3;
constexpr int TableSize = 1024;
const char* const PortNames[NumberOfPorts] = { "mri", "ct", "field" };
const char* const PortLabels[NumberOfPorts] = { "MRI", "CT", "field" };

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

/// The parts file split at its "//@part NAME" lines.
const std::map<std::string, std::string>& Parts()
{
  static const std::map<std::string, std::string> parts = [] {
    std::map<std::string, std::string> result;
    std::istringstream in(vtkDBSMultiVolumeParts);
    std::string line, name, body;
    while (std::getline(in, line))
    {
      if (line.rfind("//@part ", 0) == 0)
      {
        if (!name.empty())
        {
          result[name] = body;
        }
        name = line.substr(8);
        body.clear();
      }
      else if (!name.empty())
      {
        body += line + "\n";
      }
    }
    if (!name.empty())
    {
      result[name] = body;
    }
    return result;
  }();
  return parts;
}

std::string ReplaceAll(std::string text, const std::string& from, const std::string& to)
{
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
  {
    text.replace(at, from.size(), to);
  }
  return text;
}

std::string Part(const std::string& name, const std::string& channel = std::string(),
  int index = 0, int count = 0)
{
  std::string text = Parts().at(name);
  // Blank lines between parts are not code: trim them.
  while (!text.empty() && text.back() == '\n' && text.size() > 1 && text[text.size() - 2] == '\n')
  {
    text.pop_back();
  }
  text = ReplaceAll(text, "{{C}}", channel);
  text = ReplaceAll(text, "{{I}}", std::to_string(index));
  return ReplaceAll(text, "{{N}}", std::to_string(count));
}
} // namespace

struct vtkDBSMultiVolumeMapper::Internals
{
  vtkSmartPointer<vtkVolumeProperty> Properties[NumberOfPorts];
  vtkSmartPointer<vtkMatrix4x4> Transforms[NumberOfPorts];
  std::vector<float> Values[NumberOfPorts];
  vtkMTimeType ValuesTime[NumberOfPorts] = { 0, 0, 0 };
  vtkImageData* ValuesImage[NumberOfPorts] = { nullptr, nullptr, nullptr };
  vtkSmartPointer<vtkTextureObject> Volumes[NumberOfPorts];
  vtkMTimeType VolumeUploadTime[NumberOfPorts] = { 0, 0, 0 };
  vtkSmartPointer<vtkTextureObject> Tables[NumberOfPorts + 1];
  vtkSmartPointer<vtkTextureObject> Depth;
  std::unique_ptr<vtkOpenGLQuadHelper> Quad;
  std::vector<vtkDBSMultiVolumeCorridor> Corridors;
  struct Blob
  {
    glm::vec3 Centre;
    glm::vec3 Axis;
    float Along, Across;
  };
  std::vector<Blob> Blobs;
  vtkSmartPointer<vtkVolumeProperty> FieldProperty;
  double Bounds[6];
};

vtkDBSMultiVolumeMapper::vtkDBSMultiVolumeMapper()
  : Internal(new Internals)
{
  this->SetNumberOfInputPorts(NumberOfPorts);
  this->BlendMode = vtkVolumeMapper::COMPOSITE_BLEND;
}

vtkDBSMultiVolumeMapper::~vtkDBSMultiVolumeMapper() = default;

int vtkDBSMultiVolumeMapper::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  // Every input is optional: an MRI-only, CT-only or fused scene.
  info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  (void)port;
  return 1;
}

void vtkDBSMultiVolumeMapper::SetMRIInputData(vtkImageData* image)
{
  this->SetInputDataObject(MRIPort, image);
}
void vtkDBSMultiVolumeMapper::SetMRIInputConnection(vtkAlgorithmOutput* output)
{
  this->SetInputConnection(MRIPort, output);
}
void vtkDBSMultiVolumeMapper::SetCTInputData(vtkImageData* image)
{
  this->SetInputDataObject(CTPort, image);
}
void vtkDBSMultiVolumeMapper::SetCTInputConnection(vtkAlgorithmOutput* output)
{
  this->SetInputConnection(CTPort, output);
}
void vtkDBSMultiVolumeMapper::SetFieldInputData(vtkImageData* image)
{
  this->SetInputDataObject(FieldPort, image);
}
void vtkDBSMultiVolumeMapper::SetFieldInputConnection(vtkAlgorithmOutput* output)
{
  this->SetInputConnection(FieldPort, output);
}

vtkImageData* vtkDBSMultiVolumeMapper::GetInputImage(int port)
{
  if (port < 0 || port >= NumberOfPorts || this->GetNumberOfInputConnections(port) == 0)
  {
    return nullptr;
  }
  return vtkImageData::SafeDownCast(this->GetInputDataObject(port, 0));
}

void vtkDBSMultiVolumeMapper::SetInputProperty(int port, vtkVolumeProperty* property)
{
  if (port < 0 || port >= NumberOfPorts)
  {
    vtkErrorMacro("SetInputProperty: port " << port << " is not 0 (MRI), 1 (CT) or 2 (field)");
    return;
  }
  this->Internal->Properties[port] = property;
  this->Modified();
}

vtkVolumeProperty* vtkDBSMultiVolumeMapper::GetInputProperty(int port)
{
  return port >= 0 && port < NumberOfPorts ? this->Internal->Properties[port].Get() : nullptr;
}

void vtkDBSMultiVolumeMapper::SetInputTransform(int port, vtkMatrix4x4* matrix)
{
  if (port < 0 || port >= NumberOfPorts)
  {
    vtkErrorMacro("SetInputTransform: port " << port << " is not 0 (MRI), 1 (CT) or 2 (field)");
    return;
  }
  this->Internal->Transforms[port] = matrix;
  this->Modified();
}

vtkMatrix4x4* vtkDBSMultiVolumeMapper::GetInputTransform(int port)
{
  return port >= 0 && port < NumberOfPorts ? this->Internal->Transforms[port].Get() : nullptr;
}

void vtkDBSMultiVolumeMapper::AddLeadCorridor(
  const double entry[3], const double target[3], double radius)
{
  if (!(radius > 0.0) || !std::isfinite(radius))
  {
    vtkErrorMacro("AddLeadCorridor: radius " << radius << " mm must be positive and finite");
    return;
  }
  vtkDBSMultiVolumeCorridor corridor;
  corridor.A = glm::vec3(entry[0], entry[1], entry[2]);
  corridor.B = glm::vec3(target[0], target[1], target[2]);
  corridor.Radius = static_cast<float>(radius);
  this->Internal->Corridors.push_back(corridor);
  this->Modified();
}

void vtkDBSMultiVolumeMapper::RemoveAllLeadCorridors()
{
  this->Internal->Corridors.clear();
  this->Modified();
}

int vtkDBSMultiVolumeMapper::GetNumberOfLeadCorridors() const
{
  return static_cast<int>(this->Internal->Corridors.size());
}

void vtkDBSMultiVolumeMapper::AddFieldSphere(const double centre[3], double radius)
{
  const double axis[3] = { 0.0, 0.0, 1.0 };
  this->AddFieldEllipsoid(centre, axis, radius, radius);
}

void vtkDBSMultiVolumeMapper::AddFieldEllipsoid(
  const double centre[3], const double axis[3], double radiusAlong, double radiusAcross)
{
  const glm::vec3 a(axis[0], axis[1], axis[2]);
  if (!(radiusAlong > 0.0) || !(radiusAcross > 0.0) || !std::isfinite(radiusAlong) ||
    !std::isfinite(radiusAcross) || !(glm::length(a) > 0.0f))
  {
    vtkErrorMacro("AddFieldEllipsoid: radii (" << radiusAlong << ", " << radiusAcross
                                               << ") mm must be positive and the axis non-zero");
    return;
  }
  this->Internal->Blobs.push_back({ glm::vec3(centre[0], centre[1], centre[2]), glm::normalize(a),
    static_cast<float>(radiusAlong), static_cast<float>(radiusAcross) });
  this->Modified();
}

void vtkDBSMultiVolumeMapper::RemoveAllFields()
{
  this->Internal->Blobs.clear();
  this->Modified();
}

int vtkDBSMultiVolumeMapper::GetNumberOfFields() const
{
  return static_cast<int>(this->Internal->Blobs.size());
}

void vtkDBSMultiVolumeMapper::SetFieldProperty(vtkVolumeProperty* property)
{
  this->Internal->FieldProperty = property;
  this->Modified();
}

vtkVolumeProperty* vtkDBSMultiVolumeMapper::GetFieldProperty()
{
  return this->Internal->FieldProperty;
}

double* vtkDBSMultiVolumeMapper::GetBounds()
{
  // The union of the inputs' world boxes (each through its transform).
  double* b = this->Internal->Bounds;
  b[0] = b[2] = b[4] = VTK_DOUBLE_MAX;
  b[1] = b[3] = b[5] = -VTK_DOUBLE_MAX;
  bool any = false;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    if (this->GetNumberOfInputConnections(port) == 0)
    {
      continue;
    }
    this->GetInputAlgorithm(port, 0)->Update();
    vtkImageData* image = this->GetInputImage(port);
    if (!image || image->GetNumberOfPoints() == 0)
    {
      continue;
    }
    double local[6];
    image->GetBounds(local);
    for (int corner = 0; corner < 8; ++corner)
    {
      double p[4] = { local[corner & 1], local[2 + ((corner >> 1) & 1)],
        local[4 + ((corner >> 2) & 1)], 1.0 };
      if (vtkMatrix4x4* m = this->Internal->Transforms[port])
      {
        m->MultiplyPoint(p, p);
      }
      for (int axis = 0; axis < 3; ++axis)
      {
        b[2 * axis] = std::min(b[2 * axis], p[axis] / p[3]);
        b[2 * axis + 1] = std::max(b[2 * axis + 1], p[axis] / p[3]);
      }
    }
    any = true;
  }
  if (!any)
  {
    vtkMath::UninitializeBounds(b);
  }
  return b;
}

namespace
{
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
} // namespace

bool vtkDBSMultiVolumeMapper::BuildScene(
  vtkRenderer* renderer, vtkVolume* volume, double sampleDistance, vtkDBSMultiVolumeScene& scene)
{
  if (!renderer || !volume)
  {
    vtkErrorMacro("BuildScene: a renderer and a volume are needed");
    return false;
  }
  switch (this->BlendMode)
  {
    case vtkVolumeMapper::COMPOSITE_BLEND:
      scene.BlendMode = vtkDBSMultiVolumeScene::Composite;
      break;
    case vtkVolumeMapper::MAXIMUM_INTENSITY_BLEND:
      scene.BlendMode = vtkDBSMultiVolumeScene::Maximum;
      break;
    case vtkVolumeMapper::ISOSURFACE_BLEND:
      scene.BlendMode = vtkDBSMultiVolumeScene::IsoSurface;
      break;
    default:
      vtkErrorMacro("blend mode " << this->BlendMode
                                  << " is not supported: use composite (0), maximum intensity (1) "
                                     "or iso-surface (5)");
      return false;
  }
  scene.StepMM = static_cast<float>(sampleDistance);
  scene.BrainThreshold = static_cast<float>(this->BrainThreshold);
  scene.BoneThreshold = static_cast<float>(this->BoneThreshold);
  scene.Shading = glm::vec3(this->Shading[0], this->Shading[1], this->Shading[2]);
  scene.SpecularPower = static_cast<float>(this->SpecularPower);

  vtkMatrix4x4* propMatrix = volume->GetMatrix();
  bool anyInput = false;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    channel = vtkDBSMultiVolumeChannel();
    channel.Name = PortNames[port];
    if (this->GetNumberOfInputConnections(port) == 0)
    {
      continue;
    }
    this->GetInputAlgorithm(port, 0)->Update();
    vtkImageData* image = this->GetInputImage(port);
    if (!image)
    {
      vtkErrorMacro("the " << PortLabels[port] << " input (port " << port << ") is not a vtkImageData");
      return false;
    }
    int dims[3];
    image->GetDimensions(dims);
    if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
    {
      vtkErrorMacro("the " << PortLabels[port] << " input has dimensions " << dims[0] << " x "
                           << dims[1] << " x " << dims[2] << "; at least 2 voxels per axis are needed");
      return false;
    }
    vtkDataArray* scalars = image->GetPointData()->GetScalars();
    if (!scalars || scalars->GetNumberOfComponents() != 1)
    {
      vtkErrorMacro("the " << PortLabels[port] << " input needs single-component point scalars (has "
                           << (scalars ? scalars->GetNumberOfComponents() : 0) << " components)");
      return false;
    }
    const double* spacing = image->GetSpacing();
    if (!(spacing[0] > 0 && spacing[1] > 0 && spacing[2] > 0))
    {
      vtkErrorMacro("the " << PortLabels[port] << " input has spacing (" << spacing[0] << ", "
                           << spacing[1] << ", " << spacing[2] << "); it must be positive");
      return false;
    }
    vtkVolumeProperty* property = this->Internal->Properties[port];
    if (!property && port == MRIPort)
    {
      property = volume->GetProperty();
    }
    if (!property || !Table(property, channel.Table, channel.TableRange))
    {
      vtkErrorMacro("the " << PortLabels[port] << " input (port " << port
                           << ") has no transfer functions: call SetInputProperty(" << port
                           << ", property) with a colour and a scalar opacity function");
      return false;
    }
    channel.UnitDistance = static_cast<float>(property->GetScalarOpacityUnitDistance(0));
    if (scene.BlendMode == vtkDBSMultiVolumeScene::IsoSurface && port != FieldPort)
    {
      // vtkVolumeProperty always has at least one iso value (0 by default).
      channel.IsoValue = static_cast<float>(property->GetIsoSurfaceValues()->GetValue(0));
    }

    // Values as float, converted again only when the image changes.
    Internals& in = *this->Internal;
    if (in.ValuesImage[port] != image || in.ValuesTime[port] < image->GetMTime() ||
      in.Values[port].size() != static_cast<size_t>(image->GetNumberOfPoints()))
    {
      in.Values[port].resize(image->GetNumberOfPoints());
      switch (scalars->GetDataType())
      {
        vtkTemplateMacro(ToFloat(static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)),
          image->GetNumberOfPoints(), in.Values[port].data()));
        default:
          vtkErrorMacro("the " << PortLabels[port] << " input has scalar type "
                               << scalars->GetDataTypeAsString() << ", which cannot be read");
          return false;
      }
      in.ValuesImage[port] = image;
      in.ValuesTime[port] = image->GetMTime();
    }
    channel.Values = in.Values[port].data();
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
    if (vtkMatrix4x4* m = in.Transforms[port])
    {
      vtkMatrix4x4::Multiply4x4(m, indexToWorld, indexToWorld);
    }
    vtkMatrix4x4::Multiply4x4(propMatrix, indexToWorld, indexToWorld);
    if (std::abs(indexToWorld->Determinant()) < 1e-30)
    {
      vtkErrorMacro("the " << PortLabels[port] << " input's index-to-world matrix is singular "
                           << "(check its direction matrix and transform)");
      return false;
    }
    vtkNew<vtkMatrix4x4> worldToIndex;
    vtkMatrix4x4::Invert(indexToWorld, worldToIndex);
    channel.WorldToIndex = ToGLM(worldToIndex);
    channel.Present = true;
    anyInput = true;
  }
  if (!anyInput)
  {
    vtkErrorMacro("no input: set an MRI, CT or field volume");
    return false;
  }
  if (scene.BlendMode != vtkDBSMultiVolumeScene::Composite &&
    !scene.Channels[MRIPort].Present && !scene.Channels[CTPort].Present)
  {
    vtkErrorMacro("maximum intensity and iso-surface blends need an MRI or CT input");
    return false;
  }
  // A safety bound on the loop: twice the world box diagonal in steps.
  const double* world = this->GetBounds();
  const double diagonal = std::sqrt(std::pow(world[1] - world[0], 2) +
    std::pow(world[3] - world[2], 2) + std::pow(world[5] - world[4], 2));
  scene.MaximumSteps = static_cast<int>(std::min(1e6, 2.0 * diagonal / sampleDistance + 16.0));

  // Clipping planes: the mapper's vtkPlanes and the clip box.
  scene.ClipPlanes.clear();
  if (this->ClippingPlanes)
  {
    for (int i = 0; i < this->ClippingPlanes->GetNumberOfItems(); ++i)
    {
      vtkPlane* plane = this->ClippingPlanes->GetItem(i);
      double n[3], o[3];
      plane->GetNormal(n);
      plane->GetOrigin(o);
      if (vtkMath::Normalize(n) == 0.0)
      {
        vtkErrorMacro("clipping plane " << i << " has a zero normal");
        return false;
      }
      scene.ClipPlanes.emplace_back(n[0], n[1], n[2], -vtkMath::Dot(n, o));
    }
  }
  if (this->ClipBoxEnabled)
  {
    const double* b = this->ClipBox;
    scene.ClipPlanes.emplace_back(1, 0, 0, -b[0]);
    scene.ClipPlanes.emplace_back(-1, 0, 0, b[1]);
    scene.ClipPlanes.emplace_back(0, 1, 0, -b[2]);
    scene.ClipPlanes.emplace_back(0, -1, 0, b[3]);
    scene.ClipPlanes.emplace_back(0, 0, 1, -b[4]);
    scene.ClipPlanes.emplace_back(0, 0, -1, b[5]);
  }
  scene.Corridors.clear();
  if (this->BrainMode && scene.Channels[CTPort].Present)
  {
    scene.Corridors = this->Internal->Corridors;
  }
  scene.Blobs.clear();
  if (!this->Internal->Blobs.empty() && scene.BlendMode == vtkDBSMultiVolumeScene::Composite)
  {
    vtkVolumeProperty* property = this->Internal->FieldProperty;
    if (!property || !Table(property, scene.BlobTable, scene.BlobTableRange))
    {
      vtkErrorMacro("parametric fields need SetFieldProperty(property) with a colour and a scalar "
                    "opacity function of rho (rho = 1 on the field's surface)");
      return false;
    }
    scene.BlobUnitDistance = static_cast<float>(property->GetScalarOpacityUnitDistance(0));
    for (const auto& blob : this->Internal->Blobs)
    {
      // World -> unit sphere: translate to the centre, rotate the axis to z,
      // divide by the radii.
      glm::vec3 z = blob.Axis;
      glm::vec3 helper = std::abs(z.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
      glm::vec3 x = glm::normalize(glm::cross(helper, z));
      glm::vec3 y = glm::cross(z, x);
      glm::mat4 m(1.0f);
      for (int c = 0; c < 3; ++c)
      {
        m[c][0] = x[c] / blob.Across;
        m[c][1] = y[c] / blob.Across;
        m[c][2] = z[c] / blob.Along;
      }
      m[3] = glm::vec4(-glm::vec3(m * glm::vec4(blob.Centre, 0.0f)), 1.0f);
      scene.Blobs.push_back(m);
    }
  }

  vtkCamera* camera = renderer->GetActiveCamera();
  vtkMatrix4x4* worldToNDC =
    camera->GetCompositeProjectionTransformMatrix(renderer->GetTiledAspectRatio(), -1, 1);
  vtkNew<vtkMatrix4x4> ndcToWorld;
  vtkMatrix4x4::Invert(worldToNDC, ndcToWorld);
  scene.NDCToWorld = ToGLM(ndcToWorld);
  return true;
}

std::string vtkDBSMultiVolumeMapper::GenerateFragmentShader(const vtkDBSMultiVolumeScene& scene)
{
  std::string declarations, functions, rule, colour, rayRange, init, step, finish, clip;
  const bool mri = scene.Channels[vtkDBSMultiVolumeScene::MRI].Present;
  const bool ct = scene.Channels[vtkDBSMultiVolumeScene::CT].Present;
  const bool field = scene.Channels[vtkDBSMultiVolumeScene::Field].Present;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    declarations += Part("ChannelDeclarations", channel.Name);
    rayRange += Part("ChannelRayRange", channel.Name);
    if (port != vtkDBSMultiVolumeScene::Field)
    {
      colour += Part("ChannelColour", channel.Name, port + 1);
    }
  }
  if (mri || ct)
  {
    declarations += Part("RuleDeclarations");
  }
  if (mri)
  {
    rule += Part("RuleMRI");
  }
  if (ct)
  {
    std::string ctRule = Part("RuleCT");
    ctRule = ReplaceAll(ctRule, "{{CORRIDOR}}", scene.Corridors.empty() ? "" : " && !inCorridor(p)");
    rule += ctRule;
  }
  if (!scene.Corridors.empty())
  {
    const int n = static_cast<int>(scene.Corridors.size());
    declarations += Part("CorridorDeclarations", "", 0, n);
    functions += Part("CorridorFunctions", "", 0, n);
  }
  if (!scene.ClipPlanes.empty())
  {
    const int n = static_cast<int>(scene.ClipPlanes.size());
    declarations += Part("ClipDeclarations", "", 0, n);
    functions += Part("ClipFunctions", "", 0, n);
    clip = Part("Clip");
  }
  switch (scene.BlendMode)
  {
    case vtkDBSMultiVolumeScene::Composite:
    {
      declarations += Part("UnitDistanceDeclarations");
      std::string fieldParts;
      if (field)
      {
        fieldParts += Part("FieldVolumeStep");
      }
      if (!scene.Blobs.empty())
      {
        const int n = static_cast<int>(scene.Blobs.size());
        declarations += Part("BlobDeclarations", "", 0, n);
        fieldParts += Part("BlobStep", "", 0, n);
      }
      init = Part("CompositeInit");
      step = ReplaceAll(Part("CompositeStep"), "{{FIELD}}\n", fieldParts);
      finish = Part("CompositeFinish");
      break;
    }
    case vtkDBSMultiVolumeScene::Maximum:
      declarations += Part("TableRangeDeclarations");
      init = Part("MaximumInit");
      step = Part("MaximumStep");
      finish = Part("MaximumFinish");
      break;
    default:
    {
      declarations += Part("IsoDeclarations");
      std::string gradient;
      if (mri)
      {
        gradient += Part("IsoGradient", "mri", 1);
      }
      if (ct)
      {
        gradient += Part("IsoGradient", "ct", 2);
      }
      functions += ReplaceAll(Part("IsoFunctions"), "//DBS::IsoGradient\n", gradient);
      init = Part("IsoInit");
      step = Part("IsoStep");
      finish = Part("IsoFinish");
      break;
    }
  }
  std::string source = vtkDBSMultiVolumeFS;
  source = ReplaceAll(source, "//DBS::Declarations\n", declarations);
  source = ReplaceAll(source, "//DBS::Functions\n", functions);
  source = ReplaceAll(source, "//DBS::FusedRule\n", rule);
  source = ReplaceAll(source, "//DBS::ChannelColour\n", colour);
  source = ReplaceAll(source, "//DBS::RayRange\n", rayRange);
  source = ReplaceAll(source, "//DBS::BlendInit\n", init);
  source = ReplaceAll(source, "//DBS::Clip\n", clip);
  source = ReplaceAll(source, "//DBS::BlendStep\n", step);
  source = ReplaceAll(source, "//DBS::BlendFinish\n", finish);
  return source;
}

namespace
{
vtkTextureObject* TableTexture(vtkSmartPointer<vtkTextureObject>& texture,
  vtkOpenGLRenderWindow* window, const std::vector<glm::vec4>& table)
{
  if (!texture)
  {
    texture = vtkSmartPointer<vtkTextureObject>::New();
  }
  texture->SetContext(window);
  texture->SetWrapS(vtkTextureObject::ClampToEdge);
  texture->SetWrapT(vtkTextureObject::ClampToEdge);
  texture->SetMinificationFilter(vtkTextureObject::Linear);
  texture->SetMagnificationFilter(vtkTextureObject::Linear);
  texture->Create2DFromRaw(static_cast<unsigned int>(table.size()), 1, 4, VTK_FLOAT,
    const_cast<float*>(glm::value_ptr(table[0])));
  return texture;
}
} // namespace

void vtkDBSMultiVolumeMapper::Render(vtkRenderer* renderer, vtkVolume* volume)
{
  this->LastRenderSucceeded = false;
  auto* window = vtkOpenGLRenderWindow::SafeDownCast(renderer->GetRenderWindow());
  if (!window)
  {
    vtkErrorMacro("Render needs an OpenGL render window (vtkOpenGLRenderWindow)");
    return;
  }
  const bool interactive = window->GetDesiredUpdateRate() >= 1.0;
  vtkDBSMultiVolumeScene scene;
  if (!this->BuildScene(renderer, volume,
        interactive ? std::max(this->InteractiveSampleDistance, this->SampleDistance)
                    : this->SampleDistance,
        scene))
  {
    return;
  }
  Internals& in = *this->Internal;
  window->MakeCurrent();

  // Volumes as float 3D textures, uploaded again only when the data changed.
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    if (!in.Volumes[port] || in.VolumeUploadTime[port] < in.ValuesTime[port] ||
      in.Volumes[port]->GetContext() != window)
    {
      in.Volumes[port] = vtkSmartPointer<vtkTextureObject>::New();
      vtkTextureObject* texture = in.Volumes[port];
      texture->SetContext(window);
      texture->SetWrapS(vtkTextureObject::ClampToEdge);
      texture->SetWrapT(vtkTextureObject::ClampToEdge);
      texture->SetWrapR(vtkTextureObject::ClampToEdge);
      texture->SetMinificationFilter(vtkTextureObject::Linear);
      texture->SetMagnificationFilter(vtkTextureObject::Linear);
      if (!texture->Create3DFromRaw(channel.Dimensions.x, channel.Dimensions.y,
            channel.Dimensions.z, 1, VTK_FLOAT, const_cast<float*>(channel.Values)))
      {
        vtkErrorMacro("this OpenGL context cannot hold the " << PortLabels[port] << " volume ("
                                                             << channel.Dimensions.x << " x "
                                                             << channel.Dimensions.y << " x "
                                                             << channel.Dimensions.z
                                                             << " float 3D texture)");
        in.Volumes[port] = nullptr;
        return;
      }
      in.VolumeUploadTime[port] = in.ValuesTime[port];
    }
    TableTexture(in.Tables[port], window, channel.Table);
  }
  if (!scene.Blobs.empty())
  {
    TableTexture(in.Tables[NumberOfPorts], window, scene.BlobTable);
  }

  // The depth of the opaque geometry drawn so far.
  int size[2], origin[2];
  renderer->GetTiledSizeAndOrigin(size, size + 1, origin, origin + 1);
  if (!in.Depth || in.Depth->GetContext() != window ||
    static_cast<int>(in.Depth->GetWidth()) != size[0] ||
    static_cast<int>(in.Depth->GetHeight()) != size[1])
  {
    in.Depth = vtkSmartPointer<vtkTextureObject>::New();
    in.Depth->SetContext(window);
    in.Depth->SetWrapS(vtkTextureObject::ClampToEdge);
    in.Depth->SetWrapT(vtkTextureObject::ClampToEdge);
    in.Depth->SetMinificationFilter(vtkTextureObject::Nearest);
    in.Depth->SetMagnificationFilter(vtkTextureObject::Nearest);
    if (!in.Depth->AllocateDepth(size[0], size[1], vtkTextureObject::Float32))
    {
      vtkErrorMacro("this OpenGL context cannot allocate a " << size[0] << " x " << size[1]
                                                             << " depth texture");
      in.Depth = nullptr;
      return;
    }
  }
  in.Depth->Activate();
  in.Depth->CopyFromFrameBuffer(origin[0], origin[1], 0, 0, size[0], size[1]);

  // The program, generated again only when the scene's shader text changes.
  const std::string source = GenerateFragmentShader(scene);
  if (!in.Quad || source != this->LastFragmentShader)
  {
    in.Quad.reset(new vtkOpenGLQuadHelper(window, nullptr, source.c_str(), ""));
    ++this->ShaderBuildCount;
    this->LastFragmentShader = source;
  }
  else
  {
    window->GetShaderCache()->ReadyShaderProgram(in.Quad->Program);
  }
  vtkShaderProgram* program = in.Quad->Program;
  if (!program || !program->GetCompiled())
  {
    vtkErrorMacro("the generated ray-casting shader does not compile or link in this OpenGL "
                  "context (see the shader log above); nothing was drawn");
    in.Depth->Deactivate();
    in.Quad.reset();
    return;
  }
  in.Quad->VAO->Bind();

  auto setInt = [program](const char* name, int v) {
    if (program->IsUniformUsed(name))
      program->SetUniformi(name, v);
  };
  auto setFloat = [program](const char* name, float v) {
    if (program->IsUniformUsed(name))
      program->SetUniformf(name, v);
  };
  auto setVec2 = [program](const char* name, glm::vec2 v) {
    if (program->IsUniformUsed(name))
      program->SetUniform2f(name, glm::value_ptr(v));
  };
  auto setVec3 = [program](const std::string& name, glm::vec3 v) {
    if (program->IsUniformUsed(name.c_str()))
      program->SetUniform3f(name.c_str(), glm::value_ptr(v));
  };
  auto setMat4 = [program](const std::string& name, glm::mat4 m) {
    if (program->IsUniformUsed(name.c_str()))
      program->SetUniformMatrix4x4(name.c_str(), glm::value_ptr(m));
  };
  setMat4("ndcToWorld", scene.NDCToWorld);
  setFloat("stepMM", scene.StepMM);
  setInt("maximumSteps", scene.MaximumSteps);
  setInt("depthTexture", in.Depth->GetTextureUnit());
  setFloat("brainThreshold", scene.BrainThreshold);
  setFloat("boneThreshold", scene.BoneThreshold);
  std::vector<vtkTextureObject*> active;
  glm::vec3 ranges[2] = { glm::vec3(0, 1, 2), glm::vec3(0, 1, 2) };
  glm::vec2 units(1.0f), iso(0.0f);
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    const std::string name = channel.Name;
    in.Volumes[port]->Activate();
    in.Tables[port]->Activate();
    active.push_back(in.Volumes[port]);
    active.push_back(in.Tables[port]);
    setInt((name + "Volume").c_str(), in.Volumes[port]->GetTextureUnit());
    setInt((name + "Table").c_str(), in.Tables[port]->GetTextureUnit());
    setMat4(name + "WorldToIndex", channel.WorldToIndex);
    setVec3(name + "Dims", glm::vec3(channel.Dimensions));
    const glm::vec3 range(channel.TableRange, static_cast<float>(channel.Table.size()));
    setVec3(name + "TableRange", range);
    setFloat((name + "UnitDistance").c_str(), channel.UnitDistance);
    if (port < 2)
    {
      ranges[port] = range;
      units[port] = channel.UnitDistance;
      iso[port] = channel.IsoValue;
    }
  }
  setVec2("unitDistance", units);
  setVec2("isoValues", iso);
  if (program->IsUniformUsed("tableRanges"))
  {
    program->SetUniform3fv("tableRanges", 2, reinterpret_cast<const float(*)[3]>(ranges));
  }
  if (program->IsUniformUsed("shading"))
  {
    const float shading[4] = { scene.Shading.x, scene.Shading.y, scene.Shading.z,
      scene.SpecularPower };
    program->SetUniform4f("shading", shading);
  }
  if (!scene.ClipPlanes.empty() && program->IsUniformUsed("clipPlanes"))
  {
    program->SetUniform4fv("clipPlanes", static_cast<int>(scene.ClipPlanes.size()),
      reinterpret_cast<const float(*)[4]>(scene.ClipPlanes.data()));
  }
  if (!scene.Corridors.empty())
  {
    std::vector<glm::vec3> a, b;
    std::vector<float> r;
    for (const auto& c : scene.Corridors)
    {
      a.push_back(c.A);
      b.push_back(c.B);
      r.push_back(c.Radius);
    }
    const int n = static_cast<int>(r.size());
    if (program->IsUniformUsed("corridorA"))
      program->SetUniform3fv("corridorA", n, reinterpret_cast<const float(*)[3]>(a.data()));
    if (program->IsUniformUsed("corridorB"))
      program->SetUniform3fv("corridorB", n, reinterpret_cast<const float(*)[3]>(b.data()));
    if (program->IsUniformUsed("corridorRadius"))
      program->SetUniform1fv("corridorRadius", n, r.data());
  }
  if (!scene.Blobs.empty())
  {
    vtkTextureObject* table = in.Tables[NumberOfPorts];
    table->Activate();
    active.push_back(table);
    setInt("blobTable", table->GetTextureUnit());
    setVec3("blobTableRange",
      glm::vec3(scene.BlobTableRange, static_cast<float>(scene.BlobTable.size())));
    setFloat("blobUnitDistance", scene.BlobUnitDistance);
    if (program->IsUniformUsed("blobWorldToUnit"))
      program->SetUniformMatrix4x4v("blobWorldToUnit", static_cast<int>(scene.Blobs.size()),
        const_cast<float*>(glm::value_ptr(scene.Blobs[0])));
  }

  // Premultiplied colour over the frame; the leads' depth stays as drawn.
  vtkOpenGLState* state = window->GetState();
  vtkOpenGLState::ScopedglEnableDisable blendSaved(state, GL_BLEND);
  vtkOpenGLState::ScopedglEnableDisable depthSaved(state, GL_DEPTH_TEST);
  vtkOpenGLState::ScopedglBlendFuncSeparate blendFunctionSaved(state);
  vtkOpenGLState::ScopedglDepthMask depthMaskSaved(state);
  state->vtkglEnable(GL_BLEND);
  state->vtkglBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  state->vtkglDisable(GL_DEPTH_TEST);
  state->vtkglDepthMask(GL_FALSE);
  in.Quad->Render();
  for (vtkTextureObject* texture : active)
  {
    texture->Deactivate();
  }
  in.Depth->Deactivate();
  this->LastRenderSucceeded = true;
}

void vtkDBSMultiVolumeMapper::ReleaseGraphicsResources(vtkWindow* window)
{
  Internals& in = *this->Internal;
  for (auto& texture : in.Volumes)
  {
    if (texture)
      texture->ReleaseGraphicsResources(window);
    texture = nullptr;
  }
  for (auto& texture : in.Tables)
  {
    if (texture)
      texture->ReleaseGraphicsResources(window);
    texture = nullptr;
  }
  if (in.Depth)
  {
    in.Depth->ReleaseGraphicsResources(window);
    in.Depth = nullptr;
  }
  if (in.Quad)
  {
    in.Quad->ReleaseGraphicsResources(window);
    in.Quad.reset();
  }
  this->LastFragmentShader.clear();
}

void vtkDBSMultiVolumeMapper::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "BrainThreshold: " << this->BrainThreshold << "\n";
  os << indent << "BoneThreshold: " << this->BoneThreshold << "\n";
  os << indent << "SampleDistance: " << this->SampleDistance << " mm\n";
  os << indent << "InteractiveSampleDistance: " << this->InteractiveSampleDistance << " mm\n";
  os << indent << "BrainMode: " << (this->BrainMode ? "on" : "off") << "\n";
  os << indent << "LeadCorridors: " << this->Internal->Corridors.size() << "\n";
  os << indent << "Fields: " << this->Internal->Blobs.size() << "\n";
  os << indent << "ClipBoxEnabled: " << (this->ClipBoxEnabled ? "on" : "off") << "\n";
  os << indent << "ShaderBuildCount: " << this->ShaderBuildCount << "\n";
  os << indent << "LastRenderSucceeded: " << (this->LastRenderSucceeded ? "yes" : "no") << "\n";
}
