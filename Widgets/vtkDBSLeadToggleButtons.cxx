// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadToggleButtons.h"

#include "vtkButtonWidget.h"
#include "vtkCallbackCommand.h"
#include "vtkCommand.h"
#include "vtkDBSLeadActor.h"
#include "vtkImageData.h"
#include "vtkObjectFactory.h"
#include "vtkRenderWindow.h"
#include "vtkRenderWindowInteractor.h"
#include "vtkRenderer.h"
#include "vtkTexturedButtonRepresentation2D.h"

#include <algorithm>
#include <cmath>

vtkStandardNewMacro(vtkDBSLeadToggleButtons);

namespace
{
// A square texture: `fill` inside, `rim` on a 2-pixel border.
vtkSmartPointer<vtkImageData> Square(int size, const double fill[3], const double rim[3])
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(size, size, 1);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* p = static_cast<unsigned char*>(image->GetScalarPointer());
  for (int j = 0; j < size; ++j)
  {
    for (int i = 0; i < size; ++i)
    {
      const bool border = i < 2 || j < 2 || i >= size - 2 || j >= size - 2;
      const double* c = border ? rim : fill;
      for (int k = 0; k < 3; ++k)
      {
        *p++ = static_cast<unsigned char>(std::lround(255.0 * std::min(std::max(c[k], 0.0), 1.0)));
      }
    }
  }
  return image;
}
} // namespace

vtkDBSLeadToggleButtons::vtkDBSLeadToggleButtons()
  : Callback(vtkSmartPointer<vtkCallbackCommand>::New())
{
  this->Callback->SetCallback(&vtkDBSLeadToggleButtons::OnStateChanged);
  this->Callback->SetClientData(this);
}

vtkDBSLeadToggleButtons::~vtkDBSLeadToggleButtons()
{
  this->Off();
}

void vtkDBSLeadToggleButtons::SetInteractor(vtkRenderWindowInteractor* interactor)
{
  this->Interactor = interactor;
  for (auto& button : this->Buttons)
  {
    button->SetInteractor(interactor);
  }
}

void vtkDBSLeadToggleButtons::SetRenderer(vtkRenderer* renderer)
{
  this->Renderer = renderer;
  for (auto& button : this->Buttons)
  {
    button->SetCurrentRenderer(renderer);
    button->SetDefaultRenderer(renderer);
  }
}

int vtkDBSLeadToggleButtons::AddLead(vtkDBSLeadActor* lead)
{
  if (!lead)
  {
    vtkErrorMacro("AddLead: no lead actor given");
    return -1;
  }
  const double rim[3] = { 0.9, 0.9, 0.9 };
  const double dark[3] = { 0.15, 0.15, 0.17 };
  vtkNew<vtkTexturedButtonRepresentation2D> representation;
  representation->SetNumberOfStates(2);
  representation->SetButtonTexture(0, Square(32, lead->GetCathodeColor(), rim));
  representation->SetButtonTexture(1, Square(32, dark, rim));
  auto button = vtkSmartPointer<vtkButtonWidget>::New();
  button->SetRepresentation(representation);
  button->AddObserver(vtkCommand::StateChangedEvent, this->Callback);
  if (this->Interactor)
  {
    button->SetInteractor(this->Interactor);
  }
  if (this->Renderer)
  {
    button->SetCurrentRenderer(this->Renderer);
    button->SetDefaultRenderer(this->Renderer);
  }
  representation->SetState(lead->GetVisibility() ? 0 : 1);
  this->Buttons.push_back(button);
  this->Leads.emplace_back(lead);
  return static_cast<int>(this->Buttons.size()) - 1;
}

vtkButtonWidget* vtkDBSLeadToggleButtons::GetButton(int index)
{
  return index >= 0 && index < this->GetNumberOfButtons() ? this->Buttons[index].Get() : nullptr;
}

void vtkDBSLeadToggleButtons::GetButtonCenter(int index, double center[2])
{
  double viewport[4] = { 0.0, 0.0, 1.0, 1.0 };
  int size[2] = { 300, 300 };
  if (this->Renderer && this->Renderer->GetRenderWindow())
  {
    this->Renderer->GetViewport(viewport);
    const int* s = this->Renderer->GetRenderWindow()->GetSize();
    size[0] = s[0];
    size[1] = s[1];
  }
  const double x0 = viewport[0] * size[0] + 10.0;
  const double y0 = viewport[1] * size[1] + 10.0;
  center[0] = x0 + 0.5 * this->ButtonSize;
  center[1] = y0 + index * (this->ButtonSize + 6.0) + 0.5 * this->ButtonSize;
}

void vtkDBSLeadToggleButtons::Place()
{
  // The button representation works in pixels relative to its renderer's
  // viewport (the balloon adds the renderer's origin when it tests a click).
  int origin[2] = { 0, 0 };
  if (this->Renderer && this->Renderer->GetRenderWindow())
  {
    const int* o = this->Renderer->GetOrigin();
    origin[0] = o[0];
    origin[1] = o[1];
  }
  for (int i = 0; i < this->GetNumberOfButtons(); ++i)
  {
    double c[2];
    this->GetButtonCenter(i, c);
    c[0] -= origin[0];
    c[1] -= origin[1];
    const double h = 0.5 * this->ButtonSize;
    double bounds[6] = { c[0] - h, c[0] + h, c[1] - h, c[1] + h, 0.0, 0.0 };
    auto* representation =
      vtkTexturedButtonRepresentation2D::SafeDownCast(this->Buttons[i]->GetRepresentation());
    representation->SetPlaceFactor(1.0);
    representation->PlaceWidget(bounds);
  }
}

void vtkDBSLeadToggleButtons::On()
{
  if (!this->Interactor || !this->Renderer)
  {
    vtkErrorMacro("On: set the interactor and the renderer first");
    return;
  }
  this->Place();
  for (auto& button : this->Buttons)
  {
    button->On();
  }
}

void vtkDBSLeadToggleButtons::Off()
{
  for (auto& button : this->Buttons)
  {
    if (button->GetInteractor())
    {
      button->Off();
    }
  }
}

void vtkDBSLeadToggleButtons::SetLeadVisible(int index, bool visible)
{
  if (index < 0 || index >= this->GetNumberOfButtons())
  {
    vtkErrorMacro("SetLeadVisible: button index " << index << " is out of range [0, "
                                                  << this->GetNumberOfButtons() - 1 << "]");
    return;
  }
  vtkSmartPointer<vtkButtonWidget>& button = this->Buttons[index];
  auto* representation = vtkTexturedButtonRepresentation2D::SafeDownCast(button->GetRepresentation());
  representation->SetState(visible ? 0 : 1);
  this->Leads[index]->SetVisibility(visible);
}

void vtkDBSLeadToggleButtons::OnStateChanged(vtkObject* caller, unsigned long, void* self, void*)
{
  auto* buttons = static_cast<vtkDBSLeadToggleButtons*>(self);
  for (int i = 0; i < buttons->GetNumberOfButtons(); ++i)
  {
    if (buttons->Buttons[i].Get() == caller)
    {
      auto* representation =
        vtkTexturedButtonRepresentation2D::SafeDownCast(buttons->Buttons[i]->GetRepresentation());
      buttons->Leads[i]->SetVisibility(representation->GetState() == 0);
    }
  }
}

void vtkDBSLeadToggleButtons::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Buttons: " << this->Buttons.size() << "\n";
  os << indent << "ButtonSize: " << this->ButtonSize << "\n";
}
