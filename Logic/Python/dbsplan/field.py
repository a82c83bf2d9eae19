"""The electric field of a case's leads: for each lead with an active contact,
a sphere of tissue around its active contacts is meshed with the lead as exact
geometry (vtkDBSTetraMesher, DBS::Meshing: CGAL Mesh_3, contact surfaces on
the catalogue's boundaries), solved (vtkDBSFieldSolver) and resampled
(vtkDBSFieldResampler) onto output grids.

DBS::Field does not depend on DBS::Meshing: the solver takes any labelled
tetrahedral mesh (the analytic tests use structured meshes), so this module
chains the two layers.

Conductivities come from a table in ``Resources/Conductivity/``
(:mod:`dbsplan.tissues`; S/m, tissue name -> value; ``default.json``):
homogeneous brain, non-conducting insulation. Active contacts are voltage-controlled (unit V) or
current-controlled (unit mA); the other contacts float (or insulate,
``inactive="insulating"``); the sphere's surface is ground (0 V). Each lead is
solved in its own sphere; with several leads the potential volumes are added
and |E| is the largest of the leads' values (leads far apart hardly interact).

Mesh sizes are graded to the contact edges (vtkDBSTetraMesher's
EdgeCellSize / SizeGrading: s(d) = edge_cell_size + size_grading * d), where
the potential has its r^(1/2) edge singularity, and every size of a level
(edges, grading, lead, tissue, far field) is the options' size times the
level's scale, so that levels differ by a uniform refinement. The
``accuracy`` setting picks the scale (ACCURACY_SCALES); with
``error_estimate`` on, the lead is also solved at two coarser levels (scale
times RATIO and RATIO^2) and the impedance and VTA get an error estimate by
Richardson extrapolation with the observed rate (:func:`richardson`).
"""
import math
import time
from dataclasses import dataclass, field as dataclass_field
from typing import List, Optional, Sequence

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from . import meshing, tissuemap
from .case import FieldOptions
from .errors import ErrorCatcher, FieldError, MeshingError, last_line
from .tissues import conductivities
from .vtkDBSCore import vtkDBSLead, vtkDBSLeadGeometry
from .vtkDBSField import vtkDBSFieldResampler, vtkDBSFieldSolver

#: Label of the tissue in the field domain and of the lead's insulation
#: (vtkDBSLeadGeometry's label layout: 0 outside, 1 brain, then the lead's
#: insulation and contacts).
BRAIN = vtkDBSLeadGeometry.BrainLabel
INSULATION = vtkDBSLeadGeometry.FirstLeadLabel
#: The same tissue within FieldOptions.near_radius of the active contacts: its
#: own label only so that the mesher can give it finer cells (where the VTA
#: surface lies); it has the tissue's conductivity. Above every lead label.
NEAR = 250
#: The case's field.linear_solver -> vtkDBSFieldSolver.SetLinearSolver.
LINEAR_SOLVERS = {"auto": vtkDBSFieldSolver.Automatic,
                  "ic": vtkDBSFieldSolver.IncompleteCholesky,
                  "amg": vtkDBSFieldSolver.AlgebraicMultigrid,
                  "petsc": vtkDBSFieldSolver.PETSc}


#: The case's `field.accuracy` -> the scale of every mesh size (smaller is
#: finer; about scale^-3 the unknowns and the time).
ACCURACY_SCALES = {"draft": 1.41, "standard": 1.0, "fine": 0.71, "reference": 0.5}
#: Size ratio between the levels of the error estimate.
RATIO = math.sqrt(2.0)
#: Roache's safety factor for a three-level estimate with the observed rate.
SAFETY = 1.25
#: The observed rate is capped here: on the 3389 study (scales 2.83 ... 0.5,
#: Documentation/Benchmarks/field.md) the impedance's rate falls from about
#: 2.8 on the coarse levels to about 2 on the finest, so a faster rate seen
#: on coarse levels is pre-asymptotic and would understate the error.
MAX_RATE = 2.0


