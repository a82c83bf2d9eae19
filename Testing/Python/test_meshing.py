"""vtkDBSTetraMesher on analytic shapes (label volumes within 2 % at the
default criteria), the exact lead geometry (contact areas within 2 % of the
catalogue), Medit/.vtu IO round trips, meshio and bad inputs. The case
output, the CLI and the demo's leads are in test_meshing_case.py (a second
ctest entry, so that the two halves run side by side)."""
import math

import numpy as np
import pytest
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkImageData

from dbsplan import meshfiles, meshing, meshquality
from dbsplan.errors import ErrorCatcher
from dbsplan.vtkDBSCore import vtkDBSLead
from dbsplan.vtkDBSFilters import vtkDBSLeadVoxelizer
from dbsplan.vtkDBSIO import vtkDBSMeditReader
from dbsplan.vtkDBSMeshing import vtkDBSTetraMesher
from dbsplan import leads as dbs_leads


def label_image(values, spacing=(1.0, 1.0, 1.0), origin=(0.0, 0.0, 0.0), direction=None,
                dtype=np.uint8):
    """values[k, j, i] -> vtkImageData (x fastest)."""
    image = vtkImageData()
    nz, ny, nx = values.shape
    image.SetDimensions(nx, ny, nz)
    image.SetSpacing(*spacing)
    image.SetOrigin(*origin)
    if direction is not None:
        image.SetDirectionMatrix(*np.asarray(direction, float).ravel())
    array = numpy_to_vtk(np.ascontiguousarray(values.astype(dtype)).ravel(), deep=True)
    array.SetName("labels")
    image.GetPointData().SetScalars(array)
    return image


def world_grid(n, spacing, origin, direction=np.eye(3)):
    k, j, i = np.meshgrid(*(np.arange(d) for d in n[::-1]), indexing="ij")
    ijk = np.stack([i, j, k], axis=-1) * np.asarray(spacing)
    return np.asarray(origin) + ijk @ np.asarray(direction).T


def sphere_labels(n=44, spacing=1.0, radius=18.0, inner=None):
    c = (n - 1) * spacing / 2.0
    p = world_grid((n, n, n), (spacing,) * 3, (-c, -c, -c))
    r = np.linalg.norm(p, axis=-1)
    values = (r <= radius).astype(np.uint8)
    if inner:
        values[r <= inner] = 2
    return label_image(values, (spacing,) * 3, (-c, -c, -c))


def volumes_by_label(grid):
    points, tets, labels, _, _ = meshquality.arrays(grid, None)
    v = meshquality.tetra_volumes(points, tets)
    return {int(l): float(v[labels == l].sum()) for l in np.unique(labels)}


def mesh(image, leads=(), **criteria):
    m = meshing.mesher(image, leads, criteria)
    return meshing.run_mesher(m)


def test_sphere_volume_within_2_percent_at_default_criteria():
    grid, boundary = mesh(sphere_labels())
    volumes = volumes_by_label(grid)
    exact = 4.0 / 3.0 * math.pi * 18.0 ** 3
    assert set(volumes) == {1}
    assert abs(volumes[1] - exact) / exact < 0.02
    # Conventions the field solver relies on.
    assert grid.GetCellType(0) == 10  # VTK_TETRA
    assert grid.GetCellData().GetArray("label").GetDataTypeAsString() == "int"
    pairs = vtk_to_numpy(boundary.GetCellData().GetArray("labels"))
    assert pairs.shape[1] == 2 and set(map(tuple, pairs.tolist())) == {(1, 0)}
    q = meshquality.quality(grid, boundary)
    assert q["negative_or_zero_volumes"] == 0
    assert q["labels"][0]["watertight"] and q["outer_boundary_unmatched_edges"] == 0
    # The outward normals of the boundary enclose the volume (divergence theorem).
    points, _, _, tris, _ = meshquality.arrays(grid, boundary)
    a, b, c = (points[tris[:, k]] for k in range(3))
    enclosed = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    assert enclosed == pytest.approx(volumes[1], rel=1e-9)


