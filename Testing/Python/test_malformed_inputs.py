"""Malformed input files (issue 18, items 1-4, 9, 12, 14, 15, 17): each is
written here into a temporary folder and read in its own process, under a
4 GiB address-space limit and a timeout, so that a crash, an abort or a hang
is a failed test and not a dead test runner.

Images go through `python -m dbsplan info` (the user's path: one line on
stderr, exit 2); Medit files through vtkDBSMeditReader in a small script that
prints the reader's error as one line. Every case asserts: a failed read
(exit 2, no signal: not rc < 0, 134 or 139), exactly one line on stderr (no
VTK pipeline dump), naming the file and the offending key or value."""
import gzip
import os
import resource
import struct
import subprocess
import sys
import zlib

import numpy as np
import pytest

TIMEOUT = 60  # seconds; every read here takes well under one
LIMIT = 4 << 30  # RLIMIT_AS of each child, as the probes used

MEDIT_SCRIPT = r"""
import sys
from dbsplan.vtkDBSIO import vtkDBSMeditReader
from dbsplan.errors import ErrorCatcher, last_line
reader = vtkDBSMeditReader()
catcher = ErrorCatcher(reader)
reader.SetFileName(sys.argv[1])
reader.Update()
if catcher.messages:
    print(f"error: {last_line(catcher.messages)}", file=sys.stderr)
    sys.exit(2)
print(reader.GetOutput().GetNumberOfCells(), reader.GetOutput().GetNumberOfPoints())
"""


#: Under `./dbsplan test --sanitize` the children run with AddressSanitizer
#: preloaded, which reserves terabytes of address space for its shadow memory
#: at start: no RLIMIT_AS can be set. The allocator's own limit stands in
#: (ASAN_OPTIONS max_allocation_size_mb=4096 with allocator_may_return_null,
#: so an allocation above it is a std::bad_alloc as under the limit).
SANITIZED = bool(os.environ.get("DBSPLAN_SANITIZE"))


def _limit(bytes_=LIMIT):
    def apply():
        if not SANITIZED:
            resource.setrlimit(resource.RLIMIT_AS, (bytes_, bytes_))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    return apply


def run_child(args, cwd=None, limit=LIMIT):
    return subprocess.run([sys.executable] + args, capture_output=True, text=True, errors="replace",
                          timeout=TIMEOUT, cwd=cwd, preexec_fn=_limit(limit), env=os.environ.copy())


def info(path, cwd=None, limit=LIMIT):
    return run_child(["-m", "dbsplan", "info", str(path)], cwd=cwd, limit=limit)


def medit(path):
    return run_child(["-c", MEDIT_SCRIPT, str(path)])


def assert_refused(result, *words):
    """A failed read: exit 2 (never a signal), one stderr line holding `words`."""
    assert result.returncode not in (134, 139) and result.returncode >= 0, \
        f"crashed with rc {result.returncode}: {result.stderr[-2000:]}"
    assert result.returncode == 2, f"rc {result.returncode}; stdout {result.stdout!r} stderr {result.stderr[-2000:]!r}"
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, f"{len(lines)} stderr lines, expected one:\n" + "\n".join(lines[:40])
    for word in words:
        assert str(word).lower() in lines[0].lower(), f"{word!r} not in {lines[0]!r}"
    if os.environ.get("DBSPLAN_SHOW_ERRORS"):
        print("\nERRORLINE", lines[0])
    return lines[0]


def assert_read(result):
    assert result.returncode == 0, f"rc {result.returncode}: {result.stderr[-2000:]}"
    return result.stdout