@dataclass
class Estimate:
    """A quantity on a refinement sequence (coarse to fine, sizes in the
    ratio `ratio`): the finest value, Richardson's limit, the observed rate
    and the error estimate of the finest value (nan when not estimated)."""
    value: float
    limit: float = float("nan")
    rate: float = float("nan")
    error: float = float("nan")
    monotone: bool = False


def richardson(values: Sequence[float], ratio: float = RATIO,
               max_rate: float = MAX_RATE) -> Estimate:
    """Richardson extrapolation of the last three `values` (coarse to fine,
    mesh sizes h*ratio^2, h*ratio, h) with the observed rate
    p = ln(d1 / d2) / ln(ratio) (d1, d2 the successive differences), capped
    at `max_rate`: limit = v2 + d2 / (ratio^p - 1), error = SAFETY * |d2| /
    (ratio^p - 1) (Roache's grid convergence index); `rate` is the observed
    (uncapped) p. When the differences do not shrink
    monotonically (p not observed), the error is SAFETY * max(|d1|, |d2|) /
    (ratio - 1), the estimate for a first-order rate, and the limit is nan.
    Fewer than three values: only the value."""
    v = [float(x) for x in values]
    if not v:
        raise ValueError("richardson needs at least one value")
    if len(v) < 3 or not all(math.isfinite(x) for x in v[-3:]):
        return Estimate(v[-1])
    v0, v1, v2 = v[-3:]
    d1, d2 = v1 - v0, v2 - v1
    if d2 == 0.0:
        return Estimate(v2, v2, float("inf"), 0.0, True)
    if d1 * d2 > 0.0 and abs(d2) < abs(d1):
        p = math.log(d1 / d2) / math.log(ratio)
        factor = ratio ** min(p, max_rate) - 1.0
        return Estimate(v2, v2 + d2 / factor, p, SAFETY * abs(d2) / factor, True)
    return Estimate(v2, float("nan"), float("nan"),
                    SAFETY * max(abs(d1), abs(d2)) / (ratio - 1.0), False)


@dataclass
class ContactResult:
    index: int
    state: str
    potential_v: float
    current_a: float
    impedance_ohm: float
    #: error estimate of impedance_ohm (ohm; nan without `error_estimate`)
    impedance_error_ohm: float = float("nan")


@dataclass
class LeadField:
    lead: str
    contacts: List[ContactResult]
    vta_mm3: float
    unknowns: int
    cells: int
    iterations: int
    residual: float
    mesh_seconds: float
    solve_seconds: float
    centre: tuple = (0.0, 0.0, 0.0)
    mesh: object = None
    solver: object = None
    #: error estimate of vta_mm3 (mm^3; nan without `error_estimate`)
    vta_error_mm3: float = float("nan")
    #: scale of the mesh sizes of the level shown (ACCURACY_SCALES)
    scale: float = 1.0
    #: the levels solved, coarse to fine: scale, cells, unknowns, seconds,
    #: impedance per active contact index, VTA
    levels: list = dataclass_field(default_factory=list)


def active_centre(lead) -> np.ndarray:
    """Mean of the active contacts' centres (on the axis, mid-interval)."""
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
    return np.mean(centres, axis=0)


def domain_image(centre, radius: float, near_radius: float = 0.0) -> vtkImageData:
    """Label image of the grounded tissue sphere: BRAIN inside, NEAR within
    `near_radius` of the centre, 0 outside, on a grid of radius/16 (at most
    1 mm, at most near_radius/4) voxels (the mesher interpolates the spheres
    from it; the lead comes from its exact geometry, not from voxels)."""
    spacing = min(1.0, radius / 16.0, near_radius / 4.0 if near_radius > 0 else 1.0)
    n = int(np.ceil(2 * radius / spacing)) + 3
    idx = (np.arange(n) - 0.5 * (n - 1)) * spacing
    z, y, x = np.meshgrid(idx, idx, idx, indexing="ij")
    r2 = x ** 2 + y ** 2 + z ** 2
    inside = np.where(r2 <= radius ** 2, BRAIN, 0).astype(np.uint8)
    if 0 < near_radius < radius:
        inside[r2 <= near_radius ** 2] = NEAR
    image = vtkImageData()
    image.SetDimensions(n, n, n)
    image.SetSpacing(spacing, spacing, spacing)
    image.SetOrigin(*(np.asarray(centre, float) - 0.5 * (n - 1) * spacing))
    image.GetPointData().SetScalars(numpy_to_vtk(inside.ravel(), deep=True))
    return image


