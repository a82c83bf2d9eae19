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
- for a setting with voltages on some contacts and currents on the others,
  the potentials from G (dbsplan.livefield.contact_potentials), I = G V;
- E = sum_k V_k E_k at the corners of every cell (E is affine in a P2 cell,
  so its corner values are the whole field), the VTA by the solver's own
  rule (the volume where |E| >= threshold, by the same recursive
  octasection as the solver, vtkDBSFieldSolver.ActivatedVolumeOfCornerFields)
  and impedances
  V_k / I_k.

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
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy

from . import __version__
from . import field as fieldmodel
from .case import FieldOptions, Lead
from .errors import ErrorCatcher, FieldError, last_line
from .files import atomic
from .leads import vtk_lead
from .livefield import contact_potentials
from .tissues import conductivities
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


def _corners(mesh):
    """Corner coordinates (cells, 4, 3) and connectivity (cells, nodes) of a
    solver output (P1 tetrahedra or VTK_QUADRATIC_TETRA)."""
    points = vtk_to_numpy(mesh.GetPoints().GetData()).astype(float)
    cells = mesh.GetCells()
    offsets = vtk_to_numpy(cells.GetOffsetsArray())
    connectivity = vtk_to_numpy(cells.GetConnectivityArray())
    nodes = int(offsets[1] - offsets[0]) if len(offsets) > 1 else 4
    table = connectivity.reshape(-1, nodes)
    return points[table[:, :4]], table, points


def cell_volumes_and_centres(mesh) -> (np.ndarray, np.ndarray):
    """Volume (mm^3) and centroid of every tetrahedron of a solver output."""
    x, _, _ = _corners(mesh)
    volumes = np.abs(np.einsum("ij,ij->i", x[:, 1] - x[:, 0],
                               np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]))) / 6.0
    return volumes, x.mean(axis=1)


#: VTK_QUADRATIC_TETRA's edge nodes 4-9: the corners each sits between.
_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def corner_fields(mesh) -> np.ndarray:
    """E = -grad V at the 4 corners of every cell of a solver output
    (cells, 4, 3), from its nodal "potential" (P1 or P2 basis, as the
    solver's); zero in cells that do not conduct (conductivity 0, or a
    potential that is not a number)."""
    x, table, _ = _corners(mesh)
    v = vtk_to_numpy(mesh.GetPointData().GetArray("potential")).astype(float)[table]
    sigma = vtk_to_numpy(mesh.GetCellData().GetArray("conductivity"))
    # Barycentric gradients: rows of M^-1, M = [x1-x0, x2-x0, x3-x0] as columns.
    m = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=2)
    ok = np.abs(np.linalg.det(m)) > 0
    inverse = np.zeros_like(m)
    inverse[ok] = np.linalg.inv(m[ok])
    grad = np.concatenate([-inverse.sum(axis=1, keepdims=True), inverse], axis=1)  # (c, 4, 3)
    e = np.zeros((len(x), 4, 3))
    if table.shape[1] == 4:
        e[:] = -np.einsum("ci,cik->ck", v, grad)[:, None, :]
    else:
        for a in range(4):
            g = np.zeros((len(x), 3))
            for i in range(4):  # corners: lambda_i (2 lambda_i - 1)
                g += v[:, i, None] * ((4.0 if i == a else 0.0) - 1.0) * grad[:, i]
            for n, (i, j) in enumerate(_EDGES):  # edges: 4 lambda_i lambda_j
                if a == i:
                    g += 4.0 * v[:, 4 + n, None] * grad[:, j]
                elif a == j:
                    g += 4.0 * v[:, 4 + n, None] * grad[:, i]
            e[:, a] = -g
    bad = ~ok | ~(sigma > 0) | ~np.isfinite(v).all(axis=1)
    e[bad] = 0.0
    return e


def activated_volume(corners: np.ndarray, volumes: np.ndarray, threshold: float,
                     depth: int) -> float:
    """Volume where |E| >= threshold for an affine E per cell given by its
    corner values (cells, 4, 3): vtkDBSFieldSolver's own VTA rule
    (ActivatedVolumeOfCornerFields: recursive octasection to `depth`)."""
    fields = numpy_to_vtk(np.ascontiguousarray(corners.reshape(len(volumes), 12), float), deep=True)
    weights = numpy_to_vtk(np.ascontiguousarray(volumes, float), deep=True)
    volume = vtkDBSFieldSolver.ActivatedVolumeOfCornerFields(fields, weights, threshold, depth)
    if volume < 0:
        raise FieldError(f"VTA of a superposed field: {len(volumes)} cells, threshold "
                         f"{threshold:g}, subdivision {depth}: refused by the solver")
    return volume


