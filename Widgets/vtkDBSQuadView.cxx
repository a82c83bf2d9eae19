// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSQuadView.h"

#include "dbsAtomicFile.h"

#include "vtkCamera.h"
#include "vtkColorTransferFunction.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadActor.h"
#include "vtkDBSLeadToggleButtons.h"
#include "vtkDBSLeadWidget.h"
#include "vtkRenderWindowInteractor.h"
#include "vtkDBSLeadSliceOverlay.h"
#include "vtkDataArray.h"
#include "vtkGPUVolumeRayCastMapper.h"
#include "vtkImageData.h"
#include "vtkImageProperty.h"
#include "vtkImageResliceMapper.h"
#include "vtkCallbackCommand.h"
#include "vtkImplicitPlaneRepresentation.h"
#include "vtkImplicitPlaneWidget2.h"
#include "vtkProperty.h"
#include "vtkImageSlice.h"
#include "vtkLookupTable.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkObjectFactory.h"
#include "vtkPNGWriter.h"
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkTextActor.h"
#include "vtkTextProperty.h"
#include "vtkPlaneCollection.h"
#include "vtkVolume.h"
#include "vtkAbstractVolumeMapper.h"
#include "vtkVolumeProperty.h"
#include "vtkWindowToImageFilter.h"

#include "vtkAutoInit.h"

// The quad view creates render windows, GPU volume mappers and text: make
// sure the OpenGL implementations are registered even when the caller (a
// Python script, say) has not loaded them.
VTK_MODULE_INIT(vtkRenderingOpenGL2);
VTK_MODULE_INIT(vtkRenderingVolumeOpenGL2);
VTK_MODULE_INIT(vtkRenderingFreeType);

#include <algorithm>
#include <string>

vtkStandardNewMacro(vtkDBSQuadView);

