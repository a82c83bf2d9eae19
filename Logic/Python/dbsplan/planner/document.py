# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The plan the planner window edits, without Qt: the case file's document,
its leads as vtkDBSLead objects (what the views and widgets move), and
saving back.

Saving writes the case's own JSON with the leads (and the VTA threshold) as
the window has them now, every other key as it was read; the result is
validated by :func:`dbsplan.case.validate` before anything is written, and
written atomically (:mod:`dbsplan.files`). Input paths relative to the case
are rewritten when the case is saved into another folder, so the saved case
names the same files.
"""
import copy
import json
import os
from pathlib import Path
from typing import List, Optional

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData

from .. import case as case_module
from ..case import Case, load_case
from ..errors import CaseError
from ..files import write_text
from ..leads import STATES, UNITS, vtk_lead
from ..pipeline import Plan
from ..progress import Progress
from ..vtkDBSCore import vtkDBSLead

STATE_NAMES = {v: k for k, v in STATES.items()}
UNIT_NAMES = {v: k for k, v in UNITS.items()}
#: Keys of "inputs" that name files (relative to the case's folder).
FILE_INPUTS = ("mri", "ct", "reference_labels")


def lead_data(lead: vtkDBSLead) -> dict:
    """A vtkDBSLead as a case-file lead object (only the contacts that are on)."""
    contacts = []
    for k in range(lead.GetNumberOfContacts()):
        state = lead.GetContactState(k)
        if state == vtkDBSLead.Off:
            continue
        contacts.append({"index": k, "state": STATE_NAMES[state],
                         "amplitude": float(lead.GetContactAmplitude(k)),
                         "unit": UNIT_NAMES[lead.GetContactUnit(k)]})
    data = {"name": lead.GetName(), "model": lead.GetModel().GetName(),
            "target": [float(v) for v in lead.GetTarget()],
            "entry": [float(v) for v in lead.GetEntry()]}
    if lead.GetRotation() != 0.0:
        data["rotation_deg"] = float(lead.GetRotation())
    data["contacts"] = contacts
    return data


def lead_state(lead: vtkDBSLead) -> dict:
    """Everything about a lead that the window edits (for undo)."""
    return lead_data(lead)


def apply_state(lead: vtkDBSLead, state: dict) -> None:
    """Sets a vtkDBSLead to a lead_state() (model, trajectory, contacts)."""
    if lead.GetModel() is None or lead.GetModel().GetName() != state["model"]:
        lead.SetModelName(state["model"])
    lead.SetName(state["name"])
    lead.SetTarget(*state["target"])
    lead.SetEntry(*state["entry"])
    lead.SetRotation(state.get("rotation_deg", 0.0))
    on = {c["index"]: c for c in state["contacts"]}
    for k in range(lead.GetNumberOfContacts()):
        c = on.get(k)
        if c is None:
            lead.SetContact(k, vtkDBSLead.Off, 0.0, vtkDBSLead.Volt)
        else:
            lead.SetContact(k, STATES[c["state"]], c["amplitude"], UNITS[c["unit"]])


class PlanDocument:
    """A case being edited: its JSON document, its vtkDBSLead objects, and
    the VTA threshold (the case's field.vta_threshold)."""

    def __init__(self, path):
        self.path = Path(path)
        self.case: Case = load_case(self.path)
        self.data = copy.deepcopy(self.case.raw)
        self.leads: List[vtkDBSLead] = [vtk_lead(lead) for lead in self.case.leads]
        self.visible: List[bool] = [True] * len(self.leads)
        self.vta_threshold = float(self.case.field_settings().vta_threshold)

    # -- the image --------------------------------------------------------

    def load_mri(self) -> vtkImageData:
        """The case's MRI as read or generated (without its preprocessing
        steps: planning looks at the acquired image)."""
        plan = Plan(self.case, self.path.parent, show_progress=False)
        plan.progress = Progress(1, enabled=False)
        return plan.stages["mri"].run()

    # -- leads ------------------------------------------------------------

    def unique_name(self, base: str) -> str:
        names = {lead.GetName() for lead in self.leads}
        if base not in names:
            return base
        i = 2
        while f"{base}_{i}" in names:
            i += 1
        return f"{base}_{i}"

    def new_lead(self, model: str, target, entry) -> vtkDBSLead:
        lead = vtkDBSLead()
        lead.SetName(self.unique_name("lead"))
        if not lead.SetModelName(model):
            raise CaseError("model", f"unknown electrode model '{model}'")
        lead.SetTarget(*target)
        lead.SetEntry(*entry)
        return lead

    def duplicate(self, lead: vtkDBSLead) -> vtkDBSLead:
        state = lead_state(lead)
        state["name"] = self.unique_name(lead.GetName())
        copy_ = vtkDBSLead()
        apply_state(copy_, state)
        return copy_

    # -- saving -------------------------------------------------------------

    def to_data(self, destination: Optional[Path] = None) -> dict:
        """The case document with the leads as they are now; input paths
        made valid from `destination`'s folder (default: the case's own)."""
        data = copy.deepcopy(self.data)
        data["leads"] = [lead_data(lead) for lead in self.leads]
        if self.vta_threshold != self.case.field_settings().vta_threshold or \
                "vta_threshold" in data.get("field", {}):
            data.setdefault("field", {})["vta_threshold"] = self.vta_threshold
        destination = Path(destination) if destination else self.path
        if destination.parent.resolve() != self.path.parent.resolve():
            inputs = data.get("inputs", {})
            for key in FILE_INPUTS:
                if isinstance(inputs.get(key), str) and not Path(inputs[key]).is_absolute():
                    inputs[key] = os.path.relpath(self.path.parent / inputs[key], destination.parent)
            table = data.get("field", {}).get("conductivity")
            if isinstance(table, str) and not Path(table).is_absolute():
                data["field"]["conductivity"] = os.path.relpath(self.path.parent / table,
                                                                destination.parent)
        return data

    def save(self, destination: Optional[Path] = None) -> Path:
        """Validates the plan as a case and writes it (atomically) to
        `destination` (default: the case file it came from). Raises CaseError
        naming the key when the plan is not a valid case."""
        destination = Path(destination) if destination else self.path
        data = self.to_data(destination)
        # Validation first: nothing is written for an invalid plan.
        case_module.validate(json.loads(json.dumps(data)), destination)
        write_text(json.dumps(data, indent=2) + "\n", destination)
        return destination

    # -- geometry helpers ---------------------------------------------------

    def focus_of(self, lead: vtkDBSLead) -> np.ndarray:
        """Where the slices cross a lead: 4 mm up from its tip (its contacts)."""
        target = np.array(lead.GetTarget())
        axis = np.subtract(lead.GetEntry(), target)
        return target + 4.0 * axis / np.linalg.norm(axis)