def mesh_criteria(options: FieldOptions, scale: float = 1.0) -> dict:
    """vtkDBSTetraMesher properties of a field mesh at `scale` times the
    options' sizes: graded to the contact edges, every size scaled
    together (edges, grading, lead, tissue, far field)."""
    criteria = {"LeadCellSize": scale * options.lead_cell_size,
                "CellSize": scale * options.brain_cell_size,
                # The grounded sphere's facets as coarse as its cells: a finer
                # sphere (facet distance 0.1 mm) cost 2.5x the mesh time for
                # ~0.1 % of the impedance (1 ohm per mm of radius at 20 mm).
                "FacetSize": scale * options.brain_cell_size,
                # Perturbation and exudation remove slivers; they do not pay
                # in field accuracy (Documentation/Meshing.md, "Optimisers and
                # the field"), and exudation was most of the meshing time.
                "Perturb": options.optimise, "Exude": options.optimise}
    if options.edge_cell_size > 0:
        criteria["EdgeCellSize"] = scale * options.edge_cell_size
        criteria["SizeGrading"] = min(10.0, scale * options.size_grading)
    return criteria


def mesh_lead(lead, options: FieldOptions, progress=None, criteria: Optional[dict] = None,
              scale: float = 1.0):
    """The conforming CGAL mesh of `lead` in its grounded sphere at `scale`
    times the options' sizes; `criteria` (vtkDBSTetraMesher property names)
    are set after them."""
    centre = active_centre(lead)
    m = meshing.mesher(domain_image(centre, options.ground_radius, options.near_radius), [lead],
                       {**mesh_criteria(options, scale), **(criteria or {})})
    if 0 < options.near_radius < options.ground_radius:
        m.SetLabelCellSize(NEAR, scale * max(options.near_cell_size, options.lead_cell_size))
    try:
        grid, _ = meshing.run_mesher(m, progress)
    except MeshingError as error:
        raise FieldError(f"lead '{lead.GetName()}': meshing: {error}") from None
    return grid, centre


def segment_cores_to_insulation(mesh, lead, geometry):
    """A copy of `mesh` in which the cells of directional segments that reach
    within half the lead's radius of its axis are insulation: the segments of
    a ring are wedges that meet on the axis, so they would share nodes there
    (an error of the solver); the metal's inside carries no field, only its
    surface matters."""
    model = lead.GetModel()
    segments = [geometry.GetLabel(k) for k in range(lead.GetNumberOfContacts())
                if model.IsContactSegment(k)]
    if not segments:
        return mesh
    labels = vtk_to_numpy(mesh.GetCellData().GetArray("label")).copy()
    points = vtk_to_numpy(mesh.GetPoints().GetData()).astype(float)
    axis = [0.0, 0.0, 0.0]
    lead.GetAxis(axis)
    rel = points - np.asarray(lead.GetTarget(), float)
    radial = np.linalg.norm(rel - np.outer(rel @ np.asarray(axis), axis), axis=1)
    conn = vtk_to_numpy(mesh.GetCells().GetConnectivityArray()).reshape(-1, 4)
    core = (radial[conn].min(axis=1) < 0.5 * model.GetRadius()) & np.isin(labels, segments)
    if not core.any():
        return mesh
    labels[core] = geometry.GetLabel(-1)
    copy = mesh.NewInstance()
    copy.ShallowCopy(mesh)
    array = numpy_to_vtk(labels, deep=True)
    array.SetName("label")
    copy.GetCellData().AddArray(array)
    return copy