def test_nested_spheres_volumes():
    # At the default criteria (facet size 3, distance 2 mm) the inscribed
    # facets lose volume as (h / R)^2: -5.9 % at R = 10 mm, so the spheres
    # here are 30 and 18 mm (Documentation/Meshing.md).
    grid, boundary = mesh(sphere_labels(n=66, radius=30.0, inner=18.0))
    volumes = volumes_by_label(grid)
    inner = 4.0 / 3.0 * math.pi * 18.0 ** 3
    shell = 4.0 / 3.0 * math.pi * 30.0 ** 3 - inner
    assert abs(volumes[2] - inner) / inner < 0.02
    assert abs(volumes[1] - shell) / shell < 0.02
    q = meshquality.quality(grid, boundary)
    assert all(r["watertight"] for r in q["labels"])
    pairs = set(map(tuple, vtk_to_numpy(boundary.GetCellData().GetArray("labels")).tolist()))
    assert pairs == {(1, 0), (2, 1)}


def test_anisotropic_rotated_grid_is_meshed_in_world_mm():
    angle = math.radians(30.0)
    d = np.array([[math.cos(angle), -math.sin(angle), 0.0], [math.sin(angle), math.cos(angle), 0.0],
                  [0.0, 0.0, 1.0]])
    spacing, n = (0.8, 1.0, 1.3), (64, 52, 40)
    centre = np.array([10.0, -5.0, 20.0])
    origin = centre - d @ (np.array(n) - 1) * np.array(spacing) / 2.0
    p = world_grid(n, spacing, origin, d)
    values = (np.linalg.norm(p - centre, axis=-1) <= 20.0).astype(np.uint8)
    grid, _ = mesh(label_image(values, spacing, origin, d))
    points = vtk_to_numpy(grid.GetPoints().GetData())
    assert np.linalg.norm(points.mean(axis=0) - centre) < 0.5
    assert np.linalg.norm(points - centre, axis=1).max() < 20.0 + 1.0
    exact = 4.0 / 3.0 * math.pi * 20.0 ** 3
    assert abs(volumes_by_label(grid)[1] - exact) / exact < 0.02


def lead_in_sphere(model="Medtronic 3389", spacing=0.5, radius=20.0):
    """A sphere of brain with a lead from inside it to beyond its surface, in a
    generic direction (not along a lattice axis); the voxelizer's labels."""
    n = int(round(2 * radius / spacing)) + 4
    c = (n - 1) * spacing / 2.0
    p = world_grid((n, n, n), (spacing,) * 3, (-c, -c, -c))
    brain = label_image((np.linalg.norm(p, axis=-1) <= radius).astype(np.uint8), (spacing,) * 3,
                        (-c, -c, -c))
    dbs_leads.use_package_catalogue()
    lead = vtkDBSLead()
    lead.SetName("L")
    assert lead.SetModelName(model)
    axis = np.array([0.3, 0.5, 0.81])
    axis /= np.linalg.norm(axis)
    target = -3.0 * axis
    lead.SetTarget(*target)
    lead.SetEntry(*(target + 40.0 * axis))
    lead.SetRotation(17.0)
    voxelizer = vtkDBSLeadVoxelizer()
    voxelizer.SetInputData(brain)
    voxelizer.AddLead(lead)
    voxelizer.Update()
    labels = vtkImageData()
    labels.DeepCopy(voxelizer.GetLabelOutput())
    return labels, lead, radius, target, axis


def case_lead_of(lead):
    """The case-file lead (dbsplan.case.Lead) of a vtkDBSLead."""
    from dbsplan.case import Lead
    return Lead(name=lead.GetName(), model=lead.GetModel().GetName(), target=tuple(lead.GetTarget()),
                entry=tuple(lead.GetEntry()), rotation_deg=lead.GetRotation(), contacts=[])


def _cylinder_in_ball(r, R, a):
    """Volume of the part of a cylinder of radius r about a line through the
    ball's centre, from axial position a (from the centre) to the sphere."""
    return 2.0 * math.pi * ((R ** 3 - (R * R - r * r) ** 1.5) / 3.0 - a * r * r / 2.0)


