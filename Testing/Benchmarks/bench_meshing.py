"""Benchmark: vtkDBSTetraMesher against pygalmesh.generate_from_array, same
label image, same criteria, same run, both sequential.

Input: three nested spheres (radii 60, 40 and 20 mm, labels 1, 2, 3) on a
128^3 grid of 1 mm voxels, so the label volumes are known analytically.

  1. Time (median of REPEATS runs) and cell count at the reference's default
     criteria (facet angle 30 deg, facet size 3, facet distance 2, radius-edge
     3, cell size 4 mm), the same relative error bound (pygalmesh's 1e-3 of
     the box diagonal), Lloyd, ODT and perturbation off, exudation on without
     a time limit on both sides. (pygalmesh stops its perturbation after the
     refinement's time, make_mesh_3's default, which vtkDBSTetraMesher does
     not do: with perturbation the two would not run the same algorithm.)
  2. Mesh time, cell count and label-volume error (largest relative error of
     the three labels against the analytic volumes) against the size
     criteria, all scaled by one factor: the error-vs-run-time table.

pygalmesh (PyPI) builds from source against Debian's CGAL in a venv this
script makes (build/bench-venv-meshing, /usr/bin/python3 -m venv
--system-site-packages) and re-executes itself in. pygalmesh writes the array
to a temporary INR file, meshes it and reads the result back from a temporary
Medit file; that round trip is part of its time, as it is of its users'.
Writes Documentation/Benchmarks/meshing.md and meshing.png and ends with the
headline lines `bench meshing <metric> <value>`.
"""
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("DBSPLAN_BUILD_DIR", ROOT / "build"))
VENV = BUILD / "bench-venv-meshing"
# numpy < 2: Debian's numpy (1.24) must stay the one VTK, meshio and dbsplan see; matplotlib
# and contourpy releases that accept it.
PEERS = ["pygalmesh", "numpy<2", "matplotlib<3.9", "contourpy<1.3"]
OUT = ROOT / "Documentation" / "Benchmarks"
REPEATS = 3


def ensure_venv():
    """Re-runs this script inside the benchmark venv, creating it if needed."""
    if Path(sys.prefix).resolve() == VENV.resolve():
        return
    python = VENV / "bin" / "python"
    if not python.exists():
        print(f"bench: creating {VENV} for the peers ({', '.join(PEERS)})", flush=True)
        subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", str(VENV)], check=True)
    check = subprocess.run([str(python), "-c", "import pygalmesh, matplotlib"], capture_output=True)
    if check.returncode != 0:
        print("bench: pip-installing pygalmesh (builds from source against Debian's CGAL; minutes)",
              flush=True)
        # One compiler job: pygalmesh's CGAL translation units need about 3 GB
        # each, and the machine is shared. Eigen and CGAL are Debian's.
        env = dict(os.environ, MAX_JOBS="1", CMAKE_BUILD_PARALLEL_LEVEL="1",
                   EIGEN_INCLUDE_DIR="/usr/include/eigen3",
                   CPATH="/usr/include/eigen3" + (":" + os.environ["CPATH"] if os.environ.get("CPATH") else ""))
        subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-binary", "pygalmesh", *PEERS],
                       check=True, env=env)
    os.execv(str(python), [str(python), __file__, *sys.argv[1:]])


ensure_venv()

import matplotlib  # noqa: E402
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pygalmesh  # noqa: E402
from vtkmodules.util.numpy_support import numpy_to_vtk  # noqa: E402
from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402

from dbsplan import meshing, meshquality  # noqa: E402

N, H = 128, 1.0
RADII = (60.0, 40.0, 20.0)
DEFAULT = dict(facet_angle=30.0, facet_size=3.0, facet_distance=2.0, radius_edge=3.0, cell_size=4.0)


def nested_spheres():
    c = (N - 1) * H / 2.0
    x = (np.arange(N) * H - c)
    r = np.sqrt(x[None, None, :] ** 2 + x[None, :, None] ** 2 + x[:, None, None] ** 2)
    labels = np.zeros((N, N, N), np.uint8)
    for value, radius in enumerate(RADII, start=1):
        labels[r <= radius] = value
    return labels  # [k, j, i]


def exact_volumes():
    v = [4.0 / 3.0 * math.pi * r ** 3 for r in RADII] + [0.0]
    return {label: v[label - 1] - v[label] for label in (1, 2, 3)}


def to_vtk(labels):
    image = vtkImageData()
    image.SetDimensions(N, N, N)
    image.SetSpacing(H, H, H)
    image.GetPointData().SetScalars(numpy_to_vtk(labels.ravel(), deep=True))
    return image


