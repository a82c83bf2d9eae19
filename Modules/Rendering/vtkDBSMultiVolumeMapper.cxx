// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMultiVolumeMapper.h"

#include "dbsMultiVolumeOccupancy.h"
#include "dbsMultiVolumeRayCast.h"
#include "dbsMultiVolumeScene.h"
#include "dbsMultiVolumeSceneBuilder.h"
#include "vtkDBSMultiVolumeShaderComposer.h"

#include "vtkAlgorithm.h"
#include "vtkAlgorithmOutput.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationObjectBaseVectorKey.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkObjectFactory.h"
#include "vtkOpenGLFramebufferObject.h"
#include "vtkOpenGLQuadHelper.h"
#include "vtkOpenGLRenderPass.h"
#include "vtkOpenGLRenderWindow.h"
#include "vtkOpenGLShaderCache.h"
#include "vtkOpenGLState.h"
#include "vtkOpenGLVertexArrayObject.h"
#include "vtkRenderer.h"
#include "vtkShaderProgram.h"
#include "vtkSmartPointer.h"
#include "vtkTextureObject.h"
#include "vtkVolume.h"
#include "vtkVolumeProperty.h"
#include "vtk_glew.h"

#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

vtkStandardNewMacro(vtkDBSMultiVolumeMapper);

using dbs::multivolume::Channel;
using dbs::multivolume::Scene;

namespace
{
constexpr int NumberOfPorts = 4;
const char* const PortLabels[NumberOfPorts] = { "MRI", "CT", "field", "label" };
} // namespace

struct vtkDBSMultiVolumeMapper::Internals
{
  // What the scene is built from, beyond the vtkAlgorithm inputs and the
  // mapper's own members: the per-input property and transform, the lead
  // corridors and the parametric fields (as given).
  vtkSmartPointer<vtkVolumeProperty> Properties[NumberOfPorts];
  vtkSmartPointer<vtkMatrix4x4> Transforms[NumberOfPorts];
  struct LeadCorridor
  {
    double Entry[3], Target[3], Radius;
  };
  std::vector<LeadCorridor> Corridors;
  struct Field
  {
    double Centre[3], Axis[3], Along, Across;
  };
  std::vector<Field> Fields;
  vtkSmartPointer<vtkVolumeProperty> FieldProperty;
  double Bounds[6];

  // The scene (float values kept until the data change), the occupancy grid
  // of empty-space skipping and the shader text.
  dbs::multivolume::SceneBuilder Builder;
  dbs::multivolume::OccupancyGrid Occupancy;
  vtkNew<vtkDBSMultiVolumeShaderComposer> Composer;

  // Graphics resources.
  vtkSmartPointer<vtkTextureObject> Volumes[NumberOfPorts];
  vtkMTimeType VolumeUploadTime[NumberOfPorts] = { 0, 0, 0, 0 };
  vtkSmartPointer<vtkTextureObject> Tables[NumberOfPorts + 1]; // the last: parametric fields
  vtkSmartPointer<vtkTextureObject> GradientTables[NumberOfPorts]; // MRI, CT, field
  vtkSmartPointer<vtkTextureObject> SkipGrid;
  int SkipGridVersion = -1; // the occupancy grid's version in SkipGrid
  vtkSmartPointer<vtkTextureObject> Depth;
  vtkSmartPointer<vtkOpenGLFramebufferObject> DepthCopy; // Depth as its depth attachment
  int DepthFormat = -1; // the vtkTextureObject depth format of Depth (-1: depth + stencil)
  std::unique_ptr<vtkOpenGLQuadHelper> Quad;

  bool CaptureDepth(vtkOpenGLRenderWindow* window, const int origin[2], const int size[2],
    std::string& why);
};