@pytest.mark.parametrize("model", ["Medtronic 3389", "Boston Scientific Vercise Cartesia Directional"])
def test_lead_in_sphere_volumes_and_contact_areas(model):
    from dbsplan import catalogue
    labels, lead, R, target, axis = lead_in_sphere(model)
    grid, boundary = mesh(labels, [lead])
    volumes = volumes_by_label(grid)
    cat = catalogue.find_model(model)
    r = cat.radius_mm
    names = meshquality.label_names(grid)
    assert names[2] == "L/insulation"
    # Contacts: the catalogue's capsule slices.
    total_contacts = 0.0
    for k, (_, start, length) in enumerate(cat.contacts):
        arc = cat.segments[k][1] if cat.segments and cat.segments[k] else 360.0
        exact = meshquality._capsule_volume(r, start, start + length) * arc / 360.0
        total_contacts += exact
        got = volumes.get(3 + k, 0.0)
        assert abs(got - exact) / exact < 0.02, (k, got, exact)
    # The whole lead inside the ball: the tip (around the target, 3 mm before
    # the centre) up to the sphere.
    lead_exact = 2.0 / 3.0 * math.pi * r ** 3 + _cylinder_in_ball(r, R, -3.0 + r)
    lead_volume = sum(v for l, v in volumes.items() if l >= 2)
    assert abs(lead_volume - lead_exact) / lead_exact < 0.02
    insulation_exact = lead_exact - total_contacts
    assert abs(volumes[2] - insulation_exact) / insulation_exact < 0.02
    brain_exact = 4.0 / 3.0 * math.pi * R ** 3 - lead_exact
    assert abs(volumes[1] - brain_exact) / brain_exact < 0.02

    # Contact areas against the catalogue, every subdomain closed.
    q = meshquality.quality(grid, boundary, labels, [case_lead_of(lead)])
    assert len(q["contacts"]) == cat.number_of_contacts
    assert q["lead_pieces"] and q["missing_lead_pieces"] == []
    for c in q["contacts"]:
        assert abs(c["relative_error"]) < 0.02, c
    assert all(r["watertight"] for r in q["labels"]), [r for r in q["labels"] if not r["watertight"]]
    assert q["negative_or_zero_volumes"] == 0


def test_same_seed_same_mesh_and_progress():
    image = sphere_labels(n=30, radius=12.0)
    events = []
    m = meshing.mesher(image, (), {"Seed": 5})
    m.AddObserver("ProgressEvent", lambda o, e: events.append(o.GetProgress()))
    a, _ = meshing.run_mesher(m)
    b, _ = mesh(image, Seed=5)
    assert np.array_equal(vtk_to_numpy(a.GetPoints().GetData()), vtk_to_numpy(b.GetPoints().GetData()))
    assert np.array_equal(vtk_to_numpy(a.GetCells().GetConnectivityArray()),
                          vtk_to_numpy(b.GetCells().GetConnectivityArray()))
    assert events[0] == 0.0 and events[-1] == 1.0 and len(events) >= 6
    assert events == sorted(events)


def test_per_label_cell_size_refines_that_label():
    image = sphere_labels(inner=10.0)
    coarse, _ = mesh(image)
    m = meshing.mesher(image)
    m.SetLabelCellSize(2, 1.0)
    fine, _ = meshing.run_mesher(m)
    count = lambda g, l: int((vtk_to_numpy(g.GetCellData().GetArray("label")) == l).sum())
    assert count(fine, 2) > 4 * count(coarse, 2)
    assert m.GetLabelCellSize(2) == 1.0 and m.GetLabelCellSize(1) == 0.0


# -- IO -------------------------------------------------------------------------------

