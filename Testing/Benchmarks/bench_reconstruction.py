# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: lead reconstruction from a post-operative CT (vtkDBSLeadReconstruction).

The post-operative CT phantom (vtkDBSPostOpCTSource on vtkDBSHeadPhantomSource's
CT) with two leads per scan at random placements: tips within 4 mm of the
STNs, entries on the skull 20-35 degrees from vertical, bows 0-3 mm, random
rotation and model (Medtronic 3389 / 3387, Boston Scientific Vercise, Abbott
Infinity 6172). Grid: 0.5 mm in plane, slices 0.5 / 0.75 / 1.0 / 1.25 mm, and
1.0 mm isotropic; added noise 5 / 20 / 50 HU. Per lead, against the ground
truth: tip error, mean distance of the true centre line from the fitted one
over the fitted length, angle between the axes over the contacts, mean
contact-centre error, found fraction (a tip within 3 mm), orientation error
of directional leads where resolved; the model given (the implanted model is
in the surgical record) and chosen by the filter (identification rate).

Peer: PaCER (Husch et al., NeuroImage: Clinical 17:80-89, 2018) is MATLAB
and not run here; its published phantom figures are quoted in
Documentation/Benchmarks/reconstruction.md for scale.

Writes Documentation/Benchmarks/reconstruction.md and reconstruction.png and
ends with `bench reconstruction <metric> <value>` lines. DBSPLAN_BENCH_TRIALS
(default 2) scans per (grid, noise) cell.
"""
import math
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np
from vtkmodules.vtkChartsCore import vtkChart, vtkChartXY
from vtkmodules.vtkCommonCore import vtkFloatArray
from vtkmodules.vtkCommonDataModel import vtkTable
from vtkmodules.vtkViewsContext2D import vtkContextView
import vtkmodules.vtkRenderingContextOpenGL2  # noqa: F401
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401

from dbsplan import catalogue
from dbsplan.files import write_text
from dbsplan.reconstruction import reconstruct
from dbsplan.views.offscreen import capture, write_png
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource, vtkDBSPostOpCTSource

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "Documentation" / "Benchmarks"
TRIALS = int(os.environ.get("DBSPLAN_BENCH_TRIALS", "2"))
GRIDS = [(0.5, 0.5), (0.5, 0.75), (0.5, 1.0), (0.5, 1.25), (1.0, 1.0)]  # (in-plane, slice) mm
NOISES = [5.0, 20.0, 50.0]
MODELS = ["Medtronic 3389", "Medtronic 3387", "Boston Scientific Vercise", "Abbott Infinity 6172"]
FOV = (110.0, 110.0, 190.0)
#: Harder conditions on the 0.5 x 1.0 mm grid, 20 HU noise unless said (vtkDBSPostOpCTSource settings).
STRESS = [("12-bit scanner: clamped at 3071 HU", {"MaximumHU": 3071.0}),
          ("weak metal: contacts 8000, shaft 3000 HU", {"ContactHU": 8000.0, "ShaftHU": 3000.0}),
          ("noise 150 HU", {"NoiseHU": 150.0}),
          ("streaks 500 HU", {"StreakHU": 500.0}),
          ("blurrier: in-plane FWHM 1.2 mm, slice FWHM 2 mm", {"InPlaneFWHM": 1.2, "SliceFWHM": 2.0})]


def head_ct(inplane, slice_mm):
    source = vtkDBSHeadPhantomSource()
    source.SetSpacing(inplane, inplane, slice_mm)
    source.SetDimensions(int(FOV[0] / inplane), int(FOV[1] / inplane), int(FOV[2] / slice_mm))
    source.SetSuperSampling(1)
    source.SetCTRotation(0, 0, 0)
    source.SetCTTranslation(0, 0, 0)
    source.Update(1)
    return source


def random_lead(rng, side):
    tip = np.array([12.0 * side, -3.0, -4.0]) + rng.uniform(-4.0, 4.0, 3)
    polar = math.radians(rng.uniform(20.0, 35.0))
    azimuth = math.radians(rng.uniform(40.0, 80.0) if side > 0 else rng.uniform(100.0, 140.0))
    direction = np.array([math.sin(polar) * math.cos(azimuth), math.sin(polar) * math.sin(azimuth) * 0.6,
                          math.cos(polar)])
    direction /= np.linalg.norm(direction)
    entry = tip + 82.0 * direction
    bow = rng.normal(size=3)
    bow -= (bow @ direction) * direction
    bow *= rng.uniform(0.0, 3.0) / np.linalg.norm(bow)
    return MODELS[rng.integers(len(MODELS))], tip, entry, bow, float(rng.uniform(-180, 180))


def polyline_distance(points, p):
    a, b = points[:-1], points[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return float(np.min(np.linalg.norm(a + u[:, None] * ab - p, axis=1)))


def measure(post, lead_index, found, model_name):
    tip = [0.0] * 3
    post.GetTip(lead_index, tip)
    tip = np.array(tip)
    model = catalogue.find_model(model_name)
    last = max(s + l for _, s, l in model.contacts)
    p, t = [0.0] * 3, [0.0] * 3
    post.GetCentreLinePoint(lead_index, last, p, t)
    axis = np.subtract(p, tip)
    axis /= np.linalg.norm(axis)
    distances = []
    for s in np.arange(0.0, found.length, 1.0):
        post.GetCentreLinePoint(lead_index, s, p, t)
        distances.append(polyline_distance(found.trajectory, np.array(p)))
    contacts = []
    for k in range(len(model.contacts)):
        c = [0.0] * 3
        post.GetContactCentre(lead_index, k, c)
        if k < len(found.contacts):
            contacts.append(float(np.linalg.norm(found.contacts[k] - np.array(c))))
    orientation = None
    if model.segments_per_ring > 1 and found.orientation_resolved:
        orientation = abs((found.rotation_deg - post.GetLeadRotation(lead_index) + 180.0) % 360.0 - 180.0)
    return {"tip": float(np.linalg.norm(found.tip - tip)), "trajectory": float(np.mean(distances)),
            "angle": math.degrees(math.acos(min(1.0, float(found.axis @ axis)))),
            "contacts": float(np.mean(contacts)), "orientation": orientation,
            "directional": model.segments_per_ring > 1}


_CACHE = {}


def run(ct, lead, model, inplane, slice_mm, noise, cache=None):
    """The reconstructed lead nearest `lead`'s tip (None when none is within 3 mm)."""
    try:
        key = (id(ct), cache)
        if cache is not None and key in _CACHE:
            result = _CACHE[key]
        else:
            result = reconstruct(ct, model=model)
            if cache is not None:
                _CACHE.clear()
                _CACHE[key] = result
    except Exception as error:  # counted as not found, and said
        print(f"bench: {inplane} x {slice_mm} mm, {noise:g} HU, {lead[0]}: {error}")
        return None
    found = min(result.leads, key=lambda f: np.linalg.norm(f.tip - lead[1]))
    return found if np.linalg.norm(found.tip - lead[1]) < 3.0 else None