namespace
{
const double ViewportBounds[4][4] = {
  { 0.0, 0.5, 0.5, 1.0 }, // axial, upper left
  { 0.5, 0.5, 1.0, 1.0 }, // sagittal, upper right
  { 0.0, 0.0, 0.5, 0.5 }, // MRI 3D, lower left
  { 0.5, 0.0, 1.0, 0.5 }  // scene with leads, lower right
};
const char* const Captions[4] = { "axial", "sagittal", "MRI 3D", "leads 3D" };

vtkSmartPointer<vtkTextActor> Caption(const char* text)
{
  auto actor = vtkSmartPointer<vtkTextActor>::New();
  actor->SetInput(text);
  actor->GetTextProperty()->SetFontSize(14);
  actor->GetTextProperty()->SetColor(0.92, 0.92, 0.92);
  actor->GetTextProperty()->SetVerticalJustificationToTop();
  actor->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  actor->GetPositionCoordinate()->SetValue(0.03, 0.97);
  return actor;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSQuadView::vtkDBSQuadView()
{
  this->Window->SetSize(800, 800);
  this->Window->SetMultiSamples(0); // deterministic pixels for baselines
  for (int v = 0; v < 4; ++v)
  {
    this->Renderers[v]->SetViewport(ViewportBounds[v][0], ViewportBounds[v][1],
      ViewportBounds[v][2], ViewportBounds[v][3]);
    this->Renderers[v]->SetBackground(v < 2 ? 0.0 : 0.08, v < 2 ? 0.0 : 0.09, v < 2 ? 0.0 : 0.12);
    this->Renderers[v]->AddViewProp(Caption(Captions[v]));
    this->Window->AddRenderer(this->Renderers[v]);
  }
  // The two 3D views share one camera.
  this->Renderers[Scene3D]->SetActiveCamera(this->Renderers[Volume3D]->GetActiveCamera());
  this->AxialPlane->SetNormal(0.0, 0.0, 1.0);
  this->SagittalPlane->SetNormal(1.0, 0.0, 0.0);
  this->CutPlane->SetNormal(0.0, -1.0, 0.0);
}

vtkDBSQuadView::~vtkDBSQuadView() = default;

//------------------------------------------------------------------------------
void vtkDBSQuadView::SetImage(vtkImageData* image)
{
  this->Image = image;
  this->Built = false;
  this->Modified();
}

vtkImageData* vtkDBSQuadView::GetImage()
{
  return this->Image;
}

int vtkDBSQuadView::AddLead(vtkDBSLead* lead)
{
  if (!lead)
  {
    vtkErrorMacro("AddLead: no lead given");
    return -1;
  }
  this->Leads.emplace_back(lead);
  auto actor = vtkSmartPointer<vtkDBSLeadActor>::New();
  actor->SetLead(lead);
  this->LeadActors.push_back(actor);
  this->Renderers[Scene3D]->AddViewProp(actor);
  vtkPlane* planes[2] = { this->AxialPlane, this->SagittalPlane };
  for (int v = 0; v < 2; ++v)
  {
    auto overlay = vtkSmartPointer<vtkDBSLeadSliceOverlay>::New();
    overlay->SetLeadActor(actor);
    overlay->SetSlicePlane(planes[v]);
    overlay->SetSlabThickness(this->SlabThickness);
    overlay->AddToRenderer(this->Renderers[v]);
    this->Overlays.push_back(overlay);
  }
  if (this->Interactor)
  {
    this->SetInteractor(this->Interactor); // widgets and a button for the new lead
  }
  this->Modified();
  return static_cast<int>(this->Leads.size()) - 1;
}

vtkDBSLeadActor* vtkDBSQuadView::GetLeadActor(int index)
{
  return index >= 0 && index < this->GetNumberOfLeads() ? this->LeadActors[index].Get() : nullptr;
}

vtkDBSLeadSliceOverlay* vtkDBSQuadView::GetSliceOverlay(int lead, int viewport)
{
  const size_t index = static_cast<size_t>(2 * lead + viewport);
  return lead >= 0 && (viewport == Axial || viewport == Sagittal) && index < this->Overlays.size()
    ? this->Overlays[index].Get()
    : nullptr;
}

void vtkDBSQuadView::SetFocus(double x, double y, double z)
{
  this->Focus[0] = x;
  this->Focus[1] = y;
  this->Focus[2] = z;
  this->AxialPlane->SetOrigin(this->Focus);
  this->SagittalPlane->SetOrigin(this->Focus);
  this->CutPlane->SetOrigin(this->Focus);
  if (this->Built)
  {
    this->PlaceCameras();
  }
  this->Modified();
}

void vtkDBSQuadView::SetSliceWindow(double low, double high)
{
  this->SliceLow = low;
  this->SliceHigh = high;
  this->Built = false;
  this->Modified();
}

void vtkDBSQuadView::SetVolumeProperty(vtkVolumeProperty* property)
{
  this->VolumeProperty = property;
  this->Built = false;
  this->Modified();
}

void vtkDBSQuadView::SetSize(int width, int height)
{
  this->Window->SetSize(width, height);
}

vtkRenderWindow* vtkDBSQuadView::GetRenderWindow()
{
  return this->Window;
}

vtkRenderer* vtkDBSQuadView::GetRenderer(int viewport)
{
  return viewport >= 0 && viewport < 4 ? this->Renderers[viewport].Get() : nullptr;
}

vtkPlane* vtkDBSQuadView::GetAxialPlane()
{
  return this->AxialPlane;
}

vtkPlane* vtkDBSQuadView::GetSagittalPlane()
{
  return this->SagittalPlane;
}

vtkCamera* vtkDBSQuadView::GetSceneCamera()
{
  return this->Renderers[Scene3D]->GetActiveCamera();
}

//------------------------------------------------------------------------------
vtkSmartPointer<vtkImageSlice> vtkDBSQuadView::MakeSlice(vtkPlane* plane)
{
  vtkNew<vtkImageResliceMapper> mapper;
  mapper->SetInputData(this->Plain);
  mapper->SetSlicePlane(plane);
  mapper->SliceFacesCameraOff();
  mapper->SliceAtFocalPointOff();
  auto slice = vtkSmartPointer<vtkImageSlice>::New();
  slice->SetMapper(mapper);
  double low = this->SliceLow, high = this->SliceHigh;
  if (!(high > low))
  {
    double range[2];
    this->Image->GetScalarRange(range);
    low = range[0];
    high = range[1] > range[0] ? range[1] : range[0] + 1.0;
  }
  slice->GetProperty()->SetColorWindow(high - low);
  slice->GetProperty()->SetColorLevel(0.5 * (high + low));
  slice->GetProperty()->SetInterpolationTypeToLinear();
  vtkNew<vtkMatrix4x4> placement;
  vtkMatrix3x3* d = this->Image->GetDirectionMatrix();
  const double* origin = this->Image->GetOrigin();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      placement->SetElement(r, c, d->GetElement(r, c));
    }
    placement->SetElement(r, 3, origin[r]);
  }
  slice->SetUserMatrix(placement);
  this->Slices.push_back(slice);
  return slice;
}

