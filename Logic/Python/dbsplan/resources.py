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


def load_json(path: Path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)
