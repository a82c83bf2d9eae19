# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The patient's tissue: CSF / grey / white matter maps and conductivity per
mesh cell (Documentation/Tissues.md).

- :func:`classify`: vtkDBSTissueClassifier on the skull-stripped T1 (labels,
  partial-volume fractions, class statistics);
- :func:`from_label_map`: the same fractions from a label map given in the
  case (``inputs.tissues`` with ``inputs.tissue_labels``);
- :func:`quadrature_conductivity`: σ at each tetrahedron's 4-point
  quadrature points (degree 2) from the fractions sampled there (trilinear,
  or the nearest voxel) and mixed linearly (σ = Σ f_k σ_k, the
  fraction-weighted mean), for the solver's P2 assembly;
  :func:`cell_conductivity` their mean (one σ per cell);
- :func:`thin_layer_conductivity`: an encapsulation layer thinner than the
  cells, as the series (harmonic) mix of layer and tissue over each cell's
  extent normal to the lead surface;
- :func:`lead_surface_distance`: the distance of points from a lead's
  surface (its cylinder with a hemispherical tip).
"""
from dataclasses import dataclass
from typing import Dict, List

import numpy as np
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from .errors import ErrorCatcher, FieldError, last_line
from .imageio import voxel_to_world
from .vtkDBSCore import vtkDBSLead
from .vtkDBSFilters import vtkDBSTissueClassifier

#: The classes in the order of the fraction components, and their names in
#: the conductivity tables (Resources/Conductivity/*.json).
CLASSES = ("csf", "grey_matter", "white_matter")
#: TissueMap.interpolation values (sample_fractions).
INTERPOLATIONS = ("linear", "nearest")


@dataclass
class TissueMap:
    labels: vtkImageData       #: uchar 0 outside, 1 CSF, 2 grey, 3 white
    fractions: vtkImageData    #: float, one component per entry of `tissues`
    tissues: List[str]         #: table names of the fraction components
    statistics: Dict[str, float]
    iterations: int = 0
    source: str = "classified"
    #: how the fractions are sampled between voxel centres: "linear"
    #: (trilinear: partial-volume fractions) or "nearest" (the voxel that
    #: holds the point: a label map's piecewise-constant tissue)
    interpolation: str = "linear"


def classify(mri: vtkImageData, mask: vtkImageData, beta: float = 0.3,
             iterations: int = 20, progress=None) -> TissueMap:
    """vtkDBSTissueClassifier on `mri` inside `mask` (non-zero: brain)."""
    f = vtkDBSTissueClassifier()
    catcher = ErrorCatcher(f)
    ErrorCatcher(f.GetExecutive())
    f.SetInputData(mri)
    f.SetMaskData(mask)
    f.SetBeta(beta)
    f.SetMaximumIterations(iterations)
    if progress is not None:
        progress.watch(f)
    f.Update()
    if catcher.messages:
        raise FieldError(f"tissue classification: {last_line(catcher.messages)}")
    labels, fractions = vtkImageData(), vtkImageData()
    labels.DeepCopy(f.GetLabelOutput())
    fractions.DeepCopy(f.GetFractionOutput())
    stats = {}
    for k, name in enumerate(CLASSES):
        stats[f"{name}_weight"] = f.GetClassWeight(k)
        stats[f"{name}_mean"] = f.GetClassMean(k)
        stats[f"{name}_sigma"] = f.GetClassSigma(k)
    return TissueMap(labels, fractions, list(CLASSES), stats, f.GetIterationsRun())


def from_label_map(labels: vtkImageData, mapping: Dict[int, str],
                   interpolation: str = "nearest") -> TissueMap:
    """Fractions (indicator per tissue) from a label map and its label ->
    tissue-name mapping; labels not in the mapping are outside. A label map
    holds no partial volume, so it is sampled at the nearest voxel by default
    (each voxel a box of one tissue, as OSS-DBS reads its MaterialDistribution);
    `interpolation` "linear" blends the indicators between voxel centres."""
    if interpolation not in INTERPOLATIONS:
        raise FieldError(f"tissue map interpolation must be one of {', '.join(INTERPOLATIONS)}, "
                         f"not {interpolation!r}")
    values = vtk_to_numpy(labels.GetPointData().GetScalars()).astype(np.int64).ravel()
    names = sorted(set(mapping.values()))
    frac = np.zeros((values.size, len(names)), np.float32)
    out = np.zeros(values.size, np.uint8)
    for label, name in mapping.items():
        k = names.index(name)
        hit = values == int(label)
        frac[hit, k] = 1.0
        out[hit] = k + 1
    image = vtkImageData()
    image.CopyStructure(labels)
    image.GetPointData().SetScalars(numpy_to_vtk(frac, deep=True))
    image.GetPointData().GetScalars().SetName("fractions")
    lab = vtkImageData()
    lab.CopyStructure(labels)
    lab.GetPointData().SetScalars(numpy_to_vtk(out, deep=True))
    return TissueMap(lab, image, names, {}, 0, "label map", interpolation)


def dice(a: np.ndarray, b: np.ndarray) -> float:
    """Dice coefficient of two boolean arrays (1 when both are empty)."""
    total = a.sum() + b.sum()
    return 1.0 if total == 0 else 2.0 * np.logical_and(a, b).sum() / total


def sample_fractions(tissue: TissueMap, points: np.ndarray) -> np.ndarray:
    """Fractions at world points (n x 3): trilinear, or the nearest voxel's
    with tissue.interpolation "nearest"; zero outside the grid (beyond the
    voxel centres for trilinear, beyond the voxels' half-width for nearest)."""
    image = tissue.fractions
    dims = np.array(image.GetDimensions())
    ncomp = image.GetNumberOfScalarComponents()
    data = vtk_to_numpy(image.GetPointData().GetScalars()).reshape(dims[2], dims[1], dims[0], ncomp)
    to_ijk = np.linalg.inv(voxel_to_world(image))
    ijk = (np.c_[points, np.ones(len(points))] @ to_ijk.T)[:, :3]
    if tissue.interpolation == "nearest":
        idx = np.floor(ijk + 0.5).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < dims), axis=1)
        result = np.zeros((len(points), ncomp))
        i, j, k = idx[inside].T
        result[inside] = data[k, j, i]
        return result
    base = np.floor(ijk).astype(np.int64)
    t = ijk - base
    result = np.zeros((len(points), ncomp))
    for corner in range(8):
        offset = np.array([(corner >> d) & 1 for d in range(3)])
        idx = base + offset
        weight = np.prod(np.where(offset == 1, t, 1.0 - t), axis=1)
        inside = np.all((idx >= 0) & (idx < dims), axis=1)
        i, j, k = idx[inside].T
        result[inside] += weight[inside, None] * data[k, j, i]
    return result


