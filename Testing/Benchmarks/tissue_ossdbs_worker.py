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
import csv
import json
import logging
import os
import sys
import time


def settings_for(args: dict, workdir: str) -> dict:
    from ossdbs.utils.materials import MATERIALS
    h = float(args["contact_h"])
    contacts = []
    for k in range(4):
        contact = {"Contact_ID": k + 1, "MaxMeshSize": h, "MaxMeshSizeEdge": 0.5 * h}
        if k == int(args["active"]):
            contact.update({"Active": True, "Voltage[V]": float(args["voltage"])})
        contacts.append(contact)
    electrode = {"Name": "Medtronic3389", "Rotation[Degrees]": 0.0,
                 "Direction": dict(zip(("x[mm]", "y[mm]", "z[mm]"), args["direction"])),
                 "TipPosition": dict(zip(("x[mm]", "y[mm]", "z[mm]"), args["tip"])),
                 "Contacts": contacts}
    thickness, layer = args.get("encapsulation", (0.0, 0.0))
    if thickness > 0:
        electrode["EncapsulationLayer"] = {
            "Thickness[mm]": float(thickness), "Material": "Gray matter",
            "DielectricModel": "Constant",
            "DielectricParameters": {"permittivity": 1.0, "conductivity": float(layer)},
            "MaxMeshSize": 1e6}
    radius = float(args["radius"])
    sigma = args["sigma"]
    return {
        "BrainRegion": {"Center": dict(zip(("x[mm]", "y[mm]", "z[mm]"), args["centre"])),
                        "Dimension": {"x[mm]": 2 * radius, "y[mm]": 2 * radius,
                                      "z[mm]": 2 * radius},
                        "Shape": "Sphere"},
        "Electrodes": [electrode],
        "Surfaces": [{"Name": "BrainSurface", "Active": True, "Voltage[V]": 0.0}],
        "MaterialDistribution": {"MRIPath": args["labels"], "MRIMapping": dict(MATERIALS),
                                 "DiffusionTensorActive": False, "WMMasking": False},
        "DielectricModel": {"Type": "Constant", "CustomParameters": {
            name: {"permittivity": 1.0, "conductivity": float(sigma[name])}
            for name in MATERIALS}},
        "Mesh": {"LoadMesh": False, "SaveMesh": False,
                 "MeshingHypothesis": {"Type": "Default", "MaxMeshSize": float(args["max_h"])}},
        "EQSMode": False,
        "FEMOrder": int(args.get("order", 2)),
        "StimulationSignal": {"Type": "Multisine", "ListOfFrequencies": [130.0]},
        "Solver": {"Type": "CG", "Preconditioner": "bddc", "PreconditionerKwargs": {},
                   "MaximumSteps": 10000,
                   "RelativeTolerance": float(args.get("tolerance", 1e-8))},
        "ComputeImpedance": True,
        "ActivationThresholdVTA[V-per-m]": 1000.0 * float(args.get("vta_threshold", 0.2)),
        "OutputPath": os.path.join(workdir, "Results"),
        "StimulationFolder": workdir,
        "FailFlag": "bench",
    }


def main():
    args = json.loads(sys.argv[1])
    from ossdbs import set_logger
    from ossdbs.main import main_run

    workdir = args["workdir"]
    os.makedirs(workdir, exist_ok=True)
    settings = settings_for(args, workdir)
    set_logger(level=logging.INFO)  # its log goes to stderr, kept by the bench
    started = time.monotonic()
    main_run(settings)
    seconds = time.monotonic() - started
    results = settings["OutputPath"]
    with open(os.path.join(results, "VCM_report.json")) as f:
        report = json.load(f)
    with open(os.path.join(results, "impedance.csv")) as f:
        rows = list(csv.DictReader(f))
    real, imag = float(rows[0]["real"]), float(rows[0]["imag"])
    print(json.dumps({"impedance": (real ** 2 + imag ** 2) ** 0.5, "impedance_real": real,
                      "vta": float(report.get("VTA_volume_mm3", float("nan"))),
                      "dof": int(report["DOF"]), "elements": int(report["Elements"]),
                      "seconds": seconds, "timings": report.get("Timings", {})}))


if __name__ == "__main__":
    main()
