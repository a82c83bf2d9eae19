# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The patient's tissue in a lead's field (Documentation/Tissues.md): a tissue
map gives the conductivity per cell (a uniform map equals the homogeneous
solve), a ventricle (CSF) touching the lead lowers the impedance within the
bounds of the two homogeneous media, a contact partly outside the brain is an
error, the encapsulation layer raises the impedance by its shell resistance;
current control, bipolar and multi-contact settings, directional segments,
and the `tissues` case output and options."""
import json
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from conftest import write_case
from dbsplan import field as fieldmodel
from dbsplan import imageio, leads, tissuemap
from dbsplan.case import CaseError, Contact, FieldOptions, Lead, load_case
from dbsplan.errors import FieldError
from dbsplan.pipeline import Plan
from dbsplan.tissues import conductivities

SMALL = dict(ground_radius=6.0, brain_cell_size=2.0, lead_cell_size=0.3)
TABLE = conductivities()


def lead(contacts=None, model="Medtronic 3389"):
    contacts = contacts or [Contact(1, "cathode", -1.0, "V")]
    return leads.vtk_lead(Lead(name="l", model=model, target=[0.0, 0.0, 0.0],
                               entry=[0.0, 0.0, 60.0], contacts=contacts))


@pytest.fixture(scope="module")
def mesh():
    grid, _ = fieldmodel.mesh_lead(lead(), FieldOptions(**SMALL))
    return grid


def label_map(values_of, spacing=0.5, half=14.0):
    """A label image around the lead (z axis): values_of(x, y, z) -> label."""
    n = int(2 * half / spacing) + 1
    t = np.arange(n) * spacing - half
    z, y, x = np.meshgrid(t, t, t + 0.0, indexing="ij")
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(spacing, spacing, spacing)
    image.SetOrigin(-half, -half, -half)
    image.GetPointData().SetScalars(numpy_to_vtk(values_of(x, y, z).astype(np.uint8).ravel(),
                                                 deep=True))
    return image


MAPPING = {1: "grey_matter", 2: "csf", 3: "white_matter"}


def solve(mesh, tissue=None, **options):
    opts = FieldOptions(**{**SMALL, **options})
    return fieldmodel.solve_lead(lead(), opts, mesh=mesh, tissue=tissue)


def impedance(result):
    return result.contacts[0].impedance_ohm


def test_uniform_map_equals_the_homogeneous_solve(mesh):
    grey = tissuemap.from_label_map(label_map(lambda x, y, z: np.ones_like(x)), MAPPING)
    homogeneous = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="grey_matter"),
                                        mesh=mesh)
    patient = solve(mesh, grey, tissues="patient")
    assert abs(impedance(patient) / impedance(homogeneous) - 1) < 1e-9
    # Without the map the patient option is an error, not a silent homogeneous solve.
    with pytest.raises(FieldError, match="needs the tissue map"):
        solve(mesh, None, tissues="patient")


def test_white_matter_half_space_lies_between_the_media(mesh):
    # White matter below z = 1.5 mm (the contact is at z 2.0-3.5 mm), grey above.
    split = tissuemap.from_label_map(label_map(lambda x, y, z: np.where(z < 2.75, 3, 1)), MAPPING)
    z_grey = impedance(fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="grey_matter"),
                                             mesh=mesh))
    z_white = impedance(fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="white_matter"),
                                              mesh=mesh))
    z = impedance(solve(mesh, split, tissues="patient"))
    assert z_grey < z < z_white


def test_a_ventricle_touching_the_lead(mesh):
    # A CSF ball of 3 mm radius whose surface touches the lead's contact 1 from the side.
    centre = np.array([0.635 + 3.0, 0.0, 2.75])
    ventricle = tissuemap.from_label_map(label_map(
        lambda x, y, z: np.where((x - centre[0]) ** 2 + y ** 2 + (z - centre[2]) ** 2 < 9.0, 2, 1)),
        MAPPING)
    z_grey = impedance(fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="grey_matter"),
                                             mesh=mesh))
    z_csf = impedance(fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, tissue="csf"), mesh=mesh))
    result = solve(mesh, ventricle, tissues="patient")
    z = impedance(result)
    # CSF conducts ~8x grey matter: the ventricle takes a large part of the current, so the
    # impedance drops clearly, but stays above the all-CSF value.
    assert z_csf < z < 0.9 * z_grey, (z_csf, z, z_grey)
    sigma = vtk_to_numpy(result.mesh.GetCellData().GetArray("conductivity"))
    assert sigma.max() == pytest.approx(TABLE["csf"]) and sigma.min() == 0.0


def test_a_contact_partly_outside_the_brain_is_an_error(mesh):
    # The brain ends at z = 3 mm, in the middle of contact 1 (z 2.0-3.5 mm).
    cut = tissuemap.from_label_map(label_map(lambda x, y, z: np.where(z < 3.0, 1, 0)), MAPPING)
    with pytest.raises(FieldError, match=r"contact 1: \d+ % of its surface lies outside the brain"):
        solve(mesh, cut, tissues="patient")


def test_encapsulation_raises_the_impedance_by_its_shell(mesh):
    base = impedance(solve(mesh))
    thickness = 0.1
    enc = impedance(solve(mesh, encapsulation_thickness=thickness))
    # Thin cylindrical shell over the contact (r0 = 0.635 mm, 1.5 mm long) in series,
    # the end effects left out: ln((r0 + t) / r0) / (2 pi L) (1/sigma_e - 1/sigma_b).
    r0, length = 0.635, 1.5
    shell = math.log((r0 + thickness) / r0) / (2 * math.pi * length) * 1e3 * \
        (1 / TABLE["encapsulation"] - 1 / TABLE["brain"])
    assert 0.6 * shell < enc - base < 1.3 * shell, (base, enc, shell)


def test_current_bipolar_and_multi_contact(mesh):
    # The same mesh for every setting (the lead geometry is the same; only the conditions differ).
    options = FieldOptions(**SMALL, inactive="floating")
    # Current control: 1 mA gives V = Z I.
    r = fieldmodel.solve_lead(lead([Contact(1, "cathode", -1.0, "mA")]), options, mesh=mesh)
    c = r.contacts[0]
    assert abs(c.current_a + 1e-3) < 1e-9 and c.potential_v < 0
    assert abs(c.potential_v / c.current_a - c.impedance_ohm) < 1e-6 * c.impedance_ohm
    # Bipolar in volts: cathode -1 V, anode +1 V; currents opposite, nearly balanced (the
    # far ground takes the rest).
    r = fieldmodel.solve_lead(lead([Contact(1, "cathode", -1.0, "V"),
                                    Contact(2, "anode", 1.0, "V")]), options, mesh=mesh)
    i1, i2 = (c.current_a for c in r.contacts)
    assert i1 < 0 < i2 and abs(i1 + i2) < 0.2 * abs(i1)
    # Bipolar in current: +-1 mA exactly, no net current into the ground.
    r = fieldmodel.solve_lead(lead([Contact(1, "cathode", -1.0, "mA"),
                                    Contact(2, "anode", 1.0, "mA")]), options, mesh=mesh)
    assert [round(c.current_a * 1e3, 9) for c in r.contacts] == [-1.0, 1.0]
    assert abs(r.solver.GetOuterBoundaryCurrent()) < 1e-9
    # Two cathodes at the same voltage share the current.
    r = fieldmodel.solve_lead(lead([Contact(0, "cathode", -1.0, "V"),
                                    Contact(1, "cathode", -1.0, "V")]), options, mesh=mesh)
    assert all(c.current_a < 0 for c in r.contacts)


def test_directional_segment_sends_current_to_its_side():
    # Abbott Infinity 6172: contact 1 is segment 2A. Around it, the tissue on the segment's
    # side is driven harder than the opposite side at the same distance and height.
    vtk_lead = lead([Contact(1, "cathode", -1.0, "V")], model="Abbott Infinity 6172")
    r = fieldmodel.solve_lead(vtk_lead, FieldOptions(**SMALL))
    model = vtk_lead.GetModel()
    assert model.IsContactSegment(1)
    middle = model.GetContactAngleStart(1) + 0.5 * model.GetContactAngleExtent(1)
    s_mid = 0.5 * (model.GetContactStart(1) + model.GetContactEnd(1))
    points = vtk_to_numpy(r.mesh.GetPoints().GetData())
    potential = vtk_to_numpy(r.mesh.GetPointData().GetArray("potential"))
    near, far = [], []
    for p, v in zip(points, potential):
        frame = [0.0, 0.0, 0.0]
        vtk_lead.WorldToLead([float(c) for c in p], frame)
        if abs(frame[0] - s_mid) < 0.75 and 1.2 < frame[1] < 2.5 and np.isfinite(v):
            gap = abs((frame[2] - middle + 180.0) % 360.0 - 180.0)
            (near if gap < 40 else far if gap > 140 else []).append(v)
    assert near and far
    assert np.mean(near) < 1.5 * np.mean(far) < 0, (np.mean(near), np.mean(far))
    assert r.contacts[0].current_a < 0


def test_tissues_case_options(tmp_path, small_case):
    small_case["field"] = {"tissues": "patient", "encapsulation_thickness": 0.2,
                           "outside_tissue": "csf"}
    small_case["outputs"] = ["field", "tissues"]
    case = load_case(write_case(tmp_path, small_case))
    options = case.field_settings()
    assert (options.tissues, options.encapsulation_thickness, options.outside_tissue) == \
        ("patient", 0.2, "csf")
    text = tissuemap.medium_text(options, TABLE)
    assert "patient's tissue per cell" in text and "encapsulation layer of 0.2 mm" in text
    assert tissuemap.medium_text(FieldOptions(), TABLE) == "brain 0.2 S/m"
    plan = Plan(case, tmp_path / "out", show_progress=False)
    needed = plan.needed()
    assert needed.index("skull_strip") < needed.index("tissues") < needed.index("solve_field")
    for field, key, message in [({"tissues": "atlas"}, "field.tissues", "not one of"),
                                ({"encapsulation_thickness": 3}, "field.encapsulation_thickness",
                                 "out of range"),
                                ({"outside_tissue": "bone"}, "field.outside_tissue", "not a tissue")]:
        small_case["field"] = field
        with pytest.raises(CaseError, match=message) as error:
            load_case(write_case(tmp_path, small_case))
        assert error.value.key == key


def test_tissue_label_map_inputs(tmp_path, small_case):
    labels = tmp_path / "t.nii.gz"
    image = label_map(lambda x, y, z: np.ones_like(x), spacing=5.5, half=5.5 * 19.5)
    imageio.write_image(image, labels)
    small_case["outputs"] = ["mri"]
    small_case["inputs"] = {"mri": "m.nii.gz", "tissues": "t.nii.gz",
                            "tissue_labels": {"1": "grey_matter"}}
    imageio.write_image(image, tmp_path / "m.nii.gz")
    case = load_case(write_case(tmp_path, small_case))
    assert case.tissues == labels and case.tissue_labels == {1: "grey_matter"}
    for inputs, key, message in [
            ({"tissues": "t.nii.gz"}, "inputs.tissue_labels", "missing"),
            ({"tissues": "t.nii.gz", "tissue_labels": {"x": "csf"}}, "inputs.tissue_labels.x",
             "integer"),
            ({"tissues": "t.nii.gz", "tissue_labels": {"1": "bone"}}, "inputs.tissue_labels.1",
             "not a conducting tissue"),
            ({"tissues": "t.nii.gz", "tissue_labels": {}}, "inputs.tissue_labels", "empty")]:
        small_case["inputs"] = {"mri": "m.nii.gz", **inputs}
        with pytest.raises(CaseError, match=message) as error:
            load_case(write_case(tmp_path, small_case))
        assert error.value.key == key


def test_tissues_output_of_the_phantom(tmp_path, small_case):
    small_case["inputs"]["phantom"] = {"dimensions": [64, 64, 64], "spacing": [3.2, 3.2, 3.2]}
    small_case["outputs"] = ["tissues"]
    case = load_case(write_case(tmp_path, small_case))
    summary = Plan(case, tmp_path / "out", show_progress=False).run()
    out = tmp_path / "out"
    for name in ("tissues.nii.gz", "tissue_csf.nii.gz", "tissue_grey.nii.gz",
                 "tissue_white.nii.gz", "tissues.png"):
        assert (out / name).is_file(), name
    labels = vtk_to_numpy(imageio.read_image(out / "tissues.nii.gz").GetPointData().GetScalars())
    counts = np.bincount(labels, minlength=4)
    assert counts[1] > 0 and counts[3] > counts[1] and counts[2] > counts[1]
    grey = vtk_to_numpy(imageio.read_image(out / "tissue_grey.nii.gz").GetPointData().GetScalars())
    assert 0.0 <= grey.min() and grey.max() <= 1.0 and np.any((grey > 0.05) & (grey < 0.95))
    assert any("tissues: 3-class mixture" in note for note in summary.notes)


def test_label_map_is_sampled_at_the_nearest_voxel():
    """A label map holds no partial volume: each voxel is a box of one
    tissue (as OSS-DBS reads its MaterialDistribution); trilinear blending
    only on request. Voxels of 1 mm at integer x, grey for x <= 0, CSF above."""
    image = label_map(lambda x, y, z: np.where(x <= 0.0, 1, 2), spacing=1.0, half=3.0)
    points = np.array([[0.4, 0.0, 0.0], [0.6, 0.0, 0.0], [-3.4, 0.0, 0.0], [-3.6, 0.0, 0.0]])
    nearest = tissuemap.from_label_map(image, MAPPING)
    f = tissuemap.sample_fractions(nearest, points)
    csf, grey = nearest.tissues.index("csf"), nearest.tissues.index("grey_matter")
    assert f[0, grey] == 1.0 and f[1, csf] == 1.0  # the voxel boxes end halfway
    assert f[2, grey] == 1.0 and f[3].sum() == 0.0  # half a voxel beyond the grid: outside
    linear = tissuemap.from_label_map(image, MAPPING, interpolation="linear")
    assert tissuemap.sample_fractions(linear, points[:1])[0, csf] == pytest.approx(0.4)
    with pytest.raises(FieldError, match="interpolation must be one of linear, nearest"):
        tissuemap.from_label_map(image, MAPPING, interpolation="cubic")