#: Barycentric coordinates of the degree-2 4-point rule on a tetrahedron.
_A, _B = 0.5854101966249685, 0.1381966011250105
QUADRATURE = np.array([[_A, _B, _B, _B], [_B, _A, _B, _B], [_B, _B, _A, _B], [_B, _B, _B, _A]])


def cell_points(mesh) -> np.ndarray:
    """The 4 vertices of each tetrahedron: cells x 4 x 3 (world mm)."""
    points = vtk_to_numpy(mesh.GetPoints().GetData()).astype(float)
    conn = vtk_to_numpy(mesh.GetCells().GetConnectivityArray()).reshape(-1, 4)
    return points[conn]


def quadrature_conductivity(mesh, tissue: TissueMap, table: Dict[str, float],
                            outside: float) -> np.ndarray:
    """σ (S/m) at each tetrahedron's four quadrature points (cells x 4, in the
    order of QUADRATURE, which is vtkDBSFieldSolver's): the fraction-weighted
    mean of the tissues' conductivities there; where the fractions sum to
    less than 1 (outside the brain mask, or its border) the rest takes
    `outside`."""
    missing = [name for name in tissue.tissues if name not in table]
    if missing:
        raise FieldError(f"conductivity table has no tissue '{missing[0]}' (the tissue map "
                         f"names {', '.join(tissue.tissues)})")
    sigma = np.array([table[name] for name in tissue.tissues])
    corners = cell_points(mesh)
    values = np.zeros((len(corners), len(QUADRATURE)))
    for k, q in enumerate(QUADRATURE):
        f = sample_fractions(tissue, np.einsum("a,cad->cd", q, corners))
        rest = np.clip(1.0 - f.sum(axis=1), 0.0, 1.0)
        values[:, k] = f @ sigma + rest * outside
    return values


