"""Skull stripping from Python, the CLI (`dbsplan strip`) and a case file."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import write_case
from dbsplan import imageio
from dbsplan.case import load_case
from dbsplan.pipeline import Plan
from dbsplan.skullstrip import SkullStripError, strip
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource

DATA = Path("/usr/share/doc/insighttoolkit5-examples/examples/Data")
T1 = DATA / "KmeansTest_T1UCharRaw.nii.gz"
REFERENCE = DATA / "KmeansTest_T1RawSkullStrip.nii.gz"


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True)


def dice(a, b):
    return 2.0 * np.logical_and(a, b).sum() / (a.sum() + b.sum())


def phantom(port, dims=(64, 64, 64), spacing=3.2):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(*dims)
    p.SetSpacing(spacing, spacing, spacing)
    p.Update(port)
    return p.GetOutput(port)


def test_real_t1_matches_reference():
    # The reference's non-zero voxels (labels 4, 5, 6) are the brain mask
    # (Documentation/SkullStrip.md). Measured 0.959.
    result = strip(imageio.read_image(T1))
    reference = imageio.scalars(imageio.read_image(REFERENCE)) > 0
    mask = imageio.scalars(result.mask) > 0
    assert dice(mask, reference) >= 0.95
    assert 1000 < result.volume_ml < 2000
    assert result.low_threshold < result.statistics["grey_mean"] < result.high_threshold


def test_steps_are_kept_and_nested():
    result = strip(phantom(0), keep_steps=True)
    steps = {s: imageio.scalars(image).astype(bool) for s, image in result.steps.items()}
    assert sorted(steps) == list(range(1, 8))
    # Erosions shrink, the marker lies in the eroded image, the
    # reconstruction lies in the threshold image, hole filling only adds.
    assert not (steps[2] & ~steps[1]).any()
    assert not (steps[4] & ~steps[3]).any()
    assert not (steps[5] & ~steps[4]).any()
    assert not (steps[6] & ~steps[1]).any()
    assert not (steps[6] & ~steps[7]).any()
    assert np.array_equal(steps[7], imageio.scalars(result.mask).astype(bool))


def test_given_statistics_are_used():
    result = strip(phantom(0), statistics={"ventricle_mean": 300, "ventricle_sigma": 0,
                                           "white_mean": 780, "white_sigma": 50})
    assert result.low_threshold == 300 and result.high_threshold == 930


@pytest.mark.parametrize("port, words", [(2, "label image"), (1, "CT in Hounsfield units")])
def test_wrong_kind_of_image_is_refused(port, words):
    with pytest.raises(SkullStripError, match=words):
        strip(phantom(port))


def test_cli_writes_mask_and_masked_mri_with_geometry(tmp_path):
    result = run_cli("strip", T1, "-o", tmp_path / "mask.nii.gz", "--masked", tmp_path / "brain.vti")
    assert result.returncode == 0, result.stderr
    assert "thresholds [" in result.stdout
    t1 = imageio.read_image(T1)
    mask = imageio.read_image(tmp_path / "mask.nii.gz")
    brain = imageio.read_image(tmp_path / "brain.vti")
    for image in (mask, brain):
        assert image.GetDimensions() == t1.GetDimensions()
        assert np.allclose(imageio.voxel_to_world(image), imageio.voxel_to_world(t1))
    m = imageio.scalars(mask)
    assert set(np.unique(m)) == {0, 1}
    assert np.array_equal(imageio.scalars(brain), np.where(m > 0, imageio.scalars(t1), 0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["brain.vti", "mask.nii.gz"]


def test_cli_refuses_bad_input_without_writing(tmp_path):
    out = tmp_path / "mask.nii.gz"
    result = run_cli("strip", REFERENCE, "-o", out)
    assert result.returncode == 2
    assert "label image" in result.stderr and "returned failure" not in result.stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []
    result = run_cli("strip", T1, "-o", tmp_path / "mask.png")
    assert result.returncode == 2 and ".nii, .nii.gz or .vti" in result.stderr
    result = run_cli("strip", tmp_path / "missing.nii.gz", "-o", out)
    assert result.returncode == 2


def test_case_outputs_brain_mask_and_brain(tmp_path, small_case):
    small_case["inputs"]["phantom"].update({"dimensions": [64, 64, 64], "spacing": [3.2, 3.2, 3.2]})
    small_case["outputs"] = ["brain_mask", "brain"]
    case = load_case(write_case(tmp_path, small_case))
    plan = Plan(case, tmp_path / "out", show_progress=False)
    assert plan.needed() == ["mri", "skull_strip", "write_brain_mask", "write_brain"]
    summary = plan.run()
    mask = imageio.scalars(imageio.read_image(summary.outputs["brain_mask"]))
    labels = imageio.scalars(phantom(2))
    assert dice(mask > 0, (labels >= 4) & (labels <= 8)) >= 0.9
    assert summary.outputs["brain"].name == "brain.nii.gz"
    assert any("skull strip" in note for note in summary.notes)


def test_cli_given_statistics(tmp_path):
    # The estimated statistics of the real T1, given by hand, reproduce its mask;
    # statistics that select nothing fail at step 1 and say they were given.
    auto = tmp_path / "auto.nii.gz"
    assert run_cli("strip", T1, "-o", auto, "-q").returncode == 0
    r = strip(imageio.read_image(T1)).statistics
    given = tmp_path / "given.nii.gz"
    result = run_cli("strip", T1, "-o", given, "--statistics", r["ventricle_mean"],
                     r["ventricle_sigma"], r["white_mean"], r["white_sigma"])
    assert result.returncode == 0, result.stderr
    assert np.array_equal(imageio.scalars(imageio.read_image(auto)),
                          imageio.scalars(imageio.read_image(given)))
    result = run_cli("strip", T1, "-o", tmp_path / "none.nii.gz", "--statistics", 900, 1, 950, 1)
    assert result.returncode == 2
    assert "Step 1 (threshold)" in result.stderr and "(given)" in result.stderr


def test_cli_writes_the_steps(tmp_path):
    result = run_cli("strip", T1, "-o", tmp_path / "mask.nii.gz", "--steps", tmp_path / "steps", "-q")
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in (tmp_path / "steps").iterdir())
    assert names == ["step1_threshold.nii.gz", "step2_bridge_erosion.nii.gz",
                     "step3_slice_hole_filling.nii.gz", "step4_connection_erosion.nii.gz",
                     "step5_largest_component.nii.gz", "step6_conditional_dilation.nii.gz",
                     "step7_hole_filling_in_all_directions.nii.gz"]
    last = imageio.scalars(imageio.read_image(tmp_path / "steps" / names[-1]))
    assert np.array_equal(last, imageio.scalars(imageio.read_image(tmp_path / "mask.nii.gz")))
