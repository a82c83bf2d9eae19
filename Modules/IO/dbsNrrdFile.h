// DBSPlan — BSD 3-Clause licence, see LICENSE.
// A NRRD (teem) reader for 3D images: header fields and voxel data, raw or
// gzip encoded, attached or detached. Private to DBS::IO.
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

  /// Reads Components * Size voxels into `data` (native byte order).
  bool ReadData(std::vector<unsigned char>& data, std::string& error) const;

private:
  std::string FileName;
};
} // namespace dbs

#endif
