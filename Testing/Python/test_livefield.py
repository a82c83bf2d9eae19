# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The live field (dbsplan.livefield): the superposition of unit fields
against direct solves of vtkDBSFieldSolver on the same mesh (voltage
combinations, current control, floating contacts), the rigid placement of a
moved lead, and the unit-field cache (miss, hit, corrupt file)."""
import numpy as np
import pytest

from dbsplan import field, livefield
from dbsplan.case import FieldOptions
from dbsplan.vtkDBSCore import vtkDBSLead, vtkDBSLeadGeometry

#: Coarse settings: a quick mesh (the method is exact for any mesh).
SETTINGS = livefield.UnitSettings(model="Medtronic 3389", lead_cell_size=0.6,
                                  brain_cell_size=2.0, ground_radius=7.0,
                                  spacing=0.4, margin=3.0, near_radius=0.0)


@pytest.fixture(scope="module")
def units(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    result, status = livefield.unit_fields(SETTINGS, folder)
    assert status == "miss"
    return result, folder


def direct(units, states):
    """vtkDBSFieldSolver on the unit mesh with the canonical lead in
    `states` [(state, amplitude, unit)], the rest floating; returns the
    solved contact potentials and -grad V on the lattice."""
    lead = livefield.canonical_lead(SETTINGS.model)
    for k, (state, amplitude, unit) in enumerate(states):
        lead.SetContact(k, state, amplitude, unit)
    options = FieldOptions(order=SETTINGS.order, lead_cell_size=SETTINGS.lead_cell_size,
                           brain_cell_size=SETTINGS.brain_cell_size,
                           ground_radius=SETTINGS.ground_radius)
    solved = field.solve_lead(lead, options, mesh=units.mesh)
    geometry = vtkDBSLeadGeometry()
    assert geometry.Build(lead, field.INSULATION)
    potentials = [solved.solver.GetContactPotential(geometry.GetLabel(k))
                  for k in range(lead.GetNumberOfContacts())]
    lattice = livefield.UnitFields._lattice(lead, SETTINGS)
    phi = livefield.UnitFields._resample(solved.mesh, lattice)
    valid = phi < 1e5
    return np.array(potentials), livefield._gradient(phi, valid, SETTINGS.spacing), lead


OFF, CATHODE, ANODE = vtkDBSLead.Off, vtkDBSLead.Cathode, vtkDBSLead.Anode
V, MA = vtkDBSLead.Volt, vtkDBSLead.MilliAmpere


@pytest.mark.parametrize("states", [
    # two voltage contacts, the others floating
    [(CATHODE, -3.0, V), (OFF, 0, V), (ANODE, 1.0, V), (OFF, 0, V)],
    # current control on one contact, the others floating
    [(OFF, 0, V), (CATHODE, -2.0, MA), (OFF, 0, V), (OFF, 0, V)],
    # mixed: a voltage, a current, two floating
    [(OFF, 0, V), (CATHODE, -2.5, V), (OFF, 0, V), (ANODE, 0.5, MA)],
])
def test_superposition_equals_direct_solve(units, states):
    units, _ = units
    solved_potentials, solved_field, lead = direct(units, states)
    live = livefield.LiveField(units, lead)
    # Contact potentials from G against the solver's (floating and current ones solved).
    scale = np.max(np.abs(solved_potentials))
    assert np.max(np.abs(live.potentials - solved_potentials)) < 1e-6 * scale
    combined = np.tensordot(live.potentials, units.fields.astype(np.float64), axes=(0, 0))
    peak = np.max(np.abs(solved_field))
    # float32 storage of the unit fields: 1e-6 relative.
    assert np.max(np.abs(combined - solved_field)) < 2e-6 * peak
    magnitude = np.sqrt((solved_field ** 2).sum(axis=0))
    assert np.max(np.abs(live.magnitude - magnitude)) < 2e-6 * peak
    # Current-controlled contacts carry their current; floating ones none.
    for k, (state, amplitude, unit) in enumerate(states):
        if state == OFF:
            assert abs(live.currents[k]) < 1e-9
        elif unit == MA:
            assert live.currents[k] == pytest.approx(1e-3 * amplitude, rel=1e-9)


def test_conductance_matrix_is_symmetric_positive(units):
    units, _ = units
    g = units.conductance
    assert np.allclose(g, g.T, rtol=1e-6, atol=1e-9 * np.abs(g).max())
    assert np.all(np.linalg.eigvalsh(0.5 * (g + g.T)) > 0)
    assert np.all(np.diag(g) > 0) and np.all(g[~np.eye(len(g), dtype=bool)] < 0)


def test_moved_lead_is_the_same_field_under_its_transform(units):
    units, _ = units
    lead = livefield.canonical_lead(SETTINGS.model)
    lead.SetContact(1, CATHODE, -3.0, V)
    lead.SetTarget(12.0, -3.0, -4.0)
    lead.SetEntry(35.0, 25.0, 62.0)
    lead.SetRotation(30.0)
    live = livefield.LiveField(units, lead)
    nx, ny, nz = units.dims
    rng = np.random.default_rng(1)
    ijk = rng.integers(0, [nx, ny, nz], size=(200, 3))
    q = units.origin + ijk * units.spacing
    m = live.matrix()
    assert np.allclose(m[:3, :3].T @ m[:3, :3], np.eye(3), atol=1e-12)
    world = q @ m[:3, :3].T + m[:3, 3]
    expected = live.magnitude[ijk[:, 2], ijk[:, 1], ijk[:, 0]]
    geometry = vtkDBSLeadGeometry()
    assert geometry.Build(lead, field.INSULATION)
    expected[[geometry.IsInside(p) for p in world]] = 0.0  # no tissue in the lead's solid
    assert np.allclose(live.sample_world(world), expected, rtol=1e-5, atol=1e-7)
    # The lead's axis is the lattice's q3 direction and its tip the origin of q.
    axis = [0.0] * 3
    lead.GetAxis(axis)
    assert np.allclose(m[:3, 2], axis) and np.allclose(m[:3, 3], [12.0, -3.0, -4.0])
    # Amplitude up: the VTA grows; the magnitudes scale linearly.
    small = live.vta_mm3
    before = live.magnitude.copy()
    lead.SetContact(1, CATHODE, -4.5, V)
    live.update()
    assert live.vta_mm3 > small
    assert np.allclose(live.magnitude, 1.5 * before, rtol=1e-5, atol=1e-7)


def test_sampling_next_to_the_lead_body(units):
    """Between a tissue lattice point and one in the lead body the value is
    the tissue point's (the body's zeros are not averaged in); inside the
    lead's solid it is 0."""
    units, _ = units
    lead = livefield.canonical_lead(SETTINGS.model)
    lead.SetContact(1, CATHODE, -3.0, V)
    lead.SetTarget(12.0, -3.0, -4.0)
    lead.SetEntry(35.0, 25.0, 62.0)
    live = livefield.LiveField(units, lead)
    tissue = np.all(np.isfinite(units.potentials), axis=0)
    nx, ny, nz = units.dims
    m = live.matrix()
    geometry = vtkDBSLeadGeometry()
    assert geometry.Build(lead, field.INSULATION)
    checked = 0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx - 1):
                if not (tissue[k, j, i + 1] and not tissue[k, j, i]):
                    continue
                # a quarter of the way from the tissue point i + 1 towards the body point i
                q = units.origin + (np.array([i + 0.75, j, k])) * units.spacing
                world = (m[:3, :3] @ q + m[:3, 3])[None, :]
                if geometry.IsInside(world[0]):
                    continue
                value = live.sample_world(world)[0]
                assert value == pytest.approx(live.magnitude[k, j, i + 1], rel=1e-5, abs=1e-9)
                checked += 1
    assert checked > 10
    # On the axis, between the contacts, inside the solid: 0.
    inside = (m[:3, :3] @ np.array([0.0, 0.0, 5.0]) + m[:3, 3])[None, :]
    assert geometry.IsInside(inside[0]) and live.sample_world(inside)[0] == 0.0


