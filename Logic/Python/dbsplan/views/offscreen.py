# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The offscreen render window of every picture, reading its pixels back,
and writing pictures as PNG (atomically)."""
from pathlib import Path
from typing import Sequence

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkIOImage import vtkPNGWriter
from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkWindowToImageFilter
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL render window)

from ..errors import RenderError
from ..files import atomic


#: The largest side of an offscreen window, pixels (the case and `render
#: --size` allow [64, 4096]; a window of 0 used to become 300 x 300 silently,
#: 20000 x 20000 aborted in bad_alloc).
MAXIMUM_WINDOW_SIDE = 8192


def offscreen_window(size: Sequence[int]) -> vtkRenderWindow:
    if len(size) != 2 or not all(1 <= int(s) <= MAXIMUM_WINDOW_SIDE for s in size):
        raise RenderError(f"window size {list(size)} is outside [1, {MAXIMUM_WINDOW_SIDE}] "
                          "pixels per side")
    window = vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(int(size[0]), int(size[1]))
    window.SetMultiSamples(0)  # deterministic pixels for baselines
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


def numpy_view(image: vtkImageData) -> np.ndarray:
    return vtk_to_numpy(image.GetPointData().GetScalars())


def check_not_blank(image: vtkImageData, what: str) -> None:
    pixels = numpy_view(image)
    if pixels.max() == pixels.min():
        raise RenderError(f"{what}: the rendered image is uniform (value {pixels.max()}); "
                          "the OpenGL context probably cannot render volumes")


def write_png(image: vtkImageData, path: Path) -> Path:
    """Writes a PNG atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    with atomic(path) as temporary:
        writer = vtkPNGWriter()
        writer.SetInputData(image)
        writer.SetFileName(str(temporary))
        writer.Write()
        if writer.GetErrorCode() != 0 or not temporary.is_file():
            raise RenderError(f"cannot write '{path}'")
    return path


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
