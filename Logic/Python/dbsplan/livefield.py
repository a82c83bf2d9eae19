# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The live field: any stimulation of a lead as a linear combination of
precomputed unit fields, moved with the lead by its rigid transform.

In homogeneous tissue the potential of a lead with contact potentials
c = (c_1 .. c_N) (ground far away at 0 V) is u = sum_k c_k phi_k, where
phi_k solves the unit problem "contact k at 1 V, every other contact at 0 V,
the grounded sphere at 0 V" (linearity of div(sigma grad u) = 0 with
Dirichlet data). The currents are I = G c with the contacts' conductance
matrix G (G_jk = current out of contact j in unit problem k, siemens;
symmetric). A stimulation with voltage-controlled contacts D, current-
controlled contacts C and floating contacts F (zero net current) has the
unknown potentials c_U (U = C + F) from the small system

    G_UU c_U = I_U - G_UD c_D          (I_F = 0),

so every case of vtkDBSFieldSolver's contact conditions is a combination of
the same N unit fields, exact up to the solver's tolerance (Testing/Python/
test_livefield.py compares it with direct solves). The field is the same
combination of the unit fields E_k = -grad phi_k.

The unit problems are solved once per lead model, tissue conductivity and
mesh settings, in the lead's own frame: a canonical lead (target at the
origin, axis +z) in a grounded sphere around the middle of its contact array,
meshed by vtkDBSTetraMesher (dbsplan.field.mesh_lead) and solved with P2 by
vtkDBSFieldSolver (dbsplan.field.solve_lead). Each phi_k is resampled
(vtkDBSFieldResampler, the quadratic basis) onto a lattice in the lead frame
q = (q1, q2, q3) along (e1, e2, axis) of vtkDBSLead, and E_k is its central
difference (one-sided next to the non-conducting lead body). A lead at
target T with frame R = [e1 e2 axis] maps q to the world point T + R q: a
moved or turned lead is the same lattice under a new 4x4 matrix (no
resampling for drawing; :meth:`LiveField.sample_world` resamples onto a world
grid around the lead only when asked).

The unit fields are cached on disk (:func:`cache_dir`; ``.npz`` files keyed
by a hash of model geometry, conductivity, mesh and lattice settings and
:data:`VERSION`; atomic writes; an unreadable or mismatching file is
recomputed, never trusted).