def test_medit_round_trip_is_exact_and_meshio_reads_it(tmp_path):
    import meshio
    labels, lead, *_ = lead_in_sphere(spacing=1.0, radius=8.0)
    grid, boundary = mesh(labels, [lead], LeadCellSize=0.6)
    path = meshfiles.write_medit(grid, boundary, tmp_path / "m.mesh")
    assert not list(tmp_path.glob(".tmp-*"))
    reader = vtkDBSMeditReader()
    reader.SetFileName(str(path))
    reader.Update()
    g2, b2 = reader.GetOutput(), reader.GetBoundaryOutput()
    assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), vtk_to_numpy(g2.GetPoints().GetData()))
    for a, b in ((grid, g2), (boundary, b2)):
        cells = (lambda d: d.GetCells() if hasattr(d, "GetCells") and d.IsA("vtkUnstructuredGrid") else d.GetPolys())
        assert np.array_equal(vtk_to_numpy(cells(a).GetConnectivityArray()),
                              vtk_to_numpy(cells(b).GetConnectivityArray()))
    assert np.array_equal(vtk_to_numpy(grid.GetCellData().GetArray("label")),
                          vtk_to_numpy(g2.GetCellData().GetArray("label")))
    assert np.array_equal(vtk_to_numpy(boundary.GetCellData().GetArray("labels")),
                          vtk_to_numpy(b2.GetCellData().GetArray("labels")))
    assert meshquality.label_names(g2) == meshquality.label_names(grid)
    m = meshio.read(str(path))
    assert len(m.points) == grid.GetNumberOfPoints()
    assert len(m.cells_dict["tetra"]) == grid.GetNumberOfCells()
    assert len(m.cells_dict["triangle"]) == boundary.GetNumberOfCells()
    assert np.array_equal(m.cells_dict["tetra"], vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 4))
    refs = m.cell_data_dict["medit:ref"]["tetra"]
    assert np.array_equal(refs, vtk_to_numpy(grid.GetCellData().GetArray("label")))
    # .vtu through VTK keeps everything.
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    vtu = meshfiles.write_vtu(grid, tmp_path / "m.vtu")
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(str(vtu))
    r.Update()
    assert np.array_equal(vtk_to_numpy(r.GetOutput().GetPoints().GetData()),
                          vtk_to_numpy(grid.GetPoints().GetData()))
    assert meshquality.label_names(r.GetOutput()) == meshquality.label_names(grid)


@pytest.mark.parametrize("text, message", [
    ("Vertices\n1\n0 0 0 0\nEnd\n", "no MeshVersionFormatted"),
    ("MeshVersionFormatted 2\nDimension 3\nVertices\n2\n0 0 0 0\n1 x 0 0\nEnd\n", "line 6: 'x' is not a number"),
    ("MeshVersionFormatted 2\nDimension 3\nVertices\n1\n0 0 0 0\nTetrahedra\n1\n1 2 3 4 1\nEnd\n",
     "uses vertex 2, out of range"),
    ("MeshVersionFormatted 2\nDimension 3\nBanana\n1\n", "unknown keyword 'Banana'"),
    ("MeshVersionFormatted 2\nDimension 3\nVertices\n3\n0 0 0 0\n", "ends early"),
    ("MeshVersionFormatted 2\nDimension 2\n", "Dimension 2"),
])
def test_medit_reader_errors(tmp_path, text, message):
    from dbsplan.errors import ErrorCatcher
    path = tmp_path / "bad.mesh"
    path.write_text(text)
    reader = vtkDBSMeditReader()
    catcher = ErrorCatcher(reader)
    reader.SetFileName(str(path))
    reader.Update()
    assert catcher.messages and message in catcher.messages[-1], catcher.messages


def test_medit_writer_leaves_no_partial_file(tmp_path):
    grid, boundary = mesh(sphere_labels(n=20, radius=7.0))
    with pytest.raises(meshing.MeshingError, match="cannot open"):
        meshfiles.write_medit(grid, boundary, tmp_path / "missing" / "m.mesh")
    from vtkmodules.vtkCommonDataModel import vtkUnstructuredGrid
    bare = vtkUnstructuredGrid()
    bare.ShallowCopy(grid)
    bare.GetCellData().RemoveArray("label")
    with pytest.raises(meshing.MeshingError, match="no 1-component cell array 'label'"):
        meshfiles.write_medit(bare, boundary, tmp_path / "m.mesh")
    assert list(tmp_path.iterdir()) == []


# -- bad input ----------------------------------------------------------------------------

def _fails(image, message, leads=(), **settings):
    with pytest.raises(meshing.MeshingError, match=message):
        meshing.run_mesher(meshing.mesher(image, leads, settings))


