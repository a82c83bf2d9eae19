# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""`dbsplan sweep`: the runs of a sweep file as tasks on Dask distributed.

    OUTDIR/
      results.csv, results.parquet   one row per run (Parquet when pandas has an engine)
      sweep.json                     the sweep's state: every run, its key and status
      RUN_ID/result.json             a run's numbers (written last: marks it done)
      RUN_ID/report.md, outputs      the run's case outputs, when the sweep asks for any
      bases/KEY.npz                  unit solutions shared by the runs of one lead position
      tables/                        conductivity tables of the runs that change them

Each run is keyed by the hash of its resolved case (dbsplan.sweepfile), so a
rerun skips every run whose result.json is there and valid, an interrupted
sweep resumes, and a failed run records its one-line error in its row while
the others go on. Runs of one lead position and contact set that differ only
in amplitudes or in voltage/current control are not solved again: one task
computes the lead's unit solutions (dbsplan.superposition) into bases/, and
the runs combine them (exact on the same mesh); that needs no case outputs
beyond the table, so a sweep with `outputs` solves every run directly.
"""
import csv
import json
import os
import pickle
import socket
import subprocess
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkSMPTools

from . import __version__
from . import field as fieldmodel
from . import imageio
from .errors import DBSPlanError
from .files import atomic, write_text
from .leads import vtk_lead
from .pipeline import Plan
from .report import write_report
from .superposition import (LeadBasis, basis_key, cell_volumes_and_centres, compute_basis,
                            overlap_mm3, stimulate)
from .sweepfile import Run, Sweep, SweepError, load_sweep

RESULT = "result.json"


# ---------------------------------------------------------------------------
# What a worker does (module-level functions: Dask pickles them by name)


def _through_pipeline(case) -> bool:
    """Whether a run's field needs pipeline stages (the tissue map, the one
    patient mesh of field.ground 'brain_surface'), not per-lead solves."""
    options = case.field_settings()
    return options.tissues == "patient" or options.ground == "brain_surface"


def _structure_lookup(path: Optional[Path]) -> Optional[Callable]:
    """world points -> inside the target structure (nonzero voxel, nearest)."""
    if path is None:
        return None
    image = imageio.read_image(path)
    values = imageio.scalars(image)
    world_to_voxel = np.linalg.inv(imageio.voxel_to_world(image))

    def inside(points: np.ndarray) -> np.ndarray:
        homogeneous = np.c_[points, np.ones(len(points))] @ world_to_voxel.T
        ijk = np.rint(homogeneous[:, :3]).astype(np.int64)
        shape = values.shape[::-1]  # (i, j, k)
        valid = np.all((ijk >= 0) & (ijk < shape), axis=1)
        hit = np.zeros(len(points), bool)
        i, j, k = ijk[valid].T
        hit[valid] = values[k, j, i] != 0
        return hit
    return inside


def _limit_threads(threads: int) -> None:
    """One worker, `threads` threads of VTK's SMP tools (the mesher and the
    solver's assembly): workers share the machine's cores."""
    vtkSMPTools.Initialize(threads)


def basis_task(run: Run, lead_index: int, store: str, threads: int = 1) -> dict:
    """Computes (or finds) the unit solutions of one lead of `run` in
    store/bases/; returns where they are and what they cost."""
    _limit_threads(threads)
    lead = run.case.leads[lead_index]
    options = run.case.field_settings()
    key = basis_key(lead, options)
    path = Path(store) / "bases" / f"{key}.npz"
    if LeadBasis.load(path, key) is not None:
        return {"path": str(path), "solves": 0, "seconds": 0.0}
    started = time.monotonic()
    basis = compute_basis(lead, options)
    basis.key = key
    basis.save(path)
    return {"path": str(path), "solves": len(basis.contacts),
            "seconds": time.monotonic() - started}


def _numbers(row: dict, lead: str, indices, potentials, currents, impedances, vta: float,
             overlap: Optional[float]) -> None:
    for k, v, i, z in zip(indices, potentials, currents, impedances):
        row[f"potential_v:{lead}:{k}"] = float(v)
        row[f"current_ma:{lead}:{k}"] = 1e3 * float(i)
        row[f"impedance_ohm:{lead}:{k}"] = float(z)
    row[f"vta_mm3:{lead}"] = float(vta)
    if overlap is not None:
        row[f"overlap_mm3:{lead}"] = overlap


def _direct(row: dict, lead_field, threshold: float, inside) -> None:
    """A batch solve's numbers (dbsplan.field.LeadField) into the row."""
    overlap = None
    if inside is not None:
        volumes, centres = cell_volumes_and_centres(lead_field.mesh)
        magnitude = vtk_to_numpy(lead_field.mesh.GetCellData().GetArray("|E|"))
        overlap = overlap_mm3(magnitude, volumes, centres, threshold, inside)
    c = lead_field.contacts
    _numbers(row, lead_field.lead, [x.index for x in c], [x.potential_v for x in c],
             [x.current_a for x in c], [x.impedance_ohm for x in c], lead_field.vta_mm3, overlap)


