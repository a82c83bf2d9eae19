# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The field on one patient mesh: the brain and every lead meshed together
(vtkDBSTetraMesher over the lead labels, the `mesh` output's mesh), the
brain surface grounded, conductivity per cell from the tissue map (or the
homogeneous tissue) with each lead's encapsulation layer, one solve for all
leads' contacts together (Documentation/Tissues.md, "One patient mesh").

With ``field.ground: "brain_surface"`` the pipeline meshes once (its `mesh`
stage, with :func:`criteria`) and both the `mesh` and the `field` outputs use
that mesh; :func:`solve` turns it into one dbsplan.field.LeadField per lead
with an active contact, all sharing the one solution (dbsplan.field.resample
adds a shared solution once). With field.error_estimate the brain is meshed
twice more, coarser (:func:`solve_with_estimate`), for the error bars only.
"""
import time
from typing import Dict, List, Optional, Sequence

import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy

from . import field, meshing, tissuemap
from .case import FieldOptions
from .errors import ErrorCatcher, FieldError, MeshingError, last_line
from .superposition import activated_volume, cell_volumes_and_centres, corner_fields
from .tissues import conductivities
from .vtkDBSCore import vtkDBSLead, vtkDBSLeadGeometry
from .vtkDBSField import vtkDBSFieldSolver

#: The brain's label in the lead labels (vtkDBSLeadVoxelizer over the brain mask).
BRAIN = vtkDBSLeadGeometry.BrainLabel


#: vtkDBSTetraMesher properties that are sizes (mm): a coarser level of the
#: error estimate multiplies them all, the case's `meshing` keys included.
SIZE_PROPERTIES = ("CellSize", "LeadCellSize", "InsulationCellSize", "EdgeCellSize",
                   "FacetSize", "FacetDistance")


def criteria(options: FieldOptions, meshing: Optional[Dict] = None,
             coarsening: float = 1.0) -> dict:
    """vtkDBSTetraMesher properties of the patient mesh: the field's sizes at
    its accuracy (graded to the contact edges, lead cells, tissue cells up to
    brain_cell_size: dbsplan.field.mesh_criteria) without the sphere's facet
    size (the brain surface takes the mesher's facet criteria), then the
    case's `meshing` keys, which win. `coarsening` multiplies every size
    (the case's too): the coarser levels of the error estimate."""
    sizes = field.mesh_criteria(options, coarsening * field.ACCURACY_SCALES[options.accuracy])
    sizes.pop("FacetSize", None)
    keys = {key: value * coarsening if key in SIZE_PROPERTIES else value
            for key, value in (meshing or {}).items()}
    return {**sizes, **keys}


def geometries(leads: Sequence) -> List:
    """vtkDBSLeadGeometry of each lead with the mesher's label bases (the
    first lead from FirstLeadLabel, each next one after the last label of
    the one before)."""
    out, base = [], vtkDBSLeadGeometry.FirstLeadLabel
    for lead in leads:
        geometry = vtkDBSLeadGeometry()
        if not geometry.Build(lead, base):
            raise FieldError(lead.GetValidationMessage())
        out.append(geometry)
        base = geometry.GetLastLabel() + 1
    return out


def check_contacts_in_brain(leads: Sequence, brain) -> None:
    """FieldError for an active contact whose surface is partly outside the
    brain of the patient mesh (`brain`: the lead labels' tissue as a
    TissueMap): on this mesh that part would lie on the grounded brain
    surface or outside the domain, a wrong number, never a silent one."""
    for lead in leads:
        for k in range(lead.GetNumberOfContacts()):
            if lead.GetContactState(k) == vtkDBSLead.Off:
                continue
            outside = tissuemap.contact_outside_fraction(lead, k, brain)
            if outside > 0:
                raise FieldError(
                    f"lead '{lead.GetName()}' contact {k}: {100 * outside:.0f} % of its surface "
                    "lies outside the brain of the patient mesh, whose surface is grounded "
                    "(field.ground 'brain_surface'): move the lead, or ground a sphere around "
                    "the contacts (field.ground 'sphere')")


def brain_map(lead_labels) -> "tissuemap.TissueMap":
    """The brain of the lead labels (label 1 and the leads' voxels, which lie
    inside it) as a one-tissue map sampled at the nearest voxel."""
    values = np.unique(vtk_to_numpy(lead_labels.GetPointData().GetScalars()))
    return tissuemap.from_label_map(lead_labels, {int(v): "brain" for v in values if v > 0})


def conductivity(mesh, leads: Sequence, options: FieldOptions, table: Dict[str, float],
                 tissue=None) -> np.ndarray:
    """σ for the solver's cell array: the tissue map's at each cell's
    quadrature points (cells x 4, options.outside_tissue where it has no
    tissue; its contact check per lead) or the homogeneous options.tissue
    per cell, then each lead's encapsulation layer (dbsplan.tissuemap; the
    same rules as a lead's own mesh, tissuemap.lead_conductivity)."""
    if tissue is not None:
        for lead in leads:
            tissuemap.check_contacts_in_tissue(lead, tissue)
        sigma = tissuemap.quadrature_conductivity(mesh, tissue, table,
                                                  table[options.outside_tissue])
    else:
        sigma = np.full(mesh.GetNumberOfCells(), table[options.tissue])
    for lead in leads:
        sigma = tissuemap.encapsulated(mesh, lead, options, table, sigma)
    return sigma


def nearest_lead(centres: np.ndarray, leads: Sequence) -> np.ndarray:
    """Index of the lead whose axis segment (target to entry) is nearest to
    each point: each lead's VTA is the part of the activated volume nearest
    to it."""
    distances = []
    for lead in leads:
        a, b = np.asarray(lead.GetTarget(), float), np.asarray(lead.GetEntry(), float)
        d = b - a
        s = np.clip((centres - a) @ d / (d @ d), 0.0, 1.0)
        distances.append(np.linalg.norm(centres - (a + s[:, None] * d), axis=1))
    return np.argmin(np.stack(distances), axis=0)


def solve(leads: Sequence, mesh, options: FieldOptions = None, tissue=None, lead_labels=None,
          progress=None, mesh_seconds: float = 0.0,
          coarsening: float = 1.0) -> List["field.LeadField"]:
    """One solve of every lead's contacts on the patient mesh `mesh` (the
    mesher's output over the lead labels, leads in the same order), its
    outer surface (the brain's) at 0 V. `lead_labels` (the image that was
    meshed) checks that the active contacts lie inside the brain. Returns
    one LeadField per lead with an active contact; all hold the same
    solution (`mesh`, `solver`) and each its share of the VTA (the cells
    nearest to its axis). `coarsening`: the mesh's sizes over the accuracy's
    (recorded in the level)."""
    options = options or FieldOptions()
    table = conductivities(options.conductivity)
    if options.tissues == "patient" and tissue is None:
        raise FieldError("field.tissues 'patient' needs the tissue map (the 'tissues' stage)")
    if lead_labels is not None:
        check_contacts_in_brain(leads, brain_map(lead_labels))
    geometry = geometries(leads)
    for lead, g in zip(leads, geometry):
        mesh = field.segment_cores_to_insulation(mesh, lead, g)
    solver = vtkDBSFieldSolver()
    solver.SetOrder(options.order)
    solver.SetLinearSolver(field.LINEAR_SOLVERS[options.linear_solver])
    solver.SetVTAThreshold(options.vta_threshold)
    solver.GroundOuterBoundaryOn()
    patient = tissue if options.tissues == "patient" else None
    if patient is not None or options.encapsulation_thickness > 0:
        mesh = tissuemap.with_cell_conductivity(
            mesh, conductivity(mesh, leads, options, table, patient))
        solver.SetCellConductivityArrayName(tissuemap.CELL_ARRAY)
    else:
        solver.SetLabelConductivity(BRAIN, table[options.tissue])
    solver.SetInputData(mesh)
    for lead, g in zip(leads, geometry):
        solver.SetLabelConductivity(g.GetLabel(-1), table["insulation"])
        for k in range(lead.GetNumberOfContacts()):
            state = lead.GetContactState(k)
            if state == vtkDBSLead.Off:
                if options.inactive == "floating":
                    solver.SetLabelFloating(g.GetLabel(k))
                else:
                    solver.SetLabelConductivity(g.GetLabel(k), 0.0)
            elif lead.GetContactUnit(k) == vtkDBSLead.Volt:
                solver.SetLabelPotential(g.GetLabel(k), lead.GetContactAmplitude(k))
            else:
                solver.SetLabelCurrent(g.GetLabel(k), 1e-3 * lead.GetContactAmplitude(k))
    catcher = ErrorCatcher(solver)
    if progress:
        progress.watch(solver)
    started = time.monotonic()
    solver.Update()
    if catcher.messages:
        raise FieldError(f"patient mesh: {last_line(catcher.messages)}")
    output = solver.GetOutput()
    solve_seconds = solver.GetAssemblySeconds() + solver.GetSolveSeconds() or \
        time.monotonic() - started
    volumes, centres = cell_volumes_and_centres(output)
    owner = nearest_lead(centres, leads)
    corners = corner_fields(output)
    names = {vtkDBSLead.Cathode: "cathode", vtkDBSLead.Anode: "anode"}
    results = []
    for i, (lead, g) in enumerate(zip(leads, geometry)):
        active = [k for k in range(lead.GetNumberOfContacts())
                  if lead.GetContactState(k) != vtkDBSLead.Off]
        if not active:
            continue
        contacts = [field.ContactResult(k, names.get(lead.GetContactState(k), "on"),
                                        solver.GetContactPotential(g.GetLabel(k)),
                                        solver.GetContactCurrent(g.GetLabel(k)),
                                        solver.GetContactImpedance(g.GetLabel(k)))
                    for k in active]
        mine = owner == i
        vta = activated_volume(corners[mine], volumes[mine], options.vta_threshold,
                               solver.GetVTASubdivision())
        level = dict(scale=coarsening * field.ACCURACY_SCALES[options.accuracy],
                     cells=output.GetNumberOfCells(),
                     unknowns=solver.GetNumberOfUnknowns(), mesh_seconds=mesh_seconds,
                     solve_seconds=solve_seconds,
                     impedance={c.index: c.impedance_ohm for c in contacts}, vta_mm3=vta)
        results.append(field.LeadField(
            lead.GetName(), contacts, vta, solver.GetNumberOfUnknowns(),
            output.GetNumberOfCells(), solver.GetNumberOfIterations(), solver.GetResidual(),
            mesh_seconds, solve_seconds, tuple(field.active_centre(lead)), output, solver,
            scale=level["scale"], levels=[level]))
    return results


def solve_with_estimate(leads: Sequence, mesh, lead_labels, options: FieldOptions,
                        meshing_keys: Optional[Dict] = None, tissue=None, progress=None,
                        mesh_seconds: float = 0.0) -> List["field.LeadField"]:
    """:func:`solve` on the patient mesh `mesh` (the `mesh` output's); with
    options.error_estimate also on two coarser meshes of `lead_labels`
    (every size times RATIO^2 and RATIO: :func:`criteria`), which give each
    lead's impedances and VTA their error estimates (dbsplan.field.richardson).
    The coarser meshes are only for the estimate: the finest is the one
    shown and written."""
    finest = solve(leads, mesh, options, tissue, lead_labels, progress, mesh_seconds)
    if not options.error_estimate:
        return finest
    coarser = []
    for k in (2, 1):
        started = time.monotonic()
        m = meshing.mesher(lead_labels, leads, criteria(options, meshing_keys, field.RATIO ** k))
        try:
            grid, _ = meshing.run_mesher(m, progress)
        except MeshingError as error:
            raise FieldError(f"patient mesh of the error estimate (sizes x "
                             f"{field.RATIO ** k:.3g}): {error}") from None
        coarser.append(solve(leads, grid, options, tissue, None, progress,
                             time.monotonic() - started, coarsening=field.RATIO ** k))
    return [field.with_error_estimate(list(levels)) for levels in zip(*coarser, finest)]
