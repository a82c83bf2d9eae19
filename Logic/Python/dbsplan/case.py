"""Case (plan) files: loading and full validation before any work starts.

A case file is JSON; its schema is documented in Documentation/CaseFile.md.
:func:`load_case` either returns a :class:`Case` whose every value has been
checked, or raises :class:`CaseError` with a one-line message that names the
key path (``leads[1].target``) and the offending value.
"""
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from . import catalogue
from .errors import CaseError, FieldError
from .tissues import conductivities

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
    "mesh": "mesh.mesh (Medit), mesh.vtu, mesh_quality.md/.json, mesh.png: CGAL tetrahedral mesh of the brain with the leads as exact geometry",
}

#: The optional "meshing" object: case key -> (vtkDBSTetraMesher property, kind, low, high).
#: A criterion must be > 0 (low is exclusive for those marked "positive").
MESHING_KEYS = {
    "facet_angle": ("FacetAngle", "positive", 0.0, 90.0),
    "facet_size": ("FacetSize", "positive", 0.0, 1.0e6),
    "facet_distance": ("FacetDistance", "positive", 0.0, 1.0e6),
    "cell_radius_edge_ratio": ("CellRadiusEdgeRatio", "positive", 0.0, 1.0e6),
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
    "edge_cell_size": ("edge_cell_size", 0.0, 1.0),
    "size_grading": ("size_grading", 0.02, 5.0),
}
FIELD_CHOICES = {"inactive_contacts": ("inactive", ("floating", "insulating")),
                 "accuracy": ("accuracy", ("draft", "standard", "fine", "reference"))}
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
    edge_cell_size: float = 0.05   #: mm, cells at the contact edges (0: no grading)
    size_grading: float = 0.25     #: mm of cell size per mm of distance from the nearest contact edge
    accuracy: str = "standard"     #: draft / standard / fine / reference: scale of every size (dbsplan.field.ACCURACY_SCALES)
    error_estimate: bool = True    #: also solve two coarser levels: impedance and VTA ± error
    optimise: bool = False         #: CGAL's perturbation and exudation on the field mesh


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
    reference_labels: Optional[Path] = None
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


def _input_file(value: Any, key: str, base: Path) -> Path:
    text = _string(value, key)
    path = Path(text) if Path(text).is_absolute() else (base / text)
    if not text.lower().endswith(INPUT_SUFFIXES):
        raise CaseError(key, f"{_show(text)} has an unknown image format "
                             f"(expected {', '.join(INPUT_SUFFIXES)})")
    if not path.is_file():
        raise CaseError(key, f"file {_show(str(path))} does not exist")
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


def _inputs(value: Any, case: Case, base: Path) -> None:
    data = _object(value, "inputs", ["phantom", "mri", "ct", "ct_to_mri", "reference_labels"])
    if "phantom" in data:
        for other in ("mri", "ct", "ct_to_mri", "reference_labels"):
            if other in data:
                raise CaseError(f"inputs.{other}", "cannot be combined with inputs.phantom "
                                                   "(the phantom provides it)")
        case.phantom = _phantom(data["phantom"], "inputs.phantom")
        return
    if "mri" not in data:
        raise CaseError("inputs", "needs either 'phantom' or 'mri'")
    case.mri = _input_file(data["mri"], "inputs.mri", base)
    if "ct" in data:
        case.ct = _input_file(data["ct"], "inputs.ct", base)
        if "ct_to_mri" not in data:
            raise CaseError("inputs.ct_to_mri", "missing: a CT needs its CT->MRI matrix "
                                                "(write the identity if they are already aligned)")
        case.ct_to_mri = _matrix(data["ct_to_mri"], "inputs.ct_to_mri")
    elif "ct_to_mri" in data:
        raise CaseError("inputs.ct_to_mri", "given without inputs.ct")
    if "reference_labels" in data:
        case.reference_labels = _input_file(data["reference_labels"], "inputs.reference_labels", base)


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
    return Contact(index=index, state=state, amplitude=float(amplitude), unit=unit)


