"""Case (plan) files: loading and full validation before any work starts.

A case file is JSON; its schema is documented in Documentation/CaseFile.md.
:func:`load_case` either returns a :class:`Case` whose every value has been
checked, or raises :class:`CaseError` with a one-line message that names the
key path (``leads[1].target``) and the offending value.
"""
import json
import math
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
from vtkmodules.vtkCommonMath import vtkMatrix4x4

from . import catalogue
from . import frame as framecoords
from .errors import CaseError, FieldError
from .resources import parse_json
from .tissues import conductivities
from .vtkDBSFilters import vtkDBSHeadPhantomSource

SCHEMA_VERSION = 1

#: Outputs a case may ask for, with what each needs.
OUTPUTS = {
    "mri": "the (preprocessed) MRI as an image file",
    "ct": "the CT in its own frame as an image file",
    "ct_in_mri": "the CT resampled onto the MRI grid through ct_to_mri",
    "labels": "the reference label map (phantom ground truth or inputs.reference_labels)",
    "brain_mask": "brain_mask.<format>: skull-stripped brain mask of the MRI (0/1)",
    "brain": "brain.<format>: the MRI with zeros outside the brain mask",
    "snapshot": "snapshot.png: volume rendering of the MRI with the leads",
    "registration_check": "registration_check.png: MRI with the CT bone overlaid, three planes through the first target",
    "quadview": "quadview.png: axial and sagittal slices with the leads, the MRI in 3D, the 3D scene with the leads",
    "lead_labels": "lead_labels.<format>: the voxels inside each lead (insulation, contacts) over brain/outside",
    "field": "field_potential, field_magnitude and vta .<format>: the finite-element field of the active contacts on the MRI grid",
    "fused": "fused.png: brain (masked MRI), skull (CT), fields around the active contacts and the leads in one volume rendering (vtkDBSMultiVolumeMapper)",
    "tissues": "tissues.<format>, tissue_csf/tissue_grey/tissue_white.<format>, tissues.png: CSF / grey / white matter of the skull-stripped MRI (or inputs.tissues) with partial-volume fractions",
    "mesh": "mesh.mesh (Medit), mesh.vtu, mesh_quality.md/.json, mesh.png: CGAL tetrahedral mesh of the brain with the leads as exact geometry",
}

#: The optional "meshing" object: case key -> (vtkDBSTetraMesher property, kind, low, high).
#: A criterion must be > 0 (low is exclusive for those marked "positive").
MESHING_KEYS = {
    # CGAL's termination guarantee: facet angle <= 30 degrees, radius-edge
    # ratio >= 2 (Documentation/Meshing.md); beyond, refinement may not end.
    "facet_angle": ("FacetAngle", "positive", 0.0, 30.0),
    "facet_size": ("FacetSize", "positive", 0.0, 1.0e6),
    "facet_distance": ("FacetDistance", "positive", 0.0, 1.0e6),
    "cell_radius_edge_ratio": ("CellRadiusEdgeRatio", "positive", 2.0, 1.0e6),
    "cell_size": ("CellSize", "positive", 0.0, 1.0e6),
    "lead_cell_size": ("LeadCellSize", "number", 0.0, 1.0e6),
    "insulation_cell_size": ("InsulationCellSize", "number", 0.0, 1.0e6),
    "optimiser_time_limit": ("OptimiserTimeLimit", "number", 0.0, 1.0e6),
    "seed": ("Seed", "integer", 0, 2 ** 32 - 1),
    "lloyd": ("Lloyd", "boolean", None, None),
    "odt": ("Odt", "boolean", None, None),
    "perturb": ("Perturb", "boolean", None, None),
    "exude": ("Exude", "boolean", None, None),
    "protect_lead_edges": ("ProtectLeadEdges", "boolean", None, None),
    "parallel": ("Parallel", "boolean", None, None),
}
#: The optional "field" object: case key -> (FieldOptions attribute, low, high)
#: for numbers (inclusive bounds), or the allowed strings.
FIELD_NUMBERS = {
    "order": ("order", 1, 2),
    "vta_threshold": ("vta_threshold", 1e-6, 1e3),
    "lead_cell_size": ("lead_cell_size", 0.05, 2.0),
    "brain_cell_size": ("brain_cell_size", 0.1, 20.0),
    "ground_radius": ("ground_radius", 3.0, 100.0),
    "near_radius": ("near_radius", 0.0, 50.0),
    "near_cell_size": ("near_cell_size", 0.05, 5.0),
    "encapsulation_thickness": ("encapsulation_thickness", 0.0, 2.0),
    "edge_cell_size": ("edge_cell_size", 0.0, 1.0),
    "size_grading": ("size_grading", 0.02, 5.0),
}
FIELD_CHOICES = {"inactive_contacts": ("inactive", ("floating", "insulating")),
                 "tissues": ("tissues", ("homogeneous", "patient")),
                 "linear_solver": ("linear_solver", ("auto", "ic", "amg", "petsc")),
                 "accuracy": ("accuracy", ("draft", "standard", "fine", "reference")),
                 "ground": ("ground", ("sphere", "brain_surface"))}
FIELD_BOOLEANS = {"error_estimate": "error_estimate", "optimise_mesh": "optimise"}
IMAGE_FORMATS = ("nii.gz", "nii", "vti")
INPUT_SUFFIXES = (".nii", ".nii.gz", ".nrrd", ".nhdr", ".vti")
CONTACT_STATES = ("off", "cathode", "anode")
AMPLITUDE_LIMITS = {"V": 25.0, "mA": 25.5}


