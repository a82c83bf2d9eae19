# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The live field drawn in the planner's views (no Qt): the VTA surface of a
lead's LiveField in the 3D scene and its outline in every slice view.

The |E| lattice of dbsplan.livefield is in the lead's frame; the iso-surface
at the VTA threshold (vtkFlyingEdges3D) is placed in the world by the lead's
matrix (vtkTransformPolyDataFilter), so a moved lead changes one matrix and
an amplitude change re-runs the contour on the updated lattice. Each slice
view cuts the placed surface with its own slice plane (vtkCutter: the plane
the view already moves), drawn a little towards the camera so it stays in
front of the image slice.
"""
import numpy as np
from vtkmodules.vtkCommonTransforms import vtkTransform
from vtkmodules.vtkFiltersCore import vtkCutter, vtkFlyingEdges3D
from vtkmodules.vtkFiltersGeneral import vtkTransformPolyDataFilter
from vtkmodules.vtkRenderingCore import vtkActor, vtkPolyDataMapper

#: Colour of the VTA (surface and outlines): the fused picture's yellow shell.
VTA_COLOUR = (1.0, 0.85, 0.1)


class FieldOverlay:
    """The VTA of one LiveField in a set of renderers."""

    def __init__(self, live):
        self.live = live
        self.contour = vtkFlyingEdges3D()
        self.contour.SetInputData(live.image)
        self.contour.SetValue(0, live.threshold)
        self.contour.ComputeNormalsOn()
        self.transform = vtkTransform()
        self.placed = vtkTransformPolyDataFilter()
        self.placed.SetInputConnection(self.contour.GetOutputPort())
        self.placed.SetTransform(self.transform)
        self.surface = vtkActor()
        mapper = vtkPolyDataMapper()
        mapper.SetInputConnection(self.placed.GetOutputPort())
        mapper.ScalarVisibilityOff()
        self.surface.SetMapper(mapper)
        self.surface.GetProperty().SetColor(*VTA_COLOUR)
        self.surface.GetProperty().SetOpacity(0.55)
        self.outlines = []   # (renderer, actor)
        self.renderers = []
        self.moved()

    def add_to_scene(self, renderer) -> None:
        renderer.AddActor(self.surface)
        self.renderers.append((renderer, self.surface))

    def add_to_slice(self, renderer, plane) -> None:
        """An outline of the VTA where `plane` (the view's own slice plane) cuts it."""
        cutter = vtkCutter()
        cutter.SetInputConnection(self.placed.GetOutputPort())
        cutter.SetCutFunction(plane)
        mapper = vtkPolyDataMapper()
        mapper.SetInputConnection(cutter.GetOutputPort())
        mapper.ScalarVisibilityOff()
        actor = vtkActor()
        actor.SetMapper(mapper)
        actor.GetProperty().SetColor(*VTA_COLOUR)
        actor.GetProperty().SetLineWidth(2.0)
        actor.GetProperty().LightingOff()
        # 1 mm towards the camera: in front of the image slice on the plane.
        direction = np.asarray(renderer.GetActiveCamera().GetDirectionOfProjection())
        actor.SetPosition(*(-1.0 * direction))
        renderer.AddActor(actor)
        self.outlines.append((renderer, actor, cutter))
        self.renderers.append((renderer, actor))

    def moved(self) -> None:
        """The lead moved or turned: place the surface by its matrix."""
        self.transform.SetMatrix(self.live.vtk_matrix())

    def changed(self) -> None:
        """The lattice or the threshold changed (after LiveField.update)."""
        self.contour.SetValue(0, self.live.threshold)
        self.contour.Modified()

    def set_visible(self, visible: bool) -> None:
        for _, actor in self.renderers:
            actor.SetVisibility(bool(visible))

    def remove(self) -> None:
        for renderer, actor in self.renderers:
            renderer.RemoveActor(actor)
        self.renderers, self.outlines = [], []
