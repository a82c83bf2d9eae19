"""Where the resource files are (electrode catalogue, presets, cases)."""
import json
import os
from pathlib import Path

from . import _build_info


def resource_dir() -> Path:
    """The Resources folder: $DBSPLAN_RESOURCE_DIR, else the one this build knows."""
    return Path(os.environ.get("DBSPLAN_RESOURCE_DIR", _build_info.RESOURCE_DIR))


def resource(*parts: str) -> Path:
    return resource_dir().joinpath(*parts)


def load_json(path: Path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)
