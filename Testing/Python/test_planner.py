# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The planner without its window: saving a plan (round trip of every case
in Resources/Cases, validation before writing, input paths from another
folder), the no-display exit, and the lead widgets of the quad view driven
by a vtkInteractorEventRecorder stream (recorded once, played back on a
fresh view: the drag moves the lead parallel to the slice, MoveParallel)."""
import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from vtkmodules.vtkRenderingCore import vtkInteractorEventRecorder, vtkRenderWindowInteractor
import vtkmodules.vtkInteractionStyle  # noqa: F401  (default interactor style)

import conftest
from dbsplan.case import Lead, load_case
from dbsplan.errors import CaseError
from dbsplan.planner import document
from dbsplan.resources import resource_dir
from dbsplan.views import leadviews
from dbsplan.vtkDBSCore import vtkDBSLead
from dbsplan.vtkDBSWidgets import vtkDBSLeadRepresentation

CASES = sorted((resource_dir() / "Cases").glob("*.json"))


def comparable(case):
    """A case's fields without its own path and raw text; paths resolved."""
    values = {}
    for f in dataclasses.fields(case):
        if f.name in ("path", "raw"):
            continue
        value = getattr(case, f.name)
        values[f.name] = value.resolve() if isinstance(value, Path) else value
    options = dict(values["field_options"])
    if options.get("conductivity"):
        options["conductivity"] = Path(options["conductivity"]).resolve()
    values["field_options"] = options
    return values


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_round_trip_of_every_bundled_case(path, tmp_path):
    assert CASES, "the bundled cases"
    plan = document.PlanDocument(path)
    saved = plan.save(tmp_path / path.name)
    again = load_case(saved)
    assert comparable(again) == comparable(plan.case)
    # Saving the saved case again changes nothing in the file.
    text = saved.read_text()
    document.PlanDocument(saved).save()
    assert saved.read_text() == text


def test_relative_inputs_follow_the_saved_case(tmp_path):
    mri = tmp_path / "images" / "t1.nii.gz"
    mri.parent.mkdir()
    mri.write_bytes(b"not read when validating")
    case = tmp_path / "cases" / "relative.json"
    case.parent.mkdir()
    case.write_text(json.dumps({"version": 1, "inputs": {"mri": "../images/t1.nii.gz"},
                                "outputs": ["mri"]}))
    elsewhere = tmp_path / "elsewhere" / "deep"
    elsewhere.mkdir(parents=True)
    saved = document.PlanDocument(case).save(elsewhere / "copy.json")
    assert json.loads(saved.read_text())["inputs"]["mri"] == "../../images/t1.nii.gz"
    assert load_case(saved).mri.resolve() == mri.resolve()


def test_an_invalid_plan_is_not_written(tmp_path):
    plan = document.PlanDocument(resource_dir() / "Cases" / "demo.json")
    lead = plan.leads[0]
    lead.SetEntry(*np.add(lead.GetTarget(), [0.0, 0.0, 5.0]))  # shorter than the contacts
    target = tmp_path / "bad.json"
    with pytest.raises(CaseError, match=r"leads\[0\]\.entry"):
        plan.save(target)
    assert not target.exists() and not list(tmp_path.iterdir())


def test_lead_state_round_trip():
    plan = document.PlanDocument(resource_dir() / "Cases" / "demo.json")
    lead = plan.leads[1]
    state = document.lead_state(lead)
    other = plan.duplicate(lead)
    assert other.GetName() == "right_2"
    assert document.lead_state(other) == {**state, "name": "right_2"}
    lead.SetContact(0, vtkDBSLead.Anode, 2.0, vtkDBSLead.MilliAmpere)
    document.apply_state(lead, state)
    assert document.lead_state(lead) == state


def test_plan_without_a_display_exits_2_with_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    result = subprocess.run([sys.executable, "-m", "dbsplan", "plan",
                             str(resource_dir() / "Cases" / "demo.json")],
                            capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs a display" in lines[0] and "dbsplan run" in lines[0]


def quad_view_scene():
    mri = conftest.phantom_mri(48, 4.5)
    lead = Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, -4.0],
                entry=[30.0, 20.0, 50.0])
    # The axial slice 4 mm up the lead, as the planner places it.
    axis = np.subtract(lead.entry, lead.target)
    focus = np.add(lead.target, 4.0 * axis / np.linalg.norm(axis))
    view = leadviews.quad_view(mri, [lead], focus, (400, 400), zoom=5.0)
    interactor = vtkRenderWindowInteractor()
    view.SetInteractor(interactor)
    interactor.Initialize()
    view.Render()
    view.EnableInteraction()
    for viewport in range(3):
        view.GetLeadWidget(0, viewport).GetLeadRepresentation().SetConstraintModeToMoveParallel()
    view.Render()
    return view, interactor


def test_recorded_widget_stream_moves_the_lead_parallel_to_the_slice(tmp_path):
    view, interactor = quad_view_scene()
    lead = view.GetLeadActor(0).GetLead()
    axial = view.GetRenderer(0)
    axial.SetWorldPoint(*lead.GetTarget(), 1.0)
    axial.WorldToDisplay()
    x, y = (int(round(v)) for v in axial.GetDisplayPoint()[:2])
    stream = tmp_path / "drag.log"
    recorder = vtkInteractorEventRecorder()
    recorder.SetInteractor(interactor)
    recorder.SetFileName(str(stream))
    recorder.On()
    recorder.Record()
    for event, dx in (("MouseMoveEvent", 0), ("LeftButtonPressEvent", 0), ("MouseMoveEvent", 10),
                      ("MouseMoveEvent", 20), ("MouseMoveEvent", 30),
                      ("LeftButtonReleaseEvent", 30)):
        interactor.SetEventInformation(x + dx, y, 0, 0, "", 0, None)
        interactor.InvokeEvent(event)
    recorder.Stop()
    recorder.Off()
    recorded = np.array(lead.GetTarget())
    text = stream.read_text()
    assert "LeftButtonPressEvent" in text and text.count("MouseMoveEvent") >= 4

    # Played back on a fresh view: the same move, parallel to the axial slice.
    view, interactor = quad_view_scene()
    lead = view.GetLeadActor(0).GetLead()
    player = vtkInteractorEventRecorder()
    player.SetInteractor(interactor)
    player.ReadFromInputStringOn()
    player.SetInputString(text)
    player.On()
    player.Play()
    player.Off()
    target = np.array(lead.GetTarget())
    assert np.allclose(target, recorded, atol=1e-9)
    assert target[2] == pytest.approx(-4.0, abs=1e-9), "depth kept: moved parallel to the slice"
    assert abs(target[0] - 12.0) > 2.0, "30 pixels at zoom 5 are millimetres"
    assert np.allclose(lead.GetEntry(), [30.0, 20.0, 50.0]), "the entry stays"


def test_constraint_mode_rejects_unknown_values():
    representation = vtkDBSLeadRepresentation()
    errors = []
    representation.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    representation.SetConstraintMode(7)
    assert errors and representation.GetConstraintMode() == vtkDBSLeadRepresentation.KeepOnPlane
    representation.SetConstraintModeToMoveParallel()
    assert representation.GetConstraintMode() == vtkDBSLeadRepresentation.MoveParallel
