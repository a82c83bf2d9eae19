"""Shared fixtures: small phantoms and case files written into tmp_path."""
import json

import pytest


def write_case(folder, data, name="case.json"):
    path = folder / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.fixture
def small_case():
    """A phantom case small enough for unit tests (40^3 voxels of 5.5 mm)."""
    return {
        "version": 1,
        "name": "small",
        "inputs": {"phantom": {"dimensions": [40, 40, 40], "spacing": [5.5, 5.5, 5.5], "seed": 3}},
        "leads": [{"name": "right", "model": "Medtronic 3389", "target": [12, -3, -4],
                   "entry": [35, 25, 62],
                   "contacts": [{"index": 2, "state": "cathode", "amplitude": -3.0}]}],
        "outputs": ["mri", "labels"],
    }
