# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Leads reconstructed from a post-operative CT, and their comparison with the plan.

:func:`reconstruct` runs vtkDBSLeadReconstruction (Documentation/Reconstruction.md)
on a CT in Hounsfield units and maps its results through an optional
CT->MRI matrix (the case's ``inputs.ct_to_mri`` convention: CT world mm to
MRI world mm, the matrix :func:`dbsplan.pipeline.resample_onto` applies).
:func:`lead_entries` turns them into case-file leads (the schema of
``leads[]`` plus ``tip`` and ``trajectory``), :func:`compare` measures them
against the planned leads, :func:`report_section` writes the markdown
section and :func:`write_leads` writes ``{"leads": [...]}`` atomically.
"""
import json
import math
import time
from dataclasses import dataclass, field
from typing import List, Optional, Sequence

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData

from . import catalogue
from .case import Lead
from .errors import ErrorCatcher, ReconstructionError, last_line
from .files import write_text
from .vtkDBSCore import vtkDBSLead
from .vtkDBSFilters import vtkDBSLeadReconstruction


@dataclass
class FoundLead:
    """One reconstructed lead, world mm (of the MRI when a matrix was given)."""
    model: str
    tip: np.ndarray
    axis: np.ndarray                 #: unit, over the contacts, from the tip outwards
    trajectory: np.ndarray           #: (n, 3), every 1 mm from the tip outwards
    contacts: np.ndarray             #: (contacts, 3) centres on the curve
    rotation_deg: float
    orientation_resolved: bool
    leaves_image: bool
    residual: float
    note: str

    @property
    def length(self) -> float:
        return float(np.sum(np.linalg.norm(np.diff(self.trajectory, axis=0), axis=1)))


@dataclass
class Reconstruction:
    leads: List[FoundLead]
    status: str
    threshold_hu: float
    bone_hu: float
    rejected: List[str] = field(default_factory=list)
    seconds: float = 0.0


def _rotation_in(matrix: np.ndarray, tip, axis, rotation: float, new_tip, new_axis) -> float:
    """The rotation (vtkDBSLead's convention) of a lead after a rigid map:
    the marker direction e1(rotation) is carried by the matrix and measured
    again in the new frame."""
    before = vtkDBSLead()
    before.SetTarget(*tip)
    before.SetEntry(*(np.asarray(tip) + axis))
    before.SetRotation(rotation)
    e1 = [0.0] * 3
    before.GetReferenceDirection(e1)
    moved = matrix[:3, :3] @ np.asarray(e1)
    after = vtkDBSLead()
    after.SetTarget(*new_tip)
    after.SetEntry(*(np.asarray(new_tip) + new_axis))
    f1, f2 = [0.0] * 3, [0.0] * 3
    after.GetReferenceDirection(f1)
    after.GetSecondDirection(f2)
    return math.degrees(math.atan2(float(moved @ f2), float(moved @ f1)))


def check_matrix(matrix) -> np.ndarray:
    """A 4 x 4 rigid CT->MRI matrix as an array (ReconstructionError otherwise)."""
    m = np.asarray(matrix, dtype=float)
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise ReconstructionError(f"ct_to_mri must be a 4 x 4 matrix of numbers, got shape {m.shape}")
    r = m[:3, :3]
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-3) or not np.allclose(m[3], [0, 0, 0, 1]):
        raise ReconstructionError("ct_to_mri must be rigid (an orthonormal rotation and a "
                                  "translation, last row 0 0 0 1)")
    return m


def reconstruct(ct: vtkImageData, model: Optional[str] = None,
                ct_to_mri: Optional[np.ndarray] = None, observer=None) -> Reconstruction:
    """Reconstructs the leads of a post-operative CT in HU. Raises
    ReconstructionError for a CT in other units, an unknown model, or a CT
    in which no lead is found (the message says what the threshold saw)."""
    start = time.perf_counter()
    if model is not None and model not in catalogue.model_names():
        raise ReconstructionError(f"--model '{model}' is not in the catalogue; known: "
                                  f"{', '.join(catalogue.model_names())}")
    matrix = np.eye(4) if ct_to_mri is None else check_matrix(ct_to_mri)
    filt = vtkDBSLeadReconstruction()
    catcher = ErrorCatcher(filt)
    if model:
        filt.SetModelName(model)
    if observer is not None:
        filt.AddObserver("ProgressEvent", observer)
    filt.SetInputData(ct)
    filt.Update()
    if catcher.messages:
        raise ReconstructionError(last_line(catcher.messages))
    if filt.GetNumberOfLeads() == 0:
        rejected = [filt.GetRejectedNote(k) for k in range(filt.GetNumberOfRejected())]
        detail = f" ({'; '.join(rejected)})" if rejected else ""
        raise ReconstructionError(filt.GetStatusMessage() + detail)
    r, t = matrix[:3, :3], matrix[:3, 3]
    leads = []
    for i in range(filt.GetNumberOfLeads()):
        tip, axis = [0.0] * 3, [0.0] * 3
        filt.GetTip(i, tip)
        filt.GetAxis(i, axis)
        poly = filt.GetOutput()
        ids = poly.GetCell(i).GetPointIds()
        trajectory = np.array([poly.GetPoint(ids.GetId(k)) for k in range(ids.GetNumberOfIds())])
        contacts = []
        for k in range(filt.GetNumberOfContacts(i)):
            c = [0.0] * 3
            filt.GetContactCentre(i, k, c)
            contacts.append(c)
        tip = np.array(tip)
        axis = np.array(axis)
        new_tip, new_axis = r @ tip + t, r @ axis
        rotation = filt.GetRotation(i)
        if ct_to_mri is not None:
            rotation = _rotation_in(matrix, tip, axis, rotation, new_tip, new_axis)
        leads.append(FoundLead(
            model=filt.GetLeadModel(i), tip=new_tip, axis=new_axis,
            trajectory=trajectory @ r.T + t, contacts=np.array(contacts) @ r.T + t,
            rotation_deg=float(rotation), orientation_resolved=bool(filt.GetOrientationResolved(i)),
            leaves_image=bool(filt.GetLeavesImage(i)), residual=float(filt.GetModelResidual(i)),
            note=filt.GetLeadNote(i)))
    return Reconstruction(leads=leads, status=filt.GetStatusMessage(),
                          threshold_hu=filt.GetMetalThresholdUsed(), bone_hu=filt.GetBoneLevel(),
                          rejected=[filt.GetRejectedNote(k) for k in range(filt.GetNumberOfRejected())],
                          seconds=time.perf_counter() - start)


# ---- matching and comparison ------------------------------------------------------

def match(found: Sequence[FoundLead], planned: Sequence[Lead]) -> List[Optional[int]]:
    """For each found lead, the index of the planned lead whose target is
    nearest its tip (each planned lead used once, nearest pairs first)."""
    pairs = sorted((float(np.linalg.norm(f.tip - np.asarray(p.target))), i, j)
                   for i, f in enumerate(found) for j, p in enumerate(planned))
    out: List[Optional[int]] = [None] * len(found)
    used = set()
    for _, i, j in pairs:
        if out[i] is None and j not in used:
            out[i] = j
            used.add(j)
    return out


@dataclass
class Comparison:
    found: str
    planned: str
    error_mm: float          #: |tip - planned target|
    radial_mm: float         #: part normal to the planned trajectory
    depth_mm: float          #: along the planned trajectory, + towards the entry (too shallow)
    angle_deg: float         #: between the planned and the actual axis
    nearest_contact: str     #: the contact of the implanted lead now nearest the planned target
    nearest_contact_mm: float
    planned_contact: str     #: the contact the plan placed nearest its target
    active_contacts: str


def _nearest_contact(model_name: str, centres: np.ndarray, point) -> tuple:
    model = catalogue.find_model(model_name)
    d = np.linalg.norm(centres - np.asarray(point), axis=1)
    k = int(np.argmin(d))
    return k, model.contacts[k][0], float(d[k])


def planned_contact_centres(lead: Lead) -> np.ndarray:
    model = catalogue.find_model(lead.model)
    t = np.asarray(lead.target)
    a = np.subtract(lead.entry, lead.target)
    a = a / np.linalg.norm(a)
    return np.array([t + a * (start + 0.5 * length) for _, start, length in model.contacts])


def compare(found: Sequence[FoundLead], names: Sequence[str], planned: Sequence[Lead]) -> List[Comparison]:
    rows = []
    for f, name, j in zip(found, names, match(found, planned)):
        if j is None:
            continue
        p = planned[j]
        target = np.asarray(p.target)
        a = np.subtract(p.entry, p.target)
        a = a / np.linalg.norm(a)
        d = f.tip - target
        depth = float(d @ a)
        radial = float(np.linalg.norm(d - depth * a))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, float(f.axis @ a)))))
        k, contact, dist = _nearest_contact(f.model, f.contacts, target)
        _, planned_name, _ = _nearest_contact(p.model, planned_contact_centres(p), target)
        active = ", ".join(f"{c.index}: {c.state}" for c in p.contacts if c.state != "off") or "none"
        rows.append(Comparison(found=name, planned=p.name, error_mm=float(np.linalg.norm(d)),
                               radial_mm=radial, depth_mm=depth, angle_deg=angle,
                               nearest_contact=contact, nearest_contact_mm=dist,
                               planned_contact=planned_name, active_contacts=active))
    return rows


# ---- case-file leads ------------------------------------------------------------------

def lead_entries(recon: Reconstruction, planned: Sequence[Lead] = ()) -> List[dict]:
    """The reconstructed leads as case-file leads: name, model, target (the
    tip), entry (along the axis over the contacts, as far as the fitted
    trajectory is long), rotation_deg, contacts (the matched planned lead's
    programming, so its field can be solved on the implanted lead), tip and
    trajectory."""
    matched = match(recon.leads, planned) if planned else [None] * len(recon.leads)
    out = []
    for i, (f, j) in enumerate(zip(recon.leads, matched)):
        model = catalogue.find_model(f.model)
        length = max(f.length, model.active_length_mm + 1.0)
        name = f"{planned[j].name}_actual" if j is not None else f"lead{i}"
        contacts = []
        if j is not None and planned[j].model == f.model:
            for c in planned[j].contacts:
                entry = {"index": c.index, "state": c.state}
                if c.state != "off":
                    entry.update({"amplitude": c.amplitude, "unit": c.unit})
                contacts.append(entry)
        out.append({
            "name": name,
            "model": f.model,
            "target": [round(float(v), 3) for v in f.tip],
            "entry": [round(float(v), 3) for v in f.tip + length * f.axis],
            "rotation_deg": round(f.rotation_deg if f.orientation_resolved else 0.0, 2),
            "contacts": contacts,
            "tip": [round(float(v), 3) for v in f.tip],
            "trajectory": [[round(float(v), 3) for v in p] for p in f.trajectory],
        })
    return out


def write_leads(entries: List[dict], path) -> None:
    write_text(json.dumps({"leads": entries}, indent=2) + "\n", path)


def report_section(recon: Reconstruction, entries: List[dict], comparisons: List[Comparison],
                   picture: Optional[str] = None) -> str:
    """The markdown section "Lead reconstruction" (report.md style)."""
    out = ["## Lead reconstruction", "",
           f"vtkDBSLeadReconstruction: {recon.status}; {recon.seconds:.1f} s.", ""]
    rows = []
    for e, f in zip(entries, recon.leads):
        rotation = (f"{f.rotation_deg:.0f}" if f.orientation_resolved
                    else ("not resolved" if catalogue.find_model(f.model).segments_per_ring > 1 else "—"))
        rows.append([e["name"], f.model, f"{f.residual:.3f}", _vec(f.tip), _vec(f.axis, 3),
                     f"{f.length:.1f}", rotation, "yes" if f.leaves_image else "no"])
    out += [_table(["lead", "model", "pattern residual", "tip (mm)", "axis", "trajectory (mm)",
                    "rotation (deg)", "leaves image"], rows), ""]
    out += [f"- {e['name']}: {f.note}" for e, f in zip(entries, recon.leads)] + [""]
    if recon.rejected:
        out += ["Metal that is not a lead:", ""] + [f"- {r}" for r in recon.rejected] + [""]
    if comparisons:
        out += ["Against the plan (error = implanted tip - planned target; depth + = short of "
                "the target, towards the entry; radial: normal to the planned trajectory):", ""]
        out += [_table(["lead", "plan", "error (mm)", "radial (mm)", "depth (mm)", "angle (deg)",
                        "contact nearest the target now", "in the plan", "active contacts"],
                       [[c.found, c.planned, f"{c.error_mm:.2f}", f"{c.radial_mm:.2f}",
                         f"{c.depth_mm:+.2f}", f"{c.angle_deg:.1f}",
                         f"{c.nearest_contact} ({c.nearest_contact_mm:.2f} mm)", c.planned_contact,
                         c.active_contacts] for c in comparisons]), ""]
    if picture:
        out += [f"![planned and implanted leads]({picture})", ""]
    return "\n".join(out)


def _vec(v, digits=2) -> str:
    return "(" + ", ".join(f"{x:.{digits}f}" for x in v) + ")"


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)
