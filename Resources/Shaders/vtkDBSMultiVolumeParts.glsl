// Parts of the generated ray caster (see vtkDBSMultiVolumeFS.glsl). Each
// part starts with a line "//@part NAME"; {{C}} is the input's name (mri, ct,
// field), {{I}} its channel number, {{N}} a count.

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

//@part IsoFunctions
// Gradient by central differences (one voxel) in index space, to world.
vec3 channelNormal(int channel, vec3 p)
{
  vec3 g = vec3(0.0);
  mat4 w2i = mat4(1.0);
//DBS::IsoGradient
  vec3 world = transpose(mat3(w2i)) * g;
  float n = length(world);
  return n > 0.0 ? -world / n : vec3(0.0);
}

//@part IsoGradient
  if (channel == {{I}})
  {
    vec3 index = ({{C}}WorldToIndex * vec4(p, 1.0)).xyz;
    vec3 e = 1.0 / {{C}}Dims;
    vec3 tc = (index + 0.5) / {{C}}Dims;
    g = 0.5 * vec3(texture({{C}}Volume, tc + vec3(e.x, 0, 0)).r - texture({{C}}Volume, tc - vec3(e.x, 0, 0)).r,
      texture({{C}}Volume, tc + vec3(0, e.y, 0)).r - texture({{C}}Volume, tc - vec3(0, e.y, 0)).r,
      texture({{C}}Volume, tc + vec3(0, 0, e.z)).r - texture({{C}}Volume, tc - vec3(0, 0, e.z)).r);
    w2i = {{C}}WorldToIndex;
  }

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
