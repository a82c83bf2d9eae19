// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsNrrdFile.h"

#include "dbsNiftiHeader.h" // MinimumSpacing, MaximumSpacing
#include "dbsResourceGuard.h"

#include "vtkByteSwap.h"
#include "vtkMath.h"
#include "vtkType.h"
#include "vtk_zlib.h"

#include <vtksys/SystemTools.hxx>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace
{
std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string Trim(const std::string& s)
{
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos)
  {
    return "";
  }
  return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
}

// The whole word as a finite double.
bool ParseDouble(const std::string& word, double& value)
{
  if (word.empty())
  {
    return false;
  }
  char* end = nullptr;
  errno = 0;
  value = std::strtod(word.c_str(), &end);
  return end != word.c_str() && *end == '\0' && errno != ERANGE && std::isfinite(value);
}

// The whole word as a 64-bit integer.
bool ParseInteger(const std::string& word, long long& value)
{
  if (word.empty())
  {
    return false;
  }
  char* end = nullptr;
  errno = 0;
  value = std::strtoll(word.c_str(), &end, 10);
  return end != word.c_str() && *end == '\0' && errno != ERANGE;
}

// "(a,b,c) none (d,e,f)": one entry per axis, `present` false for "none".
bool ParseVectors(const std::string& value, std::vector<std::array<double, 3>>& vectors,
  std::vector<bool>& present)
{
  std::istringstream words(value);
  std::string word;
  std::string pending;
  while (words >> word)
  {
    pending += word;
    if (pending == "none")
    {
      vectors.push_back({ { 0, 0, 0 } });
      present.push_back(false);
      pending.clear();
      continue;
    }
    if (pending.front() != '(')
    {
      return false;
    }
    if (pending.back() != ')')
    {
      continue; // a vector written with spaces: "(1, 0, 0)"
    }
    std::string inner = pending.substr(1, pending.size() - 2);
    std::replace(inner.begin(), inner.end(), ',', ' ');
    std::istringstream in(inner);
    std::array<double, 3> v{};
    std::string w[4];
    if (!(in >> w[0] >> w[1] >> w[2]) || (in >> w[3]) || !ParseDouble(w[0], v[0]) ||
      !ParseDouble(w[1], v[1]) || !ParseDouble(w[2], v[2]))
    {
      return false;
    }
    vectors.push_back(v);
    present.push_back(true);
    pending.clear();
  }
  return pending.empty();
}

bool ScalarTypeOf(const std::string& name, int& type, int& size)
{
  static const std::map<std::string, std::pair<int, int>> types = {
    { "signed char", { VTK_SIGNED_CHAR, 1 } }, { "int8", { VTK_SIGNED_CHAR, 1 } },
    { "int8_t", { VTK_SIGNED_CHAR, 1 } }, { "uchar", { VTK_UNSIGNED_CHAR, 1 } },
    { "unsigned char", { VTK_UNSIGNED_CHAR, 1 } }, { "uint8", { VTK_UNSIGNED_CHAR, 1 } },
    { "uint8_t", { VTK_UNSIGNED_CHAR, 1 } }, { "short", { VTK_SHORT, 2 } },
    { "short int", { VTK_SHORT, 2 } }, { "signed short", { VTK_SHORT, 2 } },
    { "signed short int", { VTK_SHORT, 2 } }, { "int16", { VTK_SHORT, 2 } },
    { "int16_t", { VTK_SHORT, 2 } }, { "ushort", { VTK_UNSIGNED_SHORT, 2 } },
    { "unsigned short", { VTK_UNSIGNED_SHORT, 2 } },
    { "unsigned short int", { VTK_UNSIGNED_SHORT, 2 } }, { "uint16", { VTK_UNSIGNED_SHORT, 2 } },
    { "uint16_t", { VTK_UNSIGNED_SHORT, 2 } }, { "int", { VTK_INT, 4 } },
    { "signed int", { VTK_INT, 4 } }, { "int32", { VTK_INT, 4 } }, { "int32_t", { VTK_INT, 4 } },
    { "uint", { VTK_UNSIGNED_INT, 4 } }, { "unsigned int", { VTK_UNSIGNED_INT, 4 } },
    { "uint32", { VTK_UNSIGNED_INT, 4 } }, { "uint32_t", { VTK_UNSIGNED_INT, 4 } },
    { "longlong", { VTK_LONG_LONG, 8 } }, { "long long", { VTK_LONG_LONG, 8 } },
    { "int64", { VTK_LONG_LONG, 8 } }, { "int64_t", { VTK_LONG_LONG, 8 } },
    { "ulonglong", { VTK_UNSIGNED_LONG_LONG, 8 } },
    { "unsigned long long", { VTK_UNSIGNED_LONG_LONG, 8 } },
    { "uint64", { VTK_UNSIGNED_LONG_LONG, 8 } }, { "uint64_t", { VTK_UNSIGNED_LONG_LONG, 8 } },
    { "float", { VTK_FLOAT, 4 } }, { "double", { VTK_DOUBLE, 8 } }
  };
  const auto found = types.find(Lower(name));
  if (found == types.end())
  {
    return false;
  }
  type = found->second.first;
  size = found->second.second;
  return true;
}

