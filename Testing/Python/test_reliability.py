# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Issue 18, the command line's side: every bad case, argument or output
folder is one line on stderr and exit code 2 (never a traceback), no input
is overwritten, the output folder carries a manifest that says whether the
run completed, and work that would not end (diffusion sub-steps, mesh
facets) or a field that is no stimulation is refused. Each test names the
item of the issue it covers."""
import json
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import phantom_mri, write_case
from dbsplan import imageio, runfolder
from dbsplan.case import load_case
from dbsplan.errors import CaseError, DBSPlanError, FieldError
from dbsplan.pipeline import Plan, check_contacts


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def assert_one_line(result, *parts):
    """Exit code 2 and exactly one stderr line holding every part."""
    assert result.returncode == 2, (result.returncode, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for part in parts:
        assert part in lines[0], (part, lines[0])
    return lines[0]


@pytest.fixture
def mri_file(tmp_path):
    """A small phantom MRI as mri.nii.gz next to the case."""
    path = tmp_path / "mri.nii.gz"
    imageio.write_image(phantom_mri(20, 4.0), path)
    return path


def file_case(small_case, **inputs):
    small_case["inputs"] = inputs
    small_case["outputs"] = ["mri"]
    return small_case


# -- item 8: tracebacks ---------------------------------------------------------

def test_output_folder_that_is_a_file(tmp_path, small_case):
    case = write_case(tmp_path, small_case)
    afile = tmp_path / "taken"
    afile.write_text("x")
    assert_one_line(run_cli("run", case, "-o", afile), "is a file, not a folder")
    assert_one_line(run_cli("run", case, "-o", afile / "below"), str(afile), "is a file")
    assert afile.read_text() == "x"


def test_json_nested_deeply_and_huge_numbers(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 5000 + "]" * 5000)
    assert_one_line(run_cli("validate", deep), "deep.json", "nested too deeply")
    digits = tmp_path / "digits.json"
    digits.write_text('{"version": ' + "1" * 5000 + "}")
    assert_one_line(run_cli("validate", digits), "digits.json", "5000 digits")


def test_duplicate_keys_are_refused(tmp_path):
    # item 16: the last one used to win silently.
    path = tmp_path / "dup.json"
    path.write_text('{"name": "a", "name": "b", "inputs": {"phantom": {}}, "outputs": ["mri"]}')
    assert_one_line(run_cli("validate", path), "dup.json", "duplicate key 'name'")
    table = tmp_path / "table.json"
    table.write_text('{"tissues": {"brain": 0.2, "brain": 0.3, "insulation": 0}}')
    with pytest.raises(DBSPlanError, match="duplicate key 'brain'"):
        from dbsplan.tissues import conductivities
        conductivities(table)


def _zero_dim1(path):
    """An uncompressed NIfTI-1 copy with dim[1] = 0 (int16 at byte 42)."""
    data = bytearray(path.read_bytes())
    data[42:44] = struct.pack("<h", 0)
    path.write_bytes(bytes(data))


def test_a_broken_label_image_fails_before_anything_is_written(tmp_path, small_case, mri_file):
    labels = tmp_path / "labels.nii"
    imageio.write_image(phantom_mri(20, 4.0), labels)
    _zero_dim1(labels)
    small_case = file_case(small_case, mri="mri.nii.gz", reference_labels="labels.nii")
    small_case["outputs"] = ["mri", "labels"]
    case = write_case(tmp_path, small_case)
    out = tmp_path / "out"
    line = assert_one_line(run_cli("run", case, "-o", out), "inputs.reference_labels", "dim[1]")
    assert "reshape" not in line
    assert not out.exists(), "the MRI was written before the labels were opened"
    assert_one_line(run_cli("validate", case), "inputs.reference_labels", "dim[1]")


# -- item 10: no input overwritten -----------------------------------------------

def test_an_output_over_its_input_is_refused(tmp_path, small_case, mri_file):
    case = write_case(tmp_path, file_case(small_case, mri="mri.nii.gz"))
    before = mri_file.read_bytes()
    assert_one_line(run_cli("run", case, "-o", ".", cwd=tmp_path), "is the input inputs.mri")
    assert_one_line(run_cli("run", case, "-o", tmp_path), "is the input inputs.mri")
    assert mri_file.read_bytes() == before
    assert not (tmp_path / runfolder.MANIFEST).exists()


def test_strip_onto_its_input_is_refused(tmp_path, mri_file):
    before = mri_file.read_bytes()
    assert_one_line(run_cli("strip", mri_file, "-o", mri_file), "is the input IN")
    linked = tmp_path / "link.nii.gz"
    os.symlink(mri_file, linked)
    assert_one_line(run_cli("strip", mri_file, "-o", linked), "is the input IN")
    assert_one_line(run_cli("strip", mri_file, "-o", tmp_path / "m.nii.gz",
                            "--masked", tmp_path / "m.nii.gz"), "-o MASK")
    assert mri_file.read_bytes() == before


@pytest.mark.parametrize("key, value", [("name", ".."), ("name", "."), ("lead", "..")])
def test_dot_names_are_refused(tmp_path, small_case, key, value):
    if key == "name":
        small_case["name"] = value
        where = "name"
    else:
        small_case["leads"][0]["name"] = value
        where = "leads[0].name"
    assert_one_line(run_cli("validate", write_case(tmp_path, small_case)), where, "not only dots")


# -- item 11: the run manifest ----------------------------------------------------

def test_manifest_marks_a_complete_run(tmp_path, small_case):
    case = write_case(tmp_path, small_case)
    out = tmp_path / "out"
    result = run_cli("run", case, "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    manifest = json.loads((out / runfolder.MANIFEST).read_text())
    assert manifest["complete"] is True and manifest["case_name"] == "small"
    assert manifest["dbsplan_version"] and manifest["finished"]
    written = {v["file"] for v in manifest["written"].values()}
    assert written == {"mri.nii.gz", "labels.nii.gz", "report.md"}
    assert all(v["bytes"] > 0 for v in manifest["written"].values())
    report = (out / "report.md").read_text()
    assert "Run status: complete" in report and "did not complete" not in report


def test_a_failed_run_stays_marked_incomplete_and_the_rerun_says_so(tmp_path, small_case):
    case = load_case(write_case(tmp_path, small_case))
    out = tmp_path / "out"
    plan = Plan(case, out, show_progress=False)

    def broken():
        raise FieldError("simulated failure half-way")

    plan.stages["write_labels"].run = broken
    with pytest.raises(DBSPlanError, match="simulated failure"):
        plan.run()
    manifest = runfolder.read_manifest(out)
    assert manifest["complete"] is False and manifest["written"] == {}
    assert (out / "mri.nii.gz").exists(), "the stage before the failure wrote its file"
    result = run_cli("run", case.path, "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    report = (out / "report.md").read_text()
    assert "previous run in this folder" in report and "did not complete" in report
    assert runfolder.read_manifest(out)["complete"] is True


# -- item 7: render --size -------------------------------------------------------

@pytest.mark.parametrize("size", [("0", "0"), ("20000", "20000"), ("63", "512")])
def test_render_size_is_checked(tmp_path, small_case, size):
    case = write_case(tmp_path, small_case)
    assert_one_line(run_cli("render", case, "-o", tmp_path / "out", "--size", *size),
                    "--size[", "out of range [64, 4096]")
    assert not (tmp_path / "out").exists()


# -- item 13: field sanity ---------------------------------------------------------

@pytest.mark.parametrize("contacts, where, text", [
    ([{"index": 2, "state": "cathode", "amplitude": 0.0}], "contacts[0].amplitude", "negative"),
    ([{"index": 2, "state": "cathode", "amplitude": 2.0}], "contacts[0].amplitude", "negative"),
    ([{"index": 2, "state": "anode", "amplitude": -2.0}], "contacts[0].amplitude", "positive"),
    ([{"index": 1, "state": "cathode", "amplitude": -2.0, "unit": "V"},
      {"index": 2, "state": "anode", "amplitude": 1.0, "unit": "mA"}],
     "contacts[1].unit", "mixed"),
])
def test_stimulation_signs_and_units(tmp_path, small_case, contacts, where, text):
    small_case["leads"][0]["contacts"] = contacts
    assert_one_line(run_cli("validate", write_case(tmp_path, small_case)), where, text)


@pytest.mark.parametrize("brain", [0, 1e12, 1e-9])
def test_conductivity_out_of_range(tmp_path, small_case, brain):
    table = tmp_path / "sigma.json"
    table.write_text(json.dumps({"tissues": {"brain": brain, "insulation": 0}}))
    small_case["field"] = {"conductivity": "sigma.json"}
    line = assert_one_line(run_cli("validate", write_case(tmp_path, small_case)))
    if brain == 0:  # a valid table (0 is a non-conductor) without a conducting tissue
        assert "field.tissue: 'brain' is not a conducting tissue" in line, line
    else:
        assert "field.conductivity" in line and "[0.0001, 100] S/m" in line, line


class _Contact:
    def __init__(self, impedance, current, index=2, state="cathode"):
        self.index, self.state = index, state
        self.impedance_ohm, self.current_a, self.potential_v = impedance, current, -3.0


class _Result:
    def __init__(self, *contacts):
        self.lead, self.contacts = "right", list(contacts)


def test_contacts_without_return_path_or_current():
    check_contacts(_Result(_Contact(1100.0, -2.7e-3)))  # an ordinary contact passes
    for contact, text in ((_Contact(2.6e11, -1.1e-11), "no return path"),
                          (_Contact(float("nan"), 0.0), "no current flows.*no return path"),
                          (_Contact(float("inf"), 0.0), "no current flows.*no return path"),
                          (_Contact(float("nan"), float("nan")), "no defined stimulation"),
                          (_Contact(1100.0, float("inf")), "no defined stimulation")):
        with pytest.raises(FieldError, match=text):
            check_contacts(_Result(contact))


def _grid_mri(path, size, spacing):
    """A size^3 float image of `spacing` mm voxels centred on the origin."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    image = imageio.vtkImageData()
    image.SetDimensions(size, size, size)
    image.SetSpacing(spacing, spacing, spacing)
    image.SetOrigin(*([-(size // 2) * spacing] * 3))
    values = np.linspace(1.0, 2.0, size ** 3).astype(np.float32)
    image.GetPointData().SetScalars(numpy_to_vtk(values, deep=True))
    imageio.write_image(image, path)


def _field_case(small_case, mri, target):
    small_case["inputs"] = {"mri": mri}
    small_case["outputs"] = ["field"]
    small_case["field"] = {"ground_radius": 8.0, "brain_cell_size": 2.0, "error_estimate": False,
                           "accuracy": "draft"}
    small_case["leads"][0].update(target=target, entry=[target[0], target[1], target[2] + 70])
    return small_case


def test_a_field_that_reaches_no_voxel_of_the_mri(tmp_path, small_case):
    """Item 13: the lead's target inside the MRI's box, but no voxel centre
    within the 8 mm grounded sphere (3^3 voxels of 100 mm): the field written
    on the MRI grid would be all zero while the report gave a VTA and an
    impedance (exit 0). Now refused; the manifest says the run did not complete."""
    _grid_mri(tmp_path / "coarse.nii.gz", 3, 100.0)
    case = write_case(tmp_path, _field_case(small_case, "coarse.nii.gz", [50, 50, 50]))
    out = tmp_path / "out"
    assert_one_line(run_cli("run", case, "-o", out, "-q"), "lead(s) right",
                    "reaches no voxel of the MRI")
    assert sorted(p.name for p in out.iterdir()) == [runfolder.MANIFEST]
    assert runfolder.read_manifest(out)["complete"] is False


def test_a_vta_smaller_than_the_voxels_is_reported(tmp_path, small_case):
    """Item 13, the defined treatment when |E| reaches voxels but the VTA
    holds no voxel centre (10 mm voxels): the run completes, the VTA figure
    comes from the field mesh and the report says that vta.nii.gz is empty."""
    _grid_mri(tmp_path / "mri10.nii.gz", 5, 10.0)
    case = write_case(tmp_path, _field_case(small_case, "mri10.nii.gz", [3, 3, 3]))
    out = tmp_path / "out"
    result = run_cli("run", case, "-o", out, "-q")
    assert result.returncode == 0, result.stderr
    assert imageio.scalars(imageio.read_image(out / "field_magnitude.nii.gz")).max() > 0
    assert imageio.scalars(imageio.read_image(out / "vta.nii.gz")).max() == 0
    report = (out / "report.md").read_text()
    assert "contains no voxel centre of the MRI grid (10 x 10 x 10 mm): vta.nii.gz is all zero" in report


def test_a_voltage_contact_without_return_path_is_refused(tmp_path, small_case):
    """Item 13: the active contact sealed in non-conducting encapsulation
    (inactive contacts insulating, so nothing else conducts either) carries no
    current; the impedance was reported as 2.6e11 ohm (or nan) with exit 0."""
    table = json.loads((Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).parents[2]))
                        / "Resources" / "Conductivity" / "default.json").read_text())
    table["tissues"]["encapsulation"] = 0.0
    (tmp_path / "sealed.json").write_text(json.dumps(table))
    small_case["outputs"] = ["field"]
    small_case["field"] = {"ground_radius": 8.0, "brain_cell_size": 2.0, "error_estimate": False,
                           "accuracy": "draft", "conductivity": "sealed.json",
                           "encapsulation_thickness": 0.5, "inactive_contacts": "insulating"}
    assert_one_line(run_cli("solve", write_case(tmp_path, small_case), "-o", tmp_path / "out", "-q"),
                    "lead 'right', contact 2 (cathode)", "no return path")


# -- item 14: an all-NaN MRI ------------------------------------------------------

def test_an_all_nan_mri_is_refused(tmp_path, small_case):
    mri = phantom_mri(20, 4.0)
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkImagingCore import vtkImageCast
    cast = vtkImageCast()
    cast.SetInputData(mri)
    cast.SetOutputScalarTypeToFloat()
    cast.Update()
    nan = imageio.vtkImageData()
    nan.DeepCopy(cast.GetOutput())
    vtk_to_numpy(nan.GetPointData().GetScalars())[:] = np.nan
    imageio.write_image(nan, tmp_path / "nan.nii.gz")
    small_case = file_case(small_case, mri="nan.nii.gz")
    small_case["outputs"] = ["snapshot"]
    assert_one_line(run_cli("run", write_case(tmp_path, small_case), "-o", tmp_path / "out", "-q"),
                    "nan.nii.gz", "is finite")


# -- items 5 and 6: work that would not end ---------------------------------------

@pytest.mark.parametrize("key, value, text", [
    ("facet_size", 1e-6, "below"),
    ("facet_distance", 1e-6, "below"),
    ("facet_size", 0.05, "facets"),
    ("facet_angle", 90, "out of range [0, 30]"),
    ("cell_radius_edge_ratio", 0.5, "out of range [2, 1e+06]"),
])
def test_mesh_criteria_that_would_not_end(tmp_path, small_case, key, value, text):
    small_case["meshing"] = {key: value}
    small_case["outputs"] = ["mesh"]
    assert_one_line(run_cli("validate", write_case(tmp_path, small_case)),
                    f"meshing.{key}", text)


def test_default_mesh_criteria_pass_the_check(tmp_path, small_case):
    small_case["outputs"] = ["mesh"]
    result = run_cli("validate", write_case(tmp_path, small_case))
    assert result.returncode == 0, result.stderr


def test_diffusion_sub_steps_are_estimated_before_work(tmp_path, small_case):
    small_case["preprocessing"] = {"mri": [{"filter": "anisotropic_diffusion",
                                            "time_step": 1e6, "stability": "split"}]}
    line = assert_one_line(run_cli("validate", write_case(tmp_path, small_case)),
                           "preprocessing.mri[0].time_step", "more than 100000")
    # 5 iterations x ceil(1e6 / (5.5^2 / 6)) stable sub-steps at 5.5 mm
    expected = 5 * np.ceil(1e6 / (5.5 ** 2 / 6.0))
    assert f"{expected:.3g}" in line, line
    small_case["preprocessing"]["mri"][0]["time_step"] = 10.0
    assert run_cli("validate", write_case(tmp_path, small_case)).returncode == 0


# -- item 17: what an input is -----------------------------------------------------

def test_a_fifo_or_folder_input_is_named(tmp_path, small_case):
    os.mkfifo(tmp_path / "pipe.nii")
    (tmp_path / "dir.nii").mkdir()
    for name, what in (("pipe.nii", "FIFO"), ("dir.nii", "folder")):
        case = write_case(tmp_path, file_case(dict(small_case), mri=name))
        assert_one_line(run_cli("validate", case), "inputs.mri", what)


@pytest.mark.skipif(bool(os.environ.get("DBSPLAN_SANITIZE")),
                    reason="AddressSanitizer's shadow memory rules out an RLIMIT_AS")
def test_the_mesher_memory_check_uses_the_process_limit(tmp_path, small_case):
    """Item 17: under a 4 GiB RLIMIT_AS, a mesh estimated at about 8.5 GB (cell
    size 0.85 mm over the phantom; less than the machine's free memory, which
    the check used before) is refused before CGAL starts, naming the limit."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    small_case["meshing"] = {"cell_size": 0.85}
    small_case["outputs"] = ["mesh"]
    result = subprocess.run([sys.executable, "-m", "dbsplan", "mesh", str(write_case(tmp_path, small_case)),
                             "-o", str(tmp_path / "out"), "-q"], capture_output=True, text=True,
                            timeout=120, preexec_fn=limit)
    line = assert_one_line(result, "the mesh would need about", "MiB are available (limit: RLIMIT_AS)")
    needed, available = (float(v) for v in
                         re.search(r"about ([0-9.e+]+) MiB .* but ([0-9.e+]+) MiB", line).groups())
    assert 4096 < needed < 16384 and available < 4096, line


# -- fuzz findings, kept as regression inputs --------------------------------------

@pytest.mark.parametrize("name, text", [("regression_name_too_long.json", "File name too long"),
                                        ("regression_nul_in_path.json", "NUL character")])
def test_case_fuzz_findings_are_one_line(name, text):
    """fuzz_case.py found an input path that the file system refuses (a
    300-character name: OSError ENAMETOOLONG) to end in a traceback."""
    corpus = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).parents[2])) / "Testing" / "Fuzz" / "corpus"
    assert_one_line(run_cli("validate", corpus / "case" / name), "inputs.mri", text)


def test_fuzz_findings_read_as_one_line_errors():
    """Each input a fuzz target found (Testing/Fuzz/corpus/*/regression_*)
    fails to read with one line naming the file."""
    corpus = Path(os.environ.get("DBSPLAN_SOURCE_DIR", Path(__file__).parents[2])) / "Testing" / "Fuzz" / "corpus"
    found = sorted(corpus.glob("*/regression_*"))
    assert found, "the regression inputs are missing"
    for path in found:
        if path.suffix == ".mesh":
            code = ("import sys; from dbsplan.vtkDBSIO import vtkDBSMeditReader as R; "
                    "from dbsplan.errors import ErrorCatcher; r = R(); c = ErrorCatcher(r); "
                    f"r.SetFileName({str(path)!r}); r.Update(); "
                    "print(c.messages[-1].splitlines()[-1] if c.messages else '', file=sys.stderr); "
                    "sys.exit(2 if c.messages else 0)")
            result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
            assert result.returncode == 2, result.stderr
        else:
            assert_one_line(run_cli("info", path), path.name)
