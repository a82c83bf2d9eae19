# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""A scripted session of the planner window (pytest-qt, under the launcher's
Xvfb): the demo case opens, the live field's unit fields are computed in
their worker process (a coarse mesh, into a temporary cache), the left lead
is dragged 3 mm in the axial view by mouse events sent to the VTK widget,
contact 1 is set through the contacts table (the VTA grows with the
amplitude), undo and redo, Save writes the case, and the whole window is
compared with its baseline image."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PyQt5 import QtCore, QtGui, QtWidgets
from vtkmodules.vtkIOImage import vtkPNGReader
from vtkmodules.vtkTestingRendering import vtkTesting

from dbsplan import testing
from dbsplan.case import load_case
from dbsplan.resources import resource_dir
from dbsplan.planner.window import PlannerWindow
from dbsplan.vtkDBSWidgets import vtkDBSQuadView

#: A quick unit-field mesh (the method is exact for any mesh; the benchmark
#: uses the case's own settings).
COARSE = {"lead_cell_size": 0.6, "spacing": 0.25, "margin": 6.0, "near_radius": 0.0}
THRESHOLD = 15.0


@pytest.fixture
def window(qtbot, tmp_path):
    case = tmp_path / "demo.json"
    shutil.copyfile(resource_dir() / "Cases" / "demo.json", case)
    w = PlannerWindow(case, tmp_path / "out", unit_overrides=COARSE,
                      cache_folder=tmp_path / "cache")
    qtbot.addWidget(w)
    w.show()
    w.vtk_widget.Initialize()
    qtbot.waitExposed(w)
    assert w.precomputing, "an empty cache: the unit fields are computed in a worker"
    qtbot.waitUntil(lambda: not w.precomputing and len(w.lives) == 2, timeout=240000)
    return w


def send_mouse(widget, kind, x, y, buttons):
    button = QtCore.Qt.LeftButton if kind != QtCore.QEvent.MouseMove else QtCore.Qt.NoButton
    event = QtGui.QMouseEvent(kind, QtCore.QPointF(x, y), button, buttons, QtCore.Qt.NoModifier)
    QtWidgets.QApplication.sendEvent(widget, event)


def drag(widget, start, end, steps=6):
    """Press, move in steps and release the left button, in widget pixels;
    returns the number of frames the release drew."""
    send_mouse(widget, QtCore.QEvent.MouseMove, *start, QtCore.Qt.NoButton)
    send_mouse(widget, QtCore.QEvent.MouseButtonPress, *start, QtCore.Qt.LeftButton)
    for t in np.linspace(0.0, 1.0, steps + 1)[1:]:
        x, y = (1 - t) * np.asarray(start, float) + t * np.asarray(end, float)
        send_mouse(widget, QtCore.QEvent.MouseMove, round(x), round(y), QtCore.Qt.LeftButton)
    frames = []
    window = widget.GetRenderWindow()
    tag = window.AddObserver("EndEvent", lambda *_: frames.append(1))
    send_mouse(widget, QtCore.QEvent.MouseButtonRelease, *end, QtCore.Qt.NoButton)
    window.RemoveObserver(tag)
    return len(frames)


def to_widget(w, renderer, point):
    """World point -> pixel of the VTK widget (Qt's y runs down)."""
    renderer.SetWorldPoint(*point, 1.0)
    renderer.WorldToDisplay()
    x, y, _ = renderer.GetDisplayPoint()
    return round(x), w.render_window.GetSize()[1] - 1 - round(y)


def to_world_in_plane(w, renderer, pixel, plane_point):
    """Pixel -> world point on the view plane through `plane_point`."""
    renderer.SetWorldPoint(*plane_point, 1.0)
    renderer.WorldToDisplay()
    depth = renderer.GetDisplayPoint()[2]
    renderer.SetDisplayPoint(pixel[0], w.render_window.GetSize()[1] - 1 - pixel[1], depth)
    renderer.DisplayToWorld()
    world = np.array(renderer.GetWorldPoint())
    return world[:3] / world[3]