# ---------------------------------------------------------------------------
# The validated case


@dataclass
class Phantom:
    dimensions: List[int] = field(default_factory=lambda: [96, 96, 96])
    spacing: List[float] = field(default_factory=lambda: [2.25, 2.25, 2.25])
    noise: float = 0.03
    ct_noise: float = 8.0
    seed: int = 1
    supersampling: int = 2
    frame: bool = True
    ct_rotation_deg: List[float] = field(default_factory=lambda: [4.0, -3.0, 6.0])
    ct_translation_mm: List[float] = field(default_factory=lambda: [3.0, -5.0, 8.0])


@dataclass
class Contact:
    index: int
    state: str
    amplitude: float = 0.0
    unit: str = "V"


@dataclass
class Lead:
    name: str
    model: str
    target: List[float]
    entry: List[float]
    rotation_deg: float = 0.0
    contacts: List[Contact] = field(default_factory=list)
    #: A lead reconstructed from a post-operative CT (dbsplan reconstruct):
    #: its distal end and fitted centre line from the tip outwards, world mm.
    tip: Optional[List[float]] = None
    trajectory: Optional[List[List[float]]] = None
    #: what the case gave in frame coordinates (target_frame, entry_frame, ring_arc_deg), if anything
    frame_given: Dict[str, Any] = field(default_factory=dict)


@dataclass
class FieldOptions:
    """What a case's `field` object sets (Documentation/CaseFile.md); the
    defaults are those of a case without one (dbsplan.field solves with it)."""
    order: int = 2                 #: Lagrange order, 1 or 2
    vta_threshold: float = 0.2     #: V/mm
    lead_cell_size: float = 0.3    #: mm, cells of the lead and facets of the contacts
    brain_cell_size: float = 2.0   #: mm, largest cells of the tissue
    ground_radius: float = 20.0    #: mm, the grounded sphere around the active contacts
    inactive: str = "floating"     #: the contacts that are off: "floating" or "insulating"
    conductivity: Optional[Path] = None  #: the table (default Resources/Conductivity/default.json)
    tissue: str = "brain"          #: the table's tissue that fills the sphere
    near_radius: float = 0.0       #: mm, a finer zone around the active contacts (0: none)
    near_cell_size: float = 0.5    #: mm, cells in that zone
    render_spacing: float = 0.25   #: mm, grid of the field volume in the fused picture
    tissues: str = "homogeneous"   #: "homogeneous" (`tissue`) or "patient" (per cell, Tissues.md)
    encapsulation_thickness: float = 0.0  #: mm, the table's encapsulation around each lead (0: none)
    outside_tissue: str = "csf"    #: the table's tissue outside the tissue map's brain
    #: "auto" (amg from 5e4 unknowns, ic below), "ic", "amg" (hypre) or "petsc" (Documentation/Field.md)
    linear_solver: str = "auto"
    edge_cell_size: float = 0.05   #: mm, cells at the contact edges (0: no grading)
    size_grading: float = 0.25     #: mm of cell size per mm of distance from the nearest contact edge
    accuracy: str = "standard"     #: draft / standard / fine / reference: scale of every size (dbsplan.field.ACCURACY_SCALES)
    error_estimate: bool = True    #: also solve two coarser levels: impedance and VTA ± error
    optimise: bool = False         #: CGAL's perturbation and exudation on the field mesh
    #: "sphere": each lead meshed in its sphere of ground_radius, grounded; "brain_surface":
    #: one patient mesh of brain and leads (shared with the `mesh` output), its surface grounded
    ground: str = "sphere"


@dataclass
class PreprocessingStep:
    filter: str  # one of PREPROCESSING_FILTERS
    parameters: Dict[str, Any]


@dataclass
class Case:
    path: Path
    name: str
    phantom: Optional[Phantom] = None
    mri: Optional[Path] = None
    ct: Optional[Path] = None
    ct_to_mri: Optional[List[List[float]]] = None
    #: CT world mm -> stereotactic frame mm (Documentation/Registration.md)
    ct_to_frame: Optional[List[List[float]]] = None
    reference_labels: Optional[Path] = None
    #: The DICOM series chosen for an input that is a folder ("mri", "ct",
    #: "reference_labels" -> number, UID or description; None: its only one).
    series: Dict[str, Optional[str]] = field(default_factory=dict)
    tissues: Optional[Path] = None  #: a tissue label map (inputs.tissues)
    tissue_labels: Dict[int, str] = field(default_factory=dict)  #: its label -> table tissue
    leads: List[Lead] = field(default_factory=list)
    outputs: List[str] = field(default_factory=list)
    output_format: str = "nii.gz"
    snapshot_size: List[int] = field(default_factory=lambda: [512, 512])
    preprocessing: Dict[str, List[PreprocessingStep]] = field(default_factory=dict)
    #: vtkDBSTetraMesher property name -> value, from the "meshing" object.
    meshing: Dict[str, Any] = field(default_factory=dict)
    #: FieldOptions attribute -> value, from the "field" object.
    field_options: Dict[str, Any] = field(default_factory=dict)
    raw: Dict[str, Any] = field(default_factory=dict)

    @property
    def has_ct(self) -> bool:
        return self.phantom is not None or self.ct is not None

    @property
    def has_labels(self) -> bool:
        return self.phantom is not None or self.reference_labels is not None

    def field_settings(self) -> "FieldOptions":
        """The field options of this case: its `field` object over the defaults."""
        return FieldOptions(**self.field_options)


