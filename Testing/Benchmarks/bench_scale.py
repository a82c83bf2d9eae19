# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Benchmark: the field solver's linear solvers at scale (issue 15 (e), issue
19 "Large solves on PETSc").

Problem (scale_worker.py): P2 elements on nested structured Kuhn meshes of a
20 mm cube (0.2 S/m tissue, grounded surface) holding a 1 V contact, an
insulating shaft (sigma = 0) with a floating contact and a 2 S/m CSF-like
block; refinement r gives 10 r cells per direction, (20 r + 1)^3 nodes.
Every configuration runs in its own process (plain, or under
`mpirun -n N`); each rank reports its peak resident memory (ru_maxrss).

  1. Iterations and seconds vs unknowns, r = 1 .. 5 (9 k .. 1.03 M
     unknowns): incomplete Cholesky (Eigen, "ic"), BoomerAMG in the same
     Eigen CG ("amg"), PETSc KSPCG + BoomerAMG on 1 and 2 ranks. Tolerance
     1e-10 on the scaled residual for all. Each answer (impedance, floating
     potential, potential at every node) is compared with IC's.
  2. The largest problem: r = 6, 7, ... with the cheapest back end (amg)
     while the projected peak memory stays under MEMORY_BUDGET_MB per
     process (it is fitted to the measured peaks of part 1).