def _superposed(row: dict, lead, basis: LeadBasis, inside) -> None:
    s = stimulate(basis, lead)
    overlap = None if inside is None else overlap_mm3(s.magnitude, basis.volumes, basis.centres,
                                                      basis.vta_threshold, inside)
    _numbers(row, lead.name, basis.contacts, s.potentials, s.currents, s.impedances(),
             s.vta_mm3, overlap)


def run_task(run: Run, store: str, bases: Dict[int, dict], write_outputs: bool,
             threads: int = 1) -> dict:
    """One run: its row of the results table, also written to
    store/RUN_ID/result.json (last, atomically: the mark that it is done).
    `bases` maps a lead's index to its basis_task result (superposition)."""
    _limit_threads(threads)
    started = time.monotonic()
    outdir = Path(store) / run.run_id
    outdir.mkdir(parents=True, exist_ok=True)
    row = {"run_id": run.run_id, "case": run.case_label}
    for parameter, value in run.parameters.items():
        row[f"p:{parameter}"] = json.dumps(value) if isinstance(value, (list, dict)) else value
    methods = []
    try:
        inside = _structure_lookup(run.target_structure)
        plan = Plan(run.case, outdir, show_progress=False)
        threshold = run.case.field_settings().vta_threshold
        # The patient's tissue map and the patient mesh are pipeline stages: such runs go through it.
        if write_outputs or _through_pipeline(run.case):
            summary = plan.run()
            write_report(summary)
            for lead_field in summary.fields:
                _direct(row, lead_field, threshold, inside)
            methods.append("pipeline")
        else:
            plan.check_leads_inside()
            for index, lead in enumerate(run.case.leads):
                if all(c.state == "off" for c in lead.contacts):
                    continue
                if index in bases:
                    basis = LeadBasis.load(bases[index]["path"])
                    if basis is None:
                        raise SweepError(f"the unit solutions {bases[index]['path']} are unreadable")
                    _superposed(row, lead, basis, inside)
                    methods.append("superposition")
                else:
                    lead_field = fieldmodel.solve_lead(vtk_lead(lead), run.case.field_settings())
                    _direct(row, lead_field, threshold, inside)
                    methods.append("direct")
        row["vta_mm3"] = sum(v for k, v in row.items() if k.startswith("vta_mm3:"))
        if inside is not None:
            row["overlap_mm3"] = sum(v for k, v in row.items() if k.startswith("overlap_mm3:"))
        row["status"] = "ok"
        row["error"] = ""
    except DBSPlanError as error:
        row["status"] = "failed"
        row["error"] = str(error).splitlines()[0] if str(error) else type(error).__name__
    row["method"] = "+".join(sorted(set(methods)))
    row["solves"] = methods.count("direct") + methods.count("pipeline")
    row["seconds"] = round(time.monotonic() - started, 3)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    write_text(json.dumps({"dbsplan": __version__, "row": row}, indent=1) + "\n",
               outdir / RESULT)
    return row


