"""Lead interaction tested offscreen by injected events: the toggle buttons
hide and show leads (and their slice overlays); the lead widget moves target
and entry in 3D, keeps them on the slice plane in a slice view, refuses a
move that makes the lead too short, and the lead mesh follows."""
import numpy as np
import pytest
from vtkmodules.vtkCommonDataModel import vtkPlane
from vtkmodules.vtkRenderingCore import vtkRenderer, vtkRenderWindowInteractor
import vtkmodules.vtkInteractionStyle  # noqa: F401  (default interactor style)

from dbsplan.case import Lead
from dbsplan.views import leadviews, offscreen
from dbsplan.vtkDBSRendering import vtkDBSLeadSliceOverlay, vtkDBSLeadSource
from dbsplan.vtkDBSWidgets import vtkDBSLeadToggleButtons, vtkDBSLeadWidget

LEADS = [Lead(name="left", model="Medtronic 3389", target=[-12.0, -3.0, -4.0], entry=[-20.0, 5.0, 40.0]),
         Lead(name="right", model="Medtronic 3387", target=[12.0, -3.0, -4.0], entry=[20.0, 5.0, 40.0])]


def scene(size=(400, 400)):
    window = offscreen.offscreen_window(size)
    renderer = vtkRenderer()
    window.AddRenderer(renderer)
    interactor = vtkRenderWindowInteractor()
    interactor.SetRenderWindow(window)
    interactor.Initialize()
    return window, renderer, interactor


def click(interactor, x, y):
    interactor.SetEventInformation(int(round(x)), int(round(y)), 0, 0, "", 0, None)
    interactor.InvokeEvent("MouseMoveEvent")
    interactor.InvokeEvent("LeftButtonPressEvent")
    interactor.InvokeEvent("LeftButtonReleaseEvent")


def drag(interactor, start, end, steps=5):
    interactor.SetEventInformation(int(round(start[0])), int(round(start[1])), 0, 0, "", 0, None)
    interactor.InvokeEvent("MouseMoveEvent")
    interactor.InvokeEvent("LeftButtonPressEvent")
    for t in np.linspace(0.0, 1.0, steps + 1)[1:]:
        x, y = (1 - t) * np.asarray(start) + t * np.asarray(end)
        interactor.SetEventInformation(int(round(x)), int(round(y)), 0, 0, "", 0, None)
        interactor.InvokeEvent("MouseMoveEvent")
    interactor.InvokeEvent("LeftButtonReleaseEvent")


def display(renderer, point):
    renderer.SetWorldPoint(*point, 1.0)
    renderer.WorldToDisplay()
    return renderer.GetDisplayPoint()[:2]


def test_toggle_buttons_hide_and_show_each_lead():
    window, renderer, interactor = scene()
    actors = [leadviews.lead_actor(lead) for lead in LEADS]
    overlay = vtkDBSLeadSliceOverlay()
    overlay.SetLeadActor(actors[1])
    for actor in actors:
        renderer.AddViewProp(actor)
    renderer.ResetCamera()
    buttons = vtkDBSLeadToggleButtons()
    buttons.SetInteractor(interactor)
    buttons.SetRenderer(renderer)
    for actor in actors:
        buttons.AddLead(actor)
    buttons.On()
    window.Render()
    assert buttons.GetNumberOfButtons() == 2
    centre = [0.0, 0.0]
    buttons.GetButtonCenter(1, centre)
    click(interactor, *centre)
    assert actors[0].GetVisibility() and not actors[1].GetVisibility()
    assert not overlay.GetSlabActor().GetVisibility(), "the slice overlay follows"
    assert buttons.GetButton(1).GetRepresentation().GetState() == 1
    click(interactor, *centre)
    assert actors[1].GetVisibility()
    buttons.GetButtonCenter(0, centre)
    click(interactor, *centre)
    assert not actors[0].GetVisibility() and actors[1].GetVisibility()
    # A click away from the buttons changes nothing.
    click(interactor, 300, 300)
    assert not actors[0].GetVisibility() and actors[1].GetVisibility()
    buttons.SetLeadVisible(0, True)
    assert actors[0].GetVisibility() and buttons.GetButton(0).GetRepresentation().GetState() == 0


def widget_scene(lead, camera_position, view_up):
    window, renderer, interactor = scene()
    actor = leadviews.lead_actor(lead)
    renderer.AddViewProp(actor)
    widget = vtkDBSLeadWidget()
    widget.SetInteractor(interactor)
    widget.SetLead(actor.GetLead())
    widget.SetCurrentRenderer(renderer)
    widget.On()
    camera = renderer.GetActiveCamera()
    camera.SetFocalPoint(0.0, 0.0, 15.0)
    camera.SetPosition(*camera_position)
    camera.SetViewUp(*view_up)
    renderer.ResetCamera()
    window.Render()
    return window, renderer, interactor, widget, actor