def row_of(post, i, lead, found, mode, inplane, slice_mm, noise):
    row = {"inplane": inplane, "slice": slice_mm, "noise": noise, "mode": mode, "model": lead[0],
           "found": found is not None, "chosen_model": found.model if found else ""}
    if found is not None:
        row.update(measure(post, i, found, found.model if mode == "chosen" else lead[0]))
    return row


def main():
    rng = np.random.default_rng(17)
    load = os.getloadavg()
    rows = []
    seconds, lead_count = 0.0, 0
    for inplane, slice_mm in GRIDS:
        source = head_ct(inplane, slice_mm)
        for noise in NOISES:
            for trial in range(TRIALS):
                post = vtkDBSPostOpCTSource()
                post.SetInputConnection(source.GetOutputPort(1))
                post.SetNoiseHU(noise)
                post.SetSeed(int(rng.integers(1, 1 << 30)))
                truth = [random_lead(rng, side) for side in (1, -1)]
                for lead in truth:
                    post.AddLead(lead[0], lead[1], lead[2], lead[3], lead[4])
                post.Update()
                ct = post.GetOutput()
                # The model given: one run per lead (two models may share a scan).
                for i, lead in enumerate(truth):
                    start = time.perf_counter()
                    found = run(ct, lead, lead[0], inplane, slice_mm, noise)
                    seconds += time.perf_counter() - start
                    lead_count += 1
                    rows.append(row_of(post, i, lead, found, "given", inplane, slice_mm, noise))
                # The model chosen by the filter: one run for the scan.
                for i, lead in enumerate(truth):
                    found = run(ct, lead, None, inplane, slice_mm, noise, cache=(trial, noise))
                    rows.append(row_of(post, i, lead, found, "chosen", inplane, slice_mm, noise))
        print(f"bench: grid {inplane} x {slice_mm} mm done", flush=True)
    stress = []
    source = head_ct(0.5, 1.0)
    for name, settings in STRESS:
        for trial in range(TRIALS):
            post = vtkDBSPostOpCTSource()
            post.SetInputConnection(source.GetOutputPort(1))
            post.SetNoiseHU(20.0)
            post.SetSeed(int(rng.integers(1, 1 << 30)))
            for key, value in settings.items():
                getattr(post, "Set" + key)(value)
            truth = [random_lead(rng, side) for side in (1, -1)]
            for lead in truth:
                post.AddLead(lead[0], lead[1], lead[2], lead[3], lead[4])
            post.Update()
            for i, lead in enumerate(truth):
                found = run(post.GetOutput(), lead, lead[0], 0.5, 1.0, 20.0)
                row = row_of(post, i, lead, found, "given", 0.5, 1.0, 20.0)
                row["condition"] = name
                stress.append(row)
    print("bench: harder conditions done", flush=True)
    write_results(rows, seconds / max(lead_count, 1), load, stress)


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else float("nan")


