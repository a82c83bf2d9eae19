"""Image input/output in world millimetres, with errors as exceptions.

Thin Python conveniences over vtkDBSImageReader / vtkDBSImageWriter, plus the
one piece of geometry every stage needs: the voxel-to-world affine of a
vtkImageData (origin, spacing and direction matrix).
"""
from pathlib import Path

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkImageData
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkCommonMath import vtkMatrix4x4

from . import dicom
from .errors import ErrorCatcher, ImageIOError, last_line
# The one place the package imports the wrapped image reader and writer.
from .vtkDBSIO import vtkDBSImageReader, vtkDBSImageWriter


def read_image(path, info: dict = None, series=None) -> vtkImageData:
    """Reads .nii, .nii.gz, .nrrd, .nhdr or .vti, or a DICOM folder (the
    series chosen by `series`: number, UID or description; None for the
    folder's only one); raises ImageIOError naming the file or folder.

    When `info` is a dict, it receives "orientation" (the header fields that gave
    the geometry) and "warnings" (the reader's warnings), for reports."""
    if dicom.is_dicom_folder(path):
        return dicom.read(path, series, info)
    reader = vtkDBSImageReader()
    catcher = ErrorCatcher(reader)
    reader.SetFileName(str(path))
    reader.Update()
    if catcher.messages or reader.GetOutput().GetPointData().GetScalars() is None:
        reason = last_line(catcher.messages) if catcher.messages else "no voxel data"
        raise ImageIOError(f"cannot read '{path}': {reason}")
    image = vtkImageData()
    image.ShallowCopy(reader.GetOutput())
    if info is not None:
        info["orientation"] = reader.GetOrientationSource()
        info["warnings"] = [last_line([w]) for w in catcher.warnings]
    return image


def world_bounds_of(algorithm, port: int = 0) -> tuple:
    """(xmin, xmax, ymin, ymax, zmin, zmax) world mm of the image an algorithm
    will produce, from its pipeline information alone (no voxel is read or
    computed): the box around every voxel, half a voxel beyond the centres."""
    info = algorithm.GetOutputInformation(port)
    extent = info.Get(vtkStreamingDemandDrivenPipeline.WHOLE_EXTENT())
    spacing = info.Get(vtkDataObject.SPACING()) or (1.0, 1.0, 1.0)
    origin = info.Get(vtkDataObject.ORIGIN()) or (0.0, 0.0, 0.0)
    direction = info.Get(vtkDataObject.DIRECTION()) or (1, 0, 0, 0, 1, 0, 0, 0, 1)
    d = np.array(direction, float).reshape(3, 3)
    corners = np.array([[i, j, k] for i in (extent[0] - 0.5, extent[1] + 0.5)
                        for j in (extent[2] - 0.5, extent[3] + 0.5)
                        for k in (extent[4] - 0.5, extent[5] + 0.5)])
    world = np.asarray(origin, float) + (corners * np.asarray(spacing, float)) @ d.T
    low, high = world.min(axis=0), world.max(axis=0)
    return (low[0], high[0], low[1], high[1], low[2], high[2])


def read_header(path, series=None) -> dict:
    """What an image file's (or DICOM series') header says, without reading
    its voxels: "dimensions", "spacing" (mm) and "bounds" (world_bounds_of).
    Raises ImageIOError naming the file (the readers check the whole header:
    datatype, sizes against the file's length, geometry)."""
    if dicom.is_dicom_folder(path):
        reader = dicom.information_source(path, series)
    else:
        reader = vtkDBSImageReader()
        catcher = ErrorCatcher(reader)
        reader.SetFileName(str(path))
        reader.UpdateInformation()
        if catcher.messages:
            raise ImageIOError(f"cannot read '{path}': {last_line(catcher.messages)}")
    info = reader.GetOutputInformation(0)
    extent = info.Get(vtkStreamingDemandDrivenPipeline.WHOLE_EXTENT())
    return {"dimensions": tuple(extent[2 * a + 1] - extent[2 * a] + 1 for a in range(3)),
            "spacing": tuple(info.Get(vtkDataObject.SPACING()) or (1.0, 1.0, 1.0)),
            "bounds": world_bounds_of(reader)}


def check_finite(image: vtkImageData, name) -> None:
    """Raises ImageIOError when `image` has no finite voxel (an all-NaN MRI
    would run to the end and give blank pictures), naming the count."""
    array = image.GetPointData().GetScalars()
    if array is None or array.GetNumberOfTuples() == 0:
        raise ImageIOError(f"'{name}' has no voxels")
    values = vtk_to_numpy(array)
    if values.dtype.kind == "f":
        finite = np.isfinite(values)
        if not finite.any():
            raise ImageIOError(f"'{name}': none of its {values.size} voxel values is finite "
                               "(all NaN or infinite)")


def read_world_bounds(path, series=None) -> tuple:
    """The world bounds of an image file or DICOM series from its header only
    (world_bounds_of); raises ImageIOError naming the file."""
    if dicom.is_dicom_folder(path):
        return world_bounds_of(dicom.information_source(path, series))
    reader = vtkDBSImageReader()
    catcher = ErrorCatcher(reader)
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    if catcher.messages:
        raise ImageIOError(f"cannot read '{path}': {last_line(catcher.messages)}")
    return world_bounds_of(reader)


def write_image(image: vtkImageData, path) -> Path:
    """Writes atomically (.nii, .nii.gz or .vti); raises ImageIOError on failure."""
    writer = vtkDBSImageWriter()
    catcher = ErrorCatcher(writer)
    writer.SetInputData(image)
    writer.SetFileName(str(path))
    if not writer.Write():
        reason = last_line(catcher.messages) if catcher.messages else "unknown error"
        raise ImageIOError(f"cannot write '{path}': {reason}")
    return Path(path)


def voxel_to_world(image: vtkImageData) -> np.ndarray:
    """4x4 affine from voxel index (i, j, k) to world mm."""
    d = np.array([[image.GetDirectionMatrix().GetElement(r, c) for c in range(3)] for r in range(3)])
    m = np.eye(4)
    m[:3, :3] = d @ np.diag(image.GetSpacing())
    m[:3, 3] = image.GetOrigin()
    return m


def data_to_world(image: vtkImageData) -> np.ndarray:
    """4x4 affine from VTK's axis-aligned data coordinates (origin + spacing * ijk,
    direction ignored) to world mm: x -> D (x - o) + o."""
    d = np.array([[image.GetDirectionMatrix().GetElement(r, c) for c in range(3)] for r in range(3)])
    o = np.array(image.GetOrigin())
    m = np.eye(4)
    m[:3, :3] = d
    m[:3, 3] = o - d @ o
    return m


def axis_aligned_copy(image: vtkImageData):
    """A shallow copy without direction matrix, and the 4x4 (vtkMatrix4x4) that
    places it in the world. For VTK classes that ignore DirectionMatrix."""
    plain = vtkImageData()
    plain.ShallowCopy(image)
    plain.SetDirectionMatrix(1, 0, 0, 0, 1, 0, 0, 0, 1)
    return plain, to_vtk_matrix(data_to_world(image))


def to_vtk_matrix(m: np.ndarray) -> vtkMatrix4x4:
    out = vtkMatrix4x4()
    for r in range(4):
        for c in range(4):
            out.SetElement(r, c, float(m[r, c]))
    return out


def scalars(image: vtkImageData) -> np.ndarray:
    """The scalars as a numpy array indexed [k, j, i] (a view, not a copy)."""
    dims = image.GetDimensions()
    return vtk_to_numpy(image.GetPointData().GetScalars()).reshape(dims[2], dims[1], dims[0], -1)[..., 0]
