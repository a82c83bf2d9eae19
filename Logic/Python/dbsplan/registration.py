# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""CT-to-MRI registration and stereotactic frame registration.

* :func:`register_images`: vtkDBSRigidRegistration (Mattes mutual
  information through ITK, multi-resolution, head masks, centre-of-mass
  start) with errors as :class:`RegistrationError`; gives the case's
  ``ct_to_mri`` (CT world mm -> MRI world mm).
* :func:`fit_rigid`, :func:`fit_affine`, :func:`fiducial_errors`: paired
  points (fiducials, landmarks) -> least-squares rigid (Arun, Huang and
  Blostein, IEEE PAMI 9(5), 1987, with Umeyama's reflection correction, IEEE
  PAMI 13(4), 1991, eq. 39-41) and affine fits, and the fiducial registration
  error of every point.
* :func:`detect_rods` and :func:`register_frame`: the frame's localiser rods
  found in a CT (threshold, connected components, principal-axis line fit)
  and fitted to a frame geometry (dbsplan.frame), giving ``ct_to_frame``.

Method and limits: Documentation/Registration.md.
"""
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from scipy.ndimage import binary_dilation
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkImagingMorphological import vtkImageConnectivityFilter

from . import files, imageio
from .errors import DBSPlanError, ErrorCatcher, last_line
from .frame import FrameGeometry
from .vtkDBSRegistration import vtkDBSRigidRegistration


class RegistrationError(DBSPlanError, RuntimeError):
    """A registration that could not be computed (bad images, no overlap, too few rods)."""


# ---------------------------------------------------------------------------
# Intensity-based CT -> MRI

#: vtkDBSRigidRegistration properties by keyword.
OPTIONS = {
    "levels": "NumberOfLevels",
    "bins": "NumberOfHistogramBins",
    "sampling": "SamplingFraction",
    "iterations": "MaximumIterations",
    "initial_step": "InitialStepLength",
    "minimum_step": "MinimumStepLength",
    "relaxation": "RelaxationFactor",
    "mri_mask_margin": "FixedMaskMargin",
    "ct_mask_threshold": "MovingMaskThreshold",
    "minimum_overlap": "MinimumOverlap",
    "seed": "Seed",
}
_INTEGER_OPTIONS = {"levels", "bins", "iterations", "seed"}


@dataclass
class ImageRegistration:
    ct_to_mri: np.ndarray          #: 4x4, CT world mm -> MRI world mm
    initial_ct_to_mri: np.ndarray  #: the centre-of-mass start
    metric: float                  #: final Mattes metric (negative MI; lower is better)
    iterations: int                #: optimiser iterations over all levels
    seconds: float
    stop_condition: str
    ct_in_mri: vtkImageData        #: the CT resampled on the MRI grid (float HU)


def _numpy(m: vtkMatrix4x4) -> np.ndarray:
    return np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])


def register_images(mri: vtkImageData, ct: vtkImageData, mri_mask: vtkImageData = None,
                    ct_mask: vtkImageData = None, progress=None, ct_is_hu: bool = True,
                    gradient_images: bool = False, **options) -> ImageRegistration:
    """Rigid CT -> MRI by Mattes mutual information (vtkDBSRigidRegistration)."""
    f = vtkDBSRigidRegistration()
    catcher = ErrorCatcher(f)
    for key, value in options.items():
        if key not in OPTIONS:
            raise TypeError(f"unknown registration option {key!r} (allowed: {', '.join(OPTIONS)})")
        getattr(f, "Set" + OPTIONS[key])(int(value) if key in _INTEGER_OPTIONS else float(value))
    if catcher.messages:
        raise RegistrationError(last_line(catcher.messages))
    f.SetFixedData(mri)
    f.SetMovingData(ct)
    if mri_mask is not None:
        f.SetFixedMaskData(mri_mask)
    if ct_mask is not None:
        f.SetMovingMaskData(ct_mask)
    f.SetMovingIsCT(ct_is_hu)
    f.SetGradientImages(gradient_images)
    if progress is not None:
        progress.watch(f)
    f.Update()
    if catcher.messages:
        raise RegistrationError(last_line(catcher.messages))
    result, initial = vtkMatrix4x4(), vtkMatrix4x4()
    f.GetMovingToFixedMatrix(result)
    f.GetInitialMovingToFixedMatrix(initial)
    out = vtkImageData()
    out.ShallowCopy(f.GetOutput())
    return ImageRegistration(ct_to_mri=_numpy(result), initial_ct_to_mri=_numpy(initial),
                             metric=f.GetFinalMetricValue(), iterations=f.GetNumberOfIterations(),
                             seconds=f.GetElapsedSeconds(), stop_condition=f.GetStopCondition(),
                             ct_in_mri=out)


# ---------------------------------------------------------------------------
# Paired points


def _points(p, name: str) -> np.ndarray:
    a = np.asarray(p, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or not np.all(np.isfinite(a)):
        raise RegistrationError(f"{name}: expected N x 3 finite coordinates, got shape {a.shape}")
    return a


def fit_rigid(moving, fixed) -> np.ndarray:
    """Least-squares rigid 4x4 with fixed ≈ R moving + t (>= 3 non-collinear pairs)."""
    p, q = _points(moving, "moving points"), _points(fixed, "fixed points")
    if len(p) != len(q) or len(p) < 3:
        raise RegistrationError(f"a rigid fit needs at least 3 point pairs, got {len(p)} and {len(q)}")
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    h = (p - pc).T @ (q - qc)                       # cross-covariance (Arun eq. 11)
    u, s, vt = np.linalg.svd(h)
    if s[1] < 1e-9 * max(s[0], 1e-300):
        raise RegistrationError("the moving points are collinear: a rigid fit is not determined")
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T)) or 1.0])  # no reflection (Umeyama)
    r = vt.T @ d @ u.T
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = qc - r @ pc
    return m


def fit_affine(moving, fixed) -> np.ndarray:
    """Least-squares affine 4x4 (>= 4 non-coplanar pairs)."""
    p, q = _points(moving, "moving points"), _points(fixed, "fixed points")
    if len(p) != len(q) or len(p) < 4:
        raise RegistrationError(f"an affine fit needs at least 4 point pairs, got {len(p)} and {len(q)}")
    a = np.hstack([p, np.ones((len(p), 1))])
    if np.linalg.matrix_rank(a, tol=1e-9 * np.abs(a).max()) < 4:
        raise RegistrationError("the moving points are coplanar: an affine fit is not determined")
    x, *_ = np.linalg.lstsq(a, q, rcond=None)
    m = np.eye(4)
    m[:3, :] = x.T
    return m


def apply(m: np.ndarray, points) -> np.ndarray:
    p = np.asarray(points, float)
    return p @ np.asarray(m)[:3, :3].T + np.asarray(m)[:3, 3]


def fiducial_errors(m: np.ndarray, moving, fixed) -> np.ndarray:
    """Per-point fiducial registration error |M moving - fixed| in mm."""
    return np.linalg.norm(apply(m, moving) - np.asarray(fixed, float), axis=1)


# ---------------------------------------------------------------------------
# Localiser rods


@dataclass
class DetectedRod:
    centre: np.ndarray     #: world mm, on the axis (the excess-HU-weighted centroid)
    direction: np.ndarray  #: unit vector along the axis
    start: np.ndarray      #: axis end with the smaller projection on `direction`
    end: np.ndarray
    length: float          #: mm
    radius: float          #: mm, RMS distance of its voxels from the axis times sqrt(2)
    voxels: int


def detect_rods(ct: vtkImageData, threshold_hu: float = 300.0, minimum_length_mm: float = 40.0,
                maximum_radius_mm: float = 10.0) -> List[DetectedRod]:
    """Straight bright rods in a CT: connected components of HU >= threshold
    that are long (axis >= minimum_length_mm), thin (RMS radius <=
    maximum_radius_mm) and do not touch the image border (a clipped rod has
    wrong ends). The skull, a large round shell, is no rod. Each rod is then
    located to a fraction of a voxel from the CT's values around it
    (:func:`_refine_rod`)."""
    connectivity = vtkImageConnectivityFilter()
    plain, _ = imageio.axis_aligned_copy(ct)
    connectivity.SetInputData(plain)
    connectivity.SetScalarRange(threshold_hu, 1e30)
    connectivity.SetExtractionModeToAllRegions()
    connectivity.SetLabelModeToSizeRank()
    connectivity.SetLabelScalarTypeToInt()
    connectivity.Update()
    labels = imageio.scalars(connectivity.GetOutput()).ravel()
    dims = ct.GetDimensions()
    voxel_to_world = imageio.voxel_to_world(ct)
    in_label = np.nonzero(labels)[0]
    if len(in_label) == 0:
        return []
    hu = imageio.scalars(plain).reshape(dims[2], dims[1], dims[0]).astype(np.float64)
    order = in_label[np.argsort(labels[in_label], kind="stable")]
    sorted_labels = labels[order]
    bounds = np.flatnonzero(np.diff(sorted_labels)) + 1
    rods = []
    for group in np.split(order, bounds):
        if len(group) < 8:
            continue
        k, rem = np.divmod(group, dims[0] * dims[1])
        j, i = np.divmod(rem, dims[0])
        ijk = np.stack([i, j, k], axis=1)
        if (ijk.min(axis=0) == 0).any() or (ijk.max(axis=0) == np.array(dims) - 1).any():
            continue
        xyz = ijk @ voxel_to_world[:3, :3].T + voxel_to_world[:3, 3]
        centred = xyz - xyz.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        along = centred @ vt[0]
        across = centred - np.outer(along, vt[0])
        radius = float(np.sqrt(2.0 * np.mean(np.sum(across ** 2, axis=1))))
        if along.max() - along.min() < 0.5 * minimum_length_mm or radius > maximum_radius_mm:
            continue  # not elongated or too thick: no rod (the refinement needs a rod)
        rod = _refine_rod(hu, ijk, voxel_to_world, np.array(ct.GetSpacing()), radius, len(group))
        if rod is not None and rod.length >= minimum_length_mm:
            rods.append(rod)
    return rods


def _refine_rod(hu: np.ndarray, ijk: np.ndarray, voxel_to_world: np.ndarray, spacing: np.ndarray,
                radius: float, voxels: int) -> Optional[DetectedRod]:
    """Sub-voxel axis and ends of one thresholded rod.

    The rod's excess over its background, w = HU - b (b: the median of a
    one-voxel shell around the rod's voxels grown by two), is summed over
    the grown voxels. The axis passes through the w-weighted centroid along
    the principal axis of the w-weighted voxel positions (so the partial
    volume of the rod's rim places it between voxel centres). For the
    length, the index axis a most aligned with the rod cuts it into slices;
    a slice through the middle holds w_s = A dz / |cos t| (A: excess per mm
    of rod, dz: the slice spacing, t: the angle to axis a), so the length is
    sum(w) / median(w_s over the middle half) x dz / |cos t|, and the ends
    lie half of it either side of the centroid: partial-volume end slices
    count by their fraction. A rod drawn without partial volume (in or out
    by the voxel centre) keeps the one-slice uncertainty of its ends."""
    dims = np.array(hu.shape[::-1])
    lo = np.maximum(ijk.min(axis=0) - 3, 0)
    hi = np.minimum(ijk.max(axis=0) + 3, dims - 1)
    crop = hu[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1]
    inside = np.zeros(crop.shape, bool)
    inside[ijk[:, 2] - lo[2], ijk[:, 1] - lo[1], ijk[:, 0] - lo[0]] = True
    cube = np.ones((3, 3, 3), bool)
    near = binary_dilation(inside, cube, iterations=2)
    shell = binary_dilation(near, cube) & ~near
    background = float(np.median(crop[shell])) if shell.any() else float(crop[~inside].min(initial=0.0))
    kk, jj, ii = np.nonzero(near)
    w = crop[kk, jj, ii] - background
    index = np.stack([ii + lo[0], jj + lo[1], kk + lo[2]], axis=1)
    xyz = index @ voxel_to_world[:3, :3].T + voxel_to_world[:3, 3]
    total = w.sum()
    if not total > 0:
        return None
    centre = (w[:, None] * xyz).sum(axis=0) / total
    positive = np.clip(w, 0.0, None)
    d = xyz - centre
    _, vectors = np.linalg.eigh((positive[:, None] * d).T @ d)
    direction = vectors[:, -1]
    if direction[np.argmax(np.abs(direction))] < 0:
        direction = -direction
    axes = voxel_to_world[:3, :3] / spacing          # world direction of each index axis
    cosines = np.abs(axes.T @ direction)
    a = int(np.argmax(cosines))
    slices = index[:, a] - lo[a]
    per_slice = np.bincount(slices, weights=w, minlength=hi[a] - lo[a] + 1)
    first, last = ijk[:, a].min() - lo[a], ijk[:, a].max() - lo[a]
    quarter = (last - first) / 4.0
    middle = per_slice[int(np.ceil(first + quarter)):int(np.floor(last - quarter)) + 1]
    plateau = float(np.median(middle)) if len(middle) else 0.0
    if not plateau > 0:
        return None
    length = float(total / plateau * spacing[a] / cosines[a])
    return DetectedRod(centre, direction, centre - 0.5 * length * direction,
                       centre + 0.5 * length * direction, length, radius, voxels)


@dataclass
class FrameRegistration:
    ct_to_frame: np.ndarray                  #: 4x4, CT world mm -> frame mm (rigid)
    affine_ct_to_frame: Optional[np.ndarray] #: least-squares affine, when the points allow one
    fre_mm: np.ndarray                       #: per fiducial (rod ends), rigid fit
    fre_rms_mm: float
    fiducials: List[Dict]                    #: name, CT point, frame point, FRE
    rods: List[DetectedRod] = field(default_factory=list)
    rotation_deg: float = 0.0                #: angle of the fitted rotation


def _rotation_angle_deg(m: np.ndarray) -> float:
    c = (np.trace(m[:3, :3]) - 1.0) / 2.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def register_frame(ct: vtkImageData, geometry: FrameGeometry, maximum_rotation_deg: float = 45.0,
                   **detect_options) -> FrameRegistration:
    """Detects the localiser rods in `ct` and fits them to `geometry`.

    Fiducials are the two axis ends of every detected rod, paired with the
    ends of a rod of the geometry. The pairing is the one, among all
    assignments of detected to known rods (and both end orders), with the
    smallest rigid-fit residual whose rotation is below maximum_rotation_deg:
    a frame's localiser is symmetric (a rectangle of posts maps onto itself
    by 180 deg), and a CT is taken with the frame fixed to the table in
    roughly the scanner's axes, so the small rotation is the right one."""
    rods = detect_rods(ct, **detect_options)
    if len(rods) < 2:
        raise RegistrationError(f"found {len(rods)} localiser rod(s) in the CT (at least 2 needed): "
                                "is the frame in the field of view, above the rod threshold?")
    known = geometry.rods
    if len(rods) > len(known):
        rods = sorted(rods, key=lambda r: -r.voxels)[:len(known)]
    dims = np.array(ct.GetDimensions())
    ct_centre = (imageio.voxel_to_world(ct) @ np.append(0.5 * (dims - 1), 1.0))[:3]
    candidates = []
    for assignment in itertools.permutations(range(len(known)), len(rods)):
        ct_points, frame_points = [], []
        for rod, index in zip(rods, assignment):
            target = known[index]
            ends = (rod.start, rod.end)
            # The detected direction's sign is arbitrary: pair the ends by the
            # known rod's direction, as seen through the frame's small rotation.
            if np.dot(rod.direction, target.direction) < 0:
                ends = ends[::-1]
            ct_points += list(ends)
            frame_points += [target.start, target.end]
        try:
            m = fit_rigid(ct_points, frame_points)
        except RegistrationError:
            continue
        if _rotation_angle_deg(m) > maximum_rotation_deg:
            continue
        rms = float(np.sqrt(np.mean(fiducial_errors(m, ct_points, frame_points) ** 2)))
        # Where the frame's centre lands in the CT: a CT is centred on the
        # head, which is inside the frame.
        offset = float(np.linalg.norm(apply(np.linalg.inv(m), [np.zeros(3)])[0] - ct_centre))
        candidates.append((rms, offset, m, assignment, ct_points, frame_points))
    if not candidates:
        raise RegistrationError("no pairing of the detected rods with the frame geometry "
                                f"{geometry.name!r} gives a rotation below {maximum_rotation_deg} deg")
    # Some rods seen, or a symmetric frame: several pairings fit equally well
    # (two parallel posts fit the front pair as well as the back pair). Among
    # the fits within 0.5 mm RMS of the best, the one that puts the frame's
    # centre nearest the CT's centre wins.
    least = min(c[0] for c in candidates)
    best = min((c for c in candidates if c[0] <= least + 0.5), key=lambda c: c[1])
    best = (best[0],) + best[2:]
    rms, m, assignment, ct_points, frame_points = best
    errors = fiducial_errors(m, ct_points, frame_points)
    affine = None
    try:
        affine = fit_affine(ct_points, frame_points)
    except RegistrationError:
        pass  # the rod ends of parallel rods in one plane are coplanar
    fiducials = []
    for n, index in enumerate(assignment):
        for e, end in enumerate(("from", "to")):
            p = 2 * n + e
            fiducials.append({"name": f"{known[index].name} {end}",
                              "ct_mm": [float(v) for v in ct_points[p]],
                              "frame_mm": [float(v) for v in frame_points[p]],
                              "fre_mm": float(errors[p])})
    return FrameRegistration(ct_to_frame=m, affine_ct_to_frame=affine, fre_mm=errors,
                             fre_rms_mm=float(np.sqrt(np.mean(errors ** 2))), fiducials=fiducials,
                             rods=rods, rotation_deg=_rotation_angle_deg(m))


# ---------------------------------------------------------------------------
# Result file


def matrix_list(m: np.ndarray) -> List[List[float]]:
    return [[float(round(v, 9)) for v in row] for row in np.asarray(m)]


def write_result(result: Dict, path) -> Path:
    """The registration result as JSON (atomic)."""
    return files.write_text(json.dumps(result, indent=2) + "\n", Path(path))
