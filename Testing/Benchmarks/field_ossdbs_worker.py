"""OSS-DBS v2 (PyPI ossdbs) on the field benchmark's 3389 case, run in the
benchmark venv by bench_field.py (one process per run, so its timing holds
netgen meshing, NGSolve assembly and solve, and nothing of ours).

    python field_ossdbs_worker.py '{"contact_h": 0.25, "max_h": 2.0, "order": 2,
                                    "inactive": "insulating", "workdir": "/tmp/x"}'

The case: Medtronic 3389 with its tip at the origin pointing +z, contact 1
(OSS-DBS Contact_ID 2) at -1 V, the surface of a sphere of radius 20 mm
around the contact's centre (0, 0, 4.25) grounded (OSS-DBS surface
"BrainSurface" active at 0 V), the other contacts insulating (OSS-DBS's
inactive contacts) or floating, homogeneous 0.2 S/m (a constant dielectric
model for every material of a uniform label image; quasi-static, one
frequency). Refinement: MaxMeshSize on the contact faces (contact_h) and
edges (contact_h / 2), the global netgen maxh (max_h); OSS-DBS's default
FEM order 2 on a curved mesh. Its CG uses BDDC for insulating neighbours and
the 'local' (Jacobi-type) preconditioner with floating ones (BDDC stalls
there). Prints one JSON line: impedance (ohm, from OSS-DBS's impedance.csv,
V^2 / power), VTA (mm^3, its VCM_report.json: |E| >= 200 V/m integrated over
the mesh), DOF, elements, seconds (wall, whole main_run) and its own timings.
"""
import json
import os
import sys
import time


def main():
    args = json.loads(sys.argv[1])
    import nibabel
    import numpy as np
    import ossdbs
    from ossdbs import set_logger
    from ossdbs.main import main_run
    from ossdbs.utils.materials import MATERIALS

    workdir = args["workdir"]
    os.makedirs(workdir, exist_ok=True)
    centre = (0.0, 0.0, 4.25)
    radius = float(args.get("radius", 20.0))
    # A uniform label image (grey matter everywhere) over the sphere's box:
    # OSS-DBS takes conductivities from an MRI label map.
    spacing = 1.0
    n = int(np.ceil(2 * radius / spacing)) + 5
    affine = np.diag([spacing, spacing, spacing, 1.0])
    affine[:3, 3] = np.asarray(centre) - 0.5 * (n - 1) * spacing
    labels = np.full((n, n, n), MATERIALS["Gray matter"], dtype=np.uint8)
    mri = os.path.join(workdir, "uniform_labels.nii.gz")
    nibabel.save(nibabel.Nifti1Image(labels, affine), mri)

    h = float(args["contact_h"])
    floating = args["inactive"] == "floating"
    contacts = []
    for k in range(4):
        contact = {"Contact_ID": k + 1, "MaxMeshSize": h, "MaxMeshSizeEdge": 0.5 * h}
        if k == 1:
            contact.update({"Active": True, "Voltage[V]": -1.0})
        elif floating:
            contact.update({"Floating": True})
        contacts.append(contact)
    sigma = 0.2
    settings = {
        "BrainRegion": {"Center": dict(zip(("x[mm]", "y[mm]", "z[mm]"), centre)),
                        "Dimension": {"x[mm]": 2 * radius, "y[mm]": 2 * radius,
                                      "z[mm]": 2 * radius},
                        "Shape": "Sphere"},
        "Electrodes": [{"Name": "Medtronic3389", "Rotation[Degrees]": 0.0,
                        "Direction": {"x[mm]": 0.0, "y[mm]": 0.0, "z[mm]": 1.0},
                        "TipPosition": {"x[mm]": 0.0, "y[mm]": 0.0, "z[mm]": 0.0},
                        "Contacts": contacts}],
        "Surfaces": [{"Name": "BrainSurface", "Active": True, "Voltage[V]": 0.0}],
        "MaterialDistribution": {"MRIPath": mri, "MRIMapping": dict(MATERIALS),
                                 "DiffusionTensorActive": False, "WMMasking": False},
        "DielectricModel": {"Type": "Constant", "CustomParameters": {
            name: {"permittivity": 1.0, "conductivity": sigma} for name in MATERIALS}},
        "Mesh": {"LoadMesh": False, "SaveMesh": False,
                 "MeshingHypothesis": {"Type": "Default", "MaxMeshSize": float(args["max_h"])}},
        "EQSMode": False,
        "FEMOrder": int(args.get("order", 2)),
        "StimulationSignal": {"Type": "Multisine", "ListOfFrequencies": [130.0]},
        "Solver": {"Type": "CG", "Preconditioner": "local" if floating else "bddc",
                   "PreconditionerKwargs": {}, "MaximumSteps": 10000,
                   "RelativeTolerance": float(args.get("tolerance", 1e-8))},
        "ComputeImpedance": True,
        "ActivationThresholdVTA[V-per-m]": 200.0,
        "OutputPath": os.path.join(workdir, "Results"),
        "StimulationFolder": workdir,
        "FailFlag": "bench",
    }
    # Its log (meshing, assembly, CG steps) goes to stderr, which the
    # benchmark keeps in build/ for a look when something stalls.
    import logging
    set_logger(level=logging.INFO)
    started = time.monotonic()
    main_run(settings)
    seconds = time.monotonic() - started
    results = settings["OutputPath"]
    with open(os.path.join(results, "VCM_report.json")) as f:
        report = json.load(f)
    import csv
    with open(os.path.join(results, "impedance.csv")) as f:
        rows = list(csv.DictReader(f))
    real = float(rows[0]["real"])
    imag = float(rows[0]["imag"])
    print(json.dumps({"impedance": float(np.hypot(real, imag)), "impedance_real": real,
                      "vta": float(report.get("VTA_volume_mm3", float("nan"))),
                      "dof": int(report["DOF"]), "elements": int(report["Elements"]),
                      "seconds": seconds, "timings": report.get("Timings", {}),
                      "version": getattr(ossdbs, "__version__", None)}))


if __name__ == "__main__":
    main()
