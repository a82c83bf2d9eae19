"""Render baseline of vtkDBSQuadView: the phantom with two leads (axial and
sagittal slices through the right target with slab-clipped leads, the MRI in
3D and the 3D scene with the leads), and the links between the views."""
import pytest

import conftest

from dbsplan import testing
from dbsplan.case import Contact, Lead
from dbsplan.views import leadviews, offscreen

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


def scene_pixels(view):
    """RGB of the 3D scene viewport (lower right quarter) as floats."""
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    grab = offscreen.grabber(view.GetRenderWindow())
    grab.Modified()
    grab.Update()
    out = grab.GetOutput()
    w, h, _ = out.GetDimensions()
    rgb = vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
    return rgb[: h // 2, w // 2:].astype(float)


def test_clip_plane_widget_moves_the_fused_cut():
    # The implicit plane widget in the 3D scene: turned on it replaces the
    # fixed coronal cut of the fused vtkDBSMultiVolumeMapper volume by its own
    # plane (same place, same picture); dragging it (injected mouse events)
    # moves that plane, the mapper clips with it and the picture changes;
    # turned off, the coronal cut is back.
    import numpy as np
    from vtkmodules.vtkRenderingCore import vtkRenderWindowInteractor
    import vtkmodules.vtkInteractionStyle  # noqa: F401
    from dbsplan.views import fusion
    from test_render_fused import phantom
    from test_widgets import display, drag
    masked, ct, ct_to_mri = phantom()
    volume = fusion.fused_volume(masked, ct, ct_to_mri, LEADS, sample_distance=1.5)
    mapper = volume.GetMapper()
    view = leadviews.quad_view(masked, LEADS, [12.0, -1.0, 0.0], (400, 400), scene_volume=volume)
    view.Render()
    fixed = scene_pixels(view)
    view.ClipPlaneWidgetOn()
    interactor = vtkRenderWindowInteractor()
    view.SetInteractor(interactor)
    interactor.Initialize()
    view.Render()
    plane = view.GetClipPlane()
    planes = mapper.GetClippingPlanes()
    assert planes.IsItemPresent(plane) and planes.GetNumberOfItems() == 1, "the widget's plane replaces the cut"
    assert np.abs(scene_pixels(view) - fixed).max() == 0, "same place, same picture"
    view.EnableInteraction()
    widget = view.GetClipWidget()
    assert widget.GetEnabled()
    # The picture with the lead widgets on and the plane widget hidden.
    widget.Off()
    view.Render()
    fixed = scene_pixels(view)
    widget.On()
    view.Render()
    rep = widget.GetRepresentation()
    before = np.array(plane.GetOrigin())
    renderer = view.GetRenderer(3)
    # Press on the plane 25 mm above its origin (away from the origin handle
    # and the lead widgets at the target) and drag up: the plane is pushed
    # along its normal.
    start = np.array(display(renderer, before + np.array([0.0, 0.0, 25.0])))
    drag(interactor, start, start + np.array([0.0, 25.0]), steps=5)
    after = np.array(plane.GetOrigin())
    assert abs(after[1] - before[1]) > 5.0, f"the plane did not move: {before} -> {after}"
    assert plane.GetNormal() == pytest.approx((0.0, -1.0, 0.0))
    assert np.array(plane.GetOrigin()) == pytest.approx(np.array(rep.GetOrigin()))
    widget.Off()
    view.Render()
    moved = scene_pixels(view)
    assert np.sqrt(((moved - fixed) ** 2).mean()) > 2.0, "moving the plane changes the fused picture"
    # A pick in the 3D scene viewport (lower right, its pixels offset in the
    # window) lands on the cut face, which now lies on the moved plane.
    point, normal = [0.0] * 3, [0.0] * 3
    x, y = 300, 100
    assert mapper.PickFirstHit(renderer, volume, x, y, point, normal)
    renderer.SetWorldPoint(*point, 1.0)
    renderer.WorldToDisplay()
    assert renderer.GetDisplayPoint()[:2] == pytest.approx((x + 0.5, y + 0.5), abs=0.05)
    assert plane.EvaluateFunction(point) == pytest.approx(0.0, abs=1e-2), "on the cut face"
    assert normal == pytest.approx((0.0, 1.0, 0.0), abs=1e-6)
    view.ClipPlaneWidgetOff()
    assert planes.IsItemPresent(plane) == 0 and planes.GetNumberOfItems() == 1
    view.Render()
    assert np.abs(scene_pixels(view) - fixed).max() == 0, "the coronal cut is back"
