// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSPowerLawContrast.h"

#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

vtkStandardNewMacro(vtkDBSPowerLawContrast);

namespace
{
struct Mapping
{
  double WindowMinimum, InverseWidth; // InverseWidth 0 for a zero-width window
  double Gamma, Scale;
  double OutputMinimum, OutputWidth;
  bool Clamp;

  double operator()(double x) const
  {
    double r = (x - this->WindowMinimum) * this->InverseWidth;
    if (this->Clamp)
    {
      r = std::min(1.0, std::max(0.0, r));
    }
    const double s = this->Scale * std::copysign(std::pow(std::abs(r), this->Gamma), r);
    return this->OutputMinimum + s * this->OutputWidth;
  }
};

template <class Out>
inline Out Store(double y)
{
  if constexpr (std::is_floating_point<Out>::value)
  {
    return static_cast<Out>(y);
  }
  else
  {
    if (std::isnan(y))
    {
      return Out(0);
    }
    // Round to nearest, then saturate to the type's range.
    const double lo = static_cast<double>(std::numeric_limits<Out>::lowest());
    const double hi = static_cast<double>(std::numeric_limits<Out>::max());
    return static_cast<Out>(std::min(hi, std::max(lo, std::round(y))));
  }
}

template <class In, class Out>
void Transform(const In* in, Out* out, vtkIdType n, const Mapping& map)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType v = begin; v < end; ++v)
    {
      out[v] = Store<Out>(map(static_cast<double>(in[v])));
    }
  });
}

bool IsScalarType(int type)
{
  switch (type)
  {
    vtkTemplateMacro(return true);
    default:
      return false;
  }
}

template <class In>
void TransformTo(const In* in, vtkDataArray* out, vtkIdType n, const Mapping& map)
{
  switch (out->GetDataType())
  {
    vtkTemplateMacro(Transform(in, static_cast<VTK_TT*>(out->GetVoidPointer(0)), n, map));
  }
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSPowerLawContrast::vtkDBSPowerLawContrast()
  : Gamma(0.5)
  , Scale(1.0)
  , UseExplicitWindow(false)
  , WindowMinimum(0.0)
  , WindowMaximum(1.0)
  , UseExplicitOutputRange(false)
  , OutputMinimum(0.0)
  , OutputMaximum(1.0)
  , ClampToWindow(true)
  , OutputScalarType(-1)
{
}

//------------------------------------------------------------------------------
int vtkDBSPowerLawContrast::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int type = this->OutputScalarType;
  int components = 1;
  if (vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
        inInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS))
  {
    if (type < 0)
    {
      type = scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE());
    }
    if (scalarInfo->Has(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS()))
    {
      components = scalarInfo->Get(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS());
    }
  }
  if (type >= 0)
  {
    vtkDataObject::SetPointDataActiveScalarInfo(outInfo, type, components);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSPowerLawContrast::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  vtkDataArray* inScalars = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!inScalars)
  {
    vtkErrorMacro("The input has no point scalars.");
    return 0;
  }
  const int outType = this->OutputScalarType < 0 ? inScalars->GetDataType() : this->OutputScalarType;
  if (!IsScalarType(outType))
  {
    vtkErrorMacro("OutputScalarType " << this->OutputScalarType << " is not a VTK scalar type.");
    return 0;
  }
  if (!(this->Gamma > 0.0) || !(this->Scale > 0.0))
  {
    vtkErrorMacro("Gamma " << this->Gamma << " and Scale " << this->Scale << " must both be > 0.");
    return 0;
  }
  double window[2];
  if (this->UseExplicitWindow)
  {
    window[0] = this->WindowMinimum;
    window[1] = this->WindowMaximum;
    if (!std::isfinite(window[0]) || !std::isfinite(window[1]) || window[1] < window[0])
    {
      vtkErrorMacro("The window [" << window[0] << ", " << window[1]
                                   << "] must be finite with WindowMinimum <= WindowMaximum.");
      return 0;
    }
  }
  else
  {
    // Over all components, NaN ignored.
    window[0] = std::numeric_limits<double>::infinity();
    window[1] = -window[0];
    for (int c = 0; c < inScalars->GetNumberOfComponents(); ++c)
    {
      double range[2];
      inScalars->GetRange(range, c);
      window[0] = std::min(window[0], range[0]);
      window[1] = std::max(window[1], range[1]);
    }
    if (!(window[0] <= window[1]))
    {
      window[0] = window[1] = 0.0; // no finite value at all
    }
  }
  const double outputRange[2] = { this->UseExplicitOutputRange ? this->OutputMinimum : window[0],
    this->UseExplicitOutputRange ? this->OutputMaximum : window[1] };
  if (!std::isfinite(outputRange[0]) || !std::isfinite(outputRange[1]))
  {
    vtkErrorMacro("The output range [" << outputRange[0] << ", " << outputRange[1] << "] must be finite.");
    return 0;
  }
  const double width = window[1] - window[0];
  const Mapping map{ window[0], width > 0.0 ? 1.0 / width : 0.0, this->Gamma, this->Scale,
    outputRange[0], outputRange[1] - outputRange[0], this->ClampToWindow };

  output->SetExtent(input->GetExtent());
  output->AllocateScalars(outType, inScalars->GetNumberOfComponents());
  vtkDataArray* outScalars = output->GetPointData()->GetScalars();
  outScalars->SetName(inScalars->GetName());
  const vtkIdType n = inScalars->GetNumberOfValues();
  switch (inScalars->GetDataType())
  {
    vtkTemplateMacro(TransformTo(static_cast<const VTK_TT*>(inScalars->GetVoidPointer(0)), outScalars, n, map));
    default:
      vtkErrorMacro("Unsupported input scalar type " << inScalars->GetDataTypeAsString() << ".");
      return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSPowerLawContrast::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Gamma: " << this->Gamma << "\n";
  os << indent << "Scale: " << this->Scale << "\n";
  os << indent << "UseExplicitWindow: " << this->UseExplicitWindow << " [" << this->WindowMinimum
     << ", " << this->WindowMaximum << "]\n";
  os << indent << "UseExplicitOutputRange: " << this->UseExplicitOutputRange << " ["
     << this->OutputMinimum << ", " << this->OutputMaximum << "]\n";
  os << indent << "ClampToWindow: " << this->ClampToWindow << "\n";
  os << indent << "OutputScalarType: " << this->OutputScalarType << "\n";
}
