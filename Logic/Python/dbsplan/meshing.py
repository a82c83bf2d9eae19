"""Tetrahedral meshes of a case: vtkDBSTetraMesher (DBS::Meshing, CGAL Mesh_3)
over a label image with the case's leads as exact geometry.

The quality report of a mesh is :mod:`dbsplan.meshquality`, its files
:mod:`dbsplan.meshfiles`, its picture :mod:`dbsplan.views.meshpicture`.
"""
import math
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
    catcher = ErrorCatcher(m)  # a setter refuses a value outside its range
    for key, value in (criteria or {}).items():
        getattr(m, f"Set{key}")(value)
        if catcher.messages:
            error = MeshingError(last_line(catcher.messages))
            error.property = key
            raise error
    return m


#: The most surface facets check_criteria lets a mesh have (about 3 cells and
#: 3 KiB per facet: 1e7 facets are ~30 GB and hours of CGAL refinement).
MAXIMUM_FACETS = 1.0e7
#: A facet size or distance below this fraction of the smallest voxel
#: resolves nothing the labels hold (the surface is interpolated between voxels).
MINIMUM_FRACTION_OF_VOXEL = 1.0e-3


def _criteria_error(prop: str, message: str) -> MeshingError:
    error = MeshingError(message)
    error.property = prop
    return error


def estimate_facets(criteria: dict, spacing, bounds) -> float:
    """A rough count of the surface facets the criteria ask for on a label
    image of `spacing` mm whose world box is `bounds`: the box's surface over
    the area of one facet, the facet's circumradius being the smaller of
    FacetSize and sqrt(2 h FacetDistance), the chord that keeps within
    FacetDistance of a surface curved at the voxel size h."""
    defaults = vtkDBSTetraMesher()
    size = criteria.get("FacetSize", defaults.GetFacetSize())
    distance = criteria.get("FacetDistance", defaults.GetFacetDistance())
    h = min(float(v) for v in spacing)
    radius = min(size, math.sqrt(2.0 * h * distance))
    a, b, c = (bounds[1] - bounds[0], bounds[3] - bounds[2], bounds[5] - bounds[4])
    surface = 2.0 * (a * b + b * c + c * a)
    return surface / (3.0 * math.sqrt(3.0) / 4.0 * radius * radius)


def check_criteria(criteria: dict, header: dict) -> None:
    """Refuses, before CGAL runs, criteria (vtkDBSTetraMesher property names)
    that would not end in reasonable time on the label image of `header`
    (imageio.read_header): a facet size or distance below a thousandth of
    the voxel, or more than MAXIMUM_FACETS facets estimated (estimate_facets).
    MeshingError names the property (its `property` attribute) and the numbers."""
    h = min(float(v) for v in header["spacing"])
    for prop in ("FacetSize", "FacetDistance"):
        if prop in criteria and criteria[prop] < MINIMUM_FRACTION_OF_VOXEL * h:
            raise _criteria_error(prop, f"{criteria[prop]:g} mm is below "
                                        f"{MINIMUM_FRACTION_OF_VOXEL:g} x the smallest voxel "
                                        f"({h:g} mm): allowed [{MINIMUM_FRACTION_OF_VOXEL * h:g}, "
                                        "1e6] mm on this image")
    facets = estimate_facets(criteria, header["spacing"], header["bounds"])
    if facets > MAXIMUM_FACETS:
        prop = "FacetDistance" if "FacetDistance" in criteria else "FacetSize"
        if "FacetSize" in criteria and "FacetDistance" in criteria:
            prop = min(("FacetSize", "FacetDistance"), key=lambda p: criteria[p])
        raise _criteria_error(prop, f"the surface would need about {facets:.3g} facets "
                                    f"(more than {MAXIMUM_FACETS:g}: about 3 KiB and 3 cells "
                                    "each) on this image's box "
                                    f"({header['bounds'][1] - header['bounds'][0]:.0f} x "
                                    f"{header['bounds'][3] - header['bounds'][2]:.0f} x "
                                    f"{header['bounds'][5] - header['bounds'][4]:.0f} mm): "
                                    "raise facet_size / facet_distance")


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
