# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Stimulation settings of one lead position without a new solve: the field is
linear in the contacts' potentials, so one unit solve per active contact on
the lead's mesh gives every amplitude and every voltage/current mix of that
contact set.

A :class:`LeadBasis` holds, for a lead, its active contacts S, its field
mesh (the one :func:`dbsplan.field.mesh_lead` builds: the grounded sphere
around S) and for each k in S the solution u_k with contact k at 1 V, the
other contacts of S at 0 V and the inactive contacts floating or insulating as
the case says (vtkDBSFieldSolver, exactly the batch solve's problem). From it:

- the conductance matrix G (S): G[i, k] = current into contact i of u_k;
- for a setting with voltages V_v on some contacts and currents I_c on the
  others, V_c = G_cc^-1 (I_c - G_cv V_v), I = G V;
- E = sum_k V_k E_k in every cell, |E|, the VTA (volume of the cells with
  |E| >= threshold: the solver's own rule) and impedances V_k / I_k.

This is the batch solve's answer to the linear solver's tolerance (a test
checks it against a direct solve of the same mesh), for any tissue
conductivities: it is the same linear system. It does not cover moving the
lead or changing which contacts are active (another mesh).
"""
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy

from . import __version__
from . import field as fieldmodel
from .case import FieldOptions, Lead
from .errors import ErrorCatcher, FieldError, last_line
from .files import atomic
from .leads import vtk_lead
from .tissues import conductivities
from .vtkDBSCore import vtkDBSLeadGeometry
from .vtkDBSField import vtkDBSFieldSolver


def basis_key(lead: Lead, options: FieldOptions) -> str:
    """What a lead's unit solutions depend on: its geometry, which contacts
    are active, the field options and the conductivity table's contents."""
    active = sorted(c.index for c in lead.contacts if c.state != "off")
    settings = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(options).items()}
    settings["conductivity"] = conductivities(options.conductivity)
    settings.pop("render_spacing", None)
    text = json.dumps({"dbsplan": __version__, "model": lead.model, "target": lead.target,
                       "entry": lead.entry, "rotation_deg": lead.rotation_deg,
                       "active": active, "options": settings}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cell_volumes_and_centres(mesh) -> (np.ndarray, np.ndarray):
    """Volume (mm^3) and centroid of every tetrahedron of a solver output (its
    first four nodes are the corners for P1 and P2 cells alike)."""
    points = vtk_to_numpy(mesh.GetPoints().GetData()).astype(float)
    cells = mesh.GetCells()
    offsets = vtk_to_numpy(cells.GetOffsetsArray())
    connectivity = vtk_to_numpy(cells.GetConnectivityArray())
    corners = np.stack([connectivity[offsets[:-1] + a] for a in range(4)], axis=1)
    x = points[corners]
    volumes = np.abs(np.einsum("ij,ij->i", x[:, 1] - x[:, 0],
                               np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))) / 6.0
    return volumes, x.mean(axis=1)


@dataclass
class LeadBasis:
    key: str
    lead: str
    contacts: List[int]          #: active contact indices, the order of G and E
    conductance: np.ndarray      #: G, S (len(contacts) squared)
    fields: np.ndarray           #: E_k per cell, V/mm, shape (len(contacts), cells, 3)
    volumes: np.ndarray          #: cell volumes, mm^3
    centres: np.ndarray          #: cell centroids, world mm
    vta_threshold: float
    unknowns: int
    seconds: float

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez(stream, key=self.key, lead=self.lead, contacts=self.contacts,
                         conductance=self.conductance, fields=self.fields.astype(np.float32),
                         volumes=self.volumes, centres=self.centres.astype(np.float32),
                         vta_threshold=self.vta_threshold, unknowns=self.unknowns,
                         seconds=self.seconds)
        return path

    @classmethod
    def load(cls, path, key: Optional[str] = None) -> Optional["LeadBasis"]:
        """The basis stored at `path`, or None when it is missing, unreadable
        or not the one `key` names (a stale or damaged file is recomputed)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                basis = cls(str(data["key"]), str(data["lead"]), [int(k) for k in data["contacts"]],
                            data["conductance"], data["fields"].astype(float), data["volumes"],
                            data["centres"].astype(float), float(data["vta_threshold"]),
                            int(data["unknowns"]), float(data["seconds"]))
        except (OSError, ValueError, KeyError, EOFError):
            return None
        n = len(basis.contacts)
        if (key is not None and basis.key != key) or basis.conductance.shape != (n, n) \
                or basis.fields.shape != (n, len(basis.volumes), 3):
            return None
        return basis


def compute_basis(lead: Lead, options: FieldOptions, progress=None) -> LeadBasis:
    """Meshes the lead as the batch solve does and solves one unit problem
    per active contact on that mesh."""
    started = time.monotonic()
    active = sorted(c.index for c in lead.contacts if c.state != "off")
    if not active:
        raise FieldError(f"lead '{lead.name}': nothing to solve (all contacts off)")
    vlead = vtk_lead(lead)
    mesh, _ = fieldmodel.mesh_lead(vlead, options, progress)
    table = conductivities(options.conductivity)
    geometry = vtkDBSLeadGeometry()
    if not geometry.Build(vlead, fieldmodel.INSULATION):
        raise FieldError(vlead.GetValidationMessage())
    labels = [geometry.GetLabel(k) for k in active]
    conductance = np.zeros((len(active), len(active)))
    fields = []
    unknowns = 0
    volumes = centres = None
    for column, k in enumerate(active):
        solver = vtkDBSFieldSolver()
        catcher = ErrorCatcher(solver)
        solver.SetInputData(mesh)
        solver.SetOrder(options.order)
        solver.SetVTAThreshold(options.vta_threshold)
        fieldmodel.set_conductivities(solver, geometry, table, options, vlead)
        for j, label in zip(active, labels):
            solver.SetLabelPotential(label, 1.0 if j == k else 0.0)
        solver.Update()
        if catcher.messages:
            raise FieldError(f"lead '{lead.name}': unit solve of contact {k}: "
                             f"{last_line(catcher.messages)}")
        conductance[:, column] = [solver.GetContactCurrent(label) for label in labels]
        output = solver.GetOutput()
        fields.append(vtk_to_numpy(output.GetCellData().GetArray("E")).astype(float))
        if volumes is None:
            volumes, centres = cell_volumes_and_centres(output)
        unknowns = solver.GetNumberOfUnknowns()
    # G is symmetric up to the solver's tolerance; symmetrise the rounding away.
    conductance = 0.5 * (conductance + conductance.T)
    return LeadBasis("", lead.name, active, conductance, np.stack(fields), volumes, centres,
                     options.vta_threshold, unknowns, time.monotonic() - started)


@dataclass
class Stimulation:
    """One setting of a lead's active contacts through a basis."""
    potentials: np.ndarray       #: V per active contact
    currents: np.ndarray         #: A into the tissue per active contact
    magnitude: np.ndarray        #: |E| per cell, V/mm
    vta_mm3: float

    def impedances(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.currents != 0, self.potentials / self.currents, np.nan)


def stimulate(basis: LeadBasis, lead: Lead) -> Stimulation:
    """The field of `lead`'s contact settings (V or mA per active contact) from
    the unit solutions of `basis` (which must have the same active contacts)."""
    settings = {c.index: c for c in lead.contacts if c.state != "off"}
    if sorted(settings) != basis.contacts:
        raise FieldError(f"lead '{lead.name}': active contacts {sorted(settings)} are not the "
                         f"basis's {basis.contacts}")
    n = len(basis.contacts)
    volt = np.array([settings[k].unit == "V" for k in basis.contacts])
    amplitude = np.array([settings[k].amplitude * (1.0 if settings[k].unit == "V" else 1e-3)
                          for k in basis.contacts])
    G = basis.conductance
    V = np.where(volt, amplitude, 0.0)
    c = ~volt
    if c.any():
        # Current-controlled contacts: their potentials make I_c what is asked.
        rhs = amplitude[c] - G[np.ix_(c, volt)] @ V[volt]
        V[c] = np.linalg.solve(G[np.ix_(c, c)], rhs)
    currents = G @ V
    e = np.tensordot(V, basis.fields, axes=(0, 0)) if n else np.zeros((len(basis.volumes), 3))
    magnitude = np.linalg.norm(e, axis=1)
    vta = float(basis.volumes[magnitude >= basis.vta_threshold].sum())
    return Stimulation(V, currents, magnitude, vta)


def overlap_mm3(magnitude: np.ndarray, volumes: np.ndarray, centres: np.ndarray,
                threshold: float, structure) -> float:
    """Volume of the VTA's cells whose centroid lies in `structure`, a
    callable mapping world points (n, 3) to booleans."""
    active = magnitude >= threshold
    if not active.any():
        return 0.0
    inside = structure(centres[active])
    return float(volumes[active][inside].sum())
