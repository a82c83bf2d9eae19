# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""What the OSS-DBS v2 workers of bench_field.py and bench_tissue.py share
(run in the field benchmark's venv, next to them): the 3389's contacts, the
input settings of a 3389 in a grounded sphere with a label map, and one timed
run with its results read back (impedance.csv, VCM_report.json)."""
import csv
import json
import logging
import os
import time

AXES = ("x[mm]", "y[mm]", "z[mm]")


def contacts_3389(h: float, active: int, voltage: float, floating: bool = False) -> list:
    """The four contacts: MaxMeshSize h on the faces, h / 2 on the edges;
    `active` (0-based; OSS-DBS Contact_ID active + 1) at `voltage`, the others
    insulating (OSS-DBS's inactive contacts) or floating."""
    contacts = []
    for k in range(4):
        contact = {"Contact_ID": k + 1, "MaxMeshSize": h, "MaxMeshSizeEdge": 0.5 * h}
        if k == active:
            contact.update({"Active": True, "Voltage[V]": voltage})
        elif floating:
            contact.update({"Floating": True})
        contacts.append(contact)
    return contacts


def electrode_3389(tip, direction, contacts) -> dict:
    return {"Name": "Medtronic3389", "Rotation[Degrees]": 0.0,
            "Direction": dict(zip(AXES, direction)), "TipPosition": dict(zip(AXES, tip)),
            "Contacts": contacts}


def sphere_settings(args: dict, workdir: str, electrode: dict, labels: str,
                    conductivity: dict, preconditioner: str, threshold_v_per_m: float) -> dict:
    """OSS-DBS input: `electrode` in a sphere of radius args["radius"] mm
    around args["centre"] whose surface is grounded (0 V), the
    materials of the label map `labels` with the constant `conductivity` (S/m
    per material, relative permittivity 1: resistive at 130 Hz), netgen's
    global maxh args["max_h"], FEM order args["order"] (2), CG with
    `preconditioner` to args["tolerance"] (1e-8)."""
    from ossdbs.utils.materials import MATERIALS
    radius = float(args["radius"])
    return {
        "BrainRegion": {"Center": dict(zip(AXES, args["centre"])),
                        "Dimension": {axis: 2 * radius for axis in AXES},
                        "Shape": "Sphere"},
        "Electrodes": [electrode],
        "Surfaces": [{"Name": "BrainSurface", "Active": True, "Voltage[V]": 0.0}],
        "MaterialDistribution": {"MRIPath": labels, "MRIMapping": dict(MATERIALS),
                                 "DiffusionTensorActive": False, "WMMasking": False},
        "DielectricModel": {"Type": "Constant", "CustomParameters": {
            name: {"permittivity": 1.0, "conductivity": float(conductivity[name])}
            for name in MATERIALS}},
        "Mesh": {"LoadMesh": False, "SaveMesh": False,
                 "MeshingHypothesis": {"Type": "Default", "MaxMeshSize": float(args["max_h"])}},
        "EQSMode": False,
        "FEMOrder": int(args.get("order", 2)),
        "StimulationSignal": {"Type": "Multisine", "ListOfFrequencies": [130.0]},
        "Solver": {"Type": "CG", "Preconditioner": preconditioner, "PreconditionerKwargs": {},
                   "MaximumSteps": 10000,
                   "RelativeTolerance": float(args.get("tolerance", 1e-8))},
        "ComputeImpedance": True,
        "ActivationThresholdVTA[V-per-m]": threshold_v_per_m,
        "OutputPath": os.path.join(workdir, "Results"),
        "StimulationFolder": workdir,
        "FailFlag": "bench",
    }


def run(settings: dict) -> dict:
    """One timed OSS-DBS run (its log on stderr, which the benches keep) and
    its results: impedance (ohm, |Z| of impedance.csv: V^2 / power) and its
    real part, VTA (mm^3, VCM_report.json), DOF, elements, wall seconds of
    main_run, its own timings and version."""
    import ossdbs
    from ossdbs import set_logger
    from ossdbs.main import main_run
    set_logger(level=logging.INFO)
    started = time.monotonic()
    main_run(settings)
    seconds = time.monotonic() - started
    results = settings["OutputPath"]
    with open(os.path.join(results, "VCM_report.json")) as f:
        report = json.load(f)
    with open(os.path.join(results, "impedance.csv")) as f:
        rows = list(csv.DictReader(f))
    real, imag = float(rows[0]["real"]), float(rows[0]["imag"])
    return {"impedance": (real ** 2 + imag ** 2) ** 0.5, "impedance_real": real,
            "vta": float(report.get("VTA_volume_mm3", float("nan"))),
            "dof": int(report["DOF"]), "elements": int(report["Elements"]),
            "seconds": seconds, "timings": report.get("Timings", {}),
            "version": getattr(ossdbs, "__version__", None)}
