// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMeditReader.h"

#include "dbsReaderErrors.h"
#include "dbsResourceGuard.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkFieldData.h"
#include "vtkIdTypeArray.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkObjectFactory.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkStringArray.h"
#include "vtkUnstructuredGrid.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkDBSMeditReader);

namespace
{
/// Tokens of a Medit file with their line numbers; comments ('#' to the end
/// of the line) are collected separately.
struct Tokens
{
  std::vector<std::string> Words;
  std::vector<int> Lines;
  std::vector<std::string> Comments;
  std::size_t Next = 0;

  bool Load(const std::string& text)
  {
    int line = 1;
    std::size_t i = 0;
    while (i < text.size())
    {
      const char c = text[i];
      if (c == '\n')
      {
        ++line;
        ++i;
      }
      else if (std::isspace(static_cast<unsigned char>(c)))
      {
        ++i; // blank, tab, CR, form feed, vertical tab: all separate words
      }
      else if (c == '#')
      {
        const std::size_t end = text.find('\n', i);
        this->Comments.push_back(text.substr(i + 1, end == std::string::npos ? std::string::npos : end - i - 1));
        i = end == std::string::npos ? text.size() : end;
      }
      else
      {
        std::size_t end = i;
        while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end])) && text[end] != '#')
        {
          ++end;
        }
        this->Words.push_back(text.substr(i, end - i));
        this->Lines.push_back(line);
        i = end;
      }
    }
    return true;
  }
  bool AtEnd() const { return this->Next >= this->Words.size(); }
  int Line() const { return this->Next < this->Lines.size() ? this->Lines[this->Next] : (this->Lines.empty() ? 0 : this->Lines.back()); }
};
}

vtkDBSMeditReader::vtkDBSMeditReader()
{
  this->SetNumberOfInputPorts(0);
  this->SetNumberOfOutputPorts(2);
  // A failed read says why in one line; the executive's request dump is dropped.
  dbs::QuietExecutive(this);
}

int vtkDBSMeditReader::FillOutputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkDataObject::DATA_TYPE_NAME(), port == 0 ? "vtkUnstructuredGrid" : "vtkPolyData");
  return 1;
}

vtkPolyData* vtkDBSMeditReader::GetBoundaryOutput()
{
  return vtkPolyData::SafeDownCast(this->GetOutputDataObject(1));
}

int vtkDBSMeditReader::RequestData(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  try
  {
    return this->ReadMesh(request, inputVector, outputVector);
  }
  catch (const std::exception& e) // the last line of defence: never an abort
  {
    vtkErrorMacro(<< "reading '" << this->FileName << "' failed: " << e.what());
    return 0;
  }
}

