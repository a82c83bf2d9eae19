"""The electric field of a case's leads: a box of tissue around each lead's
active contacts, voxelized (vtkDBSLeadVoxelizer), meshed (vtkDBSVoxelTetraMesher,
until the CGAL mesher exists), solved (vtkDBSFieldSolver) and resampled
(vtkDBSFieldResampler) onto an output grid.

Conductivities come from ``Resources/Conductivity/default.json`` (S/m):
homogeneous brain, non-conducting insulation. Active contacts are
voltage-controlled (unit V) or current-controlled (unit mA); the other
contacts float (or insulate, ``inactive="insulating"``); the box surface is
ground (0 V). Each lead is solved in its own box; with several leads the
potential volumes are added and |E| is the largest of the leads' values
(leads far apart hardly interact).
"""
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np
from vtkmodules.vtkCommonDataModel import vtkImageData

from . import imageio
from .resources import load_json, resource


class FieldError(RuntimeError):
    pass


def conductivities(path=None) -> Dict[str, float]:
    """The conductivity table (tissue name -> S/m)."""
    data = load_json(path or resource("Conductivity", "default.json"))
    table = data["tissues"]
    for name, value in table.items():
        if not isinstance(value, (int, float)) or value < 0 or not np.isfinite(value):
            raise FieldError(f"conductivity of '{name}' is {value!r}; expected a number >= 0 S/m")
    return {k: float(v) for k, v in table.items()}


@dataclass
class ContactResult:
    index: int
    state: str
    potential_v: float
    current_a: float
    impedance_ohm: float


@dataclass
class LeadField:
    lead: str
    contacts: List[ContactResult]
    vta_mm3: float
    unknowns: int
    iterations: int
    residual: float
    solve_seconds: float
    mesh: object = None
    solver: object = None


def _error_catcher(obj):
    from . import imageio
    return imageio._ErrorCatcher(obj)


def solve_lead(lead, sigma: float = None, half_size: float = 6.0, spacing: float = 0.25,
               order: int = 1, inactive: str = "floating", threshold: float = 0.2) -> LeadField:
    """Solves the field of one vtkDBSLead in a cube of half-size `half_size`
    mm around its active contacts (voxel mesh of `spacing` mm). Voxels must be
    smaller than the gap between contacts / sqrt(3) (0.29 mm for a 3389), else
    neighbouring contacts share mesh nodes and the solver refuses them."""
    from .vtkDBSFilters import vtkDBSLeadVoxelizer
    from .vtkDBSField import vtkDBSFieldSolver, vtkDBSVoxelTetraMesher
    from .vtkDBSCore import vtkDBSLead
    if sigma is None:
        sigma = conductivities()["brain"]
    model = lead.GetModel()
    active = [k for k in range(lead.GetNumberOfContacts())
              if lead.GetContactState(k) != vtkDBSLead.Off]
    if not active:
        raise FieldError(f"lead '{lead.GetName()}': nothing to solve (all contacts off)")
    centres = []
    for k in active:
        s = 0.5 * (model.GetContactStart(k) + model.GetContactEnd(k))
        p = [0.0, 0.0, 0.0]
        lead.LeadToWorld([s, 0.0, 0.0], p)
        centres.append(p)
    centre = np.mean(centres, axis=0)
    n = int(np.ceil(2 * half_size / spacing))
    mask = vtkImageData()
    mask.SetDimensions(n, n, n)
    mask.SetSpacing(spacing, spacing, spacing)
    mask.SetOrigin(*(centre - 0.5 * (n - 1) * spacing))
    mask.AllocateScalars(3, 1)  # VTK_UNSIGNED_CHAR
    mask.GetPointData().GetScalars().Fill(1)
    voxelizer = vtkDBSLeadVoxelizer()
    voxelizer.SetInputData(mask)
    voxelizer.AddLead(lead)
    mesher = vtkDBSVoxelTetraMesher()
    mesher.SetInputConnection(voxelizer.GetOutputPort(0))
    solver = vtkDBSFieldSolver()
    catcher = _error_catcher(solver)
    solver.SetInputConnection(mesher.GetOutputPort())
    solver.SetOrder(order)
    solver.SetVTAThreshold(threshold)
    solver.SetLabelConductivity(vtkDBSLeadVoxelizer.Brain, sigma)
    solver.SetLabelConductivity(voxelizer.GetLabel(0, -1), 0.0)
    for k in range(lead.GetNumberOfContacts()):
        label = voxelizer.GetLabel(0, k)
        state = lead.GetContactState(k)
        if state == vtkDBSLead.Off:
            if inactive == "floating":
                solver.SetLabelFloating(label)
            else:
                solver.SetLabelConductivity(label, 0.0)
        elif lead.GetContactUnit(k) == vtkDBSLead.Volt:
            solver.SetLabelPotential(label, lead.GetContactAmplitude(k))
        else:
            solver.SetLabelCurrent(label, 1e-3 * lead.GetContactAmplitude(k))
    solver.Update()
    if catcher.messages:
        raise FieldError(f"lead '{lead.GetName()}': {imageio._last_line(catcher.messages)}")
    names = {vtkDBSLead.Cathode: "cathode", vtkDBSLead.Anode: "anode"}
    contacts = []
    for k in active:
        label = voxelizer.GetLabel(0, k)
        contacts.append(ContactResult(k, names.get(lead.GetContactState(k), "on"),
                                      solver.GetContactPotential(label),
                                      solver.GetContactCurrent(label),
                                      solver.GetContactImpedance(label)))
    mesh = solver.GetOutput()
    return LeadField(lead.GetName(), contacts, solver.GetActivatedVolume(),
                     solver.GetNumberOfUnknowns(), solver.GetNumberOfIterations(),
                     solver.GetResidual(), solver.GetSolveSeconds(), mesh, solver)


def resample(fields: List[LeadField], grid: vtkImageData, threshold: float = 0.2):
    """Potential, |E| and VTA volumes of the solved leads on `grid`."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from .vtkDBSField import vtkDBSFieldResampler
    out = []
    total = None
    for f in fields:
        resampler = vtkDBSFieldResampler()
        resampler.SetInputData(grid)
        resampler.SetSourceData(f.mesh)
        resampler.SetVTAThreshold(threshold)
        resampler.Update()
        images = [resampler.GetOutput(p) for p in range(3)]
        arrays = [vtk_to_numpy(im.GetPointData().GetScalars()) for im in images]
        if total is None:
            total = [a.astype(np.float32).copy() for a in arrays]
            out = images
        else:
            total[0] += arrays[0]
            total[1] = np.maximum(total[1], arrays[1])
            total[2] = np.maximum(total[2], arrays[2])
    results = []
    for image, values, dtype in zip(out, total, (np.float32, np.float32, np.uint8)):
        copy = vtkImageData()
        copy.DeepCopy(image)
        vtk_to_numpy(copy.GetPointData().GetScalars())[:] = values.astype(dtype)
        results.append(copy)
    return results
