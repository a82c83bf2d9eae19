// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSMeditWriter.h"

#include "dbsAtomicFile.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkInformation.h"
#include "vtkObjectFactory.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkStringArray.h"
#include "vtkUnstructuredGrid.h"

#include <cstdio>
#include <string>
#include <vector>


vtkStandardNewMacro(vtkDBSMeditWriter);

vtkDBSMeditWriter::vtkDBSMeditWriter()
{
  this->SetNumberOfInputPorts(2);
}

int vtkDBSMeditWriter::FillInputPortInformation(int port, vtkInformation* info)
{
  if (port == 0)
  {
    info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkUnstructuredGrid");
  }
  else
  {
    info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkPolyData");
    info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  }
  return 1;
}

void vtkDBSMeditWriter::WriteData()
{
  vtkUnstructuredGrid* grid = vtkUnstructuredGrid::SafeDownCast(this->GetInput(0));
  vtkPolyData* boundary =
    this->GetNumberOfInputConnections(1) > 0 ? vtkPolyData::SafeDownCast(this->GetInput(1)) : nullptr;
  auto fail = [this](const std::string& message) {
    vtkErrorMacro(<< message);
    this->SetErrorCode(1);
  };
  if (this->FileName.empty())
  {
    fail("no FileName");
    return;
  }
  if (!grid || !grid->GetPoints())
  {
    fail("no tetrahedral mesh to write");
    return;
  }
  vtkDataArray* labels = grid->GetCellData()->GetArray("label");
  if (!labels || labels->GetNumberOfComponents() != 1)
  {
    fail("the mesh has no 1-component cell array 'label'");
    return;
  }
  const vtkIdType nCells = grid->GetNumberOfCells();
  for (vtkIdType c = 0; c < nCells; ++c)
  {
    if (grid->GetCellType(c) != VTK_TETRA)
    {
      fail("cell " + std::to_string(c) + " is not a tetrahedron (type " +
        std::to_string(grid->GetCellType(c)) + "): Medit output holds tetrahedra only");
      return;
    }
  }
  vtkDataArray* pairs = nullptr;
  if (boundary && boundary->GetNumberOfCells() > 0)
  {
    pairs = boundary->GetCellData()->GetArray("labels");
    if (!pairs || pairs->GetNumberOfComponents() != 2)
    {
      fail("the boundary has no 2-component cell array 'labels'");
      return;
    }
    if (boundary->GetNumberOfPoints() != grid->GetNumberOfPoints())
    {
      fail("the boundary has " + std::to_string(boundary->GetNumberOfPoints()) +
        " points but the mesh " + std::to_string(grid->GetNumberOfPoints()) +
        ": they must share the points");
      return;
    }
  }

  dbs::AtomicFile file(this->FileName);
  const std::string& temporary = file.GetTemporaryPath();
  FILE* f = std::fopen(temporary.c_str(), "w");
  if (!f)
  {
    fail("cannot open '" + temporary + "' for writing");
    return;
  }
  bool ok = true;
  ok &= std::fprintf(f, "MeshVersionFormatted 2\n") > 0;
  ok &= std::fprintf(f, "# DBSPlan tetrahedral mesh, world mm. Tetrahedron reference: label; "
                        "triangle reference: 256 * first label + second label.\n") > 0;
  if (vtkStringArray* names =
        vtkStringArray::SafeDownCast(grid->GetFieldData()->GetAbstractArray("LabelNames")))
  {
    for (vtkIdType l = 0; l < names->GetNumberOfValues(); ++l)
    {
      ok &= std::fprintf(f, "# label %lld %s\n", static_cast<long long>(l),
              names->GetValue(l).c_str()) > 0;
    }
  }
  ok &= std::fprintf(f, "\nDimension 3\n\nVertices\n%lld\n",
          static_cast<long long>(grid->GetNumberOfPoints())) > 0;
  vtkPoints* points = grid->GetPoints();
  for (vtkIdType i = 0; ok && i < points->GetNumberOfPoints(); ++i)
  {
    double p[3];
    points->GetPoint(i, p);
    ok &= std::fprintf(f, "%.17g %.17g %.17g 0\n", p[0], p[1], p[2]) > 0;
  }
  if (pairs)
  {
    ok &= std::fprintf(f, "\nTriangles\n%lld\n", static_cast<long long>(boundary->GetNumberOfCells())) > 0;
    vtkCellArray* polys = boundary->GetPolys();
    vtkIdType c = 0;
    const vtkIdType* ids;
    vtkIdType count;
    for (polys->InitTraversal(); ok && polys->GetNextCell(count, ids); ++c)
    {
      if (count != 3)
      {
        std::fclose(f);
        fail("boundary cell " + std::to_string(c) + " is not a triangle");
        return;
      }
      const long long ref = 256LL * static_cast<long long>(pairs->GetComponent(c, 0)) +
        static_cast<long long>(pairs->GetComponent(c, 1));
      ok &= std::fprintf(f, "%lld %lld %lld %lld\n", static_cast<long long>(ids[0] + 1),
              static_cast<long long>(ids[1] + 1), static_cast<long long>(ids[2] + 1), ref) > 0;
    }
  }
  ok &= std::fprintf(f, "\nTetrahedra\n%lld\n", static_cast<long long>(nCells)) > 0;
  vtkCellArray* cells = grid->GetCells();
  {
    vtkIdType c = 0;
    const vtkIdType* ids;
    vtkIdType count;
    for (cells->InitTraversal(); ok && cells->GetNextCell(count, ids); ++c)
    {
      ok &= std::fprintf(f, "%lld %lld %lld %lld %lld\n", static_cast<long long>(ids[0] + 1),
              static_cast<long long>(ids[1] + 1), static_cast<long long>(ids[2] + 1),
              static_cast<long long>(ids[3] + 1), static_cast<long long>(labels->GetComponent(c, 0))) > 0;
    }
  }
  ok &= std::fprintf(f, "\nEnd\n") > 0;
  ok &= std::fclose(f) == 0;
  if (!ok || !file.Commit())
  {
    fail("cannot write '" + this->FileName + "'");
  }
}

void vtkDBSMeditWriter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << this->FileName << "\n";
}
