# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""reconstruction.png: planned and implanted leads in two colours, with their
active contacts, seen from anterior (coronal) and from the right (sagittal);
the implanted lead's fitted trajectory drawn as a thin tube and each planned
target as a small sphere."""
from pathlib import Path
from typing import Sequence

import numpy as np
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkFiltersCore import vtkTubeFilter
from vtkmodules.vtkFiltersSources import vtkSphereSource
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper, vtkRenderer
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL classes)

from ..leads import STATES, UNITS
from ..vtkDBSCore import vtkDBSLead
from .leadviews import caption, lead_actor
from .offscreen import capture, check_not_blank, offscreen_window, write_png
from .presets import STATE_COLOURS
from .scene import BACKGROUND

#: Insulation colours of the two kinds of lead.
PLANNED_COLOUR = (0.35, 0.62, 0.95)
IMPLANTED_COLOUR = (0.95, 0.72, 0.25)


def implanted_lead(entry: dict) -> vtkDBSLead:
    """A vtkDBSLead from a reconstructed case-file lead (dbsplan.reconstruction.lead_entries)."""
    lead = vtkDBSLead()
    lead.SetName(entry["name"])
    lead.SetModelName(entry["model"])
    lead.SetTarget(*entry["target"])
    lead.SetEntry(*entry["entry"])
    lead.SetRotation(entry.get("rotation_deg", 0.0))
    for c in entry.get("contacts", []):
        lead.SetContact(c["index"], STATES[c["state"]], c.get("amplitude", 0.0),
                        UNITS[c.get("unit", "V")])
    return lead


def _coloured(lead, insulation) -> vtkActor:
    actor = lead_actor(lead)
    actor.SetInsulationColor(*insulation)
    actor.SetCathodeColor(*STATE_COLOURS["cathode"])
    actor.SetAnodeColor(*STATE_COLOURS["anode"])
    actor.SetOffColor(*STATE_COLOURS["off"])
    return actor


def _tube(points, colour, radius=0.15) -> vtkActor:
    pts = vtkPoints()
    lines = vtkCellArray()
    lines.InsertNextCell(len(points))
    for p in points:
        lines.InsertCellPoint(pts.InsertNextPoint(*p))
    poly = vtkPolyData()
    poly.SetPoints(pts)
    poly.SetLines(lines)
    tube = vtkTubeFilter()
    tube.SetInputData(poly)
    tube.SetRadius(radius)
    tube.SetNumberOfSides(12)
    mapper = vtkPolyDataMapper()
    mapper.SetInputConnection(tube.GetOutputPort())
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(*colour)
    return actor


def _sphere(centre, colour, radius=0.5) -> vtkActor:
    source = vtkSphereSource()
    source.SetCenter(*centre)
    source.SetRadius(radius)
    source.SetThetaResolution(24)
    source.SetPhiResolution(16)
    mapper = vtkPolyDataMapper()
    mapper.SetInputConnection(source.GetOutputPort())
    actor = vtkActor()
    actor.SetMapper(mapper)
    actor.GetProperty().SetColor(*colour)
    return actor


def _legend():
    actor = caption("blue: planned, gold: implanted (CT)\nthin gold: fitted centre line\n"
                    "contacts orange / blue: cathode / anode\nwhite ball: planned target", 11)
    actor.GetTextProperty().SetVerticalJustificationToBottom()
    actor.GetPositionCoordinate().SetValue(0.01, 0.01)
    return actor


def comparison_picture(planned: Sequence, implanted: Sequence[dict], path: Path,
                       column_size=(300, 560), field_mm: float = 36.0) -> Path:
    """Writes the picture: for each implanted lead (case-file lead dicts of
    dbsplan.reconstruction.lead_entries) two close-ups around its tip, seen
    from anterior (coronal) and from the right (sagittal), with the `planned`
    case lead (dbsplan.case.Lead) whose target is nearest its tip;
    `field_mm` is the height of each view."""
    views = [("coronal, from anterior", (0.0, 1.0, 0.0)),
             ("sagittal, from the right", (1.0, 0.0, 0.0))]
    columns = max(1, len(implanted)) * len(views)
    window = offscreen_window((column_size[0] * columns, column_size[1]))
    column = 0
    for entry in implanted:
        axis = np.subtract(entry["entry"], entry["target"])
        axis = axis / np.linalg.norm(axis)
        focus = np.asarray(entry["tip"], float) + 0.35 * field_mm * axis
        # Each lead's columns show it and the planned lead nearest its tip.
        nearest = min(planned, key=lambda p: np.linalg.norm(np.subtract(p.target, entry["tip"])),
                      default=None)
        for title, direction in views:
            renderer = vtkRenderer()
            renderer.SetViewport(column / columns, 0.0, (column + 1) / columns, 1.0)
            renderer.SetBackground(*BACKGROUND)
            if nearest is not None:
                renderer.AddActor(_coloured(nearest, PLANNED_COLOUR))
                renderer.AddActor(_sphere(nearest.target, (1.0, 1.0, 1.0)))
            renderer.AddActor(_coloured(implanted_lead(entry), IMPLANTED_COLOUR))
            renderer.AddActor(_tube(entry["trajectory"], IMPLANTED_COLOUR))
            renderer.AddActor2D(caption(f"{entry['name']}\n{title}", 12))
            if column == 0:
                renderer.AddActor2D(_legend())
            camera = renderer.GetActiveCamera()
            camera.ParallelProjectionOn()
            camera.SetFocalPoint(*focus)
            camera.SetPosition(*(focus + 300.0 * np.asarray(direction)))
            camera.SetViewUp(0.0, 0.0, 1.0)
            camera.SetParallelScale(field_mm / 2.0)
            renderer.ResetCameraClippingRange()
            window.AddRenderer(renderer)
            column += 1
    window.Render()
    image = capture(window)
    check_not_blank(image, "reconstruction picture")
    return write_png(image, path)
