# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Writes the reader fuzz targets' seed corpora (corpus/nifti, nrrd, vti,
medit): a few small valid files of each format, each variant a reader
branches on (NIfTI-1/2, scaling, oblique, byte orders; NRRD raw/gzip,
spacings/directions, 4-D; VTI ASCII/appended; Medit sections and comments).
The files are committed; rerun this only to change them:
    /usr/bin/python3 Testing/Fuzz/make_seed_corpus.py"""
import gzip
import struct
from pathlib import Path

import nibabel as nib
import numpy as np

HERE = Path(__file__).parent / "corpus"


def write(name, data):
    path = HERE / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data if isinstance(data, bytes) else data.encode())


def main():
    rng = np.random.default_rng(1)
    a = (rng.random((4, 4, 3)) * 200).astype(np.uint8)
    img = nib.Nifti1Image(a, np.diag([2.0, 2.0, 3.0, 1.0]))
    img.header.set_sform(np.diag([2.0, 2.0, 3.0, 1.0]), 1)
    img.header.set_qform(np.diag([2.0, 2.0, 3.0, 1.0]), 1)
    write("nifti/uchar_4x4x3.nii", img.to_bytes())
    write("nifti/float_nifti2.nii", nib.Nifti2Image(a.astype(np.float32), np.eye(4)).to_bytes())
    oblique = np.array([[0.9, 0.1, 0, -4], [-0.1, 0.9, 0, 3], [0, 0, 1.2, 7], [0, 0, 0, 1]])
    scaled = nib.Nifti1Image(a.astype(np.int16), oblique)
    scaled.header["scl_slope"] = 2.0
    scaled.header["scl_inter"] = -1.0
    write("nifti/short_scaled_oblique.nii", scaled.to_bytes())
    header = nib.Nifti1Header(endianness=">")
    big = nib.Nifti1Image(a.astype(">i2"), np.eye(4), header)
    write("nifti/short_bigendian.nii", big.to_bytes())

    write("nrrd/attached_raw.nrrd",
          b"NRRD0004\ntype: unsigned char\ndimension: 3\nsizes: 4 4 3\n"
          b"space: left-posterior-superior\nspace directions: (2,0,0) (0,2,0) (0,0,3)\n"
          b"space origin: (1,2,3)\nendian: little\nencoding: raw\n\n" + a.tobytes(order="F"))
    write("nrrd/spacings_short_big.nrrd",
          b"NRRD0004\ntype: short\ndimension: 3\nsizes: 3 2 2\nspacings: 1.5 1.5 2\n"
          b"endian: big\nencoding: raw\n\n" + np.arange(12, dtype=">i2").tobytes())
    write("nrrd/gzip_float.nrrd",
          b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nspace: RAS\n"
          b"space directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: gzip\nendian: little\n\n"
          + gzip.compress(np.arange(8, dtype="<f4").tobytes(), mtime=0))
    write("nrrd/vector_4d.nrrd",
          b"NRRD0004\ntype: unsigned char\ndimension: 4\nsizes: 3 2 2 2\n"
          b"kinds: vector domain domain domain\nspace: RAS\n"
          b"space directions: none (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n\n" + bytes(range(24)))

    values = " ".join(str(v) for v in a.ravel(order="F"))
    write("vti/ascii_uchar.vti", f"""<?xml version="1.0"?>
<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">
  <ImageData WholeExtent="0 3 0 3 0 2" Origin="1 2 3" Spacing="2 2 3" Direction="1 0 0 0 1 0 0 0 1">
    <Piece Extent="0 3 0 3 0 2">
      <PointData Scalars="s">
        <DataArray type="UInt8" Name="s" format="ascii">{values}</DataArray>
      </PointData>
    </Piece>
  </ImageData>
</VTKFile>
""")
    raw = np.arange(8, dtype="<f4").tobytes()
    write("vti/appended_float.vti", b"""<?xml version="1.0"?>
<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt32">
  <ImageData WholeExtent="0 1 0 1 0 1" Origin="0 0 0" Spacing="1 1 1">
    <Piece Extent="0 1 0 1 0 1">
      <PointData Scalars="f"><DataArray type="Float32" Name="f" format="appended" offset="0"/></PointData>
    </Piece>
  </ImageData>
  <AppendedData encoding="raw">_""" + struct.pack("<I", len(raw)) + raw + b"""
  </AppendedData>
</VTKFile>
""")

    write("medit/two_tetrahedra.mesh", """MeshVersionFormatted 2
Dimension 3
# label 1 brain
# label 2 lead
Vertices
5
0 0 0 1
1 0 0 1
0 1 0 1
0 0 1 1
1 1 1 2
Triangles
1
1 2 3 1
Tetrahedra
2
1 2 3 4 1
2 3 4 5 2
End
""")
    write("medit/one_tetrahedron_comments.mesh", """MeshVersionFormatted 1
# a comment
Dimension
3
Vertices 4
0 0 0 0  1.5 0 0 0
0 1.5 0 0  0 0 1.5 0
Tetrahedra 1
1 2 3 4 7
End
""")


if __name__ == "__main__":
    main()
