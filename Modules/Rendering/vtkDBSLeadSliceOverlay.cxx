// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadSliceOverlay.h"

#include "vtkActor.h"
#include "vtkCallbackCommand.h"
#include "vtkCommand.h"
#include "vtkCutter.h"
#include "vtkDBSLeadActor.h"
#include "vtkLookupTable.h"
#include "vtkMath.h"
#include "vtkObjectFactory.h"
#include "vtkPlane.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"
#include "vtkRenderer.h"

#include <algorithm>

vtkStandardNewMacro(vtkDBSLeadSliceOverlay);

vtkDBSLeadSliceOverlay::vtkDBSLeadSliceOverlay()
{
  this->SlabMapper->AddClippingPlane(this->Near);
  this->SlabMapper->AddClippingPlane(this->Far);
  this->SlabMapper->SetScalarModeToUseCellFieldData();
  this->SlabMapper->SelectColorArray("Part");
  this->SlabMapper->UseLookupTableScalarRangeOn();
  this->SlabMapper->SetColorModeToMapScalars();
  this->Slab->SetMapper(this->SlabMapper);
  this->Slab->GetProperty()->SetAmbient(0.3);

  this->OutlineMapper->SetInputConnection(this->Cutter->GetOutputPort());
  this->OutlineMapper->ScalarVisibilityOff();
  this->Outline->SetMapper(this->OutlineMapper);
  this->Outline->GetProperty()->SetColor(1.0, 1.0, 0.2);
  this->Outline->GetProperty()->SetLineWidth(2.0);
  this->Outline->GetProperty()->LightingOff();
  // Lines exactly on the slice would fight the image for depth: pull them
  // towards the camera.
  this->OutlineMapper->SetResolveCoincidentTopologyToPolygonOffset();
  this->OutlineMapper->SetRelativeCoincidentTopologyLineOffsetParameters(-2.0, -8.0);

  this->PlaneObserver->SetCallback(&vtkDBSLeadSliceOverlay::OnPlaneModified);
  this->PlaneObserver->SetClientData(this);
  this->LeadObserver->SetCallback(&vtkDBSLeadSliceOverlay::OnLeadModified);
  this->LeadObserver->SetClientData(this);
}

vtkDBSLeadSliceOverlay::~vtkDBSLeadSliceOverlay()
{
  this->SetSlicePlane(nullptr);
  this->SetLeadActor(nullptr);
}

void vtkDBSLeadSliceOverlay::SetLeadActor(vtkDBSLeadActor* lead)
{
  if (lead == this->LeadActor)
  {
    return;
  }
  if (this->LeadActor)
  {
    this->LeadActor->RemoveObserver(this->LeadObserverTag);
    this->LeadActor->UnRegister(this);
  }
  this->LeadActor = lead;
  if (lead)
  {
    lead->Register(this);
    this->LeadObserverTag = lead->AddObserver(vtkCommand::ModifiedEvent, this->LeadObserver);
    this->SetVisibility(lead->GetVisibility() != 0);
    this->SlabMapper->SetInputConnection(lead->GetMeshPort());
    this->SlabMapper->SetLookupTable(lead->GetLookupTable());
    this->Cutter->SetInputConnection(lead->GetMeshPort());
  }
  this->Modified();
}

void vtkDBSLeadSliceOverlay::SetSlicePlane(vtkPlane* plane)
{
  if (plane == this->SlicePlane)
  {
    return;
  }
  if (this->SlicePlane)
  {
    this->SlicePlane->RemoveObserver(this->ObserverTag);
    this->SlicePlane->UnRegister(this);
  }
  this->SlicePlane = plane;
  if (plane)
  {
    plane->Register(this);
    this->ObserverTag = plane->AddObserver(vtkCommand::ModifiedEvent, this->PlaneObserver);
    this->Cutter->SetCutFunction(plane);
    this->UpdateSlab();
  }
  this->Modified();
}

void vtkDBSLeadSliceOverlay::SetSlabThickness(double thickness)
{
  thickness = std::min(std::max(thickness, 0.01), 100.0);
  if (thickness != this->SlabThickness)
  {
    this->SlabThickness = thickness;
    this->UpdateSlab();
    this->Modified();
  }
}

void vtkDBSLeadSliceOverlay::SetOutlineColor(double r, double g, double b)
{
  this->Outline->GetProperty()->SetColor(r, g, b);
}

void vtkDBSLeadSliceOverlay::SetOutlineWidth(double width)
{
  this->Outline->GetProperty()->SetLineWidth(static_cast<float>(width));
}

void vtkDBSLeadSliceOverlay::OnPlaneModified(vtkObject*, unsigned long, void* self, void*)
{
  static_cast<vtkDBSLeadSliceOverlay*>(self)->UpdateSlab();
}

void vtkDBSLeadSliceOverlay::OnLeadModified(vtkObject*, unsigned long, void* self, void*)
{
  auto* overlay = static_cast<vtkDBSLeadSliceOverlay*>(self);
  overlay->SetVisibility(overlay->LeadActor && overlay->LeadActor->GetVisibility() != 0);
}

void vtkDBSLeadSliceOverlay::UpdateSlab()
{
  if (!this->SlicePlane)
  {
    return;
  }
  double origin[3], normal[3];
  this->SlicePlane->GetOrigin(origin);
  this->SlicePlane->GetNormal(normal);
  if (vtkMath::Normalize(normal) == 0.0)
  {
    vtkErrorMacro("the slice plane has a zero normal");
    return;
  }
  // vtkPlane clipping keeps the side the normal points to: the near plane at
  // origin - h n keeps +n, the far plane at origin + h n keeps -n.
  const double h = 0.5 * this->SlabThickness;
  this->Near->SetOrigin(origin[0] - h * normal[0], origin[1] - h * normal[1], origin[2] - h * normal[2]);
  this->Near->SetNormal(normal);
  this->Far->SetOrigin(origin[0] + h * normal[0], origin[1] + h * normal[1], origin[2] + h * normal[2]);
  this->Far->SetNormal(-normal[0], -normal[1], -normal[2]);
}

void vtkDBSLeadSliceOverlay::AddToRenderer(vtkRenderer* renderer)
{
  renderer->AddActor(this->Slab);
  renderer->AddActor(this->Outline);
}

void vtkDBSLeadSliceOverlay::SetVisibility(bool visible)
{
  this->Slab->SetVisibility(visible);
  this->Outline->SetVisibility(visible);
}

void vtkDBSLeadSliceOverlay::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "SlabThickness: " << this->SlabThickness << " mm\n";
  os << indent << "SlicePlane: " << this->SlicePlane << "\n";
  os << indent << "LeadActor: " << this->LeadActor << "\n";
}
