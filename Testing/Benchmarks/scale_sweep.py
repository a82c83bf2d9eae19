# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The sweep half of `./dbsplan bench scale`: Dask workers against a serial
run of the same sweep, and the solves superposition saves.

  1. Speedup: a sweep of RUNS lead positions (each its own mesh and solve, so
     nothing is shared) run serially in one process (VTK's SMP tools on all
     cores) and on a LocalCluster of 2 worker processes (1 thread each), the
     same runs, fresh output folders; median of REPEATS.
  2. Superposition: a cohort-style stimulation sweep (2 lead positions x 4
     monopolar contacts x 3 amplitudes x V/mA = 48 runs): FEM solves done
     against one per run, and the largest difference of impedance and VTA
     between the superposed runs and direct solves of a sample of them.

`run(quick)` returns the table rows and headline values; bench_scale.py
writes them. Standalone: python scale_sweep.py [--quick].
"""
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from dbsplan import sweep as sweeps
from dbsplan.sweepfile import load_sweep

ROOT = Path(__file__).resolve().parents[2]
RUNS = 6
REPEATS = 3
#: The case's field: the demo case's (P2, graded to the contact edges) at the default accuracy
#: without the error estimate (one mesh and solve per run, the unit a "solve" counts), or coarse
#: for --quick.
FIELD = {"error_estimate": False, "accuracy": "standard"}
QUICK_FIELD = {"order": 1, "lead_cell_size": 0.6, "brain_cell_size": 4.0, "ground_radius": 10.0,
               "edge_cell_size": 0.0, "error_estimate": False}


def _write(folder: Path, field: dict, grid: list) -> Path:
    case = json.loads((ROOT / "Resources" / "Cases" / "demo.json").read_text())
    case["leads"] = case["leads"][:1]
    case["field"] = {**case.get("field", {}), **field}
    case["outputs"] = ["field"]
    (folder / "case.json").write_text(json.dumps(case))
    path = folder / "sweep.json"
    path.write_text(json.dumps({"version": 1, "cases": ["case.json"], "grid": grid}))
    return path


def speedup(folder: Path, field: dict, repeats: int):
    offsets = [[0.25 * i, 0.0, 0.0] for i in range(RUNS)]
    path = _write(folder, field, [{"parameter": "leads.left.target_offset_mm", "values": offsets}])
    times = {0: [], 2: []}
    for repeat in range(repeats):
        for workers in (0, 2):
            out = folder / f"speed-{workers}-{repeat}"
            sweep = load_sweep(path, out)
            started = time.monotonic()
            summary = sweeps.run_sweep(sweep, out, workers=workers, show_progress=False)
            times[workers].append(time.monotonic() - started)
            assert summary.failed == 0, [r["error"] for r in summary.rows if r["error"]]
    serial, parallel = statistics.median(times[0]), statistics.median(times[2])
    return serial, parallel, serial / parallel


def superposition(folder: Path, field: dict):
    settings = [[{"index": k, "state": "cathode", "amplitude": a, "unit": u}]
                for k in range(4) for a in (-1.0, -2.0, -3.0) for u in ("V", "mA")]
    path = _write(folder, field, [
        {"parameter": "leads.left.target_offset_mm", "values": [[0, 0, 0], [1.0, 0.5, 0]]},
        {"parameter": "leads.left.contacts", "values": settings}])
    out = folder / "superposed"
    sweep = load_sweep(path, out)
    started = time.monotonic()
    summary = sweeps.run_sweep(sweep, out, workers=2, show_progress=False)
    seconds = time.monotonic() - started
    assert summary.failed == 0
    saved = 1.0 - summary.solves / summary.direct_equivalent
    count = len(summary.rows)
    per_run = statistics.median(r["seconds"] for r in summary.rows)
    # Direct solves of every 8th run: the superposed numbers must be theirs.
    sample = sweep.runs[::8]
    sweep.runs, sweep.superposition = sample, False
    direct = sweeps.run_sweep(sweep, folder / "direct", workers=2, show_progress=False)
    by_id = {r["run_id"]: r for r in summary.rows}
    worst_z = worst_vta = 0.0
    for d in direct.rows:
        s = by_id[d["run_id"]]
        for key in d:
            if key.startswith("impedance_ohm:"):
                worst_z = max(worst_z, abs(s[key] - d[key]) / abs(d[key]))
        worst_vta = max(worst_vta, abs(s["vta_mm3"] - d["vta_mm3"]) / max(d["vta_mm3"], 1e-12))
    direct_run = statistics.median(r["seconds"] for r in direct.rows)
    return count, summary.solves, summary.direct_equivalent, saved, \
        seconds, worst_z, worst_vta, per_run, direct_run


def run(quick: bool = False) -> dict:
    field = QUICK_FIELD if quick else FIELD
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="dbsplan-bench-sweep-") as tmp:
        tmp = Path(tmp)
        serial, parallel, ratio = speedup(tmp, field, 1 if quick else REPEATS)
        runs, solves, direct, saved, seconds, worst_z, worst_vta, per_run, direct_run = \
            superposition(tmp, field)
    return {"load_before": load, "load_after": os.getloadavg(), "cores": os.cpu_count(),
            "field": f"demo case's field with {json.dumps(field)}", "runs": RUNS, "serial_s": serial,
            "two_workers_s": parallel, "speedup": ratio, "stimulation_runs": runs,
            "fem_solves": solves, "direct_solves": direct, "saved": saved,
            "stimulation_seconds": seconds, "max_rel_impedance_diff": worst_z,
            "max_rel_vta_diff": worst_vta, "superposed_run_s": per_run,
            "direct_run_s": direct_run}


def markdown(r: dict) -> str:
    return "\n".join([
        "## Sweeps on Dask (`dbsplan sweep`)",
        "",
        f"Machine: {r['cores']} cores; load average before {r['load_before'][0]:.1f}, after "
        f"{r['load_after'][0]:.1f} (other work on the machine slows both columns alike only "
        f"when it is steady). Field: {r['field']}.",
        "",
        "| sweep | serial (1 process) | 2 Dask workers | speedup |",
        "|---|---|---|---|",
        f"| {r['runs']} lead positions, one mesh + solve each | {r['serial_s']:.1f} s | "
        f"{r['two_workers_s']:.1f} s | {r['speedup']:.2f} |",
        "",
        "| stimulation sweep | runs | FEM solves | direct would need | saved | wall | "
        "largest difference to direct (impedance, VTA) |",
        "|---|---|---|---|---|---|---|",
        f"| 2 positions x 4 contacts x 3 amplitudes x V/mA | {r['stimulation_runs']} | "
        f"{r['fem_solves']} | {r['direct_solves']} | {r['saved']:.3f} | "
        f"{r['stimulation_seconds']:.1f} s | {r['max_rel_impedance_diff']:.1e}, "
        f"{r['max_rel_vta_diff']:.1e} |",
        "",
        f"Median seconds of one run (in its worker): superposed {r['superposed_run_s']:.3f} s, "
        f"direct {r['direct_run_s']:.1f} s (its child process included: about 2 s of it is "
        "starting Python with VTK and dbsplan, the price of keeping the worker responsive and "
        "a crash of one run from killing the worker). The serial column runs in one process "
        "without that start-up and with VTK's SMP tools on both cores, so short runs gain "
        "little from 2 workers on 2 cores.",
        "",
    ])


if __name__ == "__main__":
    result = run(quick="--quick" in sys.argv)
    print(markdown(result))
    print(f"bench scale sweep_speedup_2_workers {result['speedup']:.3f}")
    print(f"bench scale solves_saved_by_superposition {result['saved']:.3f}")
