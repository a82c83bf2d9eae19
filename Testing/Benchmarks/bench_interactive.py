# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: the planner's live field and window (`./dbsplan plan`).

  1. Precompute: the unit fields of a lead model at the demo case's field
     settings into an empty cache (first session: CGAL mesh + one P2 solve
     per contact + resampling), then the cached start (load of the .npz).
  2. Lattice resolution: the VTA of the live field at lattice spacings
     0.4 / 0.2 / 0.1 mm (the 0.1 mm lattice subsampled: same unit solutions),
     relative to 0.1 mm.
  3. Live against FEM: the demo's left lead moved 2 mm and turned (target
     (-10, -2, -4), entry (-33, 27, 61)), homogeneous tissue, two
     stimulations (contact 1 at -2.5 V; contacts 1 / 2 at -2 V / +1 V), the
     others floating. The FEM is the batch solve of that lead and
     stimulation (dbsplan.field: its own CGAL mesh in its own grounded sphere
     around the active contacts, P2); both VTAs on one 0.2 mm world grid:
     Dice against the batch's cell |E| mask and against the |E| of its P2
     potential (the live field's own definition). The reference's own
     convergence: the bipolar stimulation's FEM again at 0.71 x every mesh
     size.
  4. The window, real rendering under Xvfb at 1280 x 800, events injected:
     an amplitude change through the contacts table (spin box value) to the
     rendered frame with the new VTA; a 2 mm drag of the tip in the axial
     view (mouse press, 4 moves, release sent to the VTK widget) to the
     rendered frame with the moved VTA and the slices re-placed. Medians and
     95th percentiles.

Peer: Lead-DBS FastField (Baniasadi et al., NeuroImage 2020) is MATLAB and
is not run here; its published figures (about 0.2 s per update, Dice about
0.9 against FEM) are quoted for scale in the table.

Writes Documentation/Benchmarks/interactive.md and ends with
`bench interactive <metric> <value>` lines.
"""
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "Documentation" / "Benchmarks"
CASE = ROOT / "Resources" / "Cases" / "demo.json"
MODEL = "Medtronic 3389"
MOVED = {"target": [-10.0, -2.0, -4.0], "entry": [-33.0, 27.0, 61.0]}
STIMULATIONS = {"C1 -2.5 V": [(1, "cathode", -2.5)],
                "C1 -2 V, C2 +1 V": [(1, "cathode", -2.0), (2, "anode", 1.0)]}
#: The convergence check of the FEM reference: this stimulation again at
#: FINE_SCALE times every mesh size (dbsplan.field.ACCURACY_SCALES "fine").
FINE_STIMULATION = "C1 -2 V, C2 +1 V"
FINE_SCALE = 0.71


def percentile(values, q):
    return float(np.percentile(np.asarray(values, float), q))


def precompute(case, cache):
    """The unit fields at a 0.1 mm lattice into an empty cache (timed: the
    first session's cost, mesh and solves dominate), the 0.2 mm lattice of
    the planner's default taken from it (every second point: the same
    resampled values a 0.2 mm computation gives) and cached, then the cached
    start of the 0.2 mm one."""
    from dbsplan import livefield
    fine_settings = livefield.UnitSettings.for_case(case, MODEL, spacing=0.1)
    started = time.perf_counter()
    fine, status = livefield.unit_fields(fine_settings, cache)
    first = time.perf_counter() - started
    assert status == "miss", status
    settings = livefield.UnitSettings.for_case(case, MODEL)
    assert abs(settings.spacing - 0.2) < 1e-12
    sub = fine.potentials[:, ::2, ::2, ::2]
    fields = np.stack([livefield._gradient(np.where(np.isfinite(p), p, 0.0).astype(float),
                                           np.isfinite(p), 0.2).astype(np.float32) for p in sub])
    key = settings.key(livefield.model_geometry(livefield.canonical_lead(MODEL)))
    dims = (sub.shape[3], sub.shape[2], sub.shape[1])
    units = livefield.UnitFields(settings, key, fine.conductance, fine.origin, dims, sub, fields,
                                 fine.mesh_seconds, fine.solve_seconds, fine.cells)
    units.save(cache / f"unitfields-{key}.npz")
    loads = []
    for _ in range(3):
        started = time.perf_counter()
        _, status = livefield.unit_fields(settings, cache)
        loads.append(time.perf_counter() - started)
        assert status == "hit"
    return settings, units, fine, first, statistics.median(loads)


def resolution(fine):
    """VTA against lattice spacing from the one 0.1 mm lattice."""
    from dbsplan import livefield
    units = fine
    lead = livefield.canonical_lead(MODEL)
    rows = []
    for name, contacts in STIMULATIONS.items():
        for k, state, value in contacts:
            lead.SetContact(k, 1 if state == "cathode" else 2, value, 0)
        modes, values = livefield.lead_stimulation(lead)
        c = livefield.contact_potentials(units.conductance, modes, values)
        volumes = {}
        for step in (1, 2, 4):
            phi = np.tensordot(c, units.potentials[:, ::step, ::step, ::step].astype(float), axes=(0, 0))
            valid = np.isfinite(phi)
            e = livefield._gradient(np.where(valid, phi, 0.0), valid, 0.1 * step)
            magnitude = np.sqrt((e ** 2).sum(axis=0))
            volumes[0.1 * step] = float(np.count_nonzero(magnitude >= 0.2)) * (0.1 * step) ** 3
        rows.append((name, volumes))
        for k in range(lead.GetNumberOfContacts()):
            lead.SetContact(k, 0, 0.0, 0)
    return rows


def moved_lead(contacts):
    from dbsplan.vtkDBSCore import vtkDBSLead
    lead = vtkDBSLead()
    lead.SetName("left")
    lead.SetModelName(MODEL)
    lead.SetTarget(*MOVED["target"])
    lead.SetEntry(*MOVED["entry"])
    for k, state, value in contacts:
        lead.SetContact(k, vtkDBSLead.Cathode if state == "cathode" else vtkDBSLead.Anode,
                        value, vtkDBSLead.Volt)
    return lead


def dice(a, b):
    return 2.0 * np.count_nonzero(a & b) / max(1, np.count_nonzero(a) + np.count_nonzero(b))


def fem_masks(solved, grid, threshold):
    """The batch FEM's VTA on `grid`: the resampler's cell |E| mask and the
    mask of its P2 potential differentiated on the grid (the live field's
    definition of |E|)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from dbsplan import field, livefield
    _, _, vta = field.resample([solved], grid, threshold)
    cell = vtk_to_numpy(vta.GetPointData().GetScalars()) > 0
    lattice = {"origin": np.array(grid.GetOrigin()), "dims": grid.GetDimensions(),
               "spacing": grid.GetSpacing()[0], "matrix": np.eye(4)}
    phi = livefield.UnitFields._resample(solved.mesh, lattice)
    e = livefield._gradient(phi, phi < 1e5, grid.GetSpacing()[0])
    return cell, (np.sqrt((e ** 2).sum(axis=0)) >= threshold).ravel()


def plain_trilinear(live, grid):
    """|E| of the live field on a world grid by plain trilinear
    interpolation of its lattice (the lead body's zeros averaged in, no
    test of the lead's solid): what LiveField.sample_grid did before, kept
    here to show what the tissue-only sampling changes."""
    from scipy.ndimage import map_coordinates
    dims = grid.GetDimensions()
    ijk = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), -1)
    ijk = ijk.transpose(2, 1, 0, 3).reshape(-1, 3).astype(float)
    world = np.asarray(grid.GetOrigin()) + ijk * np.asarray(grid.GetSpacing())
    m = live.matrix()
    index = ((world - m[:3, 3]) @ m[:3, :3] - live.units.origin) / live.units.spacing
    top = np.asarray(live.units.dims, float) - 1.0
    outside = np.any((index < -1e-6) | (index > top + 1e-6), axis=1)
    index = np.clip(index, 0.0, top)
    values = map_coordinates(live.magnitude, [index[:, 2], index[:, 1], index[:, 0]], order=1,
                             mode="nearest")
    values[outside] = 0.0
    return values


