# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""`./dbsplan register MRI CT -o ct_to_mri.json`: the command's work.

Reads both images, registers the CT to the MRI (dbsplan.registration), and
optionally the frame's localiser rods in the CT to a frame geometry; writes
the result file (JSON, atomic) and the registration_check picture
(dbsplan.views.registration). The result file's ``ct_to_mri`` is the case's
own key and convention (CT world mm -> MRI world mm); a case may name the
file instead of copying the matrix (Documentation/CaseFile.md).
"""
import os
from pathlib import Path
from typing import Dict, Optional

import numpy as np

from . import imageio
from .errors import DBSPlanError
from .frame import leksell_from_frame_mm, load_geometry
from .registration import (RegistrationError, matrix_list, register_frame, register_images,
                           write_result)
from .views.registration import bone_overlay


def _centre(image) -> np.ndarray:
    dims = np.array(image.GetDimensions())
    return (imageio.voxel_to_world(image) @ np.append(0.5 * (dims - 1), 1.0))[:3]


def run_register(mri_path, ct_path, output, picture: Optional[str] = None,
                 frame: Optional[str] = None, options: Dict = None, quiet: bool = False) -> Dict:
    output = Path(output)
    if not str(output).endswith(".json"):
        raise RegistrationError(f"'{output}': the result file must end in .json")
    for source in (mri_path, ct_path):
        if output.exists() and os.path.samefile(output, source):
            raise RegistrationError(f"'{output}': would overwrite the input {source}")
    picture = Path(picture) if picture else output.with_name("registration_check.png")
    mri = imageio.read_image(mri_path)
    ct = imageio.read_image(ct_path)
    try:
        result = register_images(mri, ct, **(options or {}))
    except DBSPlanError as error:
        raise RegistrationError(f"{ct_path} -> {mri_path}: {error}") from None
    out = {
        "ct_to_mri": matrix_list(result.ct_to_mri),
        "method": "rigid, Mattes mutual information, multi-resolution (vtkDBSRigidRegistration, ITK)",
        "metric": float(result.metric),
        "metric_name": "Mattes mutual information, negated (lower is better)",
        "iterations": int(result.iterations),
        "seconds": round(float(result.seconds), 3),
        "stop_condition": result.stop_condition,
        "initial_ct_to_mri": matrix_list(result.initial_ct_to_mri),
        "mri": str(mri_path),
        "ct": str(ct_path),
        "registration_check": str(picture),
    }
    if frame:
        geometry = load_geometry(frame)
        try:
            fr = register_frame(ct, geometry)
        except DBSPlanError as error:
            raise RegistrationError(f"{ct_path}: frame {geometry.name!r}: {error}") from None
        mri_centre_in_frame = (fr.ct_to_frame @ np.linalg.inv(result.ct_to_mri)
                               @ np.append(_centre(mri), 1.0))[:3]
        out["ct_to_frame"] = matrix_list(fr.ct_to_frame)
        out["frame"] = {
            "geometry": geometry.name,
            "file": str(geometry.path),
            "rods_found": len(fr.rods),
            "fre_rms_mm": round(fr.fre_rms_mm, 4),
            "rotation_deg": round(fr.rotation_deg, 4),
            "fiducials": fr.fiducials,
            "affine_ct_to_frame": matrix_list(fr.affine_ct_to_frame) if fr.affine_ct_to_frame is not None else None,
            "mri_centre_leksell": [round(float(v), 3) for v in leksell_from_frame_mm(mri_centre_in_frame)],
        }
    bone_overlay(mri, result.ct_in_mri, _centre(mri), picture)
    write_result(out, output)
    if not quiet:
        print(f"dbsplan: CT -> MRI registered in {result.seconds:.1f} s, {result.iterations} iterations, "
              f"metric {result.metric:.4f} ({result.stop_condition.splitlines()[0] if result.stop_condition else ''})")
        if frame:
            print(f"  frame {out['frame']['geometry']}: {out['frame']['rods_found']} rods, "
                  f"FRE {out['frame']['fre_rms_mm']:.3f} mm RMS")
        print(f"  result: {output}\n  check: {picture}")
    return out
