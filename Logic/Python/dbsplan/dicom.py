# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""DICOM series: the folder's series table and one series as a vtkImageData
in world millimetres (RAS), with errors as exceptions.

The one user of vtkDBSDICOMSeriesReader (Documentation/ImageIO.md, "DICOM"):
it scans a folder tree, groups the files by series, sorts the slices by
position, turns LPS into RAS with the full direction matrix and applies the
modality rescale; it refuses, in one line, a series whose geometry one affine
cannot describe. imageio.read_image reads a folder through here.
"""
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

from vtkmodules.vtkCommonCore import vtkDataArray
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkDataSetAttributes, vtkImageData
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline

from .errors import ErrorCatcher, ImageIOError, last_line
from .vtkDBSIO import vtkDBSDICOMSeriesReader

#: How many skipped file names format_folder lists.
SKIPPED_SHOWN = 10

#: What read() puts into info["orientation"].
ORIENTATION = "DICOM ImagePositionPatient/ImageOrientationPatient (LPS to RAS)"


@dataclass
class SeriesInfo:
    """One series of a folder. `problem` is why it cannot be read ("" when
    it can); the geometry fields are None then."""
    number: int
    uid: str
    description: str
    modality: str
    files: int
    dimensions: Optional[tuple] = None
    spacing: Optional[tuple] = None
    origin: Optional[tuple] = None
    direction: Optional[tuple] = None     #: 3x3 row-major, RAS
    scalar_type: str = ""
    rescale: tuple = (1.0, 0.0)           #: slope, intercept of the first slice
    rescale_varies: bool = False
    transfer_syntax: str = ""
    problem: str = ""


@dataclass
class FolderInfo:
    path: Path
    series: List[SeriesInfo] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)  #: files that are not DICOM images


def is_dicom_folder(path) -> bool:
    """A folder is read as DICOM (any other path as an image file)."""
    return Path(path).is_dir()


def _reader(path, series):
    reader = vtkDBSDICOMSeriesReader()
    catcher = ErrorCatcher(reader)
    reader.SetDirectoryName(str(path))
    reader.SetSeries("" if series is None else str(series))
    return reader, catcher


def _reason(catcher, fallback="no voxel data") -> str:
    return last_line(catcher.messages) if catcher.messages else fallback


def _error(path, catcher) -> ImageIOError:
    reason = _reason(catcher)
    if not reason.startswith(f"'{path}'"):
        reason = f"'{path}': {reason}"
    return ImageIOError(f"cannot read the DICOM series {reason}")


def _fill_geometry(reader, entry: SeriesInfo) -> None:
    info = reader.GetOutputInformation(0)
    extent = info.Get(vtkStreamingDemandDrivenPipeline.WHOLE_EXTENT())
    entry.dimensions = tuple(extent[2 * a + 1] - extent[2 * a] + 1 for a in range(3))
    entry.spacing = tuple(info.Get(vtkDataObject.SPACING()))
    entry.origin = tuple(info.Get(vtkDataObject.ORIGIN()))
    entry.direction = tuple(info.Get(vtkDataObject.DIRECTION()))
    scalars = vtkDataObject.GetActiveFieldInformation(
        info, vtkDataObject.FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes.SCALARS)
    if scalars is not None and scalars.Has(vtkDataObject.FIELD_ARRAY_TYPE()):
        array = vtkDataArray.CreateDataArray(scalars.Get(vtkDataObject.FIELD_ARRAY_TYPE()))
        entry.scalar_type = array.GetDataTypeAsString()
    entry.rescale = (reader.GetRescaleSlope(), reader.GetRescaleIntercept())
    entry.rescale_varies = bool(reader.GetRescaleVaries())
    entry.transfer_syntax = reader.GetTransferSyntax()


def scan(path) -> FolderInfo:
    """Every series of the folder tree at `path`, each with its geometry read
    from the headers or the one-line reason it cannot be read; raises
    ImageIOError when the folder cannot be scanned."""
    reader, catcher = _reader(path, None)
    if reader.Scan() < 0:
        raise ImageIOError(f"cannot scan '{path}': {_reason(catcher, 'scan failed')}")
    folder = FolderInfo(Path(path), skipped=[reader.GetSkippedFileName(i)
                                             for i in range(reader.GetNumberOfSkippedFiles())])
    for i in range(reader.GetNumberOfSeries()):
        entry = SeriesInfo(reader.GetSeriesNumber(i), reader.GetSeriesUID(i),
                           reader.GetSeriesDescription(i), reader.GetSeriesModality(i),
                           reader.GetSeriesNumberOfFiles(i))
        catcher.messages.clear()
        reader.SetSeries(entry.uid)
        reader.UpdateInformation()
        if catcher.messages:
            entry.problem = _reason(catcher)
            # The table already names the folder and series.
            prefix = f"'{path}' series {entry.number}" + (
                f" '{entry.description}'" if entry.description else "") + ": "
            if entry.problem.startswith(prefix):
                entry.problem = entry.problem[len(prefix):]
        else:
            _fill_geometry(reader, entry)
        folder.series.append(entry)
    return folder


def read_information(path, series=None) -> SeriesInfo:
    """The chosen series' table entry and geometry from its headers alone (no
    voxel is read); raises ImageIOError naming the folder, series and cause."""
    reader, catcher = _reader(path, series)
    reader.UpdateInformation()
    if catcher.messages:
        raise _error(path, catcher)
    return _entry(reader)


def _entry(reader) -> SeriesInfo:
    i = reader.GetSelectedSeries()
    entry = SeriesInfo(reader.GetSeriesNumber(i), reader.GetSeriesUID(i),
                       reader.GetSeriesDescription(i), reader.GetSeriesModality(i),
                       reader.GetSeriesNumberOfFiles(i))
    _fill_geometry(reader, entry)
    return entry


def information_source(path, series=None) -> vtkDBSDICOMSeriesReader:
    """The reader of the chosen series after UpdateInformation (headers only),
    for imageio.world_bounds_of; raises ImageIOError."""
    reader, catcher = _reader(path, series)
    reader.UpdateInformation()
    if catcher.messages:
        raise _error(path, catcher)
    return reader


def read(path, series=None, info: dict = None) -> vtkImageData:
    """The chosen series as a vtkImageData in world mm (RAS); raises
    ImageIOError. `info` (a dict) receives "orientation", "warnings" and
    "dicom" (the SeriesInfo), as imageio.read_image gives them."""
    reader, catcher = _reader(path, series)
    reader.Update()
    if catcher.messages or reader.GetOutput().GetPointData().GetScalars() is None:
        raise _error(path, catcher)
    image = vtkImageData()
    image.ShallowCopy(reader.GetOutput())
    if info is not None:
        entry = _entry(reader)
        info["orientation"] = ORIENTATION
        info["dicom"] = entry
        warnings = [last_line([w]) for w in catcher.warnings]
        if entry.rescale_varies:
            warnings.append(f"series {entry.number}: the rescale slope/intercept differs "
                            "between slices (each slice rescaled with its own)")
        skipped = reader.GetNumberOfSkippedFiles()
        if skipped:
            warnings.append(f"'{path}': {skipped} file(s) that are not DICOM images were skipped")
        info["warnings"] = warnings
    return image


def axis_letters(direction) -> tuple:
    """The RAS letters the voxel axes i, j, k point to most ("LPS" for an
    axial DICOM stack read into RAS) and the largest angle between an axis
    and that letter's direction, in degrees (0 for a plain stack)."""
    d = [[direction[3 * r + c] for r in range(3)] for c in range(3)]  # columns
    letters, worst = "", 0.0
    for column in d:
        a = max(range(3), key=lambda r: abs(column[r]))
        letters += ("LR", "PA", "IS")[a][column[a] > 0]
        norm = sum(v * v for v in column) ** 0.5
        cosine = min(1.0, abs(column[a]) / norm) if norm else 1.0
        worst = max(worst, _degrees(cosine))
    return letters, worst