def solve_lead(lead, options: FieldOptions = None, progress=None, mesh=None,
               tissue=None) -> LeadField:
    """Meshes (unless `mesh`, a vtkDBSTetraMesher output of this lead, is
    given) and solves the field of one vtkDBSLead at the options' accuracy;
    with `error_estimate` (and no `mesh` given) also at two coarser levels,
    which give the impedances and the VTA their error estimates. With
    options.tissues "patient" the conductivity per cell comes from `tissue` (a
    dbsplan.tissuemap.TissueMap; Documentation/Tissues.md)."""
    options = options or FieldOptions()
    if options.inactive not in ("floating", "insulating"):
        raise FieldError(f"inactive contacts must be 'floating' or 'insulating', not "
                         f"{options.inactive!r}")
    if options.accuracy not in ACCURACY_SCALES:
        raise FieldError(f"accuracy must be one of {', '.join(ACCURACY_SCALES)}, not "
                         f"{options.accuracy!r}")
    table = conductivities(options.conductivity)
    if table.get(options.tissue, 0.0) <= 0.0:
        raise FieldError(f"tissue '{options.tissue}' is not a conducting tissue of the "
                         "conductivity table")
    scale = ACCURACY_SCALES[options.accuracy]
    if mesh is not None or not options.error_estimate:
        return _solve_level(lead, options, table, scale, progress, mesh, tissue)
    levels = [_solve_level(lead, options, table, scale * RATIO ** k, progress, tissue=tissue)
              for k in (2, 1)]
    return with_error_estimate(levels + [_solve_level(lead, options, table, scale, progress,
                                                      tissue=tissue)])


def with_error_estimate(levels: List[LeadField]) -> LeadField:
    """The finest of one lead's `levels` (coarse to fine, sizes in the ratio
    RATIO) with the error estimates of its impedances and VTA (richardson),
    every level's record and the seconds of all levels: the coarser levels
    are part of the cost of what the user is shown."""
    result = levels[-1]
    for c in result.contacts:
        series = [next(x.impedance_ohm for x in f.contacts if x.index == c.index)
                  for f in levels]
        c.impedance_error_ohm = richardson(series).error
    result.vta_error_mm3 = richardson([f.vta_mm3 for f in levels]).error
    result.levels = [f.levels[0] for f in levels]
    result.mesh_seconds = sum(f.mesh_seconds for f in levels)
    result.solve_seconds = sum(f.solve_seconds for f in levels)
    return result


def prepare_solver(lead, mesh, options: FieldOptions, table: dict, tissue=None):
    """A vtkDBSFieldSolver for `lead`'s field on `mesh` with everything but
    the active contacts' conditions: order, linear solver, VTA threshold, the
    tissue (homogeneous, or per cell from a tissue map and the encapsulation),
    the insulation, the inactive contacts floating or insulating. The one
    description of the batch problem, shared with the unit solves of
    dbsplan.superposition. Returns (solver, mesh as solved, lead geometry)."""
    geometry = vtkDBSLeadGeometry()
    if not geometry.Build(lead, INSULATION):
        raise FieldError(lead.GetValidationMessage())
    mesh = segment_cores_to_insulation(mesh, lead, geometry)
    solver = vtkDBSFieldSolver()
    solver.SetInputData(mesh)
    solver.SetOrder(options.order)
    solver.SetLinearSolver(LINEAR_SOLVERS[options.linear_solver])
    solver.SetVTAThreshold(options.vta_threshold)
    patient = tissue if options.tissues == "patient" else None
    if options.tissues == "patient" and tissue is None:
        raise FieldError("field.tissues 'patient' needs the tissue map (the 'tissues' stage)")
    if patient is not None or options.encapsulation_thickness > 0:
        # Conductivity per tissue cell (tissue map, encapsulation): the solver's cell array.
        mesh = tissuemap.with_cell_conductivity(
            mesh, tissuemap.lead_conductivity(mesh, lead, options, table, patient))
        solver.SetInputData(mesh)
        solver.SetCellConductivityArrayName(tissuemap.CELL_ARRAY)
    else:
        solver.SetLabelConductivity(BRAIN, table[options.tissue])
        solver.SetLabelConductivity(NEAR, table[options.tissue])
    solver.SetLabelConductivity(geometry.GetLabel(-1), table["insulation"])
    for k in range(lead.GetNumberOfContacts()):
        if lead.GetContactState(k) != vtkDBSLead.Off:
            continue
        if options.inactive == "floating":
            solver.SetLabelFloating(geometry.GetLabel(k))
        else:
            solver.SetLabelConductivity(geometry.GetLabel(k), 0.0)
    return solver, mesh, geometry