class quiet_stdout:
    """Sends file descriptor 1 to /dev/null: pygalmesh's CGAL prints the
    exuder's progress (about 100 000 lines per run) whatever `verbose` says;
    both sides run with it silenced."""
    def __enter__(self):
        sys.stdout.flush()
        self.saved = os.dup(1)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.close(null)

    def __exit__(self, *exc):
        sys.stdout.flush()
        os.dup2(self.saved, 1)
        os.close(self.saved)


def ours(image, c, exude=True):
    m = meshing.mesher(image, (), {"FacetAngle": c["facet_angle"], "FacetSize": c["facet_size"],
                                   "FacetDistance": c["facet_distance"],
                                   "CellRadiusEdgeRatio": c["radius_edge"], "CellSize": c["cell_size"],
                                   # pygalmesh's relative_error_bound 1e-3 of CGAL's image box diagonal
                                   "ErrorBound": 1e-3 * math.sqrt(3.0) * (N - 1) * H, "Seed": 0,
                                   "Lloyd": False, "Odt": False, "Perturb": False, "Exude": exude,
                                   "OptimiserTimeLimit": 0.0, "Parallel": False})
    with quiet_stdout():
        start = time.perf_counter()
        grid, _ = meshing.run_mesher(m)
        seconds = time.perf_counter() - start
    points, tets, labels, _, _ = meshquality.arrays(grid, None)
    return seconds, points, tets, labels


def theirs(labels_kji, c, exude=True):
    # pygalmesh indexes the array as [x, y, z].
    vol = np.ascontiguousarray(np.transpose(labels_kji, (2, 1, 0)))
    with quiet_stdout():
        start = time.perf_counter()
        mesh = pygalmesh.generate_from_array(
            vol, (H, H, H), min_facet_angle=c["facet_angle"], max_radius_surface_delaunay_ball=c["facet_size"],
            max_facet_distance=c["facet_distance"], max_circumradius_edge_ratio=c["radius_edge"],
            max_cell_circumradius=c["cell_size"], lloyd=False, odt=False, perturb=False, exude=exude,
            verbose=False, seed=0)
        seconds = time.perf_counter() - start
    tets = mesh.cells_dict["tetra"].astype(np.int64)
    labels = np.asarray(mesh.cell_data_dict["medit:ref"]["tetra"]).astype(np.int64)
    return seconds, np.asarray(mesh.points, float), tets, labels


def volume_error(points, tets, labels):
    v = np.abs(meshquality.tetra_volumes(points, tets))
    exact = exact_volumes()
    return max(abs(v[labels == l].sum() - e) / e for l, e in exact.items())