def _degrees(cosine: float) -> float:
    return math.degrees(math.acos(cosine))


def format_folder(folder: FolderInfo) -> List[str]:
    """The lines `dbsplan info FOLDER` prints."""
    lines = [f"{folder.path}: {len(folder.series)} DICOM series"
             + (f", {len(folder.skipped)} file(s) skipped (not DICOM images)"
                if folder.skipped else "")]
    for s in folder.series:
        name = f" '{s.description}'" if s.description else ""
        lines.append(f"  series {s.number}{name}  {s.modality or '?'}  {s.files} file(s)")
        lines.append(f"    uid        {s.uid}")
        if s.problem:
            lines.append(f"    cannot be read: {s.problem}")
            continue
        letters, oblique = axis_letters(s.direction)
        lines.append(f"    voxels     {' x '.join(map(str, s.dimensions))} of {s.scalar_type}"
                     f"; spacing {' '.join(f'{v:g}' for v in s.spacing)} mm")
        lines.append(f"    axes       i, j, k toward {', '.join(letters)}"
                     + (f" (oblique: up to {oblique:.1f} degrees off)" if oblique > 0.05 else ""))
        lines.append(f"    origin     {' '.join(f'{v + 0.0:.3f}' for v in s.origin)} mm (RAS)")
        rescale = (f"{s.rescale[0]:g} x stored + {s.rescale[1]:g}"
                   + (" (varies per slice)" if s.rescale_varies else ""))
        lines.append(f"    rescale    {rescale}; transfer syntax {s.transfer_syntax or '?'}")
    shown = SKIPPED_SHOWN
    for name in folder.skipped[:shown]:
        lines.append(f"  skipped: {_relative(name, folder.path)}")
    if len(folder.skipped) > shown:
        lines.append(f"  skipped: ... and {len(folder.skipped) - shown} more")
    return lines


def _relative(name: str, root: Path) -> str:
    try:
        return str(Path(name).relative_to(root))
    except ValueError:
        return name
