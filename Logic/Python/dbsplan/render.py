"""Offscreen pictures of a plan: the volume-rendered MRI with its leads, and a
registration checkerboard of MRI and CT.

Until DBS::Rendering brings its own mapper, the 3D view uses VTK's
vtkGPUVolumeRayCastMapper; the leads are vtkDBSLeadActor (DBS::Rendering),
each contact coloured by its state. Nothing here assumes X: the render window is VTK's default for the build (GLX under Xvfb
on Debian, OSMesa or EGL elsewhere), switched to offscreen rendering.
"""
import os
from pathlib import Path
from typing import Sequence

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction, vtkPlane
from vtkmodules.vtkIOImage import vtkPNGWriter
from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkRenderer, vtkRenderWindow,
                                         vtkVolume, vtkVolumeProperty, vtkWindowToImageFilter)
from vtkmodules.vtkRenderingVolume import vtkGPUVolumeRayCastMapper
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL render window)
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (and the GPU volume mapper)

from . import imageio
from .resources import load_json, resource

# Contact colours by state (RGB); insulation is the lead body.
STATE_COLOURS = {"cathode": (1.0, 0.55, 0.1), "anode": (0.2, 0.5, 1.0), "off": (0.78, 0.78, 0.8)}
INSULATION_COLOUR = (0.32, 0.33, 0.38)


class RenderError(RuntimeError):
    pass


def preset(name: str) -> dict:
    presets = load_json(resource("Presets", "volume.json"))
    if name not in presets:
        raise RenderError(f"unknown volume preset '{name}'; known: {', '.join(sorted(presets))}")
    return presets[name]


def intensity_window(image: vtkImageData, low_percentile: float, high_percentile: float):
    values = imageio.scalars(image)
    low, high = np.percentile(values, [low_percentile, high_percentile])
    if not high > low:
        high = low + 1.0  # constant image: any window shows it
    return float(low), float(high)


def volume_property(image: vtkImageData, preset_name: str) -> vtkVolumeProperty:
    p = preset(preset_name)
    low, high = intensity_window(image, p["low_percentile"], p["high_percentile"])
    colour = vtkColorTransferFunction()
    for t, r, g, b in p["color"]:
        colour.AddRGBPoint(low + t * (high - low), r, g, b)
    opacity = vtkPiecewiseFunction()
    for t, a in p["opacity"]:
        opacity.AddPoint(low + t * (high - low), a)
    prop = vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(p.get("unit_distance_mm", 2.0))
    prop.SetInterpolationTypeToLinear()
    if p.get("shade", True):
        prop.ShadeOn()
        prop.SetAmbient(p.get("ambient", 0.3))
        prop.SetDiffuse(p.get("diffuse", 0.7))
        prop.SetSpecular(p.get("specular", 0.1))
    return prop


def volume_actor(image: vtkImageData, preset_name: str, clipping_planes=()) -> vtkVolume:
    # The mapper sees axis-aligned data; the direction goes into the prop's
    # matrix, so oblique acquisitions are placed correctly on any VTK.
    plain, placement = imageio.axis_aligned_copy(image)
    mapper = vtkGPUVolumeRayCastMapper()
    mapper.SetInputData(plain)
    mapper.SetBlendModeToComposite()
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetSampleDistance(0.5 * min(image.GetSpacing()))
    for plane in clipping_planes:
        mapper.AddClippingPlane(plane)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(volume_property(image, preset_name))
    volume.SetUserMatrix(placement)
    return volume


def lead_actors(lead) -> list:
    """The lead as DBS::Rendering draws it: vtkDBSLeadSource's mesh
    (hemispherical tip, shaft, contacts exactly at their catalogue intervals,
    segments of directional leads) coloured by contact state."""
    from .leadviews import lead_actor
    actor = lead_actor(lead)
    actor.SetInsulationColor(*INSULATION_COLOUR)
    actor.SetCathodeColor(*STATE_COLOURS["cathode"])
    actor.SetAnodeColor(*STATE_COLOURS["anode"])
    actor.SetOffColor(*STATE_COLOURS["off"])
    return [actor]


