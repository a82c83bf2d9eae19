# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""One patient mesh of brain and leads (field.ground "brain_surface",
dbsplan.patientfield; Documentation/Tissues.md): a case asking for the `field`
and `mesh` outputs meshes once and solves on that mesh; grounding the brain
surface gives the impedance that domain monotonicity allows between the
grounded spheres inscribed in the brain and at infinity; both leads of a
case are solved together; a contact partly outside the brain is an error;
the case key is validated."""
import copy
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

from conftest import write_case
from dbsplan import imageio, leads, meshing, patientfield
from dbsplan.case import CaseError, Contact, Lead, load_case
from dbsplan.errors import FieldError
from dbsplan.pipeline import Plan
from dbsplan.report import render_report

#: Coarse far field, so that meshing the whole small phantom's brain takes seconds.
PATIENT_MESHING = {"cell_size": 8.0, "facet_size": 8.0, "facet_distance": 3.0}
SIGMA = 0.2  # S/m, the default table's brain
#: conftest's small_case (a module-scoped fixture cannot use that function-scoped one).
SMALL_CASE = {
    "version": 1, "name": "small",
    "inputs": {"phantom": {"dimensions": [40, 40, 40], "spacing": [5.5, 5.5, 5.5], "seed": 3}},
    "leads": [{"name": "right", "model": "Medtronic 3389", "target": [12, -3, -4],
               "entry": [35, 25, 62],
               "contacts": [{"index": 2, "state": "cathode", "amplitude": -3.0}]}],
    "outputs": ["mri", "labels"]}
LEFT = {"name": "left", "model": "Medtronic 3389", "target": [-12, -3, -4],
        "entry": [-35, 25, 62], "contacts": [{"index": 1, "state": "cathode", "amplitude": -1.0}]}


def patient_case(small_case, ground="brain_surface", two_leads=True):
    case = copy.deepcopy(small_case)
    case["leads"][0]["contacts"] = [{"index": 2, "state": "cathode", "amplitude": -1.0}]
    if two_leads:
        case["leads"].insert(0, copy.deepcopy(LEFT))
    case["field"] = {"ground": ground, "accuracy": "draft", "error_estimate": False,
                     "brain_cell_size": 3.0}
    case["meshing"] = dict(PATIENT_MESHING)
    case["outputs"] = ["field", "mesh"]
    return case


@pytest.fixture(scope="module")
def patient_run(tmp_path_factory):
    """The small phantom with two leads, field + mesh, ground on the brain
    surface; the number of CGAL meshes the run made."""
    return run_counting_meshes(patient_case(SMALL_CASE), tmp_path_factory.mktemp("patient"))


def run_counting_meshes(case, folder):
    """Runs `case` in `folder`; returns its summary and the mesher of each
    CGAL mesh it made, in order."""
    calls = []
    original = meshing.run_mesher

    def counting(m, progress=None):
        calls.append(m)
        return original(m, progress)
    meshing.run_mesher = counting
    try:
        summary = Plan(load_case(write_case(folder, case)), folder / "out",
                       show_progress=False).run()
    finally:
        meshing.run_mesher = original
    return summary, calls


def test_field_and_mesh_outputs_share_one_mesh(patient_run):
    summary, calls = patient_run
    assert len(calls) == 1, f"{len(calls)} meshes for one patient"
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(summary.outputs["mesh_vtu"]))
    reader.Update()
    written = reader.GetOutput()
    assert [f.lead for f in summary.fields] == ["left", "right"]
    for f in summary.fields:
        assert f.cells == written.GetNumberOfCells()
        assert f.mesh is summary.fields[0].mesh  # one solution for both leads
    solved = vtk_to_numpy(summary.fields[0].mesh.GetPoints().GetData())[:written.GetNumberOfPoints()]
    assert np.allclose(solved, vtk_to_numpy(written.GetPoints().GetData()), atol=1e-4)


def test_both_leads_in_one_solve(patient_run):
    summary, _ = patient_run
    left, right = summary.fields
    for f in (left, right):
        assert len(f.contacts) == 1 and 300 < f.contacts[0].impedance_ohm < 2000
        assert f.vta_mm3 > 1.0
    # Each lead's VTA is its part of the one solution's activated volume.
    total = left.solver.GetActivatedVolume()
    assert left.vta_mm3 + right.vta_mm3 == pytest.approx(total, rel=1e-6)
    # The potential on the MRI grid is that one solution, added once.
    potential = vtk_to_numpy(imageio.read_image(
        summary.outputs["field_potential"]).GetPointData().GetScalars())
    assert potential.min() >= -1.0 - 1e-3 and potential.max() <= 1e-3


def brain_surface_distance(summary, point):
    """The nearest distance from `point` to the patient mesh's brain surface
    (boundary triangles between the brain, label 1, and outside, 0)."""
    grid = summary.fields[0].mesh
    points = vtk_to_numpy(grid.GetPoints().GetData())
    labels = vtk_to_numpy(grid.GetCellData().GetArray("label"))
    conn = vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(len(labels), -1)[:, :4]
    faces = {}
    for cell, label in zip(conn, labels):
        for drop in range(4):
            key = tuple(sorted(np.delete(cell, drop)))
            faces[key] = None if key in faces else label
    outer = [k for k, label in faces.items() if label == 1]
    nodes = np.unique(np.array(outer).ravel())
    return float(np.min(np.linalg.norm(points[nodes] - point, axis=1)))


def test_brain_surface_ground_against_the_spheres(patient_run, small_case, tmp_path):
    """Domain monotonicity: the sphere of radius d inscribed in the brain
    around the contact ⊂ the brain ⊂ all space, so Z(d) <= Z_brain <= Z_inf,
    with Z(R) ≈ Z_inf - 1/(4 pi sigma R) for a grounded sphere of radius R
    (the contact small against R). Z_inf from the 20 mm sphere's solve."""
    summary, _ = patient_run
    right = summary.fields[1]
    z_brain = right.contacts[0].impedance_ohm
    case = patient_case(small_case, ground="sphere", two_leads=False)
    case["field"].pop("ground")
    case["outputs"] = ["field"]
    sphere = Plan(load_case(write_case(tmp_path, case)), tmp_path / "out",
                  show_progress=False).run()
    z20 = sphere.fields[0].contacts[0].impedance_ohm
    k = 1.0 / (4 * math.pi * SIGMA * 1e-3)  # ohm mm
    d = brain_surface_distance(summary, np.asarray(right.centre))
    assert d > 20.0
    z_inf = z20 + k / 20.0
    low, high = z_inf - k / d, z_inf
    # The two meshes share the lead's sizes; 1 % for their different discretisations.
    assert low * 0.99 <= z_brain <= high * 1.01, (z20, z_brain, low, high, d)
    assert z_brain > z20 * 1.005  # the farther ground: a different, higher impedance