namespace
{
// The depth buffer of the framebuffer bound for drawing, as glBlitFramebuffer
// needs to match it (depth bits, fixed or float, stencil bits).
struct DepthBufferFormat
{
  GLint Bits = 0;
  GLint Type = GL_NONE; // GL_UNSIGNED_NORMALIZED or GL_FLOAT
  GLint StencilBits = 0;
};

bool QueryDrawDepthFormat(unsigned int framebuffer, DepthBufferFormat& format)
{
  // The window system's framebuffer names its buffers GL_DEPTH / GL_STENCIL.
  const GLenum depth = framebuffer ? GL_DEPTH_ATTACHMENT : GL_DEPTH;
  const GLenum stencil = framebuffer ? GL_STENCIL_ATTACHMENT : GL_STENCIL;
  GLint objectType = GL_NONE;
  glGetFramebufferAttachmentParameteriv(
    GL_DRAW_FRAMEBUFFER, depth, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE, &objectType);
  if (objectType == GL_NONE)
  {
    return false;
  }
  glGetFramebufferAttachmentParameteriv(
    GL_DRAW_FRAMEBUFFER, depth, GL_FRAMEBUFFER_ATTACHMENT_DEPTH_SIZE, &format.Bits);
  glGetFramebufferAttachmentParameteriv(
    GL_DRAW_FRAMEBUFFER, depth, GL_FRAMEBUFFER_ATTACHMENT_COMPONENT_TYPE, &format.Type);
  GLint stencilType = GL_NONE;
  glGetFramebufferAttachmentParameteriv(
    GL_DRAW_FRAMEBUFFER, stencil, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE, &stencilType);
  if (stencilType != GL_NONE)
  {
    glGetFramebufferAttachmentParameteriv(
      GL_DRAW_FRAMEBUFFER, stencil, GL_FRAMEBUFFER_ATTACHMENT_STENCIL_SIZE, &format.StencilBits);
  }
  return format.Bits > 0;
}

std::string Describe(const DepthBufferFormat& format)
{
  std::ostringstream text;
  text << format.Bits << "-bit " << (format.Type == GL_FLOAT ? "float" : "fixed-point")
       << " depth";
  if (format.StencilBits > 0)
  {
    text << " with " << format.StencilBits << "-bit stencil";
  }
  return text.str();
}

// The vtkTextureObject depth format with the same layout (-1: 24-bit depth +
// 8-bit stencil; -2: none that vtkTextureObject allocates).
int TextureDepthFormat(const DepthBufferFormat& format)
{
  if (format.StencilBits > 0)
  {
    return format.StencilBits == 8 && format.Bits == 24 && format.Type != GL_FLOAT ? -1 : -2;
  }
  if (format.Type == GL_FLOAT)
  {
    return format.Bits == 32 ? vtkTextureObject::Float32 : -2;
  }
  switch (format.Bits)
  {
    case 16:
      return vtkTextureObject::Fixed16;
    case 24:
      return vtkTextureObject::Fixed24;
    case 32:
      return vtkTextureObject::Fixed32;
    default:
      return -2;
  }
}
} // namespace

