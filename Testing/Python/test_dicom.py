# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""DICOM series through vtkDBSDICOMSeriesReader (dbsplan.dicom).

Series are written at test time (dicom_series.py, pydicom) with a known
geometry and known values: oblique, shuffled file names, rescaled CT,
enhanced multi-frame, a stray file in the folder. Each is checked against
the truth and against dcm2niix (the field's reference converter) voxel by
voxel in world coordinates. Broken series must be refused in one line
naming the cause; the real files pydicom ships (Debian python3-pydicom)
are read too, compressed transfer syntaxes against their uncompressed twin.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import write_case
from dicom_series import Series, random_volume, rotation
from dbsplan import dicom, imageio
from dbsplan.errors import ImageIOError

PYDICOM_FILES = Path("/usr/lib/python3/dist-packages/pydicom/data/test_files")


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "dbsplan", *map(str, args)],
                          capture_output=True, text=True)


def dcm2niix(folder, out):
    """The folder converted by dcm2niix, read through our NIfTI reader."""
    out.mkdir(parents=True, exist_ok=True)
    result = subprocess.run(["dcm2niix", "-z", "n", "-b", "n", "-f", "ref", "-o", str(out),
                             str(folder)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    files = sorted(out.glob("ref*.nii"))
    assert len(files) == 1, (files, result.stdout)
    return imageio.read_image(files[0])


def assert_same_world_image(ours, reference, atol=1e-3):
    """Every voxel of `ours` lies on a voxel centre of `reference` (same
    world point within 1e-3 voxel) with the same value."""
    a = imageio.voxel_to_world(ours)
    b = imageio.voxel_to_world(reference)
    ni, nj, nk = ours.GetDimensions()
    k, j, i = np.meshgrid(np.arange(nk), np.arange(nj), np.arange(ni), indexing="ij")
    ijk = np.stack([i.ravel(), j.ravel(), k.ravel(), np.ones(i.size)])
    theirs = np.linalg.solve(b, a @ ijk)[:3]
    index = np.rint(theirs)
    assert np.abs(theirs - index).max() < 1e-3, "voxel centres differ"
    dims = np.array(reference.GetDimensions())[:, None]
    assert (index >= 0).all() and (index < dims).all(), "voxels outside the reference"
    index = index.astype(int)
    mine = imageio.scalars(ours).astype(float).ravel()
    ref = imageio.scalars(reference).astype(float)[index[2], index[1], index[0]]
    np.testing.assert_allclose(mine, ref, atol=atol)
    assert np.prod(ours.GetDimensions()) == np.prod(reference.GetDimensions())


def assert_truth(image, series, atol=1e-6):
    np.testing.assert_allclose(imageio.voxel_to_world(image), series.voxel_to_ras(), atol=1e-4)
    np.testing.assert_allclose(imageio.scalars(image), series.values(), atol=atol)


# -- geometry and values --------------------------------------------------------


def test_oblique_series_with_shuffled_names_and_a_stray_file(tmp_path):
    s = Series(random_volume((7, 6, 9)), spacing=(0.9, 1.1, 2.5), origin=(-40.0, 25.0, -10.0),
               axes=rotation(12.0, -8.0, 20.0), modality="MR", number=4, description="T1 oblique")
    folder = tmp_path / "dicom"
    s.write(folder, shuffle=True, seed=5)
    (folder / "notes.txt").write_text("scanned on Tuesday\n")
    (folder / "sub").mkdir()
    (folder / "sub" / "junk.dcm").write_bytes(b"\0" * 200 + b"not DICOM")
    info = {}
    image = imageio.read_image(folder, info)
    assert_truth(image, s)
    assert info["orientation"] == dicom.ORIENTATION
    assert info["dicom"].number == 4 and info["dicom"].description == "T1 oblique"
    assert any("2 file(s)" in w for w in info["warnings"]), info["warnings"]
    assert_same_world_image(image, dcm2niix(folder, tmp_path / "ref"))


def test_axial_lps_stack_reads_as_ras(tmp_path):
    # An axial stack as scanners write it: rows toward patient left (+x LPS),
    # columns toward posterior (+y LPS): i runs to the left, j to posterior.
    s = Series(random_volume((5, 8, 6)), spacing=(0.5, 0.5, 1.0), origin=(-10.0, -20.0, 30.0))
    s.write(tmp_path / "axial")
    image = imageio.read_image(tmp_path / "axial")
    m = imageio.voxel_to_world(image)
    np.testing.assert_allclose(m[:3, 3], [10.0, 20.0, 30.0])       # LPS (-10,-20,30) in RAS
    np.testing.assert_allclose(m[:3, :3], np.diag([-0.5, -0.5, 1.0]), atol=1e-12)
    assert dicom.axis_letters(tuple(image.GetDirectionMatrix().GetData()))[0] == "LPS"


def test_ct_rescale_gives_hounsfield_units(tmp_path):
    stored = random_volume((6, 5, 7), low=0, high=3000).astype(np.uint16)
    s = Series(stored, spacing=(0.7, 0.7, 1.25), modality="CT", slope=1.0, intercept=-1024.0,
               axes=rotation(0.0, 0.0, 3.0), description="CT head")
    s.write(tmp_path / "ct", shuffle=True)
    image = imageio.read_image(tmp_path / "ct")
    assert_truth(image, s)
    assert imageio.scalars(image).min() < 0          # air below zero: HU, not stored values
    assert_same_world_image(image, dcm2niix(tmp_path / "ct", tmp_path / "ref"))


def test_non_integer_rescale_gives_float_values(tmp_path):
    s = Series(random_volume((4, 5, 6), low=0, high=4000).astype(np.uint16), modality="CT",
               slope=0.25, intercept=-1000.5)
    s.write(tmp_path / "ct")
    image = imageio.read_image(tmp_path / "ct")
    assert image.GetScalarTypeAsString() in ("float", "double")
    assert_truth(image, s, atol=1e-3)
    assert_same_world_image(image, dcm2niix(tmp_path / "ct", tmp_path / "ref"))


def test_an_rle_compressed_oblique_ct_volume(tmp_path):
    """Every slice RLE-compressed (pydicom's encoder): decoded through GDCM
    into the true values and geometry, as dcm2niix reads it."""
    from pydicom.uid import RLELossless
    s = Series(random_volume((5, 6, 7)), axes=rotation(5.0, 10.0, -20.0), modality="CT",
               intercept=-1024.0, spacing=(0.6, 0.7, 1.5))
    s.write(tmp_path / "rle", shuffle=True, extra=lambda ds, k: ds.compress(RLELossless))
    info = {}
    image = imageio.read_image(tmp_path / "rle", info)
    assert info["dicom"].transfer_syntax == RLELossless
    assert_truth(image, s)
    assert_same_world_image(image, dcm2niix(tmp_path / "rle", tmp_path / "ref"))


def test_a_rescale_that_varies_per_slice_is_applied_per_slice(tmp_path):
    stored = random_volume((5, 4, 6), low=0, high=1000).astype(np.uint16)
    s = Series(stored, modality="CT", intercept=-1024.0)
    slopes = [1.0, 0.5, 2.0, 1.5, 1.0]
    s.write(tmp_path / "ct", shuffle=True, extra=lambda ds, k: setattr(ds, "RescaleSlope", slopes[k]))
    info = {}
    image = imageio.read_image(tmp_path / "ct", info)
    truth = stored.astype(float) * np.array(slopes)[:, None, None] - 1024.0
    np.testing.assert_allclose(imageio.scalars(image), truth, atol=1e-3)
    assert info["dicom"].rescale_varies
    assert any("differs between slices" in w for w in info["warnings"]), info["warnings"]


def test_enhanced_multiframe_object(tmp_path):
    s = Series(random_volume((6, 7, 5)), spacing=(1.2, 0.8, 2.0), origin=(5.0, -3.0, 12.0),
               axes=rotation(-15.0, 10.0, 5.0), modality="MR", slope=2.0, intercept=10.0)
    s.write_enhanced(tmp_path / "enhanced" / "volume.dcm")
    image = imageio.read_image(tmp_path / "enhanced")
    assert_truth(image, s)
    assert_same_world_image(image, dcm2niix(tmp_path / "enhanced", tmp_path / "ref"))


# -- series choice ----------------------------------------------------------------


def two_series(folder):
    study = "1.2.826.0.1.3680043.8.498.77"
    t1 = Series(random_volume((4, 5, 6), seed=2), number=3, description="T1", study_uid=study)
    ct = Series(random_volume((5, 4, 4), seed=3, low=0, high=2000).astype(np.uint16),
                modality="CT", intercept=-1024.0, number=7, description="CT head",
                study_uid=study, spacing=(0.8, 0.8, 1.5))
    t1.write(folder, prefix="A")
    ct.write(folder, prefix="B", shuffle=True)
    return t1, ct


def test_a_series_is_chosen_by_number_uid_or_description(tmp_path):
    t1, ct = two_series(tmp_path / "both")
    with pytest.raises(ImageIOError, match=r"holds 2 series \(3 'T1', 7 'CT head'\)"):
        imageio.read_image(tmp_path / "both")
    for choice in (7, "7", ct.uid, "ct HEAD"):
        assert_truth(imageio.read_image(tmp_path / "both", series=choice), ct)
    assert_truth(imageio.read_image(tmp_path / "both", series="T1"), t1)
    with pytest.raises(ImageIOError, match="no series match '9'"):
        imageio.read_image(tmp_path / "both", series=9)
    folder = dicom.scan(tmp_path / "both")
    assert [(s.number, s.modality, s.files, s.dimensions) for s in folder.series] == [
        (3, "MR", 4, (6, 5, 4)), (7, "CT", 5, (4, 4, 5))]


def test_info_lists_the_series_and_convert_writes_nifti(tmp_path):
    t1, ct = two_series(tmp_path / "both")
    (tmp_path / "both" / "README").write_text("not an image")
    result = run_cli("info", tmp_path / "both")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "2 DICOM series, 1 file(s) skipped" in out
    assert "series 3 'T1'  MR  4 file(s)" in out and "series 7 'CT head'  CT  5 file(s)" in out
    assert ct.uid in out and "4 x 4 x 5 of short; spacing 0.8 0.8 1.5 mm" in out
    assert "toward L, P, S" in out and "skipped: " in out
    target = tmp_path / "ct.nii.gz"
    result = run_cli("convert", tmp_path / "both", "--series", "CT head", "-o", target)
    assert result.returncode == 0, result.stderr
    assert_truth(imageio.read_image(target), ct)
    result = run_cli("convert", tmp_path / "both", "-o", tmp_path / "x.nii.gz")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "holds 2 series" in result.stderr and not (tmp_path / "x.nii.gz").exists()
    result = run_cli("convert", tmp_path / "both", "--series", "3", "-o", tmp_path / "x.png")
    assert result.returncode == 2 and "must end in .nii" in result.stderr


# -- refusals ---------------------------------------------------------------------


def _shift(s, k0, offset):
    for k in range(k0, len(s.positions)):
        s.positions[k] = s.positions[k] + np.asarray(offset, float)


def broken(kind, folder):
    """A series with one defect; returns the phrase its refusal must contain."""
    s = Series(random_volume((8, 6, 6)), spacing=(1.0, 1.0, 2.0), axes=rotation(0, 0, 10),
               modality="CT", intercept=-1024.0)
    normal = s.axes[:, 2]
    if kind == "missing slice":
        paths = s.write(folder)
        paths[4].unlink()
        return "missing slice(s): 1 slice(s) missing"
    if kind == "non-uniform spacing":
        _shift(s, 5, 0.7 * normal)
        s.write(folder)
        return "non-uniform slice spacing"
    if kind == "gantry tilt":
        for k in range(len(s.positions)):
            s.positions[k] = s.positions[k] + s.axes[:, 1] * 2.0 * k * np.tan(np.radians(12))
        s.write(folder, extra=lambda ds, k: setattr(ds, "GantryDetectorTilt", 12.0))
        return "gantry tilt"
    if kind == "mixed orientations":
        r = rotation(4.0, 0, 10)
        s.orientations[3] = list(r[:, 0]) + list(r[:, 1])
        s.write(folder)
        return "mixed orientations"
    if kind == "truncated file":
        paths = s.write(folder)
        data = paths[2].read_bytes()
        paths[2].write_bytes(data[: len(data) - 40])
        return "truncated"
    if kind == "missing pixel data":
        s.write(folder, extra=lambda ds, k: delattr(ds, "PixelData") if k == 3 else None)
        return "'IM0003.dcm' belongs to the series but holds no readable image"
    if kind == "two series mixed":
        s.write(folder)
        other = Series(random_volume((3, 5, 6)), uid=s.uid, spacing=(1.0, 1.0, 2.0),
                       origin=(0, 0, 100), modality="CT")
        other.write(folder, prefix="X")
        return "different Rows"
    if kind == "two volumes":
        s.write(folder)
        s.write(folder, prefix="ECHO2")
        return "several volumes"
    raise AssertionError(kind)


KINDS = ["missing slice", "non-uniform spacing", "gantry tilt", "mixed orientations",
         "truncated file", "missing pixel data", "two series mixed", "two volumes"]


@pytest.mark.parametrize("kind", KINDS)
def test_a_broken_series_is_refused_in_one_line(tmp_path, kind):
    folder = tmp_path / kind.replace(" ", "_")
    phrase = broken(kind, folder)
    with pytest.raises(ImageIOError) as caught:
        imageio.read_image(folder)
    message = str(caught.value)
    assert phrase in message and str(folder) in message, message
    assert "\n" not in message
    result = run_cli("convert", folder, "-o", tmp_path / "out.nii.gz")
    assert result.returncode == 2, result.stdout
    assert len(result.stderr.strip().splitlines()) == 1 and phrase in result.stderr
    assert not (tmp_path / "out.nii.gz").exists()


def test_a_fifo_and_garbage_in_the_folder_do_not_block_the_scan(tmp_path):
    s = Series(random_volume((3, 4, 4)))
    s.write(tmp_path / "d")
    os.mkfifo(tmp_path / "d" / "pipe.dcm")
    (tmp_path / "d" / "zero.dcm").write_bytes(b"")
    (tmp_path / "d" / "DICM.dcm").write_bytes(b"\0" * 128 + b"DICM" + b"\xff" * 64)
    assert_truth(imageio.read_image(tmp_path / "d"), s)
    skipped = dicom.scan(tmp_path / "d").skipped
    assert sorted(Path(p).name for p in skipped) == ["DICM.dcm", "pipe.dcm", "zero.dcm"]


def test_folders_without_a_series(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ImageIOError, match="holds no DICOM image series"):
        imageio.read_image(tmp_path / "empty")


# -- a case input -------------------------------------------------------------------


def test_a_case_accepts_a_dicom_series_as_its_mri(tmp_path):
    t1, ct = two_series(tmp_path / "scans")
    case = {"version": 1, "name": "dicom", "outputs": ["mri"],
            "inputs": {"mri": {"dicom": "scans", "series": "T1"}}}
    path = write_case(tmp_path, case)
    result = run_cli("run", path, "-o", tmp_path / "out", "-q")
    assert result.returncode == 0, result.stderr
    assert_truth(imageio.read_image(tmp_path / "out" / "mri.nii.gz"), t1)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "series 3 'T1' (MR)" in report
    case["inputs"]["mri"] = "scans"                 # two series and no choice: refused
    result = run_cli("run", write_case(tmp_path, case), "-o", tmp_path / "out2", "-q")
    assert result.returncode == 2 and "holds 2 series" in result.stderr
    case["inputs"]["mri"] = {"dicom": "nowhere"}
    result = run_cli("validate", write_case(tmp_path, case))
    assert result.returncode == 2 and "inputs.mri.dicom: DICOM folder" in result.stderr
    case["inputs"]["mri"] = {"dicom": "scans", "series": [3]}
    result = run_cli("validate", write_case(tmp_path, case))
    assert result.returncode == 2 and "inputs.mri.series: expected a series number" in result.stderr


# -- real files (Debian python3-pydicom) ---------------------------------------------


def copy_file(name, folder):
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(PYDICOM_FILES / name, folder / name)
    return folder


@pytest.mark.parametrize("name", ["MR_small_RLE.dcm", "MR_small_jpeg_ls_lossless.dcm",
                                  "MR_small_jp2klossless.dcm", "MR_small_bigendian.dcm",
                                  "MR_small_implicit.dcm"])
def test_compressed_and_other_transfer_syntaxes_match_the_uncompressed_file(tmp_path, name):
    import pydicom
    plain = imageio.read_image(copy_file("MR_small.dcm", tmp_path / "plain"))
    other = imageio.read_image(copy_file(name, tmp_path / "other"))
    np.testing.assert_array_equal(imageio.voxel_to_world(other), imageio.voxel_to_world(plain))
    np.testing.assert_array_equal(imageio.scalars(other), imageio.scalars(plain))
    truth = pydicom.dcmread(PYDICOM_FILES / "MR_small.dcm").pixel_array
    np.testing.assert_array_equal(imageio.scalars(plain)[0], truth)


def test_a_real_lossy_jpeg2000_ct_matches_dcm2niix(tmp_path):
    """693_J2KI.dcm: a 512 x 512 CT slice in lossy JPEG 2000 (decoded by GDCM;
    its warning about the stored bits comes back as a reader warning, not
    as text on stderr)."""
    info = {}
    image = imageio.read_image(copy_file("693_J2KI.dcm", tmp_path / "ct"), info)
    assert image.GetDimensions() == (512, 512, 1)
    assert any("GDCM decoder says" in w for w in info["warnings"]), info["warnings"]
    assert_same_world_image(image, dcm2niix(tmp_path / "ct", tmp_path / "ref"))


def test_real_ct_slice_in_hounsfield_units(tmp_path):
    import pydicom
    image = imageio.read_image(copy_file("CT_small.dcm", tmp_path / "ct"))
    ds = pydicom.dcmread(PYDICOM_FILES / "CT_small.dcm")
    hu = ds.pixel_array * float(ds.RescaleSlope) + float(ds.RescaleIntercept)
    np.testing.assert_array_equal(imageio.scalars(image)[0], hu)
    m = imageio.voxel_to_world(image)
    lps = np.array([float(v) for v in ds.ImagePositionPatient])
    np.testing.assert_allclose(m[:3, 3], lps * [-1, -1, 1], atol=1e-6)
    assert_same_world_image(image, dcm2niix(tmp_path / "ct", tmp_path / "ref"))


def test_a_real_ct_series_matches_dcm2niix(tmp_path):
    source = PYDICOM_FILES / "dicomdirtests/98892001/CT5N"   # 5 axial slices, 2.5 mm
    image = imageio.read_image(source)
    assert image.GetDimensions() == (16, 16, 5)
    np.testing.assert_allclose(image.GetSpacing(), (0.488281, 0.488281, 2.5), atol=1e-6)
    assert_same_world_image(image, dcm2niix(source, tmp_path / "ref"))


@pytest.mark.parametrize("folder, phrase", [
    ("dicomdirtests/98892003/MR700", "mixed orientations"),   # radial slices
    ("dicomdirtests/98892001/CT2N", "mixed orientations"),    # two scout planes
    ("dicomdirtests/77654033/CT2", "161 slice(s) missing"),   # -99.5, then 103.0 .. 105.5 mm
])
def test_real_series_without_one_geometry_are_refused(folder, phrase):
    with pytest.raises(ImageIOError) as caught:
        imageio.read_image(PYDICOM_FILES / folder)
    assert phrase in str(caught.value) and "\n" not in str(caught.value), str(caught.value)


def test_a_real_truncated_file_is_refused(tmp_path):
    with pytest.raises(ImageIOError) as caught:
        imageio.read_image(copy_file("MR_truncated.dcm", tmp_path / "t"))
    assert "\n" not in str(caught.value) and str(tmp_path / "t") in str(caught.value)


# -- hardening (issue 18): no crash, no hang, one line ------------------------------

CORRUPT_READER = r"""
import sys
from pathlib import Path
from dbsplan import imageio
from dbsplan.errors import ImageIOError
for folder in sys.argv[1:]:
    try:
        image = imageio.read_image(folder)
        outcome = f"read {image.GetDimensions()}"
    except ImageIOError as error:
        message = str(error)
        assert "\n" not in message and folder in message, message
        outcome = "refused"
    print(folder, outcome, flush=True)
"""


def test_corrupted_files_never_crash_or_hang(tmp_path):
    """A valid 3-slice series, its middle file truncated at 24 offsets or with 40
    random bytes overwritten (header and pixel data alike): every read ends
    in a volume or one line, in one child process with a time limit."""
    s = Series(random_volume((3, 6, 5)), modality="CT", intercept=-1024.0)
    clean = s.write(tmp_path / "clean")
    data = clean[1].read_bytes()
    rng = np.random.default_rng(18)
    folders = []
    cuts = np.unique(np.linspace(0, len(data) - 1, 24).astype(int))
    for n, cut in enumerate(cuts):
        folder = tmp_path / f"cut{n:02d}"
        shutil.copytree(tmp_path / "clean", folder)
        (folder / clean[1].name).write_bytes(data[:cut])
        folders.append(folder)
    for n in range(40):
        folder = tmp_path / f"flip{n:02d}"
        shutil.copytree(tmp_path / "clean", folder)
        bad = bytearray(data)
        where = rng.integers(0, len(bad), size=4)
        for w in where:
            bad[w] = int(rng.integers(0, 256))
        (folder / clean[1].name).write_bytes(bytes(bad))
        folders.append(folder)
    result = subprocess.run([sys.executable, "-c", CORRUPT_READER, *map(str, folders)],
                            capture_output=True, text=True, timeout=240)
    done = result.stdout.strip().splitlines()
    assert result.returncode == 0, (f"child ended with {result.returncode} after "
                                    f"{len(done)} of {len(folders)}: {result.stderr[-2000:]}")
    assert len(done) == len(folders)
    # A cut after the file's SeriesInstanceUID is refused (the file belongs
    # to the series); one before it leaves a file that is no DICOM at all:
    # skipped, the other slices read.
    named = data.find(s.uid.encode()) + len(s.uid)
    for cut, line in zip(cuts, done):
        assert cut < named or "refused" in line, (cut, line)
