"""vtkDBSMultiVolumeShaderComposer without an OpenGL context: the fragment
shader composed for a feature set holds the code of the features present and
nothing of the others, features of one blend mode are ignored in the others,
bad feature sets are errors, and the text of a set of feature sets is pinned
(sha256) to what vtkDBSMultiVolumeMapper generated before the composer was
split out of it (the mapper's own text for the same features is checked
against the composer's in test_render_shader_composer.py)."""
import hashlib
import itertools

import pytest

from dbsplan.vtkDBSRendering import vtkDBSMultiVolumeMapper, vtkDBSMultiVolumeShaderComposer

INPUTS = ("mri", "ct", "field", "label")
PORT = {name: port for port, name in enumerate(INPUTS)}
BLENDS = {
    "composite": vtkDBSMultiVolumeMapper.COMPOSITE_BLEND,
    "maximum": vtkDBSMultiVolumeMapper.MAXIMUM_INTENSITY_BLEND,
    "iso": vtkDBSMultiVolumeMapper.ISOSURFACE_BLEND,
    "point": vtkDBSMultiVolumeMapper.FIRST_HIT_POINT_BLEND,
    "normal": vtkDBSMultiVolumeMapper.FIRST_HIT_NORMAL_BLEND,
}


def features(blend="composite", inputs=("mri",), gradient=(), shade=(), clip=0, corridors=0,
             fields=0, skip=False):
    return dict(blend=blend, inputs=tuple(inputs), gradient=tuple(gradient), shade=tuple(shade),
                clip=clip, corridors=corridors, fields=fields, skip=skip)


def composer_for(f):
    composer = vtkDBSMultiVolumeShaderComposer()
    composer.SetBlendMode(BLENDS[f["blend"]])
    for name in f["inputs"]:
        composer.SetInputPresent(PORT[name], True)
    for name in f["gradient"]:
        composer.SetGradientOpacity(PORT[name], True)
    for name in f["shade"]:
        composer.SetShade(PORT[name], True)
    composer.SetNumberOfClipPlanes(f["clip"])
    composer.SetNumberOfLeadCorridors(f["corridors"])
    composer.SetNumberOfFields(f["fields"])
    composer.SetEmptySpaceSkipping(f["skip"])
    return composer


def compose(f):
    return composer_for(f).GetFragmentShaderSource()