def main():
    labels = nested_spheres()
    image = to_vtk(labels)
    rows = []
    print(f"bench: {N}^3 nested spheres, default criteria, {REPEATS} runs each", flush=True)
    ours_times, theirs_times = [], []
    for _ in range(REPEATS):
        t, p, k, l = ours(image, DEFAULT)
        ours_times.append(t)
        ours_result = (p, k, l)
        t, p, k, l = theirs(labels, DEFAULT)
        theirs_times.append(t)
        theirs_result = (p, k, l)
        print(f"bench:   ours {ours_times[-1]:.2f} s, pygalmesh {theirs_times[-1]:.2f} s", flush=True)
    ours_t, theirs_t = float(np.median(ours_times)), float(np.median(theirs_times))
    ours_err, theirs_err = volume_error(*ours_result), volume_error(*theirs_result)
    ratio = ours_t / theirs_t

    # Refinement only (no optimiser): the part of the run where the two
    # differ most (the domain oracle, the input/output conversion).
    refine_ours, refine_theirs = [], []
    for _ in range(REPEATS):
        t, p, k, l = ours(image, DEFAULT, exude=False)
        refine_ours.append(t)
        refine_ours_result = (p, k, l)
        t, p, k, l = theirs(labels, DEFAULT, exude=False)
        refine_theirs.append(t)
        refine_theirs_result = (p, k, l)
        print(f"bench:   refinement only: ours {refine_ours[-1]:.2f} s, pygalmesh {refine_theirs[-1]:.2f} s",
              flush=True)
    refine_ratio = float(np.median(refine_ours)) / float(np.median(refine_theirs))

    sweep = []
    for factor in (2.0, 1.0, 0.7, 0.5):
        c = dict(DEFAULT)
        for key in ("facet_size", "facet_distance", "cell_size"):
            c[key] = DEFAULT[key] * factor
        t1, p1, k1, l1 = ours(image, c)
        t2, p2, k2, l2 = theirs(labels, c)
        sweep.append((factor, c, t1, len(k1), volume_error(p1, k1, l1), t2, len(k2), volume_error(p2, k2, l2)))
        print(f"bench:   factor {factor}: ours {t1:.2f} s {len(k1)} cells err {sweep[-1][4]:.4f}; "
              f"pygalmesh {t2:.2f} s {len(k2)} cells err {sweep[-1][7]:.4f}", flush=True)

    OUT.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog([s[2] for s in sweep], [s[4] for s in sweep], "o-", label="vtkDBSTetraMesher")
    ax.loglog([s[5] for s in sweep], [s[7] for s in sweep], "s--", label="pygalmesh")
    ax.set_xlabel("mesh time (s)")
    ax.set_ylabel("largest label-volume error")
    ax.set_title("Nested spheres 128³: error against run time")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "meshing.png", dpi=120)

    md = ["# Benchmark: meshing", "",
          f"`./dbsplan bench meshing` ({Path(__file__).name}). vtkDBSTetraMesher against "
          f"pygalmesh {pygalmesh.__version__} `generate_from_array` (built from PyPI against Debian's CGAL), "
          f"same label image, same criteria, same run, both sequential (CGAL Sequential_tag), seed 0.",
          "",
          f"Input: three nested spheres, radii {', '.join(f'{r:g}' for r in RADII)} mm (labels 1, 2, 3), "
          f"{N}³ voxels of {H:g} mm. Label-volume error: the largest relative difference between a "
          "label's mesh volume and its analytic volume.", "",
          f"## Default criteria (median of {REPEATS} runs)", "",
          "Facet angle 30°, facet size 3 mm, facet distance 2 mm, radius-edge ratio 3, cell size 4 mm; "
          "exudation on without a time limit, perturbation, Lloyd and ODT off (pygalmesh would stop its "
          "perturbation after the refinement's time, make_mesh_3's default; ours does not, so with it the two "
          "would not run the same algorithm); relative error bound 1e-3 of the image box diagonal for both. "
          "Ours also places initial points on every connected component of the image (seeding), "
          "part of its time.", "",
          "| | time (s) | runs (s) | cells | label-volume error |", "|---|---|---|---|---|",
          f"| vtkDBSTetraMesher | {ours_t:.2f} | {', '.join(f'{t:.2f}' for t in ours_times)} | "
          f"{len(ours_result[1])} | {100 * ours_err:.3f} % |",
          f"| pygalmesh | {theirs_t:.2f} | {', '.join(f'{t:.2f}' for t in theirs_times)} | "
          f"{len(theirs_result[1])} | {100 * theirs_err:.3f} % |",
          f"| ratio (ours / pygalmesh) | {ratio:.3f} | | | |", "",
          f"Refinement only (no optimiser, median of {REPEATS} runs):", "",
          "| | time (s) | runs (s) | cells | label-volume error |", "|---|---|---|---|---|",
          f"| vtkDBSTetraMesher | {np.median(refine_ours):.2f} | {', '.join(f'{t:.2f}' for t in refine_ours)} | "
          f"{len(refine_ours_result[1])} | {100 * volume_error(*refine_ours_result):.3f} % |",
          f"| pygalmesh | {np.median(refine_theirs):.2f} | {', '.join(f'{t:.2f}' for t in refine_theirs)} | "
          f"{len(refine_theirs_result[1])} | {100 * volume_error(*refine_theirs_result):.3f} % |",
          f"| ratio (ours / pygalmesh) | {refine_ratio:.3f} | | | |", "",
          "## Error against run time", "",
          "All size criteria (facet size, facet distance, cell size) scaled by one factor; one run each.", "",
          "| factor | facet size / distance / cell size (mm) | ours time (s) | ours cells | ours error | "
          "pygalmesh time (s) | pygalmesh cells | pygalmesh error |",
          "|---|---|---|---|---|---|---|---|"]
    for f, c, t1, n1, e1, t2, n2, e2 in sweep:
        md.append(f"| {f:g} | {c['facet_size']:.2f} / {c['facet_distance']:.2f} / {c['cell_size']:.2f} | "
                  f"{t1:.2f} | {n1} | {100 * e1:.3f} % | {t2:.2f} | {n2} | {100 * e2:.3f} % |")
    md += ["", "![error against run time](meshing.png)", "",
           f"Machine: {os.cpu_count()} cores (shared); times include each tool's own input/output "
           "conversion (ours: vtkImageData in, vtkUnstructuredGrid out; pygalmesh: its temporary INR and "
           "Medit files).", ""]
    (OUT / "meshing.md").write_text("\n".join(md), encoding="utf-8")
    print(f"bench meshing time_ratio_refinement_only {refine_ratio:.3f}")
    print(f"bench meshing time_ratio_vs_pygalmesh {ratio:.3f}")
    print(f"bench meshing label_volume_error {ours_err:.5f}")


if __name__ == "__main__":
    main()
