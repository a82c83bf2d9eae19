# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Sweeps (dbsplan.sweepfile, dbsplan.sweep, dbsplan.superposition): the
expansion and its errors, superposition against direct solves, a local Dask
cluster of 2 workers, a separate `dask scheduler` / `dask worker`, a run
that fails in the middle, and a resume after SIGKILL of the client."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dbsplan import sweep as sweeps
from dbsplan.cli import main
from dbsplan.sweepfile import SweepError, load_sweep

#: A lead field small enough for seconds per solve (coarse P1 in a 10 mm sphere).
FIELD = {"order": 1, "lead_cell_size": 0.6, "brain_cell_size": 4.0, "ground_radius": 10.0,
         "edge_cell_size": 0.0, "error_estimate": False}


def _case(folder: Path, contacts=None) -> Path:
    data = {"version": 1, "name": "tiny",
            "inputs": {"phantom": {"dimensions": [40, 40, 40], "spacing": [5.5, 5.5, 5.5]}},
            "leads": [{"name": "left", "model": "Medtronic 3389", "target": [-12, -3, -4],
                       "entry": [-35, 25, 62],
                       "contacts": contacts or [{"index": 1, "state": "cathode",
                                                 "amplitude": -2.0, "unit": "V"}]}],
            "field": FIELD, "outputs": ["field"]}
    path = folder / "case.json"
    path.write_text(json.dumps(data))
    return path


def _sweep(folder: Path, grid=None, runs=None, **extra) -> Path:
    _case(folder)
    data = {"version": 1, "cases": ["case.json"], "grid": grid or [], "runs": runs or [], **extra}
    path = folder / "sweep.json"
    path.write_text(json.dumps(data))
    return path


def _rows(folder: Path):
    with open(folder / "results.csv", newline="") as stream:
        return list(csv.DictReader(stream))


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    return env


# -- the sweep file ------------------------------------------------------------

def test_grid_times_list_expands_into_validated_runs(tmp_path):
    path = _sweep(tmp_path,
                  grid=[{"parameter": "leads.left.contacts.1.amplitude", "values": [-1, -2]},
                        {"parameter": "conductivity.brain", "values": [0.1, 0.2, 0.3]}],
                  runs=[{"leads.left.target_offset_mm": [1, 0, 0]}])
    sweep = load_sweep(path, tmp_path / "out")
    assert len(sweep.runs) == 7
    keys = {run.run_id for run in sweep.runs}
    assert len(keys) == 7
    offset = sweep.runs[-1]
    assert offset.case.leads[0].target == [-11.0, -3.0, -4.0]
    assert offset.case.leads[0].entry == [-34.0, 25.0, 62.0]
    brain = {r.case.field_settings().conductivity for r in sweep.runs[:6]}
    assert len(brain) == 3  # one table per conductivity, named by its contents
    # The same sweep gives the same keys (what a rerun finds).
    assert [r.run_id for r in load_sweep(path, tmp_path / "elsewhere").runs] == \
        [r.run_id for r in sweep.runs]


@pytest.mark.parametrize("grid, runs, expected", [
    ([{"parameter": "leads.nobody.contacts.1.amplitude", "values": [-1]}], [],
     "no lead 'nobody'"),
    ([{"parameter": "leads.left.contacts.1.amplitude", "values": [-1, -40]}], [],
     "leads[0].contacts[0].amplitude"),
    ([{"parameter": "leads.left.colour", "values": [1]}], [], "a lead parameter is"),
    ([{"parameter": "conductivity.bone", "values": [0.01]}], [], "no tissue 'bone'"),
    ([{"parameter": "field.order", "values": [3]}], [], "field.order"),
    ([{"parameter": "leads.left.contacts.1.amplitude", "values": []}], [], "non-empty"),
    ([], [{"leads.left.contacts.1.amplitude": -2.0}], "the same run as"),
])
def test_bad_sweeps_are_one_line_naming_the_run(tmp_path, grid, runs, expected):
    path = _sweep(tmp_path, grid=grid, runs=runs + ([{}] if expected == "the same run as" else []))
    with pytest.raises(SweepError) as error:
        load_sweep(path, tmp_path / "out")
    assert expected in str(error.value)
    assert "\n" not in str(error.value)


