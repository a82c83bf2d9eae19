# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Mesh files: a vtkDBSTetraMesher output (tetrahedra with cell data "label",
and its boundary and interface triangles) as Medit ``.mesh`` and VTK ``.vtu``,
both written atomically; failures raise :class:`MeshingError`.
"""
from pathlib import Path

from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridWriter

from .errors import ErrorCatcher, MeshingError, last_line
from .files import atomic
# The one place the package imports the wrapped Medit writer.
from .vtkDBSIO import vtkDBSMeditWriter


def write_medit(grid, boundary, path: Path) -> Path:
    """Medit .mesh of `grid` (tetrahedra) and `boundary` (triangles), by
    vtkDBSMeditWriter (which writes atomically itself)."""
    writer = vtkDBSMeditWriter()
    catcher = ErrorCatcher(writer)
    writer.SetInputData(grid)
    writer.SetBoundaryData(boundary)
    writer.SetFileName(str(path))
    writer.Write()
    if catcher.messages or writer.GetErrorCode():
        raise MeshingError(last_line(catcher.messages) if catcher.messages else f"cannot write '{path}'")
    return Path(path)


def write_vtu(grid, path: Path) -> Path:
    """The tetrahedra as an appended, zlib-compressed .vtu."""
    path = Path(path)
    with atomic(path) as temporary:
        writer = vtkXMLUnstructuredGridWriter()
        writer.SetInputData(grid)
        writer.SetFileName(str(temporary))
        writer.SetDataModeToAppended()
        writer.SetCompressorTypeToZLib()
        if not writer.Write():
            raise MeshingError(f"cannot write '{path}'")
    return path
