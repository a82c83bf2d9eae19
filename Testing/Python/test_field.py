"""The field from Python: conductivity table, a 3389 lead meshed with its exact
geometry (vtkDBSTetraMesher) and solved (voltage- and current-controlled,
floating and insulating neighbours), the case's `field` options,
`dbsplan solve` and the `field` case output, and their errors."""
import json
import subprocess
import sys

import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy

from conftest import write_case
from dbsplan import field as fieldmodel
from dbsplan import imageio, leads, meshquality, tissues
from dbsplan.case import CaseError, Contact, FieldOptions, Lead, load_case
from dbsplan.errors import FieldError

#: Small and coarse, for speed: a 6 mm ground sphere, 2 mm tissue cells.
SMALL = dict(ground_radius=6.0, brain_cell_size=2.0, lead_cell_size=0.3)
#: The graded mesh at the `draft` scale (dbsplan.field.ACCURACY_SCALES).
SCALE = 1.41


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True)


def lead(state="cathode", amplitude=-1.0, unit="V", index=1):
    return leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 10.0, 60.0],
                               contacts=[Contact(index, state, amplitude, unit)]))


@pytest.fixture(scope="module")
def mesh():
    """The CGAL mesh of the test lead in its 6 mm sphere (shared: meshing is
    the slow part, and the same lead geometry gives the same mesh)."""
    grid, centre = fieldmodel.mesh_lead(lead(), FieldOptions(**SMALL), scale=SCALE)
    return grid


def test_conductivity_table():
    table = tissues.conductivities()
    assert table["brain"] == pytest.approx(0.2)
    assert table["insulation"] == 0.0
    assert table["csf"] > table["grey_matter"] > table["white_matter"]


def test_bad_conductivity_tables(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"tissues": {"brain": -1, "insulation": 0}}))
    with pytest.raises(FieldError, match="'brain' is -1"):
        tissues.conductivities(bad)
    bad.write_text(json.dumps({"tissues": {"brain": 0.2}}))
    with pytest.raises(FieldError, match="'insulation' is missing"):
        tissues.conductivities(bad)
    bad.write_text("{")
    with pytest.raises(FieldError, match="bad.json"):
        tissues.conductivities(bad)


def test_mesh_is_conforming(mesh):
    """The contacts of the CGAL mesh carry their catalogue volume (the voxel
    stand-in was off by the staircase): contact 1 is a 1.5 mm ring shell of
    the 1.27 mm lead."""
    points = vtk_to_numpy(mesh.GetPoints().GetData()).astype(float)
    tets = vtk_to_numpy(mesh.GetCells().GetConnectivityArray()).reshape(-1, 4)
    labels = vtk_to_numpy(mesh.GetCellData().GetArray("label"))
    volume = meshquality.tetra_volumes(points, tets)
    exact = np.pi * 0.635 ** 2 * 1.5
    assert volume[labels == fieldmodel.INSULATION + 2].sum() == pytest.approx(exact, rel=0.03)
    # The sphere of tissue: 4/3 pi 6^3 less the lead inside it, its surface
    # inscribed facets of up to brain_cell_size (2 mm): a few % less.
    sphere = 4 / 3 * np.pi * 6.0 ** 3
    assert 0.9 * sphere < volume[labels == fieldmodel.BRAIN].sum() < sphere


def test_voltage_and_current_controlled_agree(mesh):
    v = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL), mesh=mesh)
    (c,) = v.contacts
    # A cathode at -1 V drives current from the grounded sphere into the contact.
    assert c.current_a < 0 and 300 < c.impedance_ohm < 1500, c
    assert v.vta_mm3 > 1.0 and v.residual < 1e-9
    i = fieldmodel.solve_lead(lead(amplitude=1e3 * c.current_a, unit="mA"),
                              FieldOptions(**SMALL), mesh=mesh)
    (ci,) = i.contacts
    assert ci.potential_v == pytest.approx(-1.0, rel=1e-6)
    assert ci.impedance_ohm == pytest.approx(c.impedance_ohm, rel=1e-6)
    assert i.vta_mm3 == pytest.approx(v.vta_mm3, rel=1e-6)