def compare_window(w, name):
    """The whole Qt window as the X server shows it, against a baseline."""
    QtWidgets.QApplication.processEvents()
    path = testing.temporary_dir() / f"{name}.grab.png"
    assert QtWidgets.QApplication.primaryScreen().grabWindow(w.winId()).save(str(path))
    baseline = testing.baseline_dir() / f"{name}.png"
    if not baseline.is_file():
        shutil.copyfile(path, testing.temporary_dir() / f"{name}.png")
        raise AssertionError(f"no baseline {baseline}; look at {path} and accept it with "
                             f"cp {path} {baseline}")
    reader = vtkPNGReader()
    reader.SetFileName(str(path))
    check = vtkTesting()
    for argument in ("-T", str(testing.temporary_dir()), "-V", str(baseline)):
        check.AddArgument(argument)
    result = check.RegressionTest(reader, THRESHOLD)
    assert result == vtkTesting.PASSED, f"{name}: the window differs from {baseline} (see " \
                                        f"{testing.temporary_dir()})"


def test_scripted_session(window, qtbot, tmp_path):
    w = window
    assert w.size() == QtCore.QSize(1280, 800)
    assert "live, exact in homogeneous tissue" in w.field_label.text()
    lead = w.selected_lead()
    assert lead.GetName() == "left"
    before = np.array(lead.GetTarget())
    axial = w.quad.GetRenderer(vtkDBSQuadView.Axial)
    start = to_widget(w, axial, before)
    end = to_widget(w, axial, before + [3.0, 0.0, 0.0])
    assert abs(end[0] - start[0]) >= 8, "3 mm are several pixels at this zoom"
    # What the pixels of the drag are in mm on the plane of the handle.
    moved = to_world_in_plane(w, axial, end, before) - to_world_in_plane(w, axial, start, before)
    assert abs(np.linalg.norm(moved) - 3.0) < 0.3 and abs(moved[2]) < 1e-6
    # The release draws one frame, with the slices and trajectory views re-placed.
    assert drag(w.vtk_widget, start, end) == 1
    after = np.array(lead.GetTarget())
    assert np.allclose(after, before + moved, atol=0.1), f"{after} != {before} + {moved}"
    assert np.allclose(w.trajectory.GetSlicePlane(0).GetOrigin(), after), "probe's eye at the tip"
    assert np.allclose(w.quad.GetAxialPlane().GetOrigin(), w.doc.focus_of(lead))
    QtWidgets.QApplication.processEvents()
    assert w.interactor.GetEnableRender(), "rendering is back on after the release"
    assert np.allclose(lead.GetEntry(), [-35.0, 25.0, 62.0]), "the entry stays (MoveParallel)"
    assert [b.value() for b in w.target_boxes] == pytest.approx(list(after), abs=0.006)
    assert w.undo_stack.count() == 1 and w.undo_stack.undoText() == "drag lead"
    # The live field follows the lead: its matrix carries the new target.
    live = w.lives[id(lead)]
    assert np.allclose(live.matrix()[:3, 3], after)

    # Contact 1 through the contacts table: the VTA grows with the amplitude.
    amplitude = w.contacts.cellWidget(1, 1)
    volumes = []
    for value in (-1.0, -3.0, -2.0):
        amplitude.setValue(value)
        volumes.append(live.vta_mm3)
        assert lead.GetContactAmplitude(1) == pytest.approx(value)
    assert volumes[0] < volumes[2] < volumes[1], volumes
    assert f"VTA {volumes[2]:.1f} mm³" in w.field_label.text()
    # The three amplitude steps merged into one undo step.
    assert w.undo_stack.count() == 2
    w.undo_stack.undo()
    assert lead.GetContactAmplitude(1) == pytest.approx(-2.5)
    w.undo_stack.undo()
    assert np.allclose(lead.GetTarget(), before)
    w.undo_stack.redo()
    w.undo_stack.redo()
    assert np.allclose(lead.GetTarget(), after) and lead.GetContactAmplitude(1) == pytest.approx(-2.0)

    save = next(a for a in w.findChildren(QtWidgets.QToolBar)[0].actions() if a.text() == "Save")
    save.trigger()
    saved = load_case(w.doc.path)
    left = next(l for l in saved.leads if l.name == "left")
    assert np.allclose(left.target, after, atol=1e-9)
    assert np.allclose(left.target, before + moved, atol=0.1)
    assert [(c.index, c.state, c.amplitude, c.unit) for c in left.contacts] == \
        [(1, "cathode", -2.0, "V")]
    right = next(l for l in saved.leads if l.name == "right")
    assert right.target == [12.0, -3.0, -4.0]
    assert json.loads(Path(w.doc.path).read_text())["outputs"][0] == "mri"

    w.render(still=True, moved=True)
    compare_window(w, "PlannerWindow")

    # Run: the batch outputs of the plan in another process, with progress; Cancel stops it.
    qtbot.mouseClick(w.run_button, QtCore.Qt.LeftButton)
    assert w.run_process is not None and not w.run_button.isEnabled()
    qtbot.waitUntil(lambda: w.run_label.text().startswith("[1/"), timeout=60000)
    assert (tmp_path / "out" / "demo.plan.json").is_file(), "the plan as run is kept beside its outputs"
    qtbot.mouseClick(w.cancel_button, QtCore.Qt.LeftButton)
    qtbot.waitUntil(lambda: w.run_process is None, timeout=30000)
    assert "stopped" in w.run_label.text() and w.run_button.isEnabled()

    # A click (no move) on the right lead's tip handle in the axial view
    # selects that lead; the slices and trajectory views follow it in one frame.
    right_lead = w.doc.leads[1]
    tip = to_widget(w, axial, np.array(right_lead.GetTarget()))
    x0, y0, x1, y1 = axial.GetViewport()
    width, height = w.render_window.GetSize()
    assert x0 * width < tip[0] < x1 * width and (1 - y1) * height < tip[1] < (1 - y0) * height, \
        "the right lead's tip is in the axial view"
    send_mouse(w.vtk_widget, QtCore.QEvent.MouseMove, *tip, QtCore.Qt.NoButton)
    send_mouse(w.vtk_widget, QtCore.QEvent.MouseButtonPress, *tip, QtCore.Qt.LeftButton)
    frames = []
    tag = w.render_window.AddObserver("EndEvent", lambda *_: frames.append(1))
    send_mouse(w.vtk_widget, QtCore.QEvent.MouseButtonRelease, *tip, QtCore.Qt.NoButton)
    w.render_window.RemoveObserver(tag)
    assert len(frames) == 1
    assert w.selected_lead() is right_lead and w.undo_stack.count() == 2, "selected, not moved"
    assert right_lead.GetTarget() == (12.0, -3.0, -4.0)
    assert np.allclose(w.trajectory.GetSlicePlane(0).GetOrigin(), right_lead.GetTarget())
    assert np.allclose(w.quad.GetAxialPlane().GetOrigin(), w.doc.focus_of(right_lead))
    assert w.lead_list.currentRow() == 1


