// DBSPlan — BSD 3-Clause licence, see LICENSE.
// A NRRD (teem) reader for 3D images: header fields and voxel data, raw or
// gzip encoded, attached or detached. Private to DBS::IO.
//
// Every number is parsed strictly (the whole word, finite, in range); sizes
// are multiplied with overflow checks and compared with the bytes the file
// holds (raw) or can hold (gzip: 1032:1 at most) before anything is
// allocated. A detached "data file" resolves relative to the header's folder
// and must stay inside it: absolute paths, ".." and symbolic links that lead
// out are refused, as is anything but a regular file (a FIFO would block).
//
// Why not vtkNrrdReader: Debian's VTK registers vtkPNrrdReader as its
// object-factory override, and that one refuses to read without an MPI
// controller; vtkNrrdReader also ignores "space directions".
#ifndef dbsNrrdFile_h
#define dbsNrrdFile_h

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dbs
{
struct NrrdFile
{
  // From the header.
  int ScalarType = 0; // VTK_* type
  int ScalarSize = 0; // bytes
  int Components = 1;
  std::array<int, 3> Size{ { 0, 0, 0 } };
  std::array<double, 3> Spacing{ { 1, 1, 1 } };
  std::array<double, 3> Origin{ { 0, 0, 0 } };
  std::array<double, 9> Direction{ { 1, 0, 0, 0, 1, 0, 0, 0, 1 } }; // row-major, RAS
  bool HasSpaceDirections = false;
  bool BigEndian = false;
  bool Gzip = false;
  std::string DataFile; // empty: data follow the header in the same file
  std::uint64_t HeaderBytes = 0;
  std::uint64_t ByteSkip = 0;

  /// Parses the header of `fileName`; false with a message in `error`.
  bool ReadHeader(const std::string& fileName, std::string& error);

  /// Bytes of the voxels (Components * Size * ScalarSize), checked by ReadHeader.
  std::uint64_t DataBytes = 0;

  /// Reads DataBytes bytes of voxels into `data` (native byte order).
  bool ReadData(unsigned char* data, std::string& error) const;

private:
  std::string FileName;
  bool ResolveDataFile(const std::string& dataFile, std::string& error);
  bool CheckDataLength(std::string& error) const;
};
} // namespace dbs

#endif
