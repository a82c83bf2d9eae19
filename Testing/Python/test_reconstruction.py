# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""vtkDBSPostOpCTSource + vtkDBSLeadReconstruction on small post-operative
phantoms: bounded errors against the ground truth, the bad inputs (no lead,
wrong units, a tip outside the image, a lead leaving it), the CT->MRI
mapping, and `dbsplan reconstruct` with a case (leads.json pasteable into a
case, reconstruction.md, reconstruction.png)."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from vtkmodules.vtkCommonCore import vtkCommand, vtkPoints
from vtkmodules.vtkCommonMath import vtkMatrix4x4
from vtkmodules.vtkImagingCore import vtkExtractVOI, vtkImageShiftScale

from dbsplan import cli, imageio
from dbsplan.case import load_case
from dbsplan.errors import ReconstructionError
from dbsplan.leads import vtk_lead
from dbsplan.reconstruction import reconstruct
from dbsplan.vtkDBSFilters import (vtkDBSHeadPhantomSource, vtkDBSLeadReconstruction,
                                   vtkDBSPostOpCTSource)

TEMP = Path(os.environ.get("DBSPLAN_TEMP_DIR", "/tmp"))
#: Two bilateral leads, bent (bow mm) away from the straight line, in CT mm.
LEADS = [("Medtronic 3389", (12.5, -2.0, -4.5), (30.0, 15.0, 78.0), (2.0, -1.5, 0.0), 30.0),
         ("Medtronic 3389", (-11.5, -3.5, -3.0), (-32.0, 12.0, 78.0), (-1.0, 1.0, 0.0), -50.0)]


def phantom(spacing=(1.0, 1.0, 1.0), fov=(110.0, 110.0, 190.0), rotation=(0, 0, 0),
            translation=(0, 0, 0)):
    source = vtkDBSHeadPhantomSource()
    source.SetSpacing(*spacing)
    source.SetDimensions(*[int(round(f / s)) for f, s in zip(fov, spacing)])
    source.SetSuperSampling(1)
    source.SetCTRotation(*rotation)
    source.SetCTTranslation(*translation)
    return source


def post_op(source, leads=LEADS):
    post = vtkDBSPostOpCTSource()
    post.SetInputConnection(source.GetOutputPort(1))
    for model, tip, entry, bow, rotation in leads:
        assert post.AddLead(model, tip, entry, bow, rotation) >= 0
    post.Update()
    return post


@pytest.fixture(scope="module")
def scan():
    source = phantom()
    return source, post_op(source)


def truth_point(post, lead, s):
    p, t = [0.0] * 3, [0.0] * 3
    post.GetCentreLinePoint(lead, s, p, t)
    return np.array(p), np.array(t)


def nearest_truth(post, tip):
    d = []
    for lead in range(post.GetNumberOfLeads()):
        g = [0.0] * 3
        post.GetTip(lead, g)
        d.append(np.linalg.norm(np.subtract(tip, g)))
    return int(np.argmin(d)), float(min(d))