void vtkDBSQuadView::SetSceneVolume(vtkVolume* volume)
{
  this->SceneVolume = volume;
  this->Built = false;
  this->Modified();
}

vtkVolume* vtkDBSQuadView::GetSceneVolume()
{
  return this->SceneVolume;
}

vtkSmartPointer<vtkVolume> vtkDBSQuadView::MakeVolume()
{
  vtkNew<vtkGPUVolumeRayCastMapper> mapper;
  mapper->SetInputData(this->Plain);
  mapper->SetBlendModeToComposite();
  mapper->AutoAdjustSampleDistancesOff();
  const double* s = this->Image->GetSpacing();
  mapper->SetSampleDistance(0.5 * std::min(s[0], std::min(s[1], s[2])));
  mapper->AddClippingPlane(this->CutPlane);
  auto volume = vtkSmartPointer<vtkVolume>::New();
  volume->SetMapper(mapper);
  if (!this->VolumeProperty)
  {
    double range[2];
    this->Image->GetScalarRange(range);
    const double width = range[1] > range[0] ? range[1] - range[0] : 1.0;
    vtkNew<vtkColorTransferFunction> colour;
    colour->AddRGBPoint(range[0], 0.0, 0.0, 0.0);
    colour->AddRGBPoint(range[0] + width, 1.0, 1.0, 1.0);
    vtkNew<vtkPiecewiseFunction> opacity;
    opacity->AddPoint(range[0] + 0.4 * width, 0.0);
    opacity->AddPoint(range[0] + width, 1.0);
    this->VolumeProperty = vtkSmartPointer<vtkVolumeProperty>::New();
    this->VolumeProperty->SetColor(colour);
    this->VolumeProperty->SetScalarOpacity(opacity);
    this->VolumeProperty->SetInterpolationTypeToLinear();
  }
  volume->SetProperty(this->VolumeProperty);
  vtkNew<vtkMatrix4x4> placement;
  vtkMatrix3x3* d = this->Image->GetDirectionMatrix();
  const double* origin = this->Image->GetOrigin();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      placement->SetElement(r, c, d->GetElement(r, c));
    }
    placement->SetElement(r, 3, origin[r]);
  }
  volume->SetUserMatrix(placement);
  return volume;
}

