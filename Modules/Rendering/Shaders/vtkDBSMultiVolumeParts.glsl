// Parts of the generated ray caster (see vtkDBSMultiVolumeFS.glsl). Each
// part starts with a line "//@part NAME"; {{C}} is the input's name (mri, ct,
// field, label), {{I}} its channel number, {{N}} a count.

//@part ChannelDeclarations
uniform sampler3D {{C}}Volume;
uniform mat4 {{C}}WorldToIndex;
uniform vec3 {{C}}Dims;
uniform sampler2D {{C}}Table;
uniform vec3 {{C}}TableRange;
uniform float {{C}}UnitDistance;

//@part ChannelRayRange
  rayRange({{C}}WorldToIndex, {{C}}Dims, nearP, dir, range);

//@part ChannelColour
  if (channel == {{I}})
  {
    return lookupTable({{C}}Table, {{C}}TableRange, value);
  }

//@part RuleMRI
  // Inside the brain (MRI > brain threshold) the MRI contributes.
  if (sampleChannel(mriVolume, mriWorldToIndex, mriDims, p, value) && value > brainThreshold)
  {
    return 1;
  }

//@part RuleCT
  // Elsewhere the CT contributes where it is bone.
  if (sampleChannel(ctVolume, ctWorldToIndex, ctDims, p, value) && value >= boneThreshold{{CORRIDOR}})
  {
    return 2;
  }

//@part RuleDeclarations
uniform float brainThreshold;
uniform float boneThreshold;

//@part ClipDeclarations
uniform vec4 clipPlanes[{{N}}];

//@part ClipFunctions
bool insideClip(vec3 p)
{
  for (int i = 0; i < {{N}}; ++i)
  {
    if (dot(clipPlanes[i].xyz, p) + clipPlanes[i].w < 0.0)
    {
      return false;
    }
  }
  return true;
}

//@part Clip
    if (!insideClip(p))
    {
      continue;
    }

//@part CorridorDeclarations
uniform vec3 corridorA[{{N}}];
uniform vec3 corridorB[{{N}}];
uniform float corridorRadius[{{N}}];

//@part CorridorFunctions
// Brain mode: the CT is removed within each lead's corridor.
bool inCorridor(vec3 p)
{
  for (int i = 0; i < {{N}}; ++i)
  {
    vec3 ab = corridorB[i] - corridorA[i];
    float s = clamp(dot(p - corridorA[i], ab) / max(dot(ab, ab), 1e-12), 0.0, 1.0);
    if (length(p - corridorA[i] - s * ab) < corridorRadius[i])
    {
      return true;
    }
  }
  return false;
}

//@part BlobDeclarations
uniform mat4 blobWorldToUnit[{{N}}];
uniform sampler2D blobTable;
uniform vec3 blobTableRange;
uniform float blobUnitDistance;

//@part CompositeInit
  vec4 colour = vec4(0.0);

//@part CompositeStep
    vec4 s = vec4(0.0);
    if (channel != 0)
    {
      vec4 c = channelColour(channel, value);
{{LIGHT}}
      float a = correctOpacity(c.a, channel == 1 ? unitDistance.x : unitDistance.y);
      s = vec4(c.rgb * a, a);
    }
{{FIELD}}
    colour += (1.0 - colour.a) * s;
    if (colour.a >= 0.995)
    {
      break;
    }

//@part FieldVolumeStep
    // The field volume lies over the tissue at the same sample.
    float fieldValue;
    if (sampleChannel(fieldVolume, fieldWorldToIndex, fieldDims, p, fieldValue))
    {
      vec4 f = lookupTable(fieldTable, fieldTableRange, fieldValue);
{{FIELDLIGHT}}
      float fa = correctOpacity(f.a, fieldUnitDistance);
      s = vec4(f.rgb * fa, fa) + (1.0 - fa) * s;
    }

//@part BlobStep
    // Parametric fields: colour and opacity against rho = |unit-sphere coordinates|.
    for (int b = 0; b < {{N}}; ++b)
    {
      float rho = length((blobWorldToUnit[b] * vec4(p, 1.0)).xyz);
      if (rho <= blobTableRange.y)
      {
        vec4 f = lookupTable(blobTable, blobTableRange, rho);
        float fa = correctOpacity(f.a, blobUnitDistance);
        s = vec4(f.rgb * fa, fa) + (1.0 - fa) * s;
      }
    }

//@part CompositeFinish
  gl_FragData[0] = colour;

//@part UnitDistanceDeclarations
uniform vec2 unitDistance;

//@part MaximumInit
  float best = -1.0;
  int bestChannel = 0;
  float bestValue = 0.0;

