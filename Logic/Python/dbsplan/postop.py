# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""`dbsplan reconstruct`: the implanted leads of a post-operative CT as
case-file leads, and (with the case) their comparison with the plan.

Writes LEADS.json (``{"leads": [...]}``, pasteable into a case's ``leads``)
and, with a case, ``reconstruction.md`` (the "Lead reconstruction" section
in report.md's style) and ``reconstruction.png`` beside it. Inputs are never
overwritten; every file is written atomically.
"""
import json
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional

import numpy as np

from . import imageio
from .case import load_case
from .errors import ReconstructionError
from .files import write_text
from .reconstruction import (Comparison, Reconstruction, compare, lead_entries, reconstruct,
                             report_section, write_leads)
from .views.reconstruction import comparison_picture


@dataclass
class PostOpResult:
    reconstruction: Reconstruction
    entries: List[dict]
    comparisons: List[Comparison]
    outputs: List[Path]


def read_matrix(path) -> np.ndarray:
    """A CT->MRI matrix file: a JSON 4 x 4 array, or an object whose
    ``ct_to_mri`` (or ``inputs.ct_to_mri``) is one — a case file works."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise ReconstructionError(f"{path}: cannot read the CT->MRI matrix ({error})") from None
    if isinstance(data, dict):
        data = data.get("ct_to_mri", data.get("inputs", {}).get("ct_to_mri"))
    if data is None:
        raise ReconstructionError(f"{path}: no ct_to_mri matrix in the file")
    return np.asarray(data, dtype=float)


def run(ct_path, output, case_path=None, model: Optional[str] = None,
        matrix_path=None, series=None) -> PostOpResult:
    output = Path(output)
    inputs = {Path(ct_path).resolve()} | ({Path(case_path).resolve()} if case_path else set())
    if output.suffix.lower() != ".json":
        raise ReconstructionError(f"'{output}': the leads file must end in .json")
    if output.resolve() in inputs:
        raise ReconstructionError(f"'{output}': refusing to overwrite an input")
    case = load_case(case_path) if case_path else None
    matrix = read_matrix(matrix_path) if matrix_path else None
    ct = imageio.read_image(ct_path, series=series)  # a file, or a DICOM folder's series
    try:
        recon = reconstruct(ct, model=model, ct_to_mri=matrix)
    except ReconstructionError as error:
        raise ReconstructionError(f"{ct_path}: {error}") from None
    planned = case.leads if case else []
    entries = lead_entries(recon, planned)
    output.parent.mkdir(parents=True, exist_ok=True)
    write_leads(entries, output)
    outputs = [output]
    comparisons = compare(recon.leads, [e["name"] for e in entries], planned) if planned else []
    if case is not None:
        picture = output.parent / "reconstruction.png"
        comparison_picture(planned, entries, picture)
        section = report_section(recon, entries, comparisons, picture.name)
        report = write_text(f"# DBSPlan lead reconstruction: {case.name}\n\n- Post-operative CT: "
                            f"`{ct_path}`" + (f" (series {series})" if series is not None else "")
                            + f"\n- Case: `{case_path}`\n- Leads file: `{output.name}`\n\n"
                            + section, output.parent / "reconstruction.md")
        outputs += [picture, report]
    return PostOpResult(recon, entries, comparisons, outputs)
