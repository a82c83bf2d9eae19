"""Benchmark: vtkDBSSkullStrip against brainextractor (FSL BET re-implemented
in Python, PyPI) on the same NIfTI files, in the same run.

Inputs: the real T1 of Debian's insighttoolkit5-examples (reference: the
non-zero voxels of KmeansTest_T1RawSkullStrip.nii.gz) and the head phantom
at two resolutions and noise levels (reference: labels 4..8). Metrics: Dice,
Jaccard, symmetric 95th-percentile Hausdorff distance of the mask surfaces
(mm), and seconds (median of repeated runs). brainextractor runs in its own
venv (.venv-bench, made here on first use). Writes
Documentation/Benchmarks/skullstrip.md and .png (overlay of both masks on a
real slice) and Documentation/SkullStripSteps.png (the method step by step on
the real head), and ends with the headline lines `bench skullstrip ...`.
"""
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from vtkmodules.vtkCommonCore import vtkPoints, vtkSMPTools
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPolyData, vtkStaticPointLocator
from vtkmodules.vtkImagingMorphological import vtkImageContinuousDilate3D, vtkImageContinuousErode3D
from vtkmodules.vtkIOImage import vtkPNGWriter
from vtkmodules.util.numpy_support import numpy_to_vtk

import dbsplan
from dbsplan import files, imageio
from dbsplan.skullstrip import strip

ROOT = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).resolve().parents[2]))
WORK = ROOT / "build" / "bench_skullstrip"
VENV = ROOT / ".venv-bench"
DATA = Path("/usr/share/doc/insighttoolkit5-examples/examples/Data")
DOCS = ROOT / "Documentation"
OURS_REPEATS = 5
BET_REPEATS = 3
LOAD = os.getloadavg()


def say(text):
    print(f"bench skullstrip: {text}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# The peer's venv


def bet_python() -> Path:
    python = VENV / "bin" / "python"
    check = [str(python), "-c", "import brainextractor, nibabel"]
    if python.exists() and subprocess.run(check, capture_output=True).returncode == 0:
        return python
    say(f"creating {VENV} with brainextractor (pip)")
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)], check=True)
    subprocess.run([str(python), "-m", "pip", "install", "-q", "brainextractor"], check=True)
    return python


# ---------------------------------------------------------------------------
# Metrics


def surface_points(mask: np.ndarray, image: vtkImageData) -> np.ndarray:
    """World mm of the mask's boundary voxels (set voxels with a 6-neighbour outside)."""
    m = np.pad(mask, 1)
    inner = m.copy()
    for axis in range(3):
        inner &= np.roll(m, 1, axis) & np.roll(m, -1, axis)
    kji = np.argwhere((m & ~inner)[1:-1, 1:-1, 1:-1])
    ijk1 = np.c_[kji[:, ::-1], np.ones(len(kji))]
    return (imageio.voxel_to_world(image) @ ijk1.T).T[:, :3]


def directed_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    points = vtkPoints()
    points.SetData(numpy_to_vtk(np.ascontiguousarray(b), deep=True))
    poly = vtkPolyData()
    poly.SetPoints(points)
    locator = vtkStaticPointLocator()
    locator.SetDataSet(poly)
    locator.BuildLocator()
    nearest = np.fromiter((locator.FindClosestPoint(p) for p in a), dtype=np.int64, count=len(a))
    return np.linalg.norm(a - b[nearest], axis=1)


def metrics(mask: np.ndarray, truth: np.ndarray, image: vtkImageData) -> dict:
    both = np.logical_and(mask, truth).sum()
    union = np.logical_or(mask, truth).sum()
    a, b = surface_points(mask, image), surface_points(truth, image)
    hd95 = float(np.percentile(np.r_[directed_distances(a, b), directed_distances(b, a)], 95))
    return {"dice": 2.0 * both / (mask.sum() + truth.sum()), "jaccard": both / union, "hd95": hd95}


# ---------------------------------------------------------------------------
# Pictures (numpy + vtkPNGWriter: no plotting library needed)


def save_png(rgb: np.ndarray, path: Path) -> None:
    rgb = np.ascontiguousarray(np.flipud(np.clip(rgb, 0, 255).astype(np.uint8)))
    image = vtkImageData()
    image.SetDimensions(rgb.shape[1], rgb.shape[0], 1)
    image.GetPointData().SetScalars(numpy_to_vtk(rgb.reshape(-1, 3), deep=True))
    with files.atomic(path) as tmp:
        writer = vtkPNGWriter()
        writer.SetFileName(str(tmp))
        writer.SetInputData(image)
        writer.Write()