def live_against_fem(case, units, reference, options, stimulations, scale=1.0, finer=None):
    """Each stimulation's batch FEM (its own mesh: the sphere and near zone
    around its active contacts, as the batch run meshes it; mesh sizes times
    `scale`) against the live field on one 0.2 mm world grid. `finer`
    (stimulation -> fem_smooth mask of a finer FEM on the same grid) adds
    the Dice of this FEM against it."""
    from dbsplan import field, livefield
    rows = []
    for name in stimulations:
        contacts = STIMULATIONS[name]
        lead = moved_lead(contacts)
        started = time.perf_counter()
        mesh, _ = field.mesh_lead(lead, options, scale=scale)
        solved = field.solve_lead(lead, options, mesh=mesh)
        fem_seconds = time.perf_counter() - started
        grid = field.local_grid([solved], 0.2, half_size=8.0)
        fem_cell, fem_smooth = fem_masks(solved, grid, options.vta_threshold)
        live = livefield.LiveField(units, lead, options.vta_threshold)
        started = time.perf_counter()
        live_mask = live.sample_grid(grid) >= options.vta_threshold
        sample_seconds = time.perf_counter() - started
        plain_mask = plain_trilinear(live, grid) >= options.vta_threshold
        voxel = 0.2 ** 3
        rows.append({"stimulation": name, "reference": reference, "scale": scale,
                     "dice_cell": dice(live_mask, fem_cell), "dice_smooth": dice(live_mask, fem_smooth),
                     "dice_plain": dice(plain_mask, fem_smooth),
                     "vta_live": live.vta_mm3, "vta_live_grid": live_mask.sum() * voxel,
                     "vta_fem_cell": fem_cell.sum() * voxel, "vta_fem_smooth": fem_smooth.sum() * voxel,
                     "vta_fem_solver": solved.vta_mm3, "fem_s": fem_seconds,
                     "sample_s": sample_seconds, "cells": solved.cells, "grid": grid,
                     "fem_smooth": fem_smooth, "live_mask": live_mask,
                     "dice_fem_vs_finer": (dice(fem_smooth, finer[name])
                                           if finer and name in finer else None)})
    return rows


