"""vtkDBSMultiVolumeMapper: GPU image against the CPU reference
(vtkDBSMultiVolumeReferenceRenderer) for each blend mode, geometry and input
type; the generated shader's content; errors; and image baselines of the
fused phantom scene."""
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkCommand
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction, vtkPlane
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkCommonTransforms import vtkTransform
from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderer, vtkVolume,
                                         vtkVolumeProperty, vtkWindowToImageFilter)
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401

from dbsplan.views import offscreen
from dbsplan.vtkDBSRendering import vtkDBSMultiVolumeMapper, vtkDBSMultiVolumeReferenceRenderer

SIZE = (96, 80)   # not square: the aspect ratio is part of the ray set-up
# GPU vs CPU, in 8-bit levels. llvmpipe filters textures with 8-bit weights
# and rounds the framebuffer to 8 bits; isolated rays that graze a threshold
# may differ a lot, so the bound is on the RMSE and on the 99th percentile.
RMSE_LEVELS = 3.0
P99_LEVELS = 20.0


def image(values: np.ndarray, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), direction=None):
    """vtkImageData from a (z, y, x) numpy array."""
    out = vtkImageData()
    out.SetDimensions(values.shape[2], values.shape[1], values.shape[0])
    out.SetSpacing(*spacing)
    out.SetOrigin(*origin)
    if direction is not None:
        out.SetDirectionMatrix(*np.asarray(direction, dtype=float).ravel())
    array = numpy_to_vtk(np.ascontiguousarray(values).ravel(), deep=True,
                         array_type=None)
    array.SetName("values")
    out.GetPointData().SetScalars(array)
    return out


def grid(n=32):
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (n - 1) / 2.0
    return x - c, y - c, z - c


def mri_ball(n=32):
    """Brain-masked MRI: a ball of radius 0.35 n, brighter at the centre, 0 outside."""
    x, y, z = grid(n)
    r = np.sqrt(x * x + y * y + z * z)
    return np.where(r < 0.35 * n, 60.0 + 150.0 * (1.0 - r / (0.35 * n)) + 20.0 * np.sin(x / 3.0),
                    0.0).astype(np.uint8)


def ct_shell(n=32):
    """CT in HU: air -1000, a bone shell between radii 0.4 n and 0.47 n."""
    x, y, z = grid(n)
    r = np.sqrt(x * x + y * y + z * z)
    return np.where((r > 0.4 * n) & (r < 0.47 * n), 1200.0 + 10.0 * z, -1000.0).astype(np.int16)


def tissue_property(low, high, colour_low, colour_high, opacity_high, unit=1.0, iso=None):
    colour = vtkColorTransferFunction()
    colour.AddRGBPoint(low, *colour_low)
    colour.AddRGBPoint(high, *colour_high)
    opacity = vtkPiecewiseFunction()
    opacity.AddPoint(low, 0.0)
    opacity.AddPoint(high, opacity_high)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(unit)
    if iso is not None:
        prop.GetIsoSurfaceValues().SetValue(0, iso)
    return prop


def mri_property(**kw):
    return tissue_property(0.0, 255.0, (0.6, 0.4, 0.3), (1.0, 0.95, 0.85), 0.25, **kw)


def ct_property(**kw):
    return tissue_property(300.0, 1500.0, (0.8, 0.8, 0.6), (1.0, 1.0, 1.0), 0.4, **kw)


_WINDOWS = {}


def shared_window(size):
    """One offscreen window per size for every Scene of a test run: each new
    Scene takes it over (the previous renderers are removed, which releases
    their graphics resources). Opening an X display for every scene made
    Xvfb refuse connections now and then on the shared, loaded machine
    (VTK then aborts in vtkXOpenGLRenderWindow::CreateAWindow)."""
    window = _WINDOWS.get(tuple(size))
    if window is None:
        window = _WINDOWS[tuple(size)] = offscreen.offscreen_window(size)
    renderers = window.GetRenderers()
    for renderer in [renderers.GetItemAsObject(i) for i in range(renderers.GetNumberOfItems())]:
        window.RemoveRenderer(renderer)
    window.SetDesiredUpdateRate(0.0001)  # vtkRenderWindow's default: still frames
    return window


