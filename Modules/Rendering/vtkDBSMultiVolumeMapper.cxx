#include "vtkDBSMultiVolumeMapper.h"

#include "vtkDBSMultiVolumeReferenceRenderer.h"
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
#include "vtkSMPTools.h"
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
constexpr int NumberOfPorts = 4;
constexpr int TableSize = 1024;
// A label table has one texel per integer label; this bounds its width.
constexpr int MaximumLabels = 4096;
const char* const PortNames[NumberOfPorts] = { "mri", "ct", "field", "label" };
const char* const PortLabels[NumberOfPorts] = { "MRI", "CT", "field", "label" };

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
  vtkMTimeType ValuesTime[NumberOfPorts] = { 0, 0, 0, 0 };
  vtkImageData* ValuesImage[NumberOfPorts] = { nullptr, nullptr, nullptr, nullptr };
  vtkSmartPointer<vtkTextureObject> Volumes[NumberOfPorts];
  vtkMTimeType VolumeUploadTime[NumberOfPorts] = { 0, 0, 0, 0 };
  vtkSmartPointer<vtkTextureObject> Tables[NumberOfPorts + 1]; // the last: parametric fields
  vtkSmartPointer<vtkTextureObject> GradientTables[NumberOfPorts]; // MRI, CT, field
  vtkSmartPointer<vtkTextureObject> SkipGrid;
  // The occupancy grid is rebuilt only when what it depends on changes
  // (data, tables, thresholds, geometry, parametric fields, block size).
  std::vector<double> SkipKey;
  vtkDBSMultiVolumeScene SkipCache; // its Skip* members only
  int SkipVersion = 0;
  int SkipGridVersion = -1;
  // Empty-space skipping: value range of each block of SkipBlockSize voxels.
  std::vector<glm::vec2> BlockRanges[NumberOfPorts];
  glm::ivec3 Blocks[NumberOfPorts];
  int BlockSize[NumberOfPorts] = { 0, 0, 0, 0 };
  vtkMTimeType BlockTime[NumberOfPorts] = { 0, 0, 0, 0 };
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
void vtkDBSMultiVolumeMapper::SetLabelInputData(vtkImageData* image)
{
  this->SetInputDataObject(LabelPort, image);
}
void vtkDBSMultiVolumeMapper::SetLabelInputConnection(vtkAlgorithmOutput* output)
{
  this->SetInputConnection(LabelPort, output);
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
    vtkErrorMacro("SetInputProperty: port " << port << " is not 0 (MRI), 1 (CT), 2 (field) or 3 (label)");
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
    vtkErrorMacro("SetInputTransform: port " << port << " is not 0 (MRI), 1 (CT), 2 (field) or 3 (label)");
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
void MarkBox(vtkDBSMultiVolumeScene& scene, glm::vec3 lo, glm::vec3 hi)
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
    case FIRST_HIT_POINT_BLEND:
      scene.BlendMode = vtkDBSMultiVolumeScene::FirstHitPoint;
      break;
    case FIRST_HIT_NORMAL_BLEND:
      scene.BlendMode = vtkDBSMultiVolumeScene::FirstHitNormal;
      break;
    default:
      vtkErrorMacro("blend mode " << this->BlendMode
                                  << " is not supported: use composite (0), maximum intensity (1), "
                                     "iso-surface (5), first-hit point (16) or first-hit normal (17)");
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
    if (port == LabelPort && scene.BlendMode != vtkDBSMultiVolumeScene::Composite)
    {
      continue; // labels are composited only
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
    bool haveTable = false;
    if (property && port == LabelPort)
    {
      // Labels are integers: one entry per label over the image's finite
      // range (NaN voxels read as the lowest float: no label, transparent).
      double r[2];
      scalars->GetFiniteRange(r, 0);
      const double first = std::floor(r[0] + 0.5), last = std::floor(r[1] + 0.5);
      if (!std::isfinite(first) || !std::isfinite(last) || last - first + 1 > MaximumLabels)
      {
        vtkErrorMacro("the label input's values span " << r[0] << " .. " << r[1]
                                                       << "; at most " << MaximumLabels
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
      vtkErrorMacro("the " << PortLabels[port] << " input (port " << port
                           << ") has no transfer functions: call SetInputProperty(" << port
                           << ", property) with a colour and a scalar opacity function");
      return false;
    }
    channel.UnitDistance = static_cast<float>(property->GetScalarOpacityUnitDistance(0));
    if (port == MRIPort || port == CTPort)
    {
      // Used by the iso-surface and first-hit modes and by PickFirstHit.
      // vtkVolumeProperty always has at least one iso value (0 by default).
      channel.IsoValue = static_cast<float>(property->GetIsoSurfaceValues()->GetValue(0));
    }
    if (scene.BlendMode == vtkDBSMultiVolumeScene::Composite && port != LabelPort)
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
    vtkErrorMacro("maximum intensity, iso-surface and first-hit blends need an MRI or CT input");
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

  scene.Skipping = this->EmptySpaceSkipping && scene.BlendMode == vtkDBSMultiVolumeScene::Composite;
  if (scene.Skipping)
  {
    this->BuildOccupancy(scene);
  }

  vtkCamera* camera = renderer->GetActiveCamera();
  vtkMatrix4x4* worldToNDC =
    camera->GetCompositeProjectionTransformMatrix(renderer->GetTiledAspectRatio(), -1, 1);
  vtkNew<vtkMatrix4x4> ndcToWorld;
  vtkMatrix4x4::Invert(worldToNDC, ndcToWorld);
  scene.NDCToWorld = ToGLM(ndcToWorld);
  return true;
}

void vtkDBSMultiVolumeMapper::BuildOccupancy(vtkDBSMultiVolumeScene& scene)
{
  Internals& in = *this->Internal;
  const int b = this->SkipBlockSize;
  std::vector<double> key{ static_cast<double>(b), scene.BrainThreshold, scene.BoneThreshold,
    scene.BoundsMin.x, scene.BoundsMin.y, scene.BoundsMin.z, scene.BoundsMax.x, scene.BoundsMax.y,
    scene.BoundsMax.z, scene.BlobTableRange.y };
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    key.push_back(channel.Present ? static_cast<double>(in.ValuesTime[port]) : -1.0);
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
  if (key == in.SkipKey)
  {
    scene.SkipOrigin = in.SkipCache.SkipOrigin;
    scene.SkipCell = in.SkipCache.SkipCell;
    scene.SkipDims = in.SkipCache.SkipDims;
    scene.SkipOccupancy = in.SkipCache.SkipOccupancy;
    return;
  }
  // Cells of b voxels of the finest input, at most 128 per axis.
  float finest = FLT_MAX;
  for (const vtkDBSMultiVolumeChannel& channel : scene.Channels)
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
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    if (in.BlockSize[port] != b || in.BlockTime[port] != in.ValuesTime[port] ||
      in.BlockRanges[port].empty())
    {
      ComputeBlockRanges(channel.Values, channel.Dimensions, b, in.BlockRanges[port], in.Blocks[port]);
      in.BlockSize[port] = b;
      in.BlockTime[port] = in.ValuesTime[port];
    }
    const glm::mat4 indexToWorld = glm::inverse(channel.WorldToIndex);
    const glm::ivec3 blocks = in.Blocks[port];
    for (int bz = 0; bz < blocks.z; ++bz)
    {
      for (int by = 0; by < blocks.y; ++by)
      {
        for (int bx = 0; bx < blocks.x; ++bx)
        {
          glm::vec2 r = in.BlockRanges[port][(static_cast<size_t>(bz) * blocks.y + by) * blocks.x + bx];
          bool opaque = false;
          switch (port)
          {
            case MRIPort: // contributes only above the brain threshold
              opaque = r.y > scene.BrainThreshold &&
                AnyOpacity(channel.Table, channel.TableRange, std::max(r.x, scene.BrainThreshold), r.y);
              break;
            case CTPort: // only bone (corridors only remove)
              opaque = r.y >= scene.BoneThreshold &&
                AnyOpacity(channel.Table, channel.TableRange, std::max(r.x, scene.BoneThreshold), r.y);
              break;
            case LabelPort:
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
  in.SkipKey = std::move(key);
  in.SkipCache.SkipOrigin = scene.SkipOrigin;
  in.SkipCache.SkipCell = scene.SkipCell;
  in.SkipCache.SkipDims = scene.SkipDims;
  in.SkipCache.SkipOccupancy = scene.SkipOccupancy;
  ++in.SkipVersion;
}

std::string vtkDBSMultiVolumeMapper::GenerateFragmentShader(const vtkDBSMultiVolumeScene& scene)
{
  std::string declarations, functions, rule, colour, rayRange, init, step, finish, clip, skip;
  const bool mri = scene.Channels[vtkDBSMultiVolumeScene::MRI].Present;
  const bool ct = scene.Channels[vtkDBSMultiVolumeScene::CT].Present;
  const bool field = scene.Channels[vtkDBSMultiVolumeScene::Field].Present;
  const bool label = scene.Channels[vtkDBSMultiVolumeScene::Label].Present;
  const bool needsNormal = scene.BlendMode == vtkDBSMultiVolumeScene::IsoSurface ||
    scene.BlendMode == vtkDBSMultiVolumeScene::FirstHitNormal;
  std::string lighting; // composite: gradient opacity and shading of the inputs that use them
  bool anyShade = false;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const vtkDBSMultiVolumeChannel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    declarations += Part("ChannelDeclarations", channel.Name);
    rayRange += Part("ChannelRayRange", channel.Name);
    if (port == vtkDBSMultiVolumeScene::MRI || port == vtkDBSMultiVolumeScene::CT)
    {
      colour += Part("ChannelColour", channel.Name, port + 1);
      const bool light = channel.GradientOpacity || channel.Shade;
      if (needsNormal || light)
      {
        functions += Part("ChannelGradient", channel.Name);
      }
      if (light)
      {
        declarations += Part("LightingDeclarations", channel.Name);
        std::string part = Part("ChannelLighting", channel.Name, port + 1);
        part = ReplaceAll(part, "{{GO}}",
          channel.GradientOpacity ? Part("GradientOpacityStep", channel.Name) : "");
        part = ReplaceAll(part, "{{SHADE}}", channel.Shade ? Part("ShadeStep", channel.Name) : "");
        lighting += part;
        anyShade = anyShade || channel.Shade;
      }
    }
  }
  std::string fieldLighting;
  const vtkDBSMultiVolumeChannel& fieldChannel = scene.Channels[vtkDBSMultiVolumeScene::Field];
  if (field && (fieldChannel.GradientOpacity || fieldChannel.Shade))
  {
    functions += Part("ChannelGradient", "field");
    declarations += Part("LightingDeclarations", "field");
    fieldLighting = Part("FieldLighting");
    fieldLighting = ReplaceAll(fieldLighting, "{{GO}}",
      fieldChannel.GradientOpacity ? Part("GradientOpacityStep", "field") : "");
    fieldLighting =
      ReplaceAll(fieldLighting, "{{SHADE}}", fieldChannel.Shade ? Part("ShadeStep", "field") : "");
    anyShade = anyShade || fieldChannel.Shade;
  }
  if (anyShade)
  {
    functions += Part("ShadeFunctions");
  }
  if (label)
  {
    functions += Part("LabelFunctions");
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
        fieldParts += ReplaceAll(Part("FieldVolumeStep"), "{{FIELDLIGHT}}\n", fieldLighting);
      }
      if (!scene.Blobs.empty())
      {
        const int n = static_cast<int>(scene.Blobs.size());
        declarations += Part("BlobDeclarations", "", 0, n);
        fieldParts += Part("BlobStep", "", 0, n);
      }
      // The label volume last, as in the CPU reference's fieldsOver.
      if (label)
      {
        fieldParts += Part("LabelStep");
      }
      if (scene.Skipping)
      {
        declarations += Part("SkipDeclarations");
        skip = Part("SkipStep");
      }
      init = Part("CompositeInit");
      step = ReplaceAll(Part("CompositeStep"), "{{FIELD}}\n", fieldParts);
      step = ReplaceAll(step, "{{LIGHT}}\n", lighting);
      finish = Part("CompositeFinish");
      break;
    }
    case vtkDBSMultiVolumeScene::Maximum:
      declarations += Part("TableRangeDeclarations");
      init = Part("MaximumInit");
      step = Part("MaximumStep");
      finish = Part("MaximumFinish");
      break;
    case vtkDBSMultiVolumeScene::FirstHitPoint:
    case vtkDBSMultiVolumeScene::FirstHitNormal:
    {
      declarations += Part("FirstHitDeclarations");
      const bool normal = scene.BlendMode == vtkDBSMultiVolumeScene::FirstHitNormal;
      if (normal)
      {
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
      }
      init = Part("IsoInit");
      const char* output = normal ? "FirstHitNormalOutput" : "FirstHitPointOutput";
      if (normal && !scene.ClipPlanes.empty())
      {
        // A cut face's normal is its plane's: remember the last clipped sample.
        const int n = static_cast<int>(scene.ClipPlanes.size());
        functions += Part("ClipFaceFunctions", "", 0, n);
        init += Part("ClipFaceInit");
        clip = Part("ClipRemember");
        output = "FirstHitClipFaceOutput";
      }
      step = ReplaceAll(Part("FirstHitStep"), "{{OUTPUT}}", Part(output));
      finish = Part("IsoFinish");
      break;
    }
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
  source = ReplaceAll(source, "//DBS::Skip\n", skip);
  source = ReplaceAll(source, "//DBS::Clip\n", clip);
  source = ReplaceAll(source, "//DBS::BlendStep\n", step);
  source = ReplaceAll(source, "//DBS::BlendFinish\n", finish);
  return source;
}

namespace
{
vtkTextureObject* TableTexture(vtkSmartPointer<vtkTextureObject>& texture,
  vtkOpenGLRenderWindow* window, const std::vector<glm::vec4>& table, bool nearest = false)
{
  if (!texture)
  {
    texture = vtkSmartPointer<vtkTextureObject>::New();
  }
  texture->SetContext(window);
  texture->SetWrapS(vtkTextureObject::ClampToEdge);
  texture->SetWrapT(vtkTextureObject::ClampToEdge);
  texture->SetMinificationFilter(nearest ? vtkTextureObject::Nearest : vtkTextureObject::Linear);
  texture->SetMagnificationFilter(nearest ? vtkTextureObject::Nearest : vtkTextureObject::Linear);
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
      // Labels are read with texelFetch (nearest voxel); the rest trilinearly.
      const int filter = channel.Nearest ? vtkTextureObject::Nearest : vtkTextureObject::Linear;
      texture->SetMinificationFilter(filter);
      texture->SetMagnificationFilter(filter);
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
    TableTexture(in.Tables[port], window, channel.Table, channel.Nearest);
    if (channel.GradientOpacity)
    {
      TableTexture(in.GradientTables[port], window, channel.GradientTable);
    }
  }
  if (!scene.Blobs.empty())
  {
    TableTexture(in.Tables[NumberOfPorts], window, scene.BlobTable);
  }
  if (scene.Skipping)
  {
    if (!in.SkipGrid || in.SkipGrid->GetContext() != window)
    {
      in.SkipGrid = vtkSmartPointer<vtkTextureObject>::New();
      in.SkipGrid->SetContext(window);
      in.SkipGridVersion = -1;
    }
  }
  if (scene.Skipping && in.SkipGridVersion != in.SkipVersion)
  {
    in.SkipGrid->SetWrapS(vtkTextureObject::ClampToEdge);
    in.SkipGrid->SetWrapT(vtkTextureObject::ClampToEdge);
    in.SkipGrid->SetWrapR(vtkTextureObject::ClampToEdge);
    in.SkipGrid->SetMinificationFilter(vtkTextureObject::Nearest);
    in.SkipGrid->SetMagnificationFilter(vtkTextureObject::Nearest);
    if (!in.SkipGrid->Create3DFromRaw(scene.SkipDims.x, scene.SkipDims.y, scene.SkipDims.z, 1,
          VTK_FLOAT, scene.SkipOccupancy.data()))
    {
      vtkErrorMacro("this OpenGL context cannot hold the " << scene.SkipDims.x << " x "
                                                           << scene.SkipDims.y << " x "
                                                           << scene.SkipDims.z
                                                           << " empty-space skipping grid");
      in.SkipGrid = nullptr;
      return;
    }
    in.SkipGridVersion = in.SkipVersion;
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
    if (channel.GradientOpacity && program->IsUniformUsed((name + "GradientTable").c_str()))
    {
      in.GradientTables[port]->Activate();
      active.push_back(in.GradientTables[port]);
      setInt((name + "GradientTable").c_str(), in.GradientTables[port]->GetTextureUnit());
      setVec3(name + "GradientRange",
        glm::vec3(channel.GradientRange, static_cast<float>(channel.GradientTable.size())));
    }
    if (channel.Shade && program->IsUniformUsed((name + "Lighting").c_str()))
    {
      program->SetUniform4f((name + "Lighting").c_str(), glm::value_ptr(channel.Lighting));
    }
    if (port < 2)
    {
      ranges[port] = range;
      units[port] = channel.UnitDistance;
      iso[port] = channel.IsoValue;
    }
  }
  setVec2("unitDistance", units);
  setVec2("isoValues", iso);
  if (scene.Skipping)
  {
    in.SkipGrid->Activate();
    active.push_back(in.SkipGrid);
    setInt("skipGrid", in.SkipGrid->GetTextureUnit());
    setVec3("skipOrigin", scene.SkipOrigin);
    setFloat("skipCell", scene.SkipCell);
    setVec3("skipDims", glm::vec3(scene.SkipDims));
  }
  setVec3("boundsMin", scene.BoundsMin);
  setVec3("boundsMax", scene.BoundsMax);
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
  for (auto& texture : in.GradientTables)
  {
    if (texture)
      texture->ReleaseGraphicsResources(window);
    texture = nullptr;
  }
  if (in.SkipGrid)
  {
    in.SkipGrid->ReleaseGraphicsResources(window);
    in.SkipGrid = nullptr;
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

bool vtkDBSMultiVolumeMapper::PickFirstHit(vtkRenderer* renderer, vtkVolume* volume, double x,
  double y, double point[3], double normal[3])
{
  vtkNew<vtkDBSMultiVolumeReferenceRenderer> reference;
  return reference->PickFirstHit(this, renderer, volume, x, y, point, normal);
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
  os << indent << "EmptySpaceSkipping: " << (this->EmptySpaceSkipping ? "on" : "off")
     << " (blocks of " << this->SkipBlockSize << " voxels)\n";
  os << indent << "ShaderBuildCount: " << this->ShaderBuildCount << "\n";
  os << indent << "LastRenderSucceeded: " << (this->LastRenderSucceeded ? "yes" : "no") << "\n";
}
