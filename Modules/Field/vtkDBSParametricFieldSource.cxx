// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSParametricFieldSource.h"

#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkDBSParametricFieldSource);

vtkDBSParametricFieldSource::vtkDBSParametricFieldSource() = default;

vtkDBSParametricFieldSource::~vtkDBSParametricFieldSource()
{
  this->RemoveAllLeads();
}

void vtkDBSParametricFieldSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Leads: " << this->Leads.size() << "\n";
  os << indent << "Profile: " << this->Profile << "\n";
  os << indent << "AxialRadius: " << this->AxialRadius << "\n";
  os << indent << "RadialRadius: " << this->RadialRadius << "\n";
  os << indent << "Conductivity: " << this->Conductivity << "\n";
}

void vtkDBSParametricFieldSource::AddLead(vtkDBSLead* lead)
{
  if (!lead)
  {
    return;
  }
  lead->Register(this);
  this->Leads.push_back(lead);
  this->Modified();
}

void vtkDBSParametricFieldSource::RemoveAllLeads()
{
  for (vtkDBSLead* lead : this->Leads)
  {
    lead->UnRegister(this);
  }
  this->Leads.clear();
  this->Modified();
}

vtkMTimeType vtkDBSParametricFieldSource::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  for (vtkDBSLead* lead : this->Leads)
  {
    t = std::max(t, lead->GetMTime());
  }
  return t;
}

int vtkDBSParametricFieldSource::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkDBSParametricFieldSource::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkDataObject::SetPointDataActiveScalarInfo(outputVector->GetInformationObject(0), VTK_FLOAT, 1);
  return 1;
}

namespace
{
struct ActiveContact
{
  double Centre[3];
  double Axis[3];
  double Strength; // U r0 (V mm) or I / (4 pi sigma) (V mm)
  double Radius;
};
} // namespace

int vtkDBSParametricFieldSource::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* grid = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  std::vector<ActiveContact> contacts;
  for (vtkDBSLead* lead : this->Leads)
  {
    if (!lead->Validate())
    {
      vtkErrorMacro("lead '" << lead->GetName() << "': " << lead->GetValidationMessage());
      return 0;
    }
    vtkDBSElectrodeModel* model = lead->GetModel();
    for (int k = 0; k < lead->GetNumberOfContacts(); ++k)
    {
      if (lead->GetContactState(k) == vtkDBSLead::Off)
      {
        continue;
      }
      ActiveContact c;
      const double s = 0.5 * (model->GetContactStart(k) + model->GetContactEnd(k));
      const double radial = model->IsContactSegment(k) ? model->GetRadius() : 0.0;
      const double angle = model->GetContactAngleStart(k) + 0.5 * model->GetContactAngleExtent(k);
      const double frame[3] = { s, radial, angle };
      lead->LeadToWorld(frame, c.Centre);
      lead->GetAxis(c.Axis);
      c.Radius = model->GetRadius();
      const double amplitude = lead->GetContactAmplitude(k);
      c.Strength = lead->GetContactUnit(k) == vtkDBSLead::Volt
        ? amplitude * c.Radius
        // mA / (S/m) = 1e-3 A * m / S = V m; in V mm: x 1e3 -> I[mA] / sigma.
        : amplitude / (4.0 * 3.14159265358979323846 * this->Conductivity);
      contacts.push_back(c);
    }
  }
  this->ActiveContacts = static_cast<int>(contacts.size());
  if (contacts.empty())
  {
    vtkErrorMacro("no active contact: every contact of the " << this->Leads.size()
                                                               << " lead(s) is off");
    return 0;
  }
  int extent[6];
  grid->GetExtent(extent);
  output->SetExtent(extent);
  output->SetSpacing(grid->GetSpacing());
  output->SetOrigin(grid->GetOrigin());
  output->SetDirectionMatrix(grid->GetDirectionMatrix());
  output->AllocateScalars(VTK_FLOAT, 1);
  output->GetPointData()->GetScalars()->SetName("field");
  float* out = static_cast<float*>(output->GetScalarPointer());
  const int nx = extent[1] - extent[0] + 1, ny = extent[3] - extent[2] + 1;
  const int nz = extent[5] - extent[4] + 1;
  const int profile = this->Profile;
  const double ra = this->AxialRadius, rr = this->RadialRadius;
  vtkSMPTools::For(0, nz, [&](vtkIdType kb, vtkIdType ke) {
    for (vtkIdType k = kb; k < ke; ++k)
    {
      for (int j = 0; j < ny; ++j)
      {
        for (int i = 0; i < nx; ++i)
        {
          double p[3];
          grid->TransformIndexToPhysicalPoint(
            extent[0] + i, extent[2] + j, extent[4] + static_cast<int>(k), p);
          double value = profile == Distance ? 1e300 : 0.0;
          double e[3] = { 0.0, 0.0, 0.0 };
          for (const auto& c : contacts)
          {
            const double d[3] = { p[0] - c.Centre[0], p[1] - c.Centre[1], p[2] - c.Centre[2] };
            const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            if (profile == Distance)
            {
              value = std::min(value, r);
            }
            else if (profile == Ellipsoid)
            {
              const double t = d[0] * c.Axis[0] + d[1] * c.Axis[1] + d[2] * c.Axis[2];
              const double rho2 = std::max(0.0, r * r - t * t);
              if (t * t / (ra * ra) + rho2 / (rr * rr) <= 1.0)
              {
                value = 1.0;
              }
            }
            else
            {
              const double rc = std::max(r, c.Radius);
              const double f = r > 0.0 ? c.Strength / (rc * rc * r) : 0.0;
              for (int q = 0; q < 3; ++q)
              {
                e[q] += f * d[q];
              }
            }
          }
          if (profile == PointSource)
          {
            value = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
          }
          out[i + nx * (j + static_cast<vtkIdType>(ny) * k)] = static_cast<float>(value);
        }
      }
    }
  });
  return 1;
}