def offscreen_window(size: Sequence[int]) -> vtkRenderWindow:
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(int(size[0]), int(size[1]))
    window.SetMultiSamples(0)  # deterministic pixels for baselines
    return window


def scene(mri: vtkImageData, leads, focus, size: Sequence[int],
          preset_name: str = "t1-cutaway") -> vtkRenderWindow:
    """The MRI cut open by a coronal plane through `focus` (the posterior half
    stays), seen from anterior-right-superior, with all leads in front."""
    cut = vtkPlane()
    cut.SetOrigin(*focus)
    cut.SetNormal(0.0, -1.0, 0.0)
    renderer = vtkRenderer()
    renderer.SetBackground(0.08, 0.09, 0.12)
    renderer.AddVolume(volume_actor(mri, preset_name, [cut]))
    for lead in leads:
        for actor in lead_actors(lead):
            renderer.AddActor(actor)
    window = offscreen_window(size)
    window.AddRenderer(renderer)
    camera = renderer.GetActiveCamera()
    camera.SetFocalPoint(*focus)
    camera.SetPosition(*(np.asarray(focus) + np.array([0.45, 1.0, 0.5]) * 400.0))
    camera.SetViewUp(0.0, 0.0, 1.0)
    renderer.ResetCamera()
    camera.SetFocalPoint(*focus)
    camera.Zoom(1.6)
    renderer.ResetCameraClippingRange()
    return window


def grabber(window: vtkRenderWindow) -> vtkWindowToImageFilter:
    """Renders `window` and reads its back buffer (RGB) into a filter."""
    window.Render()
    grab = vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOff()
    grab.Update()
    return grab


def capture(window: vtkRenderWindow) -> vtkImageData:
    grab = grabber(window)
    image = vtkImageData()
    image.DeepCopy(grab.GetOutput())
    return image


