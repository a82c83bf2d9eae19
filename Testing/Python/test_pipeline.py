"""`dbsplan run` without rendering: stage selection, outputs, report, errors."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import write_case
from dbsplan import imageio
from dbsplan.case import load_case
from dbsplan.pipeline import Plan, resample_onto
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)


def test_only_needed_stages(tmp_path, small_case):
    case = load_case(write_case(tmp_path, small_case))
    assert Plan(case, tmp_path).needed() == ["mri", "write_mri", "labels", "write_labels"]
    small_case["outputs"] = ["ct_in_mri"]
    case = load_case(write_case(tmp_path, small_case))
    assert Plan(case, tmp_path).needed() == ["mri", "ct", "ct_in_mri", "write_ct_in_mri"]


def test_run_writes_outputs_and_report(tmp_path, small_case):
    case_path = write_case(tmp_path, small_case)
    out = tmp_path / "out"
    result = run_cli("run", case_path, "-o", out)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["dbsplan-run.json", "labels.nii.gz", "mri.nii.gz",
                                                     "report.md"]
    report = (out / "report.md").read_text()
    for words in ("# DBSPlan report: small", "| phantom MRI |", "[mri.nii.gz](mri.nii.gz)",
                  "Medtronic 3389", "2: cathode -3 V"):
        assert words in report, words
    mri = imageio.read_image(out / "mri.nii.gz")
    assert mri.GetDimensions() == (40, 40, 40)
    assert mri.GetSpacing() == pytest.approx((5.5, 5.5, 5.5))
    assert mri.GetOrigin() == pytest.approx((-107.25, -107.25, -107.25))


@pytest.mark.parametrize("change, words", [
    ({"colour": 1}, "colour: unknown key"),
    ({"inputs": {"mri": "nowhere.nii.gz"}}, "inputs.mri: file"),
    ({"leads": "left"}, "leads: expected an array"),
])
def test_bad_case_exits_non_zero_and_writes_nothing(tmp_path, small_case, change, words):
    small_case.update(change)
    out = tmp_path / "out"
    result = run_cli("run", write_case(tmp_path, small_case), "-o", out)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert not out.exists()


def test_unreadable_input_fails_before_any_stage(tmp_path):
    # Every input's header is opened before the first stage (issue 18).
    (tmp_path / "t1.nii.gz").write_bytes(b"not gzip at all")
    path = write_case(tmp_path, {"inputs": {"mri": "t1.nii.gz"}, "outputs": ["mri"]})
    result = run_cli("run", path, "-o", tmp_path / "out")
    assert result.returncode == 2
    assert "inputs.mri: cannot read" in result.stderr and "t1.nii.gz" in result.stderr
    assert not (tmp_path / "out").exists()


def test_validate_and_info(tmp_path, small_case):
    path = write_case(tmp_path, small_case)
    result = run_cli("validate", path)
    assert result.returncode == 0 and "stages mri, write_mri" in result.stdout
    run_cli("run", path, "-o", tmp_path / "out", "-q")
    result = run_cli("info", tmp_path / "out" / "mri.nii.gz")
    assert result.returncode == 0 and "40 x 40 x 40" in result.stdout and "sform" in result.stdout
    assert run_cli("info", tmp_path / "none.nii").returncode == 2


def phantom_images(rotation=(4.0, -3.0, 6.0)):
    source = vtkDBSHeadPhantomSource()
    source.SetDimensions(64, 64, 64)
    source.SetSpacing(3.5, 3.5, 3.5)
    source.SetCTRotation(*rotation)
    images = []
    for port in range(3):
        source.Update(port)
        images.append(imageio.vtkImageData())
        images[-1].DeepCopy(source.GetOutput(port))
    from vtkmodules.vtkCommonMath import vtkMatrix4x4
    m = vtkMatrix4x4()
    source.GetCTToMRIMatrix(m)
    return images, np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])


def bone_in_skull(ct_in_mri, labels):
    bone = imageio.scalars(ct_in_mri) > 300
    skull = imageio.scalars(labels) == vtkDBSHeadPhantomSource.Skull
    return (bone & skull).sum() / skull.sum()


def test_ct_registration_puts_bone_on_the_skull():
    (mri, ct, labels), ct_to_mri = phantom_images()
    assert bone_in_skull(resample_onto(ct, ct_to_mri, mri, -1000.0), labels) > 0.9
    # The identity (a forgotten matrix) misses the skull: the test can fail.
    assert bone_in_skull(resample_onto(ct, np.eye(4), mri, -1000.0), labels) < 0.75


def test_resampling_honours_direction_matrices():
    (mri, ct, labels), ct_to_mri = phantom_images()
    # Give the CT an oblique direction and move its origin so that its world
    # geometry is unchanged: the resampled result must not change.
    c, s = np.cos(0.3), np.sin(0.3)
    d = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    oblique = imageio.vtkImageData()
    oblique.DeepCopy(ct)
    # world = o' + D (s * ijk) must equal the old world = o + s * ijk composed
    # with a rotation R of the CT frame: fold R into ct_to_mri instead.
    oblique.SetDirectionMatrix(*d.flatten())
    r = np.eye(4)
    r[:3, :3] = d
    o = np.array(ct.GetOrigin())
    r[:3, 3] = o - d @ o  # oblique world -> plain world is the inverse of this
    moved = ct_to_mri @ np.linalg.inv(r)
    a = imageio.scalars(resample_onto(ct, ct_to_mri, mri, -1000.0)).astype(float)
    b = imageio.scalars(resample_onto(oblique, moved, mri, -1000.0)).astype(float)
    assert np.abs(a - b).max() <= 1.0


ITK_DATA = "/usr/share/doc/insighttoolkit5-examples/examples/Data"


def test_real_t1_geometry_and_case(tmp_path):
    # Installed by the launcher's set-up (insighttoolkit5-examples).
    info = {}
    t1 = imageio.read_image(f"{ITK_DATA}/KmeansTest_T1UCharRaw.nii.gz", info)
    assert t1.GetDimensions() == (128, 128, 62)
    assert t1.GetSpacing() == pytest.approx((2.0, 2.0, 3.0))
    assert info["orientation"] == "sform"
    # Coronal slices: i runs to patient left (-x), j superior (+z), k anterior (+y).
    d = imageio.voxel_to_world(t1)[:3, :3] / np.array([2.0, 2.0, 3.0])
    assert d == pytest.approx(np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]]))
    data = {"inputs": {"mri": f"{ITK_DATA}/KmeansTest_T1UCharRaw.nii.gz",
                       "reference_labels": f"{ITK_DATA}/KmeansTest_T1RawSkullStrip.nii.gz"},
            "outputs": ["mri", "labels"], "output_format": "vti"}
    out = tmp_path / "out"
    result = run_cli("run", write_case(tmp_path, data), "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    back = imageio.read_image(out / "mri.vti")
    assert imageio.voxel_to_world(back) == pytest.approx(imageio.voxel_to_world(t1))
    assert (imageio.scalars(back) == imageio.scalars(t1)).all()


def test_preprocessing_runs_in_order_and_is_reported(tmp_path, small_case):
    small_case["preprocessing"] = {"mri": [
        {"filter": "anisotropic_diffusion", "scheme": "aos", "iterations": 2, "time_step": 1.0,
         "conductance": 30.0},
        {"filter": "histogram_equalization", "mode": "volume", "levels": 1000}]}
    small_case["outputs"] = ["mri"]
    out = tmp_path / "out"
    result = run_cli("run", write_case(tmp_path, small_case), "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    mri = imageio.read_image(out / "mri.nii.gz")
    values = imageio.scalars(mri)
    assert values.dtype == np.float32 and values.max() == 999  # diffused (float), then equalized
    report = (out / "report.md").read_text()
    assert "| preprocess MRI |" in report
    assert "anisotropic_diffusion(iterations=2" in report and "2 steps" in report
    assert "histogram_equalization(mode=volume" in report


def test_preprocessing_error_names_the_step(tmp_path, small_case):
    small_case["preprocessing"] = {"mri": [{"filter": "anisotropic_diffusion", "time_step": 50.0,
                                            "stability": "error"}]}
    result = run_cli("run", write_case(tmp_path, small_case), "-o", tmp_path / "out", "-q")
    assert result.returncode == 2
    assert "step 0 (anisotropic_diffusion)" in result.stderr and "stability limit" in result.stderr
