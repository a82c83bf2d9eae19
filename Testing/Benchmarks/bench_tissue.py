# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: vtkDBSTissueClassifier (CSF / grey / white matter) on the head
phantom against its ground truth, and on the real T1 of Debian's
insighttoolkit5-examples against ITK's k-means segmentation of the same file
(KmeansTest_T1RawSkullStrip.nii.gz: classes 4 / 5 / 6 inside the brain), in
the same run; the mixture without the Potts prior (Beta 0) as the ablation.

The phantom cases run as a case does: vtkDBSSkullStrip's mask, then the
classifier; Dice per class inside that mask against the phantom's truth
(labels 3 and 6 CSF; 4, 7, 8 grey; 5 white; skull or eye voxels that the
mask takes in count as wrong in whatever class they get); the mask's cover
of the truth brain (labels 4-8) is listed beside. The same with the truth
intracranial mask (labels 3-8) measures the classifier alone. Writes Documentation/Benchmarks/tissue.md and
tissue.png (the real T1, its classes and ITK's), and ends with the headline
lines `bench tissue dice_phantom` and `bench field tissue_dice_phantom` (the
same value: the mean Dice of the three classes on the default phantom).

`measure()` returns the rows and the headline so that bench_field.py can
call it."""
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from dbsplan import files, imageio, tissuemap
from dbsplan.errors import FieldError
from dbsplan.skullstrip import strip
from dbsplan.views.offscreen import rgb_image, write_png
from dbsplan.views.tissuepicture import tissue_pixels
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource

ROOT = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DOCS = ROOT / "Documentation" / "Benchmarks"
DATA = Path("/usr/share/doc/insighttoolkit5-examples/examples/Data")
TRUTH = {3: 1, 6: 1, 4: 2, 7: 2, 8: 2, 5: 3}  # phantom label -> class (others: none)
REPEATS = 3
PHANTOMS = [  # (name, dimensions, spacing mm, noise)
    ("phantom 96³ 2.25 mm, noise 3 % (default)", 96, 2.25, 0.03),
    ("phantom 128³ 1.6 mm, noise 6 %", 128, 1.6, 0.06),
]


def say(text):
    print(f"bench tissue: {text}", file=sys.stderr, flush=True)


def phantom(n, spacing, noise):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(n, n, n)
    p.SetSpacing(spacing, spacing, spacing)
    p.SetNoiseLevel(noise)
    out = []
    for port in (0, 2):
        p.Update(port)
        image = vtkImageData()
        image.DeepCopy(p.GetOutput(port))
        out.append(image)
    return out


def mask_image(like, values):
    image = vtkImageData()
    image.CopyStructure(like)
    image.GetPointData().SetScalars(numpy_to_vtk(values.astype(np.uint8), deep=True))
    return image


def timed_classify(mri, mask, beta):
    """(result, median seconds), or (the error's text, None) when the classifier refuses."""
    seconds, result = [], None
    for _ in range(REPEATS):
        start = time.perf_counter()
        try:
            result = tissuemap.classify(mri, mask, beta=beta)
        except FieldError as error:
            return str(error), None
        seconds.append(time.perf_counter() - start)
    return result, statistics.median(seconds)


def failed_row(case, mask, beta, cover, message):
    return {"case": case, "mask": mask, "beta": beta, "cover": cover, "error": message}


def class_dice(result, truth, inside):
    got = vtk_to_numpy(result.labels.GetPointData().GetScalars())
    return [tissuemap.dice((got == c) & inside, (truth == c) & inside) for c in (1, 2, 3)]


def phantom_rows():
    rows = []
    for name, n, spacing, noise in PHANTOMS:
        say(name)
        mri, labels = phantom(n, spacing, noise)
        values = vtk_to_numpy(labels.GetPointData().GetScalars())
        truth = np.zeros_like(values)
        for label, cls in TRUTH.items():
            truth[values == label] = cls
        stripped = strip(mri).mask
        truth_mask = mask_image(labels, (values >= 3) & (values <= 8))
        brain = (values >= 4) & (values <= 8)
        for mask_name, mask in (("skull strip", stripped), ("truth intracranial", truth_mask)):
            inside = vtk_to_numpy(mask.GetPointData().GetScalars()) > 0
            cover = f"{100 * np.logical_and(inside, brain).sum() / brain.sum():.1f} %"
            for beta in (0.3, 0.0):
                result, seconds = timed_classify(mri, mask, beta)
                if seconds is None:
                    rows.append(failed_row(name, mask_name, beta, cover, result))
                    continue
                rows.append({"case": name, "mask": mask_name, "beta": beta, "cover": cover,
                             "dice": class_dice(result, truth, inside), "seconds": seconds,
                             "iterations": result.iterations, "stats": result.statistics})
    return rows


def real_rows():
    """The real T1: our classes against ITK's k-means (KmeansPrelimSegmentation,
    classes 4 / 5 / 6 = CSF / grey / white by their mean T1) inside ITK's brain
    (the non-zero voxels of KmeansTest_T1RawSkullStrip)."""
    mri = imageio.read_image(DATA / "KmeansTest_T1UCharRaw.nii.gz")
    itk = imageio.read_image(DATA / "KmeansTest_T1KmeansPrelimSegmentation.nii.gz")
    brain = vtk_to_numpy(imageio.read_image(DATA / "KmeansTest_T1RawSkullStrip.nii.gz")
                         .GetPointData().GetScalars()) > 0
    ref = vtk_to_numpy(itk.GetPointData().GetScalars()).astype(int)
    ref = np.where(brain, ref, 0)
    vtk_to_numpy(itk.GetPointData().GetScalars())[:] = ref
    ref_classes = np.select([ref == 4, ref == 5, ref == 6], [1, 2, 3], 0)
    rows, results = [], {}
    stripped = strip(mri).mask
    for mask_name, mask in (("skull strip", stripped), ("ITK brain", mask_image(itk, ref > 0))):
        for beta in (0.3, 0.0):
            result, seconds = timed_classify(mri, mask, beta)
            if seconds is None:
                rows.append(failed_row("real T1", mask_name, beta, "", result))
                continue
            got = vtk_to_numpy(result.labels.GetPointData().GetScalars())
            inside = ref > 0
            dice = [tissuemap.dice((got == c) & inside, ref_classes == c) for c in (1, 2, 3)]
            cover = f"{100 * np.logical_and(got > 0, inside).sum() / inside.sum():.1f} %"
            rows.append({"case": "real T1 128×128×62 (ITK examples)", "mask": mask_name,
                         "beta": beta, "cover": cover, "dice": dice, "seconds": seconds,
                         "iterations": result.iterations, "stats": result.statistics})
            results[(mask_name, beta)] = result
    return rows, mri, itk, results[("skull strip", 0.3)]


def figure(mri, itk, ours, path):
    """Top: the real T1; middle: our classes; bottom: ITK's k-means."""
    itk_map = tissuemap.from_label_map(itk, {4: "csf", 5: "grey_matter", 6: "white_matter"})
    dims = np.array(mri.GetDimensions())
    centre = (imageio.voxel_to_world(mri) @ np.append((dims - 1) / 2.0, 1.0))[:3]
    pa = tissue_pixels(mri, ours, centre, (1200, 800))
    pb = tissue_pixels(mri, itk_map, centre, (1200, 800))
    write_png(rgb_image(np.ascontiguousarray(np.vstack([pa, pb[pb.shape[0] // 2:]]))), path)


def measure():
    """All rows and the headline (mean Dice of the default phantom, skull strip, Beta 0.6)."""
    load = os.getloadavg()
    rows = phantom_rows()
    real, mri, itk, ours = real_rows()
    headline = float(np.mean(rows[0]["dice"]))
    return {"rows": rows + real, "headline": headline, "load": load,
            "real": (mri, itk, ours)}


def table(result):
    lines = ["# Tissue classification benchmark", "",
             "Written by `./dbsplan bench tissue` (`Testing/Benchmarks/bench_tissue.py`). "
             "vtkDBSTissueClassifier (3-class Gaussian mixture, mean-field Potts prior Beta, "
             "partial volume; Documentation/Tissues.md). Phantom: Dice per class inside the "
             "classification mask against the phantom's truth (labels 3, 6 CSF; 4, 7, 8 grey; 5 "
             "white; skull or eye voxels in the mask count as wrong); 'brain covered' is the part "
             "of the truth brain (labels 4–8; real T1: ITK's brain) inside the mask. Real T1: Dice against ITK's k-means "
             "segmentation of the same file (classes 4/5/6 of KmeansTest_T1KmeansPrelimSegmentation "
             "inside the non-zero voxels of KmeansTest_T1RawSkullStrip.nii.gz, "
             "a reference without spatial prior or partial volume, not a ground truth), inside "
             "ITK's brain. Beta 0 is the mixture without the prior. Seconds: median of "
             f"{REPEATS} runs of the classifier alone. Machine load (1, 5, 15 min) at the start: "
             + ", ".join(f"{v:.1f}" for v in result["load"]) + " on 2 cores shared with other "
             "builds (timings are high and noisy).", "",
             "| case | mask | brain covered | Beta | Dice CSF | Dice grey | Dice white | mean | "
             "iterations | means CSF / grey / white | s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        if "error" in r:
            lines.append(f"| {r['case']} | {r['mask']} | {r['cover']} | {r['beta']} | "
                         f"refused: {r['error']} | | | | | | |")
            continue
        st = r["stats"]
        means = " / ".join(f"{st[n + '_mean']:.0f}" for n in tissuemap.CLASSES)
        d = r["dice"]
        lines.append(f"| {r['case']} | {r['mask']} | {r['cover']} | {r['beta']} | {d[0]:.3f} | "
                     f"{d[1]:.3f} | "
                     f"{d[2]:.3f} | {np.mean(d):.3f} | {r['iterations']} | {means} | "
                     f"{r['seconds']:.2f} |")
    lines += ["", "![real T1: MRI, our classes, ITK k-means](tissue.png)", "",
              "tissue.png: the real T1 in three planes (top), our classes over it (middle; CSF "
              "blue, grey orange, white pale yellow, partial volume blended) and ITK's k-means "
              "classes (bottom).", "",
              f"Headline: `bench field tissue_dice_phantom {result['headline']:.4f}` (mean "
              "Dice of the three classes, default phantom, skull-strip mask, Beta 0.3).", ""]
    return "\n".join(lines)


def main():
    result = measure()
    DOCS.mkdir(parents=True, exist_ok=True)
    mri, itk, ours = result["real"]
    figure(mri, itk, ours, DOCS / "tissue.png")
    files.write_text(table(result), DOCS / "tissue.md")
    print(table(result))
    print(f"bench tissue dice_phantom {result['headline']:.4f}")
    print(f"bench field tissue_dice_phantom {result['headline']:.4f}")


if __name__ == "__main__":
    main()
