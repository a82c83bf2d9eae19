# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Test and benchmark helper: localiser rods drawn into a CT with partial
volume, at any pose of the frame relative to the CT's voxel grid.

vtkDBSHeadPhantomSource draws its frame posts without partial volume (a
voxel is in a post or not by its centre), so their ends are only known to a
slice, and only at one grid phase. A scanner integrates over each voxel:
here every voxel near a rod is split into n^3 sub-points and takes the rod's
HU by the fraction of them inside the rod (a cylinder with flat ends).
"""
import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk

from dbsplan import imageio
from dbsplan.registration import apply


def draw_rods(ct, geometry, frame_to_world, hu=1500.0, supersample=4):
    """Writes the rods of `geometry` (dbsplan.frame.FrameGeometry, frame mm),
    placed by `frame_to_world` (4x4, frame mm -> the CT's world mm), into
    `ct` (vtkImageData, float or integer HU), mixing by partial volume.
    Returns the rods' segments in world mm, [(start, end, radius), ...]."""
    dims = np.array(ct.GetDimensions())
    v2w = imageio.voxel_to_world(ct)
    w2v = np.linalg.inv(v2w)
    values = imageio.scalars(ct).reshape(dims[2], dims[1], dims[0]).astype(np.float64)
    n = supersample
    offsets = (np.arange(n) + 0.5) / n - 0.5
    sub = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), axis=-1).reshape(-1, 3)
    segments = []
    for rod in geometry.rods:
        p0, p1 = apply(frame_to_world, [rod.start, rod.end])
        r = rod.radius
        axis = p1 - p0
        length = float(np.linalg.norm(axis))
        axis /= length
        corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
        box = np.vstack([p0, p1])
        box_lo, box_hi = box.min(axis=0) - r - 1, box.max(axis=0) + r + 1
        ijk = apply(w2v, box_lo + corners * (box_hi - box_lo))
        lo = np.maximum(np.floor(ijk.min(axis=0)).astype(int) - 1, 0)
        hi = np.minimum(np.ceil(ijk.max(axis=0)).astype(int) + 1, dims - 1)
        ii, jj, kk = np.meshgrid(*(np.arange(lo[a], hi[a] + 1) for a in range(3)), indexing="ij")
        centres = np.stack([ii.ravel(), jj.ravel(), kk.ravel()], axis=1).astype(float)
        fraction = np.zeros(len(centres))
        for offset in sub:
            q = apply(v2w, centres + offset) - p0
            t = q @ axis
            d2 = np.sum(q * q, axis=1) - t * t
            fraction += (t >= 0) & (t <= length) & (d2 < r * r)
        fraction /= len(sub)
        hit = fraction > 0
        i, j, k = (centres[hit].astype(int).T)
        values[k, j, i] = (1 - fraction[hit]) * values[k, j, i] + fraction[hit] * hu
        segments.append((p0, p1, r))
    ct.GetPointData().SetScalars(numpy_to_vtk(values.ravel().astype(np.float32), deep=True))
    return segments
