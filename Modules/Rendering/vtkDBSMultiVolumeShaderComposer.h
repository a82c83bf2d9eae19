// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSMultiVolumeShaderComposer
 * @brief   Composes the fragment shader of vtkDBSMultiVolumeMapper for a
 *          feature set, without an OpenGL context.
 *
 * The ray caster's GLSL lives in two files beside the code
 * (Modules/Rendering/Shaders, embedded at build time): the skeleton
 * vtkDBSMultiVolumeFS.glsl with tagged places (//DBS::Declarations,
 * //DBS::Functions, //DBS::FusedRule, //DBS::ChannelColour, //DBS::RayRange,
 * //DBS::BlendInit, //DBS::Skip, //DBS::Clip, //DBS::BlendStep,
 * //DBS::BlendFinish) and vtkDBSMultiVolumeParts.glsl, the parts (each after
 * a line "//@part NAME"; {{C}} is an input's name, {{I}} its channel number,
 * {{N}} a count). GetFragmentShaderSource() fills the tags with the parts for
 * the features set here and nothing else: the inputs present (MRI, CT,
 * field volume, label volume), the blend mode, per MRI, CT and field volume
 * gradient opacity and shading, the number of clipping planes, of lead
 * corridors and of parametric fields, and empty-space skipping. The mapper
 * sets these from its scene at every render and compiles the program again
 * only when the text changes; this class lets the text be read and tested
 * alone (as VTK's vtkVolumeShaderComposer does for its ray caster).
 *
 * Features that apply to one blend mode only are ignored in the others, as
 * the mapper ignores them: the label volume, gradient opacity, shading,
 * parametric fields and empty-space skipping are composite-only; lead
 * corridors need the CT.
 *
 * @sa vtkDBSMultiVolumeMapper
 */
#ifndef vtkDBSMultiVolumeShaderComposer_h
#define vtkDBSMultiVolumeShaderComposer_h

#include "vtkDBSRenderingModule.h" // for export macro
#include "vtkObject.h"

#include <string> // for the shader source

class VTKDBSRENDERING_EXPORT vtkDBSMultiVolumeShaderComposer : public vtkObject
{
public:
  static vtkDBSMultiVolumeShaderComposer* New();
  vtkTypeMacro(vtkDBSMultiVolumeShaderComposer, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Blend mode, numbered as vtkDBSMultiVolumeMapper's: composite 0, maximum
  /// intensity 1, iso-surface 5, first-hit point 16, first-hit normal 17.
  vtkSetMacro(BlendMode, int);
  vtkGetMacro(BlendMode, int);
  ///@}

  ///@{
  /// Whether input `port` (vtkDBSMultiVolumeMapper::Port: 0 MRI, 1 CT,
  /// 2 field volume, 3 label volume) is present.
  void SetInputPresent(int port, bool present)
  {
    this->SetFlag(this->InputPresent, port, present, "SetInputPresent");
  }
  bool GetInputPresent(int port) { return this->GetFlag(this->InputPresent, port, "GetInputPresent"); }
  ///@}

  ///@{
  /// Gradient opacity and shading of input `port` (MRI, CT or field volume;
  /// composite mode only).
  void SetGradientOpacity(int port, bool on)
  {
    this->SetFlag(this->GradientOpacity, port, on, "SetGradientOpacity");
  }
  bool GetGradientOpacity(int port)
  {
    return this->GetFlag(this->GradientOpacity, port, "GetGradientOpacity");
  }
  void SetShade(int port, bool on) { this->SetFlag(this->Shade, port, on, "SetShade"); }
  bool GetShade(int port) { return this->GetFlag(this->Shade, port, "GetShade"); }
  ///@}

  ///@{
  /// Number of clipping planes (the mapper's planes and the clip box's six).
  vtkSetClampMacro(NumberOfClipPlanes, int, 0, VTK_INT_MAX);
  vtkGetMacro(NumberOfClipPlanes, int);
  ///@}

  ///@{
  /// Number of lead corridors of brain mode (used only with a CT).
  vtkSetClampMacro(NumberOfLeadCorridors, int, 0, VTK_INT_MAX);
  vtkGetMacro(NumberOfLeadCorridors, int);
  ///@}

  ///@{
  /// Number of parametric fields (spheres and ellipsoids; composite only).
  vtkSetClampMacro(NumberOfFields, int, 0, VTK_INT_MAX);
  vtkGetMacro(NumberOfFields, int);
  ///@}

  ///@{
  /// Empty-space skipping through the occupancy grid (composite only).
  vtkSetMacro(EmptySpaceSkipping, bool);
  vtkGetMacro(EmptySpaceSkipping, bool);
  vtkBooleanMacro(EmptySpaceSkipping, bool);
  ///@}

  /// All inputs absent, every feature off, composite blend.
  void Reset();

  /**
   * The fragment shader for the features set; an empty string (with an
   * error) when the blend mode is not one of the five, or when no input is
   * present.
   */
  std::string GetFragmentShaderSource();

protected:
  vtkDBSMultiVolumeShaderComposer();
  ~vtkDBSMultiVolumeShaderComposer() override;

  static constexpr int NumberOfPorts = 4;
  int BlendMode = 0;
  bool InputPresent[NumberOfPorts] = { false, false, false, false };
  bool GradientOpacity[NumberOfPorts] = { false, false, false, false };
  bool Shade[NumberOfPorts] = { false, false, false, false };
  int NumberOfClipPlanes = 0;
  int NumberOfLeadCorridors = 0;
  int NumberOfFields = 0;
  bool EmptySpaceSkipping = false;

private:
  vtkDBSMultiVolumeShaderComposer(const vtkDBSMultiVolumeShaderComposer&) = delete;
  void operator=(const vtkDBSMultiVolumeShaderComposer&) = delete;
  /// flags[port] = on, or an error naming `method` when there is no such port.
  void SetFlag(bool (&flags)[NumberOfPorts], int port, bool on, const char* method);
  /// flags[port], or false with an error naming `method` when there is no such port.
  bool GetFlag(const bool (&flags)[NumberOfPorts], int port, const char* method);
};

#endif