def test_bad_inputs():
    sphere = sphere_labels(n=20, radius=7.0)
    empty = vtkImageData()
    _fails(empty, "empty")
    _fails(label_image(np.zeros((10, 10, 10))), "single value 0")
    _fails(label_image(np.ones((10, 10, 10))), "single value 1")
    flat = np.zeros((1, 10, 10))
    flat[0, 3:6, 3:6] = 1
    _fails(label_image(flat), "1 voxels: meshing needs a 3D image")
    big = np.zeros((10, 10, 10), np.int32)
    big[4, 4, 4] = 300
    _fails(label_image(big, dtype=np.int32), r"label 300 at voxel \(4, 4, 4\) is out of range")
    negative = np.zeros((10, 10, 10), np.int16)
    negative[2, 3, 1] = -1
    _fails(label_image(negative, dtype=np.int16), r"label -1 at voxel \(1, 3, 2\)")
    fractional = np.zeros((10, 10, 10), np.float32)
    fractional[5, 5, 5] = 1.5
    _fails(label_image(fractional, dtype=np.float32), "label 1.5")
    nan = np.zeros((10, 10, 10), np.float64)
    nan[1, 1, 1] = np.nan
    _fails(label_image(nan, dtype=np.float64), "label nan")
    for key in ("FacetAngle", "FacetSize", "FacetDistance", "CellSize"):
        _fails(sphere, f"{key} is 0: every meshing criterion must be > 0", **{key: 0.0})
        # Out of range: refused by the setter (the old value kept), not clamped.
        _fails(sphere, rf"{key} -3 is outside \[0, ", **{key: -3.0})
    for value in (0.0, -3.0, 0.5):  # CGAL's refinement ends for a ratio >= 2
        _fails(sphere, rf"CellRadiusEdgeRatio {value:g} is outside \[2, 1e\+06\]",
               CellRadiusEdgeRatio=value)
    _fails(sphere, r"FacetAngle 90 is outside \[0, 30\]", FacetAngle=90.0)
    m = meshing.mesher(sphere)
    catcher = ErrorCatcher(m)
    m.SetFacetAngle(45.0)
    assert m.GetFacetAngle() == 30.0 and "outside [0, 30]" in catcher.messages[-1]
    # Facets far below the voxel (CGAL's edge protection would not end).
    for key in ("FacetSize", "FacetDistance"):
        _fails(sphere, rf"{key} 1e-06 mm is below 0.001 x the smallest voxel \(1 mm\)",
               **{key: 1e-6})
    _fails(sphere, r"would need about .* MiB .* but 1e-06 MiB are available", MemoryLimit=1e-6)


def test_label_that_cgal_cannot_resolve_is_named():
    values = np.zeros((30, 30, 30), np.uint8)
    values[4:26, 4:26, 4:26] = 1
    values[15, 15, 15] = 7  # one voxel: far below the criteria
    # With CGAL's own initial points it is not found, and named.
    _fails(label_image(values), r"label 7 has no tetrahedron in the mesh \(1 voxels\)", SeedEveryPart=False)
    # Seeded (the default), its component gets surface points and cells.
    grid, _ = mesh(label_image(values))
    volumes = volumes_by_label(grid)
    assert 0.0 < volumes[7] < 1.0, volumes


def test_lead_labels_must_match_the_table():
    labels, lead, *_ = lead_in_sphere(spacing=1.0, radius=8.0)
    other = vtkDBSLead()
    other.SetName("X")
    other.SetModelName("Medtronic 3389")
    other.SetTarget(*lead.GetTarget())
    other.SetEntry(*lead.GetEntry())
    _fails(labels, "label 2 should be 'X/insulation' but is 'L/insulation'", [other])
    broken = vtkDBSLead()
    broken.SetName("B")
    _fails(labels, "B", [broken])


def test_quality_reports_a_missing_lead_piece():
    # A mesh whose tip insulation was meshed as brain: the per-label
    # figures still list the insulation, the per-piece check names the tip.
    labels, lead, *_ = lead_in_sphere(spacing=1.0, radius=8.0)
    grid, boundary = mesh(labels, [lead], LeadCellSize=0.6)
    case_lead = case_lead_of(lead)
    q = meshquality.quality(grid, boundary, labels, [case_lead])
    assert q["missing_lead_pieces"] == []
    points, tets, cell_labels, _, _ = meshquality.arrays(grid, boundary)
    axis = np.array(lead.GetEntry()) - np.array(lead.GetTarget())
    axis /= np.linalg.norm(axis)
    s = (points[tets].mean(axis=1) - np.array(lead.GetTarget())) @ axis
    tip = (cell_labels == 2) & (s < 1.5)
    assert tip.any()
    relabelled = vtk_to_numpy(grid.GetCellData().GetArray("label"))
    relabelled[tip] = 1
    grid.GetCellData().GetArray("label").Modified()
    q = meshquality.quality(grid, boundary, labels, [case_lead])
    assert [(p["name"], p["piece"]) for p in q["missing_lead_pieces"]] == [("L/insulation", "s 0–1.5 mm")]
    assert "1 missing: L/insulation s 0–1.5 mm" in meshquality.quality_markdown(q)