def window_latency(cache, repeats=40, drags=10):
    from PyQt5 import QtCore, QtGui, QtWidgets
    from dbsplan.planner.window import PlannerWindow
    from dbsplan.vtkDBSWidgets import vtkDBSQuadView
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    folder = Path(tempfile.mkdtemp(prefix="bench-interactive-"))
    case = folder / "demo.json"
    shutil.copyfile(CASE, case)
    started = time.perf_counter()
    w = PlannerWindow(case, folder / "out", cache_folder=cache)
    w.show()
    w.vtk_widget.Initialize()
    while len(w.lives) < 2:
        app.processEvents()
        time.sleep(0.01)
    for _ in range(10):
        app.processEvents()
    open_seconds = time.perf_counter() - started
    size = (w.width(), w.height())
    lead = w.selected_lead()
    live = w.lives[id(lead)]
    box = w.contacts.cellWidget(1, 1)
    amplitude, amplitude_cpu = [], []
    volumes = []
    for i in range(repeats):
        value = -1.5 - 0.25 * (i % 8)
        started, cpu = time.perf_counter(), time.process_time()
        box.setValue(value)          # what typing into the spin box does
        amplitude.append(time.perf_counter() - started)
        amplitude_cpu.append(time.process_time() - cpu)
        assert lead.GetContactAmplitude(1) == value
        volumes.append(live.vta_mm3)
        app.processEvents()
    assert len(set(volumes)) > 1

    def send(kind, x, y, buttons):
        button = QtCore.Qt.LeftButton if kind != QtCore.QEvent.MouseMove else QtCore.Qt.NoButton
        event = QtGui.QMouseEvent(kind, QtCore.QPointF(x, y), button, buttons, QtCore.Qt.NoModifier)
        QtWidgets.QApplication.sendEvent(w.vtk_widget, event)

    height = w.render_window.GetSize()[1]
    axial = w.quad.GetRenderer(vtkDBSQuadView.Axial)

    def pixel(point):
        axial.SetWorldPoint(*point, 1.0)
        axial.WorldToDisplay()
        x, y, _ = axial.GetDisplayPoint()
        return x, height - 1 - y

    moves, releases, totals, totals_cpu = [], [], [], []
    for i in range(drags):
        target = np.array(lead.GetTarget())
        sign = 1.0 if i % 2 == 0 else -1.0
        start = pixel(target)
        end = pixel(target + [2.0 * sign, 0.0, 0.0])
        send(QtCore.QEvent.MouseMove, round(start[0]), round(start[1]), QtCore.Qt.NoButton)
        send(QtCore.QEvent.MouseButtonPress, round(start[0]), round(start[1]), QtCore.Qt.LeftButton)
        last = last_cpu = 0.0
        for t in (0.25, 0.5, 0.75, 1.0):
            x = round((1 - t) * start[0] + t * end[0])
            y = round((1 - t) * start[1] + t * end[1])
            began, cpu = time.perf_counter(), time.process_time()
            send(QtCore.QEvent.MouseMove, x, y, QtCore.Qt.LeftButton)
            last, last_cpu = time.perf_counter() - began, time.process_time() - cpu
        began, cpu = time.perf_counter(), time.process_time()
        send(QtCore.QEvent.MouseButtonRelease, round(end[0]), round(end[1]), QtCore.Qt.NoButton)
        release = time.perf_counter() - began
        totals_cpu.append(last_cpu + time.process_time() - cpu)
        moved = np.linalg.norm(np.array(lead.GetTarget()) - target)
        assert 1.5 < moved < 2.5, moved
        assert np.allclose(live.matrix()[:3, 3], lead.GetTarget())
        moves.append(last)
        releases.append(release)
        totals.append(last + release)
        app.processEvents()
    w.close()
    return {"open_s": open_seconds, "size": size, "amplitude": amplitude, "moves": moves,
            "releases": releases, "totals": totals, "amplitude_cpu": amplitude_cpu,
            "totals_cpu": totals_cpu}


