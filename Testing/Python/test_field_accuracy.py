# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The field's accuracy machinery (issue 15, part 1): the mesh size graded to
the contact edges (vtkDBSTetraMesher EdgeCellSize / SizeGrading) against the
closed-form distance to the catalogue's contact rings, the VTA integrated
inside the cells (vtkDBSFieldSolver VTASubdivision) against the closed form
of the concentric-sphere potential, and the Richardson error estimate
(dbsplan.field.richardson) on sequences with a known limit."""
import functools
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

import dbsplan
from dbsplan import field as fieldmodel
from dbsplan import leads
from dbsplan.case import Contact, FieldOptions, Lead
from dbsplan.vtkDBSTestingSupport import vtkDBSAnalyticPotential, vtkDBSVoxelTetraMesher


def lead():
    return leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 10.0, 60.0],
                               contacts=[Contact(1, "cathode", -1.0, "V")]))


def ring_distance(vtk_lead, points):
    """Closed form: distance from each point to the nearest contact ring
    (circle of the lead's radius on its axis at each contact boundary)."""
    model = vtk_lead.GetModel()
    radius = model.GetRadius()
    axis = np.zeros(3)
    vtk_lead.GetAxis(axis)
    best = np.full(len(points), np.inf)
    for k in range(model.GetNumberOfContacts()):
        for s in (model.GetContactStart(k), model.GetContactEnd(k)):
            if s <= 0:
                continue
            centre = [0.0, 0.0, 0.0]
            vtk_lead.LeadToWorld([s, 0.0, 0.0], centre)
            q = points - np.asarray(centre)
            axial = q @ axis
            radial = np.linalg.norm(q - axial[:, None] * axis, axis=1) - radius
            best = np.minimum(best, np.hypot(axial, radial))
    return best


def circumradii(points, tets):
    """Circumcentres and circumradii of tetrahedra."""
    a = points[tets[:, 0]]
    m = np.stack([points[tets[:, k]] - a for k in (1, 2, 3)], axis=1)
    rhs = 0.5 * np.sum(m * m, axis=2)
    centre = np.linalg.solve(m, rhs[..., None])[..., 0]
    return a + centre, np.linalg.norm(centre, axis=1)


@pytest.fixture(scope="module")
def graded():
    """A 3389 in a 5 mm sphere meshed with edges at 0.08 mm, grading 0.3,
    lead and tissue sizes coarse (1 and 2 mm): only the grading makes cells
    small near the contact edges."""
    options = FieldOptions(ground_radius=5.0, brain_cell_size=2.0, lead_cell_size=1.0,
                           edge_cell_size=0.08, size_grading=0.3)
    the_lead = lead()
    grid, _ = fieldmodel.mesh_lead(the_lead, options)
    return the_lead, grid, options


def test_graded_size_is_the_closed_form():
    the_lead = lead()
    m = dbsplan.vtkDBSTetraMesher()
    m.AddLead(the_lead)
    assert math.isinf(m.EvaluateGradedSize([1.0, 2.0, 3.0]))  # grading off by default
    m.SetEdgeCellSize(0.1)
    m.SetSizeGrading(0.4)
    rng = np.random.default_rng(3)
    points = rng.uniform(-4, 4, (200, 3)) + np.array([0.0, 0.5, 3.0])
    expected = 0.1 + 0.4 * ring_distance(the_lead, points)
    got = np.array([m.EvaluateGradedSize(list(p)) for p in points])
    # The rings are 180-gons in the mesher (its feature polylines): 1e-4 mm.
    assert np.allclose(got, expected, atol=1e-3 * 0.4 + 1e-4)


def test_graded_size_setters_reject_bad_values():
    m = dbsplan.vtkDBSTetraMesher()
    m.GlobalWarningDisplayOff()
    for value in (-0.1, float("nan"), 2e3):
        m.SetEdgeCellSize(value)
    for value in (0.0, -1.0, 11.0):
        m.SetSizeGrading(value)
    assert (m.GetEdgeCellSize(), m.GetSizeGrading()) == (0.0, 0.25)


def test_graded_mesh_sizes_near_and_far(graded):
    """Every tissue cell's circumradius within the graded bound at its
    circumcentre (CGAL enforces cell_size there), small cells at the
    edges, large ones far from them."""
    the_lead, grid, options = graded
    points = vtk_to_numpy(grid.GetPoints().GetData()).astype(float)
    tets = vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4)
    labels = vtk_to_numpy(grid.GetCellData().GetArray("label"))
    tissue = labels == fieldmodel.BRAIN
    centres, radii = circumradii(points, tets[tissue])
    bound = np.minimum(options.brain_cell_size,
                       options.edge_cell_size + options.size_grading * ring_distance(the_lead, centres))
    assert np.mean(radii <= 1.02 * bound) > 0.99, np.max(radii / bound)
    # Sizes by the cells' own centroids: near the rings about the edge size,
    # 2 mm away several times it.
    centroid = points[tets[tissue]].mean(axis=1)
    d = ring_distance(the_lead, centroid)
    near, far = np.median(radii[d < 0.1]), np.median(radii[(d > 2.0) & (d < 3.0)])
    assert near < 2.0 * options.edge_cell_size, near
    assert far > 5.0 * near, (near, far)


