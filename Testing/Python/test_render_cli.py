"""`dbsplan render CASE`: the fused picture of a case, and its errors."""
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader

from conftest import write_case
from dbsplan import cli


def test_render_writes_the_fused_picture(tmp_path, small_case, capsys):
    case = write_case(tmp_path, small_case)
    assert cli.main(["render", str(case), "-o", str(tmp_path / "out"), "--size", "160", "120",
                     "-q"]) == 0
    path = tmp_path / "out" / "fused.png"
    assert str(path) in capsys.readouterr().out
    reader = vtkPNGReader()
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetOutput().GetDimensions()[:2] == (160, 120)
    pixels = vtk_to_numpy(reader.GetOutput().GetPointData().GetScalars())
    # Background plus an ivory skull: many distinct colours, not a flat frame.
    assert len(np.unique(pixels, axis=0)) > 50


def test_render_of_a_bad_case_exits_2(tmp_path, small_case, capsys):
    small_case["leads"][0]["model"] = "No Such Lead"
    case = write_case(tmp_path, small_case)
    assert cli.main(["render", str(case), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert "No Such Lead" in capsys.readouterr().err
