# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""vtkDBSMultiVolumeMapper in the windows a host makes: multisampled (VTK's
default) and single-sampled, beside a vtkGPUVolumeRayCastMapper volume and
opaque actors, in several viewports of one window, with depth peeling on;
and the one configuration it refuses (depth peeling of volumes).

Each image is checked against the CPU reference
(vtkDBSMultiVolumeReferenceRenderer), with the depth of the other props read
from the window and the rest of the scene composited under the reference
(premultiplied "over"), and the multisampled image against the single-sampled
one of the same scene."""
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkFloatArray
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkFiltersSources import vtkCubeSource, vtkSphereSource
from vtkmodules.vtkRenderingCore import (vtkActor, vtkPolyDataMapper, vtkRenderWindow,
                                         vtkRenderer, vtkVolume, vtkWindowToImageFilter)
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkOpenGLGPUVolumeRayCastMapper

from dbsplan.errors import ErrorCatcher
from dbsplan.vtkDBSRendering import vtkDBSMultiVolumeMapper, vtkDBSMultiVolumeReferenceRenderer
from test_render_multivolume import (P99_LEVELS, RMSE_LEVELS, ct_property, ct_shell, image,
                                     mri_ball, mri_property)

SIZE = (160, 100)
SAMPLES = (0, 8)
# Multisampled against single-sampled image of the same scene, in 8-bit
# levels. The ray caster shades once per pixel and writes every sample, so
# volume pixels are the same; only the opaque actors' edges are antialiased.
# Measured on llvmpipe (8 samples asked for, 4 granted): RMSE 0.00 without
# actors, at most 3.1 with them (the edges of small spheres in a small window).
MSAA_RMSE_LEVELS = 5.0

_WINDOWS = {}


def window(samples, size=SIZE):
    """One offscreen window per (samples, size) for the test run (see
    test_render_multivolume.shared_window); the previous renderers go."""
    key = (samples, tuple(size))
    win = _WINDOWS.get(key)
    if win is None:
        win = _WINDOWS[key] = vtkRenderWindow()
        win.SetOffScreenRendering(1)
        win.SetSize(*size)
        win.SetMultiSamples(samples)
    renderers = win.GetRenderers()
    for renderer in [renderers.GetItemAsObject(i) for i in range(renderers.GetNumberOfItems())]:
        win.RemoveRenderer(renderer)
    return win


def fused_volume(ct=True, position=(0.0, 0.0, 0.0)):
    mapper = vtkDBSMultiVolumeMapper()
    mapper.SetSampleDistance(0.5)
    mapper.SetMRIInputData(image(mri_ball()))
    mapper.SetInputProperty(0, mri_property())
    if ct:
        mapper.SetCTInputData(image(ct_shell()))
        mapper.SetInputProperty(1, ct_property())
        mapper.SetBoneThreshold(300.0)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetPosition(*position)
    return mapper, volume


def gpu_volume(position):
    """The same MRI ball through VTK's own GPU ray caster."""
    mapper = vtkOpenGLGPUVolumeRayCastMapper()
    mapper.SetInputData(image(mri_ball()))
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(mri_property())
    volume.SetPosition(*position)
    return volume


def sphere(centre, radius, colour, opacity=1.0):
    source = vtkSphereSource()
    source.SetCenter(*centre)
    source.SetRadius(radius)
    source.SetThetaResolution(48)
    source.SetPhiResolution(48)
    return flat_actor(source, colour, opacity)


def cube(centre, length, colour):
    source = vtkCubeSource()
    source.SetCenter(*centre)
    source.SetXLength(length)
    source.SetYLength(length)
    source.SetZLength(length)
    return flat_actor(source, colour)


def flat_actor(source, colour, opacity=1.0):
    """Unlit (ambient 1): its pixels are exactly its colour."""
    mapper = vtkPolyDataMapper()
    mapper.SetInputConnection(source.GetOutputPort())
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(*colour)
    actor.GetProperty().SetOpacity(opacity)
    actor.GetProperty().SetAmbient(1.0)
    actor.GetProperty().SetDiffuse(0.0)
    return actor


