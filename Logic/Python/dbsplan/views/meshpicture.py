# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""mesh.png: a tetrahedral mesh cut open by a plane, cells coloured by label
with their edges drawn (whole cells on one side of the plane are kept, so the
cut shows the tetrahedra)."""
import math
from pathlib import Path

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkLookupTable
from vtkmodules.vtkCommonDataModel import vtkPlane
from vtkmodules.vtkFiltersExtraction import vtkExtractGeometry
from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter
from vtkmodules.vtkRenderingCore import vtkActor, vtkDataSetMapper, vtkRenderer
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers the OpenGL classes)

from .offscreen import capture, check_not_blank, offscreen_window, write_png


def _label_colours(top: int):
    lut = vtkLookupTable()
    lut.SetNumberOfTableValues(top + 1)
    lut.SetTableRange(0, top)
    palette = [(0.2, 0.2, 0.2), (0.93, 0.80, 0.72), (0.55, 0.55, 0.6)]
    for value in range(top + 1):
        if value < len(palette):
            r, g, b = palette[value]
        else:  # contacts: alternating orange / blue
            r, g, b = (1.0, 0.55, 0.1) if value % 2 else (0.2, 0.45, 1.0)
        lut.SetTableValue(value, r, g, b, 1.0)
    lut.Build()
    return lut


def picture(grid, path: Path, focus, size=(1400, 700), axis=None) -> Path:
    """The mesh cut open by a plane (whole cells on one side kept, so the cut
    shows the tetrahedra), cells coloured by label, edges drawn. With a lead
    `axis` (unit vector from the target `focus` towards the entry) the plane
    contains the lead's axis: left the whole mesh, right a close-up of the
    contacts (about 16 mm wide). Without, the coronal plane through `focus`."""
    focus = np.asarray(focus, float)
    if axis is None:
        normal, up = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
        views = [(focus, None)]
    else:
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        # The plane holds the axis and is as vertical as the axis allows.
        side = np.cross(axis, [0.0, 0.0, 1.0])
        side = side if np.linalg.norm(side) > 1e-6 else np.array([1.0, 0.0, 0.0])
        normal = np.cross(side / np.linalg.norm(side), axis)
        normal /= np.linalg.norm(normal)
        up = axis
        views = [(focus, None), (focus + 5.0 * axis, 16.0)]
    plane = vtkPlane()
    plane.SetOrigin(*focus)
    plane.SetNormal(*normal)
    clip = vtkExtractGeometry()
    clip.SetInputData(grid)
    clip.SetImplicitFunction(plane)
    clip.ExtractInsideOn()
    clip.ExtractBoundaryCellsOn()
    surface = vtkDataSetSurfaceFilter()
    surface.SetInputConnection(clip.GetOutputPort())
    labels = vtk_to_numpy(grid.GetCellData().GetArray("label"))
    top = int(labels.max()) if len(labels) else 1
    mapper = vtkDataSetMapper()
    mapper.SetInputConnection(surface.GetOutputPort())
    mapper.SetScalarModeToUseCellFieldData()
    mapper.SelectColorArray("label")
    mapper.SetLookupTable(_label_colours(top))
    mapper.SetScalarRange(0, top)
    mapper.ScalarVisibilityOn()
    window = offscreen_window(size if axis is not None else (size[1] * 9 // 7, size[1]))
    for i, (centre, width) in enumerate(views):
        actor = vtkActor()
        actor.SetMapper(mapper)
        actor.GetProperty().EdgeVisibilityOn()
        actor.GetProperty().SetEdgeColor(0.15, 0.15, 0.15)
        actor.GetProperty().SetLineWidth(0.5 if width is None else 1.0)
        renderer = vtkRenderer()
        renderer.SetBackground(1.0, 1.0, 1.0)
        renderer.SetViewport(i / len(views), 0.0, (i + 1) / len(views), 1.0)
        renderer.AddActor(actor)
        window.AddRenderer(renderer)
        camera = renderer.GetActiveCamera()
        camera.SetFocalPoint(*centre)
        # The kept cells lie on the plane's negative side: look at their cut
        # face from the positive side.
        camera.SetPosition(*(centre + normal * 400.0))
        camera.SetViewUp(*up)
        renderer.ResetCamera()
        if width is not None:
            camera.SetFocalPoint(*centre)
            camera.SetPosition(*(centre + normal * 60.0))
            camera.SetViewAngle(2.0 * math.degrees(math.atan(0.5 * width / 60.0)))
        renderer.ResetCameraClippingRange()
    image = capture(window)
    check_not_blank(image, "mesh picture")
    return write_png(image, path)