def grey(slice2d: np.ndarray, high: float) -> np.ndarray:
    g = np.clip(slice2d / high * 255.0, 0, 255)
    return np.stack([g, g, g], -1)


def outline(rgb: np.ndarray, mask2d: np.ndarray, colour) -> np.ndarray:
    m = mask2d.astype(bool)
    inner = m.copy()
    inner[1:] &= m[:-1]
    inner[:-1] &= m[1:]
    inner[:, 1:] &= m[:, :-1]
    inner[:, :-1] &= m[:, 1:]
    out = rgb.copy()
    out[m & ~inner] = colour
    return out


def tint(rgb: np.ndarray, mask2d: np.ndarray, colour, alpha=0.35) -> np.ndarray:
    out = rgb.copy()
    m = mask2d.astype(bool)
    out[m] = (1 - alpha) * out[m] + alpha * np.array(colour, dtype=float)
    return out


def to_mm(rgb: np.ndarray, row_mm: float, col_mm: float, px_per_mm: int = 1) -> np.ndarray:
    """Repeats pixels so each covers its true size (anisotropic voxels look right)."""
    return np.repeat(np.repeat(rgb, int(round(row_mm * px_per_mm)), 0),
                     int(round(col_mm * px_per_mm)), 1)


# ---------------------------------------------------------------------------


def make_inputs():
    WORK.mkdir(parents=True, exist_ok=True)
    cases = []
    t1 = DATA / "KmeansTest_T1UCharRaw.nii.gz"
    reference = imageio.scalars(imageio.read_image(DATA / "KmeansTest_T1RawSkullStrip.nii.gz")) > 0
    cases.append({"name": "real T1 (ITK KmeansTest, 128x128x62, 2x2x3 mm)", "key": "real",
                  "file": t1, "truth": reference})
    for key, dims, spacing, noise in (("phantom_1mm", (181, 217, 181), 1.0, 0.03),
                                      ("phantom_2mm", (96, 96, 96), 2.25, 0.08),
                                      ("phantom_demo", (96, 96, 96), 2.25, 0.03)):
        p = dbsplan.vtkDBSHeadPhantomSource()
        p.SetDimensions(*dims)
        p.SetSpacing(spacing, spacing, spacing)
        p.SetNoiseLevel(noise)
        p.Update(0)
        path = WORK / f"{key}.nii.gz"
        imageio.write_image(p.GetMRIOutput(), path)
        p.Update(2)
        labels = imageio.scalars(p.GetLabelOutput())
        cases.append({"name": f"phantom {'x'.join(map(str, dims))}, {spacing:g} mm, noise {noise:g}",
                      "key": key, "file": path, "truth": (labels >= 4) & (labels <= 8)})
    return cases


def run_ours(case):
    image = imageio.read_image(case["file"])
    seconds = []
    for _ in range(OURS_REPEATS):
        started = time.perf_counter()
        result = strip(image)
        seconds.append(time.perf_counter() - started)
    case["image"] = image
    case["ours"] = imageio.scalars(result.mask) > 0
    case["ours_seconds"] = statistics.median(seconds)
    case["ours_result"] = result
    say(f"{case['key']}: ours {case['ours_seconds']:.2f} s (median of {OURS_REPEATS})")


def run_bet(cases):
    python = bet_python()
    args = [str(python), str(Path(__file__).with_name("skullstrip_bet_worker.py")), str(BET_REPEATS)]
    for case in cases:
        case["bet_file"] = WORK / f"bet_{case['key']}.nii.gz"
        args += [str(case["file"]), str(case["bet_file"])]
    say(f"brainextractor on {len(cases)} inputs, {BET_REPEATS} runs each (a few minutes)")
    # The venv's own numpy must win over the build tree's path.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(args, capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise SystemExit(f"brainextractor failed:\n{out.stderr[-3000:]}")
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    for case, line in zip(cases, lines):
        case["bet_seconds"] = statistics.median(line["seconds"])
        case["bet_warmup"] = line["warmup_seconds"]
        case["bet"] = imageio.scalars(imageio.read_image(case["bet_file"])) > 0
        say(f"{case['key']}: brainextractor {case['bet_seconds']:.1f} s")