int vtkDBSMeditReader::ReadMesh(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkUnstructuredGrid* grid = vtkUnstructuredGrid::GetData(outputVector, 0);
  vtkPolyData* boundary = vtkPolyData::GetData(outputVector, 1);
  if (this->FileName.empty())
  {
    vtkErrorMacro("no FileName");
    return 0;
  }
  std::string what;
  if (!dbs::IsRegularFile(this->FileName, what))
  {
    vtkErrorMacro(<< "'" << this->FileName << "' " << what);
    return 0;
  }
  std::uint64_t length = 0;
  dbs::FileLength(this->FileName, length);
  // The text, its words (at most one per two bytes, ~40 bytes each) and lines.
  std::uint64_t tokenBytes = 0;
  if (!dbs::CheckedMultiply(length, 24, tokenBytes) ||
    !dbs::CheckAllocation(tokenBytes, "the words of '" + this->FileName + "'", what))
  {
    vtkErrorMacro(<< what);
    return 0;
  }
  std::ifstream file(this->FileName, std::ios::binary);
  if (!file)
  {
    vtkErrorMacro("cannot open '" << this->FileName << "'");
    return 0;
  }
  std::stringstream buffer;
  buffer << file.rdbuf();
  Tokens t;
  t.Load(buffer.str());
  const std::string where = "'" + this->FileName + "' line ";

  auto number = [&](double& value) -> bool {
    if (t.AtEnd())
    {
      vtkErrorMacro(<< "'" << this->FileName << "' ends early (a number expected)");
      return false;
    }
    const std::string& w = t.Words[t.Next];
    char* end = nullptr;
    errno = 0;
    value = std::strtod(w.c_str(), &end);
    if (end == w.c_str() || *end != '\0' || errno == ERANGE)
    {
      vtkErrorMacro(<< where << t.Line() << ": '" << w << "' is not a number");
      return false;
    }
    if (!std::isfinite(value))
    {
      vtkErrorMacro(<< where << t.Line() << ": '" << w << "' is not a finite number");
      return false;
    }
    ++t.Next;
    return true;
  };
  auto integer = [&](long long& value) -> bool {
    if (t.AtEnd())
    {
      vtkErrorMacro(<< "'" << this->FileName << "' ends early (an integer expected)");
      return false;
    }
    const std::string& w = t.Words[t.Next];
    char* end = nullptr;
    errno = 0;
    value = std::strtoll(w.c_str(), &end, 10);
    if (end == w.c_str() || *end != '\0' || errno == ERANGE)
    {
      vtkErrorMacro(<< where << t.Line() << ": '" << w << "' is not an integer");
      return false;
    }
    ++t.Next;
    return true;
  };

  const std::map<std::string, int> skipped = { { "Edges", 3 }, { "Corners", 1 },
    { "Ridges", 1 }, { "RequiredVertices", 1 }, { "RequiredEdges", 1 },
    { "RequiredTriangles", 1 }, { "Quadrilaterals", 5 }, { "Hexahedra", 9 },
    { "Prisms", 7 }, { "Normals", 3 }, { "Tangents", 3 }, { "NormalAtVertices", 2 },
    { "TangentAtEdges", 3 } };
  std::vector<double> points;
  std::vector<vtkIdType> triangles, tetrahedra;
  std::vector<int> triangleRefs, tetrahedronRefs;
  bool sawVersion = false;
  bool sawVertices = false;
  while (!t.AtEnd())
  {
    const std::string keyword = t.Words[t.Next];
    const int line = t.Line();
    ++t.Next;
    long long count = 0;
    if (keyword == "End")
    {
      if (!t.AtEnd())
      {
        vtkErrorMacro(<< where << t.Line() << ": '" << t.Words[t.Next] << "' after End (line " << line
                      << "); the file goes on after its end");
        return 0;
      }
      break;
    }
    if (keyword == "MeshVersionFormatted" || keyword == "Dimension")
    {
      if (!integer(count))
      {
        return 0;
      }
      if (keyword == "Dimension" && count != 3)
      {
        vtkErrorMacro(<< where << line << ": Dimension " << count << " (only 3 is supported)");
        return 0;
      }
      sawVersion = sawVersion || keyword == "MeshVersionFormatted";
      continue;
    }
    const bool known = keyword == "Vertices" || keyword == "Triangles" ||
      keyword == "Tetrahedra" || skipped.count(keyword);
    if (!known)
    {
      vtkErrorMacro(<< where << line << ": unknown keyword '" << keyword << "'");
      return 0;
    }
    if (!integer(count))
    {
      return 0;
    }
    if (count < 0)
    {
      vtkErrorMacro(<< where << line << ": negative count " << count << " for " << keyword);
      return 0;
    }
    // The file must hold what the count promises before anything is allocated
    // (the division also keeps count * per from overflowing).
    const long long per = keyword == "Vertices" ? 4 : keyword == "Triangles" ? 4
      : keyword == "Tetrahedra" ? 5 : skipped.at(keyword);
    const long long left = static_cast<long long>(t.Words.size() - t.Next);
    if (count > left / per)
    {
      vtkErrorMacro(<< where << line << ": the file ends early: " << keyword << " " << count
                    << " needs " << per << " numbers each, but only " << left << " words follow");
      return 0;
    }
    if (keyword == "Vertices")
    {
      if (sawVertices)
      {
        vtkErrorMacro(<< where << line << ": a second Vertices section");
        return 0;
      }
      sawVertices = true;
      points.resize(3 * count);
      for (long long i = 0; i < count; ++i)
      {
        double ref;
        if (!number(points[3 * i]) || !number(points[3 * i + 1]) || !number(points[3 * i + 2]) ||
          !number(ref))
        {
          return 0;
        }
      }
    }
    else if (keyword == "Triangles" || keyword == "Tetrahedra")
    {
      const int per = keyword == "Triangles" ? 3 : 4;
      auto& ids = per == 3 ? triangles : tetrahedra;
      auto& refs = per == 3 ? triangleRefs : tetrahedronRefs;
      for (long long i = 0; i < count; ++i)
      {
        for (int k = 0; k < per; ++k)
        {
          long long id;
          const int idLine = t.Line();
          if (!integer(id))
          {
            return 0;
          }
          if (id < 1 || id > static_cast<long long>(points.size() / 3))
          {
            vtkErrorMacro(<< where << idLine << ": " << (per == 3 ? "triangle " : "tetrahedron ") << i + 1
                          << " uses vertex " << id << ", out of range [1, " << points.size() / 3 << "]");
            return 0;
          }
          ids.push_back(static_cast<vtkIdType>(id - 1));
        }
        long long ref;
        const int refLine = t.Line();
        if (!integer(ref))
        {
          return 0;
        }
        if (ref < INT_MIN || ref > INT_MAX)
        {
          vtkErrorMacro(<< where << refLine << ": reference " << ref << " of "
                        << (per == 3 ? "triangle " : "tetrahedron ") << i + 1 << " is beyond 32 bits");
          return 0;
        }
        refs.push_back(static_cast<int>(ref));
      }
    }
    else
    {
      for (long long i = 0; i < count * per; ++i)
      {
        double ignored;
        if (!number(ignored))
        {
          return 0;
        }
      }
    }
  }
  if (!sawVersion)
  {
    vtkErrorMacro(<< "'" << this->FileName << "' is not a Medit mesh (no MeshVersionFormatted)");
    return 0;
  }
  const vtkIdType nPoints = static_cast<vtkIdType>(points.size() / 3);
  if (tetrahedra.empty())
  {
    vtkErrorMacro(<< "'" << this->FileName << "' holds no tetrahedra (a volume mesh is expected)");
    return 0;
  }
  for (std::size_t c = 0; c < tetrahedra.size() / 4; ++c)
  {
    const vtkIdType* v = &tetrahedra[4 * c];
    const double* p[4] = { &points[3 * v[0]], &points[3 * v[1]], &points[3 * v[2]], &points[3 * v[3]] };
    double e[3][3], longest = 0;
    for (int k = 0; k < 3; ++k)
    {
      for (int d = 0; d < 3; ++d)
      {
        e[k][d] = p[k + 1][d] - p[0][d];
      }
      longest = std::max(longest, std::sqrt(e[k][0] * e[k][0] + e[k][1] * e[k][1] + e[k][2] * e[k][2]));
    }
    const double sixVolume = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
      e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) + e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    // Zero volume up to rounding (relative to the longest edge cubed).
    if (!(std::abs(sixVolume) > 1e-12 * longest * longest * longest))
    {
      vtkErrorMacro(<< "'" << this->FileName << "': tetrahedron " << c + 1 << " (vertices " << v[0] + 1 << " "
                    << v[1] + 1 << " " << v[2] + 1 << " " << v[3] + 1 << ") is degenerate (volume "
                    << sixVolume / 6 << ")");
      return 0;
    }
  }
  for (const auto* ids : { &triangles, &tetrahedra })
  {
    for (std::size_t i = 0; i < ids->size(); ++i)
    {
      if ((*ids)[i] < 0 || (*ids)[i] >= nPoints)
      {
        vtkErrorMacro(<< "'" << this->FileName << "': " << (ids == &triangles ? "triangle " : "tetrahedron ")
                      << i / (ids == &triangles ? 3 : 4) + 1 << " uses vertex " << (*ids)[i] + 1
                      << ", out of range [1, " << nPoints << "]");
        return 0;
      }
    }
  }

  // Label table and triangle reference encoding from the comments.
  bool dbsplanEncoding = false;
  std::map<long long, std::string> table;
  for (const std::string& c : t.Comments)
  {
    dbsplanEncoding = dbsplanEncoding || c.find("triangle reference: 256 * first label") != std::string::npos;
    std::istringstream in(c);
    std::string word;
    long long value;
    if (in >> word && word == "label" && in >> value)
    {
      // Names are kept in an array indexed by label: keep it small.
      if (value < 0 || value > 65535)
      {
        vtkErrorMacro(<< "'" << this->FileName << "': comment '# label " << value
                      << "': a label must be within [0, 65535]");
        return 0;
      }
      std::string name;
      std::getline(in >> std::ws, name);
      table[value] = name;
    }
  }
  vtkNew<vtkStringArray> names;
  if (!table.empty())
  {
    names->SetName("LabelNames");
    names->SetNumberOfValues(table.rbegin()->first + 1);
    for (const auto& entry : table)
    {
      if (entry.first >= 0)
      {
        names->SetValue(entry.first, entry.second);
      }
    }
  }

  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(nPoints);
  for (vtkIdType i = 0; i < nPoints; ++i)
  {
    pts->SetPoint(i, &points[3 * i]);
  }
  auto makeCells = [](const std::vector<vtkIdType>& ids, int per) {
    vtkNew<vtkIdTypeArray> offsets, connectivity;
    const vtkIdType count = static_cast<vtkIdType>(ids.size()) / per;
    offsets->SetNumberOfValues(count + 1);
    for (vtkIdType c = 0; c <= count; ++c)
    {
      offsets->SetValue(c, c * per);
    }
    connectivity->SetNumberOfValues(static_cast<vtkIdType>(ids.size()));
    for (std::size_t i = 0; i < ids.size(); ++i)
    {
      connectivity->SetValue(static_cast<vtkIdType>(i), ids[i]);
    }
    vtkSmartPointer<vtkCellArray> cells = vtkSmartPointer<vtkCellArray>::New();
    cells->SetData(offsets, connectivity);
    return cells;
  };
  grid->Initialize();
  grid->SetPoints(pts);
  grid->SetCells(VTK_TETRA, makeCells(tetrahedra, 4));
  vtkNew<vtkIntArray> label;
  label->SetName("label");
  label->SetNumberOfValues(static_cast<vtkIdType>(tetrahedronRefs.size()));
  for (std::size_t c = 0; c < tetrahedronRefs.size(); ++c)
  {
    label->SetValue(static_cast<vtkIdType>(c), tetrahedronRefs[c]);
  }
  grid->GetCellData()->AddArray(label);
  grid->GetCellData()->SetActiveScalars("label");

  boundary->Initialize();
  boundary->SetPoints(pts);
  boundary->SetPolys(makeCells(triangles, 3));
  vtkNew<vtkIntArray> pairs;
  pairs->SetName("labels");
  pairs->SetNumberOfComponents(2);
  pairs->SetNumberOfTuples(static_cast<vtkIdType>(triangleRefs.size()));
  for (std::size_t c = 0; c < triangleRefs.size(); ++c)
  {
    const int ref = triangleRefs[c];
    pairs->SetTypedComponent(static_cast<vtkIdType>(c), 0, dbsplanEncoding ? ref / 256 : ref);
    pairs->SetTypedComponent(static_cast<vtkIdType>(c), 1, dbsplanEncoding ? ref % 256 : 0);
  }
  boundary->GetCellData()->AddArray(pairs);
  if (!table.empty())
  {
    grid->GetFieldData()->AddArray(names);
    boundary->GetFieldData()->AddArray(names);
  }
  return 1;
}

void vtkDBSMeditReader::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << this->FileName << "\n";
}
