"""Case-file validation: every problem is one line naming the key and value."""
import copy
import json
from pathlib import Path

import pytest

from conftest import write_case
from dbsplan.case import CaseError, load_case
from dbsplan.resources import resource


def error_of(tmp_path, data) -> str:
    path = write_case(tmp_path, data)
    with pytest.raises(CaseError) as caught:
        load_case(path)
    text = str(caught.value)
    assert "\n" not in text
    return text


def test_bundled_cases_are_valid():
    for path in sorted(resource("Cases").glob("*.json")):
        case = load_case(path)
        assert case.outputs, path


def test_small_case_values(tmp_path, small_case):
    case = load_case(write_case(tmp_path, small_case))
    assert case.phantom.dimensions == [40, 40, 40]
    assert case.phantom.noise == 0.03  # default kept
    assert case.leads[0].contacts[0].unit == "V"
    assert case.leads[0].model == "Medtronic 3389"


@pytest.mark.parametrize("mutate, key, words", [
    (lambda d: d.update(colour="red"), "colour", "unknown key"),
    (lambda d: d["inputs"]["phantom"].update(dimension=[3, 3, 3]), "inputs.phantom.dimension", "unknown key"),
    (lambda d: d["inputs"]["phantom"].update(dimensions=[40, "x", 40]), "inputs.phantom.dimensions[1]", "expected an integer"),
    (lambda d: d["inputs"]["phantom"].update(dimensions=[40, 40]), "inputs.phantom.dimensions", "array of 3"),
    (lambda d: d["inputs"]["phantom"].update(spacing=[0.0, 1, 1]), "inputs.phantom.spacing[0]", "out of range"),
    (lambda d: d["inputs"]["phantom"].update(noise=float("nan")), "inputs.phantom.noise", "finite"),
    (lambda d: d["inputs"]["phantom"].update(frame="yes"), "inputs.phantom.frame", "true or false"),
    (lambda d: d.update(version=2), "version", "not supported"),
    (lambda d: d.update(name="a b"), "name", "letters"),
    (lambda d: d.update(preprocessing={"diffusion": {}}), "preprocessing.diffusion", "allowed: mri, ct"),
    (lambda d: d["leads"][0].update(model="Acme 1"), "leads[0].model", "Medtronic 3389"),
    (lambda d: d["leads"][0].update(entry=[12, -3, -4]), "leads[0].entry", "active length"),
    (lambda d: d["leads"][0].update(target=[1, 2, None]), "leads[0].target[2]", "expected a number"),
    (lambda d: d["leads"][0]["contacts"][0].update(index=4), "leads[0].contacts[0].index", "out of range [0, 3]"),
    (lambda d: d["leads"][0]["contacts"][0].update(state="on"), "leads[0].contacts[0].state", "off, cathode, anode"),
    (lambda d: d["leads"][0]["contacts"][0].update(amplitude=100), "leads[0].contacts[0].amplitude", "out of range"),
    (lambda d: d["leads"][0]["contacts"][0].pop("amplitude"), "leads[0].contacts[0].amplitude", "missing"),
    (lambda d: d["leads"][0]["contacts"][0].update(unit="A"), "leads[0].contacts[0].unit", "V, mA"),
    (lambda d: d["leads"][0]["contacts"].append({"index": 2, "state": "off"}), "leads[0].contacts[1].index", "twice"),
    (lambda d: d["leads"].append(copy.deepcopy(d["leads"][0])), "leads[1].name", "another lead"),
    (lambda d: d.update(outputs=[]), "outputs", "non-empty"),
    (lambda d: d.update(outputs=["mri", "meshes"]), "outputs[1]", "not one of"),
    (lambda d: d.update(outputs=["mri", "mri"]), "outputs[1]", "twice"),
    (lambda d: d.update(output_format="tiff"), "output_format", "nii.gz"),
    (lambda d: d.pop("inputs"), "inputs", "missing required key"),
    (lambda d: d["inputs"].update(mri="x.nii.gz"), "inputs.mri", "cannot be combined"),
    (lambda d: d.update(snapshot={"size": [10, 10]}), "snapshot.size[0]", "out of range"),
])
def test_bad_values_name_key_and_problem(tmp_path, small_case, mutate, key, words):
    data = copy.deepcopy(small_case)
    mutate(data)
    message = error_of(tmp_path, data)
    assert f": {key}: " in message, message
    assert words in message, message


