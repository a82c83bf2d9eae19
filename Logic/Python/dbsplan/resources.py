"""Where the resource files are (electrode catalogue, conductivities, presets, cases).

One rule for C++ and Python: vtkDBSResources (DBS::Core) answers
$DBSPLAN_RESOURCE_DIR, else the Resources installed beside the vtkDBSCore
library (the build tree mirrors the install layout), so an installed or
moved prefix finds its own files and nothing points into the source checkout.
"""
import json
from pathlib import Path

from .vtkDBSCore import vtkDBSResources


def resource_dir() -> Path:
    """The Resources folder (links resolved: the build tree links the source's)."""
    return Path(vtkDBSResources.GetDirectory()).resolve()


def resource(*parts: str) -> Path:
    return resource_dir().joinpath(*parts)


#: Digits an integer of a JSON file may have (Python refuses above 4300, with
#: a message that names an interpreter setting instead of the file).
MAX_INTEGER_DIGITS = 100


def _unique_keys(pairs):
    result = {}
    for key, value in pairs:
        if key in result:
            raise ValueError(f"duplicate key {key!r} in one object (JSON would keep only "
                             "the last one silently: write each key once)")
        result[key] = value
    return result


def _integer(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INTEGER_DIGITS:
        raise ValueError(f"a number with {len(text.lstrip('-'))} digits (at most "
                         f"{MAX_INTEGER_DIGITS})")
    return int(text)


def parse_json(text: str):
    """json.loads for the package's own files (cases, tables, catalogue):
    a duplicate key, a number of more than MAX_INTEGER_DIGITS digits and
    nesting deeper than the interpreter's recursion limit are ValueErrors
    with a one-line message (json.JSONDecodeError, a ValueError, for syntax)."""
    try:
        return json.loads(text, object_pairs_hook=_unique_keys, parse_int=_integer,
                          parse_constant=float)
    except RecursionError:
        raise ValueError("nested too deeply (arrays or objects more than about "
                         "1000 levels deep)") from None


def load_json(path: Path):
    with open(path, encoding="utf-8") as f:
        return parse_json(f.read())