def library_morphology_seconds(case):
    """The library alternative for the cube erosions and the dilation:
    vtkImageContinuousErode3D / Dilate3D as three 1-D passes each (their
    kernel is an ellipsoid; a 1-D one is a line, three make the cube), on the
    step-1 image of the 1 mm phantom with the radii of steps 2, 4 and 6.
    Ours: the seconds of steps 2, 4 and 6 (step 6 also holds the minimum
    with T and a component labelling, so it is an upper bound)."""
    f = dbsplan.vtkDBSSkullStrip()
    h = case["image"].GetSpacing()[0]
    radius = lambda size: max(1, int(np.floor(size / 2.0 / h + 1e-9)))
    r2, r4 = radius(f.GetBridgeErosionSize()), radius(f.GetConnectionErosionSize())
    r6 = r2 + r4 + max(1, int(np.floor(f.GetReconstructionMargin() / h + 1e-9)))
    step1 = strip(case["image"], keep_steps=True).steps[1]
    library = []
    for _ in range(3):
        started = time.perf_counter()
        for r, kind in ((r2, vtkImageContinuousErode3D), (r4, vtkImageContinuousErode3D),
                        (r6, vtkImageContinuousDilate3D)):
            current = step1
            for kernel in ((2 * r + 1, 1, 1), (1, 2 * r + 1, 1), (1, 1, 2 * r + 1)):
                op = kind()
                op.SetInputData(current)
                op.SetKernelSize(*kernel)
                op.Update()
                current = op.GetOutput()
        library.append(time.perf_counter() - started)
    ours = []
    for _ in range(3):
        seconds = strip(case["image"]).step_seconds
        ours.append(seconds["bridge erosion"] + seconds["connection erosion"]
                    + seconds["conditional dilation"])
    return statistics.median(library), statistics.median(ours), (r2, r4, r6)


def step_figure(case):
    """Documentation/SkullStripSteps.png: input, steps 1-7, masked brain."""
    result = strip(case["image"], keep_steps=True)
    t1 = imageio.scalars(case["image"]).astype(float)
    spacing = case["image"].GetSpacing()
    panels_per_row = []
    # Crop to the head (with a margin), the same box for every panel.
    rows_any = np.nonzero((t1 > 10).any(axis=(0, 2)))[0]
    cols_any = np.nonzero((t1 > 10).any(axis=(0, 1)))[0]
    box = (slice(max(rows_any[0] - 3, 0), rows_any[-1] + 4), slice(max(cols_any[0] - 3, 0), cols_any[-1] + 4))
    t1 = t1[:, box[0], box[1]]
    crop = lambda volume: volume[:, box[0], box[1]]
    for k in (20, 34):
        base = grey(t1[k], 200.0)
        row = [base]
        for s in range(1, 8):
            step = crop(imageio.scalars(result.steps[s]))[k]
            row.append(outline(tint(base, step, (255, 60, 40)), step, (255, 60, 40)))
        brain = np.where(crop(imageio.scalars(result.mask))[k] > 0, t1[k], 0)
        row.append(grey(brain, 200.0))
        panels_per_row.append([to_mm(p, spacing[1], spacing[0], 2) for p in row])
    gap = 6
    rows = []
    for row in panels_per_row:
        h = row[0].shape[0]
        spaced = []
        for p in row:
            spaced += [p, np.full((h, gap, 3), 255.0)]
        rows.append(np.concatenate(spaced[:-1], 1))
    width = rows[0].shape[1]
    figure = np.concatenate([rows[0], np.full((gap, width, 3), 255.0), rows[1]], 0)
    save_png(figure, DOCS / "SkullStripSteps.png")


def overlay_figure(cases):
    """Documentation/Benchmarks/skullstrip.png: reference (green), ours (red),
    brainextractor (cyan) on a real slice and a phantom slice."""
    panels = []
    for case, k in ((cases[0], 30), (cases[1], 100)):
        t1 = imageio.scalars(case["image"]).astype(float)
        spacing = case["image"].GetSpacing()
        high = np.percentile(t1, 99.5)
        rgb = grey(t1[k], high)
        rgb = outline(rgb, case["truth"][k], (40, 220, 40))
        rgb = outline(rgb, case["bet"][k], (40, 220, 255))
        rgb = outline(rgb, case["ours"][k], (255, 40, 40))
        panels.append(to_mm(rgb, spacing[1] * 2, spacing[0] * 2))
    h = max(p.shape[0] for p in panels)
    panels = [np.pad(p, ((0, h - p.shape[0]), (0, 8), (0, 0)), constant_values=255) for p in panels]
    (DOCS / "Benchmarks").mkdir(parents=True, exist_ok=True)
    save_png(np.concatenate(panels, 1), DOCS / "Benchmarks" / "skullstrip.png")


