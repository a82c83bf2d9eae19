// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsNiftiHeader.h"

#include "dbsResourceGuard.h"

#include "vtk_zlib.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace
{
// Little helpers over the raw header bytes, swapping when the file's byte
// order is not the machine's.
struct Bytes
{
  const unsigned char* Data;
  bool Swap;
  template <class T>
  T Get(std::size_t offset) const
  {
    unsigned char b[sizeof(T)];
    std::memcpy(b, this->Data + offset, sizeof(T));
    if (this->Swap)
    {
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i)
      {
        std::swap(b[i], b[sizeof(T) - 1 - i]);
      }
    }
    T value;
    std::memcpy(&value, b, sizeof(T));
    return value;
  }
};

int BytesOf(int datatype)
{
  switch (datatype)
  {
    case 2: case 256: return 1;          // uint8, int8
    case 4: case 512: return 2;          // int16, uint16
    case 8: case 16: case 768: return 4; // int32, float32, uint32
    case 64: case 1024: case 1280: case 32: return 8; // float64, int64, uint64, complex64
    case 128: return 3;                  // RGB24
    case 2304: return 4;                 // RGBA32
    case 1792: return 16;                // complex128
    default: return 0;
  }
}

std::string Number(double v)
{
  std::ostringstream s;
  s << v;
  return s.str();
}

// Uncompressed bytes of a gzip file, counted up to `needed` (never more).
std::uint64_t GzipBytesUpTo(const std::string& fileName, std::uint64_t needed)
{
  gzFile file = gzopen(fileName.c_str(), "rb");
  if (!file)
  {
    return 0;
  }
  std::vector<char> chunk(1 << 20);
  std::uint64_t total = 0;
  while (total < needed)
  {
    const int n = gzread(file, chunk.data(), static_cast<unsigned>(chunk.size()));
    if (n <= 0)
    {
      break;
    }
    total += static_cast<std::uint64_t>(n);
  }
  gzclose(file);
  return total;
}
} // namespace

