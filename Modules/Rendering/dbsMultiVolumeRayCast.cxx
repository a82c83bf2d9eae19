// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsMultiVolumeRayCast.h"

#include "vtkObject.h"
#include "vtkRenderer.h"
#include "vtkSetGet.h"

#include <algorithm>
#include <cmath>

namespace dbs
{
namespace multivolume
{

namespace
{
// The shader's functions, one for one (Modules/Rendering/Shaders/vtkDBSMultiVolume*.glsl).

glm::vec4 lookupTable(const std::vector<glm::vec4>& table, glm::vec2 range, float value)
{
  const float u = glm::clamp((value - range.x) / (range.y - range.x), 0.0f, 1.0f);
  const float x = u * static_cast<float>(table.size() - 1);
  const int i0 = std::min(static_cast<int>(std::floor(x)), static_cast<int>(table.size()) - 1);
  const int i1 = std::min(i0 + 1, static_cast<int>(table.size()) - 1);
  return glm::mix(table[i0], table[i1], x - static_cast<float>(i0));
}

float correctOpacity(float a, float unitDistance, float stepMM)
{
  return 1.0f - std::pow(1.0f - glm::clamp(a, 0.0f, 1.0f), stepMM / unitDistance);
}

// GL_LINEAR with clamp-to-edge at texture coordinate (index + 0.5) / dims.
float texel(const Channel& c, glm::vec3 index)
{
  const glm::vec3 top = glm::vec3(c.Dimensions) - 1.0f;
  index = glm::clamp(index, glm::vec3(0.0f), top);
  const glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(index)), c.Dimensions - 1);
  const glm::ivec3 i1 = glm::min(i0 + 1, c.Dimensions - 1);
  const glm::vec3 f = index - glm::vec3(i0);
  auto at = [&c](int x, int y, int z) {
    return c.Values[(static_cast<size_t>(z) * c.Dimensions.y + y) * c.Dimensions.x + x];
  };
  const float c00 = glm::mix(at(i0.x, i0.y, i0.z), at(i1.x, i0.y, i0.z), f.x);
  const float c10 = glm::mix(at(i0.x, i1.y, i0.z), at(i1.x, i1.y, i0.z), f.x);
  const float c01 = glm::mix(at(i0.x, i0.y, i1.z), at(i1.x, i0.y, i1.z), f.x);
  const float c11 = glm::mix(at(i0.x, i1.y, i1.z), at(i1.x, i1.y, i1.z), f.x);
  return glm::mix(glm::mix(c00, c10, f.y), glm::mix(c01, c11, f.y), f.z);
}

bool sampleChannel(const Channel& c, glm::vec3 p, float& value)
{
  const glm::vec3 index = glm::vec3(c.WorldToIndex * glm::vec4(p, 1.0f));
  value = 0.0f;
  const glm::vec3 top = glm::vec3(c.Dimensions) - 1.0f;
  if (glm::any(glm::lessThan(index, glm::vec3(0.0f))) || glm::any(glm::greaterThan(index, top)))
  {
    return false;
  }
  value = texel(c, index);
  return true;
}

void rayRange(const Channel& c, glm::vec3 o, glm::vec3 d, glm::vec2& range)
{
  const glm::vec3 io = glm::vec3(c.WorldToIndex * glm::vec4(o, 1.0f));
  const glm::vec3 id = glm::mat3(c.WorldToIndex) * d;
  glm::vec3 safe;
  for (int a = 0; a < 3; ++a)
  {
    safe[a] = std::abs(id[a]) < 1e-12f ? 1e-12f : id[a];
  }
  const glm::vec3 t0 = (glm::vec3(0.0f) - io) / safe;
  const glm::vec3 t1 = (glm::vec3(c.Dimensions) - 1.0f - io) / safe;
  const glm::vec3 lo = glm::min(t0, t1);
  const glm::vec3 hi = glm::max(t0, t1);
  const float enter = std::max(std::max(lo.x, lo.y), lo.z);
  const float leave = std::min(std::min(hi.x, hi.y), hi.z);
  if (enter < leave)
  {
    range = glm::vec2(std::min(range.x, enter), std::max(range.y, leave));
  }
}

bool insideClip(const Scene& s, glm::vec3 p)
{
  for (const glm::vec4& plane : s.ClipPlanes)
  {
    if (glm::dot(glm::vec3(plane), p) + plane.w < 0.0f)
    {
      return false;
    }
  }
  return true;
}

// clipFaceNormal: minus the normal of the first plane q is outside of and p inside.
glm::vec3 clipFaceNormal(const Scene& s, glm::vec3 q, glm::vec3 p)
{
  for (const glm::vec4& plane : s.ClipPlanes)
  {
    if (glm::dot(glm::vec3(plane), q) + plane.w < 0.0f && glm::dot(glm::vec3(plane), p) + plane.w >= 0.0f)
    {
      return -glm::vec3(plane);
    }
  }
  return glm::vec3(0.0f);
}

bool inCorridor(const Scene& s, glm::vec3 p)
{
  for (const auto& c : s.Corridors)
  {
    const glm::vec3 ab = c.B - c.A;
    const float t = glm::clamp(glm::dot(p - c.A, ab) / std::max(glm::dot(ab, ab), 1e-12f), 0.0f, 1.0f);
    if (glm::length(p - c.A - t * ab) < c.Radius)
    {
      return true;
    }
  }
  return false;
}

int fusedChannel(const Scene& s, glm::vec3 p, float& value)
{
  value = 0.0f;
  const Channel& mri = s.Channels[Scene::MRI];
  const Channel& ct = s.Channels[Scene::CT];
  if (mri.Present && sampleChannel(mri, p, value) && value > s.BrainThreshold)
  {
    return 1;
  }
  if (ct.Present && sampleChannel(ct, p, value) && value >= s.BoneThreshold &&
    (s.Corridors.empty() || !inCorridor(s, p)))
  {
    return 2;
  }
  return 0;
}

glm::vec4 channelColour(const Scene& s, int channel, float value)
{
  if (channel == 0)
  {
    return glm::vec4(0.0f);
  }
  const Channel& c = s.Channels[channel - 1];
  return lookupTable(c.Table, c.TableRange, value);
}

// {{C}}Gradient: central differences over one voxel in index space, to
// value per world mm by the chain rule.
glm::vec3 channelGradient(const Channel& c, glm::vec3 p)
{
  const glm::vec3 index = glm::vec3(c.WorldToIndex * glm::vec4(p, 1.0f));
  const glm::vec3 g = 0.5f *
    glm::vec3(texel(c, index + glm::vec3(1, 0, 0)) - texel(c, index - glm::vec3(1, 0, 0)),
      texel(c, index + glm::vec3(0, 1, 0)) - texel(c, index - glm::vec3(0, 1, 0)),
      texel(c, index + glm::vec3(0, 0, 1)) - texel(c, index - glm::vec3(0, 0, 1)));
  return glm::transpose(glm::mat3(c.WorldToIndex)) * g;
}

glm::vec3 channelNormal(const Scene& s, int channel, glm::vec3 p)
{
  const glm::vec3 world = channelGradient(s.Channels[channel - 1], p);
  const float n = glm::length(world);
  return n > 0.0f ? -world / n : glm::vec3(0.0f);
}

glm::vec3 shade(glm::vec3 c, glm::vec3 g, glm::vec3 dir, glm::vec4 lighting)
{
  const float gm = glm::length(g);
  const float ndotl = gm > 0.0f ? std::abs(glm::dot(g, dir)) / gm : 0.0f;
  const float specular = ndotl > 0.0f ? std::pow(ndotl, lighting.w) : 0.0f;
  return glm::clamp(c * (lighting.x + lighting.y * ndotl) + lighting.z * specular, 0.0f, 1.0f);
}

// {{C}}Lighting and FieldLighting: the gradient opacity and shading of
// input c on its sample colour at p (composite mode; as set per input).
glm::vec4 lightSample(const Channel& c, glm::vec3 p, glm::vec3 dir, glm::vec4 colour)
{
  if (c.GradientOpacity || c.Shade)
  {
    const glm::vec3 g = channelGradient(c, p);
    if (c.GradientOpacity)
    {
      colour.a *= lookupTable(c.GradientTable, c.GradientRange, glm::length(g)).a;
    }
    if (c.Shade)
    {
      colour = glm::vec4(shade(glm::vec3(colour), g, dir, c.Lighting), colour.a);
    }
  }
  return colour;
}

bool sampleLabel(const Channel& c, glm::vec3 p, float& label)
{
  const glm::vec3 index = glm::vec3(c.WorldToIndex * glm::vec4(p, 1.0f));
  label = 0.0f;
  const glm::vec3 top = glm::vec3(c.Dimensions) - 1.0f;
  if (glm::any(glm::lessThan(index, glm::vec3(0.0f))) || glm::any(glm::greaterThan(index, top)))
  {
    return false;
  }
  const glm::ivec3 v = glm::min(glm::ivec3(glm::floor(index + 0.5f)), c.Dimensions - 1);
  label = c.Values[(static_cast<size_t>(v.z) * c.Dimensions.y + v.y) * c.Dimensions.x + v.x];
  return true;
}

// Field volume and parametric fields over the tissue sample s.
glm::vec4 fieldsOver(const Scene& sc, glm::vec3 p, glm::vec3 dir, glm::vec4 s)
{
  const Channel& field = sc.Channels[Scene::Field];
  float fieldValue;
  if (field.Present && sampleChannel(field, p, fieldValue))
  {
    const glm::vec4 f =
      lightSample(field, p, dir, lookupTable(field.Table, field.TableRange, fieldValue));
    const float fa = correctOpacity(f.a, field.UnitDistance, sc.StepMM);
    s = glm::vec4(glm::vec3(f) * fa, fa) + (1.0f - fa) * s;
  }
  for (const glm::mat4& blob : sc.Blobs)
  {
    const float rho = glm::length(glm::vec3(blob * glm::vec4(p, 1.0f)));
    if (rho <= sc.BlobTableRange.y)
    {
      const glm::vec4 f = lookupTable(sc.BlobTable, sc.BlobTableRange, rho);
      const float fa = correctOpacity(f.a, sc.BlobUnitDistance, sc.StepMM);
      s = glm::vec4(glm::vec3(f) * fa, fa) + (1.0f - fa) * s;
    }
  }
  const Channel& label = sc.Channels[Scene::Label];
  float labelValue;
  if (label.Present && sampleLabel(label, p, labelValue))
  {
    const float entry = std::floor(labelValue + 0.5f) - label.TableRange.x;
    if (entry >= 0.0f && entry < static_cast<float>(label.Table.size()))
    {
      const glm::vec4 f = label.Table[static_cast<size_t>(entry)];
      const float fa = correctOpacity(f.a, label.UnitDistance, sc.StepMM);
      s = glm::vec4(glm::vec3(f) * fa, fa) + (1.0f - fa) * s;
    }
  }
  return s;
}

/// Where a first-hit ray stopped.
struct Hit
{
  bool Found = false;
  int Channel = 0;
  float Before = 0.0f; // the previous sample's t (or the range start)
  float At = 0.0f;     // the hit sample's t
  bool ClipFace = false; // the sample before was clipped away: a cut face
  glm::vec3 FaceNormal{ 0.0f };
  glm::vec3 Origin{ 0.0f };
  glm::vec3 Direction{ 0.0f };
};

glm::vec4 castRay(const Scene& s, glm::vec2 texCoord, float depth, Hit* hit = nullptr)
{
  const glm::vec2 ndc = 2.0f * texCoord - 1.0f;
  const glm::vec4 nearH = s.NDCToWorld * glm::vec4(ndc, -1.0f, 1.0f);
  const glm::vec4 farH = s.NDCToWorld * glm::vec4(ndc, 1.0f, 1.0f);
  const glm::vec3 nearP = glm::vec3(nearH) / nearH.w;
  const glm::vec3 farP = glm::vec3(farH) / farH.w;
  const glm::vec3 dir = glm::normalize(farP - nearP);
  float tMax = glm::length(farP - nearP);
  if (depth < 1.0f)
  {
    const glm::vec4 hitH = s.NDCToWorld * glm::vec4(ndc, 2.0f * depth - 1.0f, 1.0f);
    tMax = std::min(tMax, glm::dot(glm::vec3(hitH) / hitH.w - nearP, dir));
  }
  glm::vec2 range(1e30f, -1e30f);
  for (const Channel& c : s.Channels)
  {
    if (c.Present)
    {
      rayRange(c, nearP, dir, range);
    }
  }
  range.x = std::max(range.x, 0.0f);
  range.y = std::min(range.y, tMax);
  if (range.x >= range.y)
  {
    return glm::vec4(0.0f);
  }
  glm::vec4 colour(0.0f);
  float best = -1.0f;
  int bestChannel = 0;
  float bestValue = 0.0f;
  int clippedK = -2; // the last clipped sample (cut faces in the first-hit normal)
  for (int k = 0; k < s.MaximumSteps; ++k)
  {
    const float t = range.x + (static_cast<float>(k) + 0.5f) * s.StepMM;
    if (t >= range.y)
    {
      break;
    }
    const glm::vec3 p = nearP + t * dir;
    if (!insideClip(s, p))
    {
      clippedK = k;
      continue;
    }
    float value;
    const int channel = fusedChannel(s, p, value);
    if (s.BlendMode == Scene::Composite)
    {
      glm::vec4 sample(0.0f);
      if (channel != 0)
      {
        const glm::vec4 c =
          lightSample(s.Channels[channel - 1], p, dir, channelColour(s, channel, value));
        const float a = correctOpacity(c.a, s.Channels[channel - 1].UnitDistance, s.StepMM);
        sample = glm::vec4(glm::vec3(c) * a, a);
      }
      sample = fieldsOver(s, p, dir, sample);
      colour += (1.0f - colour.a) * sample;
      if (colour.a >= 0.995f)
      {
        break;
      }
    }
    else if (s.BlendMode == Scene::Maximum)
    {
      if (channel != 0)
      {
        const glm::vec2 r = s.Channels[channel - 1].TableRange;
        const float level = (value - r.x) / (r.y - r.x);
        if (level > best)
        {
          best = level;
          bestChannel = channel;
          bestValue = value;
        }
      }
    }
    else if (channel != 0 && value >= s.Channels[channel - 1].IsoValue &&
      s.BlendMode != Scene::IsoSurface)
    {
      const bool face = k == clippedK + 1 && !s.ClipPlanes.empty();
      const glm::vec3 faceNormal = face ? clipFaceNormal(s, p - s.StepMM * dir, p) : glm::vec3(0.0f);
      if (hit)
      {
        hit->ClipFace = face;
        hit->FaceNormal = faceNormal;
        hit->Found = true;
        hit->Channel = channel;
        hit->At = t;
        hit->Before = std::max(range.x, t - s.StepMM);
        hit->Origin = nearP;
        hit->Direction = dir;
      }
      if (s.BlendMode == Scene::FirstHitPoint)
      {
        return glm::vec4(
          glm::clamp((p - s.BoundsMin) / (s.BoundsMax - s.BoundsMin), 0.0f, 1.0f), 1.0f);
      }
      return glm::vec4((face ? faceNormal : channelNormal(s, channel, p)) * 0.5f + 0.5f, 1.0f);
    }
    else if (channel != 0 && value >= s.Channels[channel - 1].IsoValue)
    {
      const glm::vec3 n = channelNormal(s, channel, p);
      const glm::vec3 l = -dir;
      const float diffuse = std::abs(glm::dot(n, l));
      const float specular = std::pow(std::max(std::abs(glm::dot(n, l)), 0.0f), s.SpecularPower);
      const glm::vec3 c = glm::vec3(channelColour(s, channel, value));
      return glm::vec4(glm::clamp(c * (s.Shading.x + s.Shading.y * diffuse) + s.Shading.z * specular,
                         0.0f, 1.0f),
        1.0f);
    }
  }
  if (s.BlendMode == Scene::Maximum)
  {
    const glm::vec4 c = channelColour(s, bestChannel, bestValue);
    return glm::vec4(glm::vec3(c) * c.a, c.a);
  }
  return colour;
}
} // namespace