def test_file_inputs(tmp_path):
    data = {"inputs": {"mri": "missing.nii.gz"}, "outputs": ["mri"]}
    assert "does not exist" in error_of(tmp_path, data)
    (tmp_path / "t1.png").write_bytes(b"")
    data["inputs"]["mri"] = "t1.png"
    assert "unknown image format" in error_of(tmp_path, data)
    (tmp_path / "t1.nii.gz").write_bytes(b"")
    (tmp_path / "ct.nii.gz").write_bytes(b"")
    data["inputs"] = {"mri": "t1.nii.gz", "ct": "ct.nii.gz"}
    assert "inputs.ct_to_mri: missing" in error_of(tmp_path, data)
    data["inputs"]["ct_to_mri"] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 2]]
    assert "inputs.ct_to_mri[3]" in error_of(tmp_path, data)
    data["inputs"]["ct_to_mri"] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]
    assert "singular" in error_of(tmp_path, data)
    data["inputs"] = {"mri": "t1.nii.gz"}
    data["outputs"] = ["ct_in_mri"]
    assert "needs a CT" in error_of(tmp_path, data)
    data["outputs"] = ["labels"]
    assert "reference_labels" in error_of(tmp_path, data)


def test_relative_paths_resolve_against_the_case_folder(tmp_path):
    folder = tmp_path / "sub"
    folder.mkdir()
    (folder / "t1.nii.gz").write_bytes(b"")
    case = load_case(write_case(folder, {"inputs": {"mri": "t1.nii.gz"}, "outputs": ["mri"]}))
    assert case.mri == (folder / "t1.nii.gz").resolve()


def test_unreadable_documents(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{ \"inputs\": ", encoding="utf-8")
    with pytest.raises(CaseError, match="invalid JSON at line 1"):
        load_case(path)
    with pytest.raises(CaseError, match="does not exist"):
        load_case(tmp_path / "nothing.json")
    path.write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(CaseError, match="case: expected an object, got array"):
        load_case(path)


def test_preprocessing_steps(tmp_path, small_case):
    small_case["preprocessing"] = {"mri": [
        {"filter": "anisotropic_diffusion", "scheme": "aos", "time_step": 2.0},
        {"filter": "power_law", "gamma": 0.7, "window": [0, 900]},
        {"filter": "histogram_equalization", "mode": "volume", "background_threshold": 50}]}
    case = load_case(write_case(tmp_path, small_case))
    steps = case.preprocessing["mri"]
    assert [s.filter for s in steps] == ["anisotropic_diffusion", "power_law", "histogram_equalization"]
    assert steps[0].parameters["iterations"] == 5 and steps[0].parameters["scheme"] == "aos"
    assert "output_range" not in steps[1].parameters


@pytest.mark.parametrize("step, key, words", [
    ({"filter": "median"}, "preprocessing.mri[0].filter", "anisotropic_diffusion"),
    ({"filter": "power_law", "gama": 1}, "preprocessing.mri[0].gama", "unknown key"),
    ({"filter": "power_law", "gamma": 0}, "preprocessing.mri[0].gamma", "out of range"),
    ({"filter": "power_law", "window": [5, 1]}, "preprocessing.mri[0].window", "minimum exceeds"),
    ({"filter": "anisotropic_diffusion", "neighbourhood": 7}, "preprocessing.mri[0].neighbourhood", "4, 8"),
    ({"filter": "anisotropic_diffusion", "scheme": "implicit"}, "preprocessing.mri[0].scheme", "explicit, aos"),
    ({"filter": "histogram_equalization", "levels": 1}, "preprocessing.mri[0].levels", "out of range"),
    ("diffusion", "preprocessing.mri[0]", "'filter' key"),
])
def test_bad_preprocessing_steps(tmp_path, small_case, step, key, words):
    small_case["preprocessing"] = {"mri": [step]}
    message = error_of(tmp_path, small_case)
    assert f": {key}: " in message and words in message, message
