"""vtkDBSMultiVolumeMapper's label volume, gradient opacity and shading in
composite mode, and the first-hit point/normal blend modes with PickFirstHit:
GPU against the CPU reference, analytic cases, and the generated shader's
content (the code is there only when the feature is used)."""
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkPiecewiseFunction
from vtkmodules.vtkCommonTransforms import vtkTransform
from vtkmodules.vtkRenderingCore import vtkColorTransferFunction, vtkVolumeProperty

from test_render_multivolume import (SIZE, Scene, compare, ct_shell, grid, image, mri_ball,
                                     mri_property, tissue_property)


def label_property(entries):
    """{label: (r, g, b, opacity)} as a colour and a scalar opacity function."""
    colour = vtkColorTransferFunction()
    opacity = vtkPiecewiseFunction()
    for label, (r, g, b, a) in sorted(entries.items()):
        colour.AddRGBPoint(label, r, g, b)
        opacity.AddPoint(label, a)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    return prop


def label_blocks(n=24):
    """Labels 0 (air), 1, 2, 3 in octant-like blocks, uint8."""
    labels = np.zeros((n, n, n), np.uint8)
    labels[4:n - 4, 4:n // 2, 4:n - 4] = 1
    labels[4:n - 4, n // 2:n - 4, 4:n // 2] = 2
    labels[4:n - 4, n // 2:n - 4, n // 2:n - 4] = 3
    return labels


LABEL_COLOURS = {0: (0, 0, 0, 0.0), 1: (1.0, 0.2, 0.1, 0.3), 2: (0.1, 1.0, 0.2, 0.15),
                 3: (0.2, 0.3, 1.0, 0.5)}


def empty_mri(n=8, origin=(-12, -12, -12)):
    """An MRI that contributes nothing (all 0): the renderer draws a
    vtkVolume only when its mapper has an input on port 0."""
    return image(np.zeros((n, n, n), np.uint8), spacing=(3.0, 3.0, 3.0), origin=origin)


def with_labels(scene, labels, transform=None, entries=LABEL_COLOURS, origin=(-12, -12, -12)):
    if scene.mapper.GetInputImage(0) is None:
        scene.mapper.SetMRIInputData(empty_mri(origin=origin))
        scene.mapper.SetInputProperty(0, mri_property())
    scene.mapper.SetLabelInputData(image(labels, spacing=(1.1, 0.9, 1.0), origin=origin))
    scene.mapper.SetInputProperty(3, label_property(entries))
    if transform is not None:
        scene.mapper.SetInputTransform(3, transform.GetMatrix())
    return scene


# -- label volume --------------------------------------------------------------------------------

def test_label_volume_alone_and_fused_match_reference():
    transform = vtkTransform()
    transform.RotateWXYZ(25.0, 0.2, 0.4, 1.0)
    transform.Translate(2.0, -1.0, 3.0)
    compare(with_labels(Scene(), label_blocks(), transform))
    compare(with_labels(Scene(mri=image(mri_ball()), ct=image(ct_shell())), label_blocks(),
                        transform, origin=(-2, -2, -2)))


def test_labels_are_not_interpolated():
    # Labels 1 (red) and 3 (blue) side by side, viewed across their border:
    # interpolation would create label 2 (green, opaque) between them; the
    # nearest-neighbour lookup never does.
    n = 20
    labels = np.zeros((n, n, n), np.uint8)
    labels[2:n - 2, 2:n - 2, 2:n // 2] = 1
    labels[2:n - 2, 2:n - 2, n // 2:n - 2] = 3
    entries = {0: (0, 0, 0, 0.0), 1: (1, 0, 0, 0.2), 2: (0, 1, 0, 1.0), 3: (0, 0, 1, 0.2)}
    scene = with_labels(Scene(view=(0.0, -1.0, 0.05)), labels, entries=entries)
    rmse, _, _ = compare(scene)
    gpu = scene.gpu()
    assert gpu[:, :, 0].max() > 100 and gpu[:, :, 2].max() > 100, "both labels are seen"
    assert gpu[:, :, 1].max() < 10, f"green (interpolated label 2) appears: {gpu[:, :, 1].max()}"


def test_label_opacity_is_per_label():
    # Making label 2 transparent removes green only.
    scene = with_labels(Scene(view=(0.3, 1.0, 0.2)), label_blocks())
    scene.place_camera()
    before = scene.gpu()
    entries = dict(LABEL_COLOURS)
    entries[2] = (0.1, 1.0, 0.2, 0.0)
    scene.mapper.SetInputProperty(3, label_property(entries))
    after = scene.gpu()
    green = lambda img: float((img[:, :, 1] - np.maximum(img[:, :, 0], img[:, :, 2])).clip(0).sum())
    assert green(before) > 1000.0 and green(after) < 0.05 * green(before)


def test_label_shader_code_only_with_a_label_input():
    scene = Scene(mri=image(mri_ball()))
    scene.place_camera()
    scene.gpu()
    assert "sampleLabel" not in scene.mapper.GetLastFragmentShaderSource()
    with_labels(scene, label_blocks())
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "sampleLabel" in source and "labelTable" in source and "texelFetch(labelVolume" in source


def test_too_many_labels_is_an_error():
    from test_render_multivolume import catch_errors
    scene = Scene()
    labels = np.zeros((4, 4, 4), np.int32)
    labels[0, 0, 0] = 100000
    with_labels(scene, labels)
    scene.mapper.SetMRIInputData(image(mri_ball()))
    scene.mapper.SetInputProperty(0, mri_property())
    scene.place_camera()
    messages = catch_errors(scene.mapper)
    scene.window.Render()
    assert not scene.mapper.GetLastRenderSucceeded()
    assert any("consecutive integer labels" in m for m in messages), messages


# -- gradient opacity and shading ----------------------------------------------------------------

def shaded(prop, ambient=0.3, diffuse=0.7, specular=0.4, power=12.0):
    prop.ShadeOn()
    prop.SetAmbient(ambient)
    prop.SetDiffuse(diffuse)
    prop.SetSpecular(specular)
    prop.SetSpecularPower(power)
    return prop


def gradient_opacity(prop, low, high):
    go = vtkPiecewiseFunction()
    go.AddPoint(low, 0.0)
    go.AddPoint(high, 1.0)
    prop.SetGradientOpacity(go)
    return prop


def test_shading_matches_reference_and_changes_the_image():
    from test_render_multivolume import ct_property
    plain = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    plain.place_camera()
    unshaded = plain.gpu()
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    scene.mapper.SetInputProperty(0, shaded(mri_property()))
    scene.mapper.SetInputProperty(1, shaded(ct_property(), specular=0.8, power=30.0))
    compare(scene)
    assert math.sqrt(float(((scene.gpu() - unshaded) ** 2).mean())) > 5.0


def test_shading_and_gradient_opacity_with_anisotropic_oblique_geometry_match_reference():
    angle = math.radians(25.0)
    direction = [[math.cos(angle), 0, math.sin(angle)], [0, 1, 0],
                 [-math.sin(angle), 0, math.cos(angle)]]
    mri = image(mri_ball(), spacing=(0.7, 1.4, 1.0), origin=(-10, -22, -14), direction=direction)
    scene = Scene(mri=mri)
    scene.mapper.SetInputProperty(0, gradient_opacity(shaded(mri_property()), 0.0, 10.0))
    compare(scene, min_mean=2.0)  # a small ball in the frame: the plain image's mean is 7


def test_gradient_opacity_matches_reference_and_hides_homogeneous_regions():
    # A homogeneous cube: with gradient opacity 0 at |grad| = 0 only its
    # faces are left; switching it off (DisableGradientOpacity) restores the
    # plain image exactly.
    values = np.zeros((24, 24, 24), np.uint8)
    values[4:20, 4:20, 4:20] = 160
    scene = Scene(mri=image(values), view=(0.0, -1.0, 0.0))
    scene.place_camera()
    plain = scene.gpu()
    prop = gradient_opacity(mri_property(), 0.0, 40.0)
    scene.mapper.SetInputProperty(0, prop)
    compare(scene, min_mean=0.5)
    with_go = scene.gpu()
    centre = (slice(SIZE[1] // 2 - 3, SIZE[1] // 2 + 3), slice(SIZE[0] // 2 - 3, SIZE[0] // 2 + 3))
    assert plain[centre].mean() > 40.0
    # Looking straight at a face: only the two faces' thin gradient layers remain.
    assert with_go[centre].mean() < 0.5 * plain[centre].mean()
    prop.DisableGradientOpacityOn()
    scene.mapper.Modified()
    assert np.array_equal(scene.gpu(), plain)


@pytest.mark.parametrize("slope,visible", [(4.0, False), (8.0, True)])
def test_gradient_magnitude_is_in_world_mm(slope, visible):
    # v = slope * x_world on a grid with anisotropic spacing and a rotated
    # direction matrix: |grad v| = slope per mm whatever the voxel size. The
    # gradient opacity function steps from 0 to 1 between 5.5 and 6.5 per mm.
    n = 20
    angle = math.radians(30.0)
    direction = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0],
                          [0, 0, 1]])
    spacing = np.array([2.0, 0.5, 1.0])
    origin = np.array([-8.0, -4.0, -10.0])
    k, j, i = np.mgrid[0:n, 0:n, 0:n].astype(float)
    x_world = origin[0] + direction[0, 0] * spacing[0] * i + direction[0, 1] * spacing[1] * j
    values = (100.0 + slope * x_world).astype(np.float32)
    scene = Scene(mri=image(values, spacing=tuple(spacing), origin=tuple(origin), direction=direction))
    prop = tissue_property(0.0, 500.0, (1, 1, 1), (1, 1, 1), 0.5)
    go = vtkPiecewiseFunction()
    go.AddPoint(5.5, 0.0)
    go.AddPoint(6.5, 1.0)
    prop.SetGradientOpacity(go)
    scene.mapper.SetInputProperty(0, prop)
    scene.place_camera()
    gpu = scene.gpu()
    centre = gpu[SIZE[1] // 2 - 3:SIZE[1] // 2 + 3, SIZE[0] // 2 - 3:SIZE[0] // 2 + 3]
    if visible:
        assert centre.mean() > 40.0
        compare(scene)
    else:
        assert centre.mean() < 2.0


def test_lighting_code_only_when_the_property_asks_for_it():
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    scene.place_camera()
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    for absent in ("shade(", "GradientTable", "Lighting", "Gradient(p)"):
        assert absent not in source, f"a plain composite shader contains '{absent}'"
    scene.mapper.SetInputProperty(0, gradient_opacity(mri_property(), 0.0, 30.0))
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "mriGradientTable" in source and "shade(" not in source and "ctGradient" not in source
    scene.mapper.GetInputProperty(0).DisableGradientOpacityOn()
    scene.mapper.Modified()
    scene.gpu()
    assert "GradientTable" not in scene.mapper.GetLastFragmentShaderSource()
    from test_render_multivolume import ct_property
    scene.mapper.SetInputProperty(1, shaded(ct_property()))
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "shade(c.rgb, g, dir, ctLighting)" in source and "mriGradient(" not in source


# -- first hit -------------------------------------------------------------------------------------

CENTRE = np.array([3.0, -2.0, 1.0])
RADIUS = 10.0


def analytic_sphere(n=36, spacing=0.8):
    """MRI = 150 - 10 r (mm) around CENTRE, 0 outside r = 15: iso 50 is the sphere r = 10."""
    origin = CENTRE - spacing * (n - 1) / 2.0 + np.array([0.3, -0.2, 0.1])
    k, j, i = np.mgrid[0:n, 0:n, 0:n].astype(float)
    p = [origin[a] + spacing * idx for a, idx in enumerate((i, j, k))]
    r = np.sqrt(sum((p[a] - CENTRE[a]) ** 2 for a in range(3)))
    values = np.maximum(150.0 - 10.0 * r, 0.0).astype(np.float32)
    return image(values, spacing=(spacing,) * 3, origin=tuple(origin))


def sphere_scene(mode):
    scene = Scene(mri=analytic_sphere(), view=(0.6, -1.0, 0.4))
    scene.mapper.SetInputProperty(0, tissue_property(0.0, 150.0, (1, 1, 1), (1, 1, 1), 0.3, iso=50.0))
    getattr(scene.mapper, f"SetBlendModeToFirstHit{mode}")()
    return scene


@pytest.mark.parametrize("mode", ["Point", "Normal"])
def test_first_hit_images_match_reference(mode):
    compare(sphere_scene(mode))
    fused = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    fused.mapper.SetInputProperty(1, tissue_property(300.0, 1500.0, (1, 1, 1), (1, 1, 1), 0.4,
                                                     iso=800.0))
    getattr(fused.mapper, f"SetBlendModeToFirstHit{mode}")()
    compare(fused)


def test_first_hit_encodings_on_an_analytic_sphere():
    point_scene = sphere_scene("Point")
    point_scene.place_camera()
    rgb = point_scene.gpu()
    bounds = np.array(point_scene.volume.GetBounds()).reshape(3, 2)
    hit = rgb.sum(axis=2) > 0
    assert hit.sum() > 500
    points = bounds[:, 0] + rgb[hit] / 255.0 * (bounds[:, 1] - bounds[:, 0])
    r = np.linalg.norm(points - CENTRE, axis=1)
    # 8-bit encoding of a 28 mm box (0.11 mm) plus one 0.5 mm step along the ray.
    assert np.abs(r - RADIUS).max() < 0.8, f"|p - c| in {r.min():.2f} .. {r.max():.2f}"
    normal_scene = sphere_scene("Normal")
    normal_scene.place_camera()
    rgb = normal_scene.gpu()
    normals = rgb[hit] / 255.0 * 2.0 - 1.0
    expected = (points - CENTRE) / r[:, None]
    cosine = (normals * expected).sum(axis=1) / np.linalg.norm(normals, axis=1)
    assert np.percentile(cosine, 1) > 0.99, f"normals off the radial direction: {cosine.min():.3f}"


def test_pick_first_hit_on_an_analytic_sphere():
    scene = sphere_scene("Point")
    scene.place_camera()
    scene.gpu()
    renderer = scene.renderer
    camera = np.array(renderer.GetActiveCamera().GetPosition())
    picked = 0
    for fx, fy in [(0.5, 0.5), (0.42, 0.55), (0.6, 0.45), (0.5, 0.38)]:
        x, y = fx * SIZE[0], fy * SIZE[1]
        point, normal = [0.0] * 3, [0.0] * 3
        assert scene.mapper.PickFirstHit(renderer, scene.volume, x, y, point, normal)
        point, normal = np.array(point), np.array(normal)
        assert abs(np.linalg.norm(point - CENTRE) - RADIUS) < 0.03, point
        # The central difference of the trilinear interpolant: direction error
        # O(h), about h |f''| / (2 |f'|) = 0.8 * 1 / (2 * 10) = 4 % here (2.3 deg).
        assert np.dot(normal, (point - CENTRE) / RADIUS) > 0.996, normal
        assert np.dot(normal, camera - point) > 0.0, "the visible side"
        picked += 1
    assert picked == 4
    # The pixel's ray really goes through that pixel: the point projects back onto it.
    point, normal = [0.0] * 3, [0.0] * 3
    assert scene.mapper.PickFirstHit(renderer, scene.volume, 40, 43, point, normal)
    renderer.SetWorldPoint(*point, 1.0)
    renderer.WorldToDisplay()
    display = renderer.GetDisplayPoint()
    assert abs(display[0] - 40.5) < 0.05 and abs(display[1] - 43.5) < 0.05, display
    # A corner pixel misses the sphere.
    assert not scene.mapper.PickFirstHit(renderer, scene.volume, 1, 1, point, normal)


def test_first_hit_shader_code():
    scene = sphere_scene("Point")
    scene.place_camera()
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "boundsMin" in source and "channelNormal" not in source and "correctOpacity(c.a" not in source
    scene.mapper.SetBlendModeToFirstHitNormal()
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "channelNormal(channel, p) * 0.5 + 0.5" in source and "boundsMin" in source
    scene.mapper.SetBlendModeToComposite()
    scene.gpu()
    assert "boundsMin" not in scene.mapper.GetLastFragmentShaderSource()


# -- empty-space skipping -------------------------------------------------------------------------

def skipping_scene(which):
    """0: the MRI only; 1: a scene with empty space around: fused with a
    rotated CT, clipping, a field volume, a label volume and parametric
    fields; shading on."""
    from vtkmodules.vtkCommonDataModel import vtkPlane
    if which == 0:
        return Scene(mri=image(mri_ball(40)))
    from test_render_multivolume import ct_property
    fused = Scene(mri=image(mri_ball(40)), ct=image(ct_shell(40), spacing=(0.9, 0.9, 0.9)))
    transform = vtkTransform()
    transform.RotateWXYZ(20.0, 0.3, 1.0, 0.2)
    fused.mapper.SetInputTransform(1, transform.GetMatrix())
    fused.mapper.SetInputProperty(1, shaded(ct_property()))
    plane = vtkPlane()
    plane.SetOrigin(0.0, 0.0, 22.0)
    plane.SetNormal(0.1, 0.0, -1.0)
    fused.mapper.AddClippingPlane(plane)
    x, y, z = grid(12)
    fused.mapper.SetFieldInputData(image((np.exp(-(x * x + y * y + z * z) / 8.0)).astype(np.float32),
                                         origin=(25, 8, 10)))
    fused.mapper.SetInputProperty(2, tissue_property(0.3, 1.0, (0.1, 0.3, 1.0), (0.2, 1.0, 0.3), 0.6))
    with_labels(fused, label_blocks(12), origin=(4, 4, 30))
    fused.mapper.AddFieldSphere([14.0, 25.0, 18.0], 3.0)
    fused.mapper.SetFieldProperty(tissue_property(0.0, 1.0, (1.0, 0.2, 0.0), (1.0, 0.9, 0.2), 0.0))
    fused.mapper.GetFieldProperty().GetScalarOpacity().AddPoint(0.5, 0.6)
    return fused


@pytest.mark.parametrize("which", [0, 1])
def test_empty_space_skipping_gives_the_same_image(which):
    scene = skipping_scene(which)
    assert scene.mapper.GetEmptySpaceSkipping(), "on by default"
    scene.mapper.EmptySpaceSkippingOff()
    scene.place_camera()
    without = scene.gpu()
    assert "skipGrid" not in scene.mapper.GetLastFragmentShaderSource()
    scene.mapper.EmptySpaceSkippingOn()
    with_skipping = scene.gpu()
    assert "skipGrid" in scene.mapper.GetLastFragmentShaderSource()
    assert without.mean() > 5.0
    difference = np.abs(with_skipping - without)
    assert difference.max() == 0, f"skipping changed {int((difference > 0).sum())} values, max {difference.max()}"
    compare(scene)
    # Finer blocks: the same image again.
    scene.mapper.SetSkipBlockSize(2)
    assert np.array_equal(scene.gpu(), without)


def test_skipping_grid_is_built_from_the_transfer_functions():
    # An opacity that is zero over the whole MRI range leaves nothing to draw:
    # with skipping the image is black like without it, and changing the
    # transfer function back is seen (the grid follows the tables).
    scene = skipping_scene(0)
    scene.mapper.EmptySpaceSkippingOn()
    scene.place_camera()
    visible = scene.gpu()
    scene.mapper.SetInputProperty(0, tissue_property(0.0, 255.0, (1, 1, 1), (1, 1, 1), 0.0))
    assert scene.gpu().max() == 0
    scene.mapper.SetInputProperty(0, mri_property())
    assert np.array_equal(scene.gpu(), visible)
    scene.mapper.SetBlendModeToMaximumIntensity()
    scene.gpu()
    assert "skipGrid" not in scene.mapper.GetLastFragmentShaderSource(), "composite only"


def test_label_field_volume_and_parametric_field_overlapping_match_reference():
    # All three overlays at the same samples (field volume, then parametric
    # fields, then labels, each "over" the sample so far, as in the
    # reference). The order within one sample changes the picture only a
    # little: with labels and parametric fields swapped the RMSE was 0.15
    # levels instead of 0.09, so this checks overlapping overlays, not the order.
    scene = with_labels(Scene(), label_blocks(), origin=(4, 4, 4),
                        entries={0: (0, 0, 0, 0.0), 1: (0.0, 0.2, 1.0, 0.5), 2: (0.0, 0.2, 1.0, 0.5),
                                 3: (0.0, 0.2, 1.0, 0.5)})
    x, y, z = grid(16)
    scene.mapper.SetFieldInputData(image((np.exp(-(x * x + y * y + z * z) / 20.0)).astype(np.float32),
                                         origin=(8, 8, 8)))
    scene.mapper.SetInputProperty(2, tissue_property(0.2, 1.0, (0.1, 0.3, 1.0), (0.2, 1.0, 0.3), 0.6))
    scene.mapper.AddFieldSphere([16.0, 16.0, 16.0], 6.0)
    blob = tissue_property(0.0, 1.0, (1.0, 0.2, 0.0), (1.0, 0.9, 0.2), 0.0)
    blob.GetScalarOpacity().AddPoint(0.5, 0.7)
    scene.mapper.SetFieldProperty(blob)
    rmse, _, _ = compare(scene)
    assert rmse < 1.0, rmse


def test_float_labels_with_nan_and_half_values_match_reference():
    # Float labels: NaN voxels are no label (transparent), 2.4 is label 2,
    # 2.6 label 3 (rounded to the nearest integer).
    labels = label_blocks().astype(np.float32)
    labels[6:10, 6:10, 6:10] = np.nan
    labels[labels == 2] = 2.4
    labels[14:18, 14:18, 14:18] = 2.6
    scene = with_labels(Scene(view=(0.3, 1.0, 0.2)), labels)
    compare(scene)
    gpu = scene.gpu()
    nan_free = with_labels(Scene(view=(0.3, 1.0, 0.2)), np.nan_to_num(labels, nan=0.0))
    nan_free.place_camera()
    assert np.abs(nan_free.gpu() - gpu).max() <= 1.0, "NaN voxels draw like label 0"


def test_first_hit_on_a_cut_face_has_the_plane_normal():
    # The sphere cut by a plane through its centre that faces away from the
    # camera's side: rays through the middle enter at the cut face, whose
    # outward normal is minus the plane's normal (the data's gradient there
    # points along the radius, not out of the face).
    from vtkmodules.vtkCommonDataModel import vtkPlane
    scene = sphere_scene("Normal")
    view = np.array(scene.view) / np.linalg.norm(scene.view)
    plane = vtkPlane()
    plane.SetOrigin(*CENTRE)
    plane.SetNormal(*(-view))  # keeps the half away from the camera
    scene.mapper.AddClippingPlane(plane)
    compare(scene)
    rgb = scene.gpu()
    centre = rgb[SIZE[1] // 2, SIZE[0] // 2] / 255.0 * 2.0 - 1.0
    assert np.dot(centre / np.linalg.norm(centre), view) > 0.995, centre
    assert "clipFaceNormal" in scene.mapper.GetLastFragmentShaderSource()
    point, normal = [0.0] * 3, [0.0] * 3
    assert scene.mapper.PickFirstHit(scene.renderer, scene.volume, SIZE[0] / 2, SIZE[1] / 2, point,
                                     normal)
    assert np.dot(normal, view) == pytest.approx(1.0, abs=1e-6)
    assert abs(np.dot(np.array(point) - CENTRE, view)) < 1e-3, "the point lies on the plane"
    scene.mapper.SetBlendModeToFirstHitPoint()
    scene.gpu()
    assert "clipFaceNormal" not in scene.mapper.GetLastFragmentShaderSource()


def test_field_volume_shading_and_gradient_opacity_match_reference():
    # The field volume's own property: shading and gradient opacity, like the
    # tissue's; the code is there only while the property asks for it.
    scene = Scene(mri=image(mri_ball()))
    x, y, z = grid(16)
    scene.mapper.SetFieldInputData(image((np.exp(-(x * x + y * y + z * z) / 20.0)).astype(np.float32),
                                         spacing=(1.2, 0.8, 1.0), origin=(8, 8, 8)))
    prop = tissue_property(0.1, 1.0, (0.1, 0.3, 1.0), (0.2, 1.0, 0.3), 0.8)
    scene.mapper.SetInputProperty(2, prop)
    scene.place_camera()
    plain = scene.gpu()
    assert "fieldGradient" not in scene.mapper.GetLastFragmentShaderSource()
    scene.mapper.SetInputProperty(2, gradient_opacity(shaded(prop), 0.0, 0.1))
    compare(scene)
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "fieldGradient(p)" in source and "fieldLighting" in source and "fieldGradientTable" in source
    assert math.sqrt(float(((scene.gpu() - plain) ** 2).mean())) > 1.0
