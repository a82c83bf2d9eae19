# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: rigid CT -> MRI registration (vtkDBSRigidRegistration) against
SimpleITK's ImageRegistrationMethod (Mattes MI, PyPI, in a bench venv) and
elastix (Debian), on the same NIfTI files in the same run; and the frame's
localiser-rod registration on the phantom.

Inputs:
  * phantom: the head phantom's MRI and CT (frame posts on) with its known
    CT->MRI matrix, for a few rigid motions;
  * real: the T1 of Resources/Cases/itk_t1.json and a CT-like image made from
    it (air -1000 HU, skull 1200 HU, scalp 20 HU, CSF / grey / white matter
    from its reference labels, blurred, 10 HU noise, frame posts beside the
    head) on an axial 1.6 x 1.6 x 2 mm grid, under many random rigid motions
    up to 15 deg and 20 mm (known truth).
Metric: target registration error (TRE) over the brain: mean over the
reference brain voxels of |estimate^-1 x - truth^-1 x|, x in MRI world mm.
Writes Documentation/Benchmarks/registration.md and ends with the headline
lines `bench registration ...`.
"""
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv-registration"
PEERS = ["SimpleITK"]
OUT = ROOT / "Documentation" / "Benchmarks"
MOTIONS = int(os.environ.get("DBSPLAN_BENCH_MOTIONS", "16"))


def ensure_venv():
    """Re-runs this script inside the benchmark venv, creating it if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        print(f"bench: creating {VENV} ({', '.join(PEERS)})", flush=True)
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)], check=True)
    if subprocess.run([str(python), "-c", "import SimpleITK"], capture_output=True).returncode:
        subprocess.run([str(python), "-m", "pip", "install", "-q", *PEERS], check=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import numpy as np  # noqa: E402
import SimpleITK as sitk  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402
from vtkmodules.vtkCommonMath import vtkMatrix4x4  # noqa: E402
from vtkmodules.vtkImagingGeneral import vtkImageGaussianSmooth  # noqa: E402

from dbsplan import frame, imageio  # noqa: E402
from dbsplan.pipeline import resample_onto  # noqa: E402
from dbsplan.registration import apply, register_frame, register_images  # noqa: E402
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource  # noqa: E402

sys.path.insert(0, str(ROOT / "Testing" / "Python"))
from localiser_rods import draw_rods  # noqa: E402  (test helper: rods with partial volume)

LOAD = os.getloadavg()
DATA = Path("/usr/share/doc/insighttoolkit5-examples/examples/Data")
FLIP = np.diag([-1.0, -1.0, 1.0])  # RAS <-> LPS


def say(text):
    print(f"bench registration: {text}", file=sys.stderr, flush=True)


def random_motion(rng, max_deg=15.0, max_mm=20.0, centre=(0.0, 0.0, 0.0)):
    """A rigid map: rotation by up to max_deg about `centre`, then a shift of
    up to max_mm (uniform in the ball)."""
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = math.radians(rng.uniform(0, max_deg))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    direction = rng.normal(size=3)
    c = np.asarray(centre, float)
    m[:3, 3] = c - m[:3, :3] @ c + direction / np.linalg.norm(direction) * max_mm * rng.uniform(0, 1) ** (1 / 3)
    return m


def rotation_deg(m):
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(m[:3, :3]) - 1) / 2))))


def tre(moving_points_est, truth, mri_points):
    d = np.linalg.norm(moving_points_est - apply(np.linalg.inv(truth), mri_points), axis=1)
    return float(d.mean()), float(d.max())


# ---------------------------------------------------------------------------
# Inputs


def phantom_inputs(motions):
    cases = []
    for n, (rot, shift) in enumerate(motions):
        p = vtkDBSHeadPhantomSource()
        p.SetDimensions(112, 112, 112)
        p.SetSpacing(1.9, 1.9, 1.9)
        p.SetCTRotation(*rot)
        p.SetCTTranslation(*shift)
        images = {}
        for port, name in ((0, "mri"), (1, "ct"), (2, "labels")):
            if n > 0 and name != "ct":
                images[name] = cases[0][name]
                continue
            p.Update(port)
            image = vtkImageData()
            image.DeepCopy(p.GetOutput(port))
            images[name] = image
        m = vtkMatrix4x4()
        p.GetCTToMRIMatrix(m)
        truth = np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])
        labels = imageio.scalars(images["labels"])
        k, j, i = np.nonzero((labels >= 4) & (labels <= 8))
        cases.append(dict(images, truth=truth, brain=_world(images["labels"], i, j, k),
                          name=f"phantom {n}: rot {rot}, shift {shift}", motion=truth))
    return cases


