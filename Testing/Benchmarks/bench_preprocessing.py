"""Benchmark: preprocessing filters against their peers, same input, same run.

  1. Anisotropic diffusion, 256^3 float, 6 neighbours, same iterations, time
     step and K: ours (explicit) vs SimpleITK GradientAnisotropicDiffusion;
     and ours vs a plain copy of the same bytes (the memory-bandwidth bound).
  2. Diffusion error against run time for a fixed diffusion time: explicit
     vs AOS at several steps, against a converged explicit reference.
  3. Equalization, 256 slices of 256^2 uint8: ours (per slice) vs OpenCV
     equalizeHist; 16-bit CT: ours vs scikit-image equalize_hist.

Peers live in a venv that this script makes (build/bench-venv, from
/usr/bin/python3 -m venv --system-site-packages) and re-executes itself in.
Writes Documentation/Benchmarks/preprocessing.md and preprocessing.png and
ends with the headline lines `bench preprocessing <metric> <value>`.
"""
import functools
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv"
PEERS = ["numpy==1.24.2", "SimpleITK", "opencv-python-headless<4.11", "scikit-image", "matplotlib"]
OUT = ROOT / "Documentation" / "Benchmarks"


def ensure_venv():
    """Re-runs this script inside the benchmark venv, creating it if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        print(f"bench: creating {VENV} for the peers ({', '.join(PEERS)})", flush=True)
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)], check=True)
    check = subprocess.run([str(python), "-c", "import SimpleITK, cv2, skimage, matplotlib"],
                           capture_output=True)
    if check.returncode != 0:
        subprocess.run([str(python), "-m", "pip", "install", "-q", *PEERS], check=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import cv2  # noqa: E402
import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import SimpleITK as sitk  # noqa: E402
from skimage import exposure  # noqa: E402
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402

import dbsplan  # noqa: E402
from dbsplan import files  # noqa: E402

THREADS = os.cpu_count()


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), times


def to_vtk(array: np.ndarray, spacing=(1.0, 1.0, 1.0)) -> vtkImageData:
    image = vtkImageData()
    image.SetDimensions(array.shape[2], array.shape[1], array.shape[0])
    image.SetSpacing(*spacing)
    image.GetPointData().SetScalars(numpy_to_vtk(np.ascontiguousarray(array).ravel(), deep=True))
    return image


def from_vtk(image: vtkImageData) -> np.ndarray:
    d = image.GetDimensions()
    return vtk_to_numpy(image.GetPointData().GetScalars()).reshape(d[2], d[1], d[0]).copy()


@functools.lru_cache(maxsize=None)
def phantom(n, spacing, port=0):
    """A phantom output as a read-only array (cached: generating 256^3 takes seconds)."""
    source = dbsplan.vtkDBSHeadPhantomSource()
    source.SetDimensions(n, n, n)
    source.SetSpacing(spacing, spacing, spacing)
    source.Update(port)
    array = from_vtk(source.GetOutput(port))
    array.flags.writeable = False
    return array


def diffusion(image, scheme, tau, iterations, k, neighbourhood=6):
    f = dbsplan.vtkDBSAnisotropicDiffusion()
    f.SetInputData(image)
    f.SetScheme(scheme)
    f.SetTimeStep(tau)
    f.SetNumberOfIterations(iterations)
    f.SetConductance(k)
    f.SetNeighbourhood(neighbourhood)
    f.Update()
    return f


def bench_diffusion_speed(rows):
    n, iterations, tau, k = 256, 5, 0.0625, 20.0
    volume = phantom(n, 220.0 / n).astype(np.float32)  # 256^3 head, spacing set to 1 below
    image = to_vtk(volume)
    ours, ours_all = median_time(lambda: diffusion(image, 0, tau, iterations, k), 5)
    itk_image = sitk.GetImageFromArray(volume)
    peer = sitk.GradientAnisotropicDiffusionImageFilter()
    peer.SetNumberOfIterations(iterations)
    peer.SetTimeStep(tau)
    peer.SetConductanceParameter(k)
    theirs, theirs_all = median_time(lambda: peer.Execute(itk_image), 3)
    copy_target = np.empty_like(volume)
    copy, _ = median_time(lambda: np.copyto(copy_target, volume), 15)
    per_ours, per_theirs = ours / iterations, theirs / iterations
    rows.append(("diffusion 256^3 float, 6 neighbours, 5 iterations, tau 0.0625, K 20",
                 f"{per_ours * 1000:.1f} ms/iteration", f"SimpleITK {per_theirs * 1000:.0f} ms/iteration",
                 f"{per_theirs / per_ours:.1f}x faster"))
    rows.append(("same, against a plain copy of the same 64 MiB", f"{per_ours * 1000:.1f} ms/iteration",
                 f"numpy copy {copy * 1000:.1f} ms", f"{per_ours / copy:.1f}x the copy"))
    return per_theirs / per_ours, per_ours / copy, dict(ours=ours_all, theirs=theirs_all)


def bench_diffusion_error(table, t_final, reference_fraction):
    """Error of explicit and AOS against a converged reference for a fixed time."""
    n, spacing, k = 96, 2.25, 20.0
    image = to_vtk(phantom(n, spacing).astype(np.float32), (spacing,) * 3)
    tau_max = dbsplan.vtkDBSAnisotropicDiffusion.ComputeMaximumStableTimeStep(6, (spacing,) * 3)
    steps_ref = int(np.ceil(t_final / (tau_max * reference_fraction)))
    reference = from_vtk(diffusion(image, 0, t_final / steps_ref, steps_ref, k).GetOutput()).astype(np.float64)
    scale = np.sqrt(np.mean(reference ** 2))
    curves = {"explicit": [], "AOS": []}
    explicit_taus = [tau_max, tau_max / 2, tau_max / 4] + ([tau_max / 8] if t_final < 20 else [])
    aos_taus = [t_final / 2 ** e for e in range(6)] if t_final < 20 else [t_final / 2 ** e for e in range(1, 7)]
    for scheme, name, taus in ((0, "explicit", explicit_taus), (1, "AOS", aos_taus)):
        for largest in taus:
            # Equal steps no larger than `largest` that add up to t exactly.
            steps = int(np.ceil(t_final / largest - 1e-9))
            tau = t_final / steps
            seconds, _ = median_time(lambda: diffusion(image, scheme, tau, steps, k), 3)
            result = from_vtk(diffusion(image, scheme, tau, steps, k).GetOutput()).astype(np.float64)
            error = np.sqrt(np.mean((result - reference) ** 2)) / scale
            curves[name].append((seconds, error, tau, steps))
            table.append((f"{t_final:g}", name, f"{tau:.4g}", steps, f"{seconds * 1000:.1f}", f"{error:.2e}"))
    return curves, tau_max, steps_ref


def bench_equalization(rows):
    mri = phantom(256, 220.0 / 256)
    volume8 = np.clip(mri / mri.max() * 255.0, 0, 255).astype(np.uint8)
    image8 = to_vtk(volume8)
    ours_filter = dbsplan.vtkDBSHistogramEqualization()
    ours_filter.SetInputData(image8)

    def ours():
        ours_filter.Modified()
        ours_filter.Update()

    def opencv():
        out = np.empty_like(volume8)
        for z in range(volume8.shape[0]):
            cv2.equalizeHist(volume8[z], out[z])
        return out

    ours_s, _ = median_time(ours, 7)
    cv_s, _ = median_time(opencv, 7)
    agreement = np.abs(from_vtk(ours_filter.GetOutput()).astype(int) - opencv().astype(int))
    rows.append(("equalize 256 slices of 256^2 uint8, per slice", f"{ours_s * 1000:.1f} ms",
                 f"OpenCV equalizeHist {cv_s * 1000:.1f} ms (cv threads {cv2.getNumThreads()})",
                 f"{ours_s / cv_s:.2f}x OpenCV's time; outputs differ by {agreement.mean():.2f} "
                 f"levels on average (OpenCV drops the lowest bin)"))

    ct = phantom(256, 220.0 / 256, port=1)
    ct_image = to_vtk(ct)
    ct_filter = dbsplan.vtkDBSHistogramEqualization()
    ct_filter.SetInputData(ct_image)
    ct_filter.SetNumberOfLevels(4096)

    def ours_ct():
        ct_filter.Modified()
        ct_filter.Update()

    def skimage_ct():
        return np.stack([exposure.equalize_hist(ct[z], nbins=4096) for z in range(ct.shape[0])])

    ours_ct_s, _ = median_time(ours_ct, 5)
    sk_s, _ = median_time(skimage_ct, 3)
    rows.append(("equalize 16-bit CT (HU) 256^3, per slice, 4096 levels", f"{ours_ct_s * 1000:.1f} ms",
                 f"scikit-image equalize_hist {sk_s * 1000:.0f} ms", f"{sk_s / ours_ct_s:.1f}x faster"))
    return ours_s / cv_s


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    print(f"bench: {THREADS} cores, SimpleITK {sitk.Version.VersionString()}, OpenCV {cv2.__version__}",
          flush=True)
    rows = []
    speedup, versus_copy, raw = bench_diffusion_speed(rows)
    print(f"bench: diffusion done ({speedup:.1f}x SimpleITK)", flush=True)
    error_rows = []
    studies = [(8.0, 1 / 20), (64.0, 1 / 8)]
    results = [bench_diffusion_error(error_rows, t, fraction) for t, fraction in studies]
    tau_max = results[0][1]
    print("bench: error against run time done", flush=True)
    equalize_ratio = bench_equalization(rows)

    figure, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    for axis, (t_final, _), (curves, _, _) in zip(axes, studies, results):
        for name, marker in (("explicit", "o-"), ("AOS", "s-")):
            points = sorted(curves[name])
            axis.loglog([p[0] for p in points], [p[1] for p in points], marker, label=name)
            for seconds, error, tau, _ in points:
                axis.annotate(f"τ={tau:.3g}", (seconds, error), fontsize=7, xytext=(3, 3),
                              textcoords="offset points")
        axis.set_xlabel("run time (s, median of 3)")
        axis.set_ylabel("relative RMS error vs converged reference")
        axis.set_title(f"96³ phantom, t = {t_final:g} mm², K = 20, 6 neighbours")
        axis.grid(True, which="both", alpha=0.3)
        axis.legend()
    figure.tight_layout()
    with files.atomic(OUT / "preprocessing.png") as temporary:
        figure.savefig(temporary, dpi=110)

    lines = ["# Preprocessing benchmark", "",
             f"Machine: {THREADS} cores; SimpleITK {sitk.Version.VersionString()}, OpenCV {cv2.__version__}, "
             f"scikit-image {__import__('skimage').__version__}. Times are medians of repeated runs "
             "in the same process; `./dbsplan bench preprocessing` regenerates this page.", "",
             "## Speed", "", "| case | ours | peer | ratio |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += ["", "Notes:",
              "- SimpleITK scales its conductance parameter by the image's mean gradient, so equal K "
              "does not mean equal smoothing; the comparison is of cost per iteration for the same "
              "grid, stencil and iteration count.",
              "- The copy is numpy's `copyto` of the same 256³ float32 array (64 MiB read, 64 MiB "
              "written): one diffusion iteration reads and writes the volume once, so this is its "
              "memory-bandwidth floor.",
              "- Individual diffusion runs (s, 5 iterations): ours "
              + ", ".join(f"{t:.3f}" for t in raw["ours"]) + "; SimpleITK "
              + ", ".join(f"{t:.2f}" for t in raw["theirs"]) + ".",
              "", "## Error against run time", "",
              f"96³ phantom MRI (2.25 mm), K = 20, 6 neighbours, for a short (t = 8 mm²) and a long "
              f"(t = 64 mm²) diffusion time. Reference: the explicit scheme with τ = τ_max/20 "
              f"({results[0][2]} steps) and τ_max/8 ({results[1][2]} steps); τ_max = {tau_max:.4f} mm². "
              "Error: RMS difference over RMS of the reference.", "",
              "| t (mm²) | scheme | τ | steps | ms (median) | relative RMS error |",
              "|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in error_rows]
    lines += ["", "![error against run time](preprocessing.png)", ""]
    files.write_text("\n".join(lines), OUT / "preprocessing.md")

    print(f"bench preprocessing diffusion_speedup_vs_sitk {speedup:.2f}")
    print(f"bench preprocessing diffusion_time_vs_copy {versus_copy:.2f}")
    print(f"bench preprocessing equalize_time_ratio_vs_opencv {equalize_ratio:.2f}")


if __name__ == "__main__":
    main()
