// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSFieldResampler.h"

#include "dbsTetraBasis.h"

#include "vtkCellData.h"
#include "vtkDataArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"

#include <algorithm>
#include <cmath>
#include <vector>

vtkStandardNewMacro(vtkDBSFieldResampler);

vtkDBSFieldResampler::vtkDBSFieldResampler()
{
  this->SetNumberOfInputPorts(2);
  this->SetNumberOfOutputPorts(3);
}

void vtkDBSFieldResampler::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "VTAThreshold: " << this->VTAThreshold << "\n";
  os << indent << "OutsidePotential: " << this->OutsidePotential << "\n";
  os << indent << "ActivatedVolume: " << this->ActivatedVolume << "\n";
}

int vtkDBSFieldResampler::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(),
    port == 0 ? "vtkImageData" : "vtkUnstructuredGrid");
  return 1;
}

int vtkDBSFieldResampler::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* in = inputVector[0]->GetInformationObject(0);
  for (int port = 0; port < 3; ++port)
  {
    vtkInformation* out = outputVector->GetInformationObject(port);
    out->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(),
      in->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()), 6);
    out->Set(vtkDataObject::SPACING(), in->Get(vtkDataObject::SPACING()), 3);
    out->Set(vtkDataObject::ORIGIN(), in->Get(vtkDataObject::ORIGIN()), 3);
    if (in->Has(vtkDataObject::DIRECTION()))
    {
      out->Set(vtkDataObject::DIRECTION(), in->Get(vtkDataObject::DIRECTION()), 9);
    }
    vtkDataObject::SetPointDataActiveScalarInfo(
      out, port == VTAPort ? VTK_UNSIGNED_CHAR : VTK_FLOAT, 1);
  }
  return 1;
}

int vtkDBSFieldResampler::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  vtkInformation* in = inputVector[0]->GetInformationObject(0);
  in->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(),
    in->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()), 6);
  return 1;
}