# --- NIfTI -----------------------------------------------------------------
def nifti1(path, dim=(3, 4, 4, 4, 1, 1, 1, 1), datatype=16, bitpix=32, pixdim=(1, 1, 1, 1, 0, 0, 0, 0),
           vox_offset=352.0, slope=1.0, inter=0.0, sform=None, qform=None, data=None, magic=b"n+1\0", e="<"):
    header = bytearray(348)
    struct.pack_into(e + "i", header, 0, 348)
    struct.pack_into(e + "8h", header, 40, *dim)
    struct.pack_into(e + "hh", header, 70, datatype, bitpix)
    struct.pack_into(e + "8f", header, 76, *pixdim)
    struct.pack_into(e + "fff", header, 108, vox_offset, slope, inter)
    if qform is not None:
        struct.pack_into(e + "h", header, 252, 1)
        struct.pack_into(e + "6f", header, 256, *qform)
    if sform is not None:
        struct.pack_into(e + "h", header, 254, 1)
        struct.pack_into(e + "12f", header, 280, *sform)
    header[344:348] = magic
    if data is None:
        count = int(np.prod([max(d, 1) for d in dim[1:dim[0] + 1]])) if 0 < dim[0] <= 7 else 64
        data = bytes(count * max(bitpix // 8, 1))
    blob = bytes(header) + bytes(4) + data
    path.write_bytes(gzip.compress(blob) if str(path).endswith(".gz") else blob)
    return path


def nifti2(path, dim, datatype=16, bitpix=32, data=b""):
    header = bytearray(540)
    struct.pack_into("<i", header, 0, 540)
    header[4:12] = b"n+2\0\r\n\032\n"
    struct.pack_into("<hh", header, 12, datatype, bitpix)
    struct.pack_into("<8q", header, 16, *dim)
    struct.pack_into("<8d", header, 104, 1, 1, 1, 1, 0, 0, 0, 0)
    struct.pack_into("<q", header, 168, 544)
    struct.pack_into("<d", header, 176, 1.0)
    path.write_bytes(bytes(header) + bytes(4) + data)
    return path


IDENTITY_SFORM = (1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0)


def test_valid_nifti_still_reads(tmp_path):
    """The controls: the header checks refuse nothing that is valid."""
    assert "4 x 4 x 4" in assert_read(info(nifti1(tmp_path / "a.nii", sform=IDENTITY_SFORM)))
    assert "4 x 4 x 4" in assert_read(info(nifti1(tmp_path / "a.nii.gz")))
    out = assert_read(info(nifti1(tmp_path / "b.nii", dim=(3, 3, 2, 1, 1, 1, 1, 1), datatype=4, bitpix=16,
                                  slope=float("nan"), inter=float("nan"))))
    assert "3 x 2 x 1" in out and "short" in out  # NaN slope: unset (nibabel), no scaling
    assert "2 x 2 x 2" in assert_read(info(nifti2(tmp_path / "c.nii", (3, 2, 2, 2, 1, 1, 1, 1), data=bytes(32))))
    # big-endian header and voxels
    out = assert_read(info(nifti1(tmp_path / "be.nii", dim=(3, 2, 2, 1, 1, 1, 1, 1), datatype=4, bitpix=16,
                                  data=struct.pack(">4h", 1, 2, 3, 700), e=">")))
    assert "2 x 2 x 1" in out and "1 .. 700" in out
    # two gzip members: ISIZE holds only the last one's length, the streaming count decides
    blob = nifti1(tmp_path / "m.nii", dim=(3, 8, 8, 8, 1, 1, 1, 1)).read_bytes()
    (tmp_path / "m.nii.gz").write_bytes(gzip.compress(blob[:400]) + gzip.compress(blob[400:]))
    assert "8 x 8 x 8" in assert_read(info(tmp_path / "m.nii.gz"))
    # a 4-D file: the first of 3 volumes
    assert "2 x 2 x 2" in assert_read(info(nifti1(tmp_path / "t.nii", dim=(4, 2, 2, 2, 3, 1, 1, 1))))


def test_item1_unknown_datatype(tmp_path):
    assert_refused(info(nifti1(tmp_path / "dt.nii", datatype=9999)), "dt.nii", "datatype", "9999")


@pytest.mark.parametrize("name", ["big.nii", "big.nii.gz"])
def test_item2_nifti1_size_beyond_file(tmp_path, name):
    path = nifti1(tmp_path / name, dim=(3, 4096, 4096, 4096, 1, 1, 1, 1), data=bytes(600))
    assert_refused(info(path), name, "4096")


def test_item2_nifti2_size_beyond_file(tmp_path):
    path = nifti2(tmp_path / "big2.nii", (3, 100000, 100000, 100000, 1, 1, 1, 1), data=bytes(400))
    assert_refused(info(path), "big2.nii", "100000")


def test_item2_vti_extent_beyond_file(tmp_path):
    path = tmp_path / "big.vti"
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">\n'
        '<ImageData WholeExtent="0 99999 0 99999 0 99999" Origin="0 0 0" Spacing="1 1 1">\n'
        '<Piece Extent="0 99999 0 99999 0 99999"><PointData Scalars="s">\n'
        '<DataArray type="Float32" Name="s" format="ascii">0 1 2 3</DataArray>\n'
        '</PointData></Piece></ImageData></VTKFile>\n')
    assert_refused(info(path), "big.vti", "99999")


def test_vti_components_overflow(tmp_path):
    path = tmp_path / "comp.vti"
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian">\n'
        '<ImageData WholeExtent="0 9 0 9 0 9" Origin="0 0 0" Spacing="1 1 1">\n'
        '<Piece Extent="0 9 0 9 0 9"><PointData Scalars="s">\n'
        '<DataArray type="Float64" Name="s" NumberOfComponents="2000000000" format="ascii">0 1</DataArray>\n'
        '</PointData></Piece></ImageData></VTKFile>\n')
    assert_refused(info(path), "comp.vti", "WholeExtent")