def polyline_distance(points, p):
    a, b = points[:-1], points[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return float(np.min(np.linalg.norm(a + u[:, None] * ab - p, axis=1)))


def test_phantom_ground_truth_is_the_bent_path():
    post = vtkDBSPostOpCTSource()
    assert post.AddLead(*LEADS[0]) == 0
    tip = [0.0] * 3
    post.GetTip(0, tip)
    assert np.allclose(tip, LEADS[0][1])
    # The centre line leaves the straight tip-entry line by the bow at mid-length.
    chord = np.subtract(LEADS[0][2], LEADS[0][1])
    length = np.linalg.norm(chord)
    points = vtkPoints()
    post.GetCentreLine(0, 0.5, points)
    pts = np.array([points.GetPoint(i) for i in range(points.GetNumberOfPoints())])
    off = [np.linalg.norm(np.cross(p - LEADS[0][1], chord / length)) for p in pts]
    assert max(off) == pytest.approx(np.linalg.norm(LEADS[0][3]), abs=0.05)
    # Contact centres lie on the curve at their catalogue arc length.
    c = [0.0] * 3
    post.GetContactCentre(0, 0, c)
    p, _ = truth_point(post, 0, 1.5 + 0.75)
    assert np.allclose(c, p)
    # Setters refuse values out of range.
    post.SetContactHU(-5.0)
    assert post.GetContactHU() == 20000.0
    assert post.AddLead("No Such Lead", (0, 0, 0), (0, 0, 50), (0, 0, 0), 0) == -1


def test_leads_found_within_bounds(scan):
    source, post = scan
    rec = vtkDBSLeadReconstruction()
    rec.SetInputConnection(post.GetOutputPort())
    rec.Update()
    assert rec.GetNumberOfLeads() == 2, rec.GetStatusMessage()
    poly = rec.GetOutput()
    for i in range(2):
        tip = [0.0] * 3
        rec.GetTip(i, tip)
        truth, error = nearest_truth(post, tip)
        assert error < 0.3, f"tip error {error:.3f} mm"
        assert rec.GetLeadModel(i) == "Medtronic 3389"
        ids = poly.GetCell(i).GetPointIds()
        line = np.array([poly.GetPoint(ids.GetId(k)) for k in range(ids.GetNumberOfIds())])
        length = rec.GetTrajectoryLength(i)
        assert length > 60.0  # followed out of the skull
        d = [polyline_distance(line, truth_point(post, truth, s)[0])
             for s in np.arange(0.0, length, 1.0)]
        assert np.mean(d) < 0.2 and max(d) < 0.5, f"trajectory {np.mean(d):.3f} / {max(d):.3f} mm"
        axis = [0.0] * 3
        rec.GetAxis(i, axis)
        _, t = truth_point(post, truth, 4.0)
        assert math.degrees(math.acos(min(1.0, float(np.dot(axis, t))))) < 2.0
        for k in range(rec.GetNumberOfContacts(i)):
            c, g = [0.0] * 3, [0.0] * 3
            rec.GetContactCentre(i, k, c)
            post.GetContactCentre(truth, k, g)
            assert np.linalg.norm(np.subtract(c, g)) < 0.3
        # A ring-only model has no orientation to report.
        assert not rec.GetOrientationResolved(i)


def test_a_straight_line_is_not_enough(scan):
    # Degree 1 (a straight line) misses the bow by far more than the default fit.
    source, post = scan
    rec = vtkDBSLeadReconstruction()
    rec.SetInputConnection(post.GetOutputPort())
    rec.SetPolynomialDegree(1)
    rec.Update()
    worst = 0.0
    poly = rec.GetOutput()
    for i in range(rec.GetNumberOfLeads()):
        tip = [0.0] * 3
        rec.GetTip(i, tip)
        truth, _ = nearest_truth(post, tip)
        ids = poly.GetCell(i).GetPointIds()
        line = np.array([poly.GetPoint(ids.GetId(k)) for k in range(ids.GetNumberOfIds())])
        worst = max(worst, max(polyline_distance(line, truth_point(post, truth, s)[0])
                               for s in np.arange(0.0, rec.GetTrajectoryLength(i), 1.0)))
    assert worst > 0.5


def test_merging_bridges_a_thin_shaft(scan):
    # At 1 mm voxels the shaft's voxels above the threshold are not all
    # 26-connected: without MergeDistance a lead falls apart into pieces, and
    # a piece's deep end is taken for a tip.
    source, post = scan
    rec = vtkDBSLeadReconstruction()
    rec.SetInputConnection(post.GetOutputPort())
    rec.SetMergeDistance(0.0)
    rec.Update()
    tips = []
    for i in range(rec.GetNumberOfLeads()):
        tip = [0.0] * 3
        rec.GetTip(i, tip)
        tips.append(nearest_truth(post, tip)[1])
    assert rec.GetNumberOfLeads() != 2 or max(tips) > 1.0


def test_directional_orientation_from_the_marker():
    source = phantom(spacing=(0.5, 0.5, 1.0), fov=(110.0, 110.0, 190.0))
    leads = [("Abbott Infinity 6172",) + LEADS[0][1:4] + (30.0,),
             ("Abbott Infinity 6172",) + LEADS[1][1:4] + (-50.0,)]
    post = post_op(source, leads)
    result = reconstruct(post.GetOutput(), model="Abbott Infinity 6172")
    assert len(result.leads) == 2
    for lead in result.leads:
        truth, error = nearest_truth(post, lead.tip)
        assert error < 0.3
        assert lead.orientation_resolved, lead.note
        difference = (lead.rotation_deg - post.GetLeadRotation(truth) + 180.0) % 360.0 - 180.0
        assert abs(difference) < 15.0, lead.note
    # At 1 mm in-plane spacing the marker is not resolved, and the note says so.
    coarse = reconstruct(post_op(phantom(), leads).GetOutput(), model="Abbott Infinity 6172")
    assert all(not lead.orientation_resolved and "not resolved" in lead.note
               for lead in coarse.leads)


def test_clamping_scanner_is_said(scan):
    source, _ = scan
    post = vtkDBSPostOpCTSource()
    post.SetInputConnection(source.GetOutputPort(1))
    post.SetMaximumHU(3071.0)
    post.AddLead(*LEADS[0])
    post.Update()
    result = reconstruct(post.GetOutput())
    assert len(result.leads) == 1 and "clamped at 3071 HU" in result.leads[0].note
    assert np.linalg.norm(result.leads[0].tip - np.array(LEADS[0][1])) < 1.0


def test_ct_without_leads_says_none_found(scan):
    source, _ = scan
    with pytest.raises(ReconstructionError, match="no lead found"):
        reconstruct(source.GetOutput(1))


def test_ct_in_wrong_units_is_refused(scan):
    _, post = scan
    offset = vtkImageShiftScale()  # HU + 1024: a CT stored with an offset (air 0)
    offset.SetInputConnection(post.GetOutputPort())
    offset.SetShift(1024.0)
    offset.SetOutputScalarTypeToUnsignedShort()
    offset.Update()
    with pytest.raises(ReconstructionError, match="not a CT in HU"):
        reconstruct(offset.GetOutput())


def test_leads_crossing_the_image_border(scan):
    _, post = scan
    extent = post.GetOutput().GetExtent()
    origin, spacing = post.GetOutput().GetOrigin(), post.GetOutput().GetSpacing()
    k = lambda z: int(round((z - origin[2]) / spacing[2]))
    # Top cut at z = 60 mm (inside the skull): both leads leave the image, both found.
    top = vtkExtractVOI()
    top.SetInputConnection(post.GetOutputPort())
    top.SetVOI(extent[0], extent[1], extent[2], extent[3], extent[4], k(60.0))
    top.Update()
    result = reconstruct(top.GetOutput())
    assert len(result.leads) == 2
    assert all(lead.leaves_image and "leaves the image" in lead.note for lead in result.leads)
    # Bottom cut at z = 5 mm: the tips are outside the image, no lead is reported.
    bottom = vtkExtractVOI()
    bottom.SetInputConnection(post.GetOutputPort())
    bottom.SetVOI(extent[0], extent[1], extent[2], extent[3], k(5.0), extent[5])
    bottom.Update()
    with pytest.raises(ReconstructionError, match="tip is outside the image"):
        reconstruct(bottom.GetOutput())


def test_bad_settings_and_abort(scan):
    _, post = scan
    rec = vtkDBSLeadReconstruction()
    rec.SetMetalFraction(5.0)
    assert rec.GetMetalFraction() == 0.1
    rec.SetPolynomialDegree(0)
    assert rec.GetPolynomialDegree() == 3
    rec.SetInputConnection(post.GetOutputPort())
    messages = []
    rec.AddObserver(vtkCommand.ErrorEvent, lambda o, e: messages.append(e))
    rec.GetExecutive().AddObserver(vtkCommand.ErrorEvent, lambda o, e: None)

    def stop(caller, event):
        caller.SetAbortExecute(1)
    rec.AddObserver(vtkCommand.ProgressEvent, stop)
    rec.Update()
    assert messages and rec.GetNumberOfLeads() == 0


def test_cli_reconstruct_against_a_plan(tmp_path_factory):
    # The CT in its own frame (rotated, shifted), the plan in the MRI frame.
    source = phantom(rotation=(4.0, -3.0, 6.0), translation=(3.0, -5.0, 8.0))
    post = post_op(source)
    folder = tmp_path_factory.mktemp("reconstruct", numbered=True)
    ct_path = imageio.write_image(post.GetOutput(), folder / "postop_ct.nii.gz")
    matrix = vtkMatrix4x4()
    source.GetCTToMRIMatrix(matrix)
    m = np.array([[matrix.GetElement(r, c) for c in range(4)] for r in range(4)])
    (folder / "matrix.json").write_text(json.dumps(m.tolist()))
    # Planned: the implanted tips moved 1 mm along x (MRI frame), straight to the entry.
    planned = []
    for i, (model, tip, entry, _, _) in enumerate(LEADS):
        t = m[:3, :3] @ np.array(tip) + m[:3, 3] - np.array([1.0, 0.0, 0.0])
        e = m[:3, :3] @ np.array(entry) + m[:3, 3]
        planned.append({"name": f"plan{i}", "model": model, "target": t.tolist(), "entry": e.tolist(),
                        "contacts": [{"index": 1, "state": "cathode", "amplitude": -2.0, "unit": "V"}]})
    case = {"version": 1, "name": "postop", "inputs": {"phantom": {"dimensions": [48, 48, 48]}},
            "leads": planned, "outputs": ["mri"]}
    case_path = folder / "case.json"
    case_path.write_text(json.dumps(case))
    out = folder / "result" / "leads.json"
    assert cli.main(["reconstruct", str(ct_path), "--case", str(case_path), "--ct-to-mri",
                     str(folder / "matrix.json"), "-o", str(out), "-q"]) == 0
    leads = json.loads(out.read_text())["leads"]
    assert len(leads) == 2
    text = (out.parent / "reconstruction.md").read_text()
    assert "## Lead reconstruction" in text and "radial (mm)" in text
    assert (out.parent / "reconstruction.png").stat().st_size > 10000
    for lead in leads:
        j = int(lead["name"][4])  # plan<j>_actual
        plan = np.array(planned[j]["target"])
        assert np.linalg.norm(np.array(lead["tip"]) - plan) == pytest.approx(1.0, abs=0.3)
        assert lead["contacts"] == planned[j]["contacts"]
    # Pasted into a case, the leads load and build as vtkDBSLead (the field can use them).
    case["leads"] = leads
    case_path.write_text(json.dumps(case))
    for lead in load_case(case_path).leads:
        assert vtk_lead(lead).Validate()
        assert lead.trajectory and lead.tip
    # Bad inputs are one line, exit 2, and the leads file is never an input.
    assert cli.main(["reconstruct", str(ct_path), "-o", str(ct_path)]) == 2
    assert cli.main(["reconstruct", str(ct_path), "--model", "Nope", "-o", str(out)]) == 2
    (folder / "scaled.json").write_text(json.dumps((2.0 * np.eye(4)).tolist()))
    assert cli.main(["reconstruct", str(ct_path), "--ct-to-mri", str(folder / "scaled.json"),
                     "-o", str(out)]) == 2


def test_cli_reconstruct_a_dicom_ct_series(tmp_path):
    # The same post-operative CT as a DICOM series (LPS, shuffled file names,
    # a second series in the folder): the leads found equal those of the
    # NIfTI file, so the reader's geometry reaches the reconstruction intact.
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from dicom_series import Series

    source = phantom(spacing=(1.5, 1.5, 1.5), rotation=(4.0, -3.0, 6.0))
    post = post_op(source)
    image = post.GetOutput()
    nifti = imageio.write_image(image, tmp_path / "postop_ct.nii.gz")
    dims = image.GetDimensions()
    hu = vtk_to_numpy(image.GetPointData().GetScalars()).reshape(dims[::-1])
    ras = np.array([[image.GetDirectionMatrix().GetElement(r, c) for c in range(3)]
                    for r in range(3)])
    lps = np.diag([-1.0, -1.0, 1.0])
    origin = lps @ np.array(image.GetOrigin())
    stored = np.clip(np.rint(hu), -32768, 32767).astype(np.int16)
    folder = tmp_path / "dicom"
    Series(stored, spacing=image.GetSpacing(), origin=origin, axes=lps @ ras, modality="CT",
           number=3, description="postop CT").write(folder, shuffle=True, prefix="CT")
    Series(stored[:8], spacing=image.GetSpacing(), origin=origin, axes=lps @ ras, modality="CT",
           number=4, description="scout").write(folder, prefix="SC")
    from_nifti, from_dicom = tmp_path / "a" / "leads.json", tmp_path / "b" / "leads.json"
    assert cli.main(["reconstruct", str(nifti), "-o", str(from_nifti), "-q"]) == 0
    # Two series in the folder: refused without --series, in one line.
    assert cli.main(["reconstruct", str(folder), "-o", str(from_dicom), "-q"]) == 2
    assert cli.main(["reconstruct", str(nifti), "--series", "3", "-o", str(from_dicom)]) == 2
    assert cli.main(["reconstruct", str(folder), "--series", "3", "-o", str(from_dicom),
                     "-q"]) == 0
    a = json.loads(from_nifti.read_text())["leads"]
    b = json.loads(from_dicom.read_text())["leads"]
    assert len(a) == len(b) == 2
    for la, lb in zip(sorted(a, key=lambda l: l["tip"]), sorted(b, key=lambda l: l["tip"])):
        assert np.linalg.norm(np.subtract(la["tip"], lb["tip"])) < 0.05
        assert np.linalg.norm(np.subtract(la["entry"], lb["entry"])) < 0.05