// Signs that take a NRRD "space" to RAS, per axis.
bool SpaceToRAS(const std::string& space, std::array<double, 3>& sign)
{
  const std::string s = Lower(space);
  if (s.empty() || s == "right-anterior-superior" || s == "ras" || s == "3d-right-handed")
  {
    sign = { { 1, 1, 1 } };
  }
  else if (s == "left-posterior-superior" || s == "lps")
  {
    sign = { { -1, -1, 1 } };
  }
  else if (s == "left-anterior-superior" || s == "las")
  {
    sign = { { -1, 1, 1 } };
  }
  else
  {
    return false;
  }
  return true;
}
} // namespace

namespace dbs
{
//------------------------------------------------------------------------------
bool NrrdFile::ReadHeader(const std::string& fileName, std::string& error)
{
  *this = NrrdFile();
  this->FileName = fileName;
  std::ifstream file(fileName, std::ios::binary);
  std::string line;
  if (!std::getline(file, line) || line.rfind("NRRD000", 0) != 0)
  {
    error = "not a NRRD file (no NRRD000x magic line)";
    return false;
  }
  std::map<std::string, std::string> fields;
  while (std::getline(file, line))
  {
    const std::string trimmed = Trim(line);
    if (trimmed.empty())
    {
      break;
    }
    if (trimmed[0] == '#')
    {
      continue;
    }
    const auto colon = trimmed.find(": ");
    if (colon == std::string::npos || (colon > 0 && trimmed[colon - 1] == '='))
    {
      continue; // key/value user fields ("key:=value") carry no geometry
    }
    fields[Lower(Trim(trimmed.substr(0, colon)))] = Trim(trimmed.substr(colon + 2));
  }
  const std::streamoff end = file.tellg();
  if (end < 0)
  {
    // The header ran to the end of the file: no attached data.
    std::uint64_t length = 0;
    FileLength(fileName, length);
    this->HeaderBytes = length;
  }
  else
  {
    this->HeaderBytes = static_cast<std::uint64_t>(end);
  }

  auto field = [&fields](const char* key) -> std::string {
    const auto f = fields.find(key);
    return f == fields.end() ? "" : f->second;
  };
  if (!ScalarTypeOf(field("type"), this->ScalarType, this->ScalarSize))
  {
    error = "unsupported NRRD type '" + field("type") + "'";
    return false;
  }
  long long dimension = 0;
  if (!ParseInteger(field("dimension"), dimension))
  {
    error = "'dimension: " + field("dimension") + "' is not an integer";
    return false;
  }
  std::vector<long long> sizes;
  {
    std::istringstream in(field("sizes"));
    std::string word;
    while (in >> word)
    {
      long long s = 0;
      if (!ParseInteger(word, s))
      {
        error = "'sizes: " + field("sizes") + "': '" + word + "' is not an integer";
        return false;
      }
      sizes.push_back(s);
    }
  }
  if ((dimension != 3 && dimension != 4) || static_cast<long long>(sizes.size()) != dimension)
  {
    error = "NRRD dimension " + std::to_string(dimension) + " with " +
      std::to_string(sizes.size()) + " sizes; expected a 3D image (or 4D with components first)";
    return false;
  }
  const int first = static_cast<int>(dimension) - 3; // 1 when axis 0 holds components
  if (first && (sizes[0] < 1 || sizes[0] > 65536))
  {
    error = "'sizes: " + field("sizes") + "': " + std::to_string(sizes[0]) +
      " components; the first of 4 sizes must be 1 to 65536";
    return false;
  }
  this->Components = first ? static_cast<int>(sizes[0]) : 1;
  for (int a = 0; a < 3; ++a)
  {
    if (sizes[first + a] < 1 || sizes[first + a] > (1 << 30))
    {
      error = "'sizes: " + field("sizes") + "': size " + std::to_string(sizes[first + a]) +
        " out of range [1, 2^30]";
      return false;
    }
    this->Size[a] = static_cast<int>(sizes[first + a]);
  }
  const std::uint64_t factors[5] = { static_cast<std::uint64_t>(this->Size[0]),
    static_cast<std::uint64_t>(this->Size[1]), static_cast<std::uint64_t>(this->Size[2]),
    static_cast<std::uint64_t>(this->Components), static_cast<std::uint64_t>(this->ScalarSize) };
  if (!CheckedProduct(factors, 5, this->DataBytes) ||
    this->DataBytes / this->ScalarSize / this->Components > static_cast<std::uint64_t>(VTK_ID_MAX))
  {
    error = "'sizes: " + field("sizes") + "' of " + field("type") + " overflow a 64-bit byte count";
    return false;
  }

  const std::string encoding = Lower(field("encoding"));
  if (encoding == "gzip" || encoding == "gz")
  {
    this->Gzip = true;
  }
  else if (encoding != "raw")
  {
    error = "NRRD encoding '" + encoding + "' is not supported (raw or gzip)";
    return false;
  }
  this->BigEndian = Lower(field("endian")) == "big";
  std::string dataFile = field("data file");
  if (dataFile.empty())
  {
    dataFile = field("datafile");
  }
  if (!dataFile.empty())
  {
    if (dataFile.find("LIST") == 0 || dataFile.find('%') != std::string::npos)
    {
      error = "multi-file NRRD data ('" + dataFile + "') is not supported";
      return false;
    }
    if (!this->ResolveDataFile(dataFile, error))
    {
      return false;
    }
  }
  if (!field("byte skip").empty())
  {
    long long skip = 0;
    if (!ParseInteger(field("byte skip"), skip) || skip < 0)
    {
      error = "'byte skip: " + field("byte skip") + "' is not supported (a count of bytes >= 0)";
      return false;
    }
    this->ByteSkip = static_cast<std::uint64_t>(skip);
  }

  // Geometry: "space directions" and "space origin", else "spacings".
  const std::string directions = field("space directions");
  if (!directions.empty())
  {
    std::array<double, 3> sign{};
    if (!SpaceToRAS(field("space"), sign))
    {
      error = "NRRD space '" + field("space") +
        "' is not supported (right-anterior-superior or left-posterior-superior)";
      return false;
    }
    std::vector<std::array<double, 3>> vectors;
    std::vector<bool> present;
    if (!ParseVectors(directions, vectors, present) || static_cast<int>(vectors.size()) != dimension ||
      (first && present[0]))
    {
      error = "cannot parse 'space directions: " + directions + "'";
      return false;
    }
    for (int c = 0; c < 3; ++c)
    {
      const auto& d = vectors[first + c];
      const double v[3] = { sign[0] * d[0], sign[1] * d[1], sign[2] * d[2] };
      const double norm = vtkMath::Norm(v);
      if (!present[first + c] || !(norm > 0.0) || !std::isfinite(norm))
      {
        error = "space direction of axis " + std::to_string(c) + " is missing or degenerate";
        return false;
      }
      this->Spacing[c] = norm;
      for (int r = 0; r < 3; ++r)
      {
        this->Direction[3 * r + c] = v[r] / norm;
      }
    }
    std::vector<std::array<double, 3>> origin;
    std::vector<bool> originPresent;
    if (!field("space origin").empty())
    {
      if (!ParseVectors(field("space origin"), origin, originPresent) || origin.size() != 1)
      {
        error = "cannot parse 'space origin: " + field("space origin") + "' (three finite numbers)";
        return false;
      }
      for (int r = 0; r < 3; ++r)
      {
        this->Origin[r] = sign[r] * origin[0][r];
        if (std::abs(this->Origin[r]) > 1e9)
        {
          error = "'space origin: " + field("space origin") + "' is beyond 1e9 mm";
          return false;
        }
      }
    }
    this->HasSpaceDirections = true;
    for (int c = 0; c < 3; ++c)
    {
      if (!(this->Spacing[c] >= MinimumSpacing && this->Spacing[c] <= MaximumSpacing))
      {
        std::ostringstream m;
        m << "'space directions: " << directions << "': axis " << c << " has length "
          << this->Spacing[c] << " mm; a voxel size must be within [" << MinimumSpacing << ", "
          << MaximumSpacing << "] mm";
        error = m.str();
        return false;
      }
    }
  }
  else if (!field("spacings").empty())
  {
    std::istringstream in(field("spacings"));
    std::vector<double> spacings;
    std::string word;
    while (in >> word)
    {
      double value = 1.0;
      // "nan" marks an axis without spacing (the components axis).
      if (Lower(word) != "nan" && !ParseDouble(word, value))
      {
        error = "'spacings: " + field("spacings") + "': '" + word + "' is not a finite number";
        return false;
      }
      spacings.push_back(value);
    }
    if (static_cast<long long>(spacings.size()) != dimension)
    {
      error = "'spacings: " + field("spacings") + "' has " + std::to_string(spacings.size()) +
        " values for " + std::to_string(dimension) + " axes";
      return false;
    }
    for (int a = 0; a < 3; ++a)
    {
      const double value = spacings[first + a];
      if (!(value >= MinimumSpacing && value <= MaximumSpacing))
      {
        std::ostringstream m;
        m << "'spacings: " << field("spacings") << "': axis " << a << " is " << value
          << " mm; a voxel size must be positive and within [" << MinimumSpacing << ", "
          << MaximumSpacing << "] mm";
        error = m.str();
        return false;
      }
      this->Spacing[a] = value;
    }
  }
  return this->CheckDataLength(error);
}

//------------------------------------------------------------------------------
bool NrrdFile::ResolveDataFile(const std::string& dataFile, std::string& error)
{
  const std::string quoted = "'data file: " + dataFile + "'";
  if (vtksys::SystemTools::FileIsFullPath(dataFile))
  {
    error = quoted + " is an absolute path; a data file must lie in the header's folder";
    return false;
  }
  std::vector<std::string> parts;
  vtksys::SystemTools::SplitPath(dataFile, parts);
  for (const std::string& part : parts)
  {
    if (part == "..")
    {
      error = quoted + " leaves the header's folder ('..'); a data file must lie inside it";
      return false;
    }
  }
  std::string folder = vtksys::SystemTools::GetFilenamePath(this->FileName);
  if (folder.empty())
  {
    folder = "."; // a header opened by a bare name lies in the current folder
  }
  this->DataFile = folder + "/" + dataFile;
  std::string what;
  if (!IsRegularFile(this->DataFile, what))
  {
    error = quoted + " " + what;
    return false;
  }
  const std::string realFolder = vtksys::SystemTools::GetRealPath(folder);
  const std::string realData = vtksys::SystemTools::GetRealPath(this->DataFile);
  if (realData.compare(0, realFolder.size() + 1, realFolder + "/") != 0)
  {
    error = quoted + " resolves to '" + realData + "', outside the header's folder '" + realFolder +
      "' (a symbolic link?)";
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
bool NrrdFile::CheckDataLength(std::string& error) const
{
  const std::string path = this->DataFile.empty() ? this->FileName : this->DataFile;
  std::uint64_t length = 0;
  if (!FileLength(path, length))
  {
    error = "cannot determine the length of '" + path + "'";
    return false;
  }
  const std::uint64_t start = (this->DataFile.empty() ? this->HeaderBytes : 0);
  const std::uint64_t skip = this->Gzip ? 0 : this->ByteSkip;
  const std::uint64_t held = length > start + skip ? length - start - skip : 0;
  std::uint64_t bound = held;
  if (this->Gzip && !CheckedMultiply(held, 1032, bound))
  {
    bound = ~std::uint64_t(0);
  }
  if (this->DataBytes > bound)
  {
    std::ostringstream m;
    m << "sizes " << this->Components << " x " << this->Size[0] << " x " << this->Size[1] << " x "
      << this->Size[2] << " of " << this->ScalarSize << "-byte voxels need " << this->DataBytes
      << " bytes; '" << path << "' " << (this->Gzip ? "(gzip) can hold at most " : "holds ") << bound
      << " data bytes";
    error = m.str();
    return false;
  }
  return CheckAllocation(this->DataBytes, "the voxels", error);
}

//------------------------------------------------------------------------------
bool NrrdFile::ReadData(unsigned char* data, std::string& error) const
{
  const std::uint64_t bytes = this->DataBytes;
  const std::string path = this->DataFile.empty() ? this->FileName : this->DataFile;
  const std::uint64_t offset = (this->DataFile.empty() ? this->HeaderBytes : 0) +
    (this->Gzip ? 0 : this->ByteSkip);
  std::string what;
  if (!IsRegularFile(path, what))
  {
    error = "'" + path + "' " + what;
    return false;
  }
  if (this->Gzip)
  {
    std::ifstream file(path, std::ios::binary);
    file.seekg(static_cast<std::streamoff>(offset));
    const std::vector<unsigned char> packed(
      (std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    z_stream stream{};
    if (inflateInit2(&stream, 15 + 32) != Z_OK) // 15 + 32: accept gzip or zlib headers
    {
      error = "cannot start gzip decompression";
      return false;
    }
    // zlib counts in 32 bits: feed and drain in pieces of at most 1 GiB.
    const std::uint64_t piece = std::uint64_t(1) << 30;
    std::uint64_t consumed = 0, produced = 0;
    int status = Z_OK;
    while (status == Z_OK && produced < bytes)
    {
      if (stream.avail_in == 0 && consumed < packed.size())
      {
        const std::uint64_t n = std::min<std::uint64_t>(piece, packed.size() - consumed);
        stream.next_in = const_cast<Bytef*>(packed.data() + consumed);
        stream.avail_in = static_cast<uInt>(n);
        consumed += n;
      }
      const std::uint64_t n = std::min<std::uint64_t>(piece, bytes - produced);
      stream.next_out = data + produced;
      stream.avail_out = static_cast<uInt>(n);
      status = inflate(&stream, Z_NO_FLUSH);
      produced += n - stream.avail_out;
      if (status == Z_BUF_ERROR && stream.avail_in == 0 && consumed >= packed.size())
      {
        break; // input exhausted
      }
      if (status == Z_BUF_ERROR)
      {
        status = Z_OK;
      }
    }
    inflateEnd(&stream);
    if ((status != Z_STREAM_END && status != Z_OK && status != Z_BUF_ERROR) || produced != bytes)
    {
      error = "gzip data hold " + std::to_string(produced) + " bytes, expected " + std::to_string(bytes);
      return false;
    }
  }
  else
  {
    std::ifstream file(path, std::ios::binary);
    file.seekg(static_cast<std::streamoff>(offset));
    file.read(reinterpret_cast<char*>(data), static_cast<std::streamsize>(bytes));
    if (static_cast<std::uint64_t>(file.gcount()) != bytes)
    {
      error = "'" + path + "' holds " + std::to_string(file.gcount()) + " data bytes, expected " +
        std::to_string(bytes);
      return false;
    }
  }
  // Bring the values to this machine's byte order.
  const bool machineBig =
#ifdef VTK_WORDS_BIGENDIAN
    true;
#else
    false;
#endif
  if (this->ScalarSize > 1 && this->BigEndian != machineBig)
  {
    const std::uint64_t count = bytes / this->ScalarSize;
    for (std::uint64_t v = 0; v < count; ++v)
    {
      std::reverse(data + v * this->ScalarSize, data + (v + 1) * this->ScalarSize);
    }
  }
  return true;
}
} // namespace dbs