def test_dim_zero_is_named(tmp_path):
    """Item 17: a dim problem is reported as such, not as a spacing."""
    line = assert_refused(info(nifti1(tmp_path / "d0.nii", dim=(3, 0, 4, 4, 1, 1, 1, 1), data=bytes(64))),
                          "d0.nii", "dim[1]")
    assert "spacing" not in line


def test_dim0_out_of_range(tmp_path):
    assert_refused(info(nifti1(tmp_path / "d8.nii", dim=(9, 4, 4, 4, 1, 1, 1, 1), data=bytes(256))),
                   "d8.nii", "dim[0]")


def test_vox_offset_beyond_file(tmp_path):
    assert_refused(info(nifti1(tmp_path / "vo.nii", vox_offset=1e9)), "vo.nii", "vox_offset")


@pytest.mark.parametrize("pixdim,word", [((1, 0, 1, 1, 0, 0, 0, 0), "pixdim[1]"),
                                         ((1, 1, -2, 1, 0, 0, 0, 0), "pixdim[2]"),
                                         ((1, 1, 1, float("nan"), 0, 0, 0, 0), "pixdim[3]"),
                                         ((1, 1e-30, 1, 1, 0, 0, 0, 0), "pixdim[1]"),
                                         ((1, 1, 1e30, 1, 0, 0, 0, 0), "pixdim[2]")])
def test_item14_pixdim(tmp_path, pixdim, word):
    assert_refused(info(nifti1(tmp_path / "pd.nii", pixdim=pixdim)), "pd.nii", word)


def test_item14_sform_infinite_offset(tmp_path):
    sform = (1, 0, 0, float("inf"), 0, 1, 0, 0, 0, 0, 1, 0)
    assert_refused(info(nifti1(tmp_path / "sf.nii", sform=sform)), "sf.nii", "srow_x")


def test_item14_qform_nan(tmp_path):
    assert_refused(info(nifti1(tmp_path / "qf.nii", qform=(0, 0, float("nan"), 0, 0, 0))), "qf.nii", "quatern_d")


def test_item14_scl_slope_huge(tmp_path):
    data = struct.pack("<8h", *([1000] * 8))
    path = nifti1(tmp_path / "sl.nii", dim=(3, 2, 2, 2, 1, 1, 1, 1), datatype=4, bitpix=16, slope=1e38, data=data)
    assert_refused(info(path), "sl.nii", "scl_slope")


def test_item14_scl_slope_infinite(tmp_path):
    assert_refused(info(nifti1(tmp_path / "si.nii", slope=float("inf"))), "si.nii", "scl_slope")


def test_nifti_truncated_header(tmp_path):
    path = tmp_path / "short.nii"
    path.write_bytes(nifti1(tmp_path / "x.nii").read_bytes()[:200])
    assert_refused(info(path), "short.nii")