class Scene:
    """A mapper, a volume and an offscreen window with a fixed camera (the
    window is shared: only the newest Scene of a size can render)."""

    def __init__(self, mri=None, ct=None, size=SIZE, view=(1.0, -2.0, 0.8)):
        self.mapper = vtkDBSMultiVolumeMapper()
        self.mapper.SetSampleDistance(0.5)
        if mri is not None:
            self.mapper.SetMRIInputData(mri)
            self.mapper.SetInputProperty(0, mri_property())
        if ct is not None:
            self.mapper.SetCTInputData(ct)
            self.mapper.SetInputProperty(1, ct_property())
            self.mapper.SetBoneThreshold(300.0)
        self.volume = vtkVolume()
        self.volume.SetMapper(self.mapper)
        self.renderer = vtkRenderer()
        self.renderer.SetBackground(0.0, 0.0, 0.0)
        self.renderer.AddVolume(self.volume)
        self.window = shared_window(size)
        self.window.AddRenderer(self.renderer)
        self.size = size
        self.view = view

    def place_camera(self):
        camera = self.renderer.GetActiveCamera()
        bounds = self.mapper.GetBounds()
        centre = [(bounds[2 * i] + bounds[2 * i + 1]) / 2 for i in range(3)]
        camera.SetFocalPoint(*centre)
        camera.SetPosition(*(np.asarray(centre) + 60.0 * np.asarray(self.view)))
        camera.SetViewUp(0.0, 0.0, 1.0)
        self.renderer.ResetCamera()
        self.renderer.ResetCameraClippingRange()

    def gpu(self) -> np.ndarray:
        self.window.Render()
        assert self.mapper.GetLastRenderSucceeded()
        grab = vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        rgb = vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars())
        return rgb.reshape(self.size[1], self.size[0], 3).astype(np.float64)

    def cpu(self) -> np.ndarray:
        reference = vtkDBSMultiVolumeReferenceRenderer()
        out = reference.Render(self.mapper, self.renderer, self.volume, *self.size)
        assert out is not None
        rgba = vtk_to_numpy(out.GetPointData().GetScalars())
        return 255.0 * rgba.reshape(self.size[1], self.size[0], 4)[:, :, :3]


def compare(scene: Scene, min_mean=5.0):
    scene.place_camera()
    gpu = scene.gpu()
    cpu = scene.cpu()
    assert cpu.mean() > min_mean, "the reference image is (nearly) black: the test would be empty"
    error = np.abs(gpu - cpu)
    rmse = math.sqrt(float((error ** 2).mean()))
    p99 = float(np.percentile(error, 99))
    assert rmse < RMSE_LEVELS and p99 < P99_LEVELS, \
        f"GPU vs CPU: RMSE {rmse:.2f}, 99th percentile {p99:.1f}, max {error.max():.0f} levels"
    return rmse, p99, error.max()


def test_mri_only_matches_reference():
    compare(Scene(mri=image(mri_ball())))


def test_fused_mri_ct_matches_reference():
    compare(Scene(mri=image(mri_ball()), ct=image(ct_shell())))


def test_maximum_intensity_matches_reference():
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    scene.mapper.SetBlendModeToMaximumIntensity()
    compare(scene)


def test_iso_surface_matches_reference():
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    scene.mapper.SetInputProperty(0, mri_property(iso=150.0))
    scene.mapper.SetInputProperty(1, ct_property(iso=800.0))
    scene.mapper.SetBlendModeToIsoSurface()
    compare(scene)


def test_anisotropic_rotated_ct_float_field_and_clipping_match_reference():
    # MRI with anisotropic spacing and an oblique direction matrix, CT placed
    # by a rotation + translation, a float field volume, two clipping planes.
    angle = math.radians(20.0)
    direction = [[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0],
                 [0, 0, 1]]
    mri = image(mri_ball(), spacing=(1.0, 1.3, 0.7), origin=(-16, -20, -11), direction=direction)
    ct = image(ct_shell(), spacing=(1.1, 1.1, 1.1), origin=(-17, -17, -17))
    transform = vtkTransform()
    transform.RotateWXYZ(15.0, 0.3, 1.0, 0.2)
    transform.Translate(1.5, -2.0, 1.0)
    scene = Scene(mri=mri, ct=ct)
    scene.mapper.SetInputTransform(1, transform.GetMatrix())
    x, y, z = grid(16)
    field = (np.exp(-(x * x + y * y + z * z) / 20.0)).astype(np.float32)
    scene.mapper.SetFieldInputData(image(field, spacing=(1.0, 1.0, 1.0), origin=(-8, -8, -8)))
    scene.mapper.SetInputProperty(2, tissue_property(0.2, 1.0, (0.1, 0.3, 1.0), (0.2, 1.0, 0.3),
                                                     0.6))
    plane = vtkPlane()
    plane.SetOrigin(0.0, 0.0, 4.0)
    plane.SetNormal(0.2, 0.0, -1.0)
    scene.mapper.AddClippingPlane(plane)
    scene.mapper.SetClipBox(-100, 100, -100, 10, -100, 100)
    scene.mapper.ClipBoxEnabledOn()
    compare(scene)