def test_graded_mesh_is_finer_at_the_edges_than_the_ungraded_one(graded):
    """Without the grading the same options (lead cells 1 mm) leave the
    edges coarse: the graded mesh's cells at the rings are smaller."""
    the_lead, grid, options = graded
    plain, _ = fieldmodel.mesh_lead(the_lead, FieldOptions(
        ground_radius=5.0, brain_cell_size=2.0, lead_cell_size=1.0, edge_cell_size=0.0))

    def near_radius(g):
        points = vtk_to_numpy(g.GetPoints().GetData()).astype(float)
        tets = vtk_to_numpy(g.GetCells().GetConnectivityArray()).reshape(-1, 4)
        tissue = vtk_to_numpy(g.GetCellData().GetArray("label")) == fieldmodel.BRAIN
        _, radii = circumradii(points, tets[tissue])
        d = ring_distance(the_lead, points[tets[tissue]].mean(axis=1))
        return np.median(radii[d < 0.15])

    assert near_radius(grid) < 0.5 * near_radius(plain)


# --- VTA against a closed form ---------------------------------------------

#: Concentric spheres V = b / r + a (inner radius 0.25 at 1 V, outer 4 mm at
#: 0 V): |E| = b / r^2, so |E| >= t is the ball r <= sqrt(b / t). On the box
#: [0, 1]^3 with the corner cube [0, D]^3 cut out (its faces Dirichlet too),
#: the VTA is the ball's octant less the cube: pi rho^3 / 6 - D^3.
INNER, OUTER, CORNER, RHO = 0.25, 4.0, 0.25, 0.7


def corner_mesh(n):
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    h = 1.0 / n
    image.SetSpacing(h, h, h)
    image.SetOrigin(0.5 * h, 0.5 * h, 0.5 * h)
    idx = (np.arange(n) + 0.5) * h
    z, y, x = np.meshgrid(idx, idx, idx, indexing="ij")
    labels = np.where((x < CORNER) & (y < CORNER) & (z < CORNER), 0, 1).astype(np.int32)
    image.GetPointData().SetScalars(numpy_to_vtk(labels.ravel(), deep=True))
    mesher = vtkDBSVoxelTetraMesher()
    mesher.SetInputData(image)
    mesher.SetExcludedLabel(0)
    mesher.Update()
    return mesher.GetOutput()


@functools.lru_cache(maxsize=None)
def sphere_vta(n, subdivision, order=2):
    return sphere_solve(n, subdivision, order)[0]


@functools.lru_cache(maxsize=None)
def sphere_solve(n, subdivision, order=2):
    """VTA and the relative H1-seminorm error of the corner-box solve."""
    exact = vtkDBSAnalyticPotential()
    exact.SetInnerRadius(INNER)
    exact.SetOuterRadius(OUTER)
    b = 1.0 / (1.0 / INNER - 1.0 / OUTER)
    solver = dbsplan.vtkDBSFieldSolver()
    solver.SetInputData(corner_mesh(n))
    solver.SetOrder(order)
    solver.SetLabelConductivity(1, 0.2)
    solver.SetBoundaryPotentialFunction(exact)
    solver.SetVTAThreshold(b / RHO ** 2)
    solver.SetVTASubdivision(subdivision)
    solver.Update()
    norms = [0.0] * 4
    solver.ComputeErrorNorms(exact, norms)
    return solver.GetActivatedVolume(), norms[2] / norms[3]


VTA_EXACT = math.pi * RHO ** 3 / 6 - CORNER ** 3


