// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsNrrdFile.h"

#include "vtkByteSwap.h"
#include "vtkMath.h"
#include "vtkType.h"
#include "vtk_zlib.h"

#include <vtksys/SystemTools.hxx>

#include <algorithm>
#include <cctype>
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
    if (!(in >> v[0] >> v[1] >> v[2]))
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
  this->HeaderBytes = static_cast<std::uint64_t>(file.tellg());

  auto field = [&fields](const char* key) -> std::string {
    const auto f = fields.find(key);
    return f == fields.end() ? "" : f->second;
  };
  if (!ScalarTypeOf(field("type"), this->ScalarType, this->ScalarSize))
  {
    error = "unsupported NRRD type '" + field("type") + "'";
    return false;
  }
  int dimension = 0;
  std::istringstream(field("dimension")) >> dimension;
  std::vector<long long> sizes;
  {
    std::istringstream in(field("sizes"));
    long long s;
    while (in >> s)
    {
      sizes.push_back(s);
    }
  }
  if ((dimension != 3 && dimension != 4) || static_cast<int>(sizes.size()) != dimension)
  {
    error = "NRRD dimension " + std::to_string(dimension) + " with " +
      std::to_string(sizes.size()) + " sizes; expected a 3D image (or 4D with components first)";
    return false;
  }
  const int first = dimension - 3; // 1 when axis 0 holds components
  this->Components = first ? static_cast<int>(sizes[0]) : 1;
  for (int a = 0; a < 3; ++a)
  {
    if (sizes[first + a] < 1 || sizes[first + a] > (1 << 30))
    {
      error = "NRRD size " + std::to_string(sizes[first + a]) + " out of range";
      return false;
    }
    this->Size[a] = static_cast<int>(sizes[first + a]);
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
    this->DataFile = vtksys::SystemTools::FileIsFullPath(dataFile)
      ? dataFile
      : vtksys::SystemTools::GetFilenamePath(fileName) + "/" + dataFile;
  }
  if (!field("byte skip").empty())
  {
    long long skip = 0;
    std::istringstream(field("byte skip")) >> skip;
    if (skip < 0)
    {
      error = "'byte skip: -1' is not supported";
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
        error = "cannot parse 'space origin: " + field("space origin") + "'";
        return false;
      }
      for (int r = 0; r < 3; ++r)
      {
        this->Origin[r] = sign[r] * origin[0][r];
      }
    }
    this->HasSpaceDirections = true;
  }
  else if (!field("spacings").empty())
  {
    std::istringstream in(field("spacings"));
    std::vector<double> spacings;
    std::string word;
    while (in >> word)
    {
      spacings.push_back(Lower(word) == "nan" ? 1.0 : std::stod(word));
    }
    for (int a = 0; a < 3 && first + a < static_cast<int>(spacings.size()); ++a)
    {
      this->Spacing[a] = std::abs(spacings[first + a]);
    }
  }
  return true;
}

//------------------------------------------------------------------------------
bool NrrdFile::ReadData(std::vector<unsigned char>& data, std::string& error) const
{
  const std::uint64_t bytes = static_cast<std::uint64_t>(this->Size[0]) * this->Size[1] *
    this->Size[2] * this->Components * this->ScalarSize;
  data.assign(bytes, 0);
  const std::string path = this->DataFile.empty() ? this->FileName : this->DataFile;
  const std::uint64_t offset = (this->DataFile.empty() ? this->HeaderBytes : 0) +
    (this->Gzip ? 0 : this->ByteSkip);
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
    stream.next_in = const_cast<Bytef*>(packed.data());
    stream.avail_in = static_cast<uInt>(packed.size());
    stream.next_out = data.data();
    stream.avail_out = static_cast<uInt>(data.size());
    const int status = inflate(&stream, Z_FINISH);
    const std::uint64_t produced = stream.total_out;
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
    file.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(bytes));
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
      std::reverse(data.begin() + v * this->ScalarSize, data.begin() + (v + 1) * this->ScalarSize);
    }
  }
  return true;
}
} // namespace dbs
