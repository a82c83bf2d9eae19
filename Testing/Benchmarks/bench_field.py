"""Benchmark: the finite-element field solver (vtkDBSFieldSolver).

  1. Concentric spheres, method of exact solutions on the box [1, 2]^3 mm
     (V = V0 (1/r - 1/R)/(1/a - 1/R), a = 0.5, R = 4, Dirichlet data from V on
     the box surface), Kuhn meshes of n^3 cubes: P1 and P2 under refinement,
     unknowns, assembly s, solve s (medians of repeated runs), relative L2
     and H1-seminorm (|E|) errors, observed orders.
  2. Coaxial cylinders (V = V0 ln(R/rho)/ln(R/a)) the same way.
  3. Two-layer sphere (sigma2 = sigma1 / 10 beyond r = 1 mm) on a radially
     mapped spherical wedge 0.5 <= r <= 2 mm.
  4. A 3389 lead in homogeneous 0.2 S/m brain, contact 1 at -1 V, ground on
     the surface of a 20 mm sphere around it, the other contacts insulating
     and, separately, floating: the conforming CGAL mesh graded to the
     contact edges (dbsplan.field's defaults) with every size scaled
     together, scales 2.83 ... 0.71 (DBSPLAN_BENCH_FIELD_FULL=1: on to 0.5,
     1.06 M unknowns, about 3.5 GB) and 1.19 (for the time to 1 % only), P2,
     AMG-preconditioned CG, each level in its own process (seconds, peak
     memory, load): impedance and VTA under refinement; the reference
     (Richardson with the observed rate over the three finest levels of the
     full study, stored in field_reference.json); the standard level and its
     error estimate (what a case shows) and whether it contains the
     reference; what each CGAL optimiser buys (scales 2 and 1).
  5. Peer: OSS-DBS v2 (PyPI ossdbs, ~1.7 GB with NGSolve/netgen, pip-installed
     into the benchmark venv) on the same case with its own mesh, one process
     per run (field_ossdbs_worker.py), right after our study, h halved until
     it is within 1 % of the reference. time_ratio_vs_peer: our time to reach
     1 % of the one reference over OSS-DBS's time to reach 1 % of it (the
     cheapest single level of each within 1 %; also with 1 % of the whole
     error bar). If it cannot be installed or run, the error is in field.md
     and the ratio is nan.

Writes Documentation/Benchmarks/field.md and field.png (error against run
time) and ends with `bench field <metric> <value>` lines.
"""
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv-field"
PEERS = ["matplotlib"]
PEER_CODE = "ossdbs"  # installed separately: a failure leaves the peer's figures nan
OUT = ROOT / "Documentation" / "Benchmarks"