Limits: exact for homogeneous tissue with floating (not insulating) inactive
contacts; :func:`is_exact_for` says when a case's field is only approximated
by it. The lattice covers ``margin`` mm around the contact array: a VTA
reaching its edge is reported as clipped (:attr:`LiveField.clipped`).
Documentation/LiveField.md has the measured errors.
"""
import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.ndimage import map_coordinates
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkCommonDataModel import vtkImageData

from . import field
from .case import Contact, FieldOptions, Lead
from .errors import ErrorCatcher, FieldError, last_line
from .files import atomic
from .leads import vtk_lead
from .tissues import conductivities
from .vtkDBSCore import vtkDBSLead, vtkDBSLeadGeometry
from .vtkDBSField import vtkDBSFieldResampler

#: Version of the unit-field computation; part of every cache key (bump it
#: when the method changes so old cache files are recomputed). 3: the unit
#: meshes are graded to the contact edges (dbsplan.field.mesh_lead, issue 15).
VERSION = 3
#: Near zone (radius mm, cell size mm) of the unit meshes when the case has none.
LIVE_NEAR = (6.0, 0.5)
#: Potential written outside the conducting mesh on the lattice (the lead
#: body): a sentinel far above any unit potential.
_OUTSIDE = 1.0e6


class LiveFieldError(FieldError):
    """A live-field precomputation or stimulation that cannot be done."""


@dataclass(frozen=True)
class UnitSettings:
    """What the unit fields of one lead model depend on (the cache key)."""
    model: str                       #: catalogue name
    conductivity: float = 0.2        #: S/m of the homogeneous tissue
    lead_cell_size: float = 0.3      #: mm (FieldOptions.lead_cell_size)
    brain_cell_size: float = 2.0     #: mm (FieldOptions.brain_cell_size)
    ground_radius: float = 20.0      #: mm, grounded sphere around the contact array's middle
    near_radius: float = 6.0         #: mm, zone of finer tissue cells around the array's middle
    near_cell_size: float = 0.5      #: mm, tissue cells in that zone
    order: int = 2                   #: Lagrange order of the solves
    spacing: float = 0.2             #: mm, lattice spacing (Documentation/LiveField.md)
    margin: float = 6.0              #: mm of lattice around the contact array

    def check(self) -> None:
        """Raises LiveFieldError naming the first setting out of range."""
        limits = {"conductivity": (1e-6, 1e3), "lead_cell_size": (0.05, 2.0),
                  "brain_cell_size": (0.1, 20.0), "ground_radius": (3.0, 100.0),
                  "order": (1, 2), "spacing": (0.02, 2.0), "margin": (1.0, 50.0),
                  "near_radius": (0.0, 50.0), "near_cell_size": (0.05, 5.0)}
        for name, (low, high) in limits.items():
            value = getattr(self, name)
            if not (np.isfinite(value) and low <= value <= high):
                raise LiveFieldError(f"live field: {name} {value!r} is outside [{low:g}, {high:g}]")
        if self.near_radius >= self.ground_radius:
            raise LiveFieldError(f"live field: near radius {self.near_radius:g} mm must be smaller "
                                 f"than the ground radius {self.ground_radius:g} mm")
        if self.margin >= self.ground_radius:
            raise LiveFieldError(f"live field: margin {self.margin:g} mm must be smaller than "
                                 f"the ground radius {self.ground_radius:g} mm")

    def key(self, model_geometry: dict) -> str:
        text = json.dumps({"version": VERSION, "settings": asdict(self),
                           "geometry": model_geometry}, sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]

    @classmethod
    def for_case(cls, case, model: str, **overrides) -> "UnitSettings":
        """The settings that match a case's field options for `model`;
        `overrides` (field names) replace any of them (e.g. the lattice).
        Without a near zone in the case the unit fields get one (LIVE_NEAR:
        they are solved once per model, so they can afford the finer cells
        around the contacts that the batch solve leaves out by default),
        kept inside the grounded sphere."""
        options = case.field_settings()
        table = conductivities(options.conductivity)
        values = {"model": model, "conductivity": float(table[options.tissue]),
                  "lead_cell_size": options.lead_cell_size,
                  "brain_cell_size": options.brain_cell_size,
                  "ground_radius": options.ground_radius, "order": options.order}
        if options.near_radius > 0:
            values.update(near_radius=options.near_radius, near_cell_size=options.near_cell_size)
        else:
            values.update(near_radius=min(LIVE_NEAR[0], 0.6 * options.ground_radius),
                          near_cell_size=LIVE_NEAR[1])
        values.update(overrides)
        return cls(**values)


def is_exact_for(case) -> tuple:
    """(exact, why): whether the live field is the case's batch field up to
    discretisation. It is not when the inactive contacts insulate (the unit
    fields have them as conductors)."""
    options = case.field_settings()
    if options.inactive != "floating":
        return False, "inactive contacts insulate (the live field floats them)"
    return True, "homogeneous tissue"


def canonical_lead(model: str) -> vtkDBSLead:
    """The lead in its own frame: target at the origin, axis +z, rotation 0."""
    lead = vtkDBSLead()
    lead.SetName("unit")
    catcher = ErrorCatcher(lead)
    if not lead.SetModelName(model):
        raise LiveFieldError(f"live field: {last_line(catcher.messages) or 'unknown model ' + model}")
    lead.SetTarget(0.0, 0.0, 0.0)
    lead.SetEntry(0.0, 0.0, 200.0)
    return lead


def model_geometry(lead: vtkDBSLead) -> dict:
    """The catalogue geometry of a lead's model (part of the cache key)."""
    m = lead.GetModel()
    contacts = [[m.GetContactStart(k), m.GetContactEnd(k), m.GetContactAngleStart(k),
                 m.GetContactAngleExtent(k)] for k in range(m.GetNumberOfContacts())]
    return {"name": m.GetName(), "diameter": m.GetDiameter(), "tip": m.GetTipLength(),
            "tip_shape": str(m.GetTipShape()), "contacts": contacts}