def test_a_contact_partly_outside_the_brain_is_an_error():
    """On the patient mesh the brain surface is grounded: a contact that
    crosses it would be partly grounded, a wrong number."""
    n, spacing = 41, 0.5
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(spacing, spacing, spacing)
    image.SetOrigin(-10, -10, -10)
    z = (np.arange(n) * spacing - 10)[:, None, None] * np.ones((n, n, n))
    image.GetPointData().SetScalars(numpy_to_vtk(np.where(z < 3.0, 1, 0).astype(np.uint8).ravel(),
                                                 deep=True))
    lead = leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 0.0, 60.0], contacts=[Contact(1, "cathode", -1.0, "V")]))
    with pytest.raises(FieldError, match=r"lead 'l' contact 1: \d+ % of its surface lies outside "
                                         "the brain of the patient mesh"):
        patientfield.check_contacts_in_brain([lead], patientfield.brain_map(image))
    inside = leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, -8.0],
                                 entry=[0.0, 0.0, 60.0], contacts=[Contact(1, "cathode", -1.0, "V")]))
    patientfield.check_contacts_in_brain([inside], patientfield.brain_map(image))


def test_patient_criteria_keep_the_cases_meshing_keys():
    from dbsplan.case import FieldOptions
    c = patientfield.criteria(FieldOptions(accuracy="draft"), {"CellSize": 8.0})
    assert c["CellSize"] == 8.0 and "FacetSize" not in c
    assert c["EdgeCellSize"] == pytest.approx(1.41 * 0.05)
    assert c["LeadCellSize"] == pytest.approx(1.41 * 0.3)


@pytest.mark.parametrize("field, itk, match", [
    ({"ground": "skull"}, False, "field.ground"),
    ({"ground": "brain_surface", "near_radius": 3.0}, False, "field.near_radius"),
])
def test_ground_key_is_validated(tmp_path, small_case, field, itk, match):
    case = copy.deepcopy(small_case)
    case["field"] = field
    case["outputs"] = ["mri"]
    if itk:
        path = tmp_path / "t1.nii.gz"
        from conftest import phantom_mri
        imageio.write_image(phantom_mri(16, 8.0), path)
        case["inputs"] = {"mri": str(path)}
    with pytest.raises(CaseError, match=match):
        load_case(write_case(tmp_path, case))