def write_table(cases, library, threads):
    lines = [
        "# Skull stripping: vtkDBSSkullStrip vs brainextractor (FSL BET in Python)",
        "",
        "Written by `./dbsplan bench skullstrip` (`Testing/Benchmarks/bench_skullstrip.py`);"
        " do not edit by hand.",
        "",
        f"Machine: {os.cpu_count()} cores, load average {LOAD[0]:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end (other work shares the cores: seconds vary with "
        f"it, the ratios less); vtkSMPTools backend `{vtkSMPTools.GetBackend()}` "
        f"with {threads} threads. Seconds are medians of {OURS_REPEATS} runs (ours) and "
        f"{BET_REPEATS} runs (brainextractor 0.3.0, default parameters, 1000 iterations; "
        "its numba compilation is done in a warm-up run first and not counted). Both read "
        "the same NIfTI file; ours is timed from the image in memory to the mask.",
        "",
        "| input | tool | Dice | Jaccard | HD95 (mm) | seconds | speed-up |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        speedup = c["bet_seconds"] / c["ours_seconds"]
        for tool in ("ours", "bet"):
            m = c[f"{tool}_metrics"]
            name = "vtkDBSSkullStrip" if tool == "ours" else "brainextractor"
            lines.append(f"| {c['name']} | {name} | {m['dice']:.3f} | {m['jaccard']:.3f} | "
                         f"{m['hd95']:.1f} | {c[f'{tool}_seconds']:.2f} | "
                         f"{f'{speedup:.0f}x' if tool == 'ours' else ''} |")
    lines += [
        "",
        "References: the real T1's reference is the non-zero voxels (labels 4, 5, 6) of "
        "`KmeansTest_T1RawSkullStrip.nii.gz`; the phantom's is labels 4-8 (grey and white "
        "matter, ventricles, STN). See `Documentation/SkullStrip.md`.",
        "",
        "![overlay](skullstrip.png)",
        "",
        "Left: real T1, slice k = 30; right: 1 mm phantom, slice k = 100. Green: reference, "
        "red: vtkDBSSkullStrip, cyan: brainextractor.",
        "",
        "## Library morphology vs the hand-written one",
        "",
        f"Steps 2, 4 and 6 on the 1 mm phantom (cube radii {library[2][0]}, {library[2][1]} and "
        f"{library[2][2]} voxels): vtkImageContinuousErode3D/Dilate3D as three 1-D passes each "
        f"{library[0]:.3f} s; the separable sliding-count morphology of `dbsBinaryMorphology` "
        f"{library[1]:.3f} s for the same three steps including step 6's minimum with T and "
        f"its component labelling ({library[0] / max(library[1], 1e-9):.1f}x).",
        "",
        "Per-step seconds of vtkDBSSkullStrip on the 1 mm phantom (one run):",
        "",
        "| " + " | ".join(cases[1]["ours_result"].step_seconds) + " |",
        "|" + "---|" * len(cases[1]["ours_result"].step_seconds),
        "| " + " | ".join(f"{v:.3f}" for v in cases[1]["ours_result"].step_seconds.values()) + " |",
        "",
    ]
    path = DOCS / "Benchmarks" / "skullstrip.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    files.write_text("\n".join(lines), path)
    print("\n".join(lines))


def main():
    threads = vtkSMPTools.GetEstimatedNumberOfThreads()
    cases = make_inputs()
    for case in cases:
        run_ours(case)
    run_bet(cases)
    for case in cases:
        case["ours_metrics"] = metrics(case["ours"], case["truth"], case["image"])
        case["bet_metrics"] = metrics(case["bet"], case["truth"], case["image"])
    library = library_morphology_seconds(cases[1])
    step_figure(cases[0])
    overlay_figure(cases)
    write_table(cases, library, threads)
    real, phantoms = cases[0], cases[1:]
    print(f"bench skullstrip dice_real {real['ours_metrics']['dice']:.4f}")
    print(f"bench skullstrip dice_phantom {min(c['ours_metrics']['dice'] for c in phantoms):.4f}")
    print(f"bench skullstrip speedup_vs_bet {cases[1]['bet_seconds'] / cases[1]['ours_seconds']:.1f}")


if __name__ == "__main__":
    main()
