// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSMultiVolumeMapper
 * @brief   GPU ray caster that fuses a brain-masked MRI, a CT, a field volume
 *          and parametric fields in one pass, with leads as opaque geometry.
 *
 * Inputs, each on its own port and each with its own vtkImageData geometry
 * (origin, spacing, direction matrix, any extent), its own input-to-world
 * matrix (SetInputTransform: the CT->MRI registration, any affine matrix) and
 * its own vtkVolumeProperty (colour and scalar opacity; SetInputProperty):
 *  - port 0, MRI (brain-masked: 0 outside the brain); without its own
 *    property it uses the vtkVolume's property;
 *  - port 1, CT (any scalar type, int16 with negative HU included);
 *  - port 2, field volume (a float image such as the solved potential or |E|);
 *  - port 3, label volume (integer labels: tissue classes, the voxelizer's
 *    lead labels), read by nearest-neighbour lookup and coloured per label by
 *    its property's colour and scalar opacity functions evaluated at each
 *    integer label (consecutive labels from the image's minimum to maximum,
 *    at most 4096), composited over the tissue like the field volume (in
 *    composite mode only).
 * Scalars are read as float (single component, any type); NaN reads as the
 * lowest float so it never passes a threshold.
 *
 * Method: one fragment per pixel of a screen quad casts the ray through the
 * inverse of the camera's composite projection (NDC -> world mm), clips it to
 * the union of the inputs' boxes of voxel centres and to the depth of the
 * opaque geometry already drawn (the leads), and samples it every
 * SampleDistance mm at t_k = t_0 + (k + 1/2) s. Each input is sampled
 * trilinearly in its own index space. The fused rule at a sample: if the MRI
 * sample is inside the brain (value > BrainThreshold) the MRI contributes,
 * otherwise the CT contributes where value >= BoneThreshold, except, in brain
 * mode, within the lead corridors (cylinders of given radius around the
 * segment entry-target). Blend modes:
 *  - composite: front-to-back, C += (1 - A) a c, A += (1 - A) a, with the table
 *    opacity a0 corrected for the step, a = 1 - (1 - a0)^(s / s0) (s0 the
 *    property's scalar opacity unit distance; Max, "Display of surfaces from
 *    volume data", IEEE CG&A 1988, Eq. 1 for the compositing; Engel et al.,
 *    Real-Time Volume Graphics, 2006, Eq. 1.10 for the correction); the field
 *    volume and the parametric fields lie over the tissue at the same sample;
 *    rays stop once A >= 0.995 (early ray termination). Per MRI, CT and
 *    field-volume property, gradient opacity (when a function was set and
 *    DisableGradientOpacity is off: a0 *= g(|grad v|), |grad v| in value per
 *    world mm) and shading (ShadeOn: c' = c (ka + kd |n.l|) + ks |n.l|^p with
 *    the property's ambient, diffuse, specular and specular power, a headlight
 *    along the ray, so the half vector is the light direction); the gradient
 *    is the central difference over one voxel in index space taken to world
 *    mm by the chain rule (grad_world = W^T grad_index, W the world-to-index
 *    matrix: spacing, direction matrix and transforms count); error O(h^2)
 *    in the voxel size h for smooth data;
 *  - maximum intensity: the contributing sample with the highest value
 *    normalised to its table range, shown with its table colour and opacity;
 *  - iso-surface: the first contributing sample at or above its input's iso
 *    value (the property's first iso-surface value, 0 unless set), shaded by Blinn-Phong
 *    with a headlight from the central-difference gradient;
 *  - first-hit point / normal (FIRST_HIT_POINT_BLEND, FIRST_HIT_NORMAL_BLEND):
 *    the ray stops as for the iso-surface and the pixel encodes the hit's
 *    world point normalised to the vtkVolume's bounds, RGB = (p - min) /
 *    (max - min), or its outward normal, RGB = n * 0.5 + 0.5 (alpha 1 where
 *    a ray hits, 0 elsewhere; on a cut face, where the sample before was
 *    clipped away, the normal is the cutting plane's outward normal);
 *    PickFirstHit returns point and normal under a pixel in full precision.
 * Empty-space skipping (EmptySpaceSkippingOn, composite mode): a world
 * occupancy grid built from per-block min/max of every input and its
 * tables; rays leap over empty cells to the next sample of the same
 * lattice, so the image is exactly the one without skipping.
 * Clipping: the mapper's clipping planes (any number of vtkPlane, the side
 * the normal points to stays) and an axis-aligned clip box (six planes).
 * Parametric fields (AddFieldSphere, AddFieldEllipsoid) are coloured through
 * FieldProperty as a function of rho, the distance to the contact centre in
 * units of the field's radii (rho = 1 on its surface).
 *
 * At each render the scene (the inputs as float, their tables and matrices,
 * the clipping planes, corridors and parametric fields) is built by a scene
 * builder that vtkDBSMultiVolumeReferenceRenderer shares, so the GPU path and
 * the CPU reference see the same data; the mapper itself keeps the textures,
 * sets the uniforms and draws. The fragment shader is composed by
 * vtkDBSMultiVolumeShaderComposer from the GLSL parts in
 * Modules/Rendering/Shaders (embedded at build time) for the scene's
 * features: only the parts for the inputs present, the blend mode, the
 * clipping planes, the corridors, the parametric fields and empty-space
 * skipping, and compiled again only when that text changes
 * (GetShaderBuildCount counts the builds).
 * vtkDBSMultiVolumeReferenceRenderer is the same algorithm on the CPU.
 *
 * @warning Sampling error is O(s) in the composite integral (Riemann sum with
 * midpoints) plus the table's piecewise-linear error. Gradient opacity and
 * shading apply to the MRI, CT and field volume (not the label volume); the
 * label volume is ignored by the maximum-intensity, iso-surface and first-hit
 * modes; every input needs at least 2 voxels along each axis. Needs OpenGL 3.2
 * (float 3D textures); Render reports an error and leaves the frame alone
 * when the context cannot run the shader (GetLastRenderSucceeded() is false).
 * Draws in multisampled and single-sampled windows alike (the opaque depth is
 * blitted, which resolves the samples, into a texture of the framebuffer's
 * depth format), in any viewport, with depth peeling of translucent geometry;
 * refuses, with an error, a volume drawn inside a vtkOpenGLRenderPass such as
 * the volume peeling of vtkDualDepthPeelingPass (UseDepthPeelingForVolumes).
 */
#ifndef vtkDBSMultiVolumeMapper_h
#define vtkDBSMultiVolumeMapper_h

#include "vtkDBSRenderingModule.h" // for export macro
#include "vtkVolumeMapper.h"

#include <memory> // for std::unique_ptr
#include <string> // for the shader source

class vtkAlgorithmOutput;
class vtkImageData;
class vtkMatrix4x4;
class vtkVolumeProperty;

class VTKDBSRENDERING_EXPORT vtkDBSMultiVolumeMapper : public vtkVolumeMapper
{
public:
  static vtkDBSMultiVolumeMapper* New();
  vtkTypeMacro(vtkDBSMultiVolumeMapper, vtkVolumeMapper);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Port
  {
    MRIPort = 0,
    CTPort = 1,
    FieldPort = 2,
    LabelPort = 3
  };

  /// Blend modes of this mapper beyond vtkVolumeMapper's (see the class description).
  enum FirstHitBlendModes
  {
    FIRST_HIT_POINT_BLEND = 16,
    FIRST_HIT_NORMAL_BLEND = 17
  };
  void SetBlendModeToFirstHitPoint() { this->SetBlendMode(FIRST_HIT_POINT_BLEND); }
  void SetBlendModeToFirstHitNormal() { this->SetBlendMode(FIRST_HIT_NORMAL_BLEND); }

  ///@{
  /// The inputs (see the class description for their roles).
  void SetMRIInputData(vtkImageData* image);
  void SetMRIInputConnection(vtkAlgorithmOutput* output);
  void SetCTInputData(vtkImageData* image);
  void SetCTInputConnection(vtkAlgorithmOutput* output);
  void SetFieldInputData(vtkImageData* image);
  void SetFieldInputConnection(vtkAlgorithmOutput* output);
  void SetLabelInputData(vtkImageData* image);
  void SetLabelInputConnection(vtkAlgorithmOutput* output);
  vtkImageData* GetInputImage(int port);
  ///@}

  ///@{
  /// Transfer functions of one input (colour and scalar opacity, unit
  /// distance, iso value). Port 0 falls back to the vtkVolume's property.
  void SetInputProperty(int port, vtkVolumeProperty* property);
  vtkVolumeProperty* GetInputProperty(int port);
  ///@}

  ///@{
  /// Input space -> world (the vtkVolume's matrix is applied after it);
  /// nullptr is the identity.
  void SetInputTransform(int port, vtkMatrix4x4* matrix);
  vtkMatrix4x4* GetInputTransform(int port);
  ///@}

  ///@{
  /// MRI values above BrainThreshold are brain; CT values at or above
  /// BoneThreshold are bone.
  vtkSetMacro(BrainThreshold, double);
  vtkGetMacro(BrainThreshold, double);
  vtkSetMacro(BoneThreshold, double);
  vtkGetMacro(BoneThreshold, double);
  ///@}

  ///@{
  /// Ray step in mm (world), and the coarser step used while the window
  /// asks for interactive frame rates (DesiredUpdateRate >= 1).
  vtkSetClampMacro(SampleDistance, double, 0.01, 100.0);
  vtkGetMacro(SampleDistance, double);
  vtkSetClampMacro(InteractiveSampleDistance, double, 0.01, 100.0);
  vtkGetMacro(InteractiveSampleDistance, double);
  ///@}

  ///@{
  /// Brain mode: the CT is removed within the lead corridors.
  vtkSetMacro(BrainMode, bool);
  vtkGetMacro(BrainMode, bool);
  vtkBooleanMacro(BrainMode, bool);
  void AddLeadCorridor(const double entry[3], const double target[3], double radius);
  void RemoveAllLeadCorridors();
  int GetNumberOfLeadCorridors() const;
  /// Entry, target (world mm) and radius (mm) of corridor `index` as added;
  /// false (with an error) when there is no such corridor.
  bool GetLeadCorridor(int index, double entry[3], double target[3], double& radius) const;
  ///@}

  ///@{
  /// Parametric fields around active contacts and their transfer function
  /// (colour and opacity against rho; rho = 1 on the field's surface).
  void AddFieldSphere(const double centre[3], double radius);
  void AddFieldEllipsoid(
    const double centre[3], const double axis[3], double radiusAlong, double radiusAcross);
  void RemoveAllFields();
  int GetNumberOfFields() const;
  /// Centre (world mm), axis (as given, not normalised) and radii (mm) of
  /// parametric field `index` (a sphere: axis (0, 0, 1), equal radii); false
  /// (with an error) when there is no such field.
  bool GetField(int index, double centre[3], double axis[3], double& radiusAlong,
    double& radiusAcross) const;
  void SetFieldProperty(vtkVolumeProperty* property);
  vtkVolumeProperty* GetFieldProperty();
  ///@}

  ///@{
  /// Axis-aligned clip box in world mm (xmin, xmax, ymin, ymax, zmin, zmax).
  vtkSetVector6Macro(ClipBox, double);
  vtkGetVector6Macro(ClipBox, double);
  vtkSetMacro(ClipBoxEnabled, bool);
  vtkGetMacro(ClipBoxEnabled, bool);
  vtkBooleanMacro(ClipBoxEnabled, bool);
  ///@}

  ///@{
  /// Iso-surface shading: ambient, diffuse, specular weights and power.
  vtkSetVector3Macro(Shading, double);
  vtkGetVector3Macro(Shading, double);
  vtkSetClampMacro(SpecularPower, double, 1.0, 256.0);
  vtkGetMacro(SpecularPower, double);
  ///@}

  /**
   * The first hit (as the first-hit blend modes and the iso-surface define
   * it) of the ray through display pixel (x, y) of `renderer`: its world
   * point (refined between the last two samples by bisection, 12 steps) and
   * outward unit normal. Computed on the CPU (the CPU reference's ray caster),
   * so it needs no read-back and has float precision; opaque geometry does not
   * stop the ray. False when the ray hits nothing (point and normal untouched).
   */
  bool PickFirstHit(vtkRenderer* renderer, vtkVolume* volume, double x, double y,
    double point[3], double normal[3]);

  ///@{
  /**
   * Empty-space skipping in composite mode: a world-aligned occupancy grid
   * (cells of SkipBlockSize voxels of the finest input, at most 128 per axis)
   * marks where any input, parametric field or label may contribute; the
   * input's block min/max (blocks of SkipBlockSize voxels, recomputed when
   * the data change) are tested against its table, thresholds and, for the
   * label, its per-label opacity at every render. Rays leap over empty cells
   * to the next sample on the same lattice, so the image is unchanged. On by
   * default: 1.4-1.7x faster frames in the rendering benchmark on llvmpipe.
   */
  vtkSetMacro(EmptySpaceSkipping, bool);
  vtkGetMacro(EmptySpaceSkipping, bool);
  vtkBooleanMacro(EmptySpaceSkipping, bool);
  vtkSetClampMacro(SkipBlockSize, int, 2, 64);
  vtkGetMacro(SkipBlockSize, int);
  ///@}

  /// The fragment shader of the last render (empty before the first).
  const char* GetLastFragmentShaderSource() const { return this->LastFragmentShader.c_str(); }
  /// How many times the shader program was generated and compiled.
  vtkGetMacro(ShaderBuildCount, int);
  /// False when the last Render reported an error and drew nothing.
  vtkGetMacro(LastRenderSucceeded, bool);

  void Render(vtkRenderer* renderer, vtkVolume* volume) override;
  void ReleaseGraphicsResources(vtkWindow* window) override;
  double* GetBounds() override;
  using vtkVolumeMapper::GetBounds;

protected:
  vtkDBSMultiVolumeMapper();
  ~vtkDBSMultiVolumeMapper() override;
  int FillInputPortInformation(int port, vtkInformation* info) override;

  double BrainThreshold = 0.0;
  double BoneThreshold = 300.0;
  double SampleDistance = 1.0;
  double InteractiveSampleDistance = 2.0;
  bool BrainMode = false;
  double ClipBox[6] = { -1e30, 1e30, -1e30, 1e30, -1e30, 1e30 };
  bool ClipBoxEnabled = false;
  double Shading[3] = { 0.25, 0.7, 0.25 };
  double SpecularPower = 20.0;
  bool EmptySpaceSkipping = true;
  int SkipBlockSize = 8;
  int ShaderBuildCount = 0;
  bool LastRenderSucceeded = false;
  std::string LastFragmentShader;

private:
  vtkDBSMultiVolumeMapper(const vtkDBSMultiVolumeMapper&) = delete;
  void operator=(const vtkDBSMultiVolumeMapper&) = delete;
  struct Internals;
  std::unique_ptr<Internals> Internal;
};

#endif