@dataclass
class LeadBasis:
    key: str
    lead: str
    contacts: List[int]          #: active contact indices, the order of G and E
    conductance: np.ndarray      #: G, S (len(contacts) squared)
    fields: np.ndarray           #: E_k at the cells' corners, V/mm, (len(contacts), cells, 4, 3)
    volumes: np.ndarray          #: cell volumes, mm^3
    centres: np.ndarray          #: cell centroids, world mm
    vta_threshold: float
    vta_subdivision: int
    unknowns: int
    seconds: float

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic(path) as temporary:
            with open(temporary, "wb") as stream:
                # E in double: the VTA rule compares it with the threshold as the solver does.
                np.savez(stream, key=self.key, lead=self.lead, contacts=self.contacts,
                         conductance=self.conductance, fields=self.fields,
                         volumes=self.volumes, centres=self.centres.astype(np.float32),
                         vta_threshold=self.vta_threshold,
                         vta_subdivision=self.vta_subdivision, unknowns=self.unknowns,
                         seconds=self.seconds)
        return path

    @classmethod
    def load(cls, path, key: Optional[str] = None) -> Optional["LeadBasis"]:
        """The basis stored at `path`, or None when it is missing, unreadable
        or not the one `key` names (a stale or damaged file is recomputed)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                basis = cls(str(data["key"]), str(data["lead"]), [int(k) for k in data["contacts"]],
                            data["conductance"], data["fields"], data["volumes"],
                            data["centres"].astype(float), float(data["vta_threshold"]),
                            int(data["vta_subdivision"]), int(data["unknowns"]),
                            float(data["seconds"]))
        except (OSError, ValueError, KeyError, EOFError):
            return None
        n = len(basis.contacts)
        if (key is not None and basis.key != key) or basis.conductance.shape != (n, n) \
                or basis.fields.shape != (n, len(basis.volumes), 4, 3):
            return None
        return basis


def compute_basis(lead: Lead, options: FieldOptions, progress=None) -> LeadBasis:
    """Meshes the lead as the batch solve does (at the options' accuracy)
    and solves one unit problem per active contact on that mesh, with the
    batch problem's tissue, insulation and inactive contacts
    (dbsplan.field.prepare_solver). Homogeneous or encapsulated tissue only:
    a patient tissue map is a stage of the pipeline."""
    started = time.monotonic()
    active = sorted(c.index for c in lead.contacts if c.state != "off")
    if not active:
        raise FieldError(f"lead '{lead.name}': nothing to solve (all contacts off)")
    if options.tissues == "patient":
        raise FieldError(f"lead '{lead.name}': unit solutions of the patient's tissue are not "
                         "supported (solve each run)")
    vlead = vtk_lead(lead)
    scale = fieldmodel.ACCURACY_SCALES[options.accuracy]
    mesh, _ = fieldmodel.mesh_lead(vlead, options, progress, scale=scale)
    table = conductivities(options.conductivity)
    conductance = np.zeros((len(active), len(active)))
    fields = []
    unknowns = subdivision = 0
    volumes = centres = None
    for column, k in enumerate(active):
        solver, solved_mesh, geometry = fieldmodel.prepare_solver(vlead, mesh, options, table)
        catcher = ErrorCatcher(solver)
        labels = [geometry.GetLabel(j) for j in active]
        for j, label in zip(active, labels):
            solver.SetLabelPotential(label, 1.0 if j == k else 0.0)
        solver.Update()
        if catcher.messages:
            raise FieldError(f"lead '{lead.name}': unit solve of contact {k}: "
                             f"{last_line(catcher.messages)}")
        conductance[:, column] = [solver.GetContactCurrent(label) for label in labels]
        output = solver.GetOutput()
        fields.append(corner_fields(output))
        if volumes is None:
            volumes, centres = cell_volumes_and_centres(output)
        unknowns, subdivision = solver.GetNumberOfUnknowns(), solver.GetVTASubdivision()
    # G is symmetric up to the solver's tolerance; symmetrise the rounding away.
    conductance = 0.5 * (conductance + conductance.T)
    return LeadBasis("", lead.name, active, conductance, np.stack(fields), volumes, centres,
                     options.vta_threshold, subdivision, unknowns, time.monotonic() - started)


@dataclass
class Stimulation:
    """One setting of a lead's active contacts through a basis."""
    potentials: np.ndarray       #: V per active contact
    currents: np.ndarray         #: A into the tissue per active contact
    magnitude: np.ndarray        #: |E| at the cell centroids, V/mm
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
    modes = [settings[k].unit for k in basis.contacts]
    V = contact_potentials(basis.conductance, modes, [settings[k].amplitude for k in basis.contacts])
    currents = basis.conductance @ V
    corners = np.tensordot(V, basis.fields, axes=(0, 0))
    magnitude = np.linalg.norm(corners.mean(axis=1), axis=1)
    vta = activated_volume(corners, basis.volumes, basis.vta_threshold, basis.vta_subdivision)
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