def ensure_venv():
    """Re-runs this script inside the benchmark venv, creating it if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        print(f"bench: creating {VENV} ({', '.join(PEERS)})", flush=True)
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)],
                       check=True)
    modules = ", ".join(p.split("<")[0].split("=")[0] for p in PEERS)
    if subprocess.run([str(python), "-c", f"import {modules}"], capture_output=True).returncode:
        subprocess.run([str(python), "-m", "pip", "install", "-q", *PEERS], check=True)
    if subprocess.run([str(python), "-c", f"import {PEER_CODE}"], capture_output=True).returncode:
        print(f"bench: installing {PEER_CODE} into {VENV} (about 1.7 GB)", flush=True)
        result = subprocess.run([str(python), "-m", "pip", "install", "-q", PEER_CODE])
        if result.returncode:
            print(f"bench: pip install {PEER_CODE} failed (exit {result.returncode}); "
                  "the peer's figures will be nan", flush=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402

import dbsplan  # noqa: E402
from dbsplan.vtkDBSTestingSupport import vtkDBSAnalyticPotential, vtkDBSVoxelTetraMesher  # noqa: E402  (test-only classes, build tree only)
from dbsplan import leads as leadmodule  # noqa: E402


def box_mesh(n, h, origin, labels=None):
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(h, h, h)
    image.SetOrigin(*(np.asarray(origin) + 0.5 * h))
    values = np.ones(n ** 3, np.int32) if labels is None else labels.astype(np.int32).ravel()
    image.GetPointData().SetScalars(numpy_to_vtk(values, deep=True))
    mesher = vtkDBSVoxelTetraMesher()
    mesher.SetInputData(image)
    mesher.Update()
    return mesher.GetOutput()


def wedge_mesh(n, a, b, outer):
    u = (np.arange(n) + 0.5) / n
    r = a + u * (outer - a)
    labels = np.broadcast_to(np.where(r < b, 1, 2)[None, None, :], (n, n, n))  # x fastest
    mesh = box_mesh(n, 1.0 / n, (0, 0, 0), labels)
    p = vtk_to_numpy(mesh.GetPoints().GetData())
    rr = a + p[:, 0] * (outer - a)
    t = 0.6 + 0.8 * p[:, 1]
    f = 0.2 + 0.8 * p[:, 2]
    p[:, :] = np.stack([rr * np.sin(t) * np.cos(f), rr * np.sin(t) * np.sin(f), rr * np.cos(t)], 1)
    mesh.GetPoints().Modified()
    return mesh


def solve_exact(mesh, order, exact, sigmas, repeats):
    times = []
    for _ in range(repeats):
        solver = dbsplan.vtkDBSFieldSolver()
        solver.SetInputData(mesh)
        solver.SetOrder(order)
        for label, sigma in sigmas.items():
            solver.SetLabelConductivity(label, sigma)
        solver.SetBoundaryPotentialFunction(exact)
        solver.SetTolerance(1e-11)
        solver.Update()
        times.append((solver.GetAssemblySeconds(), solver.GetSolveSeconds()))
    norms = [0.0] * 4
    solver.ComputeErrorNorms(exact, norms)
    return dict(unknowns=solver.GetNumberOfUnknowns(), cells=mesh.GetNumberOfCells(),
                assembly=statistics.median(t[0] for t in times),
                solve=statistics.median(t[1] for t in times),
                iterations=solver.GetNumberOfIterations(), l2=norms[0] / norms[1],
                h1=norms[2] / norms[3])


def convergence(name, exact, meshes, sigmas):
    rows = []
    for order, levels in ((1, meshes[1]), (2, meshes[2])):
        previous = None
        for n, make in levels:
            mesh = make(n)
            r = solve_exact(mesh, order, exact, sigmas, 3 if mesh.GetNumberOfCells() < 2e5 else 1)
            r.update(order=order, n=n)
            if previous:
                r["l2_order"] = np.log2(previous["l2"] / r["l2"])
                r["h1_order"] = np.log2(previous["h1"] / r["h1"])
            rows.append(r)
            previous = r
            print(f"bench: {name} P{order} n={n}: {r['unknowns']} unknowns, "
                  f"{r['assembly']:.3f}+{r['solve']:.3f} s, L2 {r['l2']:.3e}, H1 {r['h1']:.3e}",
                  flush=True)
    return rows


def table(rows):
    lines = ["| element | n | cells | unknowns | assembly s | solve s | CG its | rel. L2 | L2 order "
             "| rel. H1 (|E|) | H1 order |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| P{r['order']} | {r['n']} | {r['cells']} | {r['unknowns']} | "
                     f"{r['assembly']:.3f} | {r['solve']:.3f} | {r['iterations']} | {r['l2']:.2e} | "
                     f"{r.get('l2_order', float('nan')):.2f} | {r['h1']:.2e} | "
                     f"{r.get('h1_order', float('nan')):.2f} |")
    return "\n".join(lines)


#: Our levels: the scale of every mesh size of dbsplan.field's defaults
#: (edges 0.05 mm graded by 0.25 mm/mm, lead 0.3 mm, tissue 2 mm; see
#: FieldOptions), coarse to fine in steps of sqrt(2). "standard" (what a
#: case solves by default) is 1.0. The default run stops at 0.71; with
#: DBSPLAN_BENCH_FIELD_FULL=1 the study goes on to the levels past 1 M
#: unknowns, and its reference (Richardson over the three finest) is stored
#: in field_reference.json for the default runs.
FULL = os.environ.get("DBSPLAN_BENCH_FIELD_FULL", "") not in ("", "0")
LEAD_SCALES = (2.83, 2.0, 1.41, 1.0, 0.71) + ((0.5,) if FULL else ())
#: Levels between the sqrt(2) sequence, only for the time to 1 % (not in the
#: Richardson sequences).
EXTRA_SCALES = (1.19,)
STANDARD = 1.0  # dbsplan.field.ACCURACY_SCALES["standard"]
#: Our linear solver on every level: hypre BoomerAMG-preconditioned CG
#: (field.linear_solver "amg"; iterations nearly flat in the unknowns,
#: Documentation/Scale.md), the choice that makes the 1 M-unknown levels
#: affordable; DBSPLAN_BENCH_FIELD_SOLVER=ic|amg|petsc overrides it.
LINEAR_SOLVER = os.environ.get("DBSPLAN_BENCH_FIELD_SOLVER", "amg")
#: OSS-DBS contact maxh, global maxh (mm), coarse to fine; per neighbour
#: mode the peer is refined until it is within 1 % of our reference (the
#: last one only if the previous are not).
PEER_LEVELS = ((0.5, 4.0), (0.25, 4.0), (0.125, 4.0), (0.0625, 4.0))
#: Every row as it is measured (partial results survive a stopped run).
ROW_LOG = BUILD / "bench-field-rows.jsonl"
GROUND_RADIUS = 20.0
REFERENCE = OUT / "field_reference.json"
FAILED = []  # levels that did not run (named in field.md)


def bench_lead():
    from dbsplan.case import Lead, Contact
    return leadmodule.vtk_lead(Lead(name="bench", model="Medtronic 3389", target=(0.0, 0.0, 0.0),
                                    entry=(0.0, 0.0, 60.0), rotation_deg=0.0,
                                    contacts=[Contact(1, "cathode", -1.0, "V")]))


def run_level(args):
    """One level in this process (the child of lead_level): one mesh at
    `scale` (criteria on top), P2 with the other contacts insulating and
    floating; one JSON line per mode with seconds and peak memory."""
    import resource
    from dbsplan import field
    from dbsplan.case import FieldOptions
    lead = bench_lead()
    options = FieldOptions(ground_radius=GROUND_RADIUS, error_estimate=False)
    load = os.getloadavg()[0]
    started = time.monotonic()
    mesh, _ = field.mesh_lead(lead, options, scale=args["scale"],
                              criteria=args.get("criteria") or {})
    mesh_s = time.monotonic() - started
    for inactive in args.get("inactive", ("insulating", "floating")):
        started = time.monotonic()
        r = field.solve_lead(lead, FieldOptions(ground_radius=GROUND_RADIUS, error_estimate=False,
                                                inactive=inactive, order=args.get("order", 2),
                                                linear_solver=args.get("solver", LINEAR_SOLVER)),
                             mesh=mesh)
        (contact,) = r.contacts
        print(json.dumps(dict(scale=args["scale"], inactive=inactive, order=args.get("order", 2),
                              cells=r.cells, unknowns=r.unknowns, mesh_s=mesh_s,
                              solve_s=time.monotonic() - started, iterations=r.iterations,
                              impedance=contact.impedance_ohm, vta=r.vta_mm3,
                              solver=args.get("solver", LINEAR_SOLVER),
                              load=(load + os.getloadavg()[0]) / 2,
                              rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)),
              flush=True)


def log_row(row):
    ROW_LOG.parent.mkdir(parents=True, exist_ok=True)
    with ROW_LOG.open("a") as f:
        f.write(json.dumps(row) + "\n")


#: Levels below this many cells are run REPEATS times (median seconds).
REPEAT_BELOW, REPEATS = 2e5, 3


def lead_level(scale, criteria=None, label="", order=2, inactive=("insulating", "floating"),
               extra=False, repeats=REPEATS):
    """One of our levels in its own process (clean timing and peak memory):
    rows for the insulating and floating neighbours; levels below
    REPEAT_BELOW cells run REPEATS times (median seconds; the mesher is
    deterministic, so the values must agree)."""
    args = dict(scale=scale, criteria=criteria or {}, order=order, inactive=list(inactive))
    runs = []
    while True:
        result = subprocess.run([sys.executable, __file__, "--level", json.dumps(args)],
                                capture_output=True, text=True)
        if result.returncode:
            # (e.g. out of memory on the shared machine): reported, not fatal.
            print(f"bench: our level {scale} failed (exit {result.returncode}): "
                  f"{result.stderr.strip()[-400:]}", flush=True)
            FAILED.append(f"scale {scale}{' ' + label if label else ''}: exit "
                          f"{result.returncode}")
            return []
        runs.append([json.loads(line) for line in result.stdout.strip().splitlines()])
        if len(runs) >= repeats or runs[0][0]["cells"] >= REPEAT_BELOW:
            break
    rows = []
    for k, r in enumerate(runs[-1]):
        same = [run[k] for run in runs]
        if len({(x["cells"], round(x["impedance"], 9)) for x in same}) > 1:
            print(f"bench: scale {scale}: the repeated runs differ "
                  f"({[x['impedance'] for x in same]})", flush=True)
        r["mesh_s"] = statistics.median(x["mesh_s"] for x in same)
        r["solve_s"] = statistics.median(x["solve_s"] for x in same)
        r["rss_mb"] = max(x["rss_mb"] for x in same)
        r["load"] = statistics.mean(x["load"] for x in same)
        r.update(code="DBSPlan", level=scale, variant=label, seconds=r["mesh_s"] + r["solve_s"],
                 extra=extra, repeats=len(same))
        rows.append(r)
        log_row(r)
        print(f"bench: 3389 ours scale {scale}{' ' + label if label else ''} {r['inactive']} "
              f"P{order}: {r['cells']} cells, {r['unknowns']} unknowns, mesh {r['mesh_s']:.1f} s "
              f"+ solve {r['solve_s']:.1f} s (median of {len(same)}), {r['iterations']} CG "
              f"its, Z {r['impedance']:.2f} ohm, VTA {r['vta']:.3f} mm^3, peak "
              f"{r['rss_mb']:.0f} MB", flush=True)
    return rows


PEER_LOG = BUILD / "bench-field-ossdbs"


def peer_case(contact_h, max_h, inactive, repeats):
    """OSS-DBS v2 on the same case in its own process (field_ossdbs_worker.py);
    None with the reason when it cannot run."""
    import json
    worker = Path(__file__).with_name("field_ossdbs_worker.py")
    runs = []
    load = os.getloadavg()[0]
    for k in range(repeats):
        workdir = PEER_LOG / f"h{contact_h}-{inactive}-{k}"
        args = dict(contact_h=contact_h, max_h=max_h, order=2, inactive=inactive,
                    radius=GROUND_RADIUS, workdir=str(workdir))
        result = subprocess.run([sys.executable, str(worker), json.dumps(args)],
                                capture_output=True, text=True, timeout=900)
        PEER_LOG.mkdir(parents=True, exist_ok=True)
        (PEER_LOG / f"h{contact_h}-{inactive}-{k}.log").write_text(result.stderr)
        if result.returncode != 0:
            lines = [line for line in result.stderr.strip().splitlines() if line.strip()]
            return None, lines[-1] if lines else f"exit code {result.returncode}"
        runs.append(json.loads(result.stdout.strip().splitlines()[-1]))
    r = runs[-1]
    row = dict(code="OSS-DBS", level=contact_h, inactive=inactive, order=2, cells=r["elements"],
               unknowns=r["dof"], seconds=statistics.median(x["seconds"] for x in runs),
               solve_s=statistics.median(x["timings"].get("ComputeSolution", [float("nan")])[0]
                                         for x in runs),
               iterations=float("nan"), impedance=r["impedance"], vta=r["vta"],
               load=(load + os.getloadavg()[0]) / 2)
    row["mesh_s"] = row["seconds"] - row["solve_s"]
    log_row(row)
    print(f"bench: 3389 OSS-DBS h={contact_h} {inactive}: {r['elements']} cells, {r['dof']} DOF, "
          f"{row['seconds']:.1f} s (solve {row['solve_s']:.2f} s), Z {r['impedance']:.1f} ohm, "
          f"VTA {r['vta']:.2f} mm^3", flush=True)
    return row, None


def estimate(rows, key="impedance"):
    """Richardson (dbsplan.field.richardson, observed rate) over the three
    finest rows (sizes in the ratio sqrt(2))."""
    from dbsplan.field import richardson
    return richardson([r[key] for r in rows], math.sqrt(2.0))


def within(value, reference, tolerance=0.01, bar=0.0):
    """Whether `value` is within `tolerance` of the reference, and with `bar`
    > 0 of every reference value in [reference - bar, reference + bar]."""
    return max(abs(value / (reference - bar) - 1),
               abs(value / (reference + bar) - 1)) <= tolerance


def first_within(rows, reference, tolerance=0.01, bar=0.0):
    """The cheapest row within `tolerance` of the reference impedance (of
    every value inside its error bar `bar`), or None."""
    ok = [r for r in rows if within(r["impedance"], reference, tolerance, bar)]
    return min(ok, key=lambda r: r["seconds"]) if ok else None


def load_reference():
    if REFERENCE.exists():
        return json.loads(REFERENCE.read_text())
    return None


def make_reference(study):
    """The reference of both codes: Richardson over our three finest levels
    (each neighbour mode), with its error bar."""
    ref = {"levels": [s for s in LEAD_SCALES], "date": time.strftime("%Y-%m-%d %H:%M UTC",
                                                                     time.gmtime())}
    for inactive in ("insulating", "floating"):
        rows = [r for r in study if r["inactive"] == inactive]
        z, v = estimate(rows), estimate(rows, "vta")
        finest = rows[-1]
        ref[inactive] = dict(impedance=z.limit if math.isfinite(z.limit) else z.value,
                             impedance_error=z.error, rate=z.rate, finest=finest["impedance"],
                             finest_unknowns=finest["unknowns"], finest_scale=finest["level"],
                             finest_rss_mb=finest["rss_mb"],
                             vta=v.limit if math.isfinite(v.limit) else v.value,
                             vta_error=v.error, vta_rate=v.rate)
    return ref


def pct(value, reference):
    return f"{100 * (value / reference - 1):+.2f} %"


def lead_tables(study, optimisers, peers, peer_error, reference, ref_source):
    """The 3389 sections of field.md and the headline values."""
    sequence = [r for r in study if not r.get("extra")]
    lines = ["## 3389 lead, contact 1 at -1 V, 0.2 S/m, ground on a 20 mm sphere", "",
             "Our mesh: vtkDBSTetraMesher (CGAL Mesh_3) of a 20 mm sphere of tissue around "
             "contact 1 with the lead as exact geometry (contact edges protected), every size "
             "graded to the contact edges: s(d) = 0.05 mm + 0.25 d (d the distance to the nearest "
             "contact edge), lead cells ≤ 0.3 mm, tissue ≤ 2 mm and the sphere's facets ≤ 2 mm "
             "(dbsplan.field's defaults), all times the level's scale, so that edges, grading, "
             "lead, tissue and the far boundary refine together; no perturbation or exudation "
             "(the optimiser table below). Scale 1 is the `standard` accuracy a case solves "
             "with. One mesh per level serves both neighbour conditions; P2; linear solver "
             f"`{LINEAR_SOLVER}` (field.linear_solver; CG tolerance the solver's default). Each "
             "level runs in its own process (peak resident memory of that process: mesh + "
             "solve). Seconds: mesh + assembly + solve + VTA on the shared machine, medians of "
             f"{REPEATS} runs below {REPEAT_BELOW:.0e} cells, single runs above; "
             "load: the 1-minute load average during the level. VTA: the volume where the P2 "
             "|E| ≥ 0.2 V/mm, integrated inside the cells (vtkDBSFieldSolver VTASubdivision 4). "
             "Scale 1.19 (marked *) lies between the √2 levels and serves only the time to 1 %.",
             "",
             "| scale | other contacts | cells | unknowns | mesh s | solve s | CG its | peak MB "
             "| load | impedance (Ω) | vs reference | VTA (mm³) | vs reference |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(study, key=lambda r: (r["inactive"] != "insulating", -r["level"])):
        ref = reference[r["inactive"]]
        lines.append(f"| {r['level']}{'*' if r.get('extra') else ''} | {r['inactive']} | "
                     f"{r['cells']} | {r['unknowns']} | {r['mesh_s']:.1f} | {r['solve_s']:.1f} | "
                     f"{r['iterations']} | {r['rss_mb']:.0f} | {r.get('load', float('nan')):.1f} | "
                     f"{r['impedance']:.2f} | {pct(r['impedance'], ref['impedance'])} | "
                     f"{r['vta']:.3f} | {pct(r['vta'], ref['vta'])} |")
    lines += ["", "The values do not depend on the linear solver beyond its tolerance: the "
              "previous study of the same meshes with incomplete Cholesky gave the same "
              "impedances and VTAs to the printed digits at scales 2.83 … 0.71 (the case's "
              "default `linear_solver` is still `ic`)."]
    lines += ["", f"**Reference** ({ref_source}): Richardson extrapolation with the rate observed "
              "on our three finest levels (capped at dbsplan.field.MAX_RATE = 2 per √2 step); "
              "the error bar is Roache's GCI (1.25 × the extrapolated correction).", "",
              "| other contacts | reference impedance (Ω) | ± | observed rate (per √2) | finest "
              "level | VTA (mm³) | ± | VTA rate |", "|---|---|---|---|---|---|---|---|"]
    for inactive in ("insulating", "floating"):
        ref = reference[inactive]
        lines.append(f"| {inactive} | {ref['impedance']:.1f} | {ref['impedance_error']:.1f} | "
                     f"{ref['rate']:.2f} | {ref['finest']:.2f} Ω at scale {ref['finest_scale']}, "
                     f"{ref['finest_unknowns']} unknowns, {ref['finest_rss_mb']:.0f} MB | "
                     f"{ref['vta']:.2f} | {ref['vta_error']:.2f} | {ref['vta_rate']:.2f} |")
    lines.append("")
    for inactive in ("insulating", "floating"):
        rows = [r for r in sequence if r["inactive"] == inactive][-3:]
        if len(rows) == 3:
            spread = max(r["vta"] for r in rows) / min(r["vta"] for r in rows) - 1
            lines.append(f"- VTA {inactive}, finest three levels (scales "
                         f"{', '.join(str(r['level']) for r in rows)}): "
                         f"{', '.join(format(r['vta'], '.3f') for r in rows)} mm³, "
                         f"spread {100 * spread:.2f} % "
                         f"({'within' if spread <= 0.01 else 'NOT within'} 1 %).")
    # What a user is shown at the default accuracy: the standard level and
    # its three-level estimate (the levels 2, 1.41, 1 of the study).
    shown, errors = {}, []
    lines += ["", "**At the default accuracy** (`standard`, with the error estimate a case "
              "reports: the levels 2, 1.41 and 1 — what `dbsplan.field.solve_lead` computes, "
              "same meshes): the value shown, its estimated error, the true error against the "
              "reference, whether the interval shown (value ± estimate) contains the reference, "
              "the cost of all three levels.", "",
              "| other contacts | impedance shown (Ω) | ± estimate | vs reference | contains "
              "reference | VTA shown (mm³) | ± | vs reference | contains reference | "
              "s (3 levels) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for inactive in ("insulating", "floating"):
        rows = [r for r in sequence if r["inactive"] == inactive and r["level"] >= STANDARD]
        z, v = estimate(rows), estimate(rows, "vta")
        ref = reference[inactive]
        shown[inactive] = z
        errors.append(z.error / z.value)
        z_in = abs(z.value - ref["impedance"]) <= z.error
        v_in = abs(v.value - ref["vta"]) <= v.error
        lines.append(f"| {inactive} | {z.value:.1f} | {z.error:.1f} ({100 * z.error / z.value:.2f} "
                     f"%) | {pct(z.value, ref['impedance'])} | {'yes' if z_in else 'NO'} | "
                     f"{v.value:.2f} | {v.error:.2f} | {pct(v.value, ref['vta'])} | "
                     f"{'yes' if v_in else 'NO'} | {sum(r['seconds'] for r in rows[-3:]):.1f} |")
    lines.append("")
    if optimisers:
        lines += ["## What CGAL's optimisers buy in field accuracy", "",
                  "The same graded mesh (scale 2, and the standard scale 1) with each "
                  "optimiser (each limited to 60 s of CGAL time); change of the impedance and "
                  "VTA against no optimiser at the same scale, and the error against the "
                  "reference, P2 insulating, single runs.", "",
                  "| scale | optimisers | cells | mesh s | solve s | CG its | load | impedance (Ω) "
                  "| change | vs reference | VTA (mm³) | change |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        z = reference["insulating"]["impedance"]
        for r in optimisers:
            base = next((b for b in optimisers if b["variant"] == "none"
                         and b["level"] == r["level"]), None)
            lines.append(f"| {r['level']} | {r['variant']} | {r['cells']} | {r['mesh_s']:.1f} | "
                         f"{r['solve_s']:.1f} | {r['iterations']} | "
                         f"{r.get('load', float('nan')):.1f} | {r['impedance']:.2f} | "
                         f"{pct(r['impedance'], base['impedance']) if base else '—'} | "
                         f"{pct(r['impedance'], z)} | {r['vta']:.3f} | "
                         f"{pct(r['vta'], base['vta']) if base else '—'} |")
        lines.append("")
    lines += ["## OSS-DBS v2 on the same case, against the same reference", "",
              "OSS-DBS v2: its own netgen mesh of the same geometry (Medtronic3389, tip at the "
              "origin, BrainRegion Sphere of radius 20 mm around (0, 0, 4.25), BrainSurface "
              "active at 0 V, a constant 0.2 S/m for every material), curved order-2 elements, "
              "its default FEM order 2, h = MaxMeshSize on the contact faces (edges h/2), global "
              "maxh 4 mm; CG with BDDC (insulating) or its `local` preconditioner (floating). "
              "Seconds: its whole `main_run` in its own process, without the imports (median of 3 "
              "runs for h ≥ 0.25 mm, single runs below). Run right "
              "after our study; each mode is refined (h halved) until it is within 1 % of our "
              "reference.", ""]
    if peer_error:
        lines += [f"OSS-DBS could not be run here: `{peer_error}` (log under "
                  f"{PEER_LOG}), so time_ratio_vs_peer is nan.", ""]
    lines += ["| h (mm) | other contacts | cells | DOF | s | load | impedance (Ω) | vs our "
              "reference | VTA (mm³) | vs our reference |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in peers:
        ref = reference[r["inactive"]]
        lines.append(f"| {r['level']} | {r['inactive']} | {r['cells']} | {r['unknowns']} | "
                     f"{r['seconds']:.1f} | {r.get('load', float('nan')):.1f} | "
                     f"{r['impedance']:.2f} | {pct(r['impedance'], ref['impedance'])} | "
                     f"{r['vta']:.2f} | {pct(r['vta'], ref['vta'])} |")
    lines += ["", "## Time to 1 % of the reference", "",
              "For each code the cheapest single level whose impedance is within 1 % of the one "
              "reference above (ours: one mesh + solve, without the error estimate's extra "
              "levels). Where a code has no such level its most accurate one is used and the "
              "ratio is a bound (≤: OSS-DBS would need more time; ≥: we would). The second "
              "criterion asks for 1 % of every value inside the reference's error bar (a level "
              "that is within 1 % only by less than the bar does not count).", "",
              "| criterion | other contacts | ours | OSS-DBS | ratio |", "|---|---|---|---|---|"]
    ratios, robust = [], []
    for name, use_bar, out in (("1 % of the reference", False, ratios),
                               ("1 % of the whole error bar", True, robust)):
        for inactive in ("insulating", "floating"):
            z = reference[inactive]["impedance"]
            bar = reference[inactive]["impedance_error"] if use_bar else 0.0
            mine = [r for r in study if r["inactive"] == inactive]
            theirs = [r for r in peers if r["inactive"] == inactive]
            a, b = first_within(mine, z, 0.01, bar), first_within(theirs, z, 0.01, bar)
            bound = ""
            if a is None and mine:
                a, bound = min(mine, key=lambda r: abs(r["impedance"] / z - 1)), "≥ "
            if b is None and theirs:
                b, bound = min(theirs, key=lambda r: abs(r["impedance"] / z - 1)), "≤ "
            if a is None or b is None:
                lines.append(f"| {name} | {inactive} | — | — | nan |")
                out.append(float("nan"))
                continue
            ratio = a["seconds"] / b["seconds"]
            out.append(ratio)
            lines.append(f"| {name} | {inactive} | scale {a['level']}, {a['unknowns']} unknowns, "
                         f"{a['seconds']:.1f} s ({a['mesh_s']:.1f} mesh + {a['solve_s']:.1f} "
                         f"solve), {a['impedance']:.1f} Ω ({pct(a['impedance'], z)}), load "
                         f"{a.get('load', float('nan')):.1f} | h {b['level']}, {b['unknowns']} "
                         f"DOF, {b['seconds']:.1f} s, {b['impedance']:.1f} Ω "
                         f"({pct(b['impedance'], z)}), load {b.get('load', float('nan')):.1f} | "
                         f"{bound}{ratio:.3f} |")
    lines.append("")
    if FAILED:
        lines += ["Levels that did not run: " + "; ".join(FAILED) + ".", ""]
    lines += ["The heterogeneous comparison (patient tissue, OSS-DBS on the same label map) is "
              "in [tissue.md](tissue.md).", ""]
    finite = lambda xs: max(xs) if xs and all(math.isfinite(x) for x in xs) else float("nan")  # noqa: E731
    return lines, dict(shown=shown, error=max(errors), ratio=finite(ratios),
                       robust_ratio=finite(robust))


def main():
    started = time.monotonic()
    load_start = os.getloadavg()
    if ROW_LOG.exists():
        ROW_LOG.unlink()
    # The 3389 study first, then OSS-DBS right after it (the same minutes),
    # then the optimisers and the analytic cases.
    study = []
    for scale in LEAD_SCALES:
        study += lead_level(scale)
    for scale in EXTRA_SCALES:
        study += lead_level(scale, extra=True)
    sequence = [r for r in study if not r["extra"]]
    if FULL:
        reference, ref_source = make_reference(sequence), "this run"
        REFERENCE.write_text(json.dumps(reference, indent=1) + "\n")
    else:
        reference = load_reference()
        ref_source = (f"the full study of {reference['date']}, field_reference.json"
                      if reference else "this run's finest levels (no stored full study)")
        reference = reference or make_reference(sequence)
    peer_rows, peer_error = [], None
    for inactive in ("insulating", "floating"):
        z, bar = reference[inactive]["impedance"], reference[inactive]["impedance_error"]
        for contact_h, max_h in PEER_LEVELS:
            if peer_error:
                break
            row, peer_error = peer_case(contact_h, max_h, inactive, 3 if contact_h >= 0.25 else 1)
            if row:
                peer_rows.append(row)
                if within(row["impedance"], z, 0.01, bar):
                    break  # within 1 % of the whole reference interval: no finer level needed
    if peer_error:
        print(f"bench: OSS-DBS failed: {peer_error}", flush=True)
    optimisers = []
    for scale, variants in ((2.0, ("none", "perturb", "exude", "perturb + exude", "odt",
                                   "lloyd")),
                            (1.0, ("none", "perturb", "exude"))):
        for label in variants:
            criteria = {"none": {}, "perturb": {"Perturb": True}, "exude": {"Exude": True},
                        "perturb + exude": {"Perturb": True, "Exude": True},
                        "odt": {"Odt": True}, "lloyd": {"Lloyd": True}}[label]
            optimisers += lead_level(scale, {**criteria, "OptimiserTimeLimit": 60.0}, label,
                                     inactive=("insulating",), repeats=1)
    spheres = vtkDBSAnalyticPotential()
    spheres.SetInnerRadius(0.5)
    spheres.SetOuterRadius(4.0)
    box = lambda origin: (lambda n: box_mesh(n, 1.0 / n, origin))  # noqa: E731
    sphere_rows = convergence("spheres", spheres,
                              {1: [(n, box((1, 1, 1))) for n in (4, 8, 16, 32)],
                               2: [(n, box((1, 1, 1))) for n in (2, 4, 8, 16)]}, {1: 0.2})
    cylinders = vtkDBSAnalyticPotential()
    cylinders.SetKind(vtkDBSAnalyticPotential.CoaxialCylinders)
    cylinders.SetInnerRadius(0.5)
    cylinders.SetOuterRadius(4.0)
    cylinder_rows = convergence("cylinders", cylinders,
                                {1: [(n, box((1, 0.5, 0))) for n in (4, 8, 16, 32)],
                                 2: [(n, box((1, 0.5, 0))) for n in (2, 4, 8, 16)]}, {1: 0.2})
    layered = vtkDBSAnalyticPotential()
    layered.SetKind(vtkDBSAnalyticPotential.TwoLayerSphere)
    layered.SetInnerRadius(0.5)
    layered.SetInterfaceRadius(1.0)
    layered.SetOuterRadius(2.0)
    layered.SetInnerConductivity(0.2)
    layered.SetOuterConductivity(0.02)
    wedge = lambda n: wedge_mesh(n, 0.5, 1.0, 2.0)  # noqa: E731
    layer_rows = convergence("two-layer", layered,
                             {1: [(n, wedge) for n in (6, 12, 24)], 2: [(n, wedge) for n in (6, 12, 24)]},
                             {1: 0.2, 2: 0.02})

    p1 = [r for r in sphere_rows if r["order"] == 1]
    p2 = [r for r in sphere_rows if r["order"] == 2]
    p1_order = p1[-1]["l2_order"]
    p2_error = p2[-1]["l2"]

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12.0, 4.4))
    for code, rows, colour in (("DBSPlan P2 (graded)", study, "tab:red"),
                               ("OSS-DBS P2", peer_rows, "tab:green")):
        for inactive, style in (("insulating", "-"), ("floating", "--")):
            rs = sorted((r for r in rows if r["inactive"] == inactive),
                        key=lambda r: -r["level"])
            if rs:
                z = reference[inactive]["impedance"]
                bx.loglog([r["seconds"] for r in rs],
                          [max(abs(r["impedance"] / z - 1), 1e-5) for r in rs], style,
                          marker="o", color=colour, label=f"{code} {inactive}")
    bx.axhline(0.01, color="grey", lw=0.8)
    bx.set_xlabel("mesh + solve, s")
    bx.set_ylabel("|impedance / reference - 1|")
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=8)
    bx.set_title("3389, contact 1 at -1 V, 20 mm sphere: error against run time", fontsize=10)
    for rows, label, style in ((sphere_rows, "spheres", "-"), (cylinder_rows, "cylinders", "--"),
                               (layer_rows, "two-layer", ":")):
        for order, colour in ((1, "tab:blue"), (2, "tab:red")):
            rs = [r for r in rows if r["order"] == order]
            ax.loglog([r["assembly"] + r["solve"] for r in rs], [r["l2"] for r in rs], style,
                      marker="o", color=colour, label=f"P{order} {label}")
    ax.set_xlabel("assembly + solve, s (median)")
    ax.set_ylabel("relative L2 error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("vtkDBSFieldSolver: error against run time")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "field.png", dpi=110)

    comparison, head = lead_tables(study, optimisers, peer_rows, peer_error, reference, ref_source)
    load = os.getloadavg()
    doc = [
        "# Benchmark: field solver", "",
        f"Generated by `./dbsplan bench field` ({os.cpu_count()} cores, shared with other "
        f"engineers: load average (1 / 5 / 15 min) {load_start[0]:.1f} / {load_start[1]:.1f} / "
        f"{load_start[2]:.1f} at the start, {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} at "
        f"the end; "
        f"{time.monotonic() - started:.0f} s; {'full study' if FULL else 'default run'}: "
        "`DBSPLAN_BENCH_FIELD_FULL=1 ./dbsplan bench field` adds the levels past 1 M unknowns "
        "and OSS-DBS's finest, and stores the reference). Analytic cases: structured Kuhn tetrahedra "
        "(vtkDBSVoxelTetraMesher; six per cube; nested uniform refinement with a known h, which "
        "the observed orders need), the wedge radially mapped in numpy. "
        "Method of exact solutions: Dirichlet data from the closed form on the whole boundary. "
        "Times are medians of 3 runs below 2e5 cells, single runs above. CG tolerance 1e-11.", "",
        "## Concentric spheres (box [1,2]^3 mm, a = 0.5, R = 4)", "", table(sphere_rows), "",
        "## Coaxial cylinders (box [1,2]x[0.5,1.5]x[0,1] mm)", "", table(cylinder_rows), "",
        "## Two-layer sphere (σ 0.2 | 0.02 S/m at r = 1 mm; wedge 0.5 <= r <= 2 mm)", "",
        table(layer_rows), "",
        "The interface is a polyhedral approximation of the sphere, so P2 is limited to "
        "second order here (geometry error), as the class documentation says.", "",
        "## Error against run time", "", "![error against run time](field.png)", "",
    ] + comparison + [
        "## Headline", "",
        f"- p1_l2_order {p1_order:.3f} (spheres, last refinement)",
        f"- p2_l2_error_spheres {p2_error:.3e} (P2, n = {p2[-1]['n']})",
        f"- impedance_3389_insulating_ohm {head['shown']['insulating'].value:.1f} "
        "(the standard accuracy, what a case shows)",
        f"- impedance_3389_floating_ohm {head['shown']['floating'].value:.1f}",
        f"- impedance_error_estimate {head['error']:.4f} (relative, the larger of the two modes)",
        f"- time_ratio_vs_peer {head['ratio']:.3f} (ours / OSS-DBS to 1 % of one reference, "
        "the larger of the two modes; within 1 % of the whole error bar: "
        f"{head['robust_ratio']:.3f})",
        f"- impedance_3389_reference_ohm {reference['insulating']['impedance']:.1f} ± "
        f"{reference['insulating']['impedance_error']:.1f} insulating, "
        f"{reference['floating']['impedance']:.1f} ± {reference['floating']['impedance_error']:.1f}"
        " floating (not a headline of the issue)",
        f"- vta_3389_reference_mm3 {reference['insulating']['vta']:.2f} ± "
        f"{reference['insulating']['vta_error']:.2f} insulating, "
        f"{reference['floating']['vta']:.2f} ± {reference['floating']['vta_error']:.2f} floating",
        ""]
    (OUT / "field.md").write_text("\n".join(doc))
    print(f"bench field p1_l2_order {p1_order:.3f}")
    print(f"bench field p2_l2_error_spheres {p2_error:.3e}")
    print(f"bench field impedance_3389_insulating_ohm {head['shown']['insulating'].value:.1f}")
    print(f"bench field impedance_3389_floating_ohm {head['shown']['floating'].value:.1f}")
    print(f"bench field impedance_error_estimate {head['error']:.4f}")
    print(f"bench field time_ratio_vs_peer {head['ratio']:.3f}")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--level":
        run_level(json.loads(sys.argv[2]))
    else:
        main()