glm::vec4 CastRay(const Scene& scene, glm::vec2 texCoord, float depth)
{
  return castRay(scene, texCoord, depth);
}

bool PickFirstHit(vtkObject* reporter, const Scene& drawn, vtkRenderer* renderer, double x,
  double y, double point[3], double normal[3])
{
  if (!drawn.Channels[Scene::MRI].Present && !drawn.Channels[Scene::CT].Present)
  {
    vtkErrorWithObjectMacro(reporter, "PickFirstHit needs an MRI or CT input");
    return false;
  }
  // Whatever the mapper draws, the pick looks for the first hit.
  Scene scene = drawn;
  scene.BlendMode = Scene::FirstHitPoint;
  int size[2], origin[2];
  renderer->GetTiledSizeAndOrigin(size, size + 1, origin, origin + 1);
  if (size[0] < 1 || size[1] < 1)
  {
    vtkErrorWithObjectMacro(reporter, "PickFirstHit: the renderer has no pixels (render the window first)");
    return false;
  }
  // Pixel (x, y) of the window; its centre in the viewport's [0, 1] texture coordinates.
  const glm::vec2 texCoord(
    (x - origin[0] + 0.5) / size[0], (y - origin[1] + 0.5) / size[1]);
  Hit hit;
  castRay(scene, texCoord, 1.0f, &hit);
  if (!hit.Found)
  {
    return false;
  }
  // Bisection between the last sample below and the hit: the input's value
  // crosses its iso value there (12 halvings: step / 4096).
  const Channel& input = scene.Channels[hit.Channel - 1];
  float below = hit.Before, above = hit.At;
  for (int i = 0; i < 12; ++i)
  {
    const float middle = 0.5f * (below + above);
    float value;
    const int channel = fusedChannel(scene, hit.Origin + middle * hit.Direction, value);
    if (channel == hit.Channel && value >= input.IsoValue &&
      insideClip(scene, hit.Origin + middle * hit.Direction))
    {
      above = middle;
    }
    else
    {
      below = middle;
    }
  }
  const glm::vec3 p = hit.Origin + above * hit.Direction;
  // On a cut face the surface is the clipping plane.
  const glm::vec3 n = hit.ClipFace ? hit.FaceNormal : channelNormal(scene, hit.Channel, p);
  for (int k = 0; k < 3; ++k)
  {
    point[k] = p[k];
    normal[k] = n[k];
  }
  return true;
}

} // namespace multivolume
} // namespace dbs