// The depth of the opaque geometry drawn so far in the renderer's viewport,
// copied into Depth. vtkTextureObject::CopyFromFrameBuffer fails in a
// multisampled window with GL_INVALID_OPERATION (VTK 9.1 resolves through a
// blit into a 24-bit depth buffer, which does not match the window's 32-bit
// one), which left the texture at depth 0 and every ray empty. So the depth
// is blitted here, which resolves the samples, into a single-sampled texture
// of the same format as the framebuffer's depth buffer (a blit of depth needs
// matching formats).
bool vtkDBSMultiVolumeMapper::Internals::CaptureDepth(
  vtkOpenGLRenderWindow* window, const int origin[2], const int size[2], std::string& why)
{
  vtkOpenGLState* state = window->GetState();
  unsigned int drawFramebuffer = 0, drawBuffer = 0;
  state->GetCurrentDrawFramebufferState(drawFramebuffer, drawBuffer);
  DepthBufferFormat format;
  if (!QueryDrawDepthFormat(drawFramebuffer, format))
  {
    why = "the framebuffer being drawn into has no depth buffer";
    return false;
  }
  const int textureFormat = TextureDepthFormat(format);
  if (textureFormat == -2)
  {
    why = "the framebuffer being drawn into has a " + Describe(format) +
      " buffer, which cannot be copied into a depth texture here";
    return false;
  }
  if (!this->Depth || this->Depth->GetContext() != window || this->DepthFormat != textureFormat ||
    static_cast<int>(this->Depth->GetWidth()) != size[0] ||
    static_cast<int>(this->Depth->GetHeight()) != size[1])
  {
    if (this->DepthCopy)
    {
      this->DepthCopy->ReleaseGraphicsResources(window);
    }
    this->DepthCopy = nullptr;
    this->Depth = vtkSmartPointer<vtkTextureObject>::New();
    this->Depth->SetContext(window);
    this->Depth->SetWrapS(vtkTextureObject::ClampToEdge);
    this->Depth->SetWrapT(vtkTextureObject::ClampToEdge);
    this->Depth->SetMinificationFilter(vtkTextureObject::Nearest);
    this->Depth->SetMagnificationFilter(vtkTextureObject::Nearest);
    const bool allocated = textureFormat == -1
      ? this->Depth->AllocateDepthStencil(size[0], size[1])
      : this->Depth->AllocateDepth(size[0], size[1], textureFormat);
    if (!allocated)
    {
      this->Depth = nullptr;
      why = "this OpenGL context cannot allocate a " + std::to_string(size[0]) + " x " +
        std::to_string(size[1]) + " " + Describe(format) + " texture";
      return false;
    }
    this->DepthFormat = textureFormat;
  }
  if (!this->DepthCopy)
  {
    this->DepthCopy = vtkSmartPointer<vtkOpenGLFramebufferObject>::New();
    this->DepthCopy->SetContext(window);
    state->PushDrawFramebufferBinding();
    this->DepthCopy->Bind(GL_DRAW_FRAMEBUFFER);
    this->DepthCopy->AddDepthAttachment(this->Depth);
    const char* status = nullptr;
    const bool complete =
      vtkOpenGLFramebufferObject::GetFrameBufferStatus(GL_DRAW_FRAMEBUFFER, status);
    state->PopDrawFramebufferBinding();
    if (!complete)
    {
      this->DepthCopy = nullptr;
      why = std::string("the depth-copy framebuffer is incomplete (") + (status ? status : "") +
        ")";
      return false;
    }
  }

  // Blit the viewport's depth from the framebuffer being drawn into. A blit
  // is clipped by the scissor box, which a host may leave on (at the
  // viewport, while the destination starts at 0): off during the copy.
  // Errors raised before are not this copy's.
  for (int pending = 0; pending < 32 && glGetError() != GL_NO_ERROR; ++pending)
  {
  }
  state->PushFramebufferBindings();
  state->vtkglBindFramebuffer(GL_READ_FRAMEBUFFER, drawFramebuffer);
  this->DepthCopy->Bind(GL_DRAW_FRAMEBUFFER);
  {
    vtkOpenGLState::ScopedglEnableDisable scissorSaved(state, GL_SCISSOR_TEST);
    state->vtkglDisable(GL_SCISSOR_TEST);
    state->vtkglBlitFramebuffer(origin[0], origin[1], origin[0] + size[0], origin[1] + size[1], 0,
      0, size[0], size[1], GL_DEPTH_BUFFER_BIT, GL_NEAREST);
  }
  const GLenum error = glGetError();
  state->PopFramebufferBindings();
  if (error != GL_NO_ERROR)
  {
    std::ostringstream text;
    text << "copying the " << Describe(format) << " buffer of the framebuffer being drawn into ("
         << (window->GetMultiSamples() > 1
                ? std::to_string(window->GetMultiSamples()) + " samples"
                : std::string("single-sampled"))
         << ") failed with OpenGL error 0x" << std::hex << error;
    why = text.str();
    return false;
  }
  return true;
}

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
  this->Internal->Corridors.push_back({ { entry[0], entry[1], entry[2] },
    { target[0], target[1], target[2] }, radius });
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

bool vtkDBSMultiVolumeMapper::GetLeadCorridor(
  int index, double entry[3], double target[3], double& radius) const
{
  if (index < 0 || index >= this->GetNumberOfLeadCorridors())
  {
    vtkErrorMacro("GetLeadCorridor: index " << index << " is not below the number of corridors ("
                                            << this->GetNumberOfLeadCorridors() << ")");
    return false;
  }
  const Internals::LeadCorridor& corridor = this->Internal->Corridors[index];
  std::copy(corridor.Entry, corridor.Entry + 3, entry);
  std::copy(corridor.Target, corridor.Target + 3, target);
  radius = corridor.Radius;
  return true;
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
  this->Internal->Fields.push_back({ { centre[0], centre[1], centre[2] },
    { axis[0], axis[1], axis[2] }, radiusAlong, radiusAcross });
  this->Modified();
}

void vtkDBSMultiVolumeMapper::RemoveAllFields()
{
  this->Internal->Fields.clear();
  this->Modified();
}

int vtkDBSMultiVolumeMapper::GetNumberOfFields() const
{
  return static_cast<int>(this->Internal->Fields.size());
}

