# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""OSS-DBS v2 (PyPI ossdbs) on the heterogeneous tissue case of bench_tissue.py,
run in the field benchmark's venv (one process per run, so that its timing
holds netgen meshing, NGSolve assembly and solve, and nothing of ours).

    python tissue_ossdbs_worker.py '{"labels": "/tmp/x/materials.nii.gz",
        "tip": [x, y, z], "direction": [dx, dy, dz], "active": 1, "voltage": -1.0,
        "centre": [x, y, z], "radius": 20.0, "sigma": {"Gray matter": 0.0915, ...},
        "encapsulation": [0.2, 0.05], "contact_h": 0.25, "max_h": 2.0,
        "workdir": "/tmp/x/h0.25"}'

The label map is OSS-DBS's MaterialDistribution (MRIPath with the default
MRIMapping: 0 Unknown, 1 grey, 2 white, 3 CSF, 4 blood), written by
bench_tissue.py from our tissue image. Conductivities: OSS-DBS's "Constant"
dielectric model with the given S/m per material (relative permittivity 1, so
that the quasi-static solve at 130 Hz is resistive); the encapsulation layer
(thickness mm, S/m) is OSS-DBS's own meshed layer around the lead. Medtronic
3389 at the given tip and direction, contact `active` (0-based, OSS-DBS
Contact_ID active + 1) at `voltage`, the other contacts insulating (OSS-DBS's
inactive contacts), ground on the surface of the sphere (OSS-DBS
"BrainSurface" at 0 V). Refinement: MaxMeshSize on the contact faces
(contact_h) and edges (contact_h / 2), netgen's global maxh (max_h); FEM
order 2 on its curved mesh; CG with BDDC. Prints one JSON line: impedance
(ohm, its impedance.csv), VTA (mm^3, its VCM_report.json: |E| >= 200 V/m),
DOF, elements, seconds (wall, main_run).
"""
import json
import os
import sys

from ossdbs_common import contacts_3389, electrode_3389, run, sphere_settings


def settings_for(args: dict, workdir: str) -> dict:
    contacts = contacts_3389(float(args["contact_h"]), int(args["active"]),
                             float(args["voltage"]))
    electrode = electrode_3389(args["tip"], args["direction"], contacts)
    thickness, layer = args.get("encapsulation", (0.0, 0.0))
    if thickness > 0:
        electrode["EncapsulationLayer"] = {
            "Thickness[mm]": float(thickness), "Material": "Gray matter",
            "DielectricModel": "Constant",
            "DielectricParameters": {"permittivity": 1.0, "conductivity": float(layer)},
            "MaxMeshSize": 1e6}
    return sphere_settings(args, workdir, electrode, args["labels"], args["sigma"], "bddc",
                           1000.0 * float(args.get("vta_threshold", 0.2)))


def main():
    args = json.loads(sys.argv[1])
    workdir = args["workdir"]
    os.makedirs(workdir, exist_ok=True)
    print(json.dumps(run(settings_for(args, workdir))))


if __name__ == "__main__":
    main()
