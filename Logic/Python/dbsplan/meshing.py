"""Tetrahedral meshes of a case: vtkDBSTetraMesher (DBS::Meshing, CGAL Mesh_3)
over a label image with the case's leads as exact geometry.

The quality report of a mesh is :mod:`dbsplan.meshquality`, its files
:mod:`dbsplan.meshfiles`, its picture :mod:`dbsplan.views.meshpicture`.
"""
from typing import Optional

from vtkmodules.vtkCommonDataModel import vtkPolyData, vtkUnstructuredGrid

from .errors import ErrorCatcher, MeshingError, last_line
from .vtkDBSMeshing import vtkDBSTetraMesher


def mesher(labels, leads=(), criteria: Optional[dict] = None):
    """A configured vtkDBSTetraMesher on `labels` with vtkDBSLead `leads`.
    `criteria` keys are the property names (FacetSize, CellSize, ...)."""
    m = vtkDBSTetraMesher()
    m.SetInputData(labels)
    for lead in leads:
        m.AddLead(lead)
    for key, value in (criteria or {}).items():
        getattr(m, f"Set{key}")(value)
    return m


def run_mesher(m, progress=None):
    """Updates the mesher; a failure raises MeshingError with its message."""
    catcher = ErrorCatcher(m)
    if progress:
        progress.watch(m)
    m.Update()
    if catcher.messages:
        raise MeshingError(last_line(catcher.messages))
    grid, boundary = vtkUnstructuredGrid(), vtkPolyData()
    grid.ShallowCopy(m.GetOutput())
    boundary.ShallowCopy(m.GetBoundaryOutput())
    return grid, boundary
