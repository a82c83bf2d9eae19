# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: DICOM series read by vtkDBSDICOMSeriesReader against dcm2niix
(Debian package, the field's reference converter), in the same run.

Inputs, written here with pydicom (Testing/Python/dicom_series.py): an oblique
MR-like series (256 x 256 x 120, shuffled file names) and a CT series
(512 x 512 x 80, rescale intercept -1024, slight in-plane rotation); and the
real series Debian's python3-pydicom ships (dicomdirtests CT5N). For each:
seconds to convert to an uncompressed .nii (ours: read + atomic write through
vtkDBSImageWriter; dcm2niix -z n), median of repeats, and agreement with
dcm2niix voxel by voxel in world coordinates: the largest distance between a
voxel centre of ours and the matching one of dcm2niix (mm) and the largest
value difference. Writes Documentation/Benchmarks/dicom.md and ends with the
headline lines `bench dicom ...`.
"""
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "Testing" / "Python"))

from dicom_series import Series, rotation  # noqa: E402
from dbsplan import files, imageio  # noqa: E402

WORK = ROOT / "build" / "bench_dicom"
DOCS = ROOT / "Documentation" / "Benchmarks"
PYDICOM = Path("/usr/lib/python3/dist-packages/pydicom/data/test_files")
REPEATS = 3
LOAD = os.getloadavg()


def say(text):
    print(f"bench dicom: {text}", file=sys.stderr, flush=True)


def make_inputs():
    rng = np.random.default_rng(16)
    shutil.rmtree(WORK, ignore_errors=True)
    WORK.mkdir(parents=True)
    # Smooth structure plus noise, so that values vary like an image.
    k, j, i = np.meshgrid(np.arange(120), np.arange(256), np.arange(256), indexing="ij")
    mr = (800 + 600 * np.sin(i / 17.0) * np.cos(j / 23.0) + 5 * k
          + rng.normal(0, 30, i.shape)).clip(0, 4095).astype(np.int16)
    s_mr = Series(mr, spacing=(0.94, 0.94, 1.2), origin=(-120.0, -110.0, -60.0),
                  axes=rotation(14.0, -6.0, 9.0), modality="MR", description="T1 oblique")
    k, j, i = np.meshgrid(np.arange(80), np.arange(512), np.arange(512), indexing="ij")
    ct = (1024 + 1000 * ((i - 256) ** 2 + (j - 256) ** 2 < 200 ** 2)
          + rng.normal(0, 10, i.shape)).clip(0, 4095).astype(np.uint16)
    s_ct = Series(ct, spacing=(0.49, 0.49, 1.0), origin=(-125.0, -125.0, -40.0),
                  axes=rotation(0.0, 0.0, 2.0), modality="CT", intercept=-1024.0,
                  description="CT head")
    say("writing the series (pydicom)")
    s_mr.write(WORK / "mr", shuffle=True)
    s_ct.write(WORK / "ct", shuffle=True)
    return [("MR 256x256x120 oblique", WORK / "mr"), ("CT 512x512x80 HU", WORK / "ct"),
            ("real CT5N 16x16x5 (pydicom)", PYDICOM / "dicomdirtests/98892001/CT5N")]


def time_ours(folder, out):
    seconds = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        image = imageio.read_image(folder)
        imageio.write_image(image, out)
        seconds.append(time.perf_counter() - started)
    return statistics.median(seconds), image


def time_dcm2niix(folder, out):
    seconds = []
    for _ in range(REPEATS):
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir(parents=True)
        started = time.perf_counter()
        subprocess.run(["dcm2niix", "-z", "n", "-b", "n", "-f", "ref", "-o", str(out), str(folder)],
                       check=True, capture_output=True)
        seconds.append(time.perf_counter() - started)
    (result,) = sorted(out.glob("ref*.nii"))
    return statistics.median(seconds), imageio.read_image(result)


def agreement(ours, reference):
    """Largest voxel-centre distance (mm) and value difference over all voxels."""
    a, b = imageio.voxel_to_world(ours), imageio.voxel_to_world(reference)
    ni, nj, nk = ours.GetDimensions()
    k, j, i = np.meshgrid(np.arange(nk), np.arange(nj), np.arange(ni), indexing="ij")
    ijk = np.stack([i.ravel(), j.ravel(), k.ravel(), np.ones(i.size)])
    world = a @ ijk
    theirs = np.linalg.solve(b, world)
    index = np.rint(theirs[:3]).astype(int)
    dims = np.array(reference.GetDimensions())[:, None]
    if (index < 0).any() or (index >= dims).any():
        return float("inf"), float("inf")
    matched = b @ np.vstack([index, np.ones(index.shape[1])])
    distance = np.linalg.norm((matched - world)[:3], axis=0).max()
    mine = imageio.scalars(ours).astype(float).ravel()
    ref = imageio.scalars(reference).astype(float)[index[2], index[1], index[0]]
    return float(distance), float(np.abs(mine - ref).max())


def main():
    inputs = make_inputs()
    rows, ratios, distances, values = [], [], [], []
    for name, folder in inputs:
        ours_s, ours = time_ours(folder, WORK / f"{folder.name}.nii")
        ref_s, ref = time_dcm2niix(folder, WORK / f"{folder.name}_dcm2niix")
        distance, value = agreement(ours, ref)
        say(f"{name}: ours {ours_s:.3f} s, dcm2niix {ref_s:.3f} s, max distance {distance:.2e} mm, "
            f"max value difference {value:g}")
        rows.append(f"| {name} | {ours_s:.3f} | {ref_s:.3f} | {ours_s / ref_s:.2f} | "
                    f"{distance:.2e} | {value:g} |")
        ratios.append(ours_s / ref_s)
        distances.append(distance)
        values.append(value)
    text = "\n".join([
        "# DICOM series: vtkDBSDICOMSeriesReader against dcm2niix",
        "",
        "Written by `./dbsplan bench dicom` (Testing/Benchmarks/bench_dicom.py). Seconds to turn",
        "a DICOM folder into an uncompressed `.nii` (ours: read and atomic write; dcm2niix",
        "`-z n -b n`), median of " + str(REPEATS) + " runs each, in the same run; agreement",
        "over every voxel in world coordinates (ours mapped into dcm2niix's grid).",
        "",
        "| series | ours (s) | dcm2niix (s) | ratio | max voxel-centre distance (mm) | max value difference |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
        f"Machine load (1, 5, 15 min) at the start: {LOAD[0]:.1f}, {LOAD[1]:.1f}, {LOAD[2]:.1f} "
        f"on {os.cpu_count()} cores — shared with other builds, so the seconds are noisy; "
        "the agreement columns are not.",
        "",
    ])
    files.write_text(text, DOCS / "dicom.md")
    print(f"bench dicom time_ratio_vs_dcm2niix {statistics.median(ratios):.3f}")
    print(f"bench dicom max_world_error_mm {max(distances):.3g}")
    print(f"bench dicom max_value_difference {max(values):g}")


if __name__ == "__main__":
    main()
