// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsNiftiHeader.h
 * @brief   Validates a NIfTI-1/2 header (.nii or .nii.gz) before VTK's
 *          vtkNIFTIImageReader sees the file. Private to DBS::IO.
 *
 * vtkNIFTIImageReader (VTK 9.1) crashes on an unknown datatype and allocates
 * whatever the dims promise; so every field it relies on is checked here
 * first: sizeof_hdr and magic (single-file "n+1" / "n+2"), dim[0] in 1..7 and
 * every used dim >= 1, datatype in the set VTK reads and bitpix matching it,
 * vox_offset, the voxel bytes (64-bit products checked for overflow) against
 * the file's length — for .nii.gz the gzip ISIZE, confirmed by a bounded
 * streaming count when it disagrees (multi-member gzip, or sizes >= 4 GiB),
 * and never more than deflate's 1032:1 ratio allows — pixdim of the spatial
 * axes finite and within [MinimumSpacing, MaximumSpacing] mm, the qform and
 * sform fields finite when their codes are set, scl_slope / scl_inter.
 */
#ifndef dbsNiftiHeader_h
#define dbsNiftiHeader_h

#include <cstdint>
#include <string>

namespace dbs
{
/// Voxel sizes outside this range (mm) are refused by every image reader.
constexpr double MinimumSpacing = 1e-6;
constexpr double MaximumSpacing = 1e6;

struct NiftiHeader
{
  int Version = 0; // 1 or 2
  int Datatype = 0;
  int BytesPerVoxel = 0;
  std::int64_t Dim[8] = { 0, 0, 0, 0, 0, 0, 0, 0 };
  std::uint64_t VoxelBytes = 0;   // all volumes
  std::uint64_t FirstVolumeBytes = 0; // what vtkNIFTIImageReader allocates
  std::uint64_t VoxelCount = 0;   // of the first volume
  bool Rescale = false;           // scl_slope set (finite, non-zero)
  double Slope = 1.0;
  double Intercept = 0.0;

  /// Reads and checks the header of `fileName`; false with a one-line message
  /// naming the field and its value in `error`.
  bool Read(const std::string& fileName, std::string& error);
};
} // namespace dbs

#endif