//@part MaximumStep
    // The sample with the highest intensity, normalised to its table's range.
    if (channel != 0)
    {
      vec3 range3 = channel == 1 ? tableRanges[0] : tableRanges[1];
      float level = (value - range3.x) / (range3.y - range3.x);
      if (level > best)
      {
        best = level;
        bestChannel = channel;
        bestValue = value;
      }
    }

//@part MaximumFinish
  vec4 c = channelColour(bestChannel, bestValue);
  gl_FragData[0] = vec4(c.rgb * c.a, c.a);

//@part TableRangeDeclarations
uniform vec3 tableRanges[2];

//@part IsoDeclarations
uniform vec2 isoValues;
uniform vec4 shading; // ambient, diffuse, specular, specular power

//@part ChannelGradient
// Gradient of {{C}} at p in value per world mm: central differences over one
// voxel in index space, taken to world by the chain rule (transpose of the
// world-to-index matrix), so anisotropic spacing and the direction matrix count.
vec3 {{C}}Gradient(vec3 p)
{
  vec3 index = ({{C}}WorldToIndex * vec4(p, 1.0)).xyz;
  vec3 e = 1.0 / {{C}}Dims;
  vec3 tc = (index + 0.5) / {{C}}Dims;
  vec3 g = 0.5 * vec3(texture({{C}}Volume, tc + vec3(e.x, 0, 0)).r - texture({{C}}Volume, tc - vec3(e.x, 0, 0)).r,
    texture({{C}}Volume, tc + vec3(0, e.y, 0)).r - texture({{C}}Volume, tc - vec3(0, e.y, 0)).r,
    texture({{C}}Volume, tc + vec3(0, 0, e.z)).r - texture({{C}}Volume, tc - vec3(0, 0, e.z)).r);
  return transpose(mat3({{C}}WorldToIndex)) * g;
}

//@part IsoFunctions
// The outward surface normal: minus the normalised gradient.
vec3 channelNormal(int channel, vec3 p)
{
  vec3 world = vec3(0.0);
//DBS::IsoGradient
  float n = length(world);
  return n > 0.0 ? -world / n : vec3(0.0);
}

//@part IsoGradient
  if (channel == {{I}})
  {
    world = {{C}}Gradient(p);
  }

//@part LightingDeclarations
uniform sampler2D {{C}}GradientTable;
uniform vec3 {{C}}GradientRange;
uniform vec4 {{C}}Lighting; // ambient, diffuse, specular, specular power

//@part ShadeFunctions
// Blinn-Phong with a headlight along the ray (light = view = -dir, so the
// half vector is the light), two-sided: VTK's ambient + diffuse |n.l| colour
// plus white specular |n.h|^power. A zero gradient leaves the ambient term.
vec3 shade(vec3 c, vec3 g, vec3 dir, vec4 lighting)
{
  float gm = length(g);
  float ndotl = gm > 0.0 ? abs(dot(g, dir)) / gm : 0.0;
  float specular = ndotl > 0.0 ? pow(ndotl, lighting.w) : 0.0;
  return clamp(c * (lighting.x + lighting.y * ndotl) + lighting.z * specular, 0.0, 1.0);
}

//@part ChannelLighting
      if (channel == {{I}})
      {
        vec3 g = {{C}}Gradient(p);
{{GO}}{{SHADE}}      }

//@part FieldLighting
      {
        // Gradient opacity and shading of the field volume.
        vec3 g = fieldGradient(p);
        vec4 c = f;
{{GO}}{{SHADE}}        f = c;
      }

//@part GradientOpacityStep
        // Gradient opacity: the property's function of |grad| (value/mm).
        c.a *= lookupTable({{C}}GradientTable, {{C}}GradientRange, length(g)).a;

//@part ShadeStep
        c.rgb = shade(c.rgb, g, dir, {{C}}Lighting);

//@part LabelFunctions
// Nearest-neighbour label at p (labels are not interpolated); false outside
// the box of voxel centres.
bool sampleLabel(vec3 p, out float label)
{
  vec3 index = (labelWorldToIndex * vec4(p, 1.0)).xyz;
  label = 0.0;
  if (any(lessThan(index, vec3(0.0))) || any(greaterThan(index, labelDims - 1.0)))
  {
    return false;
  }
  ivec3 voxel = min(ivec3(floor(index + 0.5)), ivec3(labelDims) - 1);
  label = texelFetch(labelVolume, voxel, 0).r;
  return true;
}