void vtkDBSQuadView::Build()
{
  // The mappers see an axis-aligned copy at the origin; the direction and
  // origin go into each prop's matrix, so oblique images are placed right.
  this->Plain = vtkSmartPointer<vtkImageData>::New();
  this->Plain->ShallowCopy(this->Image);
  this->Plain->SetOrigin(0.0, 0.0, 0.0);
  vtkNew<vtkMatrix3x3> identity;
  this->Plain->SetDirectionMatrix(identity);
  for (auto& slice : this->Slices)
  {
    for (int v = 0; v < 4; ++v)
    {
      this->Renderers[v]->RemoveViewProp(slice);
    }
  }
  this->Slices.clear();
  for (int v = Volume3D; v <= Scene3D; ++v)
  {
    this->Renderers[v]->RemoveAllViewProps();
    this->Renderers[v]->AddViewProp(Caption(Captions[v]));
  }
  this->Renderers[Axial]->AddViewProp(this->MakeSlice(this->AxialPlane));
  this->Renderers[Sagittal]->AddViewProp(this->MakeSlice(this->SagittalPlane));
  this->Renderers[Volume3D]->AddViewProp(this->MakeVolume());
  // Cut open like the MRI volume, so the leads inside the brain show.
  this->SceneProp = this->SceneVolume ? this->SceneVolume : this->MakeVolume();
  this->UpdateSceneClipping();
  this->Renderers[Scene3D]->AddViewProp(this->SceneProp);
  // In 3D the slice's background (air, below 5 % of the grey window) is
  // transparent, so the slice does not hide the head below it.
  vtkSmartPointer<vtkImageSlice> slice3D = this->MakeSlice(this->AxialPlane);
  const double window = slice3D->GetProperty()->GetColorWindow();
  const double level = slice3D->GetProperty()->GetColorLevel();
  vtkNew<vtkLookupTable> grey;
  grey->SetNumberOfTableValues(256);
  grey->SetRange(level - 0.5 * window, level + 0.5 * window);
  for (int i = 0; i < 256; ++i)
  {
    const double g = i / 255.0;
    grey->SetTableValue(i, g, g, g, i < 13 ? 0.0 : 1.0);
  }
  grey->Build();
  slice3D->GetProperty()->SetLookupTable(grey);
  slice3D->GetProperty()->UseLookupTableScalarRangeOn();
  this->Renderers[Scene3D]->AddViewProp(slice3D);
  for (auto& actor : this->LeadActors)
  {
    this->Renderers[Scene3D]->AddViewProp(actor);
  }
  this->Built = true;
  this->PlaceCameras();
}

void vtkDBSQuadView::PlaceCameras()
{
  const double* f = this->Focus;
  // Axial from superior with anterior up; sagittal from the right with
  // superior up.
  const double positions[2][3] = { { f[0], f[1], f[2] + 300.0 }, { f[0] + 300.0, f[1], f[2] } };
  const double up[2][3] = { { 0.0, 1.0, 0.0 }, { 0.0, 0.0, 1.0 } };
  for (int v = 0; v < 2; ++v)
  {
    vtkCamera* camera = this->Renderers[v]->GetActiveCamera();
    camera->ParallelProjectionOn();
    camera->SetFocalPoint(f[0], f[1], f[2]);
    camera->SetPosition(positions[v][0], positions[v][1], positions[v][2]);
    camera->SetViewUp(up[v][0], up[v][1], up[v][2]);
    camera->SetParallelScale(0.5 * this->SliceFieldOfView);
    this->Renderers[v]->ResetCameraClippingRange();
  }
  // 3D: from anterior-right-superior, the whole head in view, centred on the focus.
  vtkCamera* camera = this->GetSceneCamera();
  camera->SetFocalPoint(f[0], f[1], f[2]);
  camera->SetPosition(f[0] + 0.45 * 400.0, f[1] + 1.0 * 400.0, f[2] + 0.5 * 400.0);
  camera->SetViewUp(0.0, 0.0, 1.0);
  this->Renderers[Volume3D]->ResetCamera();
  camera->SetFocalPoint(f[0], f[1], f[2]);
  camera->Zoom(1.4);
  this->Renderers[Volume3D]->ResetCameraClippingRange();
  this->Renderers[Scene3D]->ResetCameraClippingRange();
}

