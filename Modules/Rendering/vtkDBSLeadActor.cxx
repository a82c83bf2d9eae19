// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadActor.h"

#include "vtkActor.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadSource.h"
#include "vtkLookupTable.h"
#include "vtkObjectFactory.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"

#include <algorithm>

vtkStandardNewMacro(vtkDBSLeadActor);

vtkDBSLeadActor::vtkDBSLeadActor()
{
  this->Mapper->SetInputConnection(this->Source->GetOutputPort());
  this->Mapper->SetScalarModeToUseCellFieldData();
  this->Mapper->SelectColorArray("Part");
  this->Mapper->SetLookupTable(this->Table);
  this->Mapper->UseLookupTableScalarRangeOn();
  this->Mapper->SetColorModeToMapScalars();
  this->Mapper->ScalarVisibilityOn();
  this->Mesh->SetMapper(this->Mapper);
  this->Mesh->GetProperty()->SetSpecular(0.4);
  this->Mesh->GetProperty()->SetSpecularPower(30.0);
  this->AddPart(this->Mesh);
}

vtkDBSLeadActor::~vtkDBSLeadActor() = default;

void vtkDBSLeadActor::SetLead(vtkDBSLead* lead)
{
  this->Source->SetLead(lead);
  this->Modified();
}

vtkDBSLead* vtkDBSLeadActor::GetLead()
{
  return this->Source->GetLead();
}

void vtkDBSLeadActor::SetResolution(int resolution)
{
  this->Source->SetResolution(resolution);
}

int vtkDBSLeadActor::GetResolution()
{
  return this->Source->GetResolution();
}

vtkAlgorithmOutput* vtkDBSLeadActor::GetMeshPort()
{
  return this->Source->GetOutputPort();
}

vtkLookupTable* vtkDBSLeadActor::GetLookupTable()
{
  this->UpdateColorsIfNeeded();
  return this->Table;
}

vtkActor* vtkDBSLeadActor::GetMeshActor()
{
  return this->Mesh;
}

void vtkDBSLeadActor::UpdateColors()
{
  vtkDBSLead* lead = this->GetLead();
  const int contacts = lead ? lead->GetNumberOfContacts() : 0;
  this->Table->SetNumberOfTableValues(contacts + 1);
  // Entry p covers [p - 0.5, p + 0.5): integer part values index exactly.
  this->Table->SetTableRange(-0.5, contacts + 0.5);
  const double* c = this->InsulationColor;
  this->Table->SetTableValue(0, c[0], c[1], c[2], 1.0);
  for (int k = 0; k < contacts; ++k)
  {
    const int state = lead->GetContactState(k);
    c = state == vtkDBSLead::Cathode ? this->CathodeColor
                                     : (state == vtkDBSLead::Anode ? this->AnodeColor : this->OffColor);
    this->Table->SetTableValue(k + 1, c[0], c[1], c[2], 1.0);
  }
  this->Table->Build();
  this->ColorsTime = std::max(this->GetMTime(), lead ? lead->GetMTime() : 0);
}

void vtkDBSLeadActor::UpdateColorsIfNeeded()
{
  vtkDBSLead* lead = this->GetLead();
  const vtkMTimeType t = std::max(this->GetMTime(), lead ? lead->GetMTime() : 0);
  if (t > this->ColorsTime || this->ColorsTime == 0)
  {
    this->UpdateColors();
  }
}

void vtkDBSLeadActor::GetPartColor(int part, double rgb[3])
{
  this->UpdateColorsIfNeeded();
  double rgba[4] = { 0.0, 0.0, 0.0, 1.0 };
  if (part >= 0 && part < this->Table->GetNumberOfTableValues())
  {
    this->Table->GetTableValue(part, rgba);
  }
  std::copy(rgba, rgba + 3, rgb);
}

double* vtkDBSLeadActor::GetBounds()
{
  return this->GetLead() ? this->Superclass::GetBounds() : nullptr;
}

int vtkDBSLeadActor::RenderOpaqueGeometry(vtkViewport* viewport)
{
  this->UpdateColorsIfNeeded();
  return this->Superclass::RenderOpaqueGeometry(viewport);
}

int vtkDBSLeadActor::RenderTranslucentPolygonalGeometry(vtkViewport* viewport)
{
  this->UpdateColorsIfNeeded();
  return this->Superclass::RenderTranslucentPolygonalGeometry(viewport);
}

void vtkDBSLeadActor::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lead: " << (this->GetLead() ? this->GetLead()->GetName() : "(none)") << "\n";
  os << indent << "Resolution: " << this->Source->GetResolution() << "\n";
}