# The 39 distinct fragment shaders that vtkDBSMultiVolumeMapper generated for
# the scenes of the render tests before the composer was split out of it
# (70a6a3e; dumped at each render), with the feature sets that compose them.
# A change to the GLSL files or to the composition changes them on purpose
# only: then record the new hashes.
PINNED = [
    (features(),
     "7db65a30ccd36f3f7da8620a381b6cd814a16d3376a81240648b3beb4361c5b7"),
    (features(skip=True),
     "f111c0a1d95b36ecdd289740f73f0fb280b5b3415ff7f7308f046217839f1255"),
    (features(gradient=('mri',), skip=True),
     "dca1cbcd792c6928d4b1553fb1b7fe8d90f13d287131fc7f1507948a9340ec10"),
    (features(gradient=('mri',), shade=('mri',), skip=True),
     "a2a0690a56588d331e2aa3b89a0b95e59896d59889c64d2ed5d7b5623fe29a0c"),
    (features(inputs=('mri', 'ct'), skip=True),
     "062242c5dc82b7a3f1c6838297a92a155cf783a5ab791b2b9f2e1e8db141ef0b"),
    (features(inputs=('mri', 'ct'), corridors=2, skip=True),
     "793f9ac48da9bfcfd96763af69dd6952001dfa1f77f67e1f286cf2dfd3f34160"),
    (features(inputs=('mri', 'ct'), corridors=2, fields=2, skip=True),
     "e9a211001fde67b94ca6f98cb9ad517d9efaf62447d7d6999e50ef3353c2543b"),
    (features(inputs=('mri', 'ct'), corridors=2, fields=3, skip=True),
     "e2129a22e914d10bc20d4d4187bc1a50e1d3fdcca48d799dcf2f9287c0604b6b"),
    (features(inputs=('mri', 'ct'), clip=1, skip=True),
     "ff735b11ccaefec1518a94e877cd9af7f942656442b4cb22a465ab0aafeb94cd"),
    (features(inputs=('mri', 'ct'), clip=1, corridors=1, skip=True),
     "7099900c1cffdbf81564af9561b202127fc08bd39ba2476d6298510a12d71855"),
    (features(inputs=('mri', 'ct'), clip=1, corridors=1, fields=1, skip=True),
     "8d9d3babbd3dee3deb4a319fa1a100523c430d1c6da2dd421c6d73a975372af2"),
    (features(inputs=('mri', 'ct'), clip=1, corridors=2, fields=3, skip=True),
     "b3bc88f563e4b7044488dbd5d652379e2537f2f6891c582e882214ee709f7763"),
    (features(inputs=('mri', 'ct'), clip=7, skip=True),
     "0f7c0e24b8d63022b676a5e210152c3e06dd5df72f56b2cb1b08ba7546d5a2ed"),
    (features(inputs=('mri', 'ct'), shade=('ct',), skip=True),
     "6f244edfba56efa58f82ebe61a8835034a9c51db8a8e8cc94bb0ab87103b2bfe"),
    (features(inputs=('mri', 'ct'), shade=('mri', 'ct'), skip=True),
     "eb0f7b479b8bcf4a54253c5503c901a2f381b974b084940b70a635c2415e46db"),
    (features(inputs=('mri', 'ct'), gradient=('mri',), skip=True),
     "4aafefc53e69b12428c4dbfcf83591f8139205538a7e2e6dae66c8e6ea548604"),
    (features(inputs=('mri', 'ct'), gradient=('ct',), shade=('mri', 'ct'), clip=1, skip=True),
     "cea8e7a43186f24fc9dc4673b427fa1f9b700e345cea702525e8164e63586579"),
    (features(inputs=('mri', 'field'), skip=True),
     "96b7ed85ff30db259c9279bc3c7525b82ade3f9ad1804478cdfdcee6b04742ec"),
    (features(inputs=('mri', 'field'), gradient=('field',), shade=('field',), skip=True),
     "de9f0a0fca1fa1863b6db9b51815e80e483fb3b2124387e90a364dfbc63da518"),
    (features(inputs=('mri', 'label'), skip=True),
     "42eedc13615df16bcc85a3d7991914fca79f63751e887d68b2722d88e345b6d7"),
    (features(inputs=('mri', 'ct', 'field'), clip=1, corridors=1, skip=True),
     "4465bb801231c8c03b97442b8f728ff2acbbf6f2bd4f7847f646107e7e8582fb"),
    (features(inputs=('mri', 'ct', 'field'), clip=1, corridors=2, fields=3, skip=True),
     "db6af8a88398fd5d32c16032f52d952ead67f70ed3d0639d447cd9e0d6db0096"),
    (features(inputs=('mri', 'ct', 'field'), clip=7, skip=True),
     "902e29a093c91bb291b7947bde105b26910a66fb0979736c9ad7a8c55bbd3d87"),
    (features(inputs=('mri', 'ct', 'label'), skip=True),
     "15ec1615cd35f1ac3a8cd168c9999916e1c7722f5d70513af766288772c2688c"),
    (features(inputs=('mri', 'ct', 'label'), clip=1, corridors=2, skip=True),
     "bda700abfdd9da018a10b1c980d3a4d3b326ed62b2ea1cec807e37ed2ad5bbee"),
    (features(inputs=('mri', 'field', 'label'), fields=1, skip=True),
     "db207b063a152c8f6bf51b53b431c7e54950b2986741ea9ff3e8315b9d48c694"),
    (features(inputs=('mri', 'ct', 'field', 'label'), shade=('ct',), clip=1, fields=1),
     "5d517dea63efcf76c558d67c9ba26efa0784fc2a45b13938b086f390637af97e"),
    (features(inputs=('mri', 'ct', 'field', 'label'), shade=('ct',), clip=1, fields=1, skip=True),
     "85b71a8a0f5d93d41783d54d775fe624162957c259855c93e426693c28302e18"),
    (features(blend='maximum'),
     "f3a6514b85f32b7036f022ecf2129cb3a71b18960f05b7caf6bf435f94154a74"),
    (features(blend='maximum', inputs=('mri', 'ct')),
     "f78756522458d9e602a8212b0c2a25557c2e425db7154b03affe5af1f8e87f50"),
    (features(blend='maximum', inputs=('mri', 'ct'), clip=1),
     "9100261fbab91385cac88e19fca5ad13f1473c43ecf43b83608744bdbe010b08"),
    (features(blend='iso', inputs=('mri', 'ct')),
     "995ca69d919f19a7f06fb8cee817a998e36d83012b44061b0b025b11257b3a5c"),
    (features(blend='point'),
     "cf6651cda256dd70345cc17e4304410fb6283e9e151eca438bf6f15d6e6ecc1e"),
    (features(blend='point', clip=1),
     "1afbd3e873f00dea5e4f111d96ff9ac936d54ccfd43e631f2e0a544d7d0ebdb8"),
    (features(blend='point', inputs=('mri', 'ct')),
     "93c1bd44cc74d1953770ab13d62e0be280289746eb58ef004a49a072d912bbc7"),
    (features(blend='normal'),
     "77bfa23be3f66e6da91ef6b7326b6027cf99325ae128e7f00b0aa226094400fa"),
    (features(blend='normal', clip=1),
     "bac35b8f20254dd3ecd96e5d41c448d8fc0717efcddde7131c134eff6cf4ed3d"),
    (features(blend='normal', inputs=('mri', 'ct')),
     "1a9225170ccc49c63b4fab086d009a6a90b9a60d7bb28cb516b1660237d090f1"),
    (features(blend='normal', inputs=('mri', 'ct'), clip=1),
     "a1c59001ab500358e3e630c17eb72eb1beab566122002c37ecee98bf7248ab43"),
]