def test_widget_drags_the_target_in_3d_and_the_mesh_follows():
    lead = Lead(name="drag", model="Medtronic 3389", target=[0.0, 0.0, 0.0], entry=[0.0, 0.0, 30.0])
    window, renderer, interactor, widget, actor = widget_scene(lead, (0.0, -200.0, 15.0), (0.0, 0.0, 1.0))
    vtk_lead = actor.GetLead()
    source = vtkDBSLeadSource()
    source.SetLead(vtk_lead)
    source.Update()
    x_before = source.GetOutput().GetBounds()[1]
    start = display(renderer, (0.0, 0.0, 0.0))
    drag(interactor, start, (start[0] + 40, start[1]))
    target = np.array(vtk_lead.GetTarget())
    assert target[0] > 2.0, f"the target moved right (x = {target[0]})"
    assert abs(target[1]) < 1e-6, "camera looks along y: the drag stays in the view plane"
    assert vtk_lead.GetEntry() == pytest.approx((0.0, 0.0, 30.0)), "the entry stays"
    source.Update()
    assert source.GetOutput().GetBounds()[1] > x_before + 1.0, "the mesh followed the lead"


def test_widget_in_a_slice_view_keeps_handles_on_the_plane():
    lead = Lead(name="slice", model="Medtronic 3389", target=[0.0, 0.0, 0.0], entry=[0.0, 0.0, 30.0])
    window, renderer, interactor, widget, actor = widget_scene(lead, (0.0, -200.0, 15.0), (0.0, 0.0, 1.0))
    plane = vtkPlane()
    plane.SetOrigin(0.0, 2.0, 0.0)  # a coronal slice 2 mm anterior of the lead
    plane.SetNormal(0.0, 1.0, 0.0)
    widget.SetConstraintPlane(plane)
    start = display(renderer, (0.0, 0.0, 30.0))
    drag(interactor, start, (start[0] - 30, start[1] + 10))
    entry = np.array(actor.GetLead().GetEntry())
    target = np.array(actor.GetLead().GetTarget())
    assert entry[1] == pytest.approx(2.0) and target[1] == pytest.approx(2.0), "on the plane"
    assert entry[0] < -2.0, "the entry moved left"


def test_widget_refuses_a_too_short_lead():
    lead = Lead(name="short", model="Medtronic 3389", target=[0.0, 0.0, 0.0], entry=[0.0, 0.0, 30.0])
    window, renderer, interactor, widget, actor = widget_scene(lead, (0.0, -200.0, 15.0), (0.0, 0.0, 1.0))
    warnings = []
    widget.GetLeadRepresentation().AddObserver("WarningEvent", lambda obj, event: warnings.append(event))
    start = display(renderer, (0.0, 0.0, 30.0))
    end = display(renderer, (0.0, 0.0, 1.0))
    drag(interactor, start, end)
    length = np.linalg.norm(np.array(actor.GetLead().GetEntry()) - actor.GetLead().GetTarget())
    assert length >= actor.GetLead().GetModel().GetActiveLength()
    assert warnings, "the refused move is reported"


def test_quad_view_drag_in_the_axial_view_moves_the_lead_in_every_view():
    from dbsplan import imageio
    from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource
    source = vtkDBSHeadPhantomSource()
    source.SetDimensions(48, 48, 48)
    source.SetSpacing(4.5, 4.5, 4.5)
    source.Update()
    mri = imageio.vtkImageData()
    mri.DeepCopy(source.GetMRIOutput())
    # Oblique, so that in the axial view the entry handle is not on top of the target.
    lead = Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, 0.0], entry=[30.0, 20.0, 50.0])
    view = leadviews.quad_view(mri, [lead], [12.0, -3.0, 0.0], (400, 400), zoom=5.0)
    interactor = vtkRenderWindowInteractor()
    view.SetInteractor(interactor)
    interactor.Initialize()
    view.Render()
    view.EnableInteraction()
    view.Render()
    vtk_lead = view.GetLeadActor(0).GetLead()
    axial = view.GetRenderer(0)
    start = display(axial, vtk_lead.GetTarget())
    drag(interactor, start, (start[0] + 25, start[1] + 15))
    target = np.array(vtk_lead.GetTarget())
    assert target[2] == pytest.approx(0.0, abs=1e-9), "kept on the axial plane"
    # Radiological display: a drag to screen right moves the lead to patient left.
    assert target[0] < 10.0 and target[1] > -1.0, f"moved left and anterior: {target}"
    # The 3D scene's widget follows the lead.
    scene_handle = view.GetLeadWidget(0, 3).GetLeadRepresentation().GetPoint1WorldPosition()
    assert np.asarray(scene_handle) == pytest.approx(target)
    # The toggle button in the 3D scene hides the lead everywhere.
    centre = [0.0, 0.0]
    view.GetToggleButtons().GetButtonCenter(0, centre)
    click(interactor, *centre)
    assert not view.GetLeadActor(0).GetVisibility()
    for viewport in (0, 1):
        overlay = view.GetSliceOverlay(0, viewport)
        assert not overlay.GetSlabActor().GetVisibility()
        assert not overlay.GetOutlineActor().GetVisibility()
    click(interactor, *centre)
    assert view.GetLeadActor(0).GetVisibility()
    assert view.GetSliceOverlay(0, 1).GetOutlineActor().GetVisibility()