def blobs_in_sphere(count=12, radius=1.3, seed=2):
    """A brain sphere (R = 20 mm, 1 mm voxels) holding `count` small balls of
    label 2 (radius 1.3 mm: 7 to 19 voxels each) at random places."""
    n, c = 46, 22.5
    p = world_grid((n, n, n), (1.0,) * 3, (-c, -c, -c))
    values = (np.linalg.norm(p, axis=-1) <= 20.0).astype(np.uint8)
    rng = np.random.default_rng(seed)
    centres = []
    while len(centres) < count:
        q = rng.uniform(-14.0, 14.0, 3)
        if np.linalg.norm(q) < 15.0 and all(np.linalg.norm(q - o) > 5.0 for o in centres):
            centres.append(q)
    for q in centres:
        values[np.linalg.norm(p - q, axis=-1) <= radius] = 2
    return label_image(values, (1.0,) * 3, (-c, -c, -c)), count


def test_every_small_image_component_is_meshed():
    image, count = blobs_in_sphere()
    grid, boundary = mesh(image)
    q = meshquality.quality(grid, boundary, image)
    row = {r["label"]: r for r in q["labels"]}[2]
    assert row["image_components"] == count
    assert row["mesh_components"] == count, row
    assert q["labels_with_fewer_components"] == []
    assert all(r["watertight"] for r in q["labels"])


# -- parallel meshing (TBB) ------------------------------------------------------------------

@pytest.mark.skipif(not vtkDBSTetraMesher.ParallelAvailable(), reason="built without TBB")
def test_parallel_mesh_is_valid():
    # Not equal to the sequential mesh (the thread schedule decides the
    # insertion order); valid: volumes, closed subdomains, positive cells.
    # Facet size 2 mm: at 3 mm the inner sphere (R = 18 mm) loses 1.7 %
    # sequentially and 1.9 ... 2.2 % in parallel runs (a few more facets'
    # (h / R)^2 loss), too close to the 2 % bound; at 2 mm 0.6 / 0.7 ... 0.8 %.
    image = sphere_labels(n=66, radius=30.0, inner=18.0)
    grid, boundary = mesh(image, Parallel=True, FacetSize=2.0)
    volumes = volumes_by_label(grid)
    inner = 4.0 / 3.0 * math.pi * 18.0 ** 3
    shell = 4.0 / 3.0 * math.pi * 30.0 ** 3 - inner
    assert abs(volumes[2] - inner) / inner < 0.02
    assert abs(volumes[1] - shell) / shell < 0.02
    q = meshquality.quality(grid, boundary, image)
    assert all(r["watertight"] for r in q["labels"]) and q["outer_boundary_unmatched_edges"] == 0
    assert q["negative_or_zero_volumes"] == 0


@pytest.mark.skipif(not vtkDBSTetraMesher.ParallelAvailable(), reason="built without TBB")
def test_parallel_lead_mesh_is_valid():
    from dbsplan import catalogue
    labels, lead, *_ = lead_in_sphere(spacing=1.0, radius=10.0)
    grid, boundary = mesh(labels, [lead], LeadCellSize=0.5, Parallel=True)
    case_lead = case_lead_of(lead)
    q = meshquality.quality(grid, boundary, labels, [case_lead])
    assert q["missing_lead_pieces"] == []
    assert len(q["contacts"]) == catalogue.find_model("Medtronic 3389").number_of_contacts
    for c in q["contacts"]:
        assert abs(c["relative_error"]) < 0.02, c
    assert all(r["watertight"] for r in q["labels"]), [r for r in q["labels"] if not r["watertight"]]
    assert q["negative_or_zero_volumes"] == 0