def test_cli_refuses_a_bad_sweep_with_exit_2(tmp_path, capsys):
    path = _sweep(tmp_path, grid=[{"parameter": "leads.left.contacts.9.state", "values": ["cathode"]}])
    assert main(["sweep", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "contacts" in err[0]


# -- superposition against direct solves ---------------------------------------

def test_superposition_equals_direct_solves(tmp_path):
    """Bipolar voltage and current control (the other contacts floating): the
    combined unit solutions give the direct solve's potentials, currents, VTA."""
    settings = [
        [{"index": 1, "state": "cathode", "amplitude": -2.0, "unit": "V"},
         {"index": 2, "state": "anode", "amplitude": 1.0, "unit": "V"}],
        [{"index": 1, "state": "cathode", "amplitude": -3.0, "unit": "mA"},
         {"index": 2, "state": "anode", "amplitude": 1.0, "unit": "mA"}],
        [{"index": 1, "state": "cathode", "amplitude": -2.0, "unit": "mA"},
         {"index": 2, "state": "anode", "amplitude": 2.0, "unit": "mA"}],
    ]
    path = _sweep(tmp_path, grid=[{"parameter": "leads.left.contacts", "values": settings}])
    sweep = load_sweep(path, tmp_path / "a")
    superposed = sweeps.run_sweep(sweep, tmp_path / "a", workers=0, show_progress=False)
    assert superposed.solves == 2 and superposed.direct_equivalent == 3
    assert all(r["method"] == "superposition" for r in superposed.rows)
    sweep.superposition = False
    direct = sweeps.run_sweep(sweep, tmp_path / "b", workers=0, show_progress=False)
    assert all(r["method"] == "direct" for r in direct.rows)
    for s, d in zip(superposed.rows, direct.rows):
        assert s["status"] == d["status"] == "ok"
        for key in d:
            if key.split(":")[0] in ("potential_v", "current_ma", "impedance_ohm"):
                assert s[key] == pytest.approx(d[key], rel=1e-6, abs=1e-9), key
        # The VTA by the solver's own rule on the same field: equal unless a
        # sub-cell sits on the threshold within the solver's tolerance.
        assert s["vta_mm3"] == pytest.approx(d["vta_mm3"], rel=1e-6)
    # Current control gives the currents asked for; voltage control the potentials.
    assert superposed.rows[2]["current_ma:left:1"] == pytest.approx(-2.0, rel=1e-9)
    assert superposed.rows[1]["current_ma:left:2"] == pytest.approx(1.0, rel=1e-9)
    assert superposed.rows[0]["potential_v:left:2"] == pytest.approx(1.0)


def test_target_structure_overlap(tmp_path):
    """Overlap with a structure: a box around the contact holds the whole VTA,
    a box far away none of it."""
    from dbsplan import imageio
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.util.numpy_support import numpy_to_vtk
    _case(tmp_path)
    for name, low in (("near.vti", -25.0), ("far.vti", 40.0)):
        image = vtkImageData()
        image.SetDimensions(26, 26, 26)
        image.SetSpacing(1, 1, 1)
        image.SetOrigin(low, -3 - 12.5, -4 - 12.5 + 6)
        image.GetPointData().SetScalars(numpy_to_vtk(np.ones(26 ** 3, np.uint8), deep=True))
        imageio.write_image(image, tmp_path / name)
    data = {"cases": [{"case": "case.json", "label": "near", "target_structure": "near.vti"},
                      {"case": "case.json", "label": "far", "target_structure": "far.vti"}]}
    (tmp_path / "s.json").write_text(json.dumps(data))
    summary = sweeps.run_sweep(load_sweep(tmp_path / "s.json", tmp_path / "o"), tmp_path / "o",
                               workers=0, show_progress=False)
    near, far = summary.rows
    assert near["vta_mm3"] > 1.0
    assert near["overlap_mm3"] == pytest.approx(near["vta_mm3"], rel=1e-9)
    assert far["overlap_mm3"] == 0.0


# -- Dask ----------------------------------------------------------------------

def test_local_cluster_of_two_workers_with_a_failing_run(tmp_path, capsys):
    """Two worker processes; one run's lead lies outside the MRI: its row
    says so, the others finish, the exit code is 1; a rerun does nothing."""
    path = _sweep(tmp_path, grid=[{"parameter": "leads.left.contacts.1.amplitude",
                                   "values": [-1.0, -2.0]}],
                  runs=[{"leads.left.target_offset_mm": [300, 0, 0]}])
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "2", "-q"]) == 1
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
    assert "outside" in rows[2]["error"]
    assert len({r["worker"] for r in rows}) >= 1
    assert float(rows[1]["vta_mm3"]) > float(rows[0]["vta_mm3"]) > 0
    assert main(["sweep", str(path), "-o", str(out), "--workers", "2"]) == 1
    assert "2 done earlier" in capsys.readouterr().out