namespace dbs
{
//------------------------------------------------------------------------------
bool NiftiHeader::Read(const std::string& fileName, std::string& error)
{
  *this = NiftiHeader();
  unsigned char raw[540];
  int got = 0;
  {
    gzFile file = gzopen(fileName.c_str(), "rb"); // reads plain files as they are
    if (!file)
    {
      error = "cannot be opened";
      return false;
    }
    got = gzread(file, raw, sizeof(raw));
    gzclose(file);
  }
  if (got < 348)
  {
    error = "holds " + std::to_string(got < 0 ? 0 : got) +
      " header bytes; a NIfTI header needs 348 (NIfTI-1) or 540 (NIfTI-2)";
    return false;
  }
  Bytes h{ raw, false };
  std::int32_t size = h.Get<std::int32_t>(0);
  if (size != 348 && size != 540)
  {
    h.Swap = true;
    size = h.Get<std::int32_t>(0);
  }
  if (size != 348 && size != 540)
  {
    error = "sizeof_hdr is " + std::to_string(h.Get<std::int32_t>(0)) + "; expected 348 or 540";
    return false;
  }
  this->Version = size == 348 ? 1 : 2;
  if (this->Version == 2 && got < 540)
  {
    error = "holds " + std::to_string(got) + " header bytes; a NIfTI-2 header needs 540";
    return false;
  }

  double pixdim[8], quatern[6], srow[12];
  double voxOffset, slope, intercept;
  int qformCode, sformCode;
  if (this->Version == 1)
  {
    if (std::memcmp(raw + 344, "ni1\0", 4) == 0)
    {
      error = "magic 'ni1' names a separate .img file; only single-file NIfTI ('n+1') is read";
      return false;
    }
    if (std::memcmp(raw + 344, "n+1\0", 4) != 0)
    {
      error = "magic is not 'n+1' (not a single-file NIfTI-1 image)";
      return false;
    }
    for (int i = 0; i < 8; ++i)
    {
      this->Dim[i] = h.Get<std::int16_t>(40 + 2 * i);
      pixdim[i] = h.Get<float>(76 + 4 * i);
    }
    this->Datatype = h.Get<std::int16_t>(70);
    const int bitpix = h.Get<std::int16_t>(72);
    voxOffset = h.Get<float>(108);
    slope = h.Get<float>(112);
    intercept = h.Get<float>(116);
    qformCode = h.Get<std::int16_t>(252);
    sformCode = h.Get<std::int16_t>(254);
    for (int i = 0; i < 6; ++i)
    {
      quatern[i] = h.Get<float>(256 + 4 * i);
    }
    for (int i = 0; i < 12; ++i)
    {
      srow[i] = h.Get<float>(280 + 4 * i);
    }
    this->BytesPerVoxel = BytesOf(this->Datatype);
    if (this->BytesPerVoxel && bitpix != 8 * this->BytesPerVoxel)
    {
      error = "bitpix is " + std::to_string(bitpix) + " but datatype " + std::to_string(this->Datatype) +
        " has " + std::to_string(8 * this->BytesPerVoxel) + " bits";
      return false;
    }
  }
  else
  {
    if (std::memcmp(raw + 4, "n+2\0\r\n\032\n", 8) != 0)
    {
      error = "magic is not 'n+2' (not a single-file NIfTI-2 image)";
      return false;
    }
    for (int i = 0; i < 8; ++i)
    {
      this->Dim[i] = h.Get<std::int64_t>(16 + 8 * i);
      pixdim[i] = h.Get<double>(104 + 8 * i);
    }
    this->Datatype = h.Get<std::int16_t>(12);
    const int bitpix = h.Get<std::int16_t>(14);
    const std::int64_t offset = h.Get<std::int64_t>(168);
    voxOffset = static_cast<double>(offset);
    slope = h.Get<double>(176);
    intercept = h.Get<double>(184);
    qformCode = h.Get<std::int32_t>(344);
    sformCode = h.Get<std::int32_t>(348);
    for (int i = 0; i < 6; ++i)
    {
      quatern[i] = h.Get<double>(352 + 8 * i);
    }
    for (int i = 0; i < 12; ++i)
    {
      srow[i] = h.Get<double>(400 + 8 * i);
    }
    this->BytesPerVoxel = BytesOf(this->Datatype);
    if (this->BytesPerVoxel && bitpix != 8 * this->BytesPerVoxel)
    {
      error = "bitpix is " + std::to_string(bitpix) + " but datatype " + std::to_string(this->Datatype) +
        " has " + std::to_string(8 * this->BytesPerVoxel) + " bits";
      return false;
    }
  }

  // Sizes.
  if (this->Dim[0] < 1 || this->Dim[0] > 7)
  {
    error = "dim[0] is " + std::to_string(this->Dim[0]) + "; the number of dimensions must be 1 to 7";
    return false;
  }
  const int dims = static_cast<int>(this->Dim[0]);
  for (int i = 1; i <= dims; ++i)
  {
    if (this->Dim[i] < 1)
    {
      error = "dim[" + std::to_string(i) + "] is " + std::to_string(this->Dim[i]) +
        "; every size must be at least 1";
      return false;
    }
    if (i <= 3 && this->Dim[i] > 2147483647)
    {
      error = "dim[" + std::to_string(i) + "] is " + std::to_string(this->Dim[i]) +
        "; a spatial size must be below 2^31";
      return false;
    }
  }
  if (!this->BytesPerVoxel)
  {
    error = "datatype " + std::to_string(this->Datatype) +
      " is not a NIfTI datatype VTK reads (2, 4, 8, 16, 32, 64, 128, 256, 512, 768, 1024, 1280, 1792, 2304)";
    return false;
  }
  std::uint64_t factors[8];
  int n = 0;
  for (int i = 1; i <= dims; ++i)
  {
    factors[n++] = static_cast<std::uint64_t>(this->Dim[i]);
  }
  factors[n++] = static_cast<std::uint64_t>(this->BytesPerVoxel);
  std::ostringstream claim;
  claim << "dim " << this->Dim[1];
  for (int i = 2; i <= dims; ++i)
  {
    claim << " x " << this->Dim[i];
  }
  if (!CheckedProduct(factors, n, this->VoxelBytes))
  {
    error = claim.str() + " voxels of " + std::to_string(this->BytesPerVoxel) +
      " bytes overflow a 64-bit byte count";
    return false;
  }
  // The first volume: dims 1-3 and the vector dims 5-7 (dim 4 is time).
  this->FirstVolumeBytes = this->VoxelBytes;
  if (dims >= 4)
  {
    this->FirstVolumeBytes /= static_cast<std::uint64_t>(this->Dim[4]);
  }
  this->VoxelCount = 1;
  for (int i = 1; i <= 3 && i <= dims; ++i)
  {
    this->VoxelCount *= static_cast<std::uint64_t>(this->Dim[i]);
  }

  // Where the voxels are, and whether the file holds them.
  if (!std::isfinite(voxOffset) || voxOffset < size || voxOffset != std::floor(voxOffset))
  {
    error = "vox_offset is " + Number(voxOffset) + "; it must be a whole number of at least " +
      std::to_string(size);
    return false;
  }
  std::uint64_t fileLength = 0;
  if (!FileLength(fileName, fileLength))
  {
    error = "cannot determine the file's length";
    return false;
  }
  const std::uint64_t offset = static_cast<std::uint64_t>(voxOffset);
  if (this->VoxelBytes > ~std::uint64_t(0) - offset)
  {
    error = claim.str() + " and vox_offset " + std::to_string(offset) + " overflow a 64-bit byte count";
    return false;
  }
  const std::uint64_t needed = offset + this->VoxelBytes;
  bool gzip = false;
  {
    std::ifstream file(fileName, std::ios::binary);
    unsigned char magic[2] = { 0, 0 };
    file.read(reinterpret_cast<char*>(magic), 2);
    gzip = magic[0] == 0x1f && magic[1] == 0x8b;
  }
  if (!gzip)
  {
    if (fileLength < needed)
    {
      error = claim.str() + " voxels of " + std::to_string(this->BytesPerVoxel) + " bytes from vox_offset " +
        std::to_string(offset) + " need " + std::to_string(needed) + " bytes; the file holds " +
        std::to_string(fileLength);
      return false;
    }
  }
  else
  {
    // deflate never expands by more than 1032:1; a larger claim is false.
    std::uint64_t bound = 0;
    if (CheckedMultiply(fileLength, 1032, bound) && needed > bound + 1024)
    {
      error = claim.str() + " voxels of " + std::to_string(this->BytesPerVoxel) + " bytes need " +
        std::to_string(needed) + " bytes; a gzip file of " + std::to_string(fileLength) +
        " bytes cannot hold more than " + std::to_string(bound + 1024);
      return false;
    }
    std::uint32_t isize = 0;
    {
      std::ifstream file(fileName, std::ios::binary);
      file.seekg(-4, std::ios::end);
      unsigned char b[4] = { 0, 0, 0, 0 };
      file.read(reinterpret_cast<char*>(b), 4);
      isize = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<std::uint32_t>(b[3]) << 24);
    }
    if (needed >= (std::uint64_t(1) << 32) || isize < needed)
    {
      std::string memory;
      if (!CheckAllocation(this->FirstVolumeBytes, "the voxels", memory))
      {
        error = claim.str() + ": " + memory;
        return false;
      }
      const std::uint64_t held = GzipBytesUpTo(fileName, needed);
      if (held < needed)
      {
        error = claim.str() + " voxels of " + std::to_string(this->BytesPerVoxel) + " bytes from vox_offset " +
          std::to_string(offset) + " need " + std::to_string(needed) +
          " bytes; the file decompresses to " + std::to_string(held);
        return false;
      }
    }
  }

