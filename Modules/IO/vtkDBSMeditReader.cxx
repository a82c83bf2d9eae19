// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMeditReader.h"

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

#include <cctype>
#include <cerrno>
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
      else if (c == ' ' || c == '\t' || c == '\r')
      {
        ++i;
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
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkUnstructuredGrid* grid = vtkUnstructuredGrid::GetData(outputVector, 0);
  vtkPolyData* boundary = vtkPolyData::GetData(outputVector, 1);
  if (this->FileName.empty())
  {
    vtkErrorMacro("no FileName");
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
  while (!t.AtEnd())
  {
    const std::string keyword = t.Words[t.Next];
    const int line = t.Line();
    ++t.Next;
    long long count = 0;
    if (keyword == "End")
    {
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
    if (keyword == "Vertices")
    {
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
          if (!integer(id))
          {
            return 0;
          }
          ids.push_back(static_cast<vtkIdType>(id - 1));
        }
        long long ref;
        if (!integer(ref))
        {
          return 0;
        }
        refs.push_back(static_cast<int>(ref));
      }
    }
    else
    {
      const int per = skipped.at(keyword);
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
