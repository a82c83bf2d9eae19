"""`dbsplan render CASE`: the fused picture of a case, and its errors (also
those of a render stage in `dbsplan run`)."""
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.util.vtkConstants import VTK_UNSIGNED_CHAR
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkIOImage import vtkPNGReader

from conftest import write_case
from dbsplan import cli
from dbsplan.views import snapshot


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


def test_a_render_stage_error_is_one_line_and_exit_2(tmp_path, small_case, capsys, monkeypatch):
    # A context that renders nothing: the snapshot reads back a uniform frame,
    # so its blank check raises RenderError inside the stage; `run` says so in
    # one line and exits 2 instead of a traceback.
    def uniform_frame(window):
        window.Render()
        frame = vtkImageData()
        frame.SetDimensions(*window.GetSize(), 1)
        frame.AllocateScalars(VTK_UNSIGNED_CHAR, 3)
        frame.GetPointData().GetScalars().Fill(0)
        return frame

    monkeypatch.setattr(snapshot, "capture", uniform_frame)
    small_case["outputs"] = ["snapshot"]
    case = write_case(tmp_path, small_case)
    assert cli.main(["run", str(case), "-o", str(tmp_path / "out"), "-q"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("dbsplan: error: stage 'render snapshot' failed: snapshot: "
                               "the rendered image is uniform"), lines[0]
    assert not (tmp_path / "out" / "snapshot.png").exists()
