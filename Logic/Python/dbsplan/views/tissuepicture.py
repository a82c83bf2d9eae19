# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""tissues.png: the MRI and its tissue classes side by side, in three planes
through the focus (top row the MRI, bottom row the classes over it: CSF blue,
grey matter orange, white matter pale yellow; partial volume blends the
colours), and below them a legend naming each colour. Axial and coronal are
radiological (patient right on screen left), sagittal has anterior on the
right; superior / anterior up. Drawn from the voxels (nearest neighbour in
world mm, the direction matrix honoured) and VTK's FreeType text renderer, no
OpenGL."""
from pathlib import Path

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkRenderingCore import vtkTextProperty, vtkTextRenderer
import vtkmodules.vtkRenderingFreeType  # noqa: F401  (registers the FreeType text renderer)

from ..imageio import voxel_to_world
from .offscreen import rgb_image, write_png

#: Colours of the fraction components by table name (RGB 0-1).
COLOURS = {"csf": (0.15, 0.45, 1.0), "grey_matter": (1.0, 0.55, 0.15),
           "white_matter": (1.0, 0.97, 0.75), "blood": (0.85, 0.1, 0.1)}
OTHER = (0.6, 0.3, 0.9)
#: Legend names by table name (others: the table name).
NAMES = {"csf": "CSF", "grey_matter": "grey matter", "white_matter": "white matter",
         "blood": "blood"}
#: (u, v) screen right and up per plane, world axes.
PLANES = (((-1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 0, 1)), ((0, 1, 0), (0, 0, 1)))


def _volume(image) -> np.ndarray:
    dims = image.GetDimensions()
    ncomp = image.GetNumberOfScalarComponents()
    return vtk_to_numpy(image.GetPointData().GetScalars()).reshape(dims[2], dims[1], dims[0], ncomp)


def _sample(volume: np.ndarray, to_ijk: np.ndarray, centre, u, v, half: float, n: int):
    """Nearest-neighbour slice (n x n, row 0 on top) of `volume` [k, j, i, c]."""
    t = (np.arange(n) + 0.5) / n * 2 * half - half
    uu, vv = np.meshgrid(t, -t)  # row 0 is the top (largest v)
    points = centre + uu[..., None] * np.asarray(u, float) + vv[..., None] * np.asarray(v, float)
    ijk = np.rint(np.c_[points.reshape(-1, 3), np.ones(n * n)] @ to_ijk.T)[:, :3].astype(int)
    dims = np.array(volume.shape[2::-1])
    inside = np.all((ijk >= 0) & (ijk < dims), axis=1)
    out = np.zeros((n * n, volume.shape[3]))
    i, j, k = ijk[inside].T
    out[inside] = volume[k, j, i]
    return out.reshape(n, n, -1), inside.reshape(n, n)


def tissue_picture(mri, tissue, focus, size, path: Path) -> Path:
    """Writes tissues.png (`tissue` a dbsplan.tissuemap.TissueMap on the MRI
    grid): the planes of tissue_pixels and the legend below them."""
    pixels = tissue_pixels(mri, tissue, focus, size)
    legend = legend_pixels(tissue.tissues, pixels.shape[1])
    return write_png(rgb_image(np.ascontiguousarray(np.vstack([pixels, legend]))), path)


def _text(label: str, font_size: int) -> np.ndarray:
    """`label` in white as [rows, columns] coverage 0-1 (row 0 on top)."""
    prop = vtkTextProperty()
    prop.SetFontSize(font_size)
    prop.SetColor(1.0, 1.0, 1.0)
    prop.SetBackgroundOpacity(0.0)
    image, extent = vtkImageData(), [0, 0]
    if not vtkTextRenderer.GetInstance().RenderString(prop, label, image, extent, 72):
        return np.zeros((font_size, 1))
    dims = image.GetDimensions()
    rgba = vtk_to_numpy(image.GetPointData().GetScalars()).reshape(dims[1], dims[0], 4)
    return rgba[:extent[1], :extent[0], 3][::-1] / 255.0  # VTK's row 0 is the bottom


def legend_pixels(tissues, width: int) -> np.ndarray:
    """A strip `width` pixels wide naming the colour of each tissue (its
    swatch as drawn over the MRI: 65 % over mid-grey), [rows, width, 3] uint8."""
    font = int(np.clip(width // 40, 10, 28))
    height = 2 * font
    strip = np.zeros((height, width, 3))
    x = font
    for name in tissues:
        colour = np.asarray(COLOURS.get(name, OTHER))
        top = (height - font) // 2
        if x + font > width:
            break
        strip[top:top + font, x:x + font] = 0.35 * 0.5 + 0.65 * colour
        x += font + font // 2
        text = _text(NAMES.get(name, name), font)
        rows, cols = text.shape
        cols = min(cols, width - x)
        if cols <= 0:
            break
        y = max(0, (height - rows) // 2)
        rows = min(rows, height - y)
        strip[y:y + rows, x:x + cols] = np.maximum(strip[y:y + rows, x:x + cols],
                                                   text[:rows, :cols, None])
        x += cols + 2 * font
    return (np.clip(strip, 0, 1) * 255).astype(np.uint8)


def tissue_pixels(mri, tissue, focus, size) -> np.ndarray:
    """The picture of tissue_picture as [rows, columns, 3] uint8."""
    n = int(max(64, min(size[0] // 3, size[1] // 2)))
    to_ijk = np.linalg.inv(voxel_to_world(mri))
    m = voxel_to_world(mri)
    dims = np.array(mri.GetDimensions())
    corners = np.array([[a, b, c, 1] for a in (0, dims[0] - 1) for b in (0, dims[1] - 1)
                        for c in (0, dims[2] - 1)]) @ m.T
    half = 0.5 * float(np.max(corners[:, :3].max(0) - corners[:, :3].min(0)))
    centre = np.asarray(focus, float)
    t1 = _volume(mri)[..., 0].astype(float)
    lo, hi = np.percentile(t1, [1, 99.5])
    fractions = _volume(tissue.fractions)
    colours = np.array([COLOURS.get(name, OTHER) for name in tissue.tissues])
    panel = np.zeros((2 * n, 3 * n, 3))
    for p, (u, v) in enumerate(PLANES):
        grey, inside = _sample(t1[..., None], to_ijk, centre, u, v, half, n)
        grey = np.clip((grey[..., 0] - lo) / max(hi - lo, 1e-12), 0, 1) * inside
        frac, _ = _sample(fractions, to_ijk, centre, u, v, half, n)
        weight = np.clip(frac.sum(axis=-1, keepdims=True), 0, 1)
        colour = frac @ colours / np.maximum(frac.sum(axis=-1, keepdims=True), 1e-6)
        base = np.repeat(grey[..., None], 3, axis=-1)
        panel[:n, p * n:(p + 1) * n] = base
        panel[n:, p * n:(p + 1) * n] = (1 - 0.65 * weight) * base + 0.65 * weight * colour
    return (np.clip(panel, 0, 1) * 255).astype(np.uint8)
