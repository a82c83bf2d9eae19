# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Sweep files: a cohort of cases times a grid or list of changes, expanded
into runs that are each a complete, validated case document.

    {"version": 1, "name": "amplitudes",
     "cases": ["p01.json", {"case": "p02.json", "target_structure": "p02_stn.nii.gz"}],
     "grid": [{"parameter": "leads.left.contacts.1.amplitude", "values": [-1, -2, -3]},
              {"parameter": "conductivity.brain", "values": [0.1, 0.2]}],
     "runs": [{"leads.left.target_offset_mm": [1, 0, 0]}],
     "outputs": []}

Every run is the base case with its changes applied to the case's JSON and
then validated by :func:`dbsplan.case.validate` exactly as a case file is, so
a sweep cannot run what a case file could not say. The whole sweep is checked
before any work starts: a bad parameter or a value a case would refuse is one
line naming the run's changes. A run's identity is the SHA-256 of its
resolved case document (absolute paths, the conductivity table's contents)
and the DBSPlan version: a rerun of the same sweep finds the same keys.
Documentation/Sweeps.md has the parameter vocabulary.
"""
import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

from . import __version__
from .case import CaseError, Case, validate
from .errors import DBSPlanError
from .files import write_text
from .tissues import conductivities

SWEEP_VERSION = 1
#: More runs than this is almost certainly a mistyped grid.
MAX_RUNS = 100000


class SweepError(DBSPlanError):
    """A sweep file that cannot be run; the message names the file and key."""


@dataclass
class Run:
    """One run of a sweep: a resolved, validated case and the changes that made it."""
    run_id: str
    case_label: str
    parameters: Dict[str, Any]
    document: Dict[str, Any]
    case: Case
    #: The case's target structure (a 0/nonzero mask image), or None.
    target_structure: Optional[Path] = None


@dataclass
class Sweep:
    path: Path
    name: str
    runs: List[Run]
    outputs: List[str] = field(default_factory=list)
    superposition: bool = True


def _show(value: Any) -> str:
    text = json.dumps(value) if not isinstance(value, Path) else f"'{value}'"
    return text if len(text) <= 60 else text[:57] + "..."


def _fail(path: Path, key: str, problem: str):
    raise SweepError(f"{path}: {key}: {problem}")


def _load_json(path: Path, what: str) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepError(f"{what} {_show(str(path))} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise SweepError(f"cannot read {what} {_show(str(path))}: {error}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise SweepError(f"{path}: invalid JSON at line {error.lineno} column {error.colno}: "
                         f"{error.msg}") from None
    except RecursionError:
        raise SweepError(f"{path}: JSON nested too deeply") from None


# ---------------------------------------------------------------------------
# Changes: "parameter path" -> value, applied to a case document


def _lead_entries(document: dict, name: str, parameter: str) -> List[dict]:
    leads = document.get("leads", [])
    if not isinstance(leads, list):
        raise CaseError("leads", "expected an array")
    chosen = [lead for i, lead in enumerate(leads)
              if name == "*" or lead.get("name", f"lead{i}") == name]
    if not chosen:
        names = ", ".join(lead.get("name", f"lead{i}") for i, lead in enumerate(leads)) or "none"
        raise KeyError(f"'{parameter}': the case has no lead '{name}' (leads: {names})")
    return chosen


def _set_contact(lead: dict, index: int, key: Optional[str], value: Any) -> None:
    contacts = lead.setdefault("contacts", [])
    entry = next((c for c in contacts if c.get("index") == index), None)
    if entry is None:
        entry = {"index": index, "state": "off"}
        contacts.append(entry)
    if key is None:
        if not isinstance(value, dict):
            raise ValueError("a contact is an object {state, amplitude, unit}")
        entry.clear()
        entry.update({"index": index, **value})
    else:
        entry[key] = value
    if entry.get("state") == "off":
        entry.pop("amplitude", None)
    contacts.sort(key=lambda c: c.get("index", 0))


def _offset(lead: dict, value: Any) -> None:
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value)):
        raise ValueError("an offset is [dx, dy, dz] in mm")
    for key in ("target", "entry"):
        lead[key] = [float(p) + float(d) for p, d in zip(lead[key], value)]


def apply_change(document: dict, parameter: str, value: Any, tables: Dict[str, float]) -> None:
    """Applies one change to a case document in place. `tables` collects the
    conductivity overrides (tissue -> S/m) for :func:`resolve`."""
    parts = parameter.split(".")
    head = parts[0]
    if head == "leads" and len(parts) >= 3:
        for lead in _lead_entries(document, parts[1], parameter):
            rest = parts[2:]
            if rest == ["contacts"]:
                if not isinstance(value, list):
                    raise ValueError("'contacts' is an array of contact objects")
                lead["contacts"] = copy.deepcopy(value)
            elif rest[0] == "contacts" and len(rest) in (2, 3):
                try:
                    index = int(rest[1])
                except ValueError:
                    raise KeyError(f"'{parameter}': contact index {rest[1]!r} is not a number") from None
                key = rest[2] if len(rest) == 3 else None
                if key not in (None, "state", "amplitude", "unit"):
                    raise KeyError(f"'{parameter}': a contact has state, amplitude and unit")
                _set_contact(lead, index, key, value)
            elif rest == ["target_offset_mm"]:
                _offset(lead, value)
            elif rest in (["rotation_deg"], ["model"], ["target"], ["entry"]):
                lead[rest[0]] = value
            else:
                raise KeyError(f"'{parameter}': a lead parameter is contacts[.K[.state|amplitude|"
                               "unit]], target_offset_mm, rotation_deg, model, target or entry")
    elif head == "conductivity" and len(parts) == 2:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError("a conductivity is a number in S/m")
        tables[parts[1]] = float(value)
    elif head in ("field", "meshing") and len(parts) == 2:
        document.setdefault(head, {})[parts[1]] = value
    else:
        raise KeyError(f"'{parameter}': a parameter is leads.NAME.*, conductivity.TISSUE, "
                       "field.KEY or meshing.KEY")


def _table_with(document: dict, base: Path, overrides: Dict[str, float], store: Path) -> None:
    """Writes the case's conductivity table with `overrides` into `store`
    (named by its content) and points the document's field.conductivity at it."""
    section = document.get("field", {}) if isinstance(document.get("field"), dict) else {}
    current = section.get("conductivity")
    source = None
    if isinstance(current, str):
        source = Path(current) if Path(current).is_absolute() else base / current
    table = conductivities(source)
    for tissue, value in overrides.items():
        if tissue not in table:
            raise KeyError(f"'conductivity.{tissue}': the table has no tissue '{tissue}' "
                           f"(tissues: {', '.join(sorted(table))})")
        if not (value >= 0 and math.isfinite(value)):
            raise ValueError(f"conductivity.{tissue} must be a number >= 0 S/m")
        table[tissue] = value
    text = json.dumps({"tissues": table}, sort_keys=True, indent=1)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    store.mkdir(parents=True, exist_ok=True)
    path = store / f"conductivity-{digest}.json"
    if not path.exists():
        write_text(text + "\n", path)
    document.setdefault("field", {})["conductivity"] = str(path)


def _absolute_paths(document: dict, base: Path) -> None:
    """Input paths of the case made absolute, so the run key holds where the
    data is and the run works from any folder."""
    inputs = document.get("inputs")
    if isinstance(inputs, dict):
        for key, value in inputs.items():
            if isinstance(value, str) and not Path(value).is_absolute():
                inputs[key] = str((base / value).resolve())
    section = document.get("field")
    if isinstance(section, dict) and isinstance(section.get("conductivity"), str):
        value = section["conductivity"]
        if not Path(value).is_absolute():
            section["conductivity"] = str((base / value).resolve())


def run_key(document: dict, context: Optional[dict] = None) -> str:
    """The run's identity: a hash of its resolved case with the conductivity
    table's contents in place of its file name (so the key does not depend on
    where the output folder is) and the DBSPlan version."""
    keyed = copy.deepcopy(document)
    section = keyed.get("field")
    if isinstance(section, dict) and isinstance(section.get("conductivity"), str):
        section["conductivity"] = conductivities(Path(section["conductivity"]))
    text = json.dumps({"dbsplan": __version__, "case": keyed, **(context or {})}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------
# The sweep file


def _changes(path: Path, top: dict) -> List[Dict[str, Any]]:
    """The sweep's variations: the product of the grid's axes, then the
    listed runs (each a {parameter: value} object); one empty variation when
    the file has neither (each case as it is)."""
    grid = top.get("grid", [])
    if not isinstance(grid, list):
        _fail(path, "grid", f"expected an array of {{parameter, values}} axes, got {_show(grid)}")
    axes: List[List[Tuple[str, Any]]] = []
    for i, axis in enumerate(grid):
        where = f"grid[{i}]"
        if not isinstance(axis, dict) or set(axis) != {"parameter", "values"}:
            _fail(path, where, f"expected {{\"parameter\": ..., \"values\": [...]}}, got {_show(axis)}")
        if not isinstance(axis["parameter"], str):
            _fail(path, f"{where}.parameter", f"expected a string, got {_show(axis['parameter'])}")
        if not isinstance(axis["values"], list) or not axis["values"]:
            _fail(path, f"{where}.values", f"expected a non-empty array, got {_show(axis['values'])}")
        axes.append([(axis["parameter"], v) for v in axis["values"]])
    listed = top.get("runs", [])
    if not isinstance(listed, list) or not all(isinstance(r, dict) for r in listed):
        _fail(path, "runs", "expected an array of {parameter: value} objects")
    count = math.prod(len(a) for a in axes) if axes else 0
    if count + len(listed) > MAX_RUNS:
        _fail(path, "grid", f"{count + len(listed)} variations; at most {MAX_RUNS}")
    variations = [dict(choice) for choice in itertools.product(*axes)] if axes else []
    variations += [dict(r) for r in listed]
    return variations or [{}]


def _cases(path: Path, top: dict) -> List[Tuple[str, Path, Optional[Path]]]:
    value = top.get("cases")
    if not isinstance(value, list) or not value:
        _fail(path, "cases", f"expected a non-empty array of case files, got {_show(value)}")
    cases = []
    for i, item in enumerate(value):
        where = f"cases[{i}]"
        if isinstance(item, str):
            item = {"case": item}
        if not isinstance(item, dict) or "case" not in item or \
                not set(item) <= {"case", "label", "target_structure"}:
            _fail(path, where, "expected a case file name or {case, label, target_structure}")
        for key in item:
            if not isinstance(item[key], str):
                _fail(path, f"{where}.{key}", f"expected a string, got {_show(item[key])}")
        case_path = (path.parent / item["case"]).resolve()
        structure = None
        if "target_structure" in item:
            structure = (path.parent / item["target_structure"]).resolve()
            if not structure.is_file():
                _fail(path, f"{where}.target_structure", f"file '{structure}' does not exist")
        label = item.get("label", case_path.stem)
        if any(label == c[0] for c in cases):
            _fail(path, f"{where}.label", f"'{label}' names two cases (give each a label)")
        cases.append((label, case_path, structure))
    return cases


def resolve(base_document: dict, base: Path, changes: Dict[str, Any], store: Path) -> dict:
    """The case document of one run: `changes` applied to a copy of the base
    case, paths absolute, conductivity overrides written to a table in `store`."""
    document = copy.deepcopy(base_document)
    overrides: Dict[str, float] = {}
    for parameter, value in changes.items():
        apply_change(document, parameter, value, overrides)
    _absolute_paths(document, base)
    if overrides:
        _table_with(document, base, overrides, store)
    return document


def load_sweep(path, store) -> Sweep:
    """Reads a sweep file and expands and validates every run; `store` is the
    output folder (conductivity tables of the runs are written to
    `store/tables`). Raises SweepError (one line) on any problem."""
    path = Path(path).resolve()
    top = _load_json(path, "sweep file")
    if not isinstance(top, dict):
        raise SweepError(f"{path}: expected a JSON object")
    unknown = sorted(set(top) - {"version", "name", "description", "cases", "grid", "runs",
                                 "outputs", "superposition"})
    if unknown:
        _fail(path, unknown[0], "unknown key (allowed: version, name, description, cases, "
                                "grid, runs, outputs, superposition)")
    if top.get("version", SWEEP_VERSION) != SWEEP_VERSION:
        _fail(path, "version", f"{_show(top.get('version'))} is not supported (this is {SWEEP_VERSION})")
    name = top.get("name", path.stem)
    if not isinstance(name, str) or not name:
        _fail(path, "name", f"expected a non-empty string, got {_show(name)}")
    outputs = top.get("outputs", [])
    if not isinstance(outputs, list) or not all(isinstance(o, str) for o in outputs):
        _fail(path, "outputs", f"expected an array of case output names, got {_show(outputs)}")
    superposition = top.get("superposition", True)
    if not isinstance(superposition, bool):
        _fail(path, "superposition", f"expected true or false, got {_show(superposition)}")
    variations = _changes(path, top)
    runs: List[Run] = []
    seen: Dict[str, str] = {}
    for label, case_path, structure in _cases(path, top):
        base_document = _load_json(case_path, "case file")
        if not isinstance(base_document, dict):
            raise SweepError(f"{case_path}: expected a JSON object")
        for changes in variations:
            where = f"case '{label}' with {_show(changes)}"
            try:
                document = resolve(base_document, case_path.parent, changes, Path(store) / "tables")
                # The sweep's outputs replace the case's; "field" is what every run computes.
                document["outputs"] = list(outputs) or ["field"]
                case = validate(document, case_path)
            except CaseError as error:
                raise SweepError(f"{path}: {where}: {error}") from None
            except (KeyError, ValueError, TypeError) as error:
                message = error.args[0] if error.args else str(error)
                raise SweepError(f"{path}: {where}: {message}") from None
            if not any(c.state != "off" for lead in case.leads for c in lead.contacts):
                raise SweepError(f"{path}: {where}: no lead has an active contact")
            key = run_key(document, {"label": label,
                                     "target_structure": str(structure) if structure else None})
            if key in seen:
                raise SweepError(f"{path}: {where}: the same run as {seen[key]}")
            seen[key] = where
            runs.append(Run(key, label, changes, document, case, structure))
    return Sweep(path, name, runs, list(outputs), superposition)
