// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadRepresentation.h"

#include "vtkCallbackCommand.h"
#include "vtkCommand.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkMath.h"
#include <algorithm>
#include <cmath>
#include "vtkObjectFactory.h"
#include "vtkPlane.h"
#include "vtkPointHandleRepresentation3D.h"
#include "vtkProperty.h"

vtkStandardNewMacro(vtkDBSLeadRepresentation);
vtkCxxSetObjectMacro(vtkDBSLeadRepresentation, ConstraintPlane, vtkPlane);

vtkDBSLeadRepresentation::vtkDBSLeadRepresentation()
{
  // Target handle orange, entry handle blue, a thin line between.
  this->GetPoint1Representation()->GetProperty()->SetColor(1.0, 0.55, 0.1);
  this->GetPoint2Representation()->GetProperty()->SetColor(0.2, 0.5, 1.0);
  this->GetLineProperty()->SetLineWidth(1.0);
  this->SetHandleSize(8.0);
  this->LeadObserver = vtkCallbackCommand::New();
  this->LeadObserver->SetCallback(&vtkDBSLeadRepresentation::OnLeadModified);
  this->LeadObserver->SetClientData(this);
}

vtkDBSLeadRepresentation::~vtkDBSLeadRepresentation()
{
  this->SetLead(nullptr);
  this->SetConstraintPlane(nullptr);
  this->LeadObserver->Delete();
}

void vtkDBSLeadRepresentation::SetLead(vtkDBSLead* lead)
{
  if (lead == this->Lead)
  {
    return;
  }
  if (this->Lead)
  {
    this->Lead->RemoveObserver(this->LeadObserverTag);
    this->Lead->UnRegister(this);
  }
  this->Lead = lead;
  if (lead)
  {
    lead->Register(this);
    this->LeadObserverTag = lead->AddObserver(vtkCommand::ModifiedEvent, this->LeadObserver);
    this->PlaceOnLead();
  }
  this->Modified();
}

void vtkDBSLeadRepresentation::PlaceOnLead()
{
  if (!this->Lead)
  {
    return;
  }
  double t[3], e[3];
  this->Lead->GetTarget(t);
  this->Lead->GetEntry(e);
  // PlaceWidget sizes the handles from the bounds; then the exact points.
  double bounds[6];
  for (int a = 0; a < 3; ++a)
  {
    bounds[2 * a] = std::min(t[a], e[a]);
    bounds[2 * a + 1] = std::max(t[a], e[a]);
  }
  this->PlaceWidget(bounds);
  this->SetPoint1WorldPosition(t);
  this->SetPoint2WorldPosition(e);
}

void vtkDBSLeadRepresentation::ApplyToLead()
{
  if (!this->Lead)
  {
    return;
  }
  double p[2][3];
  this->GetPoint1WorldPosition(p[0]);
  this->GetPoint2WorldPosition(p[1]);
  if (this->ConstraintPlane)
  {
    double origin[3], normal[3];
    this->ConstraintPlane->GetOrigin(origin);
    this->ConstraintPlane->GetNormal(normal);
    vtkMath::Normalize(normal);
    if (this->ConstraintMode == MoveParallel)
    {
      // The displacement from the lead's present points, without its normal part.
      double from[2][3];
      this->Lead->GetTarget(from[0]);
      this->Lead->GetEntry(from[1]);
      for (int i = 0; i < 2; ++i)
      {
        double d[3];
        vtkMath::Subtract(p[i], from[i], d);
        const double along = vtkMath::Dot(d, normal);
        for (int a = 0; a < 3; ++a)
        {
          p[i][a] = from[i][a] + d[a] - along * normal[a];
        }
      }
    }
    else
    {
      for (auto& point : p)
      {
        double projected[3];
        vtkPlane::ProjectPoint(point, origin, normal, projected);
        std::copy(projected, projected + 3, point);
      }
    }
  }
  const double length = std::sqrt(vtkMath::Distance2BetweenPoints(p[0], p[1]));
  vtkDBSElectrodeModel* model = this->Lead->GetModel();
  const double shortest = model ? model->GetActiveLength() : 0.0;
  if (!(length >= shortest) || length == 0.0)
  {
    vtkWarningMacro("lead '" << this->Lead->GetName() << "': move refused, the entry would be "
                             << length << " mm from the target (at least " << shortest
                             << " mm)");
    this->PlaceOnLead();
    return;
  }
  this->SetPoint1WorldPosition(p[0]);
  this->SetPoint2WorldPosition(p[1]);
  this->Applying = true;
  this->Lead->SetTarget(p[0]);
  this->Lead->SetEntry(p[1]);
  this->Applying = false;
}

void vtkDBSLeadRepresentation::SetConstraintMode(int mode)
{
  if (mode != KeepOnPlane && mode != MoveParallel)
  {
    vtkErrorMacro("constraint mode " << mode << " is not KeepOnPlane (0) or MoveParallel (1)");
    return;
  }
  if (mode != this->ConstraintMode)
  {
    this->ConstraintMode = mode;
    this->Modified();
  }
}

void vtkDBSLeadRepresentation::OnLeadModified(vtkObject*, unsigned long, void* self, void*)
{
  auto* representation = static_cast<vtkDBSLeadRepresentation*>(self);
  if (!representation->Applying)
  {
    double t[3], e[3];
    representation->Lead->GetTarget(t);
    representation->Lead->GetEntry(e);
    representation->SetPoint1WorldPosition(t);
    representation->SetPoint2WorldPosition(e);
  }
}

void vtkDBSLeadRepresentation::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lead: " << (this->Lead ? this->Lead->GetName() : "(none)") << "\n";
  os << indent << "ConstraintPlane: " << this->ConstraintPlane << "\n";
  os << indent << "ConstraintMode: "
     << (this->ConstraintMode == MoveParallel ? "MoveParallel" : "KeepOnPlane") << "\n";
}
