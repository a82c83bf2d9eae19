"""Render baseline of vtkDBSQuadView: the phantom with two leads (axial and
sagittal slices through the right target with slab-clipped leads, the MRI in
3D and the 3D scene with the leads), and the links between the views."""
import pytest

import conftest

from dbsplan import leadviews, render, testing
from dbsplan.case import Contact, Lead

THRESHOLD = 10.0

LEADS = [
    Lead(name="left", model="Medtronic SenSight B33005", target=[-12.0, -3.0, -4.0],
         entry=[-35.0, 25.0, 62.0], contacts=[Contact(index=2, state="cathode", amplitude=-2.5)]),
    Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, -4.0], entry=[35.0, 25.0, 62.0],
         contacts=[Contact(index=2, state="cathode", amplitude=-3.0),
                   Contact(index=3, state="anode", amplitude=1.0)]),
]


def phantom_mri():
    return conftest.phantom_mri(96, 2.25)


@pytest.fixture(scope="module")
def mri():
    return phantom_mri()


def test_quad_view_of_the_phantom_with_two_leads(mri):
    view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], (600, 600))
    view.SetSliceFieldOfView(60.0)
    view.Render()
    testing.compare_with_baseline(view.GetRenderWindow(), "QuadViewPhantom", THRESHOLD)


def test_views_are_linked(mri, tmp_path):
    view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], (200, 200))
    view.Render()
    # The two 3D viewports share one camera; the slices share the planes.
    assert view.GetRenderer(2).GetActiveCamera() is view.GetRenderer(3).GetActiveCamera()
    view.SetFocus(0.0, 10.0, 20.0)
    assert view.GetAxialPlane().GetOrigin() == (0.0, 10.0, 20.0)
    assert view.GetSagittalPlane().GetOrigin() == (0.0, 10.0, 20.0)
    assert view.GetSceneCamera().GetFocalPoint() == pytest.approx((0.0, 10.0, 20.0))
    # The leads' slabs follow the slice planes.
    overlay_near = view.GetRenderer(0).GetActors()
    assert overlay_near.GetNumberOfItems() >= 4  # slab + outline per lead
    assert view.WritePNG(str(tmp_path / "quad.png"))
    assert (tmp_path / "quad.png").stat().st_size > 1000
    assert not list(tmp_path.glob(".tmp-*"))


def test_write_png_reports_a_bad_path(mri):
    view = leadviews.quad_view(mri, LEADS[:1], [12.0, -1.0, 0.0], (100, 100))
    errors = []
    view.AddObserver("ErrorEvent", lambda obj, event: errors.append(event))
    assert not view.WritePNG("/nonexistent/folder/quad.png")
    assert errors
