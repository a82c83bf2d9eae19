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

from ossdbs_common import contacts_3389, electrode_3389, run, sphere_settings


def main():
    args = json.loads(sys.argv[1])
    import nibabel
    import numpy as np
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

    floating = args["inactive"] == "floating"
    contacts = contacts_3389(float(args["contact_h"]), 1, -1.0, floating)
    electrode = electrode_3389((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), contacts)
    settings = sphere_settings({**args, "centre": centre, "radius": radius}, workdir, electrode,
                               mri, {name: 0.2 for name in MATERIALS},
                               "local" if floating else "bddc", 200.0)
    print(json.dumps(run(settings)))


if __name__ == "__main__":
    main()