def _world(image, i, j, k):
    ijk = np.stack([i, j, k, np.ones_like(i)], axis=1).astype(float)
    return (ijk @ imageio.voxel_to_world(image).T)[:, :3]


def hu_of_t1(t1, labels):
    """A CT-like image on the T1's grid: Hounsfield units from the T1 and its labels."""
    v = imageio.scalars(t1).astype(np.float64)
    lab = imageio.scalars(labels)
    brain = lab > 0
    # Head: the T1 above a low threshold, with slice-wise filling of its inside
    # (the dark skull between scalp and brain is inside the head).
    low = 0.15 * np.percentile(v, 99)
    head = v > low
    filled = np.zeros_like(head)
    for z in range(head.shape[0]):
        rows = head[z]
        for r in range(rows.shape[0]):
            cols = np.flatnonzero(rows[r])
            if len(cols):
                filled[z, r, cols[0]:cols[-1] + 1] = True
    hu = np.full(v.shape, -1000.0)
    hu[filled] = 20.0                                    # scalp, muscle
    dark = filled & ~brain & (v < np.percentile(v[brain], 5))
    hu[dark] = 1200.0                                    # skull: dark in T1, inside the head
    means = {int(l): v[lab == l].mean() for l in np.unique(lab[brain])}
    ranked = sorted(means, key=means.get)                # darkest label first: CSF, grey, white
    for l, value in zip(ranked, (8.0, 38.0, 27.0)):
        hu[lab == l] = value
    out = vtkImageData()
    out.DeepCopy(t1)
    from vtkmodules.util.numpy_support import numpy_to_vtk
    array = numpy_to_vtk(hu.ravel().astype(np.float32), deep=True)
    out.GetPointData().SetScalars(array)
    smooth = vtkImageGaussianSmooth()
    smooth.SetInputData(imageio.axis_aligned_copy(out)[0])
    smooth.SetStandardDeviations(0.4, 0.4, 0.3)
    smooth.Update()
    blurred = vtkImageData()
    blurred.DeepCopy(smooth.GetOutput())
    blurred.SetDirectionMatrix(t1.GetDirectionMatrix())
    return blurred


def real_inputs(rng, count):
    t1 = imageio.read_image(DATA / "KmeansTest_T1UCharRaw.nii.gz")
    labels = imageio.read_image(DATA / "KmeansTest_T1RawSkullStrip.nii.gz")
    hu = hu_of_t1(t1, labels)
    lab = imageio.scalars(labels)
    k, j, i = np.nonzero(lab > 0)
    brain = _world(labels, i, j, k)
    centre = brain.mean(axis=0)
    # The CT grid: axial, 1.6 x 1.6 x 2 mm, centred on the brain, 240 x 240 x 180 mm.
    grid = vtkImageData()
    dims = (150, 150, 90)
    grid.SetDimensions(*dims)
    grid.SetSpacing(1.6, 1.6, 2.0)
    grid.SetOrigin(*(centre - 0.5 * np.array([1.6 * 149, 1.6 * 149, 2.0 * 89])))
    grid.AllocateScalars(10, 1)  # VTK_FLOAT
    cases = []
    for n in range(count):
        motion = random_motion(rng, centre=centre)  # CT world -> MRI world, about the brain's centre
        ct = resample_onto(hu, np.linalg.inv(motion), grid, background=-1000.0)
        values = imageio.scalars(ct)
        # Frame posts in CT coordinates, beside the head (as on the phantom).
        kk, jj, ii = np.meshgrid(np.arange(dims[2]), np.arange(dims[1]), np.arange(dims[0]), indexing="ij")
        x = grid.GetOrigin()[0] + 1.6 * ii - centre[0]
        y = grid.GetOrigin()[1] + 1.6 * jj - centre[1]
        posts = ((np.abs(x) - 100) ** 2 + (np.abs(y) - 95) ** 2 < 16) & (kk > 10) & (kk < 80)
        values[posts] = 1500.0
        values += rng.normal(0, 10.0, values.shape)
        cases.append(dict(mri=t1, ct=ct, truth=motion, brain=brain, motion=motion,
                          name=f"real {n}: {rotation_deg(motion):.1f} deg, "
                               f"{np.linalg.norm(apply(motion, [centre])[0] - centre):.1f} mm"))
    return cases