def test_brain_mode_and_parametric_fields_match_reference():
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()), view=(0.2, -0.3, 1.0))
    scene.mapper.BrainModeOn()
    scene.mapper.AddLeadCorridor([20.0, 2.0, 28.0], [16.0, 15.0, 15.0], 4.0)
    scene.mapper.AddLeadCorridor([9.0, 25.0, 30.0], [14.0, 16.0, 15.0], 3.0)
    scene.mapper.AddFieldSphere([16.0, 15.0, 15.0], 3.0)
    scene.mapper.AddFieldEllipsoid([14.0, 16.0, 12.0], [0.3, -0.5, 1.0], 4.0, 2.0)
    scene.mapper.SetFieldProperty(tissue_property(0.0, 1.0, (1.0, 0.2, 0.0), (1.0, 0.9, 0.2), 0.0))
    compare(scene)


def test_gpu_differs_from_reference_of_another_scene():
    # The comparison can fail: the MRI-only GPU image against a fused reference.
    fused = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    fused.place_camera()
    cpu = fused.cpu()
    fused.mapper.RemoveAllInputConnections(1)
    gpu = fused.gpu()
    assert math.sqrt(float(((gpu - cpu) ** 2).mean())) > 3 * RMSE_LEVELS


def test_opacity_correction_makes_the_image_independent_of_the_step():
    # A homogeneous slab: with A = 1 - (1 - A0)^(s/s0) the transmitted light
    # does not depend on s; without the correction it would change by 4x.
    values = np.full((24, 24, 24), 128, np.uint8)
    images = []
    for step in (0.25, 1.0):
        scene = Scene(mri=image(values))
        scene.mapper.SetInputProperty(0, tissue_property(0.0, 255.0, (1, 1, 1), (1, 1, 1), 0.06))
        scene.mapper.SetSampleDistance(step)
        scene.view = (0.0, -1.0, 0.0)
        scene.place_camera()
        images.append(scene.gpu())
    centre = (slice(SIZE[1] // 2 - 4, SIZE[1] // 2 + 4), slice(SIZE[0] // 2 - 4, SIZE[0] // 2 + 4))
    a, b = images[0][centre].mean(), images[1][centre].mean()
    assert a > 50.0
    assert abs(a - b) < 3.0, f"step 0.25: {a:.1f}, step 1: {b:.1f}"


def test_rays_stop_at_opaque_geometry():
    from vtkmodules.vtkFiltersSources import vtkSphereSource
    from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper
    scene = Scene(mri=image(mri_ball()))
    scene.place_camera()
    without = scene.gpu()
    # An opaque black sphere in front of the volume centre hides it.
    sphere = vtkSphereSource()
    camera = scene.renderer.GetActiveCamera()
    focal = np.asarray(camera.GetFocalPoint())
    towards = np.asarray(camera.GetPosition()) - focal
    sphere.SetCenter(*(focal + 20.0 * towards / np.linalg.norm(towards)))
    sphere.SetRadius(2.0)
    sphere.SetThetaResolution(32)
    sphere.SetPhiResolution(32)
    mapper = vtkPolyDataMapper()
    mapper.SetInputConnection(sphere.GetOutputPort())
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(0.0, 0.0, 0.0)
    actor.GetProperty().SetAmbient(0.0)
    actor.GetProperty().SetDiffuse(0.0)
    actor.GetProperty().SetSpecular(0.0)
    scene.renderer.AddActor(actor)
    with_sphere = scene.gpu()
    centre = (SIZE[1] // 2, SIZE[0] // 2)
    assert without[centre].mean() > 30.0
    # Only the volume between the camera and the sphere (none) is left.
    assert with_sphere[centre].mean() < 3.0


def test_shader_contains_only_the_features_present():
    scene = Scene(mri=image(mri_ball()))
    scene.place_camera()
    scene.gpu()
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "mriVolume" in source
    for absent in ("ctVolume", "fieldVolume", "clipPlanes", "insideClip", "corridor", "blob",
                   "isoValues", "best"):
        assert absent not in source, f"an MRI-only composite shader contains '{absent}'"
    builds = scene.mapper.GetShaderBuildCount()
    scene.gpu()
    scene.renderer.GetActiveCamera().Azimuth(30.0)
    scene.gpu()
    assert scene.mapper.GetShaderBuildCount() == builds, "camera changes must not rebuild"
    scene.mapper.SetCTInputData(image(ct_shell()))
    scene.mapper.SetInputProperty(1, ct_property())
    plane = vtkPlane()
    plane.SetNormal(0.0, 0.0, 1.0)
    scene.mapper.AddClippingPlane(plane)
    scene.gpu()
    assert scene.mapper.GetShaderBuildCount() == builds + 1
    source = scene.mapper.GetLastFragmentShaderSource()
    assert "ctVolume" in source and "clipPlanes[1]" in source and "fieldVolume" not in source
    scene.mapper.SetBlendModeToMaximumIntensity()
    scene.gpu()
    assert "best" in scene.mapper.GetLastFragmentShaderSource()
    assert "correctOpacity(c.a" not in scene.mapper.GetLastFragmentShaderSource()


def catch_errors(obj):
    from dbsplan.errors import ErrorCatcher
    return ErrorCatcher(obj).messages


@pytest.mark.parametrize("case", ["no-property", "one-voxel", "two-components", "blend",
                                  "fields-without-property"])
def test_bad_input_is_an_error_and_draws_nothing(case):
    scene = Scene(mri=image(mri_ball()))
    scene.place_camera()
    if case == "no-property":
        scene.mapper.SetCTInputData(image(ct_shell()))
    elif case == "one-voxel":
        scene.mapper.SetMRIInputData(image(np.zeros((1, 8, 8), np.uint8)))
    elif case == "two-components":
        bad = image(mri_ball())
        array = numpy_to_vtk(np.zeros((bad.GetNumberOfPoints(), 2), np.float32), deep=True)
        bad.GetPointData().SetScalars(array)
        scene.mapper.SetMRIInputData(bad)
    elif case == "blend":
        scene.mapper.SetBlendModeToAdditive()
    else:
        scene.mapper.AddFieldSphere([0.0, 0.0, 0.0], 2.0)
    messages = catch_errors(scene.mapper)
    scene.window.Render()
    assert not scene.mapper.GetLastRenderSucceeded()
    assert messages, "no error was reported"
    expected = {"no-property": "no transfer functions", "one-voxel": "at least 2 voxels",
                "two-components": "single-component", "blend": "not supported",
                "fields-without-property": "SetFieldProperty"}[case]
    assert any(expected in m for m in messages), messages


def test_no_input_is_an_error_for_the_reference():
    # Without inputs the renderer never asks the mapper to draw (no bounds);
    # building the scene says why.
    scene = Scene()
    messages = catch_errors(scene.mapper)
    reference = vtkDBSMultiVolumeReferenceRenderer()
    assert reference.Render(scene.mapper, scene.renderer, scene.volume, 8, 8) is None
    assert any("no input" in m for m in messages), messages


def test_nan_and_huge_values_render_like_their_replacement():
    # NaN reads as the lowest float (below every threshold); 1e30 saturates
    # the table. GPU and CPU agree on both.
    values = mri_ball().astype(np.float32)
    values[10:14, 10:14, 10:14] = np.nan
    values[18:20, 18:20, 18:20] = 1e30
    compare(Scene(mri=image(values)))


def test_interactive_rate_uses_the_interactive_step():
    # While the window asks for interactive rates the GPU marches with
    # InteractiveSampleDistance: it matches the reference at that step and
    # differs from the still image.
    scene = Scene(mri=image(mri_ball()), ct=image(ct_shell()))
    scene.mapper.SetInteractiveSampleDistance(3.0)
    scene.place_camera()
    still = scene.gpu()
    scene.window.SetDesiredUpdateRate(30.0)
    moving = scene.gpu()
    reference = vtkDBSMultiVolumeReferenceRenderer()
    reference.SetSampleDistance(3.0)
    out = reference.Render(scene.mapper, scene.renderer, scene.volume, *scene.size)
    cpu = 255.0 * vtk_to_numpy(out.GetPointData().GetScalars()).reshape(
        scene.size[1], scene.size[0], 4)[:, :, :3]
    assert math.sqrt(float(((moving - cpu) ** 2).mean())) < RMSE_LEVELS
    assert math.sqrt(float(((moving - still) ** 2).mean())) > 0.5
