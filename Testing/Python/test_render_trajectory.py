"""Render baseline of vtkDBSTrajectoryView: the probe's-eye view and the two
in-line views of the right phantom lead; the planes' geometry and letters."""
import numpy as np
import pytest

import conftest

from dbsplan import testing
from dbsplan.views import leadviews
from test_render_quadview import LEADS

THRESHOLD = 10.0


@pytest.fixture(scope="module")
def mri():
    return conftest.phantom_mri(96, 2.25)


def axis_of(lead):
    a = np.subtract(lead.entry, lead.target)
    return a / np.linalg.norm(a)


def test_trajectory_views_of_the_right_lead(mri):
    view = leadviews.trajectory_view(mri, LEADS, selected=1, depth=5.0)
    view.Render()
    testing.compare_with_baseline(view.GetRenderWindow(), "TrajectoryViews", THRESHOLD)


def test_planes_follow_the_lead_and_the_depth(mri):
    lead = LEADS[1]
    a = axis_of(lead)
    view = leadviews.trajectory_view(mri, LEADS, selected=1, depth=12.0, size=(300, 100))
    view.Render()
    probe = view.GetSlicePlane(0)
    # Perpendicular to the lead, 12 mm up from its target.
    assert np.abs(np.dot(probe.GetNormal(), a)) == pytest.approx(1.0)
    assert probe.GetOrigin() == pytest.approx(np.add(lead.target, 12.0 * a))
    # The in-line planes hold the axis (target and entry on both), and are
    # perpendicular to each other; in-line 1 holds the A-P direction.
    n1, n2 = np.array(view.GetSlicePlane(1).GetNormal()), np.array(view.GetSlicePlane(2).GetNormal())
    for k in (1, 2):
        plane = view.GetSlicePlane(k)
        assert plane.EvaluateFunction(lead.target) == pytest.approx(0.0, abs=1e-9)
        assert plane.EvaluateFunction(lead.entry) == pytest.approx(0.0, abs=1e-9)
    assert np.dot(n1, n2) == pytest.approx(0.0, abs=1e-12)
    assert np.dot(n1, [0.0, 1.0, 0.0]) == pytest.approx(0.0, abs=1e-12)
    # The probe's eye looks down the lead from the entry.
    camera = view.GetRenderer(0).GetActiveCamera()
    assert np.dot(camera.GetDirectionOfProjection(), a) == pytest.approx(-1.0)
    view.SetDepth(-3.0)
    view.Render()
    assert probe.GetOrigin() == pytest.approx(np.add(lead.target, -3.0 * a))
    # Moving the lead moves the views at the next render.
    vtk_lead = leadviews.vtk_lead(lead)
    view2 = leadviews.trajectory_view(mri, [vtk_lead], depth=0.0, size=(300, 100))
    view2.Render()
    vtk_lead.SetTarget(10.0, 0.0, 0.0)
    view2.Render()
    assert view2.GetSlicePlane(0).GetOrigin() == pytest.approx((10.0, 0.0, 0.0))


def test_place_views_moves_the_planes_without_a_frame(mri):
    # A host window re-places the views after a move and renders once itself.
    vtk_lead = leadviews.vtk_lead(LEADS[1])
    view = leadviews.trajectory_view(mri, [vtk_lead], depth=0.0, size=(300, 100))
    view.Render()
    frames = []
    view.GetRenderWindow().AddObserver("EndEvent", lambda obj, event: frames.append(event))
    vtk_lead.SetTarget(10.0, 0.0, 0.0)
    assert view.PlaceViews()
    assert view.GetSlicePlane(0).GetOrigin() == pytest.approx((10.0, 0.0, 0.0))
    assert view.GetSlicePlane(1).EvaluateFunction((10.0, 0.0, 0.0)) == pytest.approx(0.0, abs=1e-9)
    focal = view.GetRenderer(0).GetActiveCamera().GetFocalPoint()
    assert focal == pytest.approx((10.0, 0.0, 0.0))
    assert not frames, "PlaceViews renders nothing"
    empty = leadviews.trajectory_view(mri, [], size=(90, 30))
    errors = []
    empty.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    assert not empty.PlaceViews() and errors


def test_letters_of_the_oblique_views(mri):
    # The right lead runs up, forward and out (to the right): in-line 1 is
    # seen from the left with the entry up, so the top reads superior (then
    # anterior), the left anterior; in-line 2 in radiological: patient right
    # on the screen's left.
    view = leadviews.trajectory_view(mri, LEADS, selected=1, size=(300, 100))
    view.Render()
    assert view.GetOrientationLetters(1, 2)[0] == "S"
    assert view.GetOrientationLetters(1, 0)[0] == "A"
    assert view.GetOrientationLetters(2, 0)[0] == "R"
    assert view.GetOrientationLetters(0, 2)[0] == "A", "probe's eye: anterior up"
    view.SetDisplayConvention(1)
    view.Render()
    assert view.GetOrientationLetters(2, 0)[0] == "L"


def test_no_lead_is_an_error(mri):
    view = leadviews.trajectory_view(mri, [], size=(90, 30))
    errors = []
    view.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    view.Render()
    assert errors
