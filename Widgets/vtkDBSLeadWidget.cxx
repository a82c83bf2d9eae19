// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadWidget.h"

#include "vtkCallbackCommand.h"
#include "vtkCommand.h"
#include "vtkDBSLeadRepresentation.h"
#include "vtkObjectFactory.h"

vtkStandardNewMacro(vtkDBSLeadWidget);

vtkDBSLeadWidget::vtkDBSLeadWidget()
  : InteractionCallback(vtkCallbackCommand::New())
{
  // Our own interaction events carry the handle moves into the lead.
  this->InteractionCallback->SetCallback(&vtkDBSLeadWidget::OnInteraction);
  this->InteractionCallback->SetClientData(this);
  this->AddObserver(vtkCommand::InteractionEvent, this->InteractionCallback);
  this->AddObserver(vtkCommand::EndInteractionEvent, this->InteractionCallback);
}

vtkDBSLeadWidget::~vtkDBSLeadWidget()
{
  this->InteractionCallback->Delete();
}

void vtkDBSLeadWidget::CreateDefaultRepresentation()
{
  if (!this->WidgetRep)
  {
    this->WidgetRep = vtkDBSLeadRepresentation::New();
  }
}

vtkDBSLeadRepresentation* vtkDBSLeadWidget::GetLeadRepresentation()
{
  this->CreateDefaultRepresentation();
  return vtkDBSLeadRepresentation::SafeDownCast(this->WidgetRep);
}

void vtkDBSLeadWidget::SetLead(vtkDBSLead* lead)
{
  if (vtkDBSLeadRepresentation* representation = this->GetLeadRepresentation())
  {
    representation->SetLead(lead);
  }
  else
  {
    vtkErrorMacro("SetLead: the representation is not a vtkDBSLeadRepresentation");
  }
}

void vtkDBSLeadWidget::SetConstraintPlane(vtkPlane* plane)
{
  if (vtkDBSLeadRepresentation* representation = this->GetLeadRepresentation())
  {
    representation->SetConstraintPlane(plane);
  }
}

void vtkDBSLeadWidget::OnInteraction(vtkObject*, unsigned long, void* self, void*)
{
  auto* widget = static_cast<vtkDBSLeadWidget*>(self);
  if (vtkDBSLeadRepresentation* representation =
        vtkDBSLeadRepresentation::SafeDownCast(widget->WidgetRep))
  {
    representation->ApplyToLead();
  }
}

void vtkDBSLeadWidget::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
}
