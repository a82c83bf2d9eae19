"""Render baselines for leads: a close-up of every catalogue model (contacts
coloured by state, segments visible), and a lead crossing axial, sagittal,
coronal and oblique slices of the phantom (slab-clipped lead plus the exact
outline)."""
import textwrap

import numpy as np
import pytest

import conftest
from vtkmodules.vtkRenderingCore import vtkRenderer

from dbsplan import catalogue, testing
from dbsplan.case import Contact, Lead
from dbsplan.views import leadviews, offscreen, presets

THRESHOLD = 10.0
MODELS = catalogue.model_names()


def close_up_window(width=700, height=420):
    """Every model in its own viewport (4 x 2 grid), tip at the bottom,
    seen from 60 degrees off the reference direction so two segments show."""
    window = offscreen.offscreen_window((width, height))
    columns, rows = 4, 2
    for index, name in enumerate(MODELS):
        model = catalogue.find_model(name)
        states = [(1, "cathode", -2.0), (2 if not model.directional else 5, "anode", 1.0)]
        lead = leadviews.model_close_up(name, states)
        renderer = vtkRenderer()
        column, row = index % columns, index // columns
        renderer.SetViewport(column / columns, 1.0 - (row + 1) / rows,
                             (column + 1) / columns, 1.0 - row / rows)
        renderer.SetBackground(0.12, 0.13, 0.16)
        renderer.AddViewProp(leadviews.lead_actor(lead, resolution=96))
        renderer.AddViewProp(leadviews.caption(textwrap.fill(name, 16), 11))
        camera = renderer.GetActiveCamera()
        camera.ParallelProjectionOn()
        # The lead sits right of centre, leaving the upper left for the name.
        focus = np.array([0.0, 0.0, 6.5]) + 3.0 * np.array([0.5, 0.866, 0.0])
        camera.SetFocalPoint(*focus)
        camera.SetPosition(*(focus + 100.0 * np.array([-0.866, 0.5, 0.0])))
        camera.SetViewUp(0.0, 0.0, 1.0)
        camera.SetParallelScale(7.5)
        renderer.ResetCameraClippingRange()
        window.AddRenderer(renderer)
    legend = vtkRenderer()
    legend.SetViewport(0.75, 0.0, 1.0, 0.5)
    legend.SetBackground(0.12, 0.13, 0.16)
    legend.AddViewProp(leadviews.caption("orange: cathode\nblue: anode\nwhite: off\ngrey: insulation", 12))
    window.AddRenderer(legend)
    return window


def test_catalogue_models_close_up():
    assert len(MODELS) >= 7
    testing.compare_with_baseline(close_up_window(), "LeadModels", THRESHOLD)


def phantom_mri():
    return conftest.phantom_mri(96, 2.25)


LEAD = Lead(name="right", model="Medtronic 3389", target=[12.0, -3.0, -4.0], entry=[35.0, 25.0, 62.0],
            contacts=[Contact(index=1, state="cathode", amplitude=-2.0),
                      Contact(index=3, state="anode", amplitude=1.0)])


def slices_window(mri, actors, width=600, height=600):
    """Slices through the lead at s = 4 mm: axial (upper left), sagittal
    (upper right), coronal (lower left) and oblique, normal to the lead axis
    (lower right: the outline is the lead's circular cross-section)."""
    window = offscreen.offscreen_window((width, height))
    low, high = presets.intensity_window(mri, 1.0, 99.9)
    window_levels = (low, high + 0.4 * (high - low))
    lead = actors[0].GetLead()
    point = [0.0, 0.0, 0.0]
    lead.LeadToWorld((4.0, 0.0, 0.0), point)
    axis = [0.0, 0.0, 0.0]
    lead.GetAxis(axis)
    reference = [0.0, 0.0, 0.0]
    lead.GetReferenceDirection(reference)
    views = []
    for index, orientation in enumerate(("axial", "sagittal", "coronal", "oblique")):
        renderer, prop, overlays = leadviews.slice_renderer(
            mri, actors, point, orientation, window_levels, field_mm=24.0,
            normal=axis, view_up=reference)
        column, row = index % 2, index // 2
        renderer.SetViewport(column / 2.0, 0.5 - row / 2.0, (column + 1) / 2.0, 1.0 - row / 2.0)
        renderer.AddViewProp(leadviews.caption(orientation, 12))
        window.AddRenderer(renderer)
        views.append((renderer, prop, overlays))
    return window, views


