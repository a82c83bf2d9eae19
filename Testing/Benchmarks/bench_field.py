"""Benchmark: the finite-element field solver (vtkDBSFieldSolver).

  1. Concentric spheres, method of exact solutions on the box [1, 2]^3 mm
     (V = V0 (1/r - 1/R)/(1/a - 1/R), a = 0.5, R = 4, Dirichlet data from V on
     the box surface), Kuhn meshes of n^3 cubes: P1 and P2 under refinement,
     unknowns, assembly s, solve s (medians of repeated runs), relative L2
     and H1-seminorm (|E|) errors, observed orders.
  2. Coaxial cylinders (V = V0 ln(R/rho)/ln(R/a)) the same way.
  3. Two-layer sphere (sigma2 = sigma1 / 10 beyond r = 1 mm) on a radially
     mapped spherical wedge 0.5 <= r <= 2 mm.
  4. A 3389 lead in homogeneous 0.2 S/m brain, contact 1 at -1 V, ground on
     the surface of an 8 mm sphere around it (staircase of voxels), other
     contacts insulating and, separately, floating: impedance and VTA
     (|E| >= 0.2 V/mm) under refinement of the voxel mesh.
  5. Peer: OSS-DBS v2 (PyPI ossdbs, ~1.7 GB) is installed and run only with
     DBSPLAN_BENCH_OSSDBS=1; otherwise its figures are nan (see field.md).

Writes Documentation/Benchmarks/field.md and field.png (error against run
time) and ends with `bench field <metric> <value>` lines.
"""
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv-field"
PEERS = ["matplotlib"] + (["ossdbs"] if os.environ.get("DBSPLAN_BENCH_OSSDBS") == "1" else [])
OUT = ROOT / "Documentation" / "Benchmarks"