def look(renderer, position, focus=(15.5, 15.5, 15.5)):
    camera = renderer.GetActiveCamera()
    camera.SetFocalPoint(*focus)
    camera.SetPosition(*position)
    camera.SetViewUp(0.0, 0.0, 1.0)
    renderer.ResetCamera()
    renderer.ResetCameraClippingRange()


def grab(win):
    """The window's RGB pixels as float [rows (bottom first), columns, 3]."""
    shot = vtkWindowToImageFilter()
    shot.SetInput(win)
    shot.SetInputBufferTypeToRGB()
    shot.ReadFrontBufferOff()
    shot.Update()
    width, height = win.GetSize()
    rgb = vtk_to_numpy(shot.GetOutput().GetPointData().GetScalars())
    return rgb.reshape(height, width, 3).astype(np.float64)


def pixels_of(renderer, win):
    """(x0, y0, width, height) of a renderer's viewport in window pixels."""
    width, height = win.GetSize()
    vp = renderer.GetViewport()
    x0, y0 = int(round(vp[0] * width)), int(round(vp[1] * height))
    return x0, y0, int(round(vp[2] * width)) - x0, int(round(vp[3] * height)) - y0


def expected_image(win, parts):
    """What the window must show: for each (renderer, mapper, volume) the CPU
    reference of the fused volume, its rays ended at the depth of the rest of
    the scene, premultiplied over the rest of the scene (rendered with the
    fused volumes hidden). Returns that image and the one without them."""
    for _, _, volume in parts:
        volume.VisibilityOff()
    win.Render()
    behind = grab(win)
    expected = behind.copy()
    for renderer, mapper, volume in parts:
        x0, y0, w, h = pixels_of(renderer, win)
        z = vtkFloatArray()
        win.GetZbufferData(x0, y0, x0 + w - 1, y0 + h - 1, z)
        depth = vtkImageData()
        depth.SetDimensions(w, h, 1)
        depth.GetPointData().SetScalars(z)
        reference = vtkDBSMultiVolumeReferenceRenderer()
        reference.SetDepthImage(depth)
        out = reference.Render(mapper, renderer, volume, w, h)
        assert out is not None
        rgba = vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, 4).astype(np.float64)
        tile = expected[y0:y0 + h, x0:x0 + w]
        tile[:] = 255.0 * rgba[:, :, :3] + (1.0 - rgba[:, :, 3:]) * tile
    for _, _, volume in parts:
        volume.VisibilityOn()
    return expected, behind


def error_levels(a, b):
    error = np.abs(a - b)
    return math.sqrt(float((error ** 2).mean())), float(np.percentile(error, 99)), error.max()


def render(win, mappers):
    win.Render()
    for mapper in mappers:
        assert mapper.GetLastRenderSucceeded()
    if win.GetMultiSamples() != 0:
        # The context granted a multisampled framebuffer (llvmpipe: 4 of 8).
        assert win.GetMultiSamples() > 1
    return grab(win)


def check_against_reference(image_, expected, what):
    rmse, p99, top = error_levels(image_, expected)
    print(f"{what} vs CPU reference: RMSE {rmse:.2f}, p99 {p99:.1f}, max {top:.1f}")
    assert rmse < RMSE_LEVELS and p99 < P99_LEVELS, \
        f"{what} vs CPU reference: RMSE {rmse:.2f}, 99th percentile {p99:.1f}, max {top:.1f}"


def check_against_single_sampled(images, what):
    rmse, p99, top = error_levels(images[8], images[0])
    print(f"{what}, 8 vs 0 samples: RMSE {rmse:.2f}, p99 {p99:.1f}, max {top:.1f}")
    assert rmse < MSAA_RMSE_LEVELS, \
        f"{what}, 8 vs 0 samples: RMSE {rmse:.2f}, 99th percentile {p99:.1f}, max {top:.1f}"
    return rmse


