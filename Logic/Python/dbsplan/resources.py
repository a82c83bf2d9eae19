"""Where the resource files are (electrode catalogue, presets, cases)."""
import json
import os
from pathlib import Path

from . import _build_info


def resource_dir() -> Path:
    """The Resources folder: $DBSPLAN_RESOURCE_DIR, else the one this build knows."""
    if "DBSPLAN_RESOURCE_DIR" in os.environ:
        return Path(os.environ["DBSPLAN_RESOURCE_DIR"])
    return (Path(__file__).parent / _build_info.RESOURCE_DIR).resolve()


def resource(*parts: str) -> Path:
    return resource_dir().joinpath(*parts)


def load_json(path: Path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)
