// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsITKImageBridge.h"

#include "vtkDataArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"

#include <algorithm>

namespace dbs
{
namespace itkbridge
{
namespace
{
constexpr double Flip[3] = { -1.0, -1.0, 1.0 }; // RAS <-> LPS
}

FloatImage::Pointer ToITK(vtkImageData* image)
{
  vtkDataArray* scalars = image ? image->GetPointData()->GetScalars() : nullptr;
  if (!scalars)
  {
    return nullptr;
  }
  int dims[3];
  image->GetDimensions(dims);
  int extent[6];
  image->GetExtent(extent);
  double first[3];
  image->TransformIndexToPhysicalPoint(extent[0], extent[2], extent[4], first);
  const double* spacing = image->GetSpacing();
  vtkMatrix3x3* d = image->GetDirectionMatrix();

  FloatImage::Pointer out = FloatImage::New();
  FloatImage::RegionType region;
  FloatImage::SizeType size;
  FloatImage::PointType origin;
  FloatImage::SpacingType itkSpacing;
  FloatImage::DirectionType direction;
  for (int r = 0; r < 3; ++r)
  {
    size[r] = static_cast<itk::SizeValueType>(dims[r]);
    origin[r] = Flip[r] * first[r];
    itkSpacing[r] = spacing[r];
    for (int c = 0; c < 3; ++c)
    {
      direction(r, c) = Flip[r] * d->GetElement(r, c);
    }
  }
  region.SetSize(size);
  out->SetRegions(region);
  out->SetOrigin(origin);
  out->SetSpacing(itkSpacing);
  out->SetDirection(direction);
  out->Allocate();
  float* buffer = out->GetBufferPointer();
  const vtkIdType n = scalars->GetNumberOfTuples();
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      buffer[i] = static_cast<float>(scalars->GetComponent(i, 0));
    }
  });
  return out;
}

void ToVTK(const FloatImage* image, vtkImageData* out)
{
  const auto size = image->GetLargestPossibleRegion().GetSize();
  const auto& origin = image->GetOrigin();
  const auto& spacing = image->GetSpacing();
  const auto& direction = image->GetDirection();
  out->Initialize();
  out->SetExtent(0, static_cast<int>(size[0]) - 1, 0, static_cast<int>(size[1]) - 1, 0,
    static_cast<int>(size[2]) - 1);
  double o[3], s[3], dm[9];
  for (int r = 0; r < 3; ++r)
  {
    o[r] = Flip[r] * origin[r];
    s[r] = spacing[r];
    for (int c = 0; c < 3; ++c)
    {
      dm[3 * r + c] = Flip[r] * direction(r, c);
    }
  }
  out->SetOrigin(o);
  out->SetSpacing(s);
  out->SetDirectionMatrix(dm);
  vtkNew<vtkFloatArray> values;
  const vtkIdType n = static_cast<vtkIdType>(size[0] * size[1] * size[2]);
  values->SetNumberOfTuples(n);
  std::copy(image->GetBufferPointer(), image->GetBufferPointer() + n, values->GetPointer(0));
  out->GetPointData()->SetScalars(values);
}

void LPSAffineToRAS(const itk::Matrix<double, 3, 3>& a, const double t[3], vtkMatrix4x4* ras)
{
  ras->Identity();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      ras->SetElement(r, c, Flip[r] * a(r, c) * Flip[c]);
    }
    ras->SetElement(r, 3, Flip[r] * t[r]);
  }
}
}
}
