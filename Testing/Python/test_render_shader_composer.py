"""vtkDBSMultiVolumeMapper draws with the shader that
vtkDBSMultiVolumeShaderComposer composes for its scene's features: for each
pinned feature set of test_shader_composer.py (the texts of the mapper before
the composer was split out of it), a scene with those features is rendered
and the mapper's last fragment shader is the composer's text."""
import numpy as np
import pytest
from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction, vtkPlane

from test_render_multivolume import Scene, ct_shell, grid, image, mri_ball, tissue_property
from test_render_multivolume_features import LABEL_COLOURS, label_blocks, label_property
from test_shader_composer import BLENDS, PINNED, PORT, compose, pinned_id


def field_volume(n=32):
    x, y, z = grid(n)
    return (1.0 / (1.0 + np.sqrt(x * x + y * y + z * z))).astype(np.float32)


def scene_with(f):
    """A fused phantom scene whose mapper has feature set f."""
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()) if "ct" in f["inputs"] else None)
    mapper = scene.mapper
    if "field" in f["inputs"]:
        mapper.SetFieldInputData(image(field_volume()))
        mapper.SetInputProperty(2, tissue_property(0.05, 1.0, (0.2, 0.2, 1.0), (1.0, 0.2, 0.1), 0.3))
    if "label" in f["inputs"]:
        mapper.SetLabelInputData(image(label_blocks(), spacing=(1.1, 0.9, 1.0)))
        mapper.SetInputProperty(3, label_property(LABEL_COLOURS))
    for name in set(f["gradient"]) | set(f["shade"]):
        prop = mapper.GetInputProperty(PORT[name])
        if name in f["gradient"]:
            gradient = vtkPiecewiseFunction()
            gradient.AddPoint(0.0, 0.2)
            gradient.AddPoint(20.0, 1.0)
            prop.SetGradientOpacity(gradient)
        if name in f["shade"]:
            prop.ShadeOn()
    for i in range(f["clip"]):
        plane = vtkPlane()
        plane.SetOrigin(0.0, 0.0, 0.0)
        plane.SetNormal(1.0, 0.1 * i, 0.2)
        mapper.AddClippingPlane(plane)
    if f["corridors"]:
        mapper.BrainModeOn()
        for i in range(f["corridors"]):
            mapper.AddLeadCorridor((5.0 * i, 0.0, 40.0), (5.0 * i, 2.0, 15.0), 2.0)
    if f["fields"]:
        mapper.SetFieldProperty(tissue_property(0.0, 1.5, (1.0, 0.3, 0.1), (1.0, 1.0, 0.2), 0.4))
        for i in range(f["fields"]):
            mapper.AddFieldSphere((14.0 + 2.0 * i, 15.0, 16.0), 3.0)
    mapper.SetEmptySpaceSkipping(f["skip"])
    mapper.SetBlendMode(BLENDS[f["blend"]])
    return scene


@pytest.mark.parametrize("f, digest", PINNED, ids=[pinned_id(item) for item in PINNED])
def test_mapper_draws_the_composed_shader(f, digest):
    scene = scene_with(f)
    scene.place_camera()
    scene.gpu()
    assert scene.mapper.GetLastFragmentShaderSource() == compose(f)
