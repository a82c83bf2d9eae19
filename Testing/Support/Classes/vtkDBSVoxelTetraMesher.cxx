// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSVoxelTetraMesher.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkUnstructuredGrid.h"

#include <cmath>
#include <vector>

vtkStandardNewMacro(vtkDBSVoxelTetraMesher);

vtkDBSVoxelTetraMesher::vtkDBSVoxelTetraMesher() = default;

void vtkDBSVoxelTetraMesher::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "ExcludedLabel: " << this->ExcludedLabel << "\n";
}

int vtkDBSVoxelTetraMesher::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkDBSVoxelTetraMesher::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outputVector);
  vtkDataArray* labels = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!labels || labels->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("the label image needs one-component point scalars (the labels)");
    return 0;
  }
  int dims[3];
  input->GetDimensions(dims);
  const vtkIdType nvox = static_cast<vtkIdType>(dims[0]) * dims[1] * dims[2];
  if (nvox <= 0)
  {
    vtkErrorMacro("the label image is empty");
    return 0;
  }
  int extent[6];
  input->GetExtent(extent);
  const vtkIdType cx = dims[0] + 1, cy = dims[1] + 1, cz = dims[2] + 1;
  std::vector<vtkIdType> cornerId(static_cast<size_t>(cx * cy * cz), -1);
  auto corner = [&](int i, int j, int k) -> vtkIdType& {
    return cornerId[static_cast<size_t>(i + cx * (j + cy * static_cast<vtkIdType>(k)))];
  };

  // The six tetrahedra of the cube [0,1]^3 along the diagonal 0 -> 7
  // (corner bit 1 = +x, 2 = +y, 4 = +z), one per axis order; odd orders are
  // written with two vertices swapped so that every tetrahedron is
  // positively oriented.
  static const int tets[6][4] = { { 0, 1, 3, 7 }, { 0, 3, 2, 7 }, { 0, 2, 6, 7 }, { 0, 6, 4, 7 },
    { 0, 4, 5, 7 }, { 0, 5, 1, 7 } };

  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkNew<vtkCellArray> cells;
  vtkNew<vtkIntArray> cellLabels;
  cellLabels->SetName("label");
  std::vector<vtkIdType> ids(4);
  for (int k = 0; k < dims[2]; ++k)
  {
    for (int j = 0; j < dims[1]; ++j)
    {
      for (int i = 0; i < dims[0]; ++i)
      {
        const vtkIdType v = i + dims[0] * (j + static_cast<vtkIdType>(dims[1]) * k);
        const int label = static_cast<int>(std::lround(labels->GetComponent(v, 0)));
        if (label == this->ExcludedLabel)
        {
          continue;
        }
        vtkIdType c[8];
        for (int b = 0; b < 8; ++b)
        {
          const int ci = i + (b & 1), cj = j + ((b >> 1) & 1), ck = k + ((b >> 2) & 1);
          vtkIdType& id = corner(ci, cj, ck);
          if (id < 0)
          {
            const double index[3] = { extent[0] + ci - 0.5, extent[2] + cj - 0.5,
              extent[4] + ck - 0.5 };
            double world[3];
            input->TransformContinuousIndexToPhysicalPoint(index, world);
            id = points->InsertNextPoint(world);
          }
          c[b] = id;
        }
        for (const auto& t : tets)
        {
          const vtkIdType tet[4] = { c[t[0]], c[t[1]], c[t[2]], c[t[3]] };
          cells->InsertNextCell(4, tet);
          cellLabels->InsertNextValue(label);
        }
      }
    }
    this->UpdateProgress(static_cast<double>(k + 1) / dims[2]);
  }
  output->SetPoints(points);
  output->SetCells(VTK_TETRA, cells);
  output->GetCellData()->AddArray(cellLabels);
  output->GetFieldData()->ShallowCopy(input->GetFieldData());
  return 1;
}