def test_approximate_field_is_replaced_by_the_exact_solve_after_a_pause(qtbot, tmp_path):
    """Insulating inactive contacts: the unit fields (which float them) are
    only an approximation; the window says so, and after a pause the exact
    solve of the lead (another process) replaces it and the label says that."""
    data = json.loads((resource_dir() / "Cases" / "demo.json").read_text())
    data["field"] = {"ground_radius": 8.0, "lead_cell_size": 0.6, "inactive_contacts": "insulating"}
    data["leads"] = data["leads"][:1]
    case = tmp_path / "insulating.json"
    case.write_text(json.dumps(data))
    w = PlannerWindow(case, tmp_path / "out", unit_overrides=COARSE, cache_folder=tmp_path / "cache")
    qtbot.addWidget(w)
    w.show()
    qtbot.waitUntil(lambda: len(w.lives) == 1, timeout=240000)
    w.update_field_label()
    assert "APPROXIMATE (inactive contacts insulate" in w.field_label.text()
    lead = w.selected_lead()
    live = w.lives[id(lead)]
    approximate = live.magnitude.copy()
    w.set_contact(1, "cathode", -3.0)
    assert w.pause_timer.isActive()
    qtbot.waitUntil(lambda: w.exact_job is not None, timeout=5000)
    qtbot.waitUntil(lambda: id(lead) in w.exact_shown, timeout=240000)
    assert "exact FEM solve of this lead" in w.field_label.text()
    exact = live.magnitude
    # Insulating neighbours change the field near the lead: not the live one
    # (scaled to -3 V), yet the same order of magnitude.
    assert not np.allclose(exact, 1.2 * approximate, rtol=1e-3, atol=1e-4)
    assert 0.5 < exact.max() / (1.2 * approximate.max()) < 2.0
    # An edit cancels nothing visible: back to the live field, labelled approximate.
    w.set_contact(1, "cathode", -2.0)
    assert id(lead) not in w.exact_shown and "APPROXIMATE" in w.field_label.text()
    w.close()
