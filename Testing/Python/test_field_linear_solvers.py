# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The case's field.linear_solver: a 3389 lead meshed with its exact geometry
and solved with incomplete Cholesky, hypre BoomerAMG and PETSc (one rank
here; TestFieldLinearSolvers.mpi2 runs two) gives the same potential and
impedance to solver tolerance; on the graded field mesh of the product
(slivers kept) AMG's iterations stay low where the Gauss-Seidel-smoothed
BoomerAMG needed 146; "auto" picks the back end by size; the key and its
errors."""
import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy

from conftest import write_case
from dbsplan import field as fieldmodel
from dbsplan import leads
from dbsplan.case import CaseError, Contact, FieldOptions, Lead, load_case
from dbsplan.vtkDBSField import vtkDBSFieldSolver

SMALL = dict(ground_radius=6.0, brain_cell_size=2.0, lead_cell_size=0.3)


def lead():
    # Contact 1 at -1 V; the others float (the default).
    return leads.vtk_lead(Lead(name="l", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 10.0, 60.0], contacts=[Contact(1, "cathode", -1.0, "V")]))


@pytest.fixture(scope="module")
def grid():
    return fieldmodel.mesh_lead(lead(), FieldOptions(**SMALL))[0]


@pytest.fixture(scope="module")
def solutions(grid):
    return {name: fieldmodel.solve_lead(lead(), FieldOptions(**SMALL, linear_solver=name),
                                        mesh=grid)
            for name in ("ic", "amg", "petsc")}


def test_every_build_has_the_solvers():
    for solver in fieldmodel.LINEAR_SOLVERS.values():
        assert vtkDBSFieldSolver.IsLinearSolverAvailable(solver)


@pytest.mark.parametrize("name", ["amg", "petsc"])
def test_same_answer_as_incomplete_cholesky(solutions, name):
    reference, other = solutions["ic"], solutions[name]
    assert other.solver.GetLinearSolver() == fieldmodel.LINEAR_SOLVERS[name]
    z_ref, z = reference.contacts[0].impedance_ohm, other.contacts[0].impedance_ohm
    assert 100.0 < z_ref < 5000.0
    assert z == pytest.approx(z_ref, rel=1e-7)
    a = vtk_to_numpy(reference.mesh.GetPointData().GetArray("potential"))
    b = vtk_to_numpy(other.mesh.GetPointData().GetArray("potential"))
    both = ~np.isnan(a)
    assert np.array_equal(both, ~np.isnan(b))
    assert np.max(np.abs(a[both] - b[both])) < 1e-7  # V, contact at -1 V
    assert other.residual <= 1e-9


def test_amg_needs_fewer_iterations(solutions):
    assert solutions["amg"].iterations < solutions["ic"].iterations


def test_auto_picks_by_size(grid, solutions):
    # The fixture's mesh (about 1e5 unknowns) is above the switch, a coarser one below it.
    assert solutions["ic"].unknowns >= vtkDBSFieldSolver.AutomaticMultigridUnknowns
    coarse, _ = fieldmodel.mesh_lead(lead(), FieldOptions(**SMALL), scale=2.0)
    for mesh, used in ((coarse, vtkDBSFieldSolver.IncompleteCholesky),
                       (grid, vtkDBSFieldSolver.AlgebraicMultigrid)):
        auto = fieldmodel.solve_lead(lead(), FieldOptions(**SMALL), mesh=mesh)
        assert auto.solver.GetLinearSolverUsed() == used
        assert (auto.unknowns >= vtkDBSFieldSolver.AutomaticMultigridUnknowns) == (
            used == vtkDBSFieldSolver.AlgebraicMultigrid)
    assert auto.iterations == solutions["amg"].iterations


def graded_lead():
    # The 3389 of Documentation/Benchmarks/field.md: contact 1 at -1 V.
    return leads.vtk_lead(Lead(name="g", model="Medtronic 3389", target=[0.0, 0.0, 0.0],
                               entry=[0.0, 0.0, 60.0], contacts=[Contact(1, "cathode", -1.0, "V")]))


def test_amg_iterations_low_on_the_graded_sliver_mesh():
    """The draft-accuracy mesh of the 3389 study (scale 1.41, 20 mm sphere,
    graded to the contact edges, no exudation: 71 k P2 unknowns with the
    other contacts insulating) has low-energy modes on flat cells against
    the insulation. BoomerAMG with Gauss-Seidel on every level took 146 CG
    iterations here (and IC 315); with ILU(1) on the finest level 18.
    "auto" (the default) takes AMG at this size; IC gives the same answer."""
    options = dict(error_estimate=False, inactive="insulating", accuracy="draft")
    grid, _ = fieldmodel.mesh_lead(graded_lead(), FieldOptions(**options),
                                   scale=fieldmodel.ACCURACY_SCALES["draft"])
    auto = fieldmodel.solve_lead(graded_lead(), FieldOptions(**options), mesh=grid)
    assert auto.unknowns > vtkDBSFieldSolver.AutomaticMultigridUnknowns
    assert auto.solver.GetLinearSolverUsed() == vtkDBSFieldSolver.AlgebraicMultigrid
    assert 0 < auto.iterations <= 30
    ic = fieldmodel.solve_lead(graded_lead(), FieldOptions(**options, linear_solver="ic"),
                               mesh=grid)
    assert ic.iterations > 3 * auto.iterations
    assert auto.contacts[0].impedance_ohm == pytest.approx(ic.contacts[0].impedance_ohm,
                                                           rel=1e-7)
    a = vtk_to_numpy(ic.mesh.GetPointData().GetArray("potential"))
    b = vtk_to_numpy(auto.mesh.GetPointData().GetArray("potential"))
    both = ~np.isnan(a)
    assert np.max(np.abs(a[both] - b[both])) < 1e-7


def test_case_key(tmp_path, small_case):
    small_case["field"] = {"linear_solver": "amg"}
    case = load_case(write_case(tmp_path, small_case))
    assert FieldOptions(**case.field_options).linear_solver == "amg"
    assert FieldOptions().linear_solver == "auto"
    small_case["field"] = {"linear_solver": "mumps"}
    with pytest.raises(CaseError, match="not one of: auto, ic, amg, petsc") as error:
        load_case(write_case(tmp_path, small_case))
    assert error.value.key == "field.linear_solver"