def write_png(image: vtkImageData, path: Path) -> Path:
    """Writes a PNG atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    temporary = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    writer = vtkPNGWriter()
    writer.SetInputData(image)
    writer.SetFileName(str(temporary))
    writer.Write()
    if writer.GetErrorCode() != 0 or not temporary.is_file():
        temporary.unlink(missing_ok=True)
        raise RenderError(f"cannot write '{path}'")
    os.replace(temporary, path)
    return path


def check_not_blank(image: vtkImageData, what: str) -> None:
    pixels = numpy_view(image)
    if pixels.max() == pixels.min():
        raise RenderError(f"{what}: the rendered image is uniform (value {pixels.max()}); "
                          "the OpenGL context probably cannot render volumes")


def numpy_view(image: vtkImageData) -> np.ndarray:
    from vtkmodules.util.numpy_support import vtk_to_numpy
    return vtk_to_numpy(image.GetPointData().GetScalars())


def snapshot(mri: vtkImageData, leads, focus, size, path: Path) -> Path:
    window = scene(mri, leads, focus, size)
    mapper = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp().GetMapper()
    volume = window.GetRenderers().GetFirstRenderer().GetVolumes().GetLastProp()
    window.Render()
    if not mapper.IsRenderSupported(window, volume.GetProperty()):
        raise RenderError("this OpenGL context cannot run vtkGPUVolumeRayCastMapper")
    image = capture(window)
    check_not_blank(image, "snapshot")
    window.Finalize()
    return write_png(image, path)


# ---------------------------------------------------------------------------
# Registration check: three orthogonal planes through `focus`, the MRI in grey
# with the CT's bone (HU above a threshold) laid over it in orange. When the
# CT->MRI matrix is right, the orange band sits on the MRI's dark skull.

BONE_HU = 300.0
BONE_COLOUR = np.array([1.0, 0.55, 0.1])


def _window(values: np.ndarray, low: float, high: float) -> np.ndarray:
    return np.clip((values.astype(np.float64) - low) / max(high - low, 1e-12), 0.0, 1.0)


def _display_plane(volume: np.ndarray, image: vtkImageData, fixed_axis: int, index: int,
                   height: int) -> np.ndarray:
    """One index plane of a [k, j, i] volume, oriented for display (superior,
    else anterior, up; patient right, else anterior, to the right) and
    resampled to square millimetres, `height` pixels high."""
    plane = np.take(volume, index, axis=2 - fixed_axis)  # rows, columns = the other two axes
    axes = [a for a in (2, 1, 0) if a != fixed_axis]  # index axes (i=0, j=1, k=2) in array order
    d = imageio.voxel_to_world(image)[:3, :3]
    directions = [d[:, a] / np.linalg.norm(d[:, a]) for a in axes]
    spacing = [image.GetSpacing()[a] for a in axes]
    # Vertical: the axis closer to superior-inferior (or anterior-posterior).
    score = [abs(v[2]) * 10 + abs(v[1]) for v in directions]
    vertical = 0 if score[0] >= score[1] else 1
    horizontal = 1 - vertical
    if vertical == 1:
        plane = plane.T
    vv, hv = directions[vertical], directions[horizontal]
    up = vv[2] if abs(vv[2]) > 1e-3 else vv[1]
    if up > 0:  # row 0 must be the most superior (or anterior) row
        plane = plane[::-1, :]
    right = hv[0] if abs(hv[0]) > 1e-3 else hv[1]
    if right < 0:
        plane = plane[:, ::-1]
    rows_mm = plane.shape[0] * spacing[vertical]
    cols_mm = plane.shape[1] * spacing[horizontal]
    width = max(1, int(round(height * cols_mm / rows_mm)))
    r = np.minimum((np.arange(height) + 0.5) / height * plane.shape[0], plane.shape[0] - 1).astype(int)
    c = np.minimum((np.arange(width) + 0.5) / width * plane.shape[1], plane.shape[1] - 1).astype(int)
    return plane[np.ix_(r, c)]


def bone_overlay(mri: vtkImageData, ct_in_mri: vtkImageData, focus, path: Path,
                 height: int = 256) -> Path:
    """Sagittal-, coronal- and axial-most index planes through `focus`, side by side."""
    mri_values = imageio.scalars(mri)
    ct_values = imageio.scalars(ct_in_mri)
    low, high = intensity_window(mri, 1.0, 99.5)
    ijk = np.linalg.inv(imageio.voxel_to_world(mri)) @ np.append(np.asarray(focus, float), 1.0)
    dims = mri.GetDimensions()
    index = [int(np.clip(round(ijk[a]), 0, dims[a] - 1)) for a in range(3)]
    panels = []
    for axis in range(3):
        grey = _window(_display_plane(mri_values, mri, axis, index[axis], height), low, high)
        bone = _display_plane(ct_values, mri, axis, index[axis], height) > BONE_HU
        rgb = np.repeat(grey[..., None], 3, axis=-1)
        rgb[bone] = 0.4 * rgb[bone] + 0.6 * BONE_COLOUR
        panels += [rgb, np.zeros((height, 4, 3))]
    picture = (np.concatenate(panels[:-1], axis=1) * 255.0 + 0.5).astype(np.uint8)
    return write_png(rgb_image(picture), path)


def rgb_image(pixels: np.ndarray) -> vtkImageData:
    """A numpy [rows, columns, 3] uint8 picture (row 0 on top) as vtkImageData."""
    rows, cols, _ = pixels.shape
    image = vtkImageData()
    image.SetDimensions(cols, rows, 1)
    flat = np.ascontiguousarray(pixels[::-1]).reshape(-1, 3)  # VTK's row 0 is the bottom
    array = numpy_to_vtk(flat, deep=True)
    array.SetName("RGB")
    image.GetPointData().SetScalars(array)
    return image