def expected_markers(f):
    """{marker: whether it must be in the text} for feature set f."""
    composite = f["blend"] == "composite"
    first_hit = f["blend"] in ("point", "normal")
    needs_normal = f["blend"] in ("iso", "normal")
    present = {name: name in f["inputs"] and (name != "label" or composite) for name in INPUTS}
    gradient = {name: present[name] and composite and name != "label" and name in f["gradient"]
                for name in INPUTS}
    shade = {name: present[name] and composite and name != "label" and name in f["shade"]
             for name in INPUTS}
    corridors = f["corridors"] if present["ct"] else 0
    fields = f["fields"] if composite else 0
    markers = {}
    for name in INPUTS:
        markers[f"uniform sampler3D {name}Volume;"] = present[name]
        markers[f"uniform sampler2D {name}GradientTable;"] = gradient[name] or shade[name]
        markers[f"lookupTable({name}GradientTable"] = gradient[name]
        markers[f"shade(c.rgb, g, dir, {name}Lighting)"] = shade[name]
    for name in ("mri", "ct"):
        markers[f"vec3 {name}Gradient(vec3 p)"] = present[name] and (
            needs_normal or gradient[name] or shade[name])
    markers["vec3 fieldGradient(vec3 p)"] = gradient["field"] or shade["field"]
    markers["vec3 shade(vec3 c, vec3 g, vec3 dir, vec4 lighting)"] = any(shade.values())
    markers["bool sampleLabel(vec3 p, out float label)"] = present["label"]
    markers["uniform float brainThreshold;"] = present["mri"] or present["ct"]
    markers["clipPlanes"] = f["clip"] > 0
    markers[f"uniform vec4 clipPlanes[{f['clip']}];"] = f["clip"] > 0
    markers["corridor"] = corridors > 0
    markers[f"uniform vec3 corridorA[{corridors}];"] = corridors > 0
    markers["!inCorridor(p)"] = corridors > 0
    markers["blobWorldToUnit"] = fields > 0
    markers[f"uniform mat4 blobWorldToUnit[{fields}];"] = fields > 0
    markers["skipGrid"] = composite and f["skip"]
    markers["uniform vec2 unitDistance;"] = composite
    markers["uniform vec3 tableRanges[2];"] = f["blend"] == "maximum"
    markers["uniform vec4 shading;"] = f["blend"] == "iso"
    markers["uniform vec3 boundsMin;"] = first_hit
    markers["vec3 channelNormal(int channel, vec3 p)"] = needs_normal
    markers["clipFaceNormal"] = f["blend"] == "normal" and f["clip"] > 0
    markers["//DBS::"] = False  # every tag is filled
    markers["{{"] = False       # every placeholder is replaced
    return markers


