# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The patient's tissue (Documentation/Tissues.md): vtkDBSTissueClassifier on
the phantom against its truth, the Potts prior, partial-volume fractions, its
errors; the solver's per-cell conductivity array; the two-layer closed form
at contrasts 1e-6 ... 1e6 and the thin encapsulation layer against the
concentric-sphere resistance."""
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import VTK_TETRA, vtkImageData, vtkUnstructuredGrid

from dbsplan import tissuemap
from dbsplan.errors import ErrorCatcher, FieldError
from dbsplan.vtkDBSField import vtkDBSFieldSolver
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource, vtkDBSTissueClassifier

#: Phantom labels (Documentation/Phantom.md) -> classifier class 1 CSF, 2 grey, 3 white.
TRUTH = {3: 1, 6: 1, 4: 2, 7: 2, 8: 2, 5: 3}


def phantom(noise=0.03, n=80, spacing=2.6):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(n, n, n)
    p.SetSpacing(spacing, spacing, spacing)
    p.SetNoiseLevel(noise)
    p.Update(0)
    mri = vtkImageData()
    mri.DeepCopy(p.GetOutput(0))
    p.Update(2)
    labels = vtkImageData()
    labels.DeepCopy(p.GetOutput(2))
    return mri, labels


def truth_of(labels):
    values = vtk_to_numpy(labels.GetPointData().GetScalars())
    truth = np.zeros_like(values)
    for label, cls in TRUTH.items():
        truth[values == label] = cls
    return truth


def brain_mask(labels):
    """The phantom's intracranial tissue (labels 3-8: CSF, grey and white matter,
    ventricles, STN): what a skull strip that keeps the CSF leaves."""
    values = vtk_to_numpy(labels.GetPointData().GetScalars())
    mask = vtkImageData()
    mask.CopyStructure(labels)
    mask.GetPointData().SetScalars(numpy_to_vtk(((values >= 3) & (values <= 8)).astype(np.uint8),
                                                deep=True))
    return mask


def classify(mri, mask, beta=0.3):
    f = vtkDBSTissueClassifier()
    catcher = ErrorCatcher(f)
    f.SetInputData(mri)
    f.SetMaskData(mask)
    f.SetBeta(beta)
    f.Update()
    return f, catcher


def dices(f, labels, mask):
    got = vtk_to_numpy(f.GetLabelOutput().GetPointData().GetScalars())
    truth = truth_of(labels)
    inside = vtk_to_numpy(mask.GetPointData().GetScalars()) > 0
    return [tissuemap.dice((got == c) & inside, (truth == c) & inside) for c in (1, 2, 3)]


def test_phantom_classes_against_the_truth():
    mri, labels = phantom()
    mask = brain_mask(labels)
    f, catcher = classify(mri, mask)
    assert not catcher.messages
    d = dices(f, labels, mask)
    assert min(d) > 0.85 and np.mean(d) > 0.9, d
    # Class means near the phantom's signals (CSF 200, grey 520, white 780; partial volume
    # and Rician noise move them a little).
    assert abs(f.GetClassMean(0) - 200) < 60 and abs(f.GetClassMean(2) - 780) < 40
    assert 420 < f.GetClassMean(1) < 600
    assert f.GetIterationsRun() >= 1
    labels_out = f.GetLabelOutput()
    assert labels_out.GetFieldData().GetAbstractArray("LabelNames").GetValue(1) == "CSF"
    assert labels_out.GetOrigin() == mri.GetOrigin()


def test_the_potts_prior_helps_on_a_noisy_image():
    mri, labels = phantom(noise=0.12)
    mask = brain_mask(labels)
    plain = np.mean(dices(classify(mri, mask, beta=0.0)[0], labels, mask))
    prior = np.mean(dices(classify(mri, mask, beta=0.3)[0], labels, mask))
    assert prior > plain + 0.03, (plain, prior)


def slabs(mixed=0.3):
    """Three slabs along x (CSF 200, grey 500, white 800) with 12 voxels each,
    and one plane at the grey/white border mixing `mixed` white into grey."""
    n = 36
    values = np.empty((8, 8, n))
    values[..., :12], values[..., 12:24], values[..., 24:] = 200.0, 500.0, 800.0
    values[..., 23] = 500.0 + mixed * 300.0
    rng = np.random.default_rng(3)
    values += rng.normal(0, 8, values.shape)
    image = vtkImageData()
    image.SetDimensions(n, 8, 8)
    image.SetSpacing(1.0, 1.0, 1.0)
    image.GetPointData().SetScalars(numpy_to_vtk(values.ravel(), deep=True))
    mask = vtkImageData()
    mask.CopyStructure(image)
    ones = np.ones(values.size, np.uint8)
    mask.GetPointData().SetScalars(numpy_to_vtk(ones, deep=True))
    return image, mask


def test_partial_volume_fractions_at_a_border():
    image, mask = slabs(0.3)
    f, catcher = classify(image, mask)
    assert not catcher.messages
    frac = vtk_to_numpy(f.GetFractionOutput().GetPointData().GetScalars()).reshape(8, 8, 36, 3)
    assert np.allclose(frac.sum(axis=-1), 1.0, atol=1e-5)
    border = frac[..., 23, 2]  # white fraction of the mixed plane
    assert abs(np.median(border) - 0.3) < 0.06, np.median(border)
    assert np.median(frac[..., 5, 0]) == 1.0 and np.median(frac[..., 30, 2]) == 1.0
    prob = vtk_to_numpy(f.GetFractionOutput().GetPointData().GetArray("probabilities"))
    assert np.allclose(prob.sum(axis=1), 1.0, atol=1e-5)
    f.PartialVolumeOff()
    f.Update()
    frac = vtk_to_numpy(f.GetFractionOutput().GetPointData().GetScalars()).reshape(8, 8, 36, 3)
    assert set(np.unique(frac[..., 23, 2])) <= {0.0, 1.0}


def test_classifier_errors():
    image, mask = slabs()
    f, catcher = classify(image, None)
    assert "no brain mask" in catcher.messages[-1]
    small = vtkImageData()
    small.SetDimensions(4, 4, 4)
    small.AllocateScalars(3, 1)  # VTK_UNSIGNED_CHAR
    f, catcher = classify(image, small)
    assert "extent" in catcher.messages[-1]
    flat = vtkImageData()
    flat.CopyStructure(image)
    flat.GetPointData().SetScalars(numpy_to_vtk(np.full(image.GetNumberOfPoints(), 7.0), deep=True))
    f, catcher = classify(flat, mask)
    assert "constant" in catcher.messages[-1]
    two = vtkImageData()
    two.CopyStructure(image)
    values = vtk_to_numpy(image.GetPointData().GetScalars())
    two.GetPointData().SetScalars(numpy_to_vtk(np.where(values < 350, 200.0, 800.0), deep=True))
    f, catcher = classify(two, mask)
    assert catcher.messages and ("collapsed" in catcher.messages[-1]
                                 or "order" in catcher.messages[-1]), catcher.messages
    # Two tissues only (a brain mask without CSF): the mixture would split one of them.
    rng = np.random.default_rng(1)
    two_tissues = np.where(np.arange(image.GetNumberOfPoints()) % 36 < 12, 500.0, 800.0)
    noisy = vtkImageData()
    noisy.CopyStructure(image)
    noisy.GetPointData().SetScalars(numpy_to_vtk(two_tissues + rng.normal(0, 30, two_tissues.size),
                                                 deep=True))
    f, catcher = classify(noisy, mask)
    assert "classes overlap" in catcher.messages[-1] and "too little of one tissue" in \
        catcher.messages[-1]
    f = vtkDBSTissueClassifier()
    catcher = ErrorCatcher(f)
    f.SetBeta(-1)
    f.SetMaximumIterations(0)
    f.SetInitialMeans(5, 4, 3)
    assert len(catcher.messages) == 3 and f.GetBeta() == 0.3


def test_initial_means_from_the_skull_strip_estimates():
    mri, labels = phantom()
    mask = brain_mask(labels)
    f = vtkDBSTissueClassifier()
    f.SetInputData(mri)
    f.SetMaskData(mask)
    f.SetInitialMeans(220, 520, 780)
    f.UseInitialMeansOn()
    f.Update()
    assert np.mean(dices(f, labels, mask)) > 0.9


# ---------------------------------------------------------------------------
# Conductivity per cell in the solver: a radial wedge of concentric spheres.

METAL_IN, TISSUE, METAL_OUT = 10, 1, 11


def wedge(radii, angle=0.2, n_angle=2):
    """Tetrahedra of a spherical wedge (polar angle in [0.5, 0.5 + angle],
    azimuth in [0, angle]) through the radial nodes `radii`: a cell layer of
    inner metal below radii[1], tissue, and an outer metal layer above
    radii[-2]. The sides are insulating, so the exact solution is radial."""
    radii = np.asarray(radii, float)
    th = 0.5 + np.linspace(0, angle, n_angle + 1)
    ph = np.linspace(0, angle, n_angle + 1)
    nr, nt, npf = len(radii), n_angle + 1, n_angle + 1
    R, T, P = np.meshgrid(radii, th, ph, indexing="ij")
    xyz = np.c_[(R * np.sin(T) * np.cos(P)).ravel(), (R * np.sin(T) * np.sin(P)).ravel(),
                (R * np.cos(T)).ravel()]

    return kuhn_layers(xyz, (nr, nt, npf))


def kuhn_layers(xyz, shape):
    """Six Kuhn tetrahedra per hexahedron of the structured nodes `xyz`
    (shape (n0, n1, n2), the last index fastest), positively oriented; the
    first layer along index 0 inner metal, the last outer metal, tissue
    between."""
    n0, n1, n2 = shape

    def node(i, j, k):
        return (i * n1 + j) * n2 + k
    kuhn = [(0, 1, 3, 7), (0, 1, 5, 7), (0, 2, 3, 7), (0, 2, 6, 7), (0, 4, 5, 7), (0, 4, 6, 7)]
    grid = vtkUnstructuredGrid()
    points = vtkPoints()
    points.SetData(numpy_to_vtk(xyz, deep=True))
    grid.SetPoints(points)
    labels = []
    for i in range(n0 - 1):
        for j in range(n1 - 1):
            for k in range(n2 - 1):
                corner = [node(i + (c >> 2 & 1), j + (c >> 1 & 1), k + (c & 1)) for c in range(8)]
                for tet in kuhn:
                    ids = [corner[c] for c in tet]
                    a, b, c, d = xyz[ids]
                    if np.dot(np.cross(b - a, c - a), d - a) < 0:
                        ids[2], ids[3] = ids[3], ids[2]
                    grid.InsertNextCell(VTK_TETRA, 4, ids)
                    labels.append(METAL_IN if i == 0 else METAL_OUT if i == n0 - 2 else TISSUE)
    label = numpy_to_vtk(np.array(labels, np.int32), deep=True)
    label.SetName("label")
    grid.GetCellData().AddArray(label)
    return grid


def resistance(grid, sigma_cells=None, sigma_label=None, order=2):
    """Ohms between the inner (1 V) and outer (0 V) metal of a wedge."""
    s = vtkDBSFieldSolver()
    catcher = ErrorCatcher(s)
    if sigma_cells is not None:
        grid = tissuemap.with_cell_conductivity(grid, sigma_cells)
        s.SetCellConductivityArrayName(tissuemap.CELL_ARRAY)
    else:
        s.SetLabelConductivity(TISSUE, sigma_label)
    s.SetInputData(grid)
    s.SetOrder(order)
    s.GroundOuterBoundaryOff()
    s.SetLabelPotential(METAL_IN, 1.0)
    s.SetLabelPotential(METAL_OUT, 0.0)
    s.Update()
    assert not catcher.messages, catcher.messages
    return 1.0 / s.GetContactCurrent(METAL_IN)


def shell(r1, r2, sigma):
    """Resistance factor of a spherical shell (per unit solid angle), ohm
    with sigma in S/m and r in mm: (1/r1 - 1/r2) / sigma * 1e3."""
    return (1.0 / r1 - 1.0 / r2) / sigma * 1e3


def radial_nodes(a, b, R, h):
    inner = np.arange(a, b, h)
    outer = np.arange(b, R + 1e-9, h)
    return np.r_[a - 0.2, inner, outer, R + 0.2] if b > a else np.r_[a - 0.2, outer, R + 0.2]


def centroid_radius(grid):
    return np.linalg.norm(tissuemap.cell_points(grid).mean(axis=1), axis=1)


def test_cell_array_and_label_conductivity_agree():
    grid = wedge(radial_nodes(1.0, 1.0, 5.0, 0.25))
    r_label = resistance(grid, sigma_label=0.2)
    r_cells = resistance(grid, sigma_cells=np.full(grid.GetNumberOfCells(), 0.2))
    assert abs(r_cells / r_label - 1) < 1e-12


@pytest.mark.parametrize("contrast", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_two_layer_contrast_against_the_closed_form(contrast):
    # Layers [1, 2] mm (sigma1) and [2, 5] mm (sigma2 = contrast * sigma1), a node on r = 2:
    # R = (shell(1, 2, s1) + shell(2, 5, s2)) / omega. The wedge's solid angle omega is
    # that of its flat-faced cells: taken from the homogeneous solve of the same mesh.
    a, b, R, s1 = 1.0, 2.0, 5.0, 0.2
    grid = wedge(radial_nodes(a, b, R, 0.125))
    omega = shell(a, R, s1) / resistance(grid, sigma_label=s1)
    sigma = np.where(centroid_radius(grid) < b, s1, s1 * contrast)
    got = resistance(grid, sigma_cells=sigma)
    exact = (shell(a, b, s1) + shell(b, R, s1 * contrast)) / omega
    assert abs(got / exact - 1) < 2e-3, (contrast, got, exact)


@pytest.mark.parametrize("thickness", [0.1, 0.05])
def test_thin_encapsulation_against_the_concentric_sphere_resistance(thickness):
    # A 0.1 (0.05) mm layer of 0.05 S/m on a 1 mm sphere in 2 S/m CSF (the stiff case: the
    # layer takes ~84 % of the resistance), on 0.25 mm cells that cannot resolve it.
    a, R, layer, csf = 1.0, 5.0, 0.05, 2.0
    grid = wedge(radial_nodes(a, a, R, 0.25))
    omega = shell(a, R, csf) / resistance(grid, sigma_label=csf)
    exact = (shell(a, a + thickness, layer) + shell(a + thickness, R, csf)) / omega
    distance = np.linalg.norm(tissuemap.cell_points(grid), axis=2) - a
    sigma = tissuemap.thin_layer_conductivity(distance, thickness, layer,
                                              np.full(grid.GetNumberOfCells(), csf), a, 2)
    got = resistance(grid, sigma_cells=sigma)
    assert abs(got / exact - 1) < 0.03, (got, exact)
    # The planar series rule (no curvature) leaves out that the layer sits where the
    # current is densest: 10 % low here. Without any thin-layer rule (a cell is
    # encapsulation when its centre lies in the layer) the layer vanishes: far off.
    planar = tissuemap.thin_layer_conductivity(distance, thickness, layer,
                                               np.full(grid.GetNumberOfCells(), csf))
    assert resistance(grid, sigma_cells=planar) / exact < 0.93
    naive = np.where(centroid_radius(grid) - a < thickness, layer, csf)
    assert abs(resistance(grid, sigma_cells=naive) / exact - 1) > 0.5


def slab(xs, n=2):
    """Kuhn tetrahedra of the bar [xs[0], xs[-1]] x [0, 1]^2 mm (x nodes `xs`,
    n cells across): inner metal below xs[1], tissue, outer metal above
    xs[-2]. The sides are insulating: the current runs along x."""
    ys = np.linspace(0.0, 1.0, n + 1)
    X, Y, Z = np.meshgrid(xs, ys, ys, indexing="ij")
    return kuhn_layers(np.c_[X.ravel(), Y.ravel(), Z.ravel()], (len(xs), n + 1, n + 1))


def half_space_map(x0, length, spacing=0.1):
    """A label map over [0, length] x [0, 1]^2 mm: grey matter (1) for x < x0,
    CSF (2) beyond; voxel faces at multiples of `spacing` (x0 one of them)."""
    n = int(round(length / spacing))
    image = vtkImageData()
    image.SetDimensions(n, 10, 10)
    image.SetSpacing(spacing, 0.1, 0.1)
    image.SetOrigin(0.5 * spacing, 0.05, 0.05)
    column = np.where(0.5 * spacing + spacing * np.arange(n) < x0, 1, 2).astype(np.uint8)
    values = np.ascontiguousarray(np.broadcast_to(column, (10, 10, n))).ravel()
    image.GetPointData().SetScalars(numpy_to_vtk(values, deep=True))
    return tissuemap.from_label_map(image, {1: "grey_matter", 2: "csf"})


def test_tissue_border_across_cells_per_quadrature_point():
    # Grey matter (0.1 S/m) up to x0 = 1.1 mm, CSF (2 S/m) beyond, current across the border,
    # which cuts the cells of [1.0, 1.25]: R = (x0 / s1 + (L - x0) / s2) / area in series.
    # One σ per cell (the mean of the quadrature samples) makes those cells conduct like
    # the arithmetic mean of both tissues: 7 % low. σ at each quadrature point lets P2's
    # gradient grow where the tissue resists (in 1D P2 with two points: the series
    # mean): 2.7 % low, and first order: 1.2 % on cells of half the size.
    length, x0, s1, s2 = 2.0, 1.1, 0.1, 2.0
    exact = (x0 / s1 + (length - x0) / s2) * 1e3  # ohm, mm over S/m and 1 mm^2
    tissue = half_space_map(x0, length)
    table = {"grey_matter": s1, "csf": s2}
    errors = {}
    for h in (0.25, 0.125):
        grid = slab(np.r_[-0.2, np.arange(0.0, length + 1e-9, h), length + 0.2])
        points = tissuemap.quadrature_conductivity(grid, tissue, table, 0.0)
        assert points.shape == (grid.GetNumberOfCells(), 4)
        mean = tissuemap.cell_conductivity(grid, tissue, table, 0.0)
        assert np.allclose(points.mean(axis=1), mean)
        errors[h] = (resistance(grid, sigma_cells=points) / exact - 1,
                     resistance(grid, sigma_cells=mean) / exact - 1)
    assert -0.035 < errors[0.25][0] < 0 and errors[0.25][1] < -0.06, errors
    assert -0.015 < errors[0.125][0] < 0 and errors[0.125][1] < -0.02, errors
    # P1 (constant gradients) takes the points' mean: the same as one σ per cell.
    grid = slab(np.r_[-0.2, np.arange(0.0, length + 1e-9, 0.25), length + 0.2])
    points = tissuemap.quadrature_conductivity(grid, tissue, table, 0.0)
    assert abs(resistance(grid, sigma_cells=points, order=1)
               / resistance(grid, sigma_cells=points.mean(axis=1), order=1) - 1) < 1e-12


def test_encapsulation_per_quadrature_point():
    # Per-point values (cells x 4) get the same layer share per cell as one value per cell:
    # column k of the layered points is the layered column k.
    from dbsplan.case import FieldOptions
    from dbsplan.vtkDBSCore import vtkDBSLead
    lead = vtkDBSLead()
    lead.SetModelName("Medtronic 3389")
    lead.SetTarget(1.0, 0.5, -3.0)
    lead.SetEntry(1.0, 0.5, 50.0)
    grid = slab(np.r_[-0.2, np.arange(0.0, 2.0 + 1e-9, 0.125), 2.2], n=8)
    rng = np.random.default_rng(7)
    sigma = rng.uniform(0.05, 2.0, (grid.GetNumberOfCells(), 4))
    options = FieldOptions(encapsulation_thickness=0.2)
    table = {"encapsulation": 0.05}
    layered = tissuemap.encapsulated(grid, lead, options, table, sigma)
    assert layered.shape == sigma.shape
    for k in range(4):
        column = tissuemap.encapsulated(grid, lead, options, table, sigma[:, k])
        assert np.array_equal(layered[:, k], column)
    assert (layered < sigma).any() and (layered == sigma).any()


def test_cell_array_errors():
    grid = wedge(radial_nodes(1.0, 1.0, 3.0, 0.5))
    s = vtkDBSFieldSolver()
    catcher = ErrorCatcher(s)
    s.SetInputData(grid)
    s.SetCellConductivityArrayName("nothing")
    s.SetLabelPotential(METAL_IN, 1.0)
    s.Update()
    assert "no cell array 'nothing' of 1 or 4 components" in catcher.messages[-1]
    sigma = np.full(grid.GetNumberOfCells(), 0.2)
    labels = vtk_to_numpy(grid.GetCellData().GetArray("label"))
    sigma[np.flatnonzero(labels == TISSUE)[3]] = -1.0
    s.SetInputData(tissuemap.with_cell_conductivity(grid, sigma))
    s.SetCellConductivityArrayName(tissuemap.CELL_ARRAY)
    s.Update()
    assert "conductivity -1" in catcher.messages[-1]


def test_lead_surface_distance():
    points = np.array([[0, 0, 10.0], [2.0, 0, 10.0], [0, 0, -1.0], [0.3, 0, 5.0]])
    d = tissuemap.lead_surface_distance(points, [0, 0, 0], [0, 0, 1], 0.635)
    assert np.allclose(d, [-0.635, 2 - 0.635, math.hypot(0, 1 + 0.635) - 0.635, 0.3 - 0.635])


def test_thin_layer_rule():
    d = np.array([[0.0, 0.0, 0.2, 0.2], [0.3, 0.3, 0.5, 0.5], [0.0, 0.02, 0.03, 0.04]])
    s = tissuemap.thin_layer_conductivity(d, 0.1, 0.05, np.full(3, 2.0))
    assert abs(1 / s[0] - (0.5 / 0.05 + 0.5 / 2.0)) < 1e-12
    assert s[1] == 2.0 and s[2] == 0.05
    # On a cylinder of radius 1 the layer's share is ln(1.1) / ln(1.2).
    s = tissuemap.thin_layer_conductivity(d[:1], 0.1, 0.05, np.full(1, 2.0), 1.0, 1)
    phi = math.log(1.1) / math.log(1.2)
    assert abs(1 / s[0] - (phi / 0.05 + (1 - phi) / 2.0)) < 1e-12
    with pytest.raises(FieldError, match="curvature"):
        tissuemap.thin_layer_conductivity(d, 0.1, 0.05, np.full(3, 2.0), 0.0, 1)


def test_the_tissue_picture_legend_names_every_colour():
    # tissues.png carries a legend strip: a swatch per tissue in the colour
    # drawn over the MRI, and its name in white text beside it (FreeType, no
    # OpenGL); the strip is as wide as the planes.
    from dbsplan.views.tissuepicture import COLOURS, legend_pixels
    names = ["csf", "grey_matter", "white_matter"]
    strip = legend_pixels(names, 600).astype(float) / 255.0
    assert strip.shape[1] == 600 and strip.shape[0] >= 20
    for name in names:
        swatch = 0.35 * 0.5 + 0.65 * np.asarray(COLOURS[name])
        assert np.any(np.all(np.abs(strip - swatch) < 2 / 255, axis=-1)), name
    white = np.all(strip > 0.9, axis=-1)
    columns = np.nonzero(white.any(axis=0))[0]
    assert len(columns) > 60  # three words of text, not a swatch row
    # A narrow strip stops at its edge instead of overflowing.
    assert legend_pixels(names, 40).shape[1] == 40
