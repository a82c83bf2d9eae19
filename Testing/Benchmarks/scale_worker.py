# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""One solve of bench_scale's problem, run as its own process (plain, or each
rank under `mpirun -n N`): builds the nested structured mesh of refinement r,
solves it with the linear solver asked for and prints one JSON line per rank
(unknowns, iterations, seconds, impedance, peak resident memory); rank 0 also
saves the potential to --potential (a .npy) when asked.

The problem (bench_scale.py's docstring): a 20 mm cube of tissue (0.2 S/m),
ground on its surface; on a coarse 10^3 grid of 2 mm cells, a 4 x 4 x 2 mm
contact at 1 V, an insulating shaft above it (sigma = 0) holding a floating
contact, and a CSF-like block of 2 S/m. Every finer mesh (10 r cells per
direction) resolves exactly these regions.
"""
import argparse
import json
import os
import resource
import sys
import time

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from dbsplan.vtkDBSField import vtkDBSFieldSolver
from dbsplan.vtkDBSTestingSupport import vtkDBSVoxelTetraMesher  # test-only, build tree

TISSUE, CONTACT, SHAFT, FLOATING, CSF = 1, 2, 3, 4, 5
SOLVERS = {"ic": vtkDBSFieldSolver.IncompleteCholesky,
           "amg": vtkDBSFieldSolver.AlgebraicMultigrid,
           "petsc": vtkDBSFieldSolver.PETSc}


def coarse_labels():
    """The 10^3 coarse label grid (index order z, y, x)."""
    labels = np.full((10, 10, 10), TISSUE, np.int32)
    labels[4, 4:6, 4:6] = CONTACT
    labels[5:10, 4:6, 4:6] = SHAFT
    labels[6, 4:6, 4:6] = FLOATING
    labels[2:8, 2:8, 1:3] = CSF
    return labels


def mesh(refinement):
    n = 10 * refinement
    h = 20.0 / n
    fine = np.repeat(np.repeat(np.repeat(coarse_labels(), refinement, 0), refinement, 1),
                     refinement, 2)
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(h, h, h)
    image.SetOrigin(0.5 * h, 0.5 * h, 0.5 * h)
    image.GetPointData().SetScalars(numpy_to_vtk(fine.ravel(), deep=True))
    mesher = vtkDBSVoxelTetraMesher()
    mesher.SetInputData(image)
    mesher.Update()
    return mesher.GetOutput()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--refinement", type=int, required=True)
    parser.add_argument("--order", type=int, default=2)
    parser.add_argument("--solver", choices=sorted(SOLVERS), required=True)
    parser.add_argument("--tolerance", type=float, default=1e-10)
    parser.add_argument("--potential", help="rank 0 saves the potential here (.npy)")
    parser.add_argument("--row", help="each rank writes its row to ROW.<rank>.json (else stdout)")
    args = parser.parse_args()
    rank = int(os.environ.get("OMPI_COMM_WORLD_RANK", os.environ.get("PMI_RANK", "0")))
    ranks = int(os.environ.get("OMPI_COMM_WORLD_SIZE", os.environ.get("PMI_SIZE", "1")))

    started = time.monotonic()
    grid = mesh(args.refinement)
    mesh_seconds = time.monotonic() - started
    solver = vtkDBSFieldSolver()
    solver.SetInputData(grid)
    solver.SetOrder(args.order)
    solver.SetLinearSolver(SOLVERS[args.solver])
    solver.SetTolerance(args.tolerance)
    solver.SetMaximumIterations(100000)
    solver.SetLabelConductivity(TISSUE, 0.2)
    solver.SetLabelConductivity(SHAFT, 0.0)
    solver.SetLabelConductivity(CSF, 2.0)
    solver.SetLabelPotential(CONTACT, 1.0)
    solver.SetLabelFloating(FLOATING)
    started = time.monotonic()
    before = resource.getrusage(resource.RUSAGE_SELF)
    ok = solver.GetExecutive().Update() == 1
    after = resource.getrusage(resource.RUSAGE_SELF)
    total = time.monotonic() - started
    # CPU seconds of the whole update (assembly, set-up, solve; all threads):
    # less sensitive than wall seconds to other processes on the cores.
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    row = {"rank": rank, "ranks": ranks, "solver": args.solver, "order": args.order,
           "refinement": args.refinement, "ok": ok, "cells": grid.GetNumberOfCells(),
           "unknowns": solver.GetNumberOfUnknowns(), "iterations": solver.GetNumberOfIterations(),
           "residual": solver.GetResidual(), "mesh_s": mesh_seconds,
           "assembly_s": solver.GetAssemblySeconds() - solver.GetSetupSeconds(),
           "setup_s": solver.GetSetupSeconds(), "solve_s": solver.GetSolveSeconds(),
           "total_s": total, "cpu_s": cpu, "impedance_ohm": solver.GetContactImpedance(CONTACT),
           "floating_v": solver.GetContactPotential(FLOATING),
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    if ok and args.potential and rank == 0:
        potential = vtk_to_numpy(solver.GetOutput().GetPointData().GetArray("potential"))
        np.save(args.potential, potential)
    if args.row:
        # One file per rank: mpirun merges the ranks' stdout line by line.
        target = f"{args.row}.{rank}.json"
        with open(target + ".part", "w") as stream:
            json.dump(row, stream)
        os.replace(target + ".part", target)
    else:
        print("SCALE " + json.dumps(row), flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
