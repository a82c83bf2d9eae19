// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMultiVolumeShaderComposer.h"

#include "vtkDBSMultiVolumeMapper.h"
#include "vtkDBSMultiVolumeShaders.h" // generated from Modules/Rendering/Shaders at build time

#include "vtkObjectFactory.h"
#include "vtkVolumeMapper.h"

#include <map>
#include <sstream>

vtkStandardNewMacro(vtkDBSMultiVolumeShaderComposer);

namespace
{
// The inputs' names: the prefix of their GLSL uniforms ({{C}}).
const char* const InputNames[] = { "mri", "ct", "field", "label" };
enum Input
{
  MRI = vtkDBSMultiVolumeMapper::MRIPort,
  CT = vtkDBSMultiVolumeMapper::CTPort,
  Field = vtkDBSMultiVolumeMapper::FieldPort,
  Label = vtkDBSMultiVolumeMapper::LabelPort
};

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

vtkDBSMultiVolumeShaderComposer::vtkDBSMultiVolumeShaderComposer() = default;
vtkDBSMultiVolumeShaderComposer::~vtkDBSMultiVolumeShaderComposer() = default;

void vtkDBSMultiVolumeShaderComposer::SetFlag(
  bool (&flags)[NumberOfPorts], int port, bool on, const char* method)
{
  if (port < 0 || port >= NumberOfPorts)
  {
    vtkErrorMacro(<< method << ": port " << port
                  << " is not 0 (MRI), 1 (CT), 2 (field) or 3 (label)");
  }
  else if (flags[port] != on)
  {
    flags[port] = on;
    this->Modified();
  }
}

bool vtkDBSMultiVolumeShaderComposer::GetFlag(
  const bool (&flags)[NumberOfPorts], int port, const char* method)
{
  if (port < 0 || port >= NumberOfPorts)
  {
    vtkErrorMacro(<< method << ": port " << port
                  << " is not 0 (MRI), 1 (CT), 2 (field) or 3 (label)");
    return false;
  }
  return flags[port];
}

void vtkDBSMultiVolumeShaderComposer::Reset()
{
  this->BlendMode = vtkVolumeMapper::COMPOSITE_BLEND;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    this->InputPresent[port] = this->GradientOpacity[port] = this->Shade[port] = false;
  }
  this->NumberOfClipPlanes = this->NumberOfLeadCorridors = this->NumberOfFields = 0;
  this->EmptySpaceSkipping = false;
  this->Modified();
}