def lead_matrix(lead: vtkDBSLead) -> np.ndarray:
    """4x4 matrix from lead-frame q = (along e1, along e2, along the axis) to world mm."""
    e1, e2, axis = [0.0] * 3, [0.0] * 3, [0.0] * 3
    lead.GetReferenceDirection(e1)
    lead.GetSecondDirection(e2)
    lead.GetAxis(axis)
    matrix = np.eye(4)
    matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = e1, e2, axis
    matrix[:3, 3] = lead.GetTarget()
    return matrix


def _gradient(phi: np.ndarray, valid: np.ndarray, spacing: float) -> np.ndarray:
    """-grad phi on the lattice (3, nz, ny, nx) in q order (q1 = x index):
    central differences, one-sided where a neighbour is outside the
    conducting mesh, 0 where both are."""
    out = np.zeros((3,) + phi.shape, np.float64)
    for component, axis in ((0, 2), (1, 1), (2, 0)):
        forward = np.zeros_like(phi)
        backward = np.zeros_like(phi)
        ok_f = np.zeros(phi.shape, bool)
        ok_b = np.zeros(phi.shape, bool)
        hi = [slice(None)] * 3
        lo = [slice(None)] * 3
        hi[axis], lo[axis] = slice(1, None), slice(None, -1)
        hi, lo = tuple(hi), tuple(lo)
        diff = (phi[hi] - phi[lo]) / spacing
        both = valid[hi] & valid[lo]
        forward[lo] = np.where(both, diff, 0.0)
        ok_f[lo] = both
        backward[hi] = np.where(both, diff, 0.0)
        ok_b[hi] = both
        central = np.where(ok_f & ok_b, 0.5 * (forward + backward),
                           np.where(ok_f, forward, np.where(ok_b, backward, 0.0)))
        out[component] = -np.where(valid, central, 0.0)
    return out