//------------------------------------------------------------------------------
void vtkDBSQuadView::SetInteractor(vtkRenderWindowInteractor* interactor)
{
  for (auto& widget : this->Widgets)
  {
    widget->Off();
  }
  if (this->ClipWidget)
  {
    this->ClipWidget->Off();
    this->ClipWidget = nullptr;
  }
  if (this->Buttons)
  {
    this->Buttons->Off();
  }
  this->Widgets.clear();
  this->Buttons = nullptr;
  this->Interactor = interactor;
  if (!interactor)
  {
    return;
  }
  interactor->SetRenderWindow(this->Window);
  this->ClipWidget = vtkSmartPointer<vtkImplicitPlaneWidget2>::New();
  vtkNew<vtkImplicitPlaneRepresentation> clipRep;
  clipRep->SetScaleEnabled(false);
  clipRep->SetOutlineTranslation(false);
  clipRep->GetPlaneProperty()->SetOpacity(0.15);
  this->ClipWidget->SetRepresentation(clipRep);
  this->ClipWidget->SetInteractor(interactor);
  this->ClipWidget->SetDefaultRenderer(this->Renderers[Scene3D]);
  this->ClipWidget->SetCurrentRenderer(this->Renderers[Scene3D]);
  vtkNew<vtkCallbackCommand> moved;
  moved->SetCallback(&vtkDBSQuadView::ClipWidgetMoved);
  moved->SetClientData(this);
  this->ClipWidget->AddObserver(vtkCommand::InteractionEvent, moved);
  this->Buttons = vtkSmartPointer<vtkDBSLeadToggleButtons>::New();
  this->Buttons->SetInteractor(interactor);
  this->Buttons->SetRenderer(this->Renderers[Scene3D]);
  vtkPlane* planes[3] = { this->AxialPlane, this->SagittalPlane, nullptr };
  const int viewports[3] = { Axial, Sagittal, Scene3D };
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    for (int v = 0; v < 3; ++v)
    {
      auto widget = vtkSmartPointer<vtkDBSLeadWidget>::New();
      widget->SetInteractor(interactor);
      widget->SetDefaultRenderer(this->Renderers[viewports[v]]);
      widget->SetCurrentRenderer(this->Renderers[viewports[v]]);
      widget->SetLead(this->Leads[l]);
      widget->SetConstraintPlane(planes[v]);
      this->Widgets.push_back(widget);
    }
    this->Buttons->AddLead(this->LeadActors[l]);
  }
}

void vtkDBSQuadView::EnableInteraction()
{
  if (!this->Interactor)
  {
    vtkErrorMacro("EnableInteraction: set an interactor first (SetInteractor)");
    return;
  }
  for (auto& widget : this->Widgets)
  {
    widget->On();
  }
  this->Buttons->On();
  if (this->ClipPlaneWidgetEnabled)
  {
    if (!this->Built)
    {
      this->Build();
    }
    auto* rep = vtkImplicitPlaneRepresentation::SafeDownCast(this->ClipWidget->GetRepresentation());
    double bounds[6];
    this->SceneProp->GetBounds(bounds);
    rep->SetPlaceFactor(1.0);
    rep->PlaceWidget(bounds);
    rep->SetOrigin(this->ClipPlane->GetOrigin());
    rep->SetNormal(this->ClipPlane->GetNormal());
    this->ClipWidget->On();
  }
}

void vtkDBSQuadView::SetClipPlaneWidget(bool on)
{
  if (on == this->ClipPlaneWidgetEnabled)
  {
    return;
  }
  this->ClipPlaneWidgetEnabled = on;
  if (on)
  {
    // The widget starts where the fixed cut is, so turning it on alone
    // does not change the picture.
    this->ClipPlane->SetOrigin(this->CutPlane->GetOrigin());
    this->ClipPlane->SetNormal(this->CutPlane->GetNormal());
  }
  else if (this->ClipWidget)
  {
    this->ClipWidget->Off();
  }
  this->UpdateSceneClipping();
  this->Modified();
}

vtkPlane* vtkDBSQuadView::GetClipPlane()
{
  return this->ClipPlane;
}

