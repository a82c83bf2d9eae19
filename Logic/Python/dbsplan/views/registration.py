# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""registration_check.png: three orthogonal planes through the focus, the MRI
in grey with the CT's bone (HU above a threshold) laid over it in orange.
When the CT->MRI matrix is right, the orange band sits on the MRI's dark
skull. Pure numpy: the planes are index planes of the MRI grid, resampled to
square millimetres."""
from pathlib import Path

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData

from .. import imageio
from .offscreen import rgb_image, write_png
from .presets import BONE_HU, intensity_window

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