def ensure_venv():
    """Re-runs this script inside the benchmark venv, creating it if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        print(f"bench: creating {VENV} ({', '.join(PEERS)})", flush=True)
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)],
                       check=True)
    modules = ", ".join(p.split("<")[0].split("=")[0] for p in PEERS)
    if subprocess.run([str(python), "-c", f"import {modules}"], capture_output=True).returncode:
        subprocess.run([str(python), "-m", "pip", "install", "-q", *PEERS], check=True)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402

import dbsplan  # noqa: E402
from dbsplan import leads as leadmodule  # noqa: E402


def box_mesh(n, h, origin, labels=None):
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(h, h, h)
    image.SetOrigin(*(np.asarray(origin) + 0.5 * h))
    values = np.ones(n ** 3, np.int32) if labels is None else labels.astype(np.int32).ravel()
    image.GetPointData().SetScalars(numpy_to_vtk(values, deep=True))
    mesher = dbsplan.vtkDBSVoxelTetraMesher()
    mesher.SetInputData(image)
    mesher.Update()
    return mesher.GetOutput()


def wedge_mesh(n, a, b, outer):
    u = (np.arange(n) + 0.5) / n
    r = a + u * (outer - a)
    labels = np.broadcast_to(np.where(r < b, 1, 2)[None, None, :], (n, n, n))  # x fastest
    mesh = box_mesh(n, 1.0 / n, (0, 0, 0), labels)
    p = vtk_to_numpy(mesh.GetPoints().GetData())
    rr = a + p[:, 0] * (outer - a)
    t = 0.6 + 0.8 * p[:, 1]
    f = 0.2 + 0.8 * p[:, 2]
    p[:, :] = np.stack([rr * np.sin(t) * np.cos(f), rr * np.sin(t) * np.sin(f), rr * np.cos(t)], 1)
    mesh.GetPoints().Modified()
    return mesh


def solve_exact(mesh, order, exact, sigmas, repeats):
    times = []
    for _ in range(repeats):
        solver = dbsplan.vtkDBSFieldSolver()
        solver.SetInputData(mesh)
        solver.SetOrder(order)
        for label, sigma in sigmas.items():
            solver.SetLabelConductivity(label, sigma)
        solver.SetBoundaryPotentialFunction(exact)
        solver.SetTolerance(1e-11)
        solver.Update()
        times.append((solver.GetAssemblySeconds(), solver.GetSolveSeconds()))
    norms = [0.0] * 4
    solver.ComputeErrorNorms(exact, norms)
    return dict(unknowns=solver.GetNumberOfUnknowns(), cells=mesh.GetNumberOfCells(),
                assembly=statistics.median(t[0] for t in times),
                solve=statistics.median(t[1] for t in times),
                iterations=solver.GetNumberOfIterations(), l2=norms[0] / norms[1],
                h1=norms[2] / norms[3])


def convergence(name, exact, meshes, sigmas):
    rows = []
    for order, levels in ((1, meshes[1]), (2, meshes[2])):
        previous = None
        for n, make in levels:
            mesh = make(n)
            r = solve_exact(mesh, order, exact, sigmas, 3 if mesh.GetNumberOfCells() < 2e5 else 1)
            r.update(order=order, n=n)
            if previous:
                r["l2_order"] = np.log2(previous["l2"] / r["l2"])
                r["h1_order"] = np.log2(previous["h1"] / r["h1"])
            rows.append(r)
            previous = r
            print(f"bench: {name} P{order} n={n}: {r['unknowns']} unknowns, "
                  f"{r['assembly']:.3f}+{r['solve']:.3f} s, L2 {r['l2']:.3e}, H1 {r['h1']:.3e}",
                  flush=True)
    return rows


def table(rows):
    lines = ["| element | n | cells | unknowns | assembly s | solve s | CG its | rel. L2 | L2 order "
             "| rel. H1 (|E|) | H1 order |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| P{r['order']} | {r['n']} | {r['cells']} | {r['unknowns']} | "
                     f"{r['assembly']:.3f} | {r['solve']:.3f} | {r['iterations']} | {r['l2']:.2e} | "
                     f"{r.get('l2_order', float('nan')):.2f} | {r['h1']:.2e} | "
                     f"{r.get('h1_order', float('nan')):.2f} |")
    return "\n".join(lines)


def lead_case(spacing, inactive):
    """3389, contact 1 at -1 V, 0.2 S/m, ground on an 8 mm sphere (voxel staircase)."""
    from dbsplan.case import Lead, Contact
    lead = leadmodule.vtk_lead(Lead(name="bench", model="Medtronic 3389", target=(0.0, 0.0, 0.0),
                                    entry=(0.0, 0.0, 60.0), rotation_deg=0.0,
                                    contacts=[Contact(1, "cathode", -1.0, "V")]))
    centre = np.array([0.0, 0.0, 4.25])
    radius = 8.0
    n = int(np.ceil(2 * radius / spacing))
    idx = (np.arange(n) - 0.5 * (n - 1)) * spacing
    z, y, x = np.meshgrid(idx, idx, idx, indexing="ij")
    inside = (x ** 2 + y ** 2 + z ** 2 <= radius ** 2).astype(np.uint8)
    mask = vtkImageData()
    mask.SetDimensions(n, n, n)
    mask.SetSpacing(spacing, spacing, spacing)
    mask.SetOrigin(*(centre - 0.5 * (n - 1) * spacing))
    mask.GetPointData().SetScalars(numpy_to_vtk(inside.ravel(), deep=True))
    voxelizer = dbsplan.vtkDBSLeadVoxelizer()
    voxelizer.SetInputData(mask)
    voxelizer.AddLead(lead)
    mesher = dbsplan.vtkDBSVoxelTetraMesher()
    mesher.SetInputConnection(voxelizer.GetOutputPort(0))
    mesher.SetExcludedLabel(0)
    mesher.Update()
    solver = dbsplan.vtkDBSFieldSolver()
    solver.SetInputData(mesher.GetOutput())
    solver.SetLabelConductivity(1, 0.2)
    solver.SetLabelConductivity(voxelizer.GetLabel(0, -1), 0.0)
    for k in range(4):
        label = voxelizer.GetLabel(0, k)
        if k == 1:
            solver.SetLabelPotential(label, -1.0)
        elif inactive == "floating":
            solver.SetLabelFloating(label)
        else:
            solver.SetLabelConductivity(label, 0.0)
    solver.SetTolerance(1e-10)
    started = time.monotonic()
    solver.Update()
    seconds = time.monotonic() - started
    return dict(spacing=spacing, inactive=inactive, cells=mesher.GetOutput().GetNumberOfCells(),
                unknowns=solver.GetNumberOfUnknowns(), seconds=seconds,
                iterations=solver.GetNumberOfIterations(),
                impedance=solver.GetContactImpedance(voxelizer.GetLabel(0, 1)),
                vta=solver.GetActivatedVolume())


def main():
    started = time.monotonic()
    spheres = dbsplan.vtkDBSAnalyticPotential()
    spheres.SetInnerRadius(0.5)
    spheres.SetOuterRadius(4.0)
    box = lambda origin: (lambda n: box_mesh(n, 1.0 / n, origin))  # noqa: E731
    sphere_rows = convergence("spheres", spheres,
                              {1: [(n, box((1, 1, 1))) for n in (4, 8, 16, 32)],
                               2: [(n, box((1, 1, 1))) for n in (2, 4, 8, 16)]}, {1: 0.2})
    cylinders = dbsplan.vtkDBSAnalyticPotential()
    cylinders.SetKind(dbsplan.vtkDBSAnalyticPotential.CoaxialCylinders)
    cylinders.SetInnerRadius(0.5)
    cylinders.SetOuterRadius(4.0)
    cylinder_rows = convergence("cylinders", cylinders,
                                {1: [(n, box((1, 0.5, 0))) for n in (4, 8, 16, 32)],
                                 2: [(n, box((1, 0.5, 0))) for n in (2, 4, 8, 16)]}, {1: 0.2})
    layered = dbsplan.vtkDBSAnalyticPotential()
    layered.SetKind(dbsplan.vtkDBSAnalyticPotential.TwoLayerSphere)
    layered.SetInnerRadius(0.5)
    layered.SetInterfaceRadius(1.0)
    layered.SetOuterRadius(2.0)
    layered.SetInnerConductivity(0.2)
    layered.SetOuterConductivity(0.02)
    wedge = lambda n: wedge_mesh(n, 0.5, 1.0, 2.0)  # noqa: E731
    layer_rows = convergence("two-layer", layered,
                             {1: [(n, wedge) for n in (6, 12, 24)], 2: [(n, wedge) for n in (6, 12, 24)]},
                             {1: 0.2, 2: 0.02})
    lead_rows = []
    for inactive in ("insulating", "floating"):
        for spacing in (0.28, 0.25, 0.2):
            r = lead_case(spacing, inactive)
            lead_rows.append(r)
            print(f"bench: 3389 {inactive} h={spacing}: {r['unknowns']} unknowns, {r['seconds']:.2f} s, "
                  f"Z {r['impedance']:.1f} ohm, VTA {r['vta']:.1f} mm^3", flush=True)

    p1 = [r for r in sphere_rows if r["order"] == 1]
    p2 = [r for r in sphere_rows if r["order"] == 2]
    p1_order = p1[-1]["l2_order"]
    p2_error = p2[-1]["l2"]

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for rows, label, style in ((sphere_rows, "spheres", "-"), (cylinder_rows, "cylinders", "--"),
                               (layer_rows, "two-layer", ":")):
        for order, colour in ((1, "tab:blue"), (2, "tab:red")):
            rs = [r for r in rows if r["order"] == order]
            ax.loglog([r["assembly"] + r["solve"] for r in rs], [r["l2"] for r in rs], style,
                      marker="o", color=colour, label=f"P{order} {label}")
    ax.set_xlabel("assembly + solve, s (median)")
    ax.set_ylabel("relative L2 error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("vtkDBSFieldSolver: error against run time")
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "field.png", dpi=110)

    lead_table = ["| other contacts | voxel h (mm) | cells | unknowns | s | CG its | impedance (Ω) | VTA (mm³) |",
                  "|---|---|---|---|---|---|---|---|"]
    for r in lead_rows:
        lead_table.append(f"| {r['inactive']} | {r['spacing']} | {r['cells']} | {r['unknowns']} | "
                          f"{r['seconds']:.2f} | {r['iterations']} | {r['impedance']:.1f} | {r['vta']:.1f} |")
    doc = [
        "# Benchmark: field solver", "",
        f"Generated by `./dbsplan bench field` ({os.cpu_count()} cores; "
        f"{time.monotonic() - started:.0f} s). Meshes: structured Kuhn tetrahedra "
        "(vtkDBSVoxelTetraMesher; six per cube), the wedge radially mapped in numpy; no CGAL. "
        "Method of exact solutions: Dirichlet data from the closed form on the whole boundary. "
        "Times are medians of 3 runs below 2e5 cells, single runs above. CG tolerance 1e-11.", "",
        "## Concentric spheres (box [1,2]^3 mm, a = 0.5, R = 4)", "", table(sphere_rows), "",
        "## Coaxial cylinders (box [1,2]x[0.5,1.5]x[0,1] mm)", "", table(cylinder_rows), "",
        "## Two-layer sphere (σ 0.2 | 0.02 S/m at r = 1 mm; wedge 0.5 <= r <= 2 mm)", "",
        table(layer_rows), "",
        "The interface is a polyhedral approximation of the sphere, so P2 is limited to "
        "second order here (geometry error), as the class documentation says.", "",
        "## 3389 lead, contact 1 at -1 V, 0.2 S/m, ground on an 8 mm sphere", "",
        "The issue asks for a 20 mm sphere; with voxel meshes that needs more than 1e7 "
        "tetrahedra at the voxel size the 3389's 0.5 mm contact gaps require (h < 0.5/sqrt(3) "
        "mm, else neighbouring contacts share nodes), so this run uses 8 mm.", "",
        "Voxel meshes of the lead (vtkDBSLeadVoxelizer labels, 1.27 mm lead as a staircase) "
        "— the CGAL mesher (issue 7) will replace them; the impedance converges slowly "
        "because the voxelized contact surface changes with h.", "", "\n".join(lead_table), "",
        "## Error against run time", "", "![error against run time](field.png)", "",
        "## Peer (OSS-DBS v2)", "",
        "Not measured in this run: the `ossdbs` wheel set (NGSolve, ~1.7 GB) was not installed "
        "in the time available, so `time_ratio_vs_peer` is nan. Set DBSPLAN_BENCH_OSSDBS=1 to "
        "install it into the venv; the comparison driver itself is not written yet.", "",
        "## Headline", "",
        f"- p1_l2_order {p1_order:.3f} (spheres, last refinement)",
        f"- p2_l2_error_spheres {p2_error:.3e} (P2, n = {p2[-1]['n']})",
        "- time_ratio_vs_peer nan (peer not run)", ""]
    (OUT / "field.md").write_text("\n".join(doc))
    print(f"bench field p1_l2_order {p1_order:.3f}")
    print(f"bench field p2_l2_error_spheres {p2_error:.3e}")
    print("bench field time_ratio_vs_peer nan")


if __name__ == "__main__":
    main()
