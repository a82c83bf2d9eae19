"""Render baselines of vtkDBSQuadView: the phantom with two leads in Slicer's
four-up layout (axial, 3D, sagittal, coronal; letters, scale bars, legend,
display convention), the view embedded in a host's window beside a host
renderer, and the links between the views."""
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
    view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], (600, 600), zoom=1.5)
    view.Render()
    testing.compare_with_baseline(view.GetRenderWindow(), "QuadViewPhantom", THRESHOLD)


def test_views_are_linked(mri, tmp_path):
    view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], (200, 200))
    view.Render()
    # The slices share the planes.
    view.SetFocus(0.0, 10.0, 20.0)
    assert view.GetAxialPlane().GetOrigin() == (0.0, 10.0, 20.0)
    assert view.GetSagittalPlane().GetOrigin() == (0.0, 10.0, 20.0)
    assert view.GetCoronalPlane().GetOrigin() == (0.0, 10.0, 20.0)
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
    """RGB of the 3D scene viewport (upper right quarter) as floats."""
    import numpy as np
    from vtkmodules.util.numpy_support import vtk_to_numpy
    grab = offscreen.grabber(view.GetRenderWindow())
    grab.Modified()
    grab.Update()
    out = grab.GetOutput()
    w, h, _ = out.GetDimensions()
    rgb = vtk_to_numpy(out.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
    return rgb[h // 2:, w // 2:].astype(float)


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
    # Press on the plane 50 mm above its origin (away from the origin handle
    # and the lead widgets at the target; the whole head is in view) and drag
    # up: the plane is pushed along its normal.
    start = np.array(display(renderer, before + np.array([0.0, 0.0, 50.0])))
    drag(interactor, start, start + np.array([0.0, 25.0]), steps=5)
    after = np.array(plane.GetOrigin())
    assert abs(after[1] - before[1]) > 5.0, f"the plane did not move: {before} -> {after}"
    assert plane.GetNormal() == pytest.approx((0.0, -1.0, 0.0))
    assert np.array(plane.GetOrigin()) == pytest.approx(np.array(rep.GetOrigin()))
    widget.Off()
    view.Render()
    moved = scene_pixels(view)
    assert np.sqrt(((moved - fixed) ** 2).mean()) > 2.0, "moving the plane changes the fused picture"
    # A pick in the 3D scene viewport (upper right, its pixels offset in the
    # window) lands on the cut face, which now lies on the moved plane.
    point, normal = [0.0] * 3, [0.0] * 3
    x, y = 300, 300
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


def test_annotations_follow_the_camera_and_the_convention(mri):
    # Radiological (the default, as 3D Slicer): patient right on screen left
    # in the axial and coronal views; neurological: on the right. Sagittal:
    # anterior on the left either way. Letters are read from the cameras.
    view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], (400, 400))
    view.Render()
    letters = lambda v: [view.GetOrientationLetters(v, edge) for edge in range(4)]
    assert view.GetDisplayConvention() == view.Radiological
    assert letters(0) == ["R", "L", "A", "P"]
    assert letters(1) == ["A", "P", "S", "I"]
    assert letters(2) == ["R", "L", "S", "I"]
    view.SetDisplayConventionToNeurological()
    view.Render()
    assert letters(0) == ["L", "R", "A", "P"]
    assert letters(2) == ["L", "R", "S", "I"]
    # The right lead (x = +12) is drawn on the screen side its letter says.
    renderer = view.GetRenderer(0)
    renderer.SetWorldPoint(12.0, -3.0, 0.0, 1.0)
    renderer.WorldToDisplay()
    x = renderer.GetDisplayPoint()[0]
    centre = 0.5 * (renderer.GetViewport()[0] + renderer.GetViewport()[2]) * 400
    assert x > centre, "neurological: patient right on screen right"
    # Whole head at zoom 1: a 50 mm bar on a ~216 mm head; zoomed, shorter.
    assert view.GetScaleBarLength(0) == 50.0
    view.SetSliceZoom(4.0)
    view.Render()
    assert view.GetScaleBarLength(0) == 10.0
    # The focus keeps its place on screen while zooming.
    renderer.SetWorldPoint(12.0, -1.0, 0.0, 1.0)
    renderer.WorldToDisplay()
    zoomed = renderer.GetDisplayPoint()[:2]
    view.SetSliceZoom(1.0)
    view.Render()
    renderer.SetWorldPoint(12.0, -1.0, 0.0, 1.0)
    renderer.WorldToDisplay()
    assert renderer.GetDisplayPoint()[:2] == pytest.approx(zoomed, abs=0.5)
    # The legend names each lead, its model and its active contacts.
    legend = view.GetLegendText()
    assert "right: Medtronic 3389" in legend and "C2 cathode -3.0 V" in legend
    assert "C3 anode +1.0 V" in legend and "left: Medtronic SenSight B33005" in legend