def main():
    load_before = os.getloadavg()
    from dbsplan.case import load_case
    case = load_case(CASE)
    cache = Path(tempfile.mkdtemp(prefix="bench-interactive-cache-"))
    print("bench interactive: precompute", flush=True)
    settings, units, fine, first, cached = precompute(case, cache)
    print("bench interactive: lattice resolution", flush=True)
    resolution_rows = resolution(fine)
    del fine
    print("bench interactive: live against FEM", flush=True)
    import dataclasses
    batch = case.field_settings()
    matched = dataclasses.replace(batch, near_radius=settings.near_radius,
                                  near_cell_size=settings.near_cell_size)
    fem_rows = live_against_fem(case, units, f"batch, the case's own settings (no near zone)",
                                batch, ["C1 -2.5 V"])
    # The convergence check first: the lowest stimulation's FEM at 0.71 x
    # every mesh size (accuracy "fine"), on the grid of the standard one
    # (local_grid depends on the active contacts only).
    refined = live_against_fem(case, units, f"finer FEM: the near-zone batch at {FINE_SCALE:g} x "
                               "every mesh size", matched, [FINE_STIMULATION], scale=FINE_SCALE)
    finer = {r["stimulation"]: r["fem_smooth"] for r in refined}
    fem_rows += live_against_fem(case, units, f"batch with the unit mesh's near zone "
                                 f"({settings.near_radius:g} mm, {settings.near_cell_size:g} mm cells)",
                                 matched, list(STIMULATIONS), finer=finer)
    fem_rows += refined
    print("bench interactive: window", flush=True)
    window = window_latency(cache)
    load_after = os.getloadavg()

    amp_ms = [1000 * v for v in window["amplitude"]]
    move_ms = [1000 * v for v in window["moves"]]
    release_ms = [1000 * v for v in window["releases"]]
    total_ms = [1000 * v for v in window["totals"]]
    amp_cpu_ms = [1000 * v for v in window["amplitude_cpu"]]
    total_cpu_ms = [1000 * v for v in window["totals_cpu"]]
    dice_value = min(r["dice_smooth"] for r in fem_rows if r["reference"].startswith("batch with"))
    lines = [
        "# Benchmark: the planner's live field and window",
        "",
        "`./dbsplan bench interactive` (Testing/Benchmarks/bench_interactive.py). "
        f"Machine: {os.cpu_count()} cores shared with other work; load average "
        f"{load_before[0]:.1f} before, {load_after[0]:.1f} after the run (every figure "
        "below is slowed by that load). Rendering: Mesa llvmpipe (software OpenGL) under "
        "Xvfb.",
        "",
        "## Unit fields (first session and cached start)",
        "",
        "First session timed with a 0.1 mm lattice (the resolution study's); the planner's "
        "0.2 mm lattice is every second point of it and was cached from it.",
        "",
        "| model | contacts | settings | tetrahedra | mesh s | solves s | first session s | cached start s |",
        "|---|---|---|---|---|---|---|---|",
        f"| {MODEL} | {units.number_of_contacts} | lead cells {settings.lead_cell_size} mm, "
        f"ground {settings.ground_radius:g} mm, near zone {settings.near_radius:g} mm of "
        f"{settings.near_cell_size:g} mm cells, P{settings.order}, lattice {settings.spacing} mm "
        f"± {settings.margin:g} mm | {units.cells} | {units.mesh_seconds:.1f} | "
        f"{units.solve_seconds:.1f} | {first:.1f} | {cached:.3f} |",
        "",
        "## Lattice spacing (same unit solutions, VTA at 0.2 V/mm, canonical lead)",
        "",
        "| stimulation | VTA 0.4 mm | VTA 0.2 mm | VTA 0.1 mm | 0.2 mm vs 0.1 mm | 0.4 mm vs 0.1 mm |",
        "|---|---|---|---|---|---|",
    ]
    for name, v in resolution_rows:
        lines.append(f"| {name} | {v[0.4]:.2f} | {v[0.2]:.2f} | {v[0.1]:.2f} | "
                     f"{100 * (v[0.2] / v[0.1] - 1):+.2f} % | {100 * (v[0.4] / v[0.1] - 1):+.2f} % |")
    lines += [
        "",
        "## Live field against the batch FEM of the same moved lead (homogeneous tissue)",
        "",
        "Each FEM is the batch solve of that stimulation (dbsplan.field: its own CGAL mesh in its "
        "own grounded sphere around the active contacts, P2). Both VTAs on one 0.2 mm world "
        "grid. Live |E| on the grid: LiveField.sample_grid (trilinear over the lattice's tissue "
        "points, 0 inside the lead's solid); the plain trilinear column is the earlier sampling "
        "(the lead body's zeros averaged in, points inside the lead's solid not excluded). The "
        "finer FEM checks the reference's own convergence: the last column is the Dice of the "
        "row's FEM against it.",
        "",
        "| FEM | stimulation | tetrahedra | Dice vs FEM P2 |E| | Dice, plain trilinear | "
        "Dice vs FEM cell |E| (batch mask) | VTA live mm³ | VTA FEM P2 |E| mm³ | "
        "VTA FEM cell mm³ (solver) | FEM s (mesh + solve) | live resample s | "
        "Dice FEM vs finer FEM |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in fem_rows:
        finer_dice = "" if r["dice_fem_vs_finer"] is None else f"{r['dice_fem_vs_finer']:.4f}"
        lines.append(f"| {r['reference']} | {r['stimulation']} | {r['cells']} | {r['dice_smooth']:.4f} | "
                     f"{r['dice_plain']:.4f} | {r['dice_cell']:.4f} | "
                     f"{r['vta_live']:.1f} | {r['vta_fem_smooth']:.1f} | "
                     f"{r['vta_fem_cell']:.1f} ({r['vta_fem_solver']:.1f}) | {r['fem_s']:.1f} | "
                     f"{r['sample_s']:.3f} | {finer_dice} |")
    lines += [
        "",
        f"## The window ({window['size'][0]} x {window['size'][1]}, opened in "
        f"{window['open_s']:.1f} s with the unit fields cached)",
        "",
        "Wall-clock latency of the event (what the user waits for: one frame of the whole "
        "window rendered and swapped to the X server) and, for scale under the machine's "
        "load, the CPU time the planner's process spent on it (all its threads, llvmpipe's "
        "rasteriser included; not Xvfb's).",
        "",
        "| update | n | median ms | p95 ms | median CPU ms | target ms |",
        "|---|---|---|---|---|---|",
        f"| amplitude change → frame with the new VTA | {len(amp_ms)} | {statistics.median(amp_ms):.0f} | "
        f"{percentile(amp_ms, 95):.0f} | {statistics.median(amp_cpu_ms):.0f} | ≤ 100 |",
        f"| 2 mm tip drag: last mouse move → frame with the moved VTA | {len(move_ms)} | "
        f"{statistics.median(move_ms):.0f} | {percentile(move_ms, 95):.0f} | | |",
        f"| 2 mm tip drag: release → frame with slices and trajectory views re-placed | "
        f"{len(release_ms)} | {statistics.median(release_ms):.0f} | {percentile(release_ms, 95):.0f} | | |",
        f"| 2 mm tip drag: both (headline) | {len(total_ms)} | {statistics.median(total_ms):.0f} | "
        f"{percentile(total_ms, 95):.0f} | {statistics.median(total_cpu_ms):.0f} | ≤ 1000 (aim 100) |",
        "",
        "## Against Lead-DBS FastField",
        "",
        "| | update | VTA agreement with FEM |",
        "|---|---|---|",
        f"| DBSPlan live field (this run) | amplitude {statistics.median(amp_ms):.0f} ms, move "
        f"{statistics.median(total_ms):.0f} ms (whole window rendered) | Dice {dice_value:.3f} "
        "(vs the FEM's P2 |E|, lowest of the stimulations) |",
        "| Lead-DBS FastField (Baniasadi et al., NeuroImage 2020; published, not run here) | "
        "about 200 ms | Dice about 0.9 |",
        "",
    ]
    headlines = [f"bench interactive amplitude_update_ms {statistics.median(amp_ms):.1f}",
                 f"bench interactive lead_move_update_ms {statistics.median(total_ms):.1f}",
                 f"bench interactive vta_dice_live_vs_fem {dice_value:.4f}",
                 f"bench interactive precompute_s {first:.1f}"]
    lines += ["## Headline", "", "```", *headlines, "```", ""]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "interactive.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    print("\n".join(headlines))
    shutil.rmtree(cache, ignore_errors=True)


if __name__ == "__main__":
    main()