def test_cache_hit_and_corrupt_file(units, tmp_path):
    units, folder = units
    again, status = livefield.unit_fields(SETTINGS, folder)
    assert status == "hit"
    assert np.array_equal(again.fields, units.fields)
    assert np.array_equal(again.conductance, units.conductance)
    # Other settings: another key, another file.
    assert SETTINGS.key({"a": 1}) != livefield.UnitSettings(**{**SETTINGS.__dict__,
                                                               "conductivity": 0.1}).key({"a": 1})
    path = next(folder.glob("unitfields-*.npz"))
    path.write_bytes(path.read_bytes()[:1000])  # a truncated file
    with pytest.raises(livefield.LiveFieldError, match="unreadable cache file"):
        livefield.UnitFields.load(path, SETTINGS, units.key)
    recomputed, status = livefield.unit_fields(SETTINGS, folder)
    assert status == "corrupt"
    assert np.allclose(recomputed.conductance, units.conductance, rtol=1e-3)
    # ... and the replaced file is good again.
    assert livefield.unit_fields(SETTINGS, folder)[1] == "hit"


def test_stimulation_errors():
    g = np.array([[2.0, -1.0], [-1.0, 2.0]])
    with pytest.raises(livefield.LiveFieldError, match="mode 'x'"):
        livefield.contact_potentials(g, ["V", "x"], [1.0, 0.0])
    with pytest.raises(livefield.LiveFieldError, match="3 contact modes for 2"):
        livefield.contact_potentials(g, ["V", "V", "V"], [1.0, 0.0, 0.0])
    with pytest.raises(livefield.LiveFieldError, match="spacing"):
        livefield.UnitSettings(model="Medtronic 3389", spacing=0.0).check()
    with pytest.raises(livefield.LiveFieldError, match="margin"):
        livefield.UnitSettings(model="Medtronic 3389", margin=30.0).check()
    # Floating contact of a 2-contact system: zero net current.
    c = livefield.contact_potentials(g, ["V", "floating"], [1.0, 0.0])
    assert (g @ c)[1] == pytest.approx(0.0, abs=1e-15) and c[1] == pytest.approx(0.5)
