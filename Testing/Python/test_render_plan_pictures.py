"""The pictures of a run (snapshot.png, registration_check.png) on a small
phantom case: written, sized as asked, not blank, and listed in the report."""
import subprocess
import sys

import numpy as np
from vtkmodules.vtkIOImage import vtkPNGReader
from vtkmodules.util.numpy_support import vtk_to_numpy

from conftest import write_case


def read_png(path):
    reader = vtkPNGReader()
    reader.SetFileName(str(path))
    reader.Update()
    image = reader.GetOutput()
    return image.GetDimensions(), vtk_to_numpy(image.GetPointData().GetScalars())


def test_snapshot_and_registration_check(tmp_path, small_case):
    small_case["outputs"] = ["snapshot", "registration_check"]
    small_case["snapshot"] = {"size": [200, 160]}
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "dbsplan", "run", str(write_case(tmp_path, small_case)),
                             "-o", str(out), "-q"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    dims, pixels = read_png(out / "snapshot.png")
    assert dims[:2] == (200, 160)
    assert pixels.std() > 5  # a scene, not a uniform frame
    dims, pixels = read_png(out / "registration_check.png")
    assert dims[1] == 256
    orange = (pixels[:, 0] > 150) & (pixels[:, 2] < 100)
    assert orange.mean() > 0.01  # the CT bone is drawn over the MRI
    report = (out / "report.md").read_text()
    assert "![snapshot](snapshot.png)" in report
    assert "![registration_check](registration_check.png)" in report
