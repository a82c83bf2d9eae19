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

Then the heterogeneous field against OSS-DBS v2 on the same label map: our
classes of the default phantom (CSF / grey / white, the `tissues` output)
written as OSS-DBS's MaterialDistribution NIfTI (its MRIMapping: 1 grey, 2
white, 3 CSF; outside the brain "Unknown"), a Medtronic 3389 whose contact 1
lies 2 mm beside a ventricle (CSF within 4 mm of its centre), contact 1 at
-1 V, the others insulating, ground on a 20 mm sphere around the contact,
the 130 Hz table (Resources/Conductivity/gabriel1996_130hz.json: grey
0.0915, white 0.059, CSF 2.0 S/m; outside the brain CSF), an encapsulation
layer of ENCAPSULATION mm at 0.05 S/m around the lead (ours: the thin-layer
rule per cell; OSS-DBS: its own meshed layer). Both at several refinement
levels (ours: every mesh size scaled together, ratio sqrt 2, P2; OSS-DBS:
the contact sizes halved from level to level at netgen's global maxh 1.5 mm,
where its far field is converged, P2, curved), each converged by
Richardson with the observed rate (dbsplan.field.richardson); impedance and
VTA (|E| >= 0.2 V/mm) side by side. OSS-DBS runs in the field benchmark's
venv (build/bench-venv-field, or $DBSPLAN_BENCH_VENV_FIELD; created with pip
when absent, as bench_field.py does), one process per level
(tissue_ossdbs_worker.py). Headline `bench field
heterogeneous_impedance_vs_peer`: our converged impedance over OSS-DBS's.
`--classes-only` skips the comparison.