int vtkDBSFieldResampler::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* grid = vtkImageData::GetData(inputVector[0]);
  vtkUnstructuredGrid* mesh = vtkUnstructuredGrid::GetData(inputVector[1]);
  this->ActivatedVolume = 0.0;
  this->CoveredVoxels = 0;
  if (!grid || !mesh)
  {
    vtkErrorMacro("needs the image grid (input 0) and the solved mesh (input 1)");
    return 0;
  }
  vtkDataArray* potential = mesh->GetPointData()->GetArray("potential");
  vtkDataArray* magnitude = mesh->GetCellData()->GetArray("|E|");
  vtkDataArray* conductivity = mesh->GetCellData()->GetArray("conductivity");
  if (!potential || !magnitude)
  {
    vtkErrorMacro("the mesh has no point array \"potential\" or no cell array \"|E|\" "
                  "(is it vtkDBSFieldSolver's output?)");
    return 0;
  }
  int extent[6];
  grid->GetExtent(extent);
  const int nx = extent[1] - extent[0] + 1, ny = extent[3] - extent[2] + 1,
            nz = extent[5] - extent[4] + 1;
  if (nx <= 0 || ny <= 0 || nz <= 0)
  {
    vtkErrorMacro("the image grid is empty");
    return 0;
  }
  vtkImageData* outputs[3];
  for (int port = 0; port < 3; ++port)
  {
    outputs[port] = vtkImageData::GetData(outputVector, port);
    outputs[port]->SetExtent(extent);
    outputs[port]->SetSpacing(grid->GetSpacing());
    outputs[port]->SetOrigin(grid->GetOrigin());
    outputs[port]->SetDirectionMatrix(grid->GetDirectionMatrix());
    outputs[port]->AllocateScalars(port == VTAPort ? VTK_UNSIGNED_CHAR : VTK_FLOAT, 1);
  }
  outputs[0]->GetPointData()->GetScalars()->SetName("potential");
  outputs[1]->GetPointData()->GetScalars()->SetName("|E|");
  outputs[2]->GetPointData()->GetScalars()->SetName("vta");
  float* v = static_cast<float*>(outputs[0]->GetScalarPointer());
  float* e = static_cast<float*>(outputs[1]->GetScalarPointer());
  unsigned char* vta = static_cast<unsigned char*>(outputs[2]->GetScalarPointer());
  const vtkIdType nvox = static_cast<vtkIdType>(nx) * ny * nz;
  std::fill(v, v + nvox, static_cast<float>(this->OutsidePotential));
  std::fill(e, e + nvox, 0.0f);
  std::fill(vta, vta + nvox, static_cast<unsigned char>(0));
  std::vector<char> claimed(nvox, 0);

  const vtkIdType ncells = mesh->GetNumberOfCells();
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const int type = mesh->GetCellType(c);
    if (type != VTK_TETRA && type != VTK_QUADRATIC_TETRA)
    {
      continue;
    }
    const int order = type == VTK_TETRA ? 1 : 2;
    if (conductivity && !(conductivity->GetComponent(c, 0) > 0.0))
    {
      continue;
    }
    const vtkIdType* pts;
    vtkIdType npts;
    mesh->GetCellPoints(c, npts, pts);
    double x[4][3], lo[3] = { 1e300, 1e300, 1e300 }, hi[3] = { -1e300, -1e300, -1e300 };
    double nodal[10];
    bool finite = true;
    for (vtkIdType a = 0; a < npts; ++a)
    {
      nodal[a] = potential->GetComponent(pts[a], 0);
      finite = finite && std::isfinite(nodal[a]);
    }
    if (!finite)
    {
      continue;
    }
    for (int a = 0; a < 4; ++a)
    {
      mesh->GetPoint(pts[a], x[a]);
      double index[3];
      grid->TransformPhysicalPointToContinuousIndex(x[a], index);
      for (int k = 0; k < 3; ++k)
      {
        lo[k] = std::min(lo[k], index[k]);
        hi[k] = std::max(hi[k], index[k]);
      }
    }
    // Barycentric gradients: rows of J^-1, J = [x1-x0, x2-x0, x3-x0]. J is
    // inverted by vtkMath (adjoint / det), as before the basis was shared:
    // the solver's cofactors x 1/det would move the last bits.
    double j[3][3], inv[3][3];
    dbs::tetra::Jacobian(x, j);
    const double det = vtkMath::Determinant3x3(j);
    if (det == 0.0 || !std::isfinite(det))
    {
      continue;
    }
    vtkMath::Invert3x3(j, inv);
    int ilo[3], ihi[3];
    bool empty = false;
    for (int k = 0; k < 3; ++k)
    {
      ilo[k] = std::max(extent[2 * k], static_cast<int>(std::ceil(lo[k] - 1e-9)));
      ihi[k] = std::min(extent[2 * k + 1], static_cast<int>(std::floor(hi[k] + 1e-9)));
      empty = empty || ilo[k] > ihi[k];
    }
    if (empty)
    {
      continue;
    }
    const float fieldValue = static_cast<float>(magnitude->GetComponent(c, 0));
    for (int k = ilo[2]; k <= ihi[2]; ++k)
    {
      for (int j = ilo[1]; j <= ihi[1]; ++j)
      {
        for (int i = ilo[0]; i <= ihi[0]; ++i)
        {
          const vtkIdType id = (i - extent[0]) +
            nx * ((j - extent[2]) + static_cast<vtkIdType>(ny) * (k - extent[4]));
          if (claimed[id])
          {
            continue;
          }
          double p[3];
          grid->TransformIndexToPhysicalPoint(i, j, k, p);
          double l[4];
          dbs::tetra::BarycentricCoordinates(inv, x[0], p, l);
          if (l[0] < -1e-9 || l[1] < -1e-9 || l[2] < -1e-9 || l[3] < -1e-9)
          {
            continue;
          }
          const double value = dbs::tetra::Interpolate(order, l, nodal);
          claimed[id] = 1;
          v[id] = static_cast<float>(value);
          e[id] = fieldValue;
          vta[id] = fieldValue >= this->VTAThreshold ? 1 : 0;
        }
      }
    }
    if (c % 65536 == 0)
    {
      this->UpdateProgress(static_cast<double>(c) / ncells);
    }
  }
  const double* s = grid->GetSpacing();
  const double voxel = std::abs(s[0] * s[1] * s[2] * grid->GetDirectionMatrix()->Determinant());
  vtkIdType activated = 0;
  for (vtkIdType id = 0; id < nvox; ++id)
  {
    this->CoveredVoxels += claimed[id];
    activated += vta[id];
  }
  this->ActivatedVolume = activated * voxel;
  return 1;
}