std::string vtkDBSMultiVolumeShaderComposer::GetFragmentShaderSource()
{
  const int blend = this->BlendMode;
  const bool composite = blend == vtkVolumeMapper::COMPOSITE_BLEND;
  if (!composite && blend != vtkVolumeMapper::MAXIMUM_INTENSITY_BLEND &&
    blend != vtkVolumeMapper::ISOSURFACE_BLEND &&
    blend != vtkDBSMultiVolumeMapper::FIRST_HIT_POINT_BLEND &&
    blend != vtkDBSMultiVolumeMapper::FIRST_HIT_NORMAL_BLEND)
  {
    vtkErrorMacro("blend mode " << blend
                                << " is not supported: use composite (0), maximum intensity (1), "
                                   "iso-surface (5), first-hit point (16) or first-hit normal (17)");
    return std::string();
  }
  // The features in effect: the composite-only ones count in composite mode only.
  bool present[NumberOfPorts], gradientOpacity[NumberOfPorts], shadeOn[NumberOfPorts];
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    present[port] = this->InputPresent[port] && (port != Label || composite);
    gradientOpacity[port] = present[port] && composite && port != Label && this->GradientOpacity[port];
    shadeOn[port] = present[port] && composite && port != Label && this->Shade[port];
  }
  const bool mri = present[MRI], ct = present[CT], field = present[Field], label = present[Label];
  if (!mri && !ct && !field && !label)
  {
    vtkErrorMacro("no input present: set an MRI, CT, field or label input");
    return std::string();
  }
  if (!composite && !mri && !ct)
  {
    vtkErrorMacro("maximum intensity, iso-surface and first-hit blends need an MRI or CT input");
    return std::string();
  }
  const int corridors = ct ? this->NumberOfLeadCorridors : 0;
  const int clipPlanes = this->NumberOfClipPlanes;
  const int blobs = composite ? this->NumberOfFields : 0;
  const bool skipping = composite && this->EmptySpaceSkipping;

  std::string declarations, functions, rule, colour, rayRange, init, step, finish, clip, skip;
  const bool needsNormal = blend == vtkVolumeMapper::ISOSURFACE_BLEND ||
    blend == vtkDBSMultiVolumeMapper::FIRST_HIT_NORMAL_BLEND;
  std::string lighting; // composite: gradient opacity and shading of the inputs that use them
  bool anyShade = false;
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    if (!present[port])
    {
      continue;
    }
    const std::string name = InputNames[port];
    declarations += Part("ChannelDeclarations", name);
    rayRange += Part("ChannelRayRange", name);
    if (port == MRI || port == CT)
    {
      colour += Part("ChannelColour", name, port + 1);
      const bool light = gradientOpacity[port] || shadeOn[port];
      if (needsNormal || light)
      {
        functions += Part("ChannelGradient", name);
      }
      if (light)
      {
        declarations += Part("LightingDeclarations", name);
        std::string part = Part("ChannelLighting", name, port + 1);
        part = ReplaceAll(part, "{{GO}}", gradientOpacity[port] ? Part("GradientOpacityStep", name) : "");
        part = ReplaceAll(part, "{{SHADE}}", shadeOn[port] ? Part("ShadeStep", name) : "");
        lighting += part;
        anyShade = anyShade || shadeOn[port];
      }
    }
  }
  std::string fieldLighting;
  if (field && (gradientOpacity[Field] || shadeOn[Field]))
  {
    functions += Part("ChannelGradient", "field");
    declarations += Part("LightingDeclarations", "field");
    fieldLighting = Part("FieldLighting");
    fieldLighting = ReplaceAll(
      fieldLighting, "{{GO}}", gradientOpacity[Field] ? Part("GradientOpacityStep", "field") : "");
    fieldLighting =
      ReplaceAll(fieldLighting, "{{SHADE}}", shadeOn[Field] ? Part("ShadeStep", "field") : "");
    anyShade = anyShade || shadeOn[Field];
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
    rule += ReplaceAll(Part("RuleCT"), "{{CORRIDOR}}", corridors == 0 ? "" : " && !inCorridor(p)");
  }
  if (corridors > 0)
  {
    declarations += Part("CorridorDeclarations", "", 0, corridors);
    functions += Part("CorridorFunctions", "", 0, corridors);
  }
  if (clipPlanes > 0)
  {
    declarations += Part("ClipDeclarations", "", 0, clipPlanes);
    functions += Part("ClipFunctions", "", 0, clipPlanes);
    clip = Part("Clip");
  }
  if (composite)
  {
    declarations += Part("UnitDistanceDeclarations");
    std::string fieldParts;
    if (field)
    {
      fieldParts += ReplaceAll(Part("FieldVolumeStep"), "{{FIELDLIGHT}}\n", fieldLighting);
    }
    if (blobs > 0)
    {
      declarations += Part("BlobDeclarations", "", 0, blobs);
      fieldParts += Part("BlobStep", "", 0, blobs);
    }
    // The label volume last, as in the CPU reference's fieldsOver.
    if (label)
    {
      fieldParts += Part("LabelStep");
    }
    if (skipping)
    {
      declarations += Part("SkipDeclarations");
      skip = Part("SkipStep");
    }
    init = Part("CompositeInit");
    step = ReplaceAll(Part("CompositeStep"), "{{FIELD}}\n", fieldParts);
    step = ReplaceAll(step, "{{LIGHT}}\n", lighting);
    finish = Part("CompositeFinish");
  }
  else if (blend == vtkVolumeMapper::MAXIMUM_INTENSITY_BLEND)
  {
    declarations += Part("TableRangeDeclarations");
    init = Part("MaximumInit");
    step = Part("MaximumStep");
    finish = Part("MaximumFinish");
  }
  else
  {
    // Iso-surface and the first-hit modes: the first sample at the iso value.
    const bool firstHit = blend != vtkVolumeMapper::ISOSURFACE_BLEND;
    declarations += Part(firstHit ? "FirstHitDeclarations" : "IsoDeclarations");
    if (needsNormal)
    {
      std::string gradient;
      if (mri)
      {
        gradient += Part("IsoGradient", InputNames[MRI], MRI + 1);
      }
      if (ct)
      {
        gradient += Part("IsoGradient", InputNames[CT], CT + 1);
      }
      functions += ReplaceAll(Part("IsoFunctions"), "//DBS::IsoGradient\n", gradient);
    }
    init = Part("IsoInit");
    if (firstHit)
    {
      const char* output = needsNormal ? "FirstHitNormalOutput" : "FirstHitPointOutput";
      if (needsNormal && clipPlanes > 0)
      {
        // A cut face's normal is its plane's: remember the last clipped sample.
        functions += Part("ClipFaceFunctions", "", 0, clipPlanes);
        init += Part("ClipFaceInit");
        clip = Part("ClipRemember");
        output = "FirstHitClipFaceOutput";
      }
      step = ReplaceAll(Part("FirstHitStep"), "{{OUTPUT}}", Part(output));
    }
    else
    {
      step = Part("IsoStep");
    }
    finish = Part("IsoFinish");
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

void vtkDBSMultiVolumeShaderComposer::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "BlendMode: " << this->BlendMode << "\n";
  for (int port = 0; port < NumberOfPorts; ++port)
  {
    os << indent << InputNames[port] << ": " << (this->InputPresent[port] ? "present" : "absent")
       << (this->GradientOpacity[port] ? ", gradient opacity" : "")
       << (this->Shade[port] ? ", shade" : "") << "\n";
  }
  os << indent << "NumberOfClipPlanes: " << this->NumberOfClipPlanes << "\n";
  os << indent << "NumberOfLeadCorridors: " << this->NumberOfLeadCorridors << "\n";
  os << indent << "NumberOfFields: " << this->NumberOfFields << "\n";
  os << indent << "EmptySpaceSkipping: " << (this->EmptySpaceSkipping ? "on" : "off") << "\n";
}
