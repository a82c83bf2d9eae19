"""Leads across the layers: the Python catalogue and vtkDBSElectrodeModel read
the same figures, case files index contacts within each model's range, and a
case lead becomes a vtkDBSLead that the voxelizer labels."""
import copy
import json

import pytest

from conftest import write_case
from dbsplan import catalogue, leads
from dbsplan.case import CaseError, load_case
from dbsplan.vtkDBSCore import vtkDBSElectrodeModel, vtkDBSLead

ISSUE_MODELS = ["Medtronic 3387", "Medtronic 3389", "Medtronic 3391", "Medtronic SenSight B33005",
                "Boston Scientific Vercise", "Boston Scientific Vercise Cartesia Directional",
                "Abbott Infinity 6172"]


def test_catalogue_holds_the_issue_models_with_sources():
    for name in ISSUE_MODELS:
        model = catalogue.find_model(name)
        assert len(model.source) > 40, name
    assert catalogue.find_model("Medtronic SenSight B33005").segments_per_ring == 3
    assert not catalogue.find_model("Medtronic 3391").directional


@pytest.mark.parametrize("name", ISSUE_MODELS)
def test_python_and_cxx_catalogue_agree(name):
    python = catalogue.find_model(name)
    cxx = vtkDBSElectrodeModel()
    assert cxx.Load(name)
    assert cxx.GetDiameter() == python.diameter_mm
    assert cxx.GetSegmentsPerRing() == python.segments_per_ring
    assert cxx.GetNumberOfContacts() == python.number_of_contacts
    assert cxx.GetActiveLength() == pytest.approx(python.active_length_mm)
    for k, ((cname, start, length), segment) in enumerate(zip(python.contacts, python.segments)):
        assert cxx.GetContactName(k) == cname
        assert cxx.GetContactStart(k) == start
        assert cxx.GetContactLength(k) == length
        assert cxx.IsContactSegment(k) == (segment is not None)
        if segment is not None:
            assert cxx.GetContactAngleStart(k) == pytest.approx(segment[0] % 360.0)
            assert cxx.GetContactAngleExtent(k) == segment[1]


def test_catalogue_rules_are_checked(tmp_path):
    bad = {"name": "x", "manufacturer": "m", "source": "s", "diameter_mm": 1.27,
           "tip": {"shape": "hemisphere", "length_mm": 1.0}, "segments_per_ring": 3,
           "contacts": [{"name": "0", "start_mm": 1.0, "length_mm": 1.5,
                         "angle_start_deg": 0, "angle_extent_deg": 90}]}
    path = tmp_path / "x.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(catalogue.CatalogueError, match="holds 1 segments, segments_per_ring is 3"):
        catalogue.load_model(path)


def _case_with(small_case, model, index):
    data = copy.deepcopy(small_case)
    data["leads"][0]["model"] = model
    data["leads"][0]["contacts"] = [{"index": index, "state": "cathode", "amplitude": -1.0}]
    return data


def test_contact_index_range_follows_the_model(tmp_path, small_case):
    load_case(write_case(tmp_path, _case_with(small_case, "Medtronic SenSight B33005", 7)))
    with pytest.raises(CaseError, match=r"leads\[0\].contacts\[0\].index: value 8 is out of range \[0, 7\]"):
        load_case(write_case(tmp_path, _case_with(small_case, "Medtronic SenSight B33005", 8)))
    with pytest.raises(CaseError, match=r"value 4 is out of range \[0, 3\]"):
        load_case(write_case(tmp_path, _case_with(small_case, "Medtronic 3391", 4)))


def test_case_lead_becomes_a_vtk_lead(tmp_path, small_case):
    data = _case_with(small_case, "Abbott Infinity 6172", 2)
    data["leads"][0]["rotation_deg"] = 45.0
    case = load_case(write_case(tmp_path, data))
    lead = leads.vtk_lead(case.leads[0])
    assert lead.GetName() == "right"
    assert lead.GetModel().GetName() == "Abbott Infinity 6172"
    assert lead.GetTarget() == (12.0, -3.0, -4.0)
    assert lead.GetRotation() == 45.0
    assert lead.GetContactState(2) == vtkDBSLead.Cathode
    assert lead.GetContactAmplitude(2) == -1.0
    assert lead.GetContactState(1) == vtkDBSLead.Off
    assert lead.Validate()


def test_unknown_model_from_cxx_lists_the_known_names():
    model = vtkDBSElectrodeModel()
    model.AddObserver("ErrorEvent", lambda obj, event: None)
    assert not model.Load("Nope 1")
    assert "known models: Abbott Infinity 6172, Boston Scientific Vercise" in model.GetErrorMessage()


def test_run_writes_the_quad_view(tmp_path, small_case):
    import subprocess
    import sys
    from vtkmodules.vtkIOImage import vtkPNGReader
    small_case["outputs"] = ["quadview"]
    small_case["snapshot"] = {"size": [240, 200]}
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "dbsplan", "run", str(write_case(tmp_path, small_case)),
                             "-o", str(out), "-q"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    reader = vtkPNGReader()
    reader.SetFileName(str(out / "quadview.png"))
    reader.Update()
    assert reader.GetOutput().GetDimensions()[:2] == (240, 200)
    assert "quadview" in (out / "report.md").read_text()


def test_run_writes_lead_labels(tmp_path, small_case):
    """The lead_labels output on a phantom case with 1.5 mm voxels: the
    lead's insulation and its contacts appear over the brain; a lead whose
    target lies outside the image is refused before any work (the lead and
    the image's bounds named)."""
    from dbsplan import imageio
    from dbsplan.errors import CaseError
    from dbsplan.pipeline import Plan
    small_case["inputs"]["phantom"] = {"dimensions": [40, 40, 40], "spacing": [1.5, 1.5, 1.5]}
    small_case["outputs"] = ["lead_labels"]
    far = dict(small_case, leads=small_case["leads"] + [
        {"name": "far", "model": "Medtronic 3389", "target": [200, 0, 0], "entry": [230, 0, 40]}])
    with pytest.raises(CaseError, match=r"leads\[1\]\.target: lead 'far'.*outside the phantom MRI"):
        Plan(load_case(write_case(tmp_path, far, "far.json")), tmp_path / "far",
             show_progress=False).run()
    assert not (tmp_path / "far").exists()
    case = load_case(write_case(tmp_path, small_case))
    summary = Plan(case, tmp_path / "out", show_progress=False).run()
    image = imageio.read_image(summary.outputs["lead_labels"])
    values = imageio.scalars(image)
    assert set(values.ravel()) >= {1, 2}  # brain (the 60 mm field is inside it), insulation
    # The 3389 contacts (labels 3..6) are 1.5 mm long: at 1.5 mm voxels most show.
    assert len(set(values.ravel()) & {3, 4, 5, 6}) >= 2
    assert not any("entirely outside" in note for note in summary.notes)