def mean(values):
    values = [v for v in values if v is not None]
    return statistics.fmean(values) if values else float("nan")


def chart(rows, path):
    view = vtkContextView()
    view.GetRenderWindow().SetOffScreenRendering(1)
    view.GetRenderWindow().SetSize(800, 500)
    view.GetRenderer().SetBackground(1, 1, 1)
    xy = vtkChartXY()
    view.GetScene().AddItem(xy)
    xy.SetTitle("Median tip error against slice thickness (0.5 mm in plane, model given)")
    xy.GetAxis(0).SetTitle("tip error (mm)")
    xy.GetAxis(1).SetTitle("slice thickness (mm)")
    xy.SetShowLegend(True)
    colours = [(31, 119, 180), (255, 127, 14), (44, 160, 44)]
    slices = sorted({r["slice"] for r in rows if r["inplane"] == 0.5})
    table = vtkTable()
    x = vtkFloatArray()
    x.SetName("slice")
    table.AddColumn(x)
    for noise in NOISES:
        a = vtkFloatArray()
        a.SetName(f"noise {noise:g} HU")
        table.AddColumn(a)
    table.SetNumberOfRows(len(slices))
    for i, s in enumerate(slices):
        table.SetValue(i, 0, s)
        for j, noise in enumerate(NOISES):
            table.SetValue(i, j + 1, median([r.get("tip") for r in rows if r["mode"] == "given"
                                             and r["inplane"] == 0.5 and r["slice"] == s
                                             and r["noise"] == noise]))
    for j in range(len(NOISES)):
        line = xy.AddPlot(vtkChart.LINE)
        line.SetInputData(table, 0, j + 1)
        line.SetColor(*colours[j], 255)
        line.SetWidth(2.0)
    view.GetRenderWindow().Render()
    write_png(capture(view.GetRenderWindow()), path)