@pytest.mark.skipif(SANITIZED, reason="AddressSanitizer's shadow memory rules out an RLIMIT_AS; "
                    "without the limit this would read 6 GiB (tested in the normal suite)")
def test_resource_guard_memory_limit(tmp_path):
    """(c): a file that does hold its 6 GiB (sparse) under a 3 GiB address-space
    limit is refused before allocation, with both numbers in the message."""
    path = nifti1(tmp_path / "huge.nii", dim=(3, 2048, 2048, 384, 1, 1, 1, 1), data=b"")
    with open(path, "r+b") as f:
        f.truncate(352 + 2048 * 2048 * 384 * 4)
    line = assert_refused(info(path, limit=3 << 30), "huge.nii", "memory limit", "6442450944")
    assert "RLIMIT_AS" in line


# --- NRRD --------------------------------------------------------------------
def nrrd(path, fields, data=b"", attached=True):
    text = "NRRD0004\n" + "".join(f"{k}: {v}\n" for k, v in fields.items()) + "\n"
    path.write_bytes(text.encode() + (data if attached else b""))
    return path


BASE = {"type": "uchar", "dimension": 3, "sizes": "2 2 2", "encoding": "raw"}


def test_valid_nrrd_still_reads(tmp_path):
    assert "2 x 2 x 2" in assert_read(info(nrrd(tmp_path / "a.nrrd", BASE, bytes(8))))
    assert "2 x 2 x 2" in assert_read(info(nrrd(tmp_path / "g.nrrd", dict(BASE, encoding="gzip"),
                                                gzip.compress(bytes(8)))))
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "d.raw").write_bytes(bytes(8))
    assert_read(info(nrrd(tmp_path / "d.nhdr", dict(BASE, **{"data file": "sub/d.raw"}))))


def test_item9_bare_name_resolves_in_its_folder(tmp_path):
    (tmp_path / "d.raw").write_bytes(bytes(8))
    nrrd(tmp_path / "d.nhdr", dict(BASE, **{"data file": "d.raw"}))
    assert "2 x 2 x 2" in assert_read(info("d.nhdr", cwd=tmp_path))


@pytest.mark.parametrize("key,value,words", [
    ("spacings", "abc 1 1", ("spacings", "abc")),
    ("spacings", "1e400 1 1", ("spacings", "1e400")),
    ("spacings", "1e-30 1 1", ("spacings", "1e-30")),
    ("spacings", "1 1e30 1", ("spacings", "1e30")),
    ("sizes", "4096 4096 4096", ("4096",)),
    ("sizes", "1073741824 1073741824 1073741824", ("sizes", "1073741824")),
    ("sizes", "8 abc 8", ("sizes", "abc")),
    ("dimension", "3x", ("dimension", "3x")),
    ("space origin", "(inf,0,0)", ("space origin",)),
])
def test_item3_12_nrrd_header_values(tmp_path, key, value, words):
    fields = dict(BASE, **{key: value})
    if key == "space origin":
        fields["space"] = "RAS"
        fields["space directions"] = "(1,0,0) (0,1,0) (0,0,1)"
    assert_refused(info(nrrd(tmp_path / "h.nrrd", fields, bytes(8))), "h.nrrd", *words)


@pytest.mark.parametrize("sizes,word", [("-3 8 8 8", "-3"), ("0 8 8 8", "0"), ("2000000000 8 8 8", "2000000000")])
def test_item3_12_nrrd_components(tmp_path, sizes, word):
    path = nrrd(tmp_path / "c.nrrd", dict(BASE, dimension=4, sizes=sizes), bytes(512))
    assert_refused(info(path), "c.nrrd", "sizes", word)


def test_nrrd_gzip_bomb_claim(tmp_path):
    path = nrrd(tmp_path / "z.nrrd", dict(BASE, encoding="gzip", sizes="2048 2048 2048"), gzip.compress(bytes(64)))
    assert_refused(info(path), "z.nrrd", "2048")