def test_level_criteria_scale_every_size_the_cases_too():
    from dbsplan.case import FieldOptions
    options = FieldOptions(accuracy="standard")
    fine = patientfield.criteria(options, {"CellSize": 8.0, "FacetDistance": 3.0, "Seed": 7})
    coarse = patientfield.criteria(options, {"CellSize": 8.0, "FacetDistance": 3.0, "Seed": 7},
                                   coarsening=2.0)
    for key in ("CellSize", "FacetDistance", "EdgeCellSize", "LeadCellSize", "SizeGrading"):
        assert coarse[key] == pytest.approx(2.0 * fine[key]), key
    assert coarse["Seed"] == fine["Seed"] == 7


def test_error_estimate_on_the_patient_mesh(tmp_path, small_case):
    """With error_estimate (the default) the brain is meshed twice more at
    sizes x2 and x1.41: the impedance and VTA get Richardson error bars; the
    value shown is the shared (finest) mesh's (meshed first, at the case's
    sizes), and report.md shows value ± error and the three levels."""
    case = patient_case(SMALL_CASE, two_leads=False)
    del case["field"]["error_estimate"]
    summary, calls = run_counting_meshes(case, tmp_path)
    assert [m.GetCellSize() for m in calls] == pytest.approx(
        [PATIENT_MESHING["cell_size"] * f for f in (1.0, 2.0, 2 ** 0.5)])
    (f,) = summary.fields
    assert [level["scale"] for level in f.levels] == pytest.approx([1.41 * 2, 1.41 * 2 ** 0.5, 1.41])
    cells = [level["cells"] for level in f.levels]
    assert cells[0] < cells[1] < cells[2] == f.cells
    (c,) = f.contacts
    assert math.isfinite(c.impedance_error_ohm) and 0 < c.impedance_error_ohm < 0.2 * c.impedance_ohm
    assert math.isfinite(f.vta_error_mm3) and f.vta_error_mm3 >= 0
    assert f.levels[-1]["impedance"][c.index] == c.impedance_ohm

    report = render_report(summary)
    assert f"{c.impedance_ohm:.1f} ± {c.impedance_error_ohm:.1f}" in report
    assert "Levels of the error estimate" in report


def test_patient_mesh_from_the_skull_strip_without_labels(tmp_path):
    """A case with only a T1 (no reference labels): the brain of the mesh
    and of the grounded brain surface is the skull strip's mask."""
    from conftest import phantom_mri
    path = tmp_path / "t1.nii.gz"
    imageio.write_image(phantom_mri(64, 3.4), path)
    case = patient_case(SMALL_CASE, two_leads=False)
    case["inputs"] = {"mri": str(path)}
    case["outputs"] = ["field", "mesh", "brain_mask"]
    summary = Plan(load_case(write_case(tmp_path, case)), tmp_path / "out",
                   show_progress=False).run()
    (f,) = summary.fields
    assert f.contacts[0].impedance_ohm > 0 and f.vta_mm3 > 0
    mask = imageio.read_image(summary.outputs["brain_mask"])
    brain = imageio.scalars(mask) != 0
    volume_ml = brain.sum() * np.prod(mask.GetSpacing()) / 1e3
    kji = np.argwhere(brain)
    world = (imageio.voxel_to_world(mask) @ np.c_[kji[:, ::-1], np.ones(len(kji))].T).T[:, :3]
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(summary.outputs["mesh_vtu"]))
    reader.Update()
    grid = reader.GetOutput()
    bounds = np.array(grid.GetBounds()).reshape(3, 2)
    # The mesh is the mask's brain: its box within a voxel of the mask's, its volume close.
    assert np.allclose(bounds[:, 0], world.min(axis=0), atol=3.4)
    assert np.allclose(bounds[:, 1], world.max(axis=0), atol=3.4)
    assert f.cells == grid.GetNumberOfCells()
    assert 0.85 * volume_ml < mesh_volume_ml(grid) < 1.15 * volume_ml


def mesh_volume_ml(grid) -> float:
    from dbsplan.superposition import cell_volumes_and_centres
    volumes, _ = cell_volumes_and_centres(grid)
    return float(volumes.sum()) / 1e3


def test_brain_surface_default_keeps_the_estimate(tmp_path, small_case):
    case = copy.deepcopy(small_case)
    case["field"] = {"ground": "brain_surface"}
    options = load_case(write_case(tmp_path, case)).field_settings()
    assert options.ground == "brain_surface" and options.error_estimate is True