bool vtkDBSMultiVolumeMapper::GetField(int index, double centre[3], double axis[3],
  double& radiusAlong, double& radiusAcross) const
{
  if (index < 0 || index >= this->GetNumberOfFields())
  {
    vtkErrorMacro("GetField: index " << index << " is not below the number of fields ("
                                     << this->GetNumberOfFields() << ")");
    return false;
  }
  const Internals::Field& field = this->Internal->Fields[index];
  std::copy(field.Centre, field.Centre + 3, centre);
  std::copy(field.Axis, field.Axis + 3, axis);
  radiusAlong = field.Along;
  radiusAcross = field.Across;
  return true;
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
  // A vtkOpenGLRenderPass that is active while the volume draws (the dual
  // depth peeling of volumes, vtkRenderer::UseDepthPeelingForVolumes with
  // translucent geometry in the scene, or a custom pass) expects the mapper to
  // put its own code into the shader and to draw into its peeling targets,
  // which this ray caster does not do.
  if (vtkInformation* keys = volume ? volume->GetPropertyKeys() : nullptr)
  {
    if (keys->Has(vtkOpenGLRenderPass::RenderPasses()) &&
      keys->Length(vtkOpenGLRenderPass::RenderPasses()) > 0)
    {
      vtkObjectBase* pass = keys->Get(vtkOpenGLRenderPass::RenderPasses(), 0);
      const std::string name = pass ? pass->GetClassName() : "vtkOpenGLRenderPass";
      vtkErrorMacro("the volume is drawn inside a render pass ("
        << name
        << (pass && pass->IsA("vtkDualDepthPeelingPass")
               ? ": depth peeling of volumes, vtkRenderer::UseDepthPeelingForVolumes, "
                 "with translucent geometry"
               : "")
        << "), which this mapper does not support; switch UseDepthPeelingForVolumes off "
           "(depth peeling of the translucent geometry alone is supported); nothing was drawn");
      return;
    }
  }
  const bool interactive = window->GetDesiredUpdateRate() >= 1.0;
  Internals& in = *this->Internal;
  Scene scene;
  if (!in.Builder.Build(this, renderer, volume,
        interactive ? std::max(this->InteractiveSampleDistance, this->SampleDistance)
                    : this->SampleDistance,
        scene))
  {
    return;
  }
  scene.Skipping = this->EmptySpaceSkipping && scene.BlendMode == Scene::Composite;
  if (scene.Skipping)
  {
    in.Occupancy.Build(scene, this->SkipBlockSize);
  }
  window->MakeCurrent();

  // Volumes as float 3D textures, uploaded again only when the data changed.
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const Channel& channel = scene.Channels[port];
    if (!channel.Present)
    {
      continue;
    }
    if (!in.Volumes[port] || in.VolumeUploadTime[port] < channel.ValuesTime ||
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
      in.VolumeUploadTime[port] = channel.ValuesTime;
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
  if (scene.Skipping && in.SkipGridVersion != in.Occupancy.GetVersion())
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
    in.SkipGridVersion = in.Occupancy.GetVersion();
  }

  // The depth of the opaque geometry drawn so far.
  int size[2], origin[2];
  renderer->GetTiledSizeAndOrigin(size, size + 1, origin, origin + 1);
  std::string why;
  if (!in.CaptureDepth(window, origin, size, why))
  {
    vtkErrorMacro("cannot read the depth of the opaque geometry: " << why << "; nothing was drawn");
    return;
  }
  in.Depth->Activate();

  // The program, generated again only when the scene's shader text changes.
  vtkDBSMultiVolumeShaderComposer* composer = in.Composer;
  composer->SetBlendMode(this->BlendMode);
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    const Channel& channel = scene.Channels[port];
    composer->SetInputPresent(port, channel.Present);
    composer->SetGradientOpacity(port, channel.GradientOpacity);
    composer->SetShade(port, channel.Shade);
  }
  composer->SetNumberOfClipPlanes(static_cast<int>(scene.ClipPlanes.size()));
  composer->SetNumberOfLeadCorridors(static_cast<int>(scene.Corridors.size()));
  composer->SetNumberOfFields(static_cast<int>(scene.Blobs.size()));
  composer->SetEmptySpaceSkipping(scene.Skipping);
  const std::string source = composer->GetFragmentShaderSource();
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
    const Channel& channel = scene.Channels[port];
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
  if (in.DepthCopy)
  {
    in.DepthCopy->ReleaseGraphicsResources(window);
    in.DepthCopy = nullptr;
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
  if (!renderer || !volume)
  {
    vtkErrorMacro("PickFirstHit needs a renderer and a volume");
    return false;
  }
  // The scene at the still-frame step, cast on the CPU (no read-back).
  Scene scene;
  if (!this->Internal->Builder.Build(this, renderer, volume, this->SampleDistance, scene))
  {
    return false;
  }
  return dbs::multivolume::PickFirstHit(this, scene, renderer, x, y, point, normal);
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
  os << indent << "Fields: " << this->Internal->Fields.size() << "\n";
  os << indent << "ClipBoxEnabled: " << (this->ClipBoxEnabled ? "on" : "off") << "\n";
  os << indent << "EmptySpaceSkipping: " << (this->EmptySpaceSkipping ? "on" : "off")
     << " (blocks of " << this->SkipBlockSize << " voxels)\n";
  os << indent << "ShaderBuildCount: " << this->ShaderBuildCount << "\n";
  os << indent << "LastRenderSucceeded: " << (this->LastRenderSucceeded ? "yes" : "no") << "\n";
}