  // Geometry.
  for (int i = 1; i <= 3 && i <= dims; ++i)
  {
    if (!(pixdim[i] >= MinimumSpacing && pixdim[i] <= MaximumSpacing))
    {
      error = "pixdim[" + std::to_string(i) + "] is " + Number(pixdim[i]) +
        "; a voxel size must be positive, finite and within [" + Number(MinimumSpacing) + ", " +
        Number(MaximumSpacing) + "] mm";
      return false;
    }
  }
  if (qformCode > 0)
  {
    static const char* names[6] = { "quatern_b", "quatern_c", "quatern_d", "qoffset_x", "qoffset_y",
      "qoffset_z" };
    for (int i = 0; i < 6; ++i)
    {
      if (!std::isfinite(quatern[i]) || (i >= 3 && std::abs(quatern[i]) > 1e9))
      {
        error = std::string(names[i]) + " is " + Number(quatern[i]) + " (qform_code " +
          std::to_string(qformCode) + "); the qform must be finite";
        return false;
      }
    }
  }
  if (sformCode > 0)
  {
    static const char* rows[3] = { "srow_x", "srow_y", "srow_z" };
    for (int i = 0; i < 12; ++i)
    {
      if (!std::isfinite(srow[i]) || (i % 4 == 3 && std::abs(srow[i]) > 1e9))
      {
        error = std::string(rows[i / 4]) + "[" + std::to_string(i % 4) + "] is " + Number(srow[i]) +
          " (sform_code " + std::to_string(sformCode) + "); the sform must be finite";
        return false;
      }
    }
  }

  // Calibration: slope 0 or NaN means "unset" (nibabel writes NaN).
  if (std::isinf(slope))
  {
    error = "scl_slope is " + Number(slope) + "; it must be finite (or 0 / NaN for none)";
    return false;
  }
  if (slope != 0.0 && std::isfinite(slope))
  {
    if (std::isinf(intercept))
    {
      error = "scl_inter is " + Number(intercept) + "; it must be finite";
      return false;
    }
    this->Slope = slope;
    this->Intercept = std::isnan(intercept) ? 0.0 : intercept;
    this->Rescale = this->Slope != 1.0 || this->Intercept != 0.0;
  }

  std::string memory;
  std::uint64_t total = this->FirstVolumeBytes;
  if (this->Rescale)
  {
    total += this->FirstVolumeBytes / this->BytesPerVoxel * 4; // the float copy
  }
  if (!CheckAllocation(total, "the voxels", memory))
  {
    error = claim.str() + ": " + memory;
    return false;
  }
  return true;
}
} // namespace dbs