def feature_sets():
    """Every input subset with each blend mode and a spread of the other features."""
    sets = []
    subsets = [s for n in range(1, 5) for s in itertools.combinations(INPUTS, n)]
    options = [
        dict(),
        dict(gradient=("mri", "field"), shade=("ct",), clip=2, fields=3),
        dict(gradient=("ct",), shade=("mri", "field"), corridors=2, skip=True),
        dict(clip=8, corridors=1, fields=1, skip=True, gradient=INPUTS, shade=INPUTS),
    ]
    for blend in BLENDS:
        for inputs in subsets:
            if blend != "composite" and "mri" not in inputs and "ct" not in inputs:
                continue  # an error (test_errors)
            for option in options:
                sets.append(features(blend=blend, inputs=inputs, **option))
    return sets


@pytest.mark.parametrize("f", feature_sets(),
                         ids=lambda f: f"{f['blend']}-{'+'.join(f['inputs'])}-"
                                       f"g{len(f['gradient'])}s{len(f['shade'])}c{f['clip']}"
                                       f"r{f['corridors']}f{f['fields']}{'k' if f['skip'] else ''}")
def test_holds_only_the_features_present(f):
    source = compose(f)
    assert source.startswith("//VTK::System::Dec")
    wrong = [(marker, wanted) for marker, wanted in expected_markers(f).items()
             if (marker in source) != wanted]
    assert not wrong, f"markers expected present (True) / absent (False) but not so: {wrong}"


def test_the_same_features_compose_the_same_text():
    f = features(inputs=("mri", "ct", "field"), gradient=("mri",), shade=("field",), clip=3,
                 corridors=2, fields=2, skip=True)
    assert compose(f) == compose(dict(f))
    composer = composer_for(f)
    first = composer.GetFragmentShaderSource()
    composer.SetNumberOfClipPlanes(4)
    assert composer.GetFragmentShaderSource() != first
    composer.SetNumberOfClipPlanes(3)
    assert composer.GetFragmentShaderSource() == first
    composer.Reset()
    composer.SetInputPresent(PORT["mri"], True)
    assert composer.GetFragmentShaderSource() == compose(features())


def test_composite_only_features_are_ignored_in_other_modes():
    for blend in ("maximum", "iso", "point", "normal"):
        plain = compose(features(blend=blend, inputs=("mri", "ct")))
        extra = compose(features(blend=blend, inputs=("mri", "ct", "label"), gradient=INPUTS,
                                 shade=INPUTS, fields=3, skip=True))
        assert extra == plain, blend
    # Corridors need the CT.
    assert compose(features(corridors=2)) == compose(features())


def errors_of(call):
    composer = vtkDBSMultiVolumeShaderComposer()
    errors = []
    composer.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    result = call(composer)
    return result, errors


def test_errors():
    # No input.
    source, errors = errors_of(lambda c: c.GetFragmentShaderSource())
    assert source == "" and errors
    # A blend mode the mapper does not have (additive).
    def additive(c):
        c.SetInputPresent(0, True)
        c.SetBlendMode(vtkDBSMultiVolumeMapper.ADDITIVE_BLEND)
        return c.GetFragmentShaderSource()
    source, errors = errors_of(additive)
    assert source == "" and errors
    # First hit without an MRI or CT.
    def field_only(c):
        c.SetInputPresent(PORT["field"], True)
        c.SetBlendMode(BLENDS["point"])
        return c.GetFragmentShaderSource()
    source, errors = errors_of(field_only)
    assert source == "" and errors
    # A port that does not exist.
    _, errors = errors_of(lambda c: c.SetInputPresent(4, True))
    assert errors
    present, errors = errors_of(lambda c: c.GetInputPresent(-1))
    assert present is False and errors


def pinned_id(item):
    f = item[0] if isinstance(item, tuple) else item
    return (f"{f['blend']}-{'+'.join(f['inputs'])}-g{'+'.join(f['gradient'])}-"
            f"s{'+'.join(f['shade'])}-c{f['clip']}-r{f['corridors']}-f{f['fields']}"
            f"{'-skip' if f['skip'] else ''}")


@pytest.mark.parametrize("f, digest", PINNED, ids=[pinned_id(item) for item in PINNED])
def test_text_is_pinned_to_the_mapper_before_the_split(f, digest):
    assert hashlib.sha256(compose(f).encode()).hexdigest() == digest


def test_pinned_feature_sets_are_distinct():
    assert len({digest for _, digest in PINNED}) == len(PINNED)
