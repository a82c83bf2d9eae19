"""One clear line for the user's mistakes: an unreadable image given to
`dbsplan info` (no VTK pipeline dump before it), a lead whose target lies
outside the image (`validate` and `run` refuse it, naming the lead and the
image's bounds), and an interpreter without VTK's bindings (a hint to
/usr/bin/python3)."""
import subprocess
import sys

import numpy as np

from conftest import write_case
from dbsplan import imageio
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def test_info_of_an_unreadable_file_is_one_line(tmp_path):
    bad = tmp_path / "scan.dcm"
    bad.write_bytes(b"DICM not really")
    truncated = tmp_path / "head.nii.gz"
    truncated.write_bytes(b"\x1f\x8b\x08\x00 broken")
    for path in (bad, truncated):
        result = run_cli("info", path)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, result.stderr
        assert str(path) in lines[0] and "vtkExecutive" not in lines[0]


def test_phantom_bounds_from_the_pipeline_information():
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(40, 40, 40)
    p.SetSpacing(5.5, 5.5, 5.5)
    p.UpdateInformation()
    bounds = imageio.world_bounds_of(p, vtkDBSHeadPhantomSource.MRIPort)
    p.Update(vtkDBSHeadPhantomSource.MRIPort)
    image = p.GetOutput(vtkDBSHeadPhantomSource.MRIPort)
    centres = image.GetBounds()  # voxel centres
    expected = [centres[a] + (-2.75 if a % 2 == 0 else 2.75) for a in range(6)]
    assert np.allclose(bounds, expected)


def test_lead_target_outside_the_image(tmp_path, small_case):
    small_case["leads"][0]["target"] = [12, -3, 400]
    path = write_case(tmp_path, small_case)
    for command in (["validate", path], ["run", path, "-o", tmp_path / "out"]):
        result = run_cli(*command)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, result.stderr
        assert "leads[0].target" in lines[0] and "'right'" in lines[0]
        assert "outside the phantom MRI" in lines[0] and "mm" in lines[0]
    assert not (tmp_path / "out").exists(), "nothing written"


def test_lead_target_outside_an_image_file(tmp_path, small_case):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(20, 20, 20)
    p.SetSpacing(4.0, 4.0, 4.0)
    p.Update(vtkDBSHeadPhantomSource.MRIPort)
    imageio.write_image(p.GetOutput(vtkDBSHeadPhantomSource.MRIPort), tmp_path / "t1.nii.gz")
    small_case["inputs"] = {"mri": "t1.nii.gz"}
    small_case["outputs"] = ["mri"]
    small_case["leads"][0]["target"] = [12, -3, -4]
    path = write_case(tmp_path, small_case)
    assert run_cli("validate", path).returncode == 0
    small_case["leads"][0]["target"] = [-100, -3, -4]
    path = write_case(tmp_path, small_case)
    result = run_cli("validate", path)
    assert result.returncode == 2
    assert "outside the MRI t1.nii.gz" in result.stderr and "x, y, z within" in result.stderr


def test_an_interpreter_without_vtk_gets_a_hint():
    code = "import sys; sys.modules['vtkmodules'] = None; import dbsplan"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode != 0
    assert "/usr/bin/python3" in result.stderr and "python3-vtk9" in result.stderr