def test_vta_integrated_inside_cells_converges_to_the_ball():
    """n = 4, 8, 16 cubes along the box (the corner cube is 1, 2, 4 of
    them): 0.9 %, 0.05 %, 0.02 % off the closed form when integrated inside
    the cells; the cell-centre test (whole cells) is 4.7 %, 1.2 %, 0.35 % off."""
    errors = [abs(sphere_vta(n, 4) / VTA_EXACT - 1) for n in (4, 8, 16)]
    assert max(errors) <= 0.01 and errors[-1] <= 0.002, errors
    centre = [abs(sphere_vta(n, 0) / VTA_EXACT - 1) for n in (4, 8, 16)]
    assert centre[1] > 0.01, centre  # the old method misses 1 % at n = 8
    assert all(e < c for e, c in zip(errors, centre)), (errors, centre)


def test_vta_integral_is_exact_for_a_constant_field():
    """P1: E constant per cell, so each cell is decided whole; the result
    equals the cell-centre sum at any subdivision."""
    assert sphere_vta(12, 4, order=1) == pytest.approx(sphere_vta(12, 0, order=1), rel=1e-12)


def test_vta_subdivision_setter_rejects_bad_values():
    solver = dbsplan.vtkDBSFieldSolver()
    solver.GlobalWarningDisplayOff()
    solver.SetVTASubdivision(-1)
    solver.SetVTASubdivision(9)
    assert solver.GetVTASubdivision() == 4


# --- the error estimate ------------------------------------------------------

def test_richardson_recovers_a_known_limit_and_rate():
    r = math.sqrt(2.0)
    values = [550.0 - 30.0 * (r ** k) ** 1.5 for k in (2, 1, 0)]
    e = fieldmodel.richardson(values, r)
    assert e.rate == pytest.approx(1.5, rel=1e-9)  # below the cap (2)
    assert e.limit == pytest.approx(550.0, rel=1e-12)
    assert e.value == values[-1]
    assert e.error == pytest.approx(1.25 * (550.0 - values[-1]), rel=1e-9)
    # Faster than the cap: the rate is reported, the estimate uses the cap.
    fast = fieldmodel.richardson([550.0 - 30.0 * (r ** k) ** 3 for k in (2, 1, 0)], r)
    assert fast.rate == pytest.approx(3.0, rel=1e-9)
    assert fast.error == pytest.approx(1.25 * 30.0 * (r ** 3 - 1) / (r ** 2 - 1), rel=1e-9)


def test_richardson_without_an_observed_rate():
    e = fieldmodel.richardson([10.0, 11.0, 10.5])  # oscillates
    assert not e.monotone and math.isnan(e.limit)
    assert e.error == pytest.approx(1.25 * 1.0 / (math.sqrt(2.0) - 1.0))
    assert math.isnan(fieldmodel.richardson([1.0, 2.0]).error)
    with pytest.raises(ValueError):
        fieldmodel.richardson([])


def test_richardson_on_the_h1_error_of_the_concentric_spheres():
    """A sequence with a known limit from the solver: the relative
    H1-seminorm error of P2 on the corner box (n = 4, 8, 16) tends to 0 at
    order 2. The estimator observes that rate, puts the limit near 0 and its
    error bound covers the finest value's distance from 0."""
    values = [sphere_solve(n, 4)[1] for n in (4, 8, 16)]
    e = fieldmodel.richardson(values, 2.0)
    assert e.monotone and 1.3 < e.rate < 2.3, e  # 1.58: n = 4 is pre-asymptotic
    assert abs(e.limit) < 0.5 * values[-1], e
    assert values[-1] <= e.error <= 2.5 * values[-1], e


def test_error_estimate_on_a_lead():
    """The three-level solve of a lead: error bars on the impedance and the
    VTA, the levels coarse to fine, the value shown the finest level's."""
    options = FieldOptions(ground_radius=5.0, accuracy="draft", inactive="insulating")
    result = fieldmodel.solve_lead(lead(), options)
    assert [round(level["scale"], 6) for level in result.levels] == \
        [round(fieldmodel.ACCURACY_SCALES["draft"] * math.sqrt(2.0) ** k, 6) for k in (2, 1, 0)]
    (contact,) = result.contacts
    assert contact.impedance_ohm == result.levels[-1]["impedance"][1]
    assert 0 < contact.impedance_error_ohm < 0.2 * contact.impedance_ohm
    assert math.isfinite(result.vta_error_mm3) and result.vta_error_mm3 >= 0
    assert result.levels[0]["unknowns"] < result.levels[-1]["unknowns"]