def cell_conductivity(mesh, tissue: TissueMap, table: Dict[str, float],
                      outside: float) -> np.ndarray:
    """σ (S/m) per tetrahedron: the mean of quadrature_conductivity's four
    values (one conductivity per cell)."""
    return quadrature_conductivity(mesh, tissue, table, outside).mean(axis=1)


def thin_layer_conductivity(distance: np.ndarray, thickness: float, layer: float,
                            sigma: np.ndarray, radius: float = 0.0,
                            curvature: int = 0) -> np.ndarray:
    """σ per cell with a layer of `thickness` (mm) and conductivity `layer`
    on a surface: `distance` (cells x 4) is each vertex's distance from the
    surface. Layer and tissue σ are combined in series over the cell's extent
    [d_min, d_max] normal to the surface, 1/σ' = φ/σ_layer + (1-φ)/σ, with φ
    the layer's share of the cell's radial resistance: ∫ dr / r^m over the
    part inside the layer over ∫ dr / r^m over the cell, r = radius + d, m =
    `curvature` (0 plane, 1 cylinder of `radius`: a lead's shaft, 2 sphere).
    Exact for radial current through cells that span the layer radially (the
    layer's resistance is kept whatever the cell size). Cells wholly in the
    layer get σ_layer, cells beyond it keep σ."""
    if curvature not in (0, 1, 2) or (curvature and radius <= 0):
        raise FieldError(f"thin layer: curvature {curvature} needs 0, or 1 / 2 with a radius > 0")
    lo, hi = np.maximum(distance.min(axis=1), 0.0), np.maximum(distance.max(axis=1), 0.0)

    def resistance(d):  # an antiderivative of 1 / r^m in d
        r = radius + d
        return d if curvature == 0 else np.log(r) if curvature == 1 else -1.0 / r
    top = np.clip(thickness, lo, hi)
    span = resistance(hi) - resistance(lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(span > 1e-15, (resistance(top) - resistance(lo)) / span,
                       (lo < thickness).astype(float))
    phi = np.clip(phi, 0.0, 1.0)
    if layer <= 0:
        return np.where(phi > 0, 0.0, sigma)
    with np.errstate(divide="ignore"):
        resistivity = phi / layer + (1.0 - phi) / np.where(sigma > 0, sigma, np.inf)
    return np.where(resistivity > 0, 1.0 / np.maximum(resistivity, 1e-300), 0.0)


def lead_surface_distance(points: np.ndarray, tip, direction, radius: float) -> np.ndarray:
    """Distance (mm) of world points from a lead's surface: a cylinder of
    `radius` along the unit `direction` from a hemispherical tip at `tip`
    (the segment from tip + radius·direction upward, minus the radius);
    negative inside the lead."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    centre = np.asarray(tip, float) + radius * d
    s = np.maximum((points - centre) @ d, 0.0)
    nearest = centre + s[..., None] * d
    return np.linalg.norm(points - nearest, axis=-1) - radius


#: The cell array of conductivities that vtkDBSFieldSolver reads
#: (SetCellConductivityArrayName) for the tissue cells.
CELL_ARRAY = "tissue_conductivity"


def contact_outside_fraction(lead, k: int, tissue: TissueMap) -> float:
    """The part of active contact k's surface (sampled 0.05 mm outside it)
    where the tissue map holds less than half a tissue."""
    model = lead.GetModel()
    radius = model.GetRadius() + 0.05
    s_values = np.linspace(model.GetContactStart(k), model.GetContactEnd(k), 5)
    if model.IsContactSegment(k):
        a0, extent = model.GetContactAngleStart(k), model.GetContactAngleExtent(k)
        angles = a0 + np.linspace(0.0, extent, 7)
    else:
        angles = np.arange(0.0, 360.0, 30.0)
    points = []
    for s in s_values:
        for a in angles:
            p = [0.0, 0.0, 0.0]
            lead.LeadToWorld([float(s), radius, float(a)], p)
            points.append(p)
    f = sample_fractions(tissue, np.array(points))
    return float(np.mean(f.sum(axis=1) < 0.5))


def check_contacts_in_tissue(lead, tissue: TissueMap) -> None:
    """FieldError for an active contact of `lead` whose surface lies partly
    outside the map's brain (the tissue there is unknown)."""
    for k in range(lead.GetNumberOfContacts()):
        if lead.GetContactState(k) == vtkDBSLead.Off:
            continue
        outside = contact_outside_fraction(lead, k, tissue)
        if outside > 0:
            raise FieldError(
                f"lead '{lead.GetName()}' contact {k}: {100 * outside:.0f} % of its surface "
                "lies outside the brain of the tissue map, where the tissue is unknown "
                "(move the lead, or set field.tissues to 'homogeneous')")


def encapsulated(mesh, lead, options, table: Dict[str, float], sigma: np.ndarray) -> np.ndarray:
    """`sigma` per cell (or cells x 4, per quadrature point) with the
    encapsulation layer of options.encapsulation_thickness (the table's
    `encapsulation`) around `lead` (thin_layer_conductivity, the cell's layer
    share applied to each value); unchanged without a layer."""
    if options.encapsulation_thickness <= 0:
        return sigma
    axis = [0.0, 0.0, 0.0]
    lead.GetAxis(axis)
    distance = lead_surface_distance(cell_points(mesh), lead.GetTarget(), axis,
                                     lead.GetModel().GetRadius())

    def layered(values):
        return thin_layer_conductivity(distance, options.encapsulation_thickness,
                                       table["encapsulation"], values,
                                       lead.GetModel().GetRadius(), curvature=1)
    if sigma.ndim == 2:  # per quadrature point (cells x 4): the cell's layer share at each
        return np.stack([layered(sigma[:, k]) for k in range(sigma.shape[1])], axis=1)
    return layered(sigma)


def lead_conductivity(mesh, lead, options, table: Dict[str, float],
                      tissue: TissueMap = None) -> np.ndarray:
    """σ (S/m) of a lead's field mesh for the solver's cell array: with a
    tissue map, cells x 4, the map's fraction-weighted conductivity at each
    cell's quadrature points (quadrature_conductivity; options.outside_tissue
    where the map has no tissue), which the solver's P2 stiffness integrates
    point by point; otherwise one value per cell, the homogeneous
    options.tissue. Then the encapsulation layer of
    options.encapsulation_thickness around the lead (thin_layer_conductivity).
    An active contact whose surface lies partly outside the map's brain is an
    error (the tissue there is unknown)."""
    if tissue is not None:
        check_contacts_in_tissue(lead, tissue)
        sigma = quadrature_conductivity(mesh, tissue, table, table[options.outside_tissue])
    else:
        sigma = np.full(mesh.GetNumberOfCells(), table[options.tissue])
    return encapsulated(mesh, lead, options, table, sigma)


def with_cell_conductivity(mesh, sigma: np.ndarray):
    """A shallow copy of `mesh` with `sigma` (per cell, or cells x 4 per
    quadrature point) as the cell array CELL_ARRAY."""
    copy = mesh.NewInstance()
    copy.ShallowCopy(mesh)
    array = numpy_to_vtk(np.ascontiguousarray(sigma, dtype=np.float64), deep=True)
    array.SetName(CELL_ARRAY)
    copy.GetCellData().AddArray(array)
    return copy


def medium_text(options, table: Dict[str, float]) -> str:
    """What fills a lead's sphere, for report.md."""
    if options.tissues == "patient":
        text = ("the patient's tissue per cell (CSF / grey / white matter fractions at the "
                "cells' quadrature points: " + ", ".join(
                    f"{name.replace('_', ' ')} {table[name]:g}" for name in CLASSES if name in table)
                + f" S/m; {options.outside_tissue} {table[options.outside_tissue]:g} S/m outside "
                "the map's brain)")
    else:
        text = f"{options.tissue} {table[options.tissue]:g} S/m"
    if options.encapsulation_thickness > 0:
        text += (f", an encapsulation layer of {options.encapsulation_thickness:g} mm at "
                 f"{table['encapsulation']:g} S/m around the lead (series mix in the cells at the "
                 "lead)")
    return text