@pytest.mark.parametrize("target", ["../outside.raw", "/etc/passwd", "sub/../../outside.raw"])
def test_item9_data_file_outside_folder(tmp_path, target):
    (tmp_path / "outside.raw").write_bytes(bytes(8))
    folder = tmp_path / "case"
    (folder / "sub").mkdir(parents=True)
    path = nrrd(folder / "h.nhdr", dict(BASE, sizes="2 2 2", **{"data file": target}))
    assert_refused(info(path), "h.nhdr", "data file", target)


def test_item9_data_file_symlink_leaving_folder(tmp_path):
    (tmp_path / "outside.raw").write_bytes(bytes(8))
    folder = tmp_path / "case"
    folder.mkdir()
    (folder / "link.raw").symlink_to(tmp_path / "outside.raw")
    path = nrrd(folder / "h.nhdr", dict(BASE, **{"data file": "link.raw"}))
    assert_refused(info(path), "h.nhdr", "data file", "link.raw")


def test_nrrd_attached_data_short(tmp_path):
    assert_refused(info(nrrd(tmp_path / "s.nrrd", dict(BASE, sizes="64 64 64"), bytes(100))), "s.nrrd", "bytes")


# --- any image -----------------------------------------------------------------
def test_item17_fifo_input(tmp_path):
    path = tmp_path / "pipe.nii"
    os.mkfifo(path)
    assert_refused(info(path), "pipe.nii", "fifo")


def test_item17_nrrd_fifo_data_file(tmp_path):
    os.mkfifo(tmp_path / "d.raw")
    assert_refused(info(nrrd(tmp_path / "f.nhdr", dict(BASE, **{"data file": "d.raw"}))), "f.nhdr", "fifo")


def test_item17_corrupt_vti_is_one_line(tmp_path):
    path = tmp_path / "bad.vti"
    path.write_text('<?xml version="1.0"?>\n<VTKFile type="ImageData"><ImageData WholeExtent="0 1 0 1 0 1"')
    assert_refused(info(path), "bad.vti")


# --- Medit -----------------------------------------------------------------------
HEADER = "MeshVersionFormatted 2\nDimension 3\n"
TETRA = HEADER + "Vertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n1 2 3 4 1\n"


def test_valid_medit_still_reads(tmp_path):
    path = tmp_path / "ok.mesh"
    path.write_text(TETRA + "End\n")
    assert assert_read(medit(path)).split() == ["1", "4"]
    path.write_text(TETRA.replace("\n0 1 0", "\f0\v1 0") + "End\n")  # form feed, vertical tab
    assert assert_read(medit(path)).split() == ["1", "4"]


@pytest.mark.parametrize("text,words", [
    (HEADER + "Vertices\n\f4\n", ("line 3",)),  # item 4: form feed
    (HEADER + "\vVertices 1\n0 0 0 1\nEnd\n", ("no tetrahedra",)),  # item 4: vertical tab
    (HEADER + "Vertices 6148914691236517206\n0 0 0 1\n", ("6148914691236517206",)),
    (HEADER + "Vertices 1000000000\n0 0 0 1\n", ("1000000000",)),
    (TETRA + "# label 1000000000000 x\nEnd\n", ("label", "1000000000000")),
    (HEADER, ("no tetrahedra",)),  # item 15: cut after the header
    (HEADER + "Vertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nEnd\nTetrahedra\n1\n1 2 3 4 1\n", ("after end",)),
    (TETRA.replace("1 0 0 1\n0 1", "nan 0 0 1\n0 1"), ("nan",)),
    (TETRA.replace("1 2 3 4 1", "1 2 3 3 1"), ("tetrahedron 1", "degenerate")),
    (TETRA.replace("0 0 1 1\n", "1 1 0 1\n"), ("tetrahedron 1", "degenerate")),
    (TETRA.replace("Tetrahedra\n1\n1 2 3 4 1\n", "Tetrahedra\n0\n"), ("no tetrahedra",)),
    (TETRA.replace("1 2 3 4 1", "1 2 3 99999999999 1"), ("99999999999",)),
    (TETRA.replace("1 2 3 4 1", "1 2 3 4 99999999999"), ("99999999999",)),
])
def test_items4_15_medit(tmp_path, text, words):
    path = tmp_path / "bad.mesh"
    path.write_bytes(text.encode())
    assert_refused(medit(path), "bad.mesh", *words)