def test_impedance_against_the_benchmark_and_a_far_ground(mesh):
    """P2 on the 6 mm sphere against the benchmark's reference on the 20 mm
    sphere (552.7 +- 0.6 ohm, insulating neighbours: Richardson over graded
    meshes up to 1.06 M unknowns, Documentation/Benchmarks/field.md) less the
    resistance of the shell between 6 and 20 mm, (1/6 - 1/20) / (4 pi sigma):
    far from a small contact its field is a point source's. (The 540 ohm
    pinned here before was the false plateau of the ungraded meshes.)"""
    p2 = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, order=2,
                                                    inactive="insulating"), mesh=mesh)
    shell = (1 / 6.0 - 1 / 20.0) / (4 * np.pi * 0.2e-3)
    assert p2.contacts[0].impedance_ohm == pytest.approx(552.7 - shell, rel=0.02)


def test_floating_neighbours_lower_the_impedance(mesh):
    floating = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL), mesh=mesh)
    insulating = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL,
                                                            inactive="insulating"),
                                       mesh=mesh)
    # Floating metal shortcuts part of the tissue: more current, lower impedance.
    assert floating.contacts[0].impedance_ohm < insulating.contacts[0].impedance_ohm


def test_slivers_left_in_the_mesh(mesh):
    """The field's meshes skip CGAL's perturbation and exudation, which
    leaves slivers (dihedral angles down to a few hundredths of a degree):
    the solve still converges, keeps the potential within the boundary
    values (-1 V contact, 0 V sphere) and gives the impedance and VTA of the
    optimised mesh."""
    grid = mesh
    points = vtk_to_numpy(grid.GetPoints().GetData()).astype(float)
    tets = vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4)
    smallest = meshquality.dihedral_angles(points, tets).min(axis=1)
    assert smallest.min() < 1.0 and (smallest < 5.0).sum() >= 50, "the raw mesh has slivers"
    optimised_mesh, _ = fieldmodel.mesh_lead(lead(), FieldOptions(**SMALL, optimise=True),
                                             scale=SCALE)
    options = FieldOptions(**SMALL, order=2, inactive="insulating")
    sliver = fieldmodel.solve_lead(lead(), options, mesh=grid)
    optimised = fieldmodel.solve_lead(lead(), options, mesh=optimised_mesh)
    assert sliver.residual < 1e-9
    assert sliver.contacts[0].impedance_ohm == pytest.approx(optimised.contacts[0].impedance_ohm,
                                                             rel=0.01)
    assert sliver.vta_mm3 == pytest.approx(optimised.vta_mm3, rel=0.05)
    p1 = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, inactive="insulating"),
                               mesh=grid)
    assert p1.solver.GetMinimumPotential() >= -1.0 - 1e-9
    assert p1.solver.GetMaximumPotential() <= 1e-9


def test_vta_threshold_and_tissue(mesh):
    low = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, vta_threshold=0.1),
                                mesh=mesh)
    high = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, vta_threshold=0.4),
                                 mesh=mesh)
    assert low.vta_mm3 > 2 * high.vta_mm3
    # Voltage-controlled: the impedance scales as 1 / sigma.
    grey = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="grey_matter"),
                                 mesh=mesh)
    assert grey.contacts[0].impedance_ohm == pytest.approx(
        low.contacts[0].impedance_ohm * 0.2 / 0.23, rel=1e-6)


def test_all_contacts_off_is_an_error():
    with pytest.raises(FieldError, match="nothing to solve"):
        fieldmodel.solve_lead(lead(state="off", amplitude=0.0))