# ---------------------------------------------------------------------------
# Value checks. Each raises CaseError naming the key and showing the value.


def _show(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _type_name(value: Any) -> str:
    return {dict: "object", list: "array", str: "string", bool: "boolean",
            int: "integer", float: "number", type(None): "null"}.get(type(value), type(value).__name__)


def _object(value: Any, key: str, allowed: Sequence[str], required: Sequence[str] = ()) -> dict:
    if not isinstance(value, dict):
        raise CaseError(key or "case", f"expected an object, got {_type_name(value)} {_show(value)}")
    for k in value:
        if k not in allowed:
            listed = ", ".join(allowed) if allowed else "none"
            raise CaseError(f"{key}.{k}" if key else k, f"unknown key (allowed: {listed})")
    for k in required:
        if k not in value:
            raise CaseError(f"{key}.{k}" if key else k, "missing required key")
    return value


def _number(value: Any, key: str, low: float = -math.inf, high: float = math.inf,
            integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if integer else "a number"
        raise CaseError(key, f"expected {kind}, got {_type_name(value)} {_show(value)}")
    if integer and not isinstance(value, int):
        raise CaseError(key, f"expected an integer, got {_show(value)}")
    if not math.isfinite(value):
        raise CaseError(key, f"expected a finite number, got {_show(value)}")
    if not low <= value <= high:
        raise CaseError(key, f"value {_show(value)} is out of range [{low:g}, {high:g}]")
    return value


def _vector(value: Any, key: str, n: int = 3, low: float = -math.inf, high: float = math.inf,
            integer: bool = False) -> list:
    if not isinstance(value, list) or len(value) != n:
        raise CaseError(key, f"expected an array of {n} numbers, got {_show(value)}")
    return [_number(v, f"{key}[{i}]", low, high, integer) for i, v in enumerate(value)]


def _string(value: Any, key: str, choices: Optional[Sequence[str]] = None) -> str:
    if not isinstance(value, str):
        raise CaseError(key, f"expected a string, got {_type_name(value)} {_show(value)}")
    if choices is not None and value not in choices:
        raise CaseError(key, f"{_show(value)} is not one of: {', '.join(choices)}")
    return value


def _boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise CaseError(key, f"expected true or false, got {_show(value)}")
    return value


def _input_image(value: Any, key: str, base: Path, case: "Case") -> Path:
    """An image input: a file name, a DICOM folder name, or the object
    {"dicom": folder, "series": number, UID or description}."""
    name = key.rsplit(".", 1)[-1]
    if isinstance(value, dict):
        data = _object(value, key, ["dicom", "series"], ["dicom"])
        series = data.get("series")
        if series is not None:
            if isinstance(series, bool) or not isinstance(series, (int, str)) or not str(series).strip():
                raise CaseError(f"{key}.series", f"expected a series number, UID or description, "
                                                 f"got {_show(series)}")
            series = str(series).strip()
        folder = _dicom_folder(data["dicom"], f"{key}.dicom", base)
        case.series[name] = series
        return folder
    text = _string(value, key)
    path = Path(text) if Path(text).is_absolute() else (base / text)
    try:
        folder = path.is_dir()
    except (OSError, ValueError):  # a name too long, a NUL: _input_file says which
        folder = False
    if folder:
        case.series[name] = None
        return path.resolve()
    return _input_file(value, key, base)


def _dicom_folder(value: Any, key: str, base: Path) -> Path:
    text = _string(value, key)
    path = Path(text) if Path(text).is_absolute() else (base / text)
    try:
        folder = path.is_dir()
    except (OSError, ValueError):  # a name too long, a NUL
        folder = False
    if not folder:
        raise CaseError(key, f"DICOM folder {_show(str(path))} does not exist or is not a folder")
    return path.resolve()


def _not_a_file(path: Path) -> Optional[str]:
    """None for a plain file (after links); else what `path` is, for a message."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return "does not exist"
    except OSError as error:  # a name too long, a loop of links, no permission
        return f"cannot be opened ({error.strerror or error})"
    except ValueError:  # a NUL character
        return "is not a valid path (it holds a NUL character)"
    if stat.S_ISREG(mode):
        return None
    for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return f"is {what}, not a regular file"
    return "is not a regular file"


def _input_file(value: Any, key: str, base: Path) -> Path:
    text = _string(value, key)
    path = Path(text) if Path(text).is_absolute() else (base / text)
    if not text.lower().endswith(INPUT_SUFFIXES):
        raise CaseError(key, f"{_show(text)} has an unknown image format "
                             f"(expected {', '.join(INPUT_SUFFIXES)} or a DICOM folder)")
    problem = _not_a_file(path)
    if problem:
        raise CaseError(key, f"file {_show(str(path))} {problem}")
    return path.resolve()


def _matrix(value: Any, key: str) -> List[List[float]]:
    if not isinstance(value, list) or len(value) != 4:
        raise CaseError(key, f"expected a 4x4 array of numbers, got {_show(value)}")
    rows = [_vector(row, f"{key}[{r}]", 4) for r, row in enumerate(value)]
    if rows[3] != [0, 0, 0, 1]:
        raise CaseError(f"{key}[3]", f"the last row of an affine matrix is [0, 0, 0, 1], got {rows[3]}")
    a = [row[:3] for row in rows]
    det = (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
           - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
           + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    if abs(det) < 1e-6:
        raise CaseError(key, f"the matrix is singular (determinant {det:.3g})")
    return rows


# ---------------------------------------------------------------------------
# Sections


def _phantom(value: Any, key: str) -> Phantom:
    data = _object(value, key, ["dimensions", "spacing", "noise", "ct_noise", "seed",
                                "supersampling", "frame", "ct_rotation_deg", "ct_translation_mm"])
    p = Phantom()
    if "dimensions" in data:
        p.dimensions = _vector(data["dimensions"], f"{key}.dimensions", 3, 1, 1024, integer=True)
    if "spacing" in data:
        p.spacing = _vector(data["spacing"], f"{key}.spacing", 3, 0.05, 50.0)
    if "noise" in data:
        p.noise = _number(data["noise"], f"{key}.noise", 0.0, 1.0)
    if "ct_noise" in data:
        p.ct_noise = _number(data["ct_noise"], f"{key}.ct_noise", 0.0, 500.0)
    if "seed" in data:
        p.seed = _number(data["seed"], f"{key}.seed", 0, 2**32 - 1, integer=True)
    if "supersampling" in data:
        p.supersampling = _number(data["supersampling"], f"{key}.supersampling", 1, 4, integer=True)
    if "frame" in data:
        p.frame = _boolean(data["frame"], f"{key}.frame")
    if "ct_rotation_deg" in data:
        p.ct_rotation_deg = _vector(data["ct_rotation_deg"], f"{key}.ct_rotation_deg", 3, -90, 90)
    if "ct_translation_mm" in data:
        p.ct_translation_mm = _vector(data["ct_translation_mm"], f"{key}.ct_translation_mm", 3,
                                      -100, 100)
    return p


def _matrix_or_result(value: Any, key: str, base: Path, result_key: str) -> List[List[float]]:
    """A 4x4 given inline, or the `result_key` matrix of a `dbsplan register` result file."""
    if not isinstance(value, str):
        return _matrix(value, key)
    path = Path(value) if Path(value).is_absolute() else base / value
    try:
        result = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise CaseError(key, f"{_show(value)} is neither a 4x4 array nor a readable JSON result file "
                             f"({type(error).__name__})") from None
    if not isinstance(result, dict) or result_key not in result:
        raise CaseError(key, f"the file {_show(value)} has no {result_key!r} matrix")
    return _matrix(result[result_key], f"{key} ({value}: {result_key})")


def _phantom_ct_to_mri(p: Phantom) -> List[List[float]]:
    source = vtkDBSHeadPhantomSource()
    source.SetCTRotation(*p.ct_rotation_deg)
    source.SetCTTranslation(*p.ct_translation_mm)
    m = vtkMatrix4x4()
    source.GetCTToMRIMatrix(m)
    return [[m.GetElement(r, c) for c in range(4)] for r in range(4)]


def _inputs(value: Any, case: Case, base: Path) -> None:
    data = _object(value, "inputs", ["phantom", "mri", "ct", "ct_to_mri", "ct_to_frame",
                                     "reference_labels", "tissues", "tissue_labels"])
    if "tissues" in data or "tissue_labels" in data:
        _tissue_inputs(data, case, base)
    if "phantom" in data:
        for other in ("mri", "ct", "ct_to_mri", "reference_labels"):
            if other in data:
                raise CaseError(f"inputs.{other}", "cannot be combined with inputs.phantom "
                                                   "(the phantom provides it)")
        case.phantom = _phantom(data["phantom"], "inputs.phantom")
        if "ct_to_frame" in data:
            case.ct_to_frame = _matrix_or_result(data["ct_to_frame"], "inputs.ct_to_frame", base,
                                                 "ct_to_frame")
        return
    if "mri" not in data:
        raise CaseError("inputs", "needs either 'phantom' or 'mri'")
    case.mri = _input_image(data["mri"], "inputs.mri", base, case)
    if "ct" in data:
        case.ct = _input_image(data["ct"], "inputs.ct", base, case)
        if "ct_to_mri" not in data:
            raise CaseError("inputs.ct_to_mri", "missing: a CT needs its CT->MRI matrix "
                                                "(write the identity if they are already aligned)")
        case.ct_to_mri = _matrix_or_result(data["ct_to_mri"], "inputs.ct_to_mri", base, "ct_to_mri")
        if "ct_to_frame" in data:
            case.ct_to_frame = _matrix_or_result(data["ct_to_frame"], "inputs.ct_to_frame", base,
                                                 "ct_to_frame")
    elif "ct_to_mri" in data or "ct_to_frame" in data:
        key = "ct_to_mri" if "ct_to_mri" in data else "ct_to_frame"
        raise CaseError(f"inputs.{key}", "given without inputs.ct")
    if "reference_labels" in data:
        case.reference_labels = _input_image(data["reference_labels"], "inputs.reference_labels",
                                             base, case)


def _tissue_inputs(data: dict, case: Case, base: Path) -> None:
    """inputs.tissues (a label map on the MRI grid) with inputs.tissue_labels
    (label value -> tissue of the conductivity table; checked against the
    table in validate())."""
    if "tissues" not in data or "tissue_labels" not in data:
        missing = "tissue_labels" if "tissues" in data else "tissues"
        raise CaseError(f"inputs.{missing}", "missing: a tissue label map needs both "
                                             "inputs.tissues and inputs.tissue_labels")
    case.tissues = _input_file(data["tissues"], "inputs.tissues", base)
    mapping = _object(data["tissue_labels"], "inputs.tissue_labels", list(data["tissue_labels"])
                      if isinstance(data["tissue_labels"], dict) else [])
    if not mapping:
        raise CaseError("inputs.tissue_labels", "is empty: map label values to tissues, "
                                                'e.g. {"1": "csf", "2": "grey_matter"}')
    for key, name in mapping.items():
        where = f"inputs.tissue_labels.{key}"
        if not re.fullmatch(r"[0-9]{1,5}", key) or not 1 <= int(key) <= 65535:
            raise CaseError(where, f"label {_show(key)} must be an integer in [1, 65535]")
        case.tissue_labels[int(key)] = _string(name, where)


# Each preprocessing filter: its parameters as (type check, default).
# Ranges repeat the filters' own clamps so that a case never relies on a
# silent clamp.
PREPROCESSING_FILTERS = {
    "anisotropic_diffusion": {
        "iterations": (lambda v, k: _number(v, k, 0, 100000, integer=True), 5),
        "time_step": (lambda v, k: _number(v, k, 1e-9, 1e6), 0.0625),
        "conductance": (lambda v, k: _number(v, k, 1e-30, 1e30), 10.0),
        "conductance_function": (lambda v, k: _string(v, k, ("exponential", "rational")), "exponential"),
        "neighbourhood": (lambda v, k: _number(v, k, 4, 26, integer=True), 6),
        "scheme": (lambda v, k: _string(v, k, ("explicit", "aos")), "explicit"),
        "stability": (lambda v, k: _string(v, k, ("split", "error")), "split"),
    },
    "power_law": {
        "gamma": (lambda v, k: _number(v, k, 1e-6, 100.0), 0.5),
        "scale": (lambda v, k: _number(v, k, 1e-12, 1e6), 1.0),
        "window": (lambda v, k: _vector(v, k, 2), None),
        "output_range": (lambda v, k: _vector(v, k, 2), None),
        "clamp": (_boolean, True),
    },
    "histogram_equalization": {
        "mode": (lambda v, k: _string(v, k, ("per_slice", "volume", "clahe")), "per_slice"),
        "slice_axis": (lambda v, k: _number(v, k, 0, 2, integer=True), 2),
        "levels": (lambda v, k: _number(v, k, 2, 65535, integer=True), 256),
        "bins": (lambda v, k: _number(v, k, 0, 1048576, integer=True), 0),
        "background_threshold": (lambda v, k: _number(v, k), None),
        "clip_limit": (lambda v, k: _number(v, k, 0.01, 1000.0), 2.0),
        "tile_grid_size": (lambda v, k: _number(v, k, 1, 64, integer=True), 8),
    },
}


def _preprocessing_step(value: Any, key: str) -> PreprocessingStep:
    if not isinstance(value, dict) or "filter" not in value:
        raise CaseError(key, f"expected an object with a 'filter' key, got {_show(value)}")
    name = _string(value["filter"], f"{key}.filter", tuple(PREPROCESSING_FILTERS))
    spec = PREPROCESSING_FILTERS[name]
    _object(value, key, ["filter", *spec])
    parameters = {}
    for parameter, (check, default) in spec.items():
        if parameter in value:
            parameters[parameter] = check(value[parameter], f"{key}.{parameter}")
        elif default is not None:
            parameters[parameter] = default
    if name == "anisotropic_diffusion" and parameters["neighbourhood"] not in (4, 6, 8, 26):
        raise CaseError(f"{key}.neighbourhood", f"{parameters['neighbourhood']} is not one of 4, 8 "
                                                "(in-slice), 6, 26 (3D)")
    if name == "power_law" and "window" in parameters and parameters["window"][1] < parameters["window"][0]:
        raise CaseError(f"{key}.window", f"{parameters['window']}: the minimum exceeds the maximum")
    return PreprocessingStep(filter=name, parameters=parameters)


def _preprocessing(value: Any, case: Case) -> None:
    data = _object(value, "preprocessing", ["mri", "ct"])
    for image, steps in data.items():
        key = f"preprocessing.{image}"
        if not isinstance(steps, list):
            raise CaseError(key, f"expected an array of filter steps, got {_show(steps)}")
        if image == "ct" and not case.has_ct:
            raise CaseError(key, "the case has no CT (inputs.ct or inputs.phantom)")
        case.preprocessing[image] = [_preprocessing_step(s, f"{key}[{i}]") for i, s in enumerate(steps)]


def _contact(value: Any, key: str, model: catalogue.ElectrodeModel) -> Contact:
    data = _object(value, key, ["index", "state", "amplitude", "unit"], ["index", "state"])
    index = _number(data["index"], f"{key}.index", 0, model.number_of_contacts - 1, integer=True)
    state = _string(data["state"], f"{key}.state", CONTACT_STATES)
    unit = _string(data.get("unit", "V"), f"{key}.unit", tuple(AMPLITUDE_LIMITS))
    limit = AMPLITUDE_LIMITS[unit]
    if state == "off":
        if "amplitude" in data and data["amplitude"] != 0:
            raise CaseError(f"{key}.amplitude", f"an 'off' contact has no amplitude, got {_show(data['amplitude'])}")
        amplitude = 0.0
    else:
        if "amplitude" not in data:
            raise CaseError(f"{key}.amplitude", f"missing: a {state} needs an amplitude in {unit}")
        amplitude = _number(data["amplitude"], f"{key}.amplitude", -limit, limit)
        # A cathode is negative, an anode positive (CaseFile.md): 0 or the
        # wrong sign would solve a different stimulation than the one named.
        if state == "cathode" and not amplitude < 0:
            raise CaseError(f"{key}.amplitude", f"a cathode's amplitude is negative "
                                                f"(in [-{limit:g}, 0) {unit}), got {_show(amplitude)}")
        if state == "anode" and not amplitude > 0:
            raise CaseError(f"{key}.amplitude", f"an anode's amplitude is positive "
                                                f"(in (0, {limit:g}] {unit}), got {_show(amplitude)}")
    return Contact(index=index, state=state, amplitude=float(amplitude), unit=unit)


def frame_to_mri(case: Case):
    """Frame mm -> MRI world mm, or None when the case has no ct_to_frame."""
    if case.ct_to_frame is None:
        return None
    ct_to_mri = case.ct_to_mri if case.phantom is None else _phantom_ct_to_mri(case.phantom)
    return np.asarray(ct_to_mri, float) @ np.linalg.inv(np.asarray(case.ct_to_frame, float))


def _lead_points(data: dict, key: str, frame_to_mri):
    """Target and entry in MRI world mm, from world or Leksell frame coordinates."""
    given = {}
    for a, b in (("target", "target_frame"), ("entry", "entry_frame"), ("entry", "ring_arc_deg"),
                 ("entry_frame", "ring_arc_deg")):
        if a in data and b in data:
            raise CaseError(f"{key}.{b}", f"cannot be combined with {key}.{a}")
    if "target" not in data and "target_frame" not in data:
        raise CaseError(f"{key}.target", "missing (give target, or target_frame in Leksell coordinates)")
    if not any(k in data for k in ("entry", "entry_frame", "ring_arc_deg")):
        raise CaseError(f"{key}.entry", "missing (give entry, entry_frame or ring_arc_deg)")
    framed = [k for k in ("target_frame", "entry_frame", "ring_arc_deg", "entry_distance_mm") if k in data]
    if framed and frame_to_mri is None:
        raise CaseError(f"{key}.{framed[0]}", "frame coordinates need inputs.ct_to_frame "
                                              "(from ./dbsplan register --frame)")
    if "entry_distance_mm" in data and "ring_arc_deg" not in data:
        raise CaseError(f"{key}.entry_distance_mm", "is only used with ring_arc_deg")
    mri_to_frame = np.linalg.inv(frame_to_mri) if frame_to_mri is not None else None

    def to_world(leksell):
        return list(framecoords.world_from_leksell(leksell, mri_to_frame))

    if "target_frame" in data:
        t_frame = _vector(data["target_frame"], f"{key}.target_frame", 3, -1000, 1000)
        given["target_frame"] = [float(v) for v in t_frame]
        target = to_world(t_frame)
    else:
        target = _vector(data["target"], f"{key}.target", 3, -1000, 1000)
    if "entry" in data:
        entry = _vector(data["entry"], f"{key}.entry", 3, -1000, 1000)
    elif "entry_frame" in data:
        e_frame = _vector(data["entry_frame"], f"{key}.entry_frame", 3, -1000, 1000)
        given["entry_frame"] = [float(v) for v in e_frame]
        entry = to_world(e_frame)
    else:
        ring, arc = _vector(data["ring_arc_deg"], f"{key}.ring_arc_deg", 2, 0, 180)
        distance = _number(data.get("entry_distance_mm", 80.0), f"{key}.entry_distance_mm", 1, 300)
        given["ring_arc_deg"] = [float(ring), float(arc)]
        given["entry_distance_mm"] = float(distance)
        t_leksell = framecoords.leksell_from_world(target, mri_to_frame)
        entry = to_world(framecoords.entry_from_ring_arc(t_leksell, ring, arc, distance))
    return [float(v) for v in target], [float(v) for v in entry], given


def _lead(value: Any, key: str, number: int, frame_to_mri=None) -> Lead:
    data = _object(value, key, ["name", "model", "target", "entry", "target_frame", "entry_frame",
                                "ring_arc_deg", "entry_distance_mm", "rotation_deg", "contacts",
                                "tip", "trajectory"],
                   ["model"])
    name = _string(data.get("name", f"lead{number}"), f"{key}.name")
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,40}", name) or set(name) == {"."}:
        raise CaseError(f"{key}.name", f"{_show(name)} must be 1-40 letters, digits, '_', '.' or "
                                       "'-', not only dots")
    model_name = _string(data["model"], f"{key}.model")
    try:
        model = catalogue.find_model(model_name)
    except KeyError as error:
        raise CaseError(f"{key}.model", error.args[0]) from None
    target, entry, given = _lead_points(data, key, frame_to_mri)
    length = math.dist(target, entry)
    if length < model.active_length_mm:
        raise CaseError(f"{key}.entry", f"is {length:.2f} mm from the target; it must be at least "
                                        f"the active length of the {model.name} "
                                        f"({model.active_length_mm:g} mm) away")
    rotation = _number(data.get("rotation_deg", 0.0), f"{key}.rotation_deg", -360, 360)
    contacts_value = data.get("contacts", [])
    if not isinstance(contacts_value, list):
        raise CaseError(f"{key}.contacts", f"expected an array, got {_show(contacts_value)}")
    contacts = [_contact(c, f"{key}.contacts[{i}]", model) for i, c in enumerate(contacts_value)]
    seen = set()
    for i, c in enumerate(contacts):
        if c.index in seen:
            raise CaseError(f"{key}.contacts[{i}].index", f"contact {c.index} is listed twice")
        seen.add(c.index)
    # One lead is voltage- or current-controlled, not both: mixed, the
    # "impedance" of a contact is not defined (it gave -247 ohm).
    units = [c.unit for c in contacts if c.state != "off"]
    for i, c in enumerate(contacts):
        if c.state != "off" and c.unit != units[0]:
            raise CaseError(f"{key}.contacts[{i}].unit", f"{_show(c.unit)} mixed with "
                            f"{_show(units[0])} on one lead: every active contact of a lead "
                            "is in V or every one in mA")
    tip = _vector(data["tip"], f"{key}.tip", 3, -1000, 1000) if "tip" in data else None
    trajectory = None
    if "trajectory" in data:
        value = data["trajectory"]
        if not isinstance(value, list) or len(value) < 2:
            raise CaseError(f"{key}.trajectory", f"expected an array of at least 2 points, got {_show(value)}")
        trajectory = [[float(v) for v in _vector(p, f"{key}.trajectory[{i}]", 3, -1000, 1000)]
                      for i, p in enumerate(value)]
    return Lead(name=name, model=model.name, target=[float(v) for v in target],
                entry=[float(v) for v in entry], rotation_deg=float(rotation), contacts=contacts,
                tip=[float(v) for v in tip] if tip else None, trajectory=trajectory,
                frame_given=given)


def _meshing(value: Any, case: Case) -> None:
    section = _object(value, "meshing", list(MESHING_KEYS))
    for key, item in section.items():
        prop, kind, low, high = MESHING_KEYS[key]
        where = f"meshing.{key}"
        if kind == "boolean":
            case.meshing[prop] = _boolean(item, where)
            continue
        number = _number(item, where, low, high, integer=(kind == "integer"))
        if kind == "positive" and number <= 0:
            raise CaseError(where, f"value {_show(item)} must be > 0")
        case.meshing[prop] = number


def _field(value: Any, case: Case, base: Path) -> None:
    keys = list(FIELD_NUMBERS) + list(FIELD_CHOICES) + list(FIELD_BOOLEANS) + [
        "conductivity", "tissue", "outside_tissue"]
    section = _object(value, "field", keys)
    for key, item in section.items():
        where = f"field.{key}"
        if key in FIELD_NUMBERS:
            attribute, low, high = FIELD_NUMBERS[key]
            case.field_options[attribute] = _number(item, where, low, high,
                                                    integer=(key == "order"))
        elif key in FIELD_CHOICES:
            attribute, choices = FIELD_CHOICES[key]
            case.field_options[attribute] = _string(item, where, choices)
        elif key in FIELD_BOOLEANS:
            if not isinstance(item, bool):
                raise CaseError(where, f"expected true or false, got {_show(item)}")
            case.field_options[FIELD_BOOLEANS[key]] = item
    if "conductivity" in section:
        text = _string(section["conductivity"], "field.conductivity")
        table = Path(text) if Path(text).is_absolute() else base / text
        if not text.lower().endswith(".json"):
            raise CaseError("field.conductivity", f"{_show(text)} must be a .json table")
        problem = _not_a_file(table)
        if problem:
            raise CaseError("field.conductivity", f"file {_show(str(table))} {problem}")
        case.field_options["conductivity"] = table
    # The table is read now, so a bad table or tissue name fails before anything runs.
    try:
        table = conductivities(case.field_options.get("conductivity"))
    except FieldError as error:
        raise CaseError("field.conductivity", str(error)) from None
    # The tissue that fills the sphere is checked also when it is the default
    # ("brain"): a table with brain 0 S/m used to pass.
    if "tissue" in section or "conductivity" in section:
        tissue = _string(section.get("tissue", FieldOptions.tissue), "field.tissue")
        if tissue not in table or tissue == "insulation" or table[tissue] <= 0:
            conducting = sorted(k for k, v in table.items() if v > 0)
            raise CaseError("field.tissue", f"{_show(tissue)} is not a conducting tissue of "
                            "the table (" + (f"one of {', '.join(conducting)}" if conducting
                                             else "it has none") + ")")
        case.field_options["tissue"] = tissue
    if "outside_tissue" in section:
        outside = _string(section["outside_tissue"], "field.outside_tissue")
        if outside not in table:
            raise CaseError("field.outside_tissue", f"{_show(outside)} is not a tissue of the table "
                            f"(one of {', '.join(sorted(table))})")
        case.field_options["outside_tissue"] = outside
    if case.field_options.get("encapsulation_thickness", 0) > 0 and "encapsulation" not in table:
        raise CaseError("field.encapsulation_thickness", "needs a tissue 'encapsulation' in the "
                        "conductivity table")
    options = case.field_settings()
    if options.lead_cell_size > options.brain_cell_size:
        raise CaseError("field.lead_cell_size", "must not exceed field.brain_cell_size")
    if options.near_radius >= options.ground_radius:
        raise CaseError("field.near_radius", "must be smaller than field.ground_radius")
    if options.ground == "brain_surface":
        if options.near_radius > 0:
            raise CaseError("field.near_radius", "is a zone of the sphere meshes; with "
                            "field.ground 'brain_surface' set the patient mesh's sizes instead")


def _outputs(value: Any, case: Case) -> None:
    if not isinstance(value, list) or not value:
        raise CaseError("outputs", f"expected a non-empty array of output names, got {_show(value)}")
    for i, name in enumerate(value):
        _string(name, f"outputs[{i}]", tuple(OUTPUTS))
        if name in case.outputs:
            raise CaseError(f"outputs[{i}]", f"{_show(name)} is listed twice")
        if name in ("ct", "ct_in_mri", "registration_check") and not case.has_ct:
            raise CaseError(f"outputs[{i}]", f"{_show(name)} needs a CT (inputs.ct or inputs.phantom)")
        if name == "field" and not any(c.state != "off" for lead in case.leads for c in lead.contacts):
            raise CaseError(f"outputs[{i}]", f"{_show(name)} needs a lead with an active contact")
        if name == "labels" and not case.has_labels:
            raise CaseError(f"outputs[{i}]", f"{_show(name)} needs inputs.reference_labels or inputs.phantom")
        case.outputs.append(name)


#: Width and height of a picture, pixels (snapshot.size, `render --size`).
SNAPSHOT_SIZE_RANGE = (64, 4096)


def snapshot_size(value: Any, key: str) -> List[int]:
    """A picture size [W, H], each in SNAPSHOT_SIZE_RANGE; CaseError naming `key` otherwise."""
    return _vector(list(value) if isinstance(value, tuple) else value, key, 2,
                   *SNAPSHOT_SIZE_RANGE, integer=True)


def validate(data: Any, path: Path) -> Case:
    """Checks a parsed case document completely; returns the typed Case."""
    top = _object(data, "", ["version", "name", "description", "inputs", "preprocessing", "leads",
                             "outputs", "output_format", "snapshot", "meshing", "field"],
                  ["inputs", "outputs"])
    version = _number(top.get("version", SCHEMA_VERSION), "version", integer=True)
    if version != SCHEMA_VERSION:
        raise CaseError("version", f"schema version {version} is not supported (this is {SCHEMA_VERSION})")
    name = _string(top.get("name", path.stem), "name")
    # The name is the default output folder (out/<name>): '.' or '..' would
    # write into out/ or the current folder.
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name) or set(name) == {"."}:
        raise CaseError("name", f"{_show(name)} must be 1-64 letters, digits, '_', '.' or '-', "
                                "not only dots")
    if "description" in top:
        _string(top["description"], "description")
    case = Case(path=path, name=name, raw=data)
    _inputs(top["inputs"], case, path.parent)
    _preprocessing(top.get("preprocessing", {}), case)
    leads_value = top.get("leads", [])
    if not isinstance(leads_value, list):
        raise CaseError("leads", f"expected an array of leads, got {_show(leads_value)}")
    to_mri = frame_to_mri(case)
    case.leads = [_lead(v, f"leads[{i}]", i, to_mri) for i, v in enumerate(leads_value)]
    names = [lead.name for lead in case.leads]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise CaseError(f"leads[{i}].name", f"{_show(n)} is used by another lead")
    case.output_format = _string(top.get("output_format", "nii.gz"), "output_format", IMAGE_FORMATS)
    if "snapshot" in top:
        snap = _object(top["snapshot"], "snapshot", ["size"])
        if "size" in snap:
            case.snapshot_size = snapshot_size(snap["size"], "snapshot.size")
    if "meshing" in top:
        _meshing(top["meshing"], case)
    if "field" in top:
        _field(top["field"], case, path.parent)
    _outputs(top["outputs"], case)
    _check_tissues(case)
    return case


def _check_tissues(case: Case) -> None:
    """The tissue map's names against the conductivity table, and what the
    patient's tissue needs."""
    if not case.tissue_labels and case.field_options.get("tissues") != "patient" \
            and "tissues" not in case.outputs:
        return
    try:
        table = conductivities(case.field_options.get("conductivity"))
    except FieldError as error:
        raise CaseError("field.conductivity", str(error)) from None
    for label, name in case.tissue_labels.items():
        if name not in table or table[name] <= 0:
            conducting = sorted(k for k, v in table.items() if v > 0)
            raise CaseError(f"inputs.tissue_labels.{label}", f"{_show(name)} is not a conducting "
                            f"tissue of the table (one of {', '.join(conducting)})")
    outside = case.field_settings().outside_tissue
    if case.field_settings().tissues == "patient" and outside not in table:
        raise CaseError("field.outside_tissue", f"{_show(outside)} is not a tissue of the table "
                        f"(one of {', '.join(sorted(table))})")
    if case.tissues is None:
        for name in ("csf", "grey_matter", "white_matter"):
            if name not in table:
                raise CaseError("field.conductivity", f"the classified tissue '{name}' is not in "
                                "the table")


def load_case(path) -> Case:
    """Reads and validates a case file; raises CaseError (one line) on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CaseError("case", f"file {_show(str(path))} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CaseError("case", f"cannot read {_show(str(path))}: {error}") from None
    try:
        data = parse_json(text)
    except json.JSONDecodeError as error:
        raise CaseError("case", f"invalid JSON at line {error.lineno} column {error.colno}: {error.msg}",
                        path) from None
    except ValueError as error:
        raise CaseError("case", str(error), path) from None
    try:
        return validate(data, path.resolve())
    except CaseError as error:
        error.path = path
        raise