def finished_row(store: Path, run: Run) -> Optional[dict]:
    """The row of a run done earlier (its result.json, status ok, same
    version), or None: failed, missing or damaged runs run again."""
    try:
        data = json.loads((store / run.run_id / RESULT).read_text(encoding="utf-8"))
        row = data["row"]
        if data.get("dbsplan") == __version__ and row.get("run_id") == run.run_id \
                and row.get("status") == "ok":
            return row
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    return None


def read_row(store: Path, run: Run) -> Optional[dict]:
    """A run's row from its result.json, whatever its status, or None."""
    try:
        row = json.loads((Path(store) / run.run_id / RESULT).read_text(encoding="utf-8"))["row"]
        return row if row.get("run_id") == run.run_id else None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


# ---------------------------------------------------------------------------
# Isolation: a batch solve runs in a child process of the worker. VTK holds
# the GIL for the whole of a mesh or solve, which would stop the worker from
# answering its scheduler and peers for minutes; and a crash of a run must
# fail that run, not kill the worker (Dask would retry it elsewhere).


def child_main(task_file: str) -> int:
    """Entry point of a run's child process: runs the pickled task, prints
    its JSON result on the last line."""
    with open(task_file, "rb") as stream:
        function, args = pickle.load(stream)
    result = {"basis_task": basis_task, "run_task": run_task}[function](*args)
    print(json.dumps(result))
    return 0


def _in_child(function: str, args: tuple, folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    task = folder / f".task-{os.getpid()}-{threading.get_ident()}.pkl"
    with open(task, "wb") as stream:
        pickle.dump((function, args), stream)
    try:
        child = subprocess.run(
            [sys.executable, "-c", "import sys; from dbsplan.sweep import child_main; "
                                   "sys.exit(child_main(sys.argv[1]))", str(task)],
            capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=os.pathsep.join(
                p for p in sys.path if p)))
    finally:
        task.unlink(missing_ok=True)
    if child.returncode == 0:
        try:
            return json.loads(child.stdout.strip().splitlines()[-1])
        except (ValueError, IndexError):
            pass
    last = (child.stderr.strip().splitlines() or [""])[-1]
    how = (f"died of signal {-child.returncode}" if child.returncode < 0
           else f"exited with {child.returncode}")
    raise SweepError(f"the run's process {how}" + (f": {last}" if last else ""))


def basis_job(run: Run, lead_index: int, store: str, threads: int) -> dict:
    """Dask task: a lead's unit solutions (basis_task) in a child process."""
    return _in_child("basis_task", (run, lead_index, store, threads), Path(store) / "bases")


def run_job(run: Run, store: str, bases: Dict[int, dict], write_outputs: bool,
            threads: int) -> str:
    """Dask task: one run. Only superposition (numpy on stored unit solutions,
    milliseconds) runs in the worker itself; anything that meshes or solves
    runs in a child process. The row is in store/RUN_ID/result.json; the
    task returns its status only (the client reads the row from the store)."""
    needs_solver = write_outputs or _through_pipeline(run.case) or any(
        index not in bases for index, lead in enumerate(run.case.leads)
        if any(c.state != "off" for c in lead.contacts))
    try:
        row = (_in_child("run_task", (run, store, bases, write_outputs, threads),
                         Path(store) / run.run_id)
               if needs_solver else run_task(run, store, bases, write_outputs, threads))
    except SweepError as error:
        row = _failed_row(run, str(error))
        write_text(json.dumps({"dbsplan": __version__, "row": row}, indent=1) + "\n",
                   Path(store) / run.run_id / RESULT)
    return row["status"]


def _failed_row(run: Run, message: str) -> dict:
    row = {"run_id": run.run_id, "case": run.case_label}
    for parameter, value in run.parameters.items():
        row[f"p:{parameter}"] = json.dumps(value) if isinstance(value, (list, dict)) else value
    row.update(status="failed", error=message.splitlines()[0] if message else "failed")
    return row