# ---------------------------------------------------------------------------
# The three registrations, each from the same NIfTI files


def ours(case, folder):
    mri = imageio.read_image(folder / "mri.nii.gz")
    ct = imageio.read_image(folder / "ct.nii.gz")
    start = time.perf_counter()
    result = register_images(mri, ct)
    seconds = time.perf_counter() - start
    return apply(np.linalg.inv(result.ct_to_mri), case["brain"]), seconds


def simpleitk(case, folder):
    start = time.perf_counter()
    fixed = sitk.ReadImage(str(folder / "mri.nii.gz"), sitk.sitkFloat32)
    moving = sitk.ReadImage(str(folder / "ct.nii.gz"), sitk.sitkFloat32)
    init = sitk.CenteredTransformInitializer(fixed, moving, sitk.VersorRigid3DTransform(),
                                             sitk.CenteredTransformInitializerFilter.GEOMETRY)
    r = sitk.ImageRegistrationMethod()
    r.SetMetricAsMattesMutualInformation(numberOfHistogramBins=32)
    r.SetMetricSamplingStrategy(r.RANDOM)
    r.SetMetricSamplingPercentage(0.1, 1)
    r.SetInterpolator(sitk.sitkLinear)
    r.SetOptimizerAsRegularStepGradientDescent(learningRate=2.0, minStep=0.001, numberOfIterations=500,
                                               relaxationFactor=0.5, gradientMagnitudeTolerance=1e-8)
    r.SetOptimizerScalesFromPhysicalShift()
    r.SetShrinkFactorsPerLevel([4, 2, 1])
    r.SetSmoothingSigmasPerLevel([2, 1, 0.5])
    r.SmoothingSigmasAreSpecifiedInPhysicalUnitsOff()
    r.SetInitialTransform(init, inPlace=False)
    transform = r.Execute(fixed, moving)
    seconds = time.perf_counter() - start
    lps = case["brain"] @ FLIP
    moved = np.array([transform.TransformPoint(tuple(p)) for p in lps[::max(1, len(lps) // 4000)]])
    sub = case["brain"][::max(1, len(lps) // 4000)]
    return moved @ FLIP, seconds, sub


ELASTIX_PARAMETERS = """
(FixedInternalImagePixelType "float")
(MovingInternalImagePixelType "float")
(UseDirectionCosines "true")
(Registration "MultiResolutionRegistration")
(Interpolator "BSplineInterpolator")
(ResampleInterpolator "FinalBSplineInterpolator")
(Resampler "DefaultResampler")
(FixedImagePyramid "FixedSmoothingImagePyramid")
(MovingImagePyramid "MovingSmoothingImagePyramid")
(Optimizer "AdaptiveStochasticGradientDescent")
(Transform "EulerTransform")
(Metric "AdvancedMattesMutualInformation")
(AutomaticScalesEstimation "true")
(AutomaticTransformInitialization "true")
(AutomaticTransformInitializationMethod "GeometricalCenter")
(HowToCombineTransforms "Compose")
(NumberOfHistogramBins 32)
(NumberOfResolutions 3)
(MaximumNumberOfIterations 250)
(NumberOfSpatialSamples 4000)
(NewSamplesEveryIteration "true")
(ImageSampler "RandomCoordinate")
(BSplineInterpolationOrder 1)
(FinalBSplineInterpolationOrder 1)
(DefaultPixelValue -1000)
(WriteResultImage "false")
"""


def elastix(case, folder):
    (folder / "elastix.txt").write_text(ELASTIX_PARAMETERS)
    out = folder / "elastix"
    out.mkdir(exist_ok=True)
    start = time.perf_counter()
    r = subprocess.run(["elastix", "-f", str(folder / "mri.nii.gz"), "-m", str(folder / "ct.nii.gz"),
                        "-p", str(folder / "elastix.txt"), "-out", str(out), "-threads", str(os.cpu_count())],
                       capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if r.returncode:
        say(f"elastix failed on {case['name']}: {r.stdout[-300:]}")
        return None, seconds, None
    step = max(1, len(case["brain"]) // 4000)
    sub = case["brain"][::step]
    lps = sub @ FLIP
    (folder / "points.txt").write_text("point\n%d\n" % len(lps) + "\n".join(" ".join(f"{v:.6f}" for v in p) for p in lps))
    subprocess.run(["transformix", "-def", str(folder / "points.txt"), "-tp", str(out / "TransformParameters.0.txt"),
                    "-out", str(out)], capture_output=True, check=True)
    moved = []
    for line in (out / "outputpoints.txt").read_text().splitlines():
        part = line.split("OutputPoint = [")[1].split("]")[0]
        moved.append([float(v) for v in part.split()])
    return np.array(moved) @ FLIP, seconds, sub


def run_case(case):
    with tempfile.TemporaryDirectory(prefix="bench_registration_") as tmp:
        folder = Path(tmp)
        imageio.write_image(case["mri"], folder / "mri.nii.gz")
        imageio.write_image(case["ct"], folder / "ct.nii.gz")
        row = {"name": case["name"], "rotation_deg": rotation_deg(case["motion"]),
               "shift_mm": float(np.linalg.norm(apply(case["motion"], [case["brain"].mean(axis=0)])[0]
                                                - case["brain"].mean(axis=0)))}
        moved, row["ours_s"] = ours(case, folder)
        row["ours_tre"], row["ours_max"] = tre(moved, case["truth"], case["brain"])
        moved, row["sitk_s"], sub = simpleitk(case, folder)
        row["sitk_tre"], row["sitk_max"] = tre(moved, case["truth"], sub)
        moved, row["elastix_s"], sub = elastix(case, folder)
        if moved is None:
            row["elastix_tre"] = row["elastix_max"] = float("nan")
        else:
            row["elastix_tre"], row["elastix_max"] = tre(moved, case["truth"], sub)
    say(f"{row['name']}: TRE ours {row['ours_tre']:.2f} mm in {row['ours_s']:.1f} s, SimpleITK "
        f"{row['sitk_tre']:.2f} mm in {row['sitk_s']:.1f} s, elastix {row['elastix_tre']:.2f} mm in "
        f"{row['elastix_s']:.1f} s")
    return row


def _frame_errors(fr, frame_to_world):
    """Error of a frame fit at the frame centre and at 60 mm from it along
    each axis: |fit(p) - truth(p)| for those points p of the CT world."""
    probes = apply(frame_to_world, 60 * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)]))
    truth = np.linalg.inv(frame_to_world)
    err = np.linalg.norm(apply(fr.ct_to_frame, probes) - apply(truth, probes), axis=1)
    return float(err[0]), float(err.max())


def _moved_world(image, g):
    """The same voxels with the world moved by g (direction matrix and origin)."""
    moved = vtkImageData()
    moved.DeepCopy(image)
    v2w = g @ imageio.voxel_to_world(image)
    moved.SetDirectionMatrix(*(v2w[:3, :3] / np.array(image.GetSpacing())).ravel())
    moved.SetOrigin(*v2w[:3, 3])
    return moved


def frame_runs(rng, count, drawn):
    """The localiser rods of a phantom CT (all four posts in the field of
    view), fitted to the phantom_posts geometry.

    * The phantom's own posts (drawn without partial volume) under rigid
      motions of the CT's world: the voxels are the same in every run, so
      every run repeats one quantisation of the post ends.
    * `drawn` runs: the posts redrawn with partial volume (8^3 sub-points per
      voxel, Testing/Python/localiser_rods.py) at a random pose of the frame
      on the grid (up to 3 deg and 3 mm: the rod ends fall anywhere between
      voxel centres), then the CT world moved as above."""
    geometry = frame.load_geometry("phantom_posts")
    centre = np.eye(4)
    centre[:3, 3] = [0, -12, 0]  # the phantom's frame centre in CT mm
    rows = []
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(112, 134, 104)
    p.SetSpacing(1.9, 2.0, 1.9)
    p.Update(1)
    posts = vtkImageData()
    posts.DeepCopy(p.GetOutput(1))
    p.SetFrame(False)
    p.Update(1)
    head = vtkImageData()
    head.DeepCopy(p.GetOutput(1))
    for n in range(count + drawn):
        g = np.eye(4) if n in (0, count) else random_motion(rng, 10.0, 15.0)
        if n < count:
            kind, pose, ct = "phantom posts", centre, _moved_world(posts, g)
        else:
            kind, pose = "drawn rods", centre @ random_motion(rng, 3.0, 3.0)
            ct = vtkImageData()
            ct.DeepCopy(head)
            draw_rods(ct, geometry, pose, supersample=8)
            ct = _moved_world(ct, g)
        start = time.perf_counter()
        fr = register_frame(ct, geometry)
        seconds = time.perf_counter() - start
        at_centre, max60 = _frame_errors(fr, g @ pose)
        rows.append({"kind": kind, "fre": fr.fre_rms_mm, "centre": at_centre, "max60": max60,
                     "rods": len(fr.rods), "seconds": seconds})
    return rows


def capture(rows, key, limit=1.0):
    """Largest rotation / shift below which every motion was recovered (TRE < limit)."""
    failed = [r for r in rows if not r[key] < limit]
    ok = [r for r in rows if r[key] < limit]
    if not failed:
        return "all recovered", len(ok)
    worst = min(failed, key=lambda r: r["rotation_deg"])
    return (f"first failure at {worst['rotation_deg']:.1f} deg / {worst['shift_mm']:.1f} mm", len(ok))


def main():
    rng = np.random.default_rng(20261215)
    say(f"load average {LOAD[0]:.1f}; {MOTIONS} real motions")
    phantom = phantom_inputs([((4, -3, 6), (3, -5, 8)), ((-10, 7, 3), (-12, 9, -6)), ((2, 12, -8), (15, 4, 10))])
    rows_p = [run_case(c) for c in phantom]
    rows_r = [run_case(c) for c in real_inputs(rng, MOTIONS)]
    frames = frame_runs(rng, 4, 12)

    def med(rows, key):
        return statistics.median(r[key] for r in rows)

    lines = [
        "# Registration: vtkDBSRigidRegistration vs SimpleITK and elastix",
        "",
        "Written by `./dbsplan bench registration` (`Testing/Benchmarks/bench_registration.py`); do not edit by hand.",
        "",
        f"Machine: {os.cpu_count()} cores shared with other work, load average {LOAD[0]:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end (seconds vary with it). SimpleITK {sitk.Version.VersionString()} "
        "(PyPI wheel, ITK 5.4) and elastix 5.0.1 (Debian) read the same NIfTI files as ours (ITK 5.2, Debian), "
        "in the same run, one after the other. Times are wall-clock seconds of one registration each, "
        "reading the files included for the peers (a small part), excluded for ours.",
        "",
        "Settings. Ours: defaults (3 levels, shrink 4/2/1, smoothing 2/1/0.5 voxels, Mattes 32 bins, "
        "10 % random samples of the MRI head grown by 5 mm, RegularStepGradientDescent from 2 to 0.001 with relaxation 0.7, "
        "at most 500 iterations per level, physical-shift scales probed at 2000 MRI head points, CT head mask without "
        "the frame, centre-of-mass start of the head masks). "
        "SimpleITK: the same metric, optimiser (with relaxation 0.5, as in its examples), levels and sampling on the whole images, with its usual "
        "GEOMETRY (image centre) start. elastix: EulerTransform, AdvancedMattesMutualInformation 32 bins, 3 "
        "resolutions, AdaptiveStochasticGradientDescent 250 iterations with 4000 random samples, geometrical-centre start.",
        "",
        "TRE: mean (max) over the brain of the distance between where the estimate and the truth send each MRI "
        "brain point into the CT (phantom: labels 4-8; real: the reference skull-strip labels; peers on a "
        "subsample of about 4000 of the same points).",
        "",
        "## Phantom (112^3 at 1.9 mm, CT with frame posts, known CT->MRI matrix)",
        "",
        "| motion | ours TRE mm | s | SimpleITK TRE mm | s | elastix TRE mm | s |",
        "|---|---|---|---|---|---|---|",
    ]
    table = lambda r: (f"| {r['name']} | {r['ours_tre']:.3f} ({r['ours_max']:.2f}) | {r['ours_s']:.1f} | "
                       f"{r['sitk_tre']:.3f} ({r['sitk_max']:.2f}) | {r['sitk_s']:.1f} | "
                       f"{r['elastix_tre']:.3f} ({r['elastix_max']:.2f}) | {r['elastix_s']:.1f} |")
    lines += [table(r) for r in rows_p]
    lines += ["", f"## Real T1 (itk_t1, 128x128x62 at 2x2x3 mm) against a CT-like image made from it, {len(rows_r)} random motions up to 15 deg and 20 mm", "",
              "| motion | ours TRE mm | s | SimpleITK TRE mm | s | elastix TRE mm | s |", "|---|---|---|---|---|---|---|"]
    lines += [table(r) for r in sorted(rows_r, key=lambda r: r["rotation_deg"])]
    summary = []
    for name, key in (("ours", "ours_tre"), ("SimpleITK", "sitk_tre"), ("elastix", "elastix_tre")):
        text, ok = capture(rows_r, key)
        values = [r[key] for r in rows_r]
        summary.append(f"| {name} | {ok}/{len(rows_r)} | {statistics.median(values):.3f} | "
                       f"{np.mean([v for v in values if v < 1.0]) if ok else float('nan'):.3f} | {text} |")
    lines += ["", "### Capture range (recovered: mean TRE < 1 mm)", "",
              "| tool | recovered | median TRE mm | mean TRE of the recovered mm | capture |", "|---|---|---|---|---|"] + summary
    lines += ["", "## Frame localiser (phantom CT 112x134x104 at 1.9x2.0x1.9 mm, 4 posts in view, CT world moved by random rigid motions up to 10 deg and 15 mm)", "",
              "Phantom posts: vtkDBSHeadPhantomSource's own posts, drawn without partial volume, so their ends are "
              "known only to a slice, and the voxels are the same in every run (one quantisation, repeated). Drawn rods: "
              "the same posts drawn with partial volume (8^3 sub-points per voxel) at a random pose of the frame on the "
              "grid (up to 3 deg, 3 mm), so the ends fall anywhere between voxel centres. Errors: at the frame centre "
              "and the largest at 60 mm from it along the axes. Headline fre_mm_frame: median over the drawn rods.", "",
              "| run | rods drawn | rods found | FRE RMS mm | error at frame centre mm | max error within 60 mm mm | s |",
              "|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {f['kind']} | {f['rods']} | {f['fre']:.3f} | {f['centre']:.3f} | {f['max60']:.3f} | {f['seconds']:.2f} |"
              for n, f in enumerate(frames)]
    tre_p = med(rows_p, "ours_tre")
    tre_r = med(rows_r, "ours_tre")
    ratio = med(rows_p + rows_r, "ours_s") / med(rows_p + rows_r, "sitk_s")
    drawn = [f for f in frames if f["kind"] == "drawn rods"]
    fre = med(drawn, "fre")
    lines += ["", f"Drawn rods, medians: FRE {fre:.3f} mm, error at the frame centre {med(drawn, 'centre'):.3f} mm, "
              f"within 60 mm {med(drawn, 'max60'):.3f} mm. Phantom posts: FRE {med([f for f in frames if f not in drawn], 'fre'):.3f} mm, "
              f"at the frame centre {med([f for f in frames if f not in drawn], 'centre'):.3f} mm."]
    lines += ["", "Headlines: medians over the runs above (time ratio: median of our seconds over the median of "
              "SimpleITK's, phantom and real together).", "", "```",
              f"bench registration tre_mm_phantom {tre_p:.3f}",
              f"bench registration tre_mm_real {tre_r:.3f}",
              f"bench registration time_ratio_vs_sitk {ratio:.3f}",
              f"bench registration fre_mm_frame {fre:.3f}", "```", ""]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "registration.md").write_text("\n".join(lines))
    (OUT / "registration.json").write_text(json.dumps({"phantom": rows_p, "real": rows_r, "frame": frames}, indent=1))
    print(f"bench registration tre_mm_phantom {tre_p:.3f}")
    print(f"bench registration tre_mm_real {tre_r:.3f}")
    print(f"bench registration time_ratio_vs_sitk {ratio:.3f}")
    print(f"bench registration fre_mm_frame {fre:.3f}")


if __name__ == "__main__":
    main()