Writes Documentation/Benchmarks/scale.md and scale.png (seconds and
iterations vs unknowns) and ends with `bench scale <metric> <value>` lines
and `bench scale amg_iterations_ratio_kuhn` (AMG iterations at the largest size
over the smallest on these structured meshes; the issue's `bench field
amg_iterations_ratio` on the product's graded meshes is bench_solver.py's). --quick runs r = 1 .. 3 only; --report rewrites the
report from the last run's rows (build/bench-scale-results.json); --resume
runs only the configurations that file lacks.

  3. Sweeps on Dask (scale_sweep.py): 2 workers against a serial run of the
     same sweep, and the FEM solves superposition saves; its section is
     appended to scale.md with the headlines `bench scale
     sweep_speedup_2_workers` and `bench scale solves_saved_by_superposition`.
     --sweep-only runs this part alone, --solvers-only parts 1-2 alone.
"""
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "Documentation" / "Benchmarks"
WORKER = Path(__file__).with_name("scale_worker.py")
QUICK = "--quick" in sys.argv
LEVELS = [1, 2, 3] if QUICK else [1, 2, 3, 4, 5]
LARGE = [] if QUICK else [6, 7, 8]
MEMORY_BUDGET_MB = 5500.0  # per process (the brief: < 6 GB; 24 GB shared by others)
REPEATS = {1: 3, 2: 3, 3: 1, 4: 1, 5: 1}
CONFIGS = [("ic", 1), ("amg", 1), ("petsc", 1), ("petsc", 2)]
LOAD = os.getloadavg()
MPIEXEC = shutil.which("mpiexec") or shutil.which("mpirun")
# Root in the container, more ranks than free cores, no core binding (other
# processes share the cores), and ranks that yield while they wait.
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
           "OMPI_MCA_rmaps_base_oversubscribe": "1", "OMPI_MCA_hwloc_base_binding_policy": "none",
           "OMPI_MCA_mpi_yield_when_idle": "1"}
RUN_TIMEOUT_S = 1200
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
RESULTS = BUILD / "bench-scale-results.json"
SCRATCH = BUILD / "bench-scale"  # potentials (.npy) and the workers' rows
RESUME = "--resume" in sys.argv


def run(solver, ranks, refinement, potential=None):
    """One process (or mpirun job): the rows its ranks printed, or an error."""
    row_prefix = SCRATCH / f"row_{solver}{ranks}_{refinement}"
    for old in SCRATCH.glob(row_prefix.name + ".*.json"):
        old.unlink()
    command = [sys.executable, str(WORKER), "--refinement", str(refinement), "--solver", solver,
               "--row", str(row_prefix)]
    if potential:
        command += ["--potential", str(potential)]
    env = dict(os.environ)
    if ranks > 1 or solver == "petsc":
        command = [MPIEXEC, "-n", str(ranks)] + command
        env.update(MPI_ENV)
    started = time.monotonic()
    try:
        result = subprocess.run(command, capture_output=True, text=True, env=env,
                                timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return None, f"{solver} x{ranks} r={refinement}: over {RUN_TIMEOUT_S} s, stopped"
    wall = time.monotonic() - started
    rows = [json.loads(path.read_text())
            for path in sorted(SCRATCH.glob(row_prefix.name + ".*.json"))]
    if result.returncode or len(rows) != ranks or not all(r["ok"] for r in rows):
        tail = (result.stderr.strip().splitlines() or ["no output"])[-1]
        return None, f"{solver} x{ranks} r={refinement}: exit {result.returncode}: {tail}"
    row = dict(rows[0])
    row["peak_rss_mb"] = max(r["peak_rss_mb"] for r in rows)
    row["sum_rss_mb"] = sum(r["peak_rss_mb"] for r in rows)
    row["wall_s"] = wall
    for key in ("setup_s", "solve_s", "assembly_s"):
        row[key] = max(r[key] for r in rows)
    if all("cpu_s" in r for r in rows):
        row["cpu_s"] = max(r["cpu_s"] for r in rows)
    return row, None


def median_run(solver, ranks, refinement, potential):
    rows, errors = [], []
    for k in range(REPEATS.get(refinement, 1)):
        row, error = run(solver, ranks, refinement, potential if k == 0 else None)
        if error:
            errors.append(error)
            break
        rows.append(row)
    if not rows:
        return None, errors[0]
    best = dict(rows[0])
    for key in ("setup_s", "solve_s", "assembly_s", "mesh_s", "wall_s", "cpu_s"):
        if all(key in r for r in rows):
            best[key] = statistics.median(r[key] for r in rows)
    best["repeats"] = len(rows)
    return best, None


def compare(row, reference, potential, reference_potential):
    """Largest |dV| (V) and the relative impedance difference against IC."""
    dv = float("nan")
    if potential.exists() and reference_potential.exists():
        a, b = np.load(potential), np.load(reference_potential)
        if a.shape == b.shape:
            mask = ~np.isnan(a) & ~np.isnan(b)
            dv = float(np.max(np.abs(a[mask] - b[mask])))
    dz = abs(row["impedance_ohm"] / reference["impedance_ohm"] - 1.0)
    return dv, dz


def fit_memory(rows):
    """Peak MB = a + b * unknowns, least squares over the runs given."""
    x = np.array([r["unknowns"] for r in rows], float)
    y = np.array([r["peak_rss_mb"] for r in rows], float)
    if len(x) < 2:
        return 0.0, float("inf")
    b, a = np.polyfit(x, y, 1)
    return a, b


def main():
    tmp = SCRATCH
    tmp.mkdir(parents=True, exist_ok=True)
    results, errors = {}, []
    if RESUME and RESULTS.exists():
        results = {tuple(k): v for k, v in json.loads(RESULTS.read_text())["rows"]}
    print(f"bench: scale, load average {LOAD[0]:.1f}, {os.cpu_count()} cores", flush=True)
    for r in LEVELS:
        for solver, ranks in CONFIGS:
            key = (solver, ranks, r)
            if key in results:
                continue
            row, error = median_run(solver, ranks, r, tmp / f"{solver}{ranks}_{r}.npy")
            if error:
                errors.append(error)
                print(f"bench: {error}", flush=True)
                continue
            results[key] = row
            save(results, errors)
            print(f"bench: r={r} {solver} x{ranks}: {row['unknowns']} unknowns, "
                  f"{row['iterations']} it, setup {row['setup_s']:.2f} s, solve "
                  f"{row['solve_s']:.2f} s, {row['peak_rss_mb']:.0f} MB", flush=True)
    for (solver, ranks, r), row in results.items():
        reference = results.get(("ic", 1, r))
        if reference and solver != "ic" and (tmp / f"ic1_{r}.npy").exists():
            row["dv"], row["dz"] = compare(row, reference, tmp / f"{solver}{ranks}_{r}.npy",
                                           tmp / f"ic1_{r}.npy")
    save(results, errors)  # with the comparisons (a resumed run keeps them)
    # Part 2: larger problems with AMG while memory allows.
    amg_rows = [results[k] for k in sorted(results) if k[0] == "amg"]
    a, b = fit_memory(amg_rows)
    largest = max(amg_rows, key=lambda row: row["unknowns"]) if amg_rows else None
    for r in LARGE:
        if ("amg", 1, r) in results:
            largest = max(largest, results[("amg", 1, r)], key=lambda row: row["unknowns"])
            continue
        unknowns = (20 * r + 1) ** 3
        projected = a + b * unknowns
        if projected > MEMORY_BUDGET_MB:
            print(f"bench: r={r} ({unknowns} unknowns) would need ~{projected:.0f} MB; stop",
                  flush=True)
            break
        row, error = run("amg", 1, r)
        if error:
            errors.append(error)
            print(f"bench: {error}", flush=True)
            break
        results[("amg", 1, r)] = row
        save(results, errors)
        largest = row
        print(f"bench: r={r} amg: {row['unknowns']} unknowns, {row['iterations']} it, "
              f"setup {row['setup_s']:.2f} s, solve {row['solve_s']:.2f} s, "
              f"{row['peak_rss_mb']:.0f} MB", flush=True)
    write_report(results, errors, largest)
    for path in tmp.glob("*.npy"):
        path.unlink()


def save(results, errors):
    """The rows so far (a report can be rewritten from them: --report)."""
    RESULTS.write_text(json.dumps({"load": LOAD, "errors": errors,
                                   "rows": [[list(k), v] for k, v in results.items()]}))


def report_only():
    global LOAD
    data = json.loads(RESULTS.read_text())
    LOAD = data["load"]  # of the run that measured the rows
    results = {tuple(k): v for k, v in data["rows"]}
    amg = [row for k, row in results.items() if k[0] == "amg"]
    largest = max(amg, key=lambda row: row["unknowns"]) if amg else None
    write_report(results, data["errors"], largest)


def solver_seconds(row):
    return row["setup_s"] + row["solve_s"]


def write_report(results, errors, largest):
    names = {("ic", 1): "IC (Eigen)", ("amg", 1): "AMG (hypre, in process)",
             ("petsc", 1): "PETSc, 1 rank", ("petsc", 2): "PETSc, 2 ranks"}
    lines = ["# Benchmark: linear solvers at scale", "",
             "Generated by `./dbsplan bench scale` (Testing/Benchmarks/bench_scale.py); "
             "the analysis and the projections are in [../Scale.md](../Scale.md).", "",
             f"Machine: {os.cpu_count()} cores, load average {LOAD[0]:.1f} at the start and "
             f"{os.getloadavg()[0]:.1f} at the end (other engineers' builds and tests share "
             "the cores: seconds are wall-clock under that load and vary with it; iterations "
             "and memory do not).", "",
             "P2 elements, nested Kuhn meshes of the 20 mm cube (contact 1 V, insulating shaft "
             "with a floating contact, 2 S/m block, grounded surface), tolerance 1e-10 on the "
             "scaled residual. Seconds: preconditioner set-up + CG solve (the slowest rank); "
             "memory: peak resident set of one process (the largest rank; the 2-rank sum in "
             "brackets). |dV|, dZ: largest potential difference (V, contact at 1 V) and "
             "relative impedance difference against IC.", "",
             "| unknowns | solver | iterations | set-up s | solve s | total s | CPU s | peak MB | "
             "impedance ohm | abs dV | dZ |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key in sorted(results, key=lambda k: (k[2], CONFIGS.index(k[:2]) if k[:2] in CONFIGS else 9)):
        row = results[key]
        memory = f"{row['peak_rss_mb']:.0f}"
        if key[1] > 1:
            memory += f" ({row['sum_rss_mb']:.0f})"
        dv = f"{row['dv']:.1e}" if "dv" in row else "—"
        dz = f"{row['dz']:.1e}" if "dz" in row else "—"
        cpu = f"{row['cpu_s']:.1f}" if "cpu_s" in row else "—"
        lines.append(f"| {row['unknowns']} | {names[key[:2]]} | {row['iterations']} | "
                     f"{row['setup_s']:.2f} | {row['solve_s']:.2f} | {solver_seconds(row):.2f} | "
                     f"{cpu} | {memory} | {row['impedance_ohm']:.4f} | {dv} | {dz} |")
    if errors:
        lines += ["", "Runs that failed:", ""] + [f"- {e}" for e in errors]
    amg = sorted((row for k, row in results.items() if k[:2] == ("amg", 1)),
                 key=lambda row: row["unknowns"])
    ic = sorted((row for k, row in results.items() if k[:2] == ("ic", 1)),
                key=lambda row: row["unknowns"])
    amg_ratio = amg[-1]["iterations"] / amg[0]["iterations"] if len(amg) > 1 else float("nan")
    ic_ratio = ic[-1]["iterations"] / ic[0]["iterations"] if len(ic) > 1 else float("nan")
    # The ratio at the largest size of part 1 (about 1e6 unknowns), with the
    # faster of PETSc on 1 and 2 ranks (both are in the table), in CPU
    # seconds of the whole update (the slowest rank's): on this shared
    # machine wall seconds of the same run varied by 2-3x with the load.
    top = max(k[2] for k in results if k[:2] == ("ic", 1)) if ic else 0
    eigen = results.get(("ic", 1, top))
    candidates = [results[k] for k in (("petsc", 1, top), ("petsc", 2, top)) if k in results]
    use_cpu = eigen is not None and "cpu_s" in eigen and all("cpu_s" in c for c in candidates)
    cost = (lambda row: row["cpu_s"]) if use_cpu else solver_seconds
    petsc = min(candidates, key=cost) if candidates else None
    ratio = cost(petsc) / cost(eigen) if petsc and eigen else float("nan")
    wall_ratio = solver_seconds(petsc) / solver_seconds(eigen) if petsc and eigen else float("nan")
    lines += ["", f"AMG iterations {amg[0]['iterations'] if amg else 0} -> "
              f"{amg[-1]['iterations'] if amg else 0} over {amg[0]['unknowns'] if amg else 0} -> "
              f"{amg[-1]['unknowns'] if amg else 0} unknowns (ratio {amg_ratio:.2f}); IC "
              f"{ic[0]['iterations'] if ic else 0} -> {ic[-1]['iterations'] if ic else 0} "
              f"(ratio {ic_ratio:.2f}).",
              f"PETSc ({petsc['ranks'] if petsc else 0} rank(s), the faster) over IC at "
              f"{eigen['unknowns'] if eigen else 0} unknowns: {ratio:.3f} in "
              f"{'CPU seconds of the whole update' if use_cpu else 'set-up + solve wall seconds'}"
              f" (set-up + solve wall seconds: {wall_ratio:.3f}).",
              f"Largest solve: {largest['unknowns'] if largest else 0} unknowns "
              f"({largest['solver'] if largest else '-'}, {largest['peak_rss_mb'] if largest else 0:.0f} MB peak)."]
    plot(results)
    lines += ["", "![seconds and iterations vs unknowns](scale.png)"]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "scale.md").write_text("\n".join(lines) + "\n")
    print(f"bench scale petsc_time_ratio_vs_eigen_1e6 {ratio:.3f}")
    print(f"bench scale largest_solve_unknowns {largest['unknowns'] if largest else 0}")
    # On these structured meshes; the issue's `bench field amg_iterations_ratio`
    # is measured on the product's graded meshes by bench_solver.py.
    print(f"bench scale amg_iterations_ratio_kuhn {amg_ratio:.3f}")


def plot(results):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    labels = {("ic", 1): "IC", ("amg", 1): "AMG", ("petsc", 1): "PETSc 1 rank",
              ("petsc", 2): "PETSc 2 ranks"}
    for config, label in labels.items():
        rows = sorted((row for k, row in results.items() if k[:2] == config),
                      key=lambda row: row["unknowns"])
        if not rows:
            continue
        x = [row["unknowns"] for row in rows]
        left.loglog(x, [solver_seconds(row) for row in rows], "o-", label=label)
        right.semilogx(x, [row["iterations"] for row in rows], "o-", label=label)
    left.set_xlabel("unknowns")
    left.set_ylabel("set-up + solve, s (wall, loaded machine)")
    right.set_xlabel("unknowns")
    right.set_ylabel("CG iterations")
    left.legend()
    right.legend()
    fig.tight_layout()
    fig.savefig(OUT / "scale.png", dpi=100)


def sweep_part():
    """Part 3: appended to scale.md (replacing an earlier sweep section)."""
    import scale_sweep  # beside this file; imports dbsplan (part 1 needs only subprocesses)
    result = scale_sweep.run(quick=QUICK)
    path = OUT / "scale.md"
    text = path.read_text() if path.exists() else "# Benchmark: linear solvers and sweeps at scale\n"
    marker = "## Sweeps on Dask"
    if marker in text:
        text = text[:text.index(marker)].rstrip() + "\n"
    OUT.mkdir(parents=True, exist_ok=True)
    path.write_text(text + "\n" + scale_sweep.markdown(result))
    print(f"bench scale sweep_speedup_2_workers {result['speedup']:.3f}")
    print(f"bench scale solves_saved_by_superposition {result['saved']:.3f}")


if __name__ == "__main__":
    if "--report" in sys.argv:
        report_only()
    elif "--sweep-only" in sys.argv:
        sweep_part()
    else:
        main()
        if "--solvers-only" not in sys.argv:
            sweep_part()