def test_window_from_tissue_percentiles(mri):
    import numpy as np
    from dbsplan import imageio
    view = leadviews.quad_view(mri, [], [12.0, -1.0, 0.0], (100, 100))
    view.Render()
    window = [0.0, 0.0]
    view.GetSliceWindow(window)
    values = imageio.scalars(mri).astype(float)
    top = np.percentile(values, 99.5)
    tissue = values[values > values.min() + 0.1 * (top - values.min())]
    expected = np.percentile(tissue, [1.0, 99.0])
    assert window == pytest.approx(expected, rel=0.02)
    view.SetWindowPercentiles(5.0, 95.0)
    view.Render()
    view.GetSliceWindow(window)
    assert window == pytest.approx(np.percentile(tissue, [5.0, 95.0]), rel=0.02)
    view.SetSliceWindow(10.0, 20.0)
    view.Render()
    view.GetSliceWindow(window)
    assert window == [10.0, 20.0]


def test_embedded_in_a_host_window_with_its_own_renderer(mri):
    # A host's window (default multisampling is the host's business; off here
    # for stable pixels) holding a renderer of its own on the left third; the
    # view takes the right two thirds, and the host's interactor. Enabling
    # interaction before the first Render raises no error (cameras first).
    import numpy as np
    from vtkmodules.vtkCommonCore import vtkOutputWindow, vtkStringOutputWindow
    from vtkmodules.vtkRenderingCore import (vtkRenderWindow, vtkRenderWindowInteractor,
                                             vtkRenderer)
    import vtkmodules.vtkInteractionStyle  # noqa: F401
    log = vtkStringOutputWindow()
    previous = vtkOutputWindow.GetInstance()
    vtkOutputWindow.SetInstance(log)
    try:
        window = vtkRenderWindow()
        window.SetOffScreenRendering(1)
        window.SetMultiSamples(0)
        window.SetSize(750, 500)
        host = vtkRenderer()
        host.SetViewport(0.0, 0.0, 1.0 / 3.0, 1.0)
        host.SetBackground(0.6, 0.1, 0.1)
        window.AddRenderer(host)
        interactor = vtkRenderWindowInteractor()
        interactor.SetRenderWindow(window)
        view = leadviews.quad_view(mri, LEADS, [12.0, -1.0, 0.0], None, zoom=1.5)
        view.SetRenderWindow(window)
        view.SetViewportRectangle(1.0 / 3.0, 0.0, 1.0, 1.0)
        view.SetInteractor(interactor)
        interactor.Initialize()
        view.EnableInteraction()
        assert "ERROR" not in log.GetOutput(), log.GetOutput()
        view.Render()
        assert "ERROR" not in log.GetOutput(), log.GetOutput()
    finally:
        vtkOutputWindow.SetInstance(previous)
    assert view.GetRenderWindow() is window and interactor.GetRenderWindow() is window
    assert window.GetRenderers().IsItemPresent(host)
    assert window.GetSize() == (750, 500), "the host's window keeps its size"
    assert view.GetRenderer(0).GetViewport() == pytest.approx((1 / 3, 0.5, 2 / 3, 1.0))
    assert view.GetRenderer(3).GetViewport() == pytest.approx((2 / 3, 0.5, 1.0, 1.0))
    assert view.GetLeadWidget(1, 0).GetEnabled()
    image = offscreen.capture(window)
    w, h, _ = image.GetDimensions()
    rgb = offscreen.numpy_view(image).reshape(h, w, -1)[:, :, :3]
    # The host's renderer still shows its background on the left third.
    left = rgb[:, : 240].reshape(-1, 3).astype(float).mean(axis=0)
    assert left == pytest.approx([0.6 * 255, 0.1 * 255, 0.1 * 255], abs=2.0)
    testing.compare_with_baseline(window, "QuadViewEmbedded", THRESHOLD)
    # A host renderer given for one viewport keeps the host's layout.
    mine = vtkRenderer()
    mine.SetViewport(0.0, 0.0, 1.0 / 3.0, 0.5)
    view.SetRenderer(1, mine)
    view.Render()
    assert view.GetRenderer(1) is mine and mine.GetViewport() == pytest.approx((0, 0, 1 / 3, 0.5))
    assert window.GetRenderers().IsItemPresent(mine)
    assert view.GetOrientationLetters(1, 0) == "A"