def _lead(value: Any, key: str, number: int) -> Lead:
    data = _object(value, key, ["name", "model", "target", "entry", "rotation_deg", "contacts"],
                   ["model", "target", "entry"])
    name = _string(data.get("name", f"lead{number}"), f"{key}.name")
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,40}", name):
        raise CaseError(f"{key}.name", f"{_show(name)} must be 1-40 letters, digits, '_', '.' or '-'")
    model_name = _string(data["model"], f"{key}.model")
    try:
        model = catalogue.find_model(model_name)
    except KeyError as error:
        raise CaseError(f"{key}.model", error.args[0]) from None
    target = _vector(data["target"], f"{key}.target", 3, -1000, 1000)
    entry = _vector(data["entry"], f"{key}.entry", 3, -1000, 1000)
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
    return Lead(name=name, model=model.name, target=[float(v) for v in target],
                entry=[float(v) for v in entry], rotation_deg=float(rotation), contacts=contacts)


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
    keys = list(FIELD_NUMBERS) + list(FIELD_CHOICES) + list(FIELD_BOOLEANS) + ["conductivity",
                                                                               "tissue"]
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
        if not table.is_file():
            raise CaseError("field.conductivity", f"file {_show(str(table))} does not exist")
        case.field_options["conductivity"] = table
    # The table is read now, so a bad table or tissue name fails before anything runs.
    try:
        table = conductivities(case.field_options.get("conductivity"))
    except FieldError as error:
        raise CaseError("field.conductivity", str(error)) from None
    if "tissue" in section:
        tissue = _string(section["tissue"], "field.tissue")
        if tissue not in table or tissue == "insulation" or table[tissue] <= 0:
            conducting = sorted(k for k, v in table.items() if v > 0)
            raise CaseError("field.tissue", f"{_show(tissue)} is not a conducting tissue of "
                            f"the table (one of {', '.join(conducting)})")
        case.field_options["tissue"] = tissue
    options = case.field_settings()
    if options.lead_cell_size > options.brain_cell_size:
        raise CaseError("field.lead_cell_size", "must not exceed field.brain_cell_size")
    if options.near_radius >= options.ground_radius:
        raise CaseError("field.near_radius", "must be smaller than field.ground_radius")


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
        if name in ("labels", "lead_labels", "mesh") and not case.has_labels:
            raise CaseError(f"outputs[{i}]", f"{_show(name)} needs inputs.reference_labels or inputs.phantom")
        case.outputs.append(name)


def validate(data: Any, path: Path) -> Case:
    """Checks a parsed case document completely; returns the typed Case."""
    top = _object(data, "", ["version", "name", "description", "inputs", "preprocessing", "leads",
                             "outputs", "output_format", "snapshot", "meshing", "field"],
                  ["inputs", "outputs"])
    version = _number(top.get("version", SCHEMA_VERSION), "version", integer=True)
    if version != SCHEMA_VERSION:
        raise CaseError("version", f"schema version {version} is not supported (this is {SCHEMA_VERSION})")
    name = _string(top.get("name", path.stem), "name")
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name):
        raise CaseError("name", f"{_show(name)} must be 1-64 letters, digits, '_', '.' or '-'")
    if "description" in top:
        _string(top["description"], "description")
    case = Case(path=path, name=name, raw=data)
    _inputs(top["inputs"], case, path.parent)
    _preprocessing(top.get("preprocessing", {}), case)
    leads_value = top.get("leads", [])
    if not isinstance(leads_value, list):
        raise CaseError("leads", f"expected an array of leads, got {_show(leads_value)}")
    case.leads = [_lead(v, f"leads[{i}]", i) for i, v in enumerate(leads_value)]
    names = [lead.name for lead in case.leads]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise CaseError(f"leads[{i}].name", f"{_show(n)} is used by another lead")
    case.output_format = _string(top.get("output_format", "nii.gz"), "output_format", IMAGE_FORMATS)
    if "snapshot" in top:
        snap = _object(top["snapshot"], "snapshot", ["size"])
        if "size" in snap:
            case.snapshot_size = _vector(snap["size"], "snapshot.size", 2, 64, 4096, integer=True)
    if "meshing" in top:
        _meshing(top["meshing"], case)
    if "field" in top:
        _field(top["field"], case, path.parent)
    _outputs(top["outputs"], case)
    return case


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
        data = json.loads(text, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as error:
        raise CaseError("case", f"invalid JSON at line {error.lineno} column {error.colno}: {error.msg}",
                        path) from None
    try:
        return validate(data, path.resolve())
    except CaseError as error:
        error.path = path
        raise