`measure()` returns the rows and the headline so that bench_field.py can
call it."""
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from dbsplan import field, files, imageio, tissuemap
from dbsplan.case import FieldOptions
from dbsplan.resources import resource
from dbsplan.tissues import conductivities
from dbsplan.vtkDBSCore import vtkDBSLead
from dbsplan.errors import FieldError
from dbsplan.skullstrip import strip
from dbsplan.views.offscreen import rgb_image, write_png
from dbsplan.views.tissuepicture import tissue_pixels
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource

ROOT = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).resolve().parents[2]))
DOCS = ROOT / "Documentation" / "Benchmarks"
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
#: The field benchmark's venv with OSS-DBS (bench_field.py makes the same one).
VENV = Path(os.environ.get("DBSPLAN_BENCH_VENV_FIELD", BUILD / "bench-venv-field"))
WORKER = Path(__file__).resolve().parent / "tissue_ossdbs_worker.py"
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


# -- the heterogeneous field against OSS-DBS ------------------------------------

TABLE = "gabriel1996_130hz.json"
ENCAPSULATION = 0.2       # mm, at the table's encapsulation conductivity
GROUND_RADIUS = 20.0      # mm, the grounded sphere around contact 1
CONTACT_CENTRE = (-14.0, -3.5, 14.5)  # contact 1's centre: CSF 3.9 mm away on the default phantom
DIRECTION = (-23.0, 28.0, 66.0)       # towards the entry (the demo case's left lead)
#: Our levels: the scale of every mesh size (dbsplan.field.mesh_criteria), ratio sqrt 2.
OUR_SCALES = (2.0, 1.41, 1.0)
#: The size grading (mm per mm) of the converged family: the tissue cells grow
#: more slowly away from the lead than at the default 0.25, so that the far
#: voxels of the map (the ventricle's CSF a few mm off) are resolved.
FINE_GRADING = 0.1
#: OSS-DBS levels: (MaxMeshSize on the contacts, edges half of it; netgen's
#: global maxh), h halved from level to level (PEER_RATIO). Its impedance
#: converges slowly under contact refinement (the r^(1/2) singularity at the
#: contact edges on a quasi-uniform contact mesh; homogeneous study in
#: field.md: -1.9 / -1.0 / -0.4 % at h 0.5 / 0.25 / 0.125): levels down to
#: 0.25 (1580.3, 1588.9, 1590.6 ohm at h 0.5, 0.354, 0.25, 2026-12-15) looked
#: converged at 1592 ohm, but h 0.125 gives 1597.7 ohm (2026-12-25), so the
#: levels reach 0.125 and are a factor 2 apart, where non-nested meshes'
#: noise does not fake the rate as at sqrt 2. Its far field is converged at
#: maxh 1.5: a separate run at h 0.25, maxh 1.0 (213 039 DOF, 479 s at load
#: 11, 2026-12-15) gave 1589.3 ohm and 26.19 mm^3 against 1590.6 / 26.25 at maxh 1.5.
PEER_LEVELS = ((0.5, 1.5), (0.25, 1.5), (0.125, 1.5))
PEER_RATIO = 2.0
PEER_FAR_FIELD_NOTE = ("A separate OSS-DBS run at h 0.25 with maxh 1.0 (213 039 DOF, 479 s at "
                       "load 11, 2026-12-15) gave 1589.3 Ω and 26.19 mm³ against 1590.6 Ω and "
                       "26.25 mm³ at maxh 1.5 in an earlier run of this bench: OSS-DBS's far "
                       "field is converged at maxh 1.5 (−0.08 %), so its levels refine the "
                       "contacts (h halved: its impedance converges slowly there, about rate "
                       "0.5–0.7, as in the homogeneous study of field.md).")
#: What the gap between the two codes is made of: separate runs of the same
#: case and workers on 2026-12-25 (load 5-10 on 2 cores), each factor isolated.
FACTORS_NOTE = (
    "What the difference is made of (separate runs, 2026-12-25, load 5–10; same case, "
    "levels and workers, one factor changed at a time). (1) OSS-DBS's contact refinement: "
    "its impedance still rises at h 0.125 (1597.7 Ω with the layer, 1449.1 Ω without, "
    "+0.45 / +0.55 % over h 0.25), as in the homogeneous study (field.md); the earlier "
    "levels h 0.5 / 0.354 / 0.25 (1580.3, 1588.9, 1590.6 Ω) showed a rate of 4.66 from "
    "non-nested meshes' noise and a limit of 1592.3 Ω, 1.3 % below the one from h 0.5 / "
    "0.25 / 0.125. (2) The encapsulation model: all voxels grey matter, ours (series rule) "
    "1458.9 / 1468.5 / 1472.0 Ω at scale 2 / 1.41 / 1, the parallel mix instead (the "
    "other bound of a cell's layer share) 1438.8 / 1453.3 / 1461.1 Ω; OSS-DBS's meshed "
    "layer 1457.0 / 1460.8 Ω at h 0.25 / 0.125; without the layer ours 1199.8 / 1203.2 / "
    "1204.9 Ω, OSS-DBS 1196.5 / 1202.6 Ω. The layer adds 267 Ω in ours at scale 1 "
    "(256 Ω with the parallel mix) and 258 Ω in OSS-DBS: its meshed layer lies inside "
    "our bracket, whose width (first order: 20, 15, 11 Ω) is the series rule's remaining "
    "error, +0.3 % on Richardson's limit (1475.5 Ω against 1471 Ω fitted to both "
    "sequences together). On the heterogeneous map the layer adds 158 Ω in ours and 149 "
    "Ω in OSS-DBS (+0.6 %). (3) The tissue sampling: one σ per cell (the mean of its four "
    "samples) let a cell across a CSF border conduct like the arithmetic mean of its "
    "tissues; σ per quadrature point (now) gives 1454.3 / 1462.2 / 1466.9 Ω without the "
    "layer where one σ per cell gave 1439.9 / 1451.5 / 1459.3 Ω (32 samples per cell "
    "instead of 4 changed those by < 0.1 %): faster (rate 1.56 against 1.15), to the same "
    "limit (1473 against 1475 Ω). (4) OSS-DBS's tissue resolution: its levels refine "
    "only the contacts; a plane tissue border on voxel faces (white matter | CSF, 2.75 mm "
    "from the axis, ground sphere of 8 mm) gives OSS-DBS 1626.0 Ω at maxh 1.5 and "
    "1638.4 Ω at maxh 0.5 (h 0.25), +0.76 %, where all white matter moves by −0.03 % "
    "(1751.2 / 1750.7 Ω); ours 1654.9 / 1662.6 / 1667.0 Ω at scale 2 / 1.41 / 1. Relative "
    "to all white matter on the same meshes ours is 0.941 / 0.943 / 0.944, OSS-DBS 0.929 "
    "at maxh 1.5 and 0.936 at maxh 0.5: the gap halves (1.6 → 0.8 %) when OSS-DBS's "
    "cells at the border shrink. So OSS-DBS's value at maxh 1.5 is low where a tissue "
    "border lies near the lead; at maxh 1.0 (first note) the cells there hardly change. Its levels do not refine that part, so its limit here is a lower bound, not "
    "converged in the tissue; a study that scales maxh with h was beyond this machine "
    "(maxh 0.5 on the 20 mm sphere is about 10× the unknowns). Alignment: NGSolve's "
    "VoxelCoefficient evaluated directly on a 4-voxel bar returns voxel i on [i, i+1) "
    "(the corner convention), so the bench's half-voxel shift has the right sign and "
    "size. Our converged family grades the cells slowly away from the lead "
    f"(size_grading {FINE_GRADING:g} mm/mm instead of the default 0.25) so that the "
    "ventricle's voxels a few mm off are resolved; the default family is listed beside it.")
#: OSS-DBS's MRIMapping of its MaterialDistribution (ossdbs.utils.materials.MATERIALS).
PEER_LABELS = {"csf": 3, "grey_matter": 1, "white_matter": 2}
PEER_NAMES = {"Gray matter": "grey_matter", "White matter": "white_matter", "CSF": "csf",
              "Blood": "blood", "Unknown": "csf"}


def peer_python():
    """The venv's python with ossdbs, created (venv + pip) when absent; or
    (None, why)."""
    python = VENV / "bin" / "python"
    if not python.exists():
        say(f"creating {VENV} with ossdbs (about 1.7 GB)")
        made = subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages",
                               str(VENV)])
        if made.returncode:
            return None, f"python3 -m venv {VENV} failed (exit {made.returncode})"
    if subprocess.run([str(python), "-c", "import ossdbs"], capture_output=True).returncode:
        installed = subprocess.run([str(python), "-m", "pip", "install", "-q", "ossdbs"])
        if installed.returncode:
            return None, f"pip install ossdbs into {VENV} failed (exit {installed.returncode})"
    version = subprocess.run([str(python), "-m", "pip", "show", "ossdbs"], capture_output=True,
                             text=True).stdout
    version = next((line.split()[1] for line in version.splitlines()
                    if line.startswith("Version:")), "?")
    return python, version


def heterogeneous_case():
    """Our tissue image of the default phantom (skull strip, classifier) and
    the lead beside its ventricle."""
    name, n, spacing, noise = PHANTOMS[0]
    mri, _ = phantom(n, spacing, noise)
    classes = tissuemap.classify(mri, strip(mri).mask)
    axis = np.asarray(DIRECTION, float) / np.linalg.norm(DIRECTION)
    tip = np.asarray(CONTACT_CENTRE) - 4.25 * axis  # 3389 contact 1: 3.5 ... 5.0 mm from the tip
    lead = vtkDBSLead()
    lead.SetName("beside the ventricle")
    lead.SetModelName("Medtronic 3389")
    lead.SetTarget(*tip)
    lead.SetEntry(*(tip + 60.0 * axis))
    lead.SetContact(1, vtkDBSLead.Cathode, -1.0, vtkDBSLead.Volt)
    if not lead.Validate():
        raise RuntimeError(lead.GetValidationMessage())
    return mri, classes, lead, tip, axis


#: Writes a NIfTI (uint8 volume .npy, affine .npy, target, mm) with nibabel in
#: OSS-DBS's venv, which has it (our python need not).
WRITE_NIFTI = ("import sys, numpy, nibabel; v, a, t = sys.argv[1:4]; "
               "i = nibabel.Nifti1Image(numpy.load(v), numpy.load(a)); "
               "i.header.set_xyzt_units('mm'); nibabel.save(i, t)")


def material_nifti(labels, folder, python):
    """Our labels (1 CSF, 2 grey, 3 white) as OSS-DBS's MaterialDistribution,
    written by `python` (the peer's venv, with nibabel).
    OSS-DBS's VoxelCoefficient puts voxel i on [i, i+1] of the affine's voxel
    coordinates (ossdbs/fem/volume_conductor/conductivity.py with
    utils/nifti1image.py: the cropped box starts at an integer index; NGSolve's
    VoxelCoefficient evaluated on a 4-voxel bar gives voxel i on [i, i+1)),
    i.e. reads the affine as the voxel's corner where NIfTI means its centre;
    the affine is shifted by half a voxel so that both codes see each voxel at
    the same place (`shift=False` in peer_rows measures what that is worth)."""
    values = vtk_to_numpy(labels.GetPointData().GetScalars())
    dims = labels.GetDimensions()
    peer = np.zeros(values.shape, np.uint8)
    for k, name in enumerate(tissuemap.CLASSES):
        peer[values == k + 1] = PEER_LABELS[name]
    volume = folder / "materials.npy"
    np.save(volume, peer.reshape(dims[2], dims[1], dims[0]).transpose(2, 1, 0))
    written = {}
    for shift in (True, False):
        affine = imageio.voxel_to_world(labels).copy()
        if shift:
            affine[:3, 3] -= affine[:3, :3] @ np.full(3, 0.5)
        affine_file = folder / f"affine_{int(shift)}.npy"
        np.save(affine_file, affine)
        target = folder / ("materials.nii.gz" if shift else "materials_unshifted.nii.gz")
        run = subprocess.run([str(python), "-c", WRITE_NIFTI, str(volume), str(affine_file),
                              str(target)], capture_output=True, text=True)
        if run.returncode:
            raise RuntimeError(f"writing {target.name} with {python} failed: "
                               f"{run.stderr.strip().splitlines()[-1:]}")
        written[shift] = target
    return written


def field_options(**extra):
    return FieldOptions(conductivity=resource("Conductivity", TABLE), tissues="patient",
                        encapsulation_thickness=ENCAPSULATION, ground_radius=GROUND_RADIUS,
                        inactive="insulating", outside_tissue="csf", error_estimate=False,
                        linear_solver="amg", **extra)


def our_rows(lead, label_map, fractions):
    """Our levels on the label map (nearest voxel, as OSS-DBS reads it) with
    the default size grading (what a case gets) and with FINE_GRADING (the
    converged family), and one level on the classifier's partial-volume
    fractions (what a case with field.tissues 'patient' solves)."""
    default = field_options()
    fine = field_options(size_grading=FINE_GRADING)
    runs = ([(s, label_map, "label map", default) for s in OUR_SCALES]
            + [(s, label_map, "label map, fine grading", fine) for s in OUR_SCALES]
            + [(OUR_SCALES[-1], fractions, "fractions", default)])
    rows = []
    for scale, tissue, what, options in runs:
        say(f"ours, {what}, scale {scale}")
        started = time.monotonic()
        mesh, _ = field.mesh_lead(lead, options, scale=scale)
        mesh_seconds = time.monotonic() - started
        result = field.solve_lead(lead, options, mesh=mesh, tissue=tissue)
        rows.append({"what": what, "scale": scale, "grading": options.size_grading,
                     "cells": result.cells, "unknowns": result.unknowns,
                     "iterations": result.iterations,
                     "impedance": result.contacts[0].impedance_ohm, "vta": result.vta_mm3,
                     "seconds": mesh_seconds + result.solve_seconds,
                     "mesh_seconds": mesh_seconds})
    return rows


def peer_rows(python, nifti, tip, axis, workdir):
    """OSS-DBS at PEER_LEVELS on the shifted map, and its coarsest level on
    the unshifted one; rows with an `error` when a run fails."""
    table = conductivities(resource("Conductivity", TABLE))
    sigma = {peer: table[ours] for peer, ours in PEER_NAMES.items()}
    runs = [(h, maxh, True) for h, maxh in PEER_LEVELS] + [(*PEER_LEVELS[0], False)]
    rows = []
    for h, maxh, shift in runs:
        say(f"OSS-DBS h {h} maxh {maxh}{'' if shift else ' (unshifted map)'}")
        args = {"labels": str(nifti[shift]), "tip": [float(v) for v in tip],
                "direction": [float(v) for v in axis], "active": 1, "voltage": -1.0,
                "centre": list(CONTACT_CENTRE), "radius": GROUND_RADIUS, "sigma": sigma,
                "encapsulation": [ENCAPSULATION, table["encapsulation"]], "contact_h": h,
                "max_h": maxh, "workdir": str(workdir / f"h{h}_{maxh}_{int(shift)}")}
        run = subprocess.run([str(python), str(WORKER), json.dumps(args)], capture_output=True,
                             text=True)
        log = BUILD / f"bench_tissue_ossdbs_h{h}{'' if shift else '_unshifted'}.log"
        log.write_text(run.stderr)
        row = {"h": h, "maxh": maxh, "shift": shift}
        if run.returncode:
            row["error"] = f"exit {run.returncode} ({log.name})"
        else:
            row.update(json.loads(run.stdout.strip().splitlines()[-1]))
        rows.append(row)
    return rows


def converged(values, ratio=math.sqrt(2.0)):
    """Richardson (levels `ratio` apart, observed rate): (limit or the finest value, error, rate)."""
    estimate = field.richardson(values, ratio=ratio)
    limit = estimate.limit if math.isfinite(estimate.limit) else estimate.value
    return limit, estimate.error, estimate.rate


def heterogeneous():
    """The comparison: both codes' levels, limits, the ratio; None parts when
    the peer cannot run."""
    load = os.getloadavg()
    mri, classes, lead, tip, axis = heterogeneous_case()
    label_map = tissuemap.from_label_map(classes.labels, {k + 1: name for k, name in
                                                          enumerate(tissuemap.CLASSES)})
    composition = {}
    values = vtk_to_numpy(classes.labels.GetPointData().GetScalars())
    dims = np.array(mri.GetDimensions())
    k, j, i = np.meshgrid(*[np.arange(d) for d in dims[::-1]], indexing="ij")
    points = (np.c_[i.ravel(), j.ravel(), k.ravel(), np.ones(i.size)]
              @ imageio.voxel_to_world(mri).T)[:, :3]
    distance = np.linalg.norm(points - np.asarray(CONTACT_CENTRE), axis=1)
    for radius in (5.0, 10.0, GROUND_RADIUS):
        inside = values[distance < radius]
        composition[radius] = [float(np.mean(inside == c)) for c in (1, 2, 3, 0)]
    csf_distance = float(distance[values == 1].min())
    ours = our_rows(lead, label_map, classes)
    python, version = peer_python()
    peer, error = [], None
    if python is None:
        error = version
    else:
        with tempfile.TemporaryDirectory(prefix="bench_tissue_ossdbs_") as work:
            nifti = material_nifti(classes.labels, Path(work), python)
            peer = peer_rows(python, nifti, tip, axis, Path(work))
    result = {"ours": ours, "peer": peer, "error": error, "version": version,
              "composition": composition, "csf_distance": csf_distance,
              "load": (load, os.getloadavg())}
    default = [r for r in ours if r["what"] == "label map"]
    levels = [r for r in ours if r["what"] == "label map, fine grading"]
    result["ours_z"] = converged([r["impedance"] for r in levels])
    result["ours_vta"] = converged([r["vta"] for r in levels])
    result["ours_default_z"] = converged([r["impedance"] for r in default])
    good = [r for r in peer if r.get("shift") and "error" not in r]
    if len(good) == len(PEER_LEVELS):
        result["peer_z"] = converged([r["impedance"] for r in good], PEER_RATIO)
        result["peer_vta"] = converged([r["vta"] for r in good], PEER_RATIO)
        result["ratio"] = result["ours_z"][0] / result["peer_z"][0]
        result["finest_ratio"] = levels[-1]["impedance"] / good[-1]["impedance"]
    else:
        result["ratio"] = result["finest_ratio"] = float("nan")
        error = error or "; ".join(r["error"] for r in peer if "error" in r)
        result["error"] = error
    return result


def heterogeneous_table(h):
    def est(triple, unit, digits):
        value, err, rate = triple
        return (f"{value:.{digits}f} ± {err:.{digits}f} {unit} (rate {rate:.2f})"
                if math.isfinite(err) else f"{value:.{digits}f} {unit}")
    c = h["composition"]
    lines = ["", "## Heterogeneous field against OSS-DBS on the same label map", "",
             f"Our tissue image of the default phantom (the classes above, skull-strip mask, Beta "
             f"0.3) is OSS-DBS's MaterialDistribution. Medtronic 3389, contact 1 (centre "
             f"{CONTACT_CENTRE} mm, the nearest CSF voxel centre {h['csf_distance']:.1f} mm away) at "
             "−1 V, the other contacts insulating, ground on the sphere of "
             f"{GROUND_RADIUS:g} mm around the contact; {TABLE} (grey 0.0915, white 0.059, CSF "
             f"2.0 S/m; outside the brain CSF); encapsulation {ENCAPSULATION:g} mm at 0.05 S/m "
             "around the lead (ours: the thin-layer series rule per cell, Tissues.md; OSS-DBS: "
             "its meshed layer). Tissue within 5 / 10 / 20 mm of the contact centre (CSF, grey, "
             "white, outside): " + "; ".join(
                 " / ".join(f"{100 * v:.0f} %" for v in c[r]) for r in sorted(c)) + ".", "",
             "Both codes read the same piecewise-constant voxels: ours samples the label map at "
             "the nearest voxel (a label map's `interpolation`, Tissues.md) at each cell's "
             "four quadrature points, and our P2 stiffness takes each point's σ (Tissues.md); "
             "OSS-DBS's VoxelCoefficient puts voxel i on [i, i+1] in the "
             "affine's voxel coordinates (the affine read as the voxel's corner, where NIfTI "
             "means its centre), so its NIfTI has the affine shifted by half a voxel; the last "
             "OSS-DBS row is the coarsest level on the unshifted file (what a user who writes "
             "the map as-is gets).", "",
             "| code | level | cells | unknowns | CG iterations | s | impedance (Ω) | VTA (mm³) |",
             "|---|---|---|---|---|---|---|---|"]
    for r in h["ours"]:
        what = r["what"] if r["what"] != "fractions" else "classifier fractions (partial volume)"
        lines.append(f"| ours, {what} | scale {r['scale']}, grading {r['grading']:g} | {r['cells']} | {r['unknowns']} | "
                     f"{r['iterations']} | {r['seconds']:.1f} ({r['mesh_seconds']:.1f} mesh) | "
                     f"{r['impedance']:.1f} | {r['vta']:.2f} |")
    for r in h["peer"]:
        level = f"h {r['h']}, maxh {r['maxh']}" + ("" if r["shift"] else ", unshifted map")
        if "error" in r:
            lines.append(f"| OSS-DBS | {level} | failed: {r['error']} | | | | | |")
            continue
        lines.append(f"| OSS-DBS {h['version']} | {level} | {r['elements']} | {r['dof']} | | "
                     f"{r['seconds']:.1f} | {r['impedance']:.1f} | {r['vta']:.2f} |")
    lines += ["", PEER_FAR_FIELD_NOTE, "", FACTORS_NOTE, "",
              "Converged (Richardson over the three levels, ratio √2 for ours and 2 for "
              "OSS-DBS, observed rate; the error is Roache's GCI with safety 1.25, "
              "dbsplan.field.richardson):", "",
              "| code | impedance | VTA |", "|---|---|---|",
              f"| ours (fine grading) | {est(h['ours_z'], 'Ω', 1)} | {est(h['ours_vta'], 'mm³', 2)} |",
              f"| ours (default grading) | {est(h['ours_default_z'], 'Ω', 1)} | |"]
    if "peer_z" in h:
        lines.append(f"| OSS-DBS | {est(h['peer_z'], 'Ω', 1)} | {est(h['peer_vta'], 'mm³', 2)} |")
        lines += ["", f"Ratio of the converged impedances (ours / OSS-DBS): **{h['ratio']:.4f}**; "
                  f"finest levels {h['finest_ratio']:.4f}; converged VTA ours / OSS-DBS "
                  f"{h['ours_vta'][0] / h['peer_vta'][0]:.4f}."]
    else:
        lines += ["", f"OSS-DBS did not run: {h['error']}. The ratio is nan."]
    (a1, a5, a15), (b1, b5, b15) = h["load"]
    lines += ["", f"Machine load (1, 5, 15 min) before: {a1:.1f}, {a5:.1f}, {a15:.1f}; after: "
              f"{b1:.1f}, {b5:.1f}, {b15:.1f} on 2 cores shared with other engineers' builds "
              "(seconds are high and noisy; OSS-DBS runs several threads).", "",
              f"Headline: `bench field heterogeneous_impedance_vs_peer {h['ratio']:.4f}`.", ""]
    return "\n".join(lines)


def main():
    result = measure()
    DOCS.mkdir(parents=True, exist_ok=True)
    mri, itk, ours = result["real"]
    figure(mri, itk, ours, DOCS / "tissue.png")
    text = table(result)
    compared = None if "--classes-only" in sys.argv[1:] else heterogeneous()
    if compared is not None:
        text += heterogeneous_table(compared)
    files.write_text(text, DOCS / "tissue.md")
    print(text)
    print(f"bench tissue dice_phantom {result['headline']:.4f}")
    print(f"bench field tissue_dice_phantom {result['headline']:.4f}")
    if compared is not None:
        print(f"bench field heterogeneous_impedance_vs_peer {compared['ratio']:.4f}")


if __name__ == "__main__":
    main()