def _solve_level(lead, options: FieldOptions, table: dict, scale: float, progress=None,
                 mesh=None, tissue=None) -> LeadField:
    """One mesh (unless given) and solve of the lead at `scale`."""
    started = time.monotonic()
    if mesh is None:
        mesh, centre = mesh_lead(lead, options, progress, scale=scale)
    else:
        centre = active_centre(lead)
    mesh_seconds = time.monotonic() - started
    solver, mesh, geometry = prepare_solver(lead, mesh, options, table, tissue)
    catcher = ErrorCatcher(solver)
    if progress:
        progress.watch(solver)
    for k in range(lead.GetNumberOfContacts()):
        label = geometry.GetLabel(k)
        state = lead.GetContactState(k)
        if state == vtkDBSLead.Off:
            continue  # floating or insulating: prepare_solver
        if lead.GetContactUnit(k) == vtkDBSLead.Volt:
            solver.SetLabelPotential(label, lead.GetContactAmplitude(k))
        else:
            solver.SetLabelCurrent(label, 1e-3 * lead.GetContactAmplitude(k))
    solver.Update()
    if catcher.messages:
        raise FieldError(f"lead '{lead.GetName()}': {last_line(catcher.messages)}")
    names = {vtkDBSLead.Cathode: "cathode", vtkDBSLead.Anode: "anode"}
    contacts = []
    for k in range(lead.GetNumberOfContacts()):
        if lead.GetContactState(k) == vtkDBSLead.Off:
            continue
        label = geometry.GetLabel(k)
        contacts.append(ContactResult(k, names.get(lead.GetContactState(k), "on"),
                                      solver.GetContactPotential(label),
                                      solver.GetContactCurrent(label),
                                      solver.GetContactImpedance(label)))
    solve_seconds = solver.GetAssemblySeconds() + solver.GetSolveSeconds()
    level = dict(scale=scale, cells=mesh.GetNumberOfCells(),
                 unknowns=solver.GetNumberOfUnknowns(), mesh_seconds=mesh_seconds,
                 solve_seconds=solve_seconds,
                 impedance={c.index: c.impedance_ohm for c in contacts},
                 vta_mm3=solver.GetActivatedVolume())
    return LeadField(lead.GetName(), contacts, solver.GetActivatedVolume(),
                     solver.GetNumberOfUnknowns(), mesh.GetNumberOfCells(),
                     solver.GetNumberOfIterations(), solver.GetResidual(), mesh_seconds,
                     solve_seconds, tuple(centre), solver.GetOutput(), solver, scale=scale,
                     levels=[level])


def local_grid(fields: List[LeadField], spacing: float, half_size: float = 6.0) -> vtkImageData:
    """An axis-aligned world grid of `spacing` mm over cubes of `half_size`
    around the solved leads' active contacts (the field volume of the fused
    picture: the MRI's voxels are too coarse for a VTA of a few mm^3)."""
    lows = np.min([np.asarray(f.centre) - half_size for f in fields], axis=0)
    highs = np.max([np.asarray(f.centre) + half_size for f in fields], axis=0)
    dims = np.maximum(2, np.ceil((highs - lows) / spacing).astype(int) + 1)
    grid = vtkImageData()
    grid.SetDimensions(*map(int, dims))
    grid.SetSpacing(spacing, spacing, spacing)
    grid.SetOrigin(*lows)
    return grid


def resample(fields: List[LeadField], grid: vtkImageData, threshold: float = 0.2):
    """Potential, |E| and VTA volumes of the solved leads on `grid`."""
    out = []
    total = None
    for i, f in enumerate(fields):
        if any(f.mesh is g.mesh for g in fields[:i]):
            continue  # leads solved together on one mesh (dbsplan.patientfield): one solution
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