def write_results(rows, seconds_per_lead, load, stress=()):
    given = [r for r in rows if r["mode"] == "given"]
    chosen = [r for r in rows if r["mode"] == "chosen"]
    lines = ["# Benchmark: lead reconstruction from a post-operative CT", "",
             f"Machine: {platform.node()}, {os.cpu_count()} cores, load average at start "
             f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (shared with other builds: timings "
             "are pessimistic). `./dbsplan bench reconstruction`, "
             f"{TRIALS} scans of two leads per (grid, noise) cell, seed 17.", "",
             "Phantom: vtkDBSPostOpCTSource on vtkDBSHeadPhantomSource's CT (110 x 110 x 190 mm), "
             "contacts 20000 HU, shaft 6000 HU, PSF FWHM 0.7 mm in plane and the slice "
             "thickness along z, streaks 150 HU, the given noise. Errors against the ground truth; "
             "medians of the tip, angle and contact errors, means of the trajectory distance.", "",
             "## Model given (the implanted model is known)", "",
             "| in-plane (mm) | slice (mm) | noise (HU) | leads | found | tip error median (mm) | "
             "tip error max (mm) | trajectory mean distance (mm) | angle median (deg) | "
             "contact error median (mm) | directional orientation error median (deg) / resolved |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for inplane, slice_mm in GRIDS:
        for noise in NOISES:
            cell = [r for r in given if r["inplane"] == inplane and r["slice"] == slice_mm and r["noise"] == noise]
            ok = [r for r in cell if r["found"]]
            directional = [r for r in ok if r["directional"]]
            resolved = [r for r in directional if r["orientation"] is not None]
            orient = (f"{median([r['orientation'] for r in resolved]):.1f} / {len(resolved)} of "
                      f"{len(directional)}") if directional else "—"
            lines.append(f"| {inplane} | {slice_mm} | {noise:g} | {len(cell)} | {len(ok)} | "
                         f"{median([r['tip'] for r in ok]):.3f} | "
                         f"{max([r['tip'] for r in ok], default=float('nan')):.3f} | "
                         f"{mean([r['trajectory'] for r in ok]):.3f} | "
                         f"{median([r['angle'] for r in ok]):.2f} | "
                         f"{median([r['contacts'] for r in ok]):.3f} | {orient} |")
    found_given = [r for r in given if r["found"]]
    lines += ["", "## Model chosen by the filter", "",
              "| slice (mm) | leads | found | model right | tip error median, right model (mm) | "
              "tip error median, all (mm) |", "|---|---|---|---|---|---|"]
    for slice_mm in sorted({g[1] for g in GRIDS}):
        cell = [r for r in chosen if r["slice"] == slice_mm]
        ok = [r for r in cell if r["found"]]
        right = [r for r in ok if r["chosen_model"] == r["model"]]
        lines.append(f"| {slice_mm} | {len(cell)} | {len(ok)} | {len(right)} | "
                     f"{median([r['tip'] for r in right]):.3f} | {median([r['tip'] for r in ok]):.3f} |")
    lines += ["", "## Harder conditions (0.5 x 1.0 mm grid, model given; not in the headlines)", "",
              "| condition | leads | found | tip error median (mm) | tip error max (mm) | "
              "trajectory mean distance (mm) | contact error median (mm) |", "|---|---|---|---|---|---|---|"]
    for name, _ in STRESS:
        cell = [r for r in stress if r["condition"] == name]
        ok = [r for r in cell if r["found"]]
        lines.append(f"| {name} | {len(cell)} | {len(ok)} | {median([r['tip'] for r in ok]):.3f} | "
                     f"{max([r['tip'] for r in ok], default=float('nan')):.3f} | "
                     f"{mean([r['trajectory'] for r in ok]):.3f} | "
                     f"{median([r['contacts'] for r in ok]):.3f} |")
    lines += ["", "The phantom blurs the lead with the same kind of model (a Gaussian PSF of "
              "piecewise-constant metal) that the contact-pattern fit assumes, so on it the fit "
              "is nearly exact; a real CT's PSF, beam hardening and partial saturation are not "
              "modelled, and the errors on real scans will be larger.", ""]
    tip = median([r["tip"] for r in found_given])
    trajectory = mean([r["trajectory"] for r in found_given])
    fraction = len(found_given) / max(len(given), 1)
    lines += ["", "![Median tip error against slice thickness](reconstruction.png)", "",
              "## For scale: PaCER", "",
              "Husch, Petersen, Gemmar, Goncalves, Hertel: *PaCER — A fully automated method for "
              "electrode trajectory and contact reconstruction in deep brain stimulation*, "
              "NeuroImage: Clinical 17 (2018) 80-89. In their high-accuracy phantom with known "
              "ground truth (a real CT of a physical phantom) the trajectory error was "
              "0.046 +- 0.025 mm (below 100 um) and the individual contacts were detected in "
              "the high-resolution CT; on clinical data (44 electrodes, several centres) every "
              "trajectory was found (found fraction 1.0). Their phantom is a real scan, ours "
              "is simulated (Gaussian PSF, streaks, no beam hardening or photon starvation), "
              "and their error is measured against a physical ground truth, ours against the "
              "simulated one: the numbers are for scale, not a head-to-head comparison. "
              "PaCER itself (MATLAB) was not run.", "",
              f"Headlines: all grids and noise levels, the model given; {len(given)} leads.", "",
              f"bench reconstruction tip_error_mm {tip:.3f}",
              f"bench reconstruction trajectory_error_mm {trajectory:.3f}",
              f"bench reconstruction found_fraction {fraction:.3f}",
              f"bench reconstruction seconds_per_lead {seconds_per_lead:.2f}", ""]
    OUT.mkdir(parents=True, exist_ok=True)
    chart(rows, OUT / "reconstruction.png")
    write_text("\n".join(lines), OUT / "reconstruction.md")
    print("\n".join(lines[-6:]))


if __name__ == "__main__":
    main()