def test_separate_scheduler_and_worker_processes(tmp_path):
    path = _sweep(tmp_path, grid=[{"parameter": "leads.left.contacts.1.unit",
                                   "values": ["V", "mA"]}])
    scheduler_file = tmp_path / "scheduler.json"
    env = _env()
    started = []
    try:
        started.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--no-dashboard",
             "--host", "127.0.0.1", "--port", "0", "--scheduler-file", str(scheduler_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert scheduler_file.exists(), "dask scheduler did not start"
        started.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--nthreads", "1",
             "--no-dashboard", "--scheduler-file", str(scheduler_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        address = json.loads(scheduler_file.read_text())["address"]
        out = tmp_path / "out"
        assert main(["sweep", str(path), "-o", str(out), "--scheduler", address, "-q"]) == 0
        rows = _rows(out)
        assert [r["status"] for r in rows] == ["ok", "ok"]
        # One worker process did everything (not this process).
        assert len({r["worker"] for r in rows}) == 1
        assert rows[0]["worker"] != f"{os.uname().nodename}:{os.getpid()}"
    finally:
        for process in reversed(started):
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def test_resume_after_sigkill_of_the_client(tmp_path):
    """Direct solves one after another on one worker; the client (and its
    cluster) killed after the first result: the rerun keeps what was done."""
    path = _sweep(tmp_path, grid=[{"parameter": "leads.left.target_offset_mm",
                                   "values": [[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [1.5, 0, 0]]}])
    out = tmp_path / "out"
    command = [sys.executable, "-m", "dbsplan", "sweep", str(path), "-o", str(out),
               "--workers", "1", "-q"]
    client = subprocess.Popen(command, env=_env(), start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not list(out.glob("*/result.json")):
        assert client.poll() is None, "the sweep ended before it could be interrupted"
        time.sleep(0.2)
    os.killpg(client.pid, signal.SIGKILL)
    client.wait()
    done = len(list(out.glob("*/result.json")))
    assert 1 <= done < 4
    rerun = subprocess.run(command[:-1], env=_env(), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert f"({done} done earlier" in rerun.stdout
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert not list(out.glob("*/.tmp-*"))


def test_the_solver_vta_rule_on_given_corner_fields():
    """vtkDBSFieldSolver.ActivatedVolumeOfCornerFields: a constant field is
    all in or all out; E = (x, 0, 0) on a tetrahedron splitting at x = t
    gives the closed-form fraction within the octasection's resolution;
    mismatched arrays are refused."""
    from dbsplan.superposition import activated_volume
    from dbsplan.vtkDBSField import vtkDBSFieldSolver
    from vtkmodules.util.numpy_support import numpy_to_vtk
    constant = np.tile([1.0, 0.0, 0.0], (2, 4, 1))
    assert activated_volume(constant, np.array([2.0, 3.0]), 0.5, 4) == pytest.approx(5.0)
    assert activated_volume(constant, np.array([2.0, 3.0]), 2.0, 4) == 0.0
    # Corners (0,0,0), (1,0,0), (0,1,0), (0,0,1); E_x = x: |E| >= 0.5 where x >= 0.5,
    # the corner tetrahedron x >= 0.5 holds (1 - 0.5)^3 = 1/8 of the volume.
    linear = np.array([[[0.0, 0, 0], [1.0, 0, 0], [0.0, 0, 0], [0.0, 0, 0]]])
    assert activated_volume(linear, np.array([1.0]), 0.5, 8) == pytest.approx(0.125, abs=0.005)
    bad = vtkDBSFieldSolver.ActivatedVolumeOfCornerFields(
        numpy_to_vtk(np.zeros((3, 12)), deep=True), numpy_to_vtk(np.ones(2), deep=True), 0.2, 4)
    assert bad == -1.0
