# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""CT -> MRI registration (vtkDBSRigidRegistration), fiducial fits, the
phantom frame's rods, Leksell frame coordinates, `dbsplan register` and its
one-line errors (Documentation/Registration.md)."""
import json
import subprocess
import sys

import numpy as np
import pytest
from vtkmodules.vtkCommonCore import vtkCommand, vtkPoints
from vtkmodules.vtkCommonDataModel import vtkImageData
from vtkmodules.vtkCommonTransforms import vtkLandmarkTransform

from dbsplan import frame, imageio
from dbsplan.errors import ErrorCatcher
from dbsplan.registration import (RegistrationError, apply, detect_rods, fiducial_errors,
                                  fit_affine, fit_rigid, register_frame, register_images)
from dbsplan.vtkDBSFilters import vtkDBSHeadPhantomSource
from dbsplan.vtkDBSRegistration import vtkDBSRigidRegistration
from localiser_rods import draw_rods
from vtkmodules.vtkCommonMath import vtkMatrix4x4


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True)


def phantom(dims=(72, 72, 72), spacing=2.8, rotation=(6, -4, 8), translation=(5, -7, 9), frame_on=True):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(*dims)
    p.SetSpacing(spacing, spacing, spacing)
    p.SetCTRotation(*rotation)
    p.SetCTTranslation(*translation)
    p.SetFrame(frame_on)
    out = {}
    for port, name in ((0, "mri"), (1, "ct"), (2, "labels")):
        p.Update(port)
        image = vtkImageData()
        image.DeepCopy(p.GetOutput(port))
        out[name] = image
    m = vtkMatrix4x4()
    p.GetCTToMRIMatrix(m)
    out["truth"] = np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])
    return out


def brain_points(labels):
    values = imageio.scalars(labels)
    k, j, i = np.nonzero((values >= 4) & (values <= 8))
    ijk = np.stack([i, j, k, np.ones_like(i)], axis=1).astype(float)
    return (ijk @ imageio.voxel_to_world(labels).T)[:, :3]


def tre(estimate, truth, mri_points):
    """Mean and max distance between where each MRI brain point is sent in the CT."""
    a = apply(np.linalg.inv(estimate), mri_points)
    b = apply(np.linalg.inv(truth), mri_points)
    d = np.linalg.norm(a - b, axis=1)
    return d.mean(), d.max()


@pytest.fixture(scope="module")
def small():
    return phantom()


# --- intensity-based -----------------------------------------------------------


def test_recovers_known_rigid_motion_on_small_phantom(small):
    result = register_images(small["mri"], small["ct"])
    mean, worst = tre(result.ct_to_mri, small["truth"], brain_points(small["labels"]))
    start_mean, _ = tre(result.initial_ct_to_mri, small["truth"], brain_points(small["labels"]))
    # 2.8 mm voxels: a fortieth of a voxel on average (measured 0.062 mm,
    # max 0.11; 0.46 mm with ITK's relaxation 0.5 and box-corner scales,
    # 0.17 with the head-point scales alone); the start is several mm off.
    assert mean < 0.15 and worst < 0.3, (mean, worst)
    assert start_mean > 5.0
    assert result.iterations > 0 and result.seconds > 0 and result.metric < 0
    r = result.ct_to_mri[:3, :3]
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9)
    # The output is the CT on the MRI grid: bone where the MRI's skull is,
    # and the frame's posts (1500 HU), which the metric reads as air.
    assert result.ct_in_mri.GetDimensions() == small["mri"].GetDimensions()
    assert imageio.scalars(result.ct_in_mri).max() > 1400


def test_oblique_direction_matrices_are_honoured(small):
    # The same CT voxels with a direction matrix (and origin) that moves the
    # CT world by a known rigid map G (10 deg about y, then a shift):
    # ct_to_mri becomes truth . G^-1.
    g = np.eye(4)
    c, s = np.cos(np.radians(10)), np.sin(np.radians(10))
    g[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    g[:3, 3] = [10, -4, 6]
    ct = vtkImageData()
    ct.DeepCopy(small["ct"])
    v2w = g @ imageio.voxel_to_world(small["ct"])
    d = v2w[:3, :3] / np.array(ct.GetSpacing())
    ct.SetDirectionMatrix(*d.ravel())
    ct.SetOrigin(*v2w[:3, 3])
    truth = small["truth"] @ np.linalg.inv(g)
    result = register_images(small["mri"], ct)
    mean, _ = tre(result.ct_to_mri, truth, brain_points(small["labels"]))
    assert mean < 1.0, mean


def test_abort_stops_with_an_error(small):
    f = vtkDBSRigidRegistration()
    catcher = ErrorCatcher(f)
    f.SetFixedData(small["mri"])
    f.SetMovingData(small["ct"])
    f.AddObserver(vtkCommand.ProgressEvent, lambda o, e: o.AbortExecuteOn() if o.GetProgress() > 0.1 else None)
    f.Update()
    assert any("aborted" in m for m in catcher.messages), catcher.messages


def test_setters_reject_out_of_range_values():
    f = vtkDBSRigidRegistration()
    catcher = ErrorCatcher(f)
    f.SetNumberOfLevels(9)
    f.SetSamplingFraction(0.0)
    assert f.GetNumberOfLevels() == 3 and f.GetSamplingFraction() == pytest.approx(0.1)
    assert len(catcher.messages) == 2 and "[1, 6]" in catcher.messages[0]


def test_empty_image_is_one_line_error(small):
    with pytest.raises(RegistrationError, match="empty"):
        register_images(vtkImageData(), small["ct"])


def test_images_that_do_not_overlap(small):
    # A CT holding only a small corner of the head: its centre of mass
    # cannot bring it onto the MRI's head.
    ct = vtkImageData()
    ct.DeepCopy(small["ct"])
    hu = imageio.scalars(ct)
    hu[:] = -1000
    hu[:6, :6, :6] = 40  # a cube of soft tissue in a corner, far from anything
    mri = vtkImageData()
    mri.DeepCopy(small["mri"])
    with pytest.raises(RegistrationError, match="do not overlap"):
        register_images(mri, ct, minimum_overlap=0.5)


def test_wrong_units(small):
    ct = vtkImageData()
    ct.DeepCopy(small["ct"])
    ct.SetSpacing(0.0036, 0.0036, 0.0036)  # metres
    with pytest.raises(RegistrationError, match=r"outside \[0.05, 20\] mm"):
        register_images(small["mri"], ct)
    # An MRI given as the CT: no air at -1000 HU.
    with pytest.raises(RegistrationError, match="not in Hounsfield units"):
        register_images(small["mri"], small["mri"])


# --- paired points ---------------------------------------------------------------


def random_rigid(rng, degrees=30.0, shift=40.0):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(-degrees, degrees))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    m[:3, 3] = rng.uniform(-shift, shift, 3)
    return m


def test_fits_of_exact_points_have_zero_fre():
    rng = np.random.default_rng(4)
    p = rng.uniform(-80, 80, (8, 3))
    m = random_rigid(rng)
    q = apply(m, p)
    assert np.allclose(fit_rigid(p, q), m, atol=1e-9)
    assert fiducial_errors(fit_rigid(p, q), p, q).max() < 1e-9
    a = np.eye(4)
    a[:3, :3] = rng.normal(size=(3, 3)) + 2 * np.eye(3)
    a[:3, 3] = [3, -2, 7]
    assert np.allclose(fit_affine(p, apply(a, p)), a, atol=1e-9)
    # The same rigid fit as VTK's landmark transform (Horn's quaternions).
    src, dst = vtkPoints(), vtkPoints()
    for x, y in zip(p, q):
        src.InsertNextPoint(*x)
        dst.InsertNextPoint(*y)
    landmark = vtkLandmarkTransform()
    landmark.SetSourceLandmarks(src)
    landmark.SetTargetLandmarks(dst)
    landmark.SetModeToRigidBody()
    landmark.Update()
    vtk_m = np.array([[landmark.GetMatrix().GetElement(r, c) for c in range(4)] for r in range(4)])
    assert np.allclose(vtk_m, m, atol=1e-6)


def test_noisy_points_give_the_expected_fre():
    # Isotropic localisation noise sigma per axis on N points: the expected
    # mean squared FRE is 3 sigma^2 (1 - k / (3N)) with k = 6 parameters for
    # the rigid fit and 12 for the affine (Fitzpatrick, West and Maurer,
    # IEEE TMI 17(5), 1998, eq. 10 for the rigid case).
    rng = np.random.default_rng(7)
    sigma, n, trials = 0.5, 6, 3000
    rigid, affine = [], []
    for _ in range(trials):
        p = rng.uniform(-80, 80, (n, 3))
        q = apply(random_rigid(rng), p) + rng.normal(0, sigma, (n, 3))
        rigid.append(np.mean(fiducial_errors(fit_rigid(p, q), p, q) ** 2))
        affine.append(np.mean(fiducial_errors(fit_affine(p, q), p, q) ** 2))
    assert np.mean(rigid) == pytest.approx(3 * sigma ** 2 * (1 - 6 / (3 * n)), rel=0.05)
    assert np.mean(affine) == pytest.approx(3 * sigma ** 2 * (1 - 12 / (3 * n)), rel=0.05)


def test_degenerate_point_sets_are_refused():
    line = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3.0]])
    with pytest.raises(RegistrationError, match="collinear"):
        fit_rigid(line, line)
    plane = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0], [2, 3, 0]])
    with pytest.raises(RegistrationError, match="coplanar"):
        fit_affine(plane, plane)
    with pytest.raises(RegistrationError, match="at least 3"):
        fit_rigid(line[:2], line[:2])


# --- frame rods ------------------------------------------------------------------


@pytest.fixture(scope="module")
def framed_ct():
    # A field of view that holds all four posts (y down to -120 mm).
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(84, 100, 66)
    p.SetSpacing(2.5, 2.7, 2.5)
    p.SetSuperSampling(1)
    p.Update(1)
    ct = vtkImageData()
    ct.DeepCopy(p.GetOutput(1))
    return ct


def test_rods_are_detected_in_the_phantom_ct(framed_ct):
    rods = detect_rods(framed_ct)
    assert len(rods) == 4
    # The phantom draws its posts without partial volume (a voxel is in or
    # out by its centre), so positions are quantised to the 2.5-2.7 mm grid.
    for rod in rods:
        assert abs(abs(rod.direction[2]) - 1) < 1e-3       # vertical
        assert abs(abs(rod.centre[0]) - 88) < 1.25         # x = +-88
        assert abs(abs(rod.centre[1] + 12) - 104) < 1.35   # y = -12 +- 104
        assert rod.length == pytest.approx(140, abs=2.6)   # z from -60 to 80
        assert rod.radius == pytest.approx(4, abs=1.0)
    # Without the frame there is no rod (the skull is not one).
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(84, 100, 66)
    p.SetSpacing(2.5, 2.7, 2.5)
    p.SetSuperSampling(1)
    p.FrameOff()
    p.Update(1)
    assert detect_rods(p.GetOutput(1)) == []


def test_frame_registration_recovers_a_moved_ct(framed_ct):
    geometry = frame.load_geometry("phantom_posts")
    fr = register_frame(framed_ct, geometry)
    expected = np.eye(4)
    expected[:3, 3] = [0, 12, 0]  # the phantom's frame centre is at CT (0, -12, 0)
    assert np.allclose(fr.ct_to_frame, expected, atol=0.3)
    assert fr.fre_rms_mm < 1.5 and len(fr.fiducials) == 8
    # Move the CT's world by G (direction + origin): ct_to_frame = expected . G^-1.
    g = random_rigid(np.random.default_rng(2), degrees=12, shift=15)
    ct = vtkImageData()
    ct.DeepCopy(framed_ct)
    v2w = g @ imageio.voxel_to_world(framed_ct)
    ct.SetDirectionMatrix(*(v2w[:3, :3] / np.array(ct.GetSpacing())).ravel())
    ct.SetOrigin(*v2w[:3, 3])
    moved = register_frame(ct, geometry)
    truth = expected @ np.linalg.inv(g)
    centre = np.array([0.0, -12.0, 0.0])  # target error at the frame centre and 60 mm around it
    probes = apply(g, centre + 60 * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)]))
    error = np.linalg.norm(apply(moved.ct_to_frame, probes) - apply(truth, probes), axis=1)
    assert error.max() < 1.0, error


@pytest.fixture(scope="module")
def drawn_rods_ct():
    # The phantom's posts redrawn with partial volume (localiser_rods.py),
    # the frame 0.9 mm up and 0.6 mm right of its usual place: the rod ends
    # fall 0.35 and 0.9 of a 2.5 mm slice past the voxel centres below them.
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(84, 100, 80)
    p.SetSpacing(2.5, 2.7, 2.5)
    p.SetSuperSampling(1)
    p.FrameOff()
    p.Update(1)
    ct = vtkImageData()
    ct.DeepCopy(p.GetOutput(1))
    frame_to_world = np.eye(4)
    frame_to_world[:3, 3] = [0.6, -12.0, 0.9]
    draw_rods(ct, frame.load_geometry("phantom_posts"), frame_to_world, supersample=6)
    return ct, frame_to_world


def test_rod_ends_and_axes_are_sub_voxel(drawn_rods_ct):
    ct, frame_to_world = drawn_rods_ct
    rods = detect_rods(ct)
    assert len(rods) == 4
    for rod in rods:
        # Measured: lengths 139.9-140.1 mm, axes within 0.05 mm of x =
        # 0.6 +- 88. From whole voxels (the extreme voxel centres +- half a
        # slice, unweighted centroids) the axes were 0.15 mm off and the
        # frame centre 0.98 mm (0.065 now).
        assert rod.length == pytest.approx(140, abs=0.3), rod.length
        assert abs(abs(rod.centre[0] - 0.6) - 88) < 0.1, rod.centre
    fr = register_frame(ct, frame.load_geometry("phantom_posts"))
    probes = apply(frame_to_world, 60 * np.vstack([np.zeros(3), np.eye(3), -np.eye(3)]))
    error = np.linalg.norm(apply(fr.ct_to_frame, probes) - apply(np.linalg.inv(frame_to_world), probes), axis=1)
    assert error.max() < 0.15 and fr.fre_rms_mm < 0.2, (error, fr.fre_rms_mm)


def test_rods_do_not_depend_on_the_ct_world_orientation(drawn_rods_ct):
    # The same voxels under a rotated direction matrix: the same rods, moved.
    ct, _ = drawn_rods_ct
    g = random_rigid(np.random.default_rng(5), degrees=10, shift=12)
    moved = vtkImageData()
    moved.DeepCopy(ct)
    v2w = g @ imageio.voxel_to_world(ct)
    moved.SetDirectionMatrix(*(v2w[:3, :3] / np.array(ct.GetSpacing())).ravel())
    moved.SetOrigin(*v2w[:3, 3])
    before = sorted(detect_rods(ct), key=lambda r: tuple(np.round(r.centre)))
    after = [min(detect_rods(moved), key=lambda r: np.linalg.norm(r.centre - apply(g, [b.centre])[0]))
             for b in before]
    for b, a in zip(before, after):
        # (Half a voxel along the rod was once taken with the world
        # direction against the index spacing: the lengths changed with g.)
        assert a.length == pytest.approx(b.length, abs=1e-6)
        assert np.allclose(apply(g, [b.start, b.end]), [a.start, a.end], atol=1e-6) or \
            np.allclose(apply(g, [b.start, b.end]), [a.end, a.start], atol=1e-6)


def test_two_of_four_posts_in_view():
    # The demo's field of view (216 mm) holds only the two anterior posts;
    # they fit the posterior pair as well, and the frame centre nearest the
    # CT's centre tells the right pairing.
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(96, 96, 96)
    p.SetSpacing(2.25, 2.25, 2.25)
    p.SetSuperSampling(1)
    p.Update(1)
    fr = register_frame(p.GetOutput(1), frame.load_geometry("phantom_posts"))
    assert len(fr.rods) == 2
    assert {f["name"].rsplit(" ", 1)[0] for f in fr.fiducials} == {"right anterior", "left anterior"}
    assert np.allclose(fr.ct_to_frame[:3, 3], [0, 12, 0], atol=1.0)


def test_too_few_rods_is_one_line_error(small):
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(40, 40, 40)
    p.SetSpacing(4, 4, 4)
    p.FrameOff()
    p.Update(1)
    with pytest.raises(RegistrationError, match="found 0 localiser rod"):
        register_frame(p.GetOutput(1), frame.load_geometry("phantom_posts"))


# --- frame coordinates -----------------------------------------------------------


def test_leksell_convention_and_round_trips():
    # The frame centre is (100, 100, 100); X grows to the left, Y anterior, Z inferior.
    assert np.allclose(frame.leksell_from_frame_mm([0, 0, 0]), [100, 100, 100])
    assert np.allclose(frame.leksell_from_frame_mm([10, 20, 30]), [90, 120, 70])
    rng = np.random.default_rng(3)
    m = random_rigid(rng)
    for p in rng.uniform(-90, 90, (20, 3)):
        assert np.allclose(frame.frame_mm_from_leksell(frame.leksell_from_frame_mm(p)), p)
        assert np.allclose(frame.world_from_leksell(frame.leksell_from_world(p, m), m), p)
    # Vertical trajectory: ring 90, arc 90; entry anterior of the target: ring < 90.
    target = np.array([112.0, 97.0, 104.0])
    assert np.allclose(frame.ring_arc_deg(target, target + [0, 0, -50]), (90, 90))
    ring, arc = frame.ring_arc_deg(target, target + [0, 30, -50])
    assert ring < 90 and arc == pytest.approx(90)
    ring, arc = frame.ring_arc_deg(target, target + [-20, 0, -50])  # entry to the right (X smaller)
    assert arc > 90 and ring == pytest.approx(90)
    for ring, arc in rng.uniform(20, 160, (20, 2)):
        entry = frame.entry_from_ring_arc(target, ring, arc, 70.0)
        assert np.linalg.norm(entry - target) == pytest.approx(70.0)
        assert np.allclose(frame.ring_arc_deg(target, entry), (ring, arc))


def test_bad_frame_geometry(tmp_path):
    bad = tmp_path / "frame.json"
    bad.write_text(json.dumps({"rods": [{"from": [0, 0, 0], "to": [0, 0, 1]}, {"from": [1, 0, 0], "to": [1, 0, 50]}]}))
    with pytest.raises(frame.FrameError, match=r"rods\[0\]: the rod is 1.0 mm long"):
        frame.load_geometry(bad)
    with pytest.raises(frame.FrameError, match="no such frame geometry"):
        frame.load_geometry("no_such_frame")


# --- command line ----------------------------------------------------------------


def test_cli_register_writes_matrix_and_picture(tmp_path, small):
    imageio.write_image(small["mri"], tmp_path / "mri.nii.gz")
    imageio.write_image(small["ct"], tmp_path / "ct.nii.gz")
    out = tmp_path / "ct_to_mri.json"
    r = run_cli("register", tmp_path / "mri.nii.gz", tmp_path / "ct.nii.gz", "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    m = np.array(data["ct_to_mri"])
    mean, _ = tre(m, small["truth"], brain_points(small["labels"]))
    assert mean < 1.0
    assert data["iterations"] > 0 and data["seconds"] > 0 and "metric" in data
    assert (tmp_path / "registration_check.png").stat().st_size > 1000


def test_cli_register_errors_are_one_line(tmp_path, small):
    imageio.write_image(small["mri"], tmp_path / "mri.nii.gz")
    r = run_cli("register", tmp_path / "mri.nii.gz", tmp_path / "mri.nii.gz", "-o", tmp_path / "x.json")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "Hounsfield" in r.stderr
    r = run_cli("register", tmp_path / "mri.nii.gz", tmp_path / "missing.nii.gz", "-o", tmp_path / "x.json")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.json").exists()


# --- case files --------------------------------------------------------------------


def test_case_leads_in_frame_coordinates(tmp_path):
    from dbsplan.case import frame_to_mri, load_case
    from dbsplan.errors import CaseError
    ct_to_frame = [[1, 0, 0, 0], [0, 1, 0, 12], [0, 0, 1, 0], [0, 0, 0, 1]]
    result = tmp_path / "ct_to_mri.json"
    result.write_text(json.dumps({"ct_to_frame": ct_to_frame}))
    case = {"inputs": {"phantom": {"dimensions": [32, 32, 32], "spacing": [6, 6, 6]},
                       "ct_to_frame": "ct_to_mri.json"},
            "leads": [{"name": "left", "model": "Medtronic 3389", "target_frame": [112, 97, 104],
                       "ring_arc_deg": [65, 80], "entry_distance_mm": 70},
                      {"name": "right", "model": "Medtronic 3389", "target": [12, -3, -4],
                       "entry": [35, 25, 62]}],
            "outputs": ["mri"]}
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    loaded = load_case(path)
    to_frame = np.linalg.inv(frame_to_mri(loaded))
    left = frame.lead_in_frame(loaded.leads[0].target, loaded.leads[0].entry, to_frame)
    assert np.allclose(left["target"], [112, 97, 104], atol=1e-9)
    assert (left["ring_deg"], left["arc_deg"]) == (pytest.approx(65), pytest.approx(80))
    assert np.linalg.norm(np.subtract(loaded.leads[0].entry, loaded.leads[0].target)) == pytest.approx(70)
    # Leksell X grows to the patient's left: X = 112 is 12 mm left of the centre,
    # so in the phantom's CT (frame centre at CT (0, -12, 0)) x = -12, then through ct_to_mri.
    ct_point = np.array([-12.0, -3.0 - 12.0, -4.0, 1.0])
    p = vtkDBSHeadPhantomSource()
    m = vtkMatrix4x4()
    p.GetCTToMRIMatrix(m)
    truth = np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])
    assert np.allclose(loaded.leads[0].target, (truth @ ct_point)[:3], atol=1e-9)
    # Frame coordinates without a frame registration: one line naming the key.
    del case["inputs"]["ct_to_frame"]
    path.write_text(json.dumps(case))
    with pytest.raises(CaseError, match=r"leads\[0\]\.target_frame: frame coordinates need inputs.ct_to_frame"):
        load_case(path)
    case["leads"][0]["target"] = [1, 2, 3]
    path.write_text(json.dumps(case))
    with pytest.raises(CaseError, match="cannot be combined"):
        load_case(path)