@dataclass
class UnitFields:
    """The unit solutions of one lead model on the lead-frame lattice."""
    settings: UnitSettings
    key: str
    conductance: np.ndarray      #: G (N x N), siemens
    origin: np.ndarray           #: q of lattice point (0, 0, 0), mm
    dims: tuple                  #: (nx, ny, nz): along q1, q2, q3
    potentials: np.ndarray       #: (N, nz, ny, nx) float32, V per V (NaN in the lead body)
    fields: np.ndarray           #: (N, 3, nz, ny, nx) float32, E_k in q components, V/mm per V
    mesh_seconds: float = 0.0
    solve_seconds: float = 0.0
    cells: int = 0
    mesh: object = None          #: the unit mesh (only right after a computation)

    @property
    def number_of_contacts(self) -> int:
        return int(self.conductance.shape[0])

    @property
    def spacing(self) -> float:
        return self.settings.spacing

    # -- computing ----------------------------------------------------------

    @classmethod
    def compute(cls, settings: UnitSettings, progress: Optional[Callable[[float], None]] = None,
                abort: Optional[Callable[[], bool]] = None) -> "UnitFields":
        """Meshes the canonical lead and solves its N unit problems.
        `progress(fraction)` is called along the way; `abort()` returning
        True stops it (LiveFieldError "aborted")."""
        settings.check()
        lead = canonical_lead(settings.model)
        n = lead.GetNumberOfContacts()
        for k in range(n):
            lead.SetContact(k, vtkDBSLead.Cathode, 0.0, vtkDBSLead.Volt)
        options = FieldOptions(order=settings.order, lead_cell_size=settings.lead_cell_size,
                               brain_cell_size=settings.brain_cell_size,
                               ground_radius=settings.ground_radius, inactive="floating",
                               near_radius=settings.near_radius,
                               near_cell_size=settings.near_cell_size)
        watcher = _Watcher(progress, abort, n + 1)
        started = time.monotonic()
        try:
            mesh, _ = field.mesh_lead(lead, options, watcher)
        except FieldError as error:
            raise LiveFieldError(f"live field ({settings.model}): {error}") from None
        watcher.check()
        mesh_seconds = time.monotonic() - started
        lattice = cls._lattice(lead, settings)
        table = cls._table(settings)
        conductance = np.zeros((n, n))
        potentials, fields = [], []
        started = time.monotonic()
        for k in range(n):
            watcher.next_stage()
            for j in range(n):
                lead.SetContact(j, vtkDBSLead.Cathode, 1.0 if j == k else 0.0, vtkDBSLead.Volt)
            try:
                solved = field.solve_lead(lead, FieldOptions(**{**asdict(options),
                                                                "conductivity": table}),
                                          watcher, mesh=mesh)
            except FieldError as error:
                if watcher.aborted:
                    raise LiveFieldError(f"live field ({settings.model}): aborted") from None
                raise LiveFieldError(f"live field ({settings.model}) unit solve {k}: {error}") from None
            watcher.check()
            for contact in solved.contacts:
                conductance[contact.index, k] = contact.current_a
            phi = cls._resample(solved.mesh, lattice)
            valid = phi < 0.5 * _OUTSIDE
            fields.append(_gradient(phi, valid, settings.spacing).astype(np.float32))
            potentials.append(np.where(valid, phi, np.nan).astype(np.float32))
        watcher.done()
        origin = np.array(lattice["origin"])
        return cls(settings, settings.key(model_geometry(lead)), conductance, origin,
                   lattice["dims"], np.stack(potentials), np.stack(fields), mesh_seconds,
                   time.monotonic() - started, mesh.GetNumberOfCells(), mesh)

    @staticmethod
    def _table(settings: UnitSettings) -> Path:
        """A one-tissue conductivity table with the settings' conductivity
        (solve_lead reads tables; written once into the cache folder)."""
        folder = cache_dir() / "tables"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"brain-{settings.conductivity:.9g}.json"
        if not path.is_file():
            with atomic(path) as temporary:
                temporary.write_text(json.dumps({"tissues": {"brain": settings.conductivity,
                                                             "insulation": 0.0}}))
        return path

    @staticmethod
    def _lattice(lead: vtkDBSLead, settings: UnitSettings) -> dict:
        model = lead.GetModel()
        top = max(model.GetContactEnd(k) for k in range(model.GetNumberOfContacts()))
        m, h = settings.margin, settings.spacing
        lows = np.array([-m, -m, -m])
        highs = np.array([m, m, top + m])
        dims = tuple(int(v) for v in np.ceil((highs - lows) / h).astype(int) + 1)
        return {"origin": lows, "dims": dims, "spacing": h, "matrix": lead_matrix(lead)}

    @staticmethod
    def _resample(mesh, lattice, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The potential of a solved mesh at the lattice points placed by
        lattice["matrix"]'s rotation and `offset` (the lead's target; 0 for
        the canonical lead)."""
        grid = vtkImageData()
        grid.SetDimensions(*lattice["dims"])
        # Canonical lead: q -> world is the rotation part of lead_matrix (target at 0).
        rotation = lattice["matrix"][:3, :3]
        grid.SetOrigin(*(rotation @ lattice["origin"] + np.asarray(offset, float)))
        grid.SetDirectionMatrix(*rotation.ravel())
        grid.SetSpacing(*([lattice["spacing"]] * 3))
        resampler = vtkDBSFieldResampler()
        catcher = ErrorCatcher(resampler)
        resampler.SetInputData(grid)
        resampler.SetSourceData(mesh)
        resampler.SetOutsidePotential(_OUTSIDE)
        resampler.Update()
        if catcher.messages:
            raise LiveFieldError(f"live field: resampling: {last_line(catcher.messages)}")
        nx, ny, nz = lattice["dims"]
        values = vtk_to_numpy(resampler.GetPotentialOutput().GetPointData().GetScalars())
        return values.astype(np.float64).reshape(nz, ny, nx)

    # -- the cache ----------------------------------------------------------

    def save(self, path: Path) -> Path:
        """Writes the unit fields as one .npz (atomic)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic(path) as temporary:
            with open(temporary, "wb") as stream:
                np.savez(stream, key=np.array(self.key), settings=np.array(json.dumps(asdict(self.settings))),
                         conductance=self.conductance, origin=self.origin,
                         dims=np.array(self.dims), potentials=self.potentials, fields=self.fields,
                         seconds=np.array([self.mesh_seconds, self.solve_seconds]),
                         cells=np.array(self.cells))
        return path

    @classmethod
    def load(cls, path: Path, settings: UnitSettings, key: str) -> "UnitFields":
        """Reads a cache file; raises LiveFieldError when it is unreadable,
        for other settings or inconsistent."""
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["key"]) != key:
                    raise LiveFieldError(f"{path}: cache key {str(data['key'])} is not {key}")
                conductance = np.array(data["conductance"], float)
                dims = tuple(int(v) for v in data["dims"])
                potentials = np.array(data["potentials"], np.float32)
                fields = np.array(data["fields"], np.float32)
                origin = np.array(data["origin"], float)
                seconds = np.array(data["seconds"], float)
                cells = int(data["cells"])
        except LiveFieldError:
            raise
        except Exception as error:  # any damage: zip, header, missing array
            raise LiveFieldError(f"{path}: unreadable cache file ({type(error).__name__}: {error})") from None
        n = conductance.shape[0] if conductance.ndim == 2 else -1
        shape = (dims[2], dims[1], dims[0])
        if (conductance.shape != (n, n) or potentials.shape != (n,) + shape
                or fields.shape != (n, 3) + shape or not np.all(np.isfinite(conductance))
                or not np.all(np.isfinite(fields))):
            raise LiveFieldError(f"{path}: inconsistent cache file (shapes or values)")
        return cls(settings, key, conductance, origin, dims, potentials, fields,
                   float(seconds[0]), float(seconds[1]), cells)


