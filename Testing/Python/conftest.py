"""Shared fixtures: small phantoms and case files written into tmp_path."""
import json

import pytest


def phantom_mri(size: int, spacing: float):
    """The phantom's MRI (only that port is computed) on a size^3 grid."""
    from dbsplan import imageio
    from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource
    source = vtkDBSHeadPhantomSource()
    source.SetDimensions(size, size, size)
    source.SetSpacing(spacing, spacing, spacing)
    source.Update()
    mri = imageio.vtkImageData()
    mri.DeepCopy(source.GetMRIOutput())
    return mri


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