def test_fused_scene_is_the_same_multisampled_and_single_sampled():
    images = {}
    for samples in SAMPLES:
        win = window(samples)
        renderer = vtkRenderer()
        mapper, volume = fused_volume()
        renderer.AddVolume(volume)
        win.AddRenderer(renderer)
        look(renderer, (60.0, -110.0, 50.0))
        images[samples] = render(win, [mapper])
        assert images[samples].mean() > 5.0, f"{samples} samples: the image is blank"
        expected, _ = expected_image(win, [(renderer, mapper, volume)])
        check_against_reference(images[samples], expected, f"{samples} samples")
    rmse = check_against_single_sampled(images, "fused scene")
    assert rmse < 0.5  # no antialiased edge in a volume-only scene


def test_beside_a_gpu_volume_and_opaque_actors():
    # The fused ball on the left with a green sphere inside it (seen through
    # its front half); VTK's GPU ray caster draws the same ball on the right,
    # a blue cube in front of its lower half; the camera looks along +y.
    images = {}
    for samples in SAMPLES:
        win = window(samples)
        renderer = vtkRenderer()
        mapper, volume = fused_volume(ct=False, position=(-20.0, 0.0, 0.0))
        renderer.AddVolume(volume)
        renderer.AddVolume(gpu_volume((20.0, 0.0, 0.0)))
        renderer.AddActor(sphere((-4.5, 15.5, 15.5), 5.0, (0.0, 1.0, 0.0)))
        renderer.AddActor(cube((35.5, -10.0, 6.0), 8.0, (0.0, 0.0, 1.0)))
        win.AddRenderer(renderer)
        look(renderer, (15.5, -150.0, 15.5))
        images[samples] = render(win, [mapper])
        expected, _ = expected_image(win, [(renderer, mapper, volume)])
        check_against_reference(images[samples], expected, f"{samples} samples")
        shown = images[samples]
        rows, cols = shown.shape[:2]
        left, right = shown[:, : cols // 2], shown[:, cols // 2:]
        # The fused ball: tissue colours (red over blue) on the left.
        tissue = (left[:, :, 0] > 60) & (left[:, :, 0] > left[:, :, 2] + 15)
        assert tissue.sum() > 300, f"{samples} samples: no fused tissue on the left"
        # The green sphere inside it, dimmed by the ball's front half.
        green = (left[:, :, 1] > left[:, :, 0] + 30) & (left[:, :, 1] > 80)
        assert green.sum() > 40, f"{samples} samples: the sphere inside the ball is not seen"
        # VTK's ball on the right and the blue cube in front of it.
        assert (right[:, :, 0] > 60).sum() > 300, f"{samples} samples: no GPU-mapper volume"
        blue = (right[:, :, 2] > 250) & (right[:, :, 0] < 5)
        assert blue.sum() > 50, f"{samples} samples: the cube is not drawn"
    check_against_single_sampled(images, "mixed scene")


def test_two_viewports_in_one_window():
    # Left viewport: the fused scene from one side; right viewport, raised by
    # a quarter of the window: the MRI ball from the front with an opaque
    # sphere in front of its centre. Each viewport has its own depth.
    images = {}
    for samples in SAMPLES:
        win = window(samples)
        left, right = vtkRenderer(), vtkRenderer()
        left.SetViewport(0.0, 0.0, 0.5, 1.0)
        right.SetViewport(0.5, 0.25, 1.0, 1.0)
        left_mapper, left_volume = fused_volume()
        right_mapper, right_volume = fused_volume(ct=False)
        left.AddVolume(left_volume)
        right.AddVolume(right_volume)
        right.AddActor(sphere((15.5, 2.0, 15.5), 4.0, (0.0, 1.0, 0.0)))
        win.AddRenderer(left)
        win.AddRenderer(right)
        look(left, (60.0, -100.0, 40.0))
        look(right, (15.5, -150.0, 15.5))
        images[samples] = render(win, [left_mapper, right_mapper])
        expected, _ = expected_image(
            win, [(left, left_mapper, left_volume), (right, right_mapper, right_volume)])
        for renderer, what in ((left, "left"), (right, "right")):
            x0, y0, w, h = pixels_of(renderer, win)
            tile = images[samples][y0:y0 + h, x0:x0 + w]
            assert tile.mean() > 5.0, f"{samples} samples: the {what} viewport is blank"
            check_against_reference(tile, expected[y0:y0 + h, x0:x0 + w],
                                    f"{samples} samples, {what} viewport")
        # The sphere in front of the right ball: pure green at its centre.
        x0, y0, w, h = pixels_of(right, win)
        centre = images[samples][y0 + h // 2 - 2:y0 + h // 2 + 2, x0 + w // 2 - 2:x0 + w // 2 + 2]
        assert np.all(centre[:, :, 1] > 250) and np.all(centre[:, :, 0] < 5)
    check_against_single_sampled(images, "two viewports")


def test_depth_peeling_of_translucent_geometry():
    # Depth peeling on, a translucent sphere above the ball (it makes the
    # renderer peel): the volume is drawn after the peeled geometry as usual.
    images = {}
    for samples in SAMPLES:
        win = window(samples)
        renderer = vtkRenderer()
        renderer.SetUseDepthPeeling(1)
        mapper, volume = fused_volume()
        renderer.AddVolume(volume)
        renderer.AddActor(sphere((15.5, 0.0, 42.0), 4.0, (1.0, 0.0, 1.0), opacity=0.5))
        win.AddRenderer(renderer)
        look(renderer, (15.5, -150.0, 15.5))
        images[samples] = render(win, [mapper])
        assert renderer.GetLastRenderingUsedDepthPeeling()
        expected, _ = expected_image(win, [(renderer, mapper, volume)])
        check_against_reference(images[samples], expected, f"{samples} samples")
        assert (images[samples][:, :, 0] > 60).sum() > 300, f"{samples} samples: blank volume"
    # VTK 9.1's own dual depth peeling loses the translucent sphere in a
    # multisampled window on llvmpipe (without this mapper too), so the
    # comparison is on the volume's rows only (below the sphere).
    rows = images[0].shape[0] * 2 // 3
    rmse = check_against_single_sampled({s: images[s][:rows] for s in SAMPLES}, "depth peeling")
    assert rmse < 0.5


def test_depth_peeling_of_volumes_is_refused():
    # UseDepthPeelingForVolumes with translucent geometry draws the volume
    # inside vtkDualDepthPeelingPass, whose shader code this mapper cannot
    # take: an error naming it and a failed render, never a silent blank.
    for samples in SAMPLES:
        win = window(samples)
        renderer = vtkRenderer()
        renderer.SetUseDepthPeeling(1)
        renderer.SetUseDepthPeelingForVolumes(1)
        mapper, volume = fused_volume()
        renderer.AddVolume(volume)
        renderer.AddActor(sphere((15.5, 0.0, 42.0), 4.0, (1.0, 0.0, 1.0), opacity=0.5))
        win.AddRenderer(renderer)
        look(renderer, (15.5, -150.0, 15.5))
        messages = ErrorCatcher(mapper).messages
        win.Render()
        assert not mapper.GetLastRenderSucceeded()
        assert any("UseDepthPeelingForVolumes" in m and "vtkDualDepthPeelingPass" in m
                   for m in messages), messages
        # Without translucent geometry there is nothing to peel: drawn.
        renderer.RemoveAllViewProps()
        renderer.AddVolume(volume)
        del messages[:]
        win.Render()
        assert mapper.GetLastRenderSucceeded() and not messages
        assert grab(win).mean() > 5.0