class _Watcher:
    """Progress over the mesh and N solves, and the abort request, for the
    dbsplan.progress interface (`watch(algorithm)`) that field.* use."""

    def __init__(self, progress, abort, stages):
        self.progress, self.abort, self.stages = progress, abort, stages
        self.stage = 0
        self.aborted = False

    def watch(self, algorithm) -> None:
        def observe(obj, _event):
            if self.abort is not None and self.abort():
                self.aborted = True
                obj.SetAbortExecute(1)
            if self.progress is not None:
                self.progress((self.stage + obj.GetProgress()) / self.stages)
        algorithm.AddObserver("ProgressEvent", observe)

    def next_stage(self) -> None:
        self.stage += 1

    def check(self) -> None:
        if self.aborted or (self.abort is not None and self.abort()):
            self.aborted = True
            raise LiveFieldError("live field: aborted")

    def done(self) -> None:
        if self.progress is not None:
            self.progress(1.0)


def cache_dir() -> Path:
    """Where unit fields are cached: $DBSPLAN_CACHE_DIR, else
    $XDG_CACHE_HOME/dbsplan, else ~/.cache/dbsplan."""
    if os.environ.get("DBSPLAN_CACHE_DIR"):
        return Path(os.environ["DBSPLAN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dbsplan"


def unit_fields(settings: UnitSettings, folder: Optional[Path] = None, progress=None,
                abort=None) -> tuple:
    """(UnitFields, status): from the cache when a valid file exists
    (status "hit"), else computed and cached ("miss", or "corrupt" when a
    damaged file was replaced)."""
    settings.check()
    lead = canonical_lead(settings.model)
    key = settings.key(model_geometry(lead))
    folder = Path(folder) if folder else cache_dir()
    path = folder / f"unitfields-{key}.npz"
    status = "miss"
    if path.is_file():
        try:
            return UnitFields.load(path, settings, key), "hit"
        except LiveFieldError:
            status = "corrupt"
    units = UnitFields.compute(settings, progress, abort)
    try:
        units.save(path)
    except OSError:
        pass  # a read-only cache folder: the session works, the next one recomputes
    return units, status


# ---------------------------------------------------------------------------
# Stimulation -> contact potentials


def contact_potentials(conductance: np.ndarray, modes: Sequence[str],
                       values: Sequence[float]) -> np.ndarray:
    """Contact potentials c (V) for modes per contact: "V" (value volts),
    "mA" (value milliamperes into the tissue) or "floating" (no net current).
    Solves G_UU c_U = I_U - G_UD c_D for the contacts U without a voltage."""
    g = np.asarray(conductance, float)
    n = g.shape[0]
    if len(modes) != n or len(values) != n:
        raise LiveFieldError(f"live field: {len(modes)} contact modes for {n} contacts")
    c = np.zeros(n)
    known = np.array([m == "V" for m in modes])
    for k, m in enumerate(modes):
        if m not in ("V", "mA", "floating"):
            raise LiveFieldError(f"live field: contact {k} mode {m!r} is not V, mA or floating")
    c[known] = np.asarray(values, float)[known]
    unknown = ~known
    if unknown.any():
        currents = np.array([1e-3 * v if m == "mA" else 0.0 for m, v in zip(modes, values)])
        rhs = currents[unknown] - g[np.ix_(unknown, known)] @ c[known]
        c[unknown] = np.linalg.solve(g[np.ix_(unknown, unknown)], rhs)
    return c


def lead_stimulation(lead: vtkDBSLead) -> tuple:
    """(modes, values) of a vtkDBSLead's contacts: active ones in their unit
    (V or mA), the others floating."""
    modes, values = [], []
    for k in range(lead.GetNumberOfContacts()):
        if lead.GetContactState(k) == vtkDBSLead.Off:
            modes.append("floating")
            values.append(0.0)
        else:
            modes.append("V" if lead.GetContactUnit(k) == vtkDBSLead.Volt else "mA")
            values.append(lead.GetContactAmplitude(k))
    return modes, values


# ---------------------------------------------------------------------------
# The live field of one lead


class LiveField:
    """|E| of one vtkDBSLead's stimulation on the lattice of its model's unit
    fields, placed in the world by the lead's frame.

    :meth:`update` recombines after a change of the contacts (one pass over
    N x 3 lattice arrays); the lead's position only changes :meth:`matrix`.
    :attr:`image` is a vtkImageData of |E| on the lattice (axis-aligned, in
    lead-frame mm), updated in place: draw it with :meth:`matrix` as the
    prop's user matrix.
    """

    def __init__(self, units: UnitFields, lead: vtkDBSLead, threshold: float = 0.2):
        if lead.GetNumberOfContacts() != units.number_of_contacts or \
                lead.GetModel().GetName() != units.settings.model:
            raise LiveFieldError(f"lead '{lead.GetName()}': its model is not "
                                 f"{units.settings.model}")
        self.units = units
        self.lead = lead
        self.threshold = float(threshold)
        nx, ny, nz = units.dims
        self.magnitude = np.zeros((nz, ny, nx), np.float32)
        self.potentials = np.zeros(units.number_of_contacts)
        self.image = vtkImageData()
        self.image.SetDimensions(nx, ny, nz)
        self.image.SetSpacing(*([units.spacing] * 3))
        self.image.SetOrigin(*units.origin)
        scalars = numpy_to_vtk(self.magnitude.ravel(), deep=False)
        scalars.SetName("|E|")
        self.image.GetPointData().SetScalars(scalars)
        self._scalars = scalars
        #: 1 at the lattice's tissue points, 0 in the lead body (NaN potentials)
        self._tissue = np.all(np.isfinite(units.potentials), axis=0).astype(np.float32)
        self.vta_mm3 = 0.0
        self.clipped = False
        self.update()

    def set_threshold(self, threshold: float) -> None:
        if not (np.isfinite(threshold) and threshold > 0):
            raise LiveFieldError(f"live field: VTA threshold {threshold!r} must be > 0 V/mm")
        self.threshold = float(threshold)
        self._measure()

    def update(self) -> None:
        """Recombines the unit fields for the lead's contacts now."""
        modes, values = lead_stimulation(self.lead)
        self.potentials = contact_potentials(self.units.conductance, modes, values)
        fields = self.units.fields
        total = np.tensordot(self.potentials.astype(np.float32), fields, axes=(0, 0))
        np.sqrt(np.einsum("i...,i...->...", total, total), out=self.magnitude)
        self._scalars.Modified()
        self.image.Modified()
        self._measure()

    def _measure(self) -> None:
        above = self.magnitude >= self.threshold
        self.vta_mm3 = float(np.count_nonzero(above)) * self.units.spacing ** 3
        self.clipped = bool(above[0].any() or above[-1].any() or above[:, 0].any()
                            or above[:, -1].any() or above[:, :, 0].any() or above[:, :, -1].any())

    @property
    def currents(self) -> np.ndarray:
        """Contact currents (A) of the present stimulation: G c."""
        return self.units.conductance @ self.potentials

    def matrix(self) -> np.ndarray:
        """4x4 lead frame -> world of the lead as it is now."""
        return lead_matrix(self.lead)

    def vtk_matrix(self) -> vtkMatrix4x4:
        out = vtkMatrix4x4()
        out.DeepCopy(self.matrix().ravel())
        return out

    def sample_world(self, points: np.ndarray) -> np.ndarray:
        """|E| of the tissue at world points (M x 3): trilinear on the
        lattice over its tissue points only (the weights of lattice points
        in the lead body, where |E| is 0, left out and the others
        renormalised), 0 inside the lead's solid (vtkDBSLeadGeometry) and
        outside the lattice."""
        m = self.matrix()
        points = np.asarray(points, float)
        q = (points - m[:3, 3]) @ m[:3, :3]
        index = (q - self.units.origin) / self.units.spacing
        top = np.asarray(self.units.dims, float) - 1.0
        outside = np.any((index < -1e-6) | (index > top + 1e-6), axis=1)
        index = np.clip(index, 0.0, top)  # lattice points on the edge, rounding aside
        coordinates = [index[:, 2], index[:, 1], index[:, 0]]
        weight = map_coordinates(self._tissue, coordinates, order=1, mode="nearest")
        values = map_coordinates(self.magnitude, coordinates, order=1, mode="nearest")
        values = np.where(weight > 1e-6, values / np.maximum(weight, 1e-6), 0.0)
        values[outside | self._inside_lead(points, q)] = 0.0
        return values

    def _inside_lead(self, points: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Whether world points (lead-frame q) are inside the lead's solid:
        vtkDBSLeadGeometry.IsInside for the points within its radius of the axis."""
        geometry = vtkDBSLeadGeometry()
        if not geometry.Build(self.lead, vtkDBSLeadGeometry.FirstLeadLabel):
            raise LiveFieldError(f"lead '{self.lead.GetName()}': {self.lead.GetValidationMessage()}")
        inside = np.zeros(len(points), bool)
        near = np.hypot(q[:, 0], q[:, 1]) <= geometry.GetRadius() * (1.0 + 1e-9)
        for i in np.nonzero(near)[0]:
            inside[i] = geometry.IsInside(points[i])
        return inside

    def sample_grid(self, grid: vtkImageData) -> np.ndarray:
        """|E| on the points of a world image grid (its direction matrix
        honoured), in VTK point order."""
        dims = grid.GetDimensions()
        ijk = np.stack(np.meshgrid(*[np.arange(d) for d in dims], indexing="ij"), -1)
        ijk = ijk.transpose(2, 1, 0, 3).reshape(-1, 3).astype(float)
        direction = np.array([grid.GetDirectionMatrix().GetElement(i, j)
                              for i in range(3) for j in range(3)]).reshape(3, 3)
        world = np.asarray(grid.GetOrigin()) + (ijk * np.asarray(grid.GetSpacing())) @ direction.T
        return self.sample_world(world)


# ---------------------------------------------------------------------------
# Work for another process (the planner window keeps its event loop free)


def precompute_worker(settings: dict, folder: str, queue, abort_event) -> None:
    """Computes (or finds) the unit fields of `settings` into the cache
    `folder`, reporting ("progress", fraction), then ("done", status) or
    ("error", message) on `queue`; `abort_event` set stops the mesher or
    solver through AbortExecute."""
    try:
        _, status = unit_fields(UnitSettings(**settings), Path(folder),
                                progress=lambda f: queue.put(("progress", float(f))),
                                abort=abort_event.is_set)
        queue.put(("done", status))
    except Exception as error:  # noqa: BLE001 (reported to the window, one line)
        queue.put(("error", str(error).splitlines()[0] if str(error) else type(error).__name__))


def exact_magnitude(lead: vtkDBSLead, options: FieldOptions, origin, dims, spacing: float,
                    progress=None, abort=None) -> np.ndarray:
    """|E| of a direct solve (dbsplan.field.solve_lead: the lead meshed in
    its own grounded sphere, the case's options) at the points of a
    LiveField's lattice placed on `lead` (nz, ny, nx)."""
    watcher = _Watcher(progress, abort, 1)
    try:
        solved = field.solve_lead(lead, options, watcher)
    except FieldError as error:
        if watcher.aborted:
            raise LiveFieldError("exact field: aborted") from None
        raise
    watcher.check()
    matrix = lead_matrix(lead)
    lattice = {"origin": np.asarray(origin, float), "dims": tuple(dims), "spacing": spacing,
               "matrix": matrix}
    phi = UnitFields._resample(solved.mesh, lattice, offset=matrix[:3, 3])
    e = _gradient(phi, phi < 0.5 * _OUTSIDE, spacing)
    return np.sqrt((e ** 2).sum(axis=0)).astype(np.float32)


def exact_worker(lead_state: dict, options: dict, lattice: dict, output: str, queue,
                 abort_event) -> None:
    """exact_magnitude for a case-file lead object in another process; the
    array goes to the .npy file `output` (atomic), then ("done", output)."""
    try:
        lead = _lead_from_state(lead_state)
        magnitude = exact_magnitude(lead, FieldOptions(**options), lattice["origin"],
                                    lattice["dims"], lattice["spacing"],
                                    lambda f: queue.put(("progress", float(f))),
                                    abort_event.is_set)
        with atomic(Path(output)) as temporary:
            with open(temporary, "wb") as stream:
                np.save(stream, magnitude)
        queue.put(("done", output))
    except Exception as error:  # noqa: BLE001
        queue.put(("error", str(error).splitlines()[0] if str(error) else type(error).__name__))


def _lead_from_state(state: dict) -> vtkDBSLead:
    """A vtkDBSLead from a case-file lead object (dbsplan.planner's lead state)."""
    return vtk_lead(Lead(name=state["name"], model=state["model"], target=list(state["target"]),
                         entry=list(state["entry"]), rotation_deg=state.get("rotation_deg", 0.0),
                         contacts=[Contact(**c) for c in state["contacts"]]))