vtkImplicitPlaneWidget2* vtkDBSQuadView::GetClipWidget()
{
  return this->ClipWidget;
}

void vtkDBSQuadView::UpdateSceneClipping()
{
  vtkAbstractVolumeMapper* mapper = this->SceneProp ? this->SceneProp->GetMapper() : nullptr;
  if (!mapper)
  {
    return;
  }
  vtkPlane* keep = this->ClipPlaneWidgetEnabled ? this->ClipPlane.Get() : this->CutPlane.Get();
  vtkPlane* drop = this->ClipPlaneWidgetEnabled ? this->CutPlane.Get() : this->ClipPlane.Get();
  vtkPlaneCollection* planes = mapper->GetClippingPlanes();
  if (planes && planes->IsItemPresent(drop))
  {
    mapper->RemoveClippingPlane(drop);
  }
  planes = mapper->GetClippingPlanes();
  if (!planes || !planes->IsItemPresent(keep))
  {
    mapper->AddClippingPlane(keep);
  }
}

void vtkDBSQuadView::ClipWidgetMoved(vtkObject* caller, unsigned long, void* self, void*)
{
  auto* view = static_cast<vtkDBSQuadView*>(self);
  auto* widget = vtkImplicitPlaneWidget2::SafeDownCast(caller);
  auto* rep = widget ? vtkImplicitPlaneRepresentation::SafeDownCast(widget->GetRepresentation())
                     : nullptr;
  if (rep)
  {
    // The mapper reads its planes at every render; the widget renders next.
    rep->GetPlane(view->ClipPlane);
  }
}

vtkDBSLeadWidget* vtkDBSQuadView::GetLeadWidget(int lead, int viewport)
{
  const int slot = viewport == Axial ? 0 : (viewport == Sagittal ? 1 : (viewport == Scene3D ? 2 : -1));
  const size_t index = static_cast<size_t>(3 * lead + slot);
  return lead >= 0 && slot >= 0 && index < this->Widgets.size() ? this->Widgets[index].Get() : nullptr;
}

vtkDBSLeadToggleButtons* vtkDBSQuadView::GetToggleButtons()
{
  return this->Buttons;
}

//------------------------------------------------------------------------------
void vtkDBSQuadView::Render()
{
  if (!this->Image || !this->Image->GetPointData()->GetScalars())
  {
    vtkErrorMacro("no image to show (SetImage)");
    return;
  }
  if (!this->Built)
  {
    this->Build();
  }
  for (auto& overlay : this->Overlays)
  {
    overlay->SetSlabThickness(this->SlabThickness);
  }
  this->Window->SetOffScreenRendering(this->OffScreen ? 1 : 0);
  this->Window->Render();
}

bool vtkDBSQuadView::WritePNG(const std::string& path)
{
  if (!this->Image || !this->Image->GetPointData()->GetScalars())
  {
    vtkErrorMacro("cannot write " << path << ": no image to show (SetImage)");
    return false;
  }
  this->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(this->Window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  dbs::AtomicFile file(path);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(grab->GetOutputPort());
  writer->SetFileName(file.GetTemporaryPath().c_str());
  writer->Write();
  std::string error;
  if (writer->GetErrorCode() != 0)
  {
    vtkErrorMacro("cannot write " << path);
    return false;
  }
  if (!file.Commit(&error))
  {
    vtkErrorMacro("cannot write " << path << ": " << error);
    return false;
  }
  return true;
}

void vtkDBSQuadView::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Focus: (" << this->Focus[0] << ", " << this->Focus[1] << ", " << this->Focus[2]
     << ") mm\n";
  os << indent << "SliceFieldOfView: " << this->SliceFieldOfView << " mm\n";
  os << indent << "SlabThickness: " << this->SlabThickness << " mm\n";
  os << indent << "Leads: " << this->Leads.size() << "\n";
  os << indent << "OffScreen: " << this->OffScreen << "\n";
}
