# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: the linear solvers on the product's own field meshes (issue 15 (e)).

The 3389 case of bench_field.py (contact 1 at -1 V, ground on a 20 mm sphere):
the CGAL mesh graded to the contact edges with dbsplan.field's defaults (no
perturbation or exudation, so its slivers stay), every size times the level's
scale (2, 1.41, 1.19, 1 and 0.71; DBSPLAN_BENCH_SOLVER_FULL=1 adds 0.5, about
1.06 M unknowns), P2. Each level runs in its own process: one mesh, then
three problems on it, each solved by incomplete Cholesky ("ic") and by the
hypre BoomerAMG back end ("amg"):

  - insulating: 0.2 S/m, the other contacts insulating (field.md's case);
  - floating: the same with the other contacts floating (one unknown each,
    a dense row);
  - encapsulation: white matter 0.059 S/m with a 0.2 mm encapsulation layer
    at 0.05 S/m around the lead (gabriel1996_130hz.json, tissue.md's
    contrast), the other contacts insulating.

Per solve: unknowns, CG iterations, the solver's set-up seconds (scaling +
preconditioner; the first AMG set-up of a process includes the MPI start),
solve seconds, the CPU seconds of the whole solve_lead (assembly included,
all threads), its wall seconds, the impedance (AMG's against IC's), the
1-minute load. Writes Documentation/Benchmarks/solver.md and ends with
`bench field amg_iterations_ratio` (AMG iterations at the largest level
over the smallest, the insulating case; the other cases' ratios are in the
table).
"""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "Documentation" / "Benchmarks"
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
#: The rows of the last run (one JSON object per line; --report ROWS rewrites solver.md).
ROWS = BUILD / "bench-solver-rows.jsonl"
SCALES = [2.0, 1.41, 1.19, 1.0, 0.71]
FULL_SCALES = [0.5]
PROBLEMS = ("insulating", "floating", "encapsulation")
SOLVERS = ("ic", "amg")


def bench_lead():
    from dbsplan import leads
    from dbsplan.case import Contact, Lead
    return leads.vtk_lead(Lead(name="bench", model="Medtronic 3389", target=(0.0, 0.0, 0.0),
                               entry=(0.0, 0.0, 60.0), rotation_deg=0.0,
                               contacts=[Contact(1, "cathode", -1.0, "V")]))


def problem_options(problem, solver):
    from dbsplan.case import FieldOptions
    options = dict(ground_radius=20.0, error_estimate=False, linear_solver=solver,
                   inactive="floating" if problem == "floating" else "insulating")
    if problem == "encapsulation":
        options.update(conductivity=ROOT / "Resources" / "Conductivity" / "gabriel1996_130hz.json",
                       tissue="white_matter", encapsulation_thickness=0.2)
    return FieldOptions(**options)


def run_level(scale):
    """One level in this process: one JSON line per problem and solver."""
    import resource
    from dbsplan import field
    lead = bench_lead()
    started = time.monotonic()
    mesh, _ = field.mesh_lead(lead, problem_options("insulating", "ic"), scale=scale)
    mesh_s = time.monotonic() - started
    for problem in PROBLEMS:
        for solver in SOLVERS:
            load = os.getloadavg()[0]
            wall, cpu = time.monotonic(), time.process_time()
            r = field.solve_lead(lead, problem_options(problem, solver), mesh=mesh)
            wall, cpu = time.monotonic() - wall, time.process_time() - cpu
            print(json.dumps(dict(
                scale=scale, problem=problem, solver=solver, cells=r.cells, unknowns=r.unknowns,
                mesh_s=mesh_s, iterations=r.iterations, setup_s=r.solver.GetSetupSeconds(),
                solve_s=r.solver.GetSolveSeconds(), cpu_s=cpu, wall_s=wall,
                impedance=r.contacts[0].impedance_ohm, residual=r.residual,
                load=(load + os.getloadavg()[0]) / 2,
                rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)), flush=True)


def main():
    scales = SCALES + (FULL_SCALES if os.environ.get("DBSPLAN_BENCH_SOLVER_FULL") else [])
    rows, failed = [], []
    ROWS.parent.mkdir(parents=True, exist_ok=True)
    ROWS.write_text("")
    load_start = os.getloadavg()
    started = time.monotonic()
    for scale in scales:
        result = subprocess.run([sys.executable, __file__, "--level", str(scale)],
                                capture_output=True, text=True)
        if result.returncode:
            failed.append(f"scale {scale}: exit {result.returncode} "
                          f"({result.stderr.strip()[-200:]})")
            print(f"bench: scale {scale} failed: {failed[-1]}", flush=True)
            continue
        for line in result.stdout.strip().splitlines():
            row = json.loads(line)
            rows.append(row)
            with ROWS.open("a") as f:
                f.write(line + "\n")
            print(f"bench: scale {scale} {row['problem']} {row['solver']}: {row['unknowns']} "
                  f"unknowns, {row['iterations']} its, set-up {row['setup_s']:.2f} s + solve "
                  f"{row['solve_s']:.2f} s, cpu {row['cpu_s']:.1f} s, Z {row['impedance']:.4f}, "
                  f"load {row['load']:.1f}", flush=True)
    write_report(rows, failed, load_start, time.monotonic() - started)


def ratio(rows, problem, solver="amg"):
    series = [r for r in rows if r["problem"] == problem and r["solver"] == solver]
    if len(series) < 2:
        return float("nan"), None, None
    series.sort(key=lambda r: r["unknowns"])
    return series[-1]["iterations"] / series[0]["iterations"], series[0], series[-1]


def write_report(rows, failed, load_start=None, seconds=0.0):
    """solver.md from the rows; load_start None: rows saved by an earlier run
    (their load is in the table)."""
    load = os.getloadavg()
    run = (f"load average (1 / 5 / 15 min) {load_start[0]:.1f} / {load_start[1]:.1f} / "
           f"{load_start[2]:.1f} at the start, {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
           f"at the end; {seconds:.0f} s" if load_start else
           "written by --report from the rows an earlier run saved; each row's load is in the "
           "table")
    lines = [
        "# Benchmark: linear solvers on the graded field meshes", "",
        f"Generated by `./dbsplan bench solver` (Testing/Benchmarks/bench_solver.py; "
        f"{os.cpu_count()} cores shared with other engineers' builds and benchmarks, {run}). "
        "The 3389 case of field.md (contact 1 at -1 V, ground on a "
        "20 mm sphere) on the mesh the product solves: CGAL, graded to the contact edges "
        "(dbsplan.field's defaults times the level's scale), no perturbation or exudation "
        "(slivers kept), P2; one process per level, one mesh per level for all rows of it. "
        "Problems: *insulating* (0.2 S/m, the other contacts insulating), *floating* (the "
        "other contacts floating), *encapsulation* (white matter 0.059 S/m, 0.2 mm layer at "
        "0.05 S/m around the lead, other contacts insulating). CG tolerance the solver's "
        "default (1e-10 on the scaled residual). Seconds: set-up (scaling + preconditioner; "
        "the first AMG set-up of a process includes the MPI start), solve (CG), CPU seconds of "
        "the whole solve (assembly, set-up, CG, VTA; all threads) and its wall seconds; single "
        "runs on the shared machine, so the wall seconds are noisy — the iteration counts are "
        "deterministic.", "",
        "| scale | problem | unknowns | IC its | AMG its | IC set-up + solve s | "
        "AMG set-up + solve s | IC CPU s | AMG CPU s | IC wall s | AMG wall s | "
        "impedance IC (Ω) | AMG − IC (relative) | load |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for problem in PROBLEMS:
        for scale in sorted({r["scale"] for r in rows}, reverse=True):
            pair = {r["solver"]: r for r in rows if r["scale"] == scale and r["problem"] == problem}
            if set(pair) != set(SOLVERS):
                continue
            ic, amg = pair["ic"], pair["amg"]
            lines.append(
                f"| {scale} | {problem} | {ic['unknowns']} | {ic['iterations']} | "
                f"{amg['iterations']} | {ic['setup_s']:.2f} + {ic['solve_s']:.2f} | "
                f"{amg['setup_s']:.2f} + {amg['solve_s']:.2f} | {ic['cpu_s']:.1f} | "
                f"{amg['cpu_s']:.1f} | {ic['wall_s']:.1f} | {amg['wall_s']:.1f} | "
                f"{ic['impedance']:.4f} | {amg['impedance'] / ic['impedance'] - 1:+.1e} | "
                f"{(ic['load'] + amg['load']) / 2:.1f} |")
    lines.append("")
    headline, low, high = ratio(rows, "insulating")
    for problem in PROBLEMS:
        value, a, b = ratio(rows, problem)
        icv, c, d = ratio(rows, problem, "ic")
        if a:
            lines.append(f"- {problem}: AMG {a['iterations']} → {b['iterations']} iterations over "
                         f"{a['unknowns']} → {b['unknowns']} unknowns (ratio {value:.2f}); IC "
                         f"{c['iterations']} → {d['iterations']} (ratio {icv:.2f}).")
    if failed:
        lines += ["", "Levels that did not run: " + "; ".join(failed) + "."]
    lines += ["", "## Headline", "",
              f"- amg_iterations_ratio {headline:.3f} (`bench field amg_iterations_ratio`: AMG "
              f"iterations at the largest level over the smallest, insulating"
              + (f", {low['unknowns']} → {high['unknowns']} unknowns)" if low else ")"), ""]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "solver.md").write_text("\n".join(lines))
    print(f"bench field amg_iterations_ratio {headline:.3f}")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--level":
        run_level(float(sys.argv[2]))
    elif len(sys.argv) > 2 and sys.argv[1] == "--report":
        # Rewrites solver.md from saved rows (one JSON object per line, from one or more
        # files); --not-run TEXT names what did not run.
        paths = [a for a in sys.argv[2:] if a != "--not-run"]
        note = []
        if "--not-run" in sys.argv:
            note = [sys.argv[sys.argv.index("--not-run") + 1]]
            paths.remove(note[0])
        saved = [json.loads(x) for p in paths for x in Path(p).read_text().splitlines()
                 if x.strip()]
        write_report(saved, note)
    else:
        main()