# ---------------------------------------------------------------------------
# The client


@dataclass
class SweepSummary:
    rows: List[dict]
    skipped: int           #: runs found done in OUTDIR
    solves: int            #: FEM solves this invocation did (unit solves included)
    direct_equivalent: int  #: FEM solves one direct solve per run and lead would need
    seconds: float
    table: Path
    parquet: Optional[Path]
    dashboard: Optional[str]

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r.get("status") != "ok")


class _Bar:
    """The sweep's progress on the terminal (one line per 10 % elsewhere)."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = max(1, total), enabled
        self.tty = enabled and sys.stderr.isatty()
        self.started = time.monotonic()
        self.done = self.failed = 0
        self.last_decile = -1

    def step(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.started
        eta = elapsed / self.done * (self.total - self.done)
        text = (f"sweep: {self.done}/{self.total} runs, {self.failed} failed, "
                f"{elapsed:.0f} s, ~{eta:.0f} s left")
        if self.tty:
            width = 24
            filled = int(width * self.done / self.total)
            sys.stderr.write(f"\r\033[K|{'#' * filled}{'.' * (width - filled)}| {text}")
            if self.done == self.total:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif self.done * 10 // self.total != self.last_decile:
            self.last_decile = self.done * 10 // self.total
            print(text, file=sys.stderr, flush=True)


def plan_bases(sweep: Sweep, todo: List[Run]) -> Dict[str, tuple]:
    """Lead positions (basis keys) shared by at least two runs still to do:
    key -> (the first run and lead index that has it, how many runs use it)."""
    if not sweep.superposition or sweep.outputs:
        return {}
    uses: Counter = Counter()
    first: Dict[str, tuple] = {}
    for run in todo:
        if _through_pipeline(run.case):
            continue  # the tissue map / patient mesh are pipeline stages: these runs solve directly
        for index, lead in enumerate(run.case.leads):
            if any(c.state != "off" for c in lead.contacts):
                key = basis_key(lead, run.case.field_settings())
                uses[key] += 1
                first.setdefault(key, (run, index))
    return {key: (*first[key], n) for key, n in uses.items() if n >= 2}


def _write_table(rows: List[dict], outdir: Path) -> (Path, Optional[Path]):
    columns: List[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    table = outdir / "results.csv"
    lines = []

    class _Lines:
        def write(self, text):
            lines.append(text)
    writer = csv.DictWriter(_Lines(), fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    write_text("".join(lines), table)
    parquet = outdir / "results.parquet"
    try:
        import pandas  # noqa: F401  (optional: only for the Parquet copy)
        frame = pandas.DataFrame(rows, columns=columns)
        with atomic(parquet) as temporary:
            frame.to_parquet(temporary)
    except ImportError:
        parquet = None
    return table, parquet


def _client(workers: int, scheduler: Optional[str]):
    from distributed import Client, LocalCluster  # optional dependency of this command
    if scheduler:
        return Client(scheduler, timeout="20s"), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=40)
    return Client(cluster), cluster


def run_sweep(sweep: Sweep, outdir, workers: int = 2, scheduler: Optional[str] = None,
              show_progress: bool = True, threads: Optional[int] = None) -> SweepSummary:
    """Runs what is not done yet; `workers` 0 runs in this process (no Dask)."""
    started = time.monotonic()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    state = {"sweep": str(sweep.path), "name": sweep.name, "dbsplan": __version__,
             "runs": [{"run_id": r.run_id, "case": r.case_label, "parameters": r.parameters}
                      for r in sweep.runs]}
    write_text(json.dumps(state, indent=1) + "\n", outdir / "sweep.json")
    rows: Dict[str, dict] = {}
    for run in sweep.runs:
        row = finished_row(outdir, run)
        if row is not None:
            rows[run.run_id] = row
    skipped = len(rows)
    todo = [r for r in sweep.runs if r.run_id not in rows]
    shared = plan_bases(sweep, todo)
    write_outputs = bool(sweep.outputs)
    cores = os.cpu_count() or 1
    threads = threads or max(1, cores // max(1, workers))
    bar = _Bar(len(todo), show_progress)
    solves = 0
    dashboard = None
    if show_progress:
        print(f"sweep: {len(sweep.runs)} runs, {skipped} done earlier, {len(todo)} to run, "
              f"{len(shared)} shared lead bases", file=sys.stderr, flush=True)

    def needed_keys(run: Run) -> Dict[int, str]:
        return {index: basis_key(lead, run.case.field_settings())
                for index, lead in enumerate(run.case.leads)
                if any(c.state != "off" for c in lead.contacts)
                and basis_key(lead, run.case.field_settings()) in shared}

    def record(run: Run, row: Optional[dict], message: str = "") -> None:
        nonlocal solves
        row = row or _failed_row(run, message or "the run left no result")
        rows[run.run_id] = row
        solves += int(row.get("solves", 0) or 0)
        bar.step(row.get("status") == "ok")

    if not todo:
        pass
    elif workers == 0:
        made: Dict[str, dict] = {}
        for key, (run, index, _) in shared.items():
            try:
                made[key] = basis_task(run, index, str(outdir), threads)
                solves += made[key]["solves"]
            except DBSPlanError:
                pass  # its runs solve directly and report their own error
        for run in todo:
            bases = {i: made[k] for i, k in needed_keys(run).items() if k in made}
            record(run, run_task(run, str(outdir), bases, write_outputs, threads))
    else:
        from distributed import as_completed  # optional dependency of this command
        client, cluster = _client(workers, scheduler)
        try:
            dashboard = getattr(client, "dashboard_link", None)
            if show_progress:
                print(f"sweep: Dask scheduler {client.scheduler.address}"
                      + (f", dashboard {dashboard}" if dashboard else ""), file=sys.stderr,
                      flush=True)
            # Runs that share a lead's unit solutions go in once those exist
            # (their path is all a run needs: no data moves between workers).
            bases: Dict[str, Optional[dict]] = {}
            basis_of = {client.submit(basis_job, run, index, str(outdir), threads,
                                      key=f"basis-{key}-{time.time_ns()}", pure=False): key
                        for key, (run, index, _) in shared.items()}
            waiting = [run for run in todo if needed_keys(run)]
            run_of = {}

            def submit(run: Run):
                given = {i: bases[k] for i, k in needed_keys(run).items() if bases.get(k)}
                future = client.submit(run_job, run, str(outdir), given, write_outputs, threads,
                                       key=f"run-{run.run_id}-{time.time_ns()}", pure=False)
                run_of[future] = run
                return future

            queue = as_completed(list(basis_of) + [submit(r) for r in todo if r not in waiting])
            for future in queue:
                if future in basis_of:
                    key = basis_of[future]
                    if future.status == "finished":
                        bases[key] = future.result()
                        solves += bases[key]["solves"]
                    else:  # its runs solve directly and say what went wrong there
                        bases[key] = None
                    ready = [r for r in waiting if all(k in bases for k in needed_keys(r).values())]
                    waiting = [r for r in waiting if r not in ready]
                    for run in ready:
                        queue.add(submit(run))
                    continue
                run = run_of[future]
                message = ""
                if future.status != "finished":  # the worker died, or Dask gave up on it
                    error = future.exception()
                    message = f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"
                record(run, read_row(outdir, run), message)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ordered = [rows[r.run_id] for r in sweep.runs if r.run_id in rows]
    table, parquet = _write_table(ordered, outdir)
    direct = sum(1 for r in todo for lead in r.case.leads
                 if any(c.state != "off" for c in lead.contacts))
    return SweepSummary(ordered, skipped, solves, direct, time.monotonic() - started, table,
                        parquet, dashboard)