def test_lead_crossing_axial_sagittal_coronal_and_oblique_slices():
    mri = phantom_mri()
    actor = leadviews.lead_actor(LEAD)
    window, _ = slices_window(mri, [actor])
    testing.compare_with_baseline(window, "LeadSlices", THRESHOLD)


def test_slab_follows_the_slice():
    """Moving or turning the slice plane moves both clipping planes and the
    cross-section, and the outline lies on the plane."""
    actor = leadviews.lead_actor(LEAD)
    from dbsplan.vtkDBSRendering import vtkDBSLeadSliceOverlay
    from vtkmodules.vtkCommonDataModel import vtkPlane
    plane = vtkPlane()
    plane.SetOrigin(0.0, 0.0, 5.0)
    plane.SetNormal(0.0, 0.0, 1.0)
    overlay = vtkDBSLeadSliceOverlay()
    overlay.SetLeadActor(actor)
    overlay.SetSlicePlane(plane)
    overlay.SetSlabThickness(3.0)
    assert overlay.GetNearPlane().GetOrigin() == pytest.approx((0.0, 0.0, 3.5))
    assert overlay.GetFarPlane().GetOrigin() == pytest.approx((0.0, 0.0, 6.5))
    assert overlay.GetFarPlane().GetNormal() == pytest.approx((0.0, 0.0, -1.0))
    for origin, normal in (((0.0, 0.0, 20.0), (0.0, 0.0, 1.0)),
                           ((20.0, 8.0, 20.0), (0.6, 0.0, 0.8))):
        plane.SetOrigin(*origin)
        plane.SetNormal(*normal)
        n = np.asarray(normal)
        assert np.asarray(overlay.GetNearPlane().GetOrigin()) == pytest.approx(np.asarray(origin) - 1.5 * n)
        assert np.asarray(overlay.GetFarPlane().GetNormal()) == pytest.approx(-n)
        cutter = overlay.GetCutter()
        cutter.Update()
        outline = cutter.GetOutput()
        assert outline.GetNumberOfPoints() > 20
        points = np.array([outline.GetPoint(i) for i in range(outline.GetNumberOfPoints())])
        assert np.abs((points - origin) @ n).max() < 1e-9
        # The outline is the lead's cross-section: within the lead radius of the axis.
        lead = actor.GetLead()
        radii = []
        for p in points:
            frame = [0.0, 0.0, 0.0]
            lead.WorldToLead(p, frame)
            radii.append(frame[1])
        assert max(radii) == pytest.approx(lead.GetModel().GetRadius(), abs=1e-9)
    overlay.SetSlabThickness(1e6)
    assert overlay.GetSlabThickness() == 100.0


def test_contact_colours_follow_state_and_visibility_hides_slices():
    from dbsplan.vtkDBSCore import vtkDBSLead
    actor = leadviews.lead_actor(LEAD)
    lead = actor.GetLead()
    rgb = [0.0, 0.0, 0.0]
    actor.GetPartColor(2, rgb)  # contact 1: cathode
    assert rgb == pytest.approx(actor.GetCathodeColor(), abs=1.0 / 255.0)
    actor.GetPartColor(4, rgb)  # contact 3: anode
    assert rgb == pytest.approx(actor.GetAnodeColor(), abs=1.0 / 255.0)
    lead.SetContact(1, vtkDBSLead.Off, 0.0, vtkDBSLead.Volt)
    actor.GetPartColor(2, rgb)
    assert rgb == pytest.approx(actor.GetOffColor(), abs=1.0 / 255.0)
    actor.GetPartColor(0, rgb)
    assert rgb == pytest.approx(actor.GetInsulationColor(), abs=1.0 / 255.0)
    from dbsplan.vtkDBSRendering import vtkDBSLeadSliceOverlay
    overlay = vtkDBSLeadSliceOverlay()
    overlay.SetLeadActor(actor)
    actor.SetVisibility(False)
    assert not overlay.GetSlabActor().GetVisibility()
    assert not overlay.GetOutlineActor().GetVisibility()
    actor.SetVisibility(True)
    assert overlay.GetOutlineActor().GetVisibility()
