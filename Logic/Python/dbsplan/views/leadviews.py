"""Lead pictures: close-ups of catalogue models and slice views where leads
cross axial / sagittal / coronal / oblique slices.

The 3D lead is vtkDBSLeadActor (DBS::Rendering: vtkDBSLeadSource's mesh,
contacts coloured by state); in a slice view each lead is drawn clipped to a
slab around the slice plus its exact outline (vtkDBSLeadSliceOverlay), and
the slices are vtkImageSlice + vtkImageResliceMapper.
"""
from typing import Sequence

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkRenderingCore import vtkImageSlice, vtkRenderer, vtkTextActor
from vtkmodules.vtkRenderingImage import vtkImageResliceMapper
import vtkmodules.vtkRenderingFreeType  # noqa: F401  (text rendering: captions)
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL classes)
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (the quad view's GPU volume mapper)

from .. import imageio
from ..leads import STATES, vtk_lead
from ..vtkDBSCore import vtkDBSLead
from ..vtkDBSRendering import vtkDBSLeadActor, vtkDBSLeadSliceOverlay
from ..vtkDBSWidgets import vtkDBSQuadView, vtkDBSTrajectoryView
from .presets import INSULATION_COLOUR, STATE_COLOURS, volume_property

#: Slice normals and camera view-up vectors (RAS: +x right, +y anterior, +z superior).
ORIENTATIONS = {
    "axial": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "coronal": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "sagittal": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}


def lead_actor(lead, resolution: int = 48) -> vtkDBSLeadActor:
    """A vtkDBSLeadActor for a case lead (dbsplan.case.Lead) or a vtkDBSLead."""
    actor = vtkDBSLeadActor()
    actor.SetLead(lead if isinstance(lead, vtkDBSLead) else vtk_lead(lead))
    actor.SetResolution(resolution)
    return actor


def lead_actors(lead) -> list:
    """The lead as DBS::Rendering draws it: vtkDBSLeadSource's mesh
    (hemispherical tip, shaft, contacts exactly at their catalogue intervals,
    segments of directional leads) coloured by contact state."""
    actor = lead_actor(lead)
    actor.SetInsulationColor(*INSULATION_COLOUR)
    actor.SetCathodeColor(*STATE_COLOURS["cathode"])
    actor.SetAnodeColor(*STATE_COLOURS["anode"])
    actor.SetOffColor(*STATE_COLOURS["off"])
    return [actor]


def image_slice(image: vtkImageData, origin, normal, window):
    """vtkImageSlice of `image` on the plane (origin, normal), world mm."""
    plain, placement = imageio.axis_aligned_copy(image)
    mapper = vtkImageResliceMapper()
    mapper.SetInputData(plain)
    mapper.SliceFacesCameraOff()
    mapper.SliceAtFocalPointOff()
    mapper.GetSlicePlane().SetOrigin(*origin)
    mapper.GetSlicePlane().SetNormal(*normal)
    prop = vtkImageSlice()
    prop.SetMapper(mapper)
    prop.SetUserMatrix(placement)
    low, high = window
    prop.GetProperty().SetColorWindow(high - low)
    prop.GetProperty().SetColorLevel(0.5 * (high + low))
    prop.GetProperty().SetInterpolationTypeToLinear()
    return prop


def slice_renderer(image: vtkImageData, lead_actors, origin, orientation, window,
                   field_mm: float = 50.0, slab_mm: float = 2.0, normal=None, view_up=None):
    """A renderer showing one slice of `image` through `origin` with every
    lead clipped to a slab around it and outlined where the slice cuts it.
    `orientation` is axial, coronal or sagittal, or "oblique" with `normal`
    and `view_up` given. Returns (renderer, image slice, overlays)."""
    if orientation != "oblique":
        normal, view_up = ORIENTATIONS[orientation]
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    prop = image_slice(image, origin, normal, window)
    renderer = vtkRenderer()
    renderer.SetBackground(0.0, 0.0, 0.0)
    renderer.AddViewProp(prop)
    overlays = []
    plane = prop.GetMapper().GetSlicePlane()
    for actor in lead_actors:
        overlay = vtkDBSLeadSliceOverlay()
        overlay.SetLeadActor(actor)
        overlay.SetSlicePlane(plane)
        overlay.SetSlabThickness(slab_mm)
        overlay.AddToRenderer(renderer)
        overlays.append(overlay)
    camera = renderer.GetActiveCamera()
    camera.ParallelProjectionOn()
    camera.SetFocalPoint(*origin)
    camera.SetPosition(*(np.asarray(origin, float) + normal * 300.0))
    camera.SetViewUp(*view_up)
    camera.SetParallelScale(field_mm / 2.0)
    renderer.ResetCameraClippingRange()
    return renderer, prop, overlays


def caption(text: str, size: int = 12):
    """White text in the upper left corner of its viewport."""
    actor = vtkTextActor()
    actor.SetInput(text)
    actor.GetTextProperty().SetFontSize(size)
    actor.GetTextProperty().SetColor(0.92, 0.92, 0.92)
    actor.GetTextProperty().SetVerticalJustificationToTop()
    actor.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
    actor.GetPositionCoordinate().SetValue(0.03, 0.97)
    return actor


def model_close_up(model_name: str, states: Sequence[tuple] = ()) -> vtkDBSLead:
    """A vertical lead of `model_name` (tip at the origin, entry 60 mm up) with
    contact states [(index, 'cathode' | 'anode', amplitude), ...]."""
    lead = vtkDBSLead()
    lead.SetName(model_name.replace(" ", "_"))
    if not lead.SetModelName(model_name):
        raise ValueError(f"unknown electrode model '{model_name}'")
    lead.SetTarget(0.0, 0.0, 0.0)
    lead.SetEntry(0.0, 0.0, 60.0)
    for index, state, amplitude in states:
        lead.SetContact(index, STATES[state], amplitude, vtkDBSLead.Volt)
    return lead


#: The display convention of the quad view: 3D Slicer's default, radiological
#: (patient right on screen left in the axial and coronal views).
DISPLAY_CONVENTION = "radiological"


def quad_view(mri: vtkImageData, leads, focus, size=(800, 800), zoom: float = 1.0,
              scene_volume=None, convention: str = DISPLAY_CONVENTION, window=None):
    """vtkDBSQuadView of `mri` with the case leads, focused on `focus`, in
    Slicer's four-up layout: the whole head at `zoom` 1, zoomed about the
    focus above; the grey window from the tissue's 1st..99th percentiles
    (the view's automatic window) unless `window` (low, high) is given; the
    3D scene with the t1-cutaway preset; `convention` "radiological" or
    "neurological"; `scene_volume` (e.g. dbsplan.views.fusion.fused_volume)
    replaces the MRI in the 3D scene. `size` is the view's own window; pass
    None to embed it (then give it a window with SetRenderWindow)."""
    view = vtkDBSQuadView()
    view.SetImage(mri)
    if window is not None:
        view.SetSliceWindow(*window)
    view.SetVolumeProperty(volume_property(mri, "t1-cutaway"))
    for lead in leads:
        view.AddLead(lead if isinstance(lead, vtkDBSLead) else vtk_lead(lead))
    view.SetFocus(*focus)
    view.SetSliceZoom(zoom)
    if convention == "radiological":
        view.SetDisplayConventionToRadiological()
    elif convention == "neurological":
        view.SetDisplayConventionToNeurological()
    else:
        raise ValueError(f"display convention '{convention}': radiological or neurological")
    if size is not None:
        view.SetSize(*size)
    if scene_volume is not None:
        view.SetSceneVolume(scene_volume)
    return view


def trajectory_view(mri: vtkImageData, leads, selected: int = 0, depth: float = 0.0,
                    size=(900, 300), field_mm: float = 40.0,
                    convention: str = DISPLAY_CONVENTION, window=None):
    """vtkDBSTrajectoryView of `mri` following lead `selected` of `leads`:
    the probe's-eye slice `depth` mm from its target towards its entry
    (`field_mm` wide) and the two in-line slices holding the trajectory;
    every lead drawn. `size` None: no own window (give one with
    SetRenderWindow)."""
    view = vtkDBSTrajectoryView()
    view.SetImage(mri)
    if window is not None:
        view.SetSliceWindow(*window)
    for lead in leads:
        view.AddLead(lead if isinstance(lead, vtkDBSLead) else vtk_lead(lead))
    view.SetSelectedLead(selected)
    view.SetDepth(depth)
    view.SetFieldOfView(field_mm)
    if convention not in ("radiological", "neurological"):
        raise ValueError(f"display convention '{convention}': radiological or neurological")
    view.SetDisplayConvention(0 if convention == "radiological" else 1)
    if size is not None:
        view.SetSize(*size)
    return view