def test_case_field_options(tmp_path, small_case):
    small_case["outputs"] = ["field"]
    small_case["field"] = {"order": 2, "vta_threshold": 0.3, "lead_cell_size": 0.25,
                           "brain_cell_size": 1.0, "ground_radius": 8.0,
                           "inactive_contacts": "insulating", "tissue": "grey_matter"}
    case = load_case(write_case(tmp_path, small_case))
    options = FieldOptions(**case.field_options)
    assert (options.order, options.vta_threshold, options.lead_cell_size, options.brain_cell_size,
            options.ground_radius, options.inactive, options.tissue) == \
        (2, 0.3, 0.25, 1.0, 8.0, "insulating", "grey_matter")
    small_case["field"] = {"accuracy": "fine", "error_estimate": False, "optimise_mesh": True,
                           "edge_cell_size": 0.0, "size_grading": 0.5}
    options = FieldOptions(**load_case(write_case(tmp_path, small_case)).field_options)
    assert (options.accuracy, options.error_estimate, options.optimise, options.edge_cell_size,
            options.size_grading) == ("fine", False, True, 0.0, 0.5)
    table = tmp_path / "sigma.json"
    table.write_text(json.dumps({"tissues": {"brain": 0.3, "insulation": 0.0}}))
    small_case["field"] = {"conductivity": "sigma.json"}
    assert load_case(write_case(tmp_path, small_case)).field_options["conductivity"] == table


@pytest.mark.parametrize("field, key, message", [
    ({"order": 3}, "field.order", "out of range"),
    ({"order": 1.5}, "field.order", "integer"),
    ({"vta_threshold": 0}, "field.vta_threshold", "out of range"),
    ({"lead_cell_size": 0.01}, "field.lead_cell_size", "out of range"),
    ({"ground_radius": "far"}, "field.ground_radius", "expected a number"),
    ({"inactive_contacts": "open"}, "field.inactive_contacts", "not one of"),
    ({"tissue": "bone"}, "field.tissue", "not a conducting tissue"),
    ({"tissue": "insulation"}, "field.tissue", "not a conducting tissue"),
    ({"conductivity": "missing.json"}, "field.conductivity", "does not exist"),
    ({"lead_cell_size": 1.0, "brain_cell_size": 0.5}, "field.lead_cell_size", "must not exceed"),
    ({"spacing": 0.25}, "field.spacing", "unknown key"),
    ({"accuracy": "best"}, "field.accuracy", "not one of"),
    ({"error_estimate": 1}, "field.error_estimate", "expected true or false"),
    ({"optimise_mesh": "yes"}, "field.optimise_mesh", "expected true or false"),
    ({"size_grading": 0}, "field.size_grading", "out of range"),
    ({"edge_cell_size": -0.1}, "field.edge_cell_size", "out of range"),
])
def test_case_field_errors(tmp_path, small_case, field, key, message):
    small_case["field"] = field
    with pytest.raises(CaseError, match=message) as error:
        load_case(write_case(tmp_path, small_case))
    assert error.value.key == key


def test_solve_cli_writes_volumes_and_report(tmp_path, small_case):
    out = tmp_path / "out"
    small_case["field"] = {"ground_radius": 8.0, "brain_cell_size": 2.0}
    result = run_cli("solve", write_case(tmp_path, small_case), "-o", out)
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["dbsplan-run.json", "field_magnitude.nii.gz", "field_potential.nii.gz",
                     "report.md", "vta.nii.gz"], names
    report = (out / "report.md").read_text()
    assert "## Field" in report and "impedance (Ω)" in report and "VTA of the lead (mm³)" in report
    assert "radius 8 mm" in report
    magnitude = imageio.read_image(out / "field_magnitude.nii.gz")
    potential = imageio.read_image(out / "field_potential.nii.gz")
    assert magnitude.GetDimensions() == (40, 40, 40)
    e = vtk_to_numpy(magnitude.GetPointData().GetScalars())
    v = vtk_to_numpy(potential.GetPointData().GetScalars())
    assert e.max() > 0.02 and np.all(np.isfinite(e))
    # Cathode at -3 V, ground 0: the maximum principle bounds the potential.
    assert v.min() >= -3.0 - 1e-5 and v.max() <= 1e-5


def test_solve_cli_without_active_contact_fails(tmp_path, small_case):
    small_case["leads"][0]["contacts"] = []
    result = run_cli("solve", write_case(tmp_path, small_case), "-o", tmp_path / "out")
    assert result.returncode == 2 and "nothing to solve" in result.stderr
    small_case["outputs"] = ["field"]
    result = run_cli("run", write_case(tmp_path, small_case), "-o", tmp_path / "out")
    assert result.returncode == 2 and "needs a lead with an active contact" in result.stderr