//@part LabelStep
    // The label volume lies over the tissue at the same sample: one table
    // entry per integer label (labelTableRange.x is the first).
    float labelValue;
    if (sampleLabel(p, labelValue))
    {
      float entry = floor(labelValue + 0.5) - labelTableRange.x;
      if (entry >= 0.0 && entry < labelTableRange.z)
      {
        vec4 f = texelFetch(labelTable, ivec2(int(entry), 0), 0);
        float fa = correctOpacity(f.a, labelUnitDistance);
        s = vec4(f.rgb * fa, fa) + (1.0 - fa) * s;
      }
    }

//@part FirstHitDeclarations
uniform vec2 isoValues;
uniform vec3 boundsMin;
uniform vec3 boundsMax;

//@part FirstHitStep
    // First hit, as the iso-surface: the first sample at or above its
    // input's iso value; the output encodes where it is or its normal.
    if (channel != 0 && value >= (channel == 1 ? isoValues.x : isoValues.y))
    {
{{OUTPUT}}      break;
    }

//@part FirstHitPointOutput
      // The world point, normalised to the inputs' box: RGB = (p - min) / (max - min).
      colour = vec4(clamp((p - boundsMin) / (boundsMax - boundsMin), 0.0, 1.0), 1.0);

//@part FirstHitNormalOutput
      // The outward normal as RGB = n * 0.5 + 0.5.
      colour = vec4(channelNormal(channel, p) * 0.5 + 0.5, 1.0);

//@part FirstHitClipFaceOutput
      // The outward normal as RGB = n * 0.5 + 0.5; on a cut face (the sample
      // before was clipped away) it is the cutting plane's outward normal.
      vec3 n = k == clippedK + 1 ? clipFaceNormal(p - stepMM * dir, p) : channelNormal(channel, p);
      colour = vec4(n * 0.5 + 0.5, 1.0);

//@part ClipFaceFunctions
// The outward normal of the cut face between q (clipped) and p (kept): minus
// the normal of the first plane that q is outside of and p inside.
vec3 clipFaceNormal(vec3 q, vec3 p)
{
  for (int i = 0; i < {{N}}; ++i)
  {
    if (dot(clipPlanes[i].xyz, q) + clipPlanes[i].w < 0.0 && dot(clipPlanes[i].xyz, p) + clipPlanes[i].w >= 0.0)
    {
      return -clipPlanes[i].xyz;
    }
  }
  return vec3(0.0);
}

//@part ClipRemember
    if (!insideClip(p))
    {
      clippedK = k;
      continue;
    }

//@part ClipFaceInit
  int clippedK = -2;

//@part IsoInit
  vec4 colour = vec4(0.0);

//@part IsoStep
    // First hit: the first sample at or above its input's iso value, shaded
    // (Blinn-Phong, headlight).
    if (channel != 0 && value >= (channel == 1 ? isoValues.x : isoValues.y))
    {
      vec3 n = channelNormal(channel, p);
      vec3 l = -dir;
      float diffuse = abs(dot(n, l));
      float specular = pow(max(abs(dot(n, l)), 0.0), shading.w);
      vec3 c = channelColour(channel, value).rgb;
      colour = vec4(clamp(c * (shading.x + shading.y * diffuse) + shading.z * specular, 0.0, 1.0), 1.0);
      break;
    }

//@part IsoFinish
  gl_FragData[0] = colour;

//@part SkipDeclarations
uniform sampler3D skipGrid;
uniform vec3 skipOrigin;
uniform float skipCell;
uniform vec3 skipDims;

//@part SkipStep
    // Empty-space skipping: in a cell of the occupancy grid where no input
    // can contribute, go on with the first sample past the cell. Samples
    // stay at t_k, so the image is the one without skipping.
    vec3 cell = floor((p - skipOrigin) / skipCell);
    if (all(greaterThanEqual(cell, vec3(0.0))) && all(lessThan(cell, skipDims)) &&
      texelFetch(skipGrid, ivec3(cell), 0).r == 0.0)
    {
      vec3 lo = skipOrigin + cell * skipCell;
      vec3 safeDir = vec3(abs(dir.x) < 1e-12 ? 1e-12 : dir.x, abs(dir.y) < 1e-12 ? 1e-12 : dir.y,
        abs(dir.z) < 1e-12 ? 1e-12 : dir.z);
      vec3 t1 = (lo - nearP) / safeDir;
      vec3 t2 = (lo + skipCell - nearP) / safeDir;
      vec3 tFar = max(t1, t2);
      float leave = min(min(tFar.x, tFar.y), tFar.z);
      k = max(k, int(ceil((leave - range.x) / stepMM - 0.5)) - 1);
      continue;
    }
