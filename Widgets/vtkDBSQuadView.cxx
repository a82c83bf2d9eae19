// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSQuadView.h"

#include "dbsViewAnnotation.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkCellArray.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkMath.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkPolyDataMapper.h"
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
#include "vtkPiecewiseFunction.h"
#include "vtkPointData.h"
#include "vtkTextActor.h"
#include "vtkTextProperty.h"
#include "vtkPlaneCollection.h"
#include "vtkVolume.h"
#include "vtkAbstractVolumeMapper.h"
#include "vtkVolumeProperty.h"

#include "vtkAutoInit.h"

// The quad view creates render windows, GPU volume mappers and text: make
// sure the OpenGL implementations are registered even when the caller (a
// Python script, say) has not loaded them.
VTK_MODULE_INIT(vtkRenderingOpenGL2);
VTK_MODULE_INIT(vtkRenderingVolumeOpenGL2);
VTK_MODULE_INIT(vtkRenderingFreeType);

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

vtkStandardNewMacro(vtkDBSQuadView);

namespace
{
// 3D Slicer's four-up layout, as fractions of the view's rectangle.
const double ViewportBounds[4][4] = {
  { 0.0, 0.5, 0.5, 1.0 }, // axial, upper left
  { 0.0, 0.0, 0.5, 0.5 }, // sagittal, lower left
  { 0.5, 0.0, 1.0, 0.5 }, // coronal, lower right
  { 0.5, 0.5, 1.0, 1.0 }  // 3D scene, upper right
};
const char* const Captions[4] = { "Axial", "Sagittal", "Coronal", "3D" };
// Slicer's view colours: red, yellow, green.
const double CaptionColours[4][3] = { { 0.95, 0.45, 0.4 }, { 0.95, 0.85, 0.35 },
  { 0.45, 0.8, 0.4 }, { 0.92, 0.92, 0.92 } };
// Camera distance from the focus (mm): outside any head.
const double CameraDistance = 500.0;
// Margin around the head in the slice views at zoom 1.
const double HeadMargin = 1.05;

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

/// Three axes (R red, A green, S blue) with their letters, for the corner renderer.
void BuildAxes(vtkRenderer* renderer)
{
  const double colours[3][3] = { { 0.95, 0.3, 0.3 }, { 0.3, 0.9, 0.3 }, { 0.35, 0.55, 1.0 } };
  const char* const letters[3] = { "R", "A", "S" };
  for (int axis = 0; axis < 3; ++axis)
  {
    vtkNew<vtkPoints> points;
    points->InsertNextPoint(0.0, 0.0, 0.0);
    double end[3] = { 0.0, 0.0, 0.0 };
    end[axis] = 1.0;
    points->InsertNextPoint(end);
    vtkNew<vtkCellArray> line;
    const vtkIdType ids[2] = { 0, 1 };
    line->InsertNextCell(2, ids);
    vtkNew<vtkPolyData> poly;
    poly->SetPoints(points);
    poly->SetLines(line);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(poly);
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(colours[axis][0], colours[axis][1], colours[axis][2]);
    actor->GetProperty()->SetLineWidth(3.0);
    actor->GetProperty()->LightingOff();
    renderer->AddViewProp(actor);
    vtkNew<vtkTextActor> label;
    label->SetInput(letters[axis]);
    label->GetTextProperty()->SetFontSize(13);
    label->GetTextProperty()->BoldOn();
    label->GetTextProperty()->SetColor(colours[axis][0], colours[axis][1], colours[axis][2]);
    label->GetTextProperty()->SetJustificationToCentered();
    label->GetTextProperty()->SetVerticalJustificationToCentered();
    label->GetPositionCoordinate()->SetCoordinateSystemToWorld();
    end[axis] = 1.3;
    label->GetPositionCoordinate()->SetValue(end);
    renderer->AddViewProp(label);
  }
}

std::string Amplitude(double value, int unit)
{
  char text[64];
  std::snprintf(text, sizeof(text), "%+.1f %s", value, unit == vtkDBSLead::MilliAmpere ? "mA" : "V");
  return text;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSQuadView::vtkDBSQuadView()
{
  for (int v = 0; v < 4; ++v)
  {
    this->Renderers[v] = vtkSmartPointer<vtkRenderer>::New();
    this->Renderers[v]->SetBackground(
      v < 3 ? 0.0 : 0.08, v < 3 ? 0.0 : 0.09, v < 3 ? 0.0 : 0.12);
  }
  for (int v = 0; v < 3; ++v)
  {
    this->Annotations[v].reset(new dbs::SliceAnnotation);
    this->Annotations[v]->SetCaption(Captions[v], CaptionColours[v]);
  }
  this->AxialPlane->SetNormal(0.0, 0.0, 1.0);
  this->SagittalPlane->SetNormal(1.0, 0.0, 0.0);
  this->CoronalPlane->SetNormal(0.0, 1.0, 0.0);
  this->CutPlane->SetNormal(0.0, -1.0, 0.0);
  // The orientation marker: drawn over the scene's corner, never picked.
  BuildAxes(this->Marker);
  this->Marker->SetPreserveColorBuffer(1);
  this->Marker->InteractiveOff();
  this->Marker->GetActiveCamera()->ParallelProjectionOn();
  this->Legend = vtkSmartPointer<vtkTextActor>::New();
  this->Legend->GetTextProperty()->SetFontSize(11);
  this->Legend->GetTextProperty()->SetColor(0.92, 0.92, 0.92);
  this->Legend->GetTextProperty()->SetVerticalJustificationToTop();
  this->Legend->GetTextProperty()->ShadowOn();
  this->Legend->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  this->Legend->GetPositionCoordinate()->SetValue(0.03, 0.91);
  this->SetDisplayConvention(Radiological);
}

vtkDBSQuadView::~vtkDBSQuadView()
{
  this->SetInteractor(nullptr);
  this->ClearProps();
  for (auto& annotation : this->Annotations)
  {
    annotation->Detach();
  }
  if (this->SceneTag)
  {
    this->Renderers[Scene3D]->RemoveObserver(this->SceneTag);
  }
  if (this->Window)
  {
    for (int v = 0; v < 4; ++v)
    {
      if (!this->HostRenderer[v])
      {
        this->Window->RemoveRenderer(this->Renderers[v]);
      }
    }
    this->Window->RemoveRenderer(this->Marker);
  }
}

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
  vtkPlane* planes[3] = { this->AxialPlane, this->SagittalPlane, this->CoronalPlane };
  for (int v = 0; v < 3; ++v)
  {
    auto overlay = vtkSmartPointer<vtkDBSLeadSliceOverlay>::New();
    overlay->SetLeadActor(actor);
    overlay->SetSlicePlane(planes[v]);
    overlay->SetSlabThickness(this->SlabThickness);
    this->Overlays.push_back(overlay);
  }
  this->Built = false;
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
  const size_t index = static_cast<size_t>(3 * lead + viewport);
  return lead >= 0 && viewport >= Axial && viewport <= Coronal && index < this->Overlays.size()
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
  this->CoronalPlane->SetOrigin(this->Focus);
  this->CutPlane->SetOrigin(this->Focus);
  if (this->Built)
  {
    this->PlaceCameras();
  }
  this->Modified();
}

void vtkDBSQuadView::SetSliceZoom(double zoom)
{
  if (!(zoom >= 0.1 && zoom <= 100.0))
  {
    vtkErrorMacro("SetSliceZoom: " << zoom << " is outside [0.1, 100]");
    return;
  }
  this->SliceZoom = zoom;
  if (this->Built)
  {
    this->PlaceCameras();
  }
  this->Modified();
}

void vtkDBSQuadView::SetDisplayConvention(int convention)
{
  if (convention != Radiological && convention != Neurological)
  {
    vtkErrorMacro("SetDisplayConvention: " << convention << " is neither Radiological (0) nor "
                                           << "Neurological (1)");
    return;
  }
  this->DisplayConvention = convention;
  const char* note = convention == Radiological
    ? "RADIOLOGICAL\npatient R on screen left"
    : "NEUROLOGICAL\npatient R on screen right";
  this->Annotations[Axial]->SetNote(note);
  this->Annotations[Coronal]->SetNote(note);
  this->Annotations[Sagittal]->SetNote("");
  if (this->Built)
  {
    this->PlaceCameras();
  }
  this->Modified();
}

void vtkDBSQuadView::SetWindowPercentiles(double low, double high)
{
  if (!(low >= 0.0 && high <= 100.0 && low < high))
  {
    vtkErrorMacro("SetWindowPercentiles: need 0 <= low < high <= 100, got " << low << ", " << high);
    return;
  }
  this->WindowPercentiles[0] = low;
  this->WindowPercentiles[1] = high;
  this->Built = false;
  this->Modified();
}

void vtkDBSQuadView::SetBackgroundFraction(double fraction)
{
  if (!(fraction >= 0.0 && fraction < 1.0))
  {
    vtkErrorMacro("SetBackgroundFraction: " << fraction << " is outside [0, 1)");
    return;
  }
  this->BackgroundFraction = fraction;
  this->Built = false;
  this->Modified();
}

void vtkDBSQuadView::SetSliceWindow(double low, double high)
{
  this->SliceLow = low;
  this->SliceHigh = high;
  this->Built = false;
  this->Modified();
}

void vtkDBSQuadView::GetSliceWindow(double window[2])
{
  window[0] = this->GreyWindow[0];
  window[1] = this->GreyWindow[1];
}

void vtkDBSQuadView::SetVolumeProperty(vtkVolumeProperty* property)
{
  this->VolumeProperty = property;
  this->Built = false;
  this->Modified();
}

//------------------------------------------------------------------------------
void vtkDBSQuadView::SetRenderWindow(vtkRenderWindow* window)
{
  if (window && window == this->Window.Get())
  {
    return;
  }
  if (this->Window)
  {
    for (int v = 0; v < 4; ++v)
    {
      if (!this->HostRenderer[v])
      {
        this->Window->RemoveRenderer(this->Renderers[v]);
      }
    }
    this->Window->RemoveRenderer(this->Marker);
  }
  this->Window = window;
  this->HostWindow = window != nullptr;
  if (window)
  {
    this->LayoutViewports();
  }
  if (this->Interactor)
  {
    this->SetInteractor(this->Interactor);
  }
  this->Modified();
}

vtkRenderWindow* vtkDBSQuadView::GetRenderWindow()
{
  if (!this->Window)
  {
    // The view's own window: multisampling off, so that the fused mapper
    // draws and the baselines' pixels do not depend on the driver.
    this->Window = vtkSmartPointer<vtkRenderWindow>::New();
    this->Window->SetSize(800, 800);
    this->Window->SetMultiSamples(0);
    this->HostWindow = false;
    this->LayoutViewports();
  }
  return this->Window;
}

void vtkDBSQuadView::SetViewportRectangle(double xmin, double ymin, double xmax, double ymax)
{
  if (!(xmin >= 0.0 && ymin >= 0.0 && xmax <= 1.0 && ymax <= 1.0 && xmin < xmax && ymin < ymax))
  {
    vtkErrorMacro("SetViewportRectangle: (" << xmin << ", " << ymin << ", " << xmax << ", " << ymax
                                            << ") is not a rectangle inside the window [0, 1]^2");
    return;
  }
  this->ViewportRectangle[0] = xmin;
  this->ViewportRectangle[1] = ymin;
  this->ViewportRectangle[2] = xmax;
  this->ViewportRectangle[3] = ymax;
  if (this->Window)
  {
    this->LayoutViewports();
  }
  this->Modified();
}

void vtkDBSQuadView::SetRenderer(int viewport, vtkRenderer* renderer)
{
  if (viewport < Axial || viewport > Scene3D)
  {
    vtkErrorMacro("SetRenderer: no viewport " << viewport);
    return;
  }
  if (renderer == this->Renderers[viewport].Get())
  {
    return;
  }
  this->ClearProps();
  if (viewport < Scene3D)
  {
    // Before the old renderer goes: the annotation observes it.
    this->Annotations[viewport]->Detach();
  }
  if (viewport == Scene3D && this->SceneTag)
  {
    this->Renderers[Scene3D]->RemoveObserver(this->SceneTag);
    this->SceneTag = 0;
  }
  if (this->Window && !this->HostRenderer[viewport])
  {
    this->Window->RemoveRenderer(this->Renderers[viewport]);
  }
  this->HostRenderer[viewport] = renderer != nullptr;
  this->Renderers[viewport] = renderer ? renderer : vtkSmartPointer<vtkRenderer>::New().Get();
  if (!renderer)
  {
    this->Renderers[viewport]->SetBackground(
      viewport < 3 ? 0.0 : 0.08, viewport < 3 ? 0.0 : 0.09, viewport < 3 ? 0.0 : 0.12);
  }
  if (this->Window)
  {
    this->LayoutViewports();
  }
  this->Built = false;
  if (this->Interactor)
  {
    this->SetInteractor(this->Interactor);
  }
  this->Modified();
}

vtkRenderer* vtkDBSQuadView::GetRenderer(int viewport)
{
  return viewport >= 0 && viewport < 4 ? this->Renderers[viewport].Get() : nullptr;
}

void vtkDBSQuadView::LayoutViewports()
{
  const double* r = this->ViewportRectangle;
  const double w = r[2] - r[0], h = r[3] - r[1];
  for (int v = 0; v < 4; ++v)
  {
    if (!this->HostRenderer[v])
    {
      this->Renderers[v]->SetViewport(r[0] + w * ViewportBounds[v][0],
        r[1] + h * ViewportBounds[v][1], r[0] + w * ViewportBounds[v][2],
        r[1] + h * ViewportBounds[v][3]);
    }
    if (!this->Window->HasRenderer(this->Renderers[v]))
    {
      this->Window->AddRenderer(this->Renderers[v]);
    }
  }
  // The marker draws after the scene (same layer, colour buffer kept).
  this->Window->RemoveRenderer(this->Marker);
  this->Window->AddRenderer(this->Marker);
  this->UpdateMarker();
}

void vtkDBSQuadView::SetSize(int width, int height)
{
  if (this->HostWindow)
  {
    vtkWarningMacro("SetSize: the host's window keeps its size");
    return;
  }
  this->GetRenderWindow()->SetSize(width, height);
}

vtkPlane* vtkDBSQuadView::GetAxialPlane()
{
  return this->AxialPlane;
}

vtkPlane* vtkDBSQuadView::GetSagittalPlane()
{
  return this->SagittalPlane;
}

vtkPlane* vtkDBSQuadView::GetCoronalPlane()
{
  return this->CoronalPlane;
}

vtkCamera* vtkDBSQuadView::GetSceneCamera()
{
  return this->Renderers[Scene3D]->GetActiveCamera();
}

std::string vtkDBSQuadView::GetOrientationLetters(int viewport, int edge)
{
  return viewport >= Axial && viewport <= Coronal ? this->Annotations[viewport]->GetLetter(edge)
                                                  : "";
}

double vtkDBSQuadView::GetScaleBarLength(int viewport)
{
  return viewport >= Axial && viewport <= Coronal
    ? this->Annotations[viewport]->GetScaleBarLength()
    : 0.0;
}

std::string vtkDBSQuadView::GetLegendText()
{
  this->UpdateLegend();
  return this->Legend->GetInput() ? this->Legend->GetInput() : "";
}

//------------------------------------------------------------------------------
namespace
{
/// The eight corners of the image's voxel box in world mm.
void WorldCorners(vtkImageData* image, double corners[8][3])
{
  int extent[6];
  image->GetExtent(extent);
  for (int k = 0; k < 8; ++k)
  {
    const double ijk[3] = { static_cast<double>(extent[(k & 1) ? 1 : 0]),
      static_cast<double>(extent[(k & 2) ? 3 : 2]), static_cast<double>(extent[(k & 4) ? 5 : 4]) };
    image->TransformContinuousIndexToPhysicalPoint(ijk, corners[k]);
  }
}
} // namespace

void vtkDBSQuadView::ComputeSliceWindow()
{
  if (this->SliceHigh > this->SliceLow)
  {
    this->GreyWindow[0] = this->SliceLow;
    this->GreyWindow[1] = this->SliceHigh;
    return;
  }
  dbs::TissueWindow(this->Image, this->WindowPercentiles[0], this->WindowPercentiles[1],
    this->BackgroundFraction, this->GreyWindow);
}

vtkSmartPointer<vtkImageSlice> vtkDBSQuadView::MakeSlice(vtkPlane* plane)
{
  vtkNew<vtkImageResliceMapper> mapper;
  mapper->SetInputData(this->Plain);
  mapper->SetSlicePlane(plane);
  mapper->SliceFacesCameraOff();
  mapper->SliceAtFocalPointOff();
  auto slice = vtkSmartPointer<vtkImageSlice>::New();
  slice->SetMapper(mapper);
  const double low = this->GreyWindow[0], high = this->GreyWindow[1];
  slice->GetProperty()->SetColorWindow(high - low);
  slice->GetProperty()->SetColorLevel(0.5 * (high + low));
  slice->GetProperty()->SetInterpolationTypeToLinear();
  vtkNew<vtkMatrix4x4> placement;
  dbs::ImagePlacement(this->Image, placement);
  slice->SetUserMatrix(placement);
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
  dbs::ImagePlacement(this->Image, placement);
  volume->SetUserMatrix(placement);
  return volume;
}

void vtkDBSQuadView::AddProp(int viewport, vtkProp* prop)
{
  this->Renderers[viewport]->AddViewProp(prop);
  this->Props[viewport].emplace_back(prop);
}

void vtkDBSQuadView::ClearProps()
{
  for (int v = 0; v < 4; ++v)
  {
    for (auto& prop : this->Props[v])
    {
      this->Renderers[v]->RemoveViewProp(prop);
    }
    this->Props[v].clear();
  }
  this->Built = false;
}

bool vtkDBSQuadView::Build()
{
  if (!this->Image || !this->Image->GetPointData()->GetScalars())
  {
    vtkErrorMacro("no image to show (SetImage)");
    return false;
  }
  this->GetRenderWindow(); // the view's own one if the host gave none
  this->ClearProps();
  // The mappers see an axis-aligned copy at the origin; the direction and
  // origin go into each prop's matrix, so oblique images are placed right.
  this->Plain = vtkSmartPointer<vtkImageData>::New();
  this->Plain->ShallowCopy(this->Image);
  this->Plain->SetOrigin(0.0, 0.0, 0.0);
  vtkNew<vtkMatrix3x3> identity;
  this->Plain->SetDirectionMatrix(identity);
  this->ComputeSliceWindow();
  vtkPlane* planes[3] = { this->AxialPlane, this->SagittalPlane, this->CoronalPlane };
  for (int v = 0; v < 3; ++v)
  {
    this->AddProp(v, this->MakeSlice(planes[v]));
    for (size_t l = 0; l < this->LeadActors.size(); ++l)
    {
      vtkDBSLeadSliceOverlay* overlay = this->Overlays[3 * l + v];
      overlay->SetSlabThickness(this->SlabThickness);
      this->AddProp(v, overlay->GetSlabActor());
      this->AddProp(v, overlay->GetOutlineActor());
    }
    this->Annotations[v]->Attach(this->Renderers[v]);
  }
  // The 3D scene: cut open by the coronal plane, so the leads inside show.
  this->SceneProp = this->SceneVolume ? this->SceneVolume : this->MakeVolume();
  this->UpdateSceneClipping();
  this->AddProp(Scene3D, this->SceneProp);
  this->AddProp(Scene3D, Caption(Captions[Scene3D]));
  this->AddProp(Scene3D, this->Legend);
  // In 3D the slice's background (air, below 5 % of the grey window) is
  // transparent, so the slice does not hide the head below it.
  vtkSmartPointer<vtkImageSlice> slice3D = this->MakeSlice(this->AxialPlane);
  vtkNew<vtkLookupTable> grey;
  grey->SetNumberOfTableValues(256);
  grey->SetRange(this->GreyWindow[0], this->GreyWindow[1]);
  for (int i = 0; i < 256; ++i)
  {
    const double g = i / 255.0;
    grey->SetTableValue(i, g, g, g, i < 13 ? 0.0 : 1.0);
  }
  grey->Build();
  slice3D->GetProperty()->SetLookupTable(grey);
  slice3D->GetProperty()->UseLookupTableScalarRangeOn();
  this->AddProp(Scene3D, slice3D);
  for (auto& actor : this->LeadActors)
  {
    this->AddProp(Scene3D, actor);
  }
  if (!this->SceneTag)
  {
    vtkNew<vtkCallbackCommand> started;
    started->SetCallback(&vtkDBSQuadView::SceneStarted);
    started->SetClientData(this);
    this->SceneTag = this->Renderers[Scene3D]->AddObserver(vtkCommand::StartEvent, started);
  }
  this->Built = true;
  this->PlaceCameras();
  this->UpdateLegend();
  return true;
}

void vtkDBSQuadView::PlaceCameras()
{
  const double* f = this->Focus;
  // Slicer's slice orientations. Radiological: axial seen from below and
  // coronal from the front (patient right on screen left); neurological:
  // from above and from behind. Sagittal from the left, anterior on the
  // left of the screen. Each row: view direction (camera to focus), view up.
  const bool radiological = this->DisplayConvention == Radiological;
  const double views[3][2][3] = {
    { { 0.0, 0.0, radiological ? 1.0 : -1.0 }, { 0.0, 1.0, 0.0 } },
    { { 1.0, 0.0, 0.0 }, { 0.0, 0.0, 1.0 } },
    { { 0.0, radiological ? -1.0 : 1.0, 0.0 }, { 0.0, 0.0, 1.0 } },
  };
  double corners[8][3];
  WorldCorners(this->Image, corners);
  double centre[3] = { 0.0, 0.0, 0.0 };
  for (const auto& c : corners)
  {
    for (int i = 0; i < 3; ++i)
    {
      centre[i] += c[i] / 8.0;
    }
  }
  for (int v = 0; v < 3; ++v)
  {
    const double* dop = views[v][0];
    const double* up = views[v][1];
    double right[3];
    vtkMath::Cross(dop, up, right);
    // The head's half extents on screen, about its centre.
    double halfWidth = 0.0, halfHeight = 0.0;
    for (const auto& c : corners)
    {
      const double d[3] = { c[0] - centre[0], c[1] - centre[1], c[2] - centre[2] };
      halfWidth = std::max(halfWidth, std::fabs(vtkMath::Dot(d, right)));
      halfHeight = std::max(halfHeight, std::fabs(vtkMath::Dot(d, up)));
    }
    double aspect = 1.0;
    const int* size = this->Window ? this->Window->GetSize() : nullptr;
    if (size && size[0] > 0 && size[1] > 0)
    {
      const double* vp = this->Renderers[v]->GetViewport();
      aspect = (vp[2] - vp[0]) * size[0] / std::max(1e-9, (vp[3] - vp[1]) * size[1]);
    }
    const double scale = HeadMargin * std::max(halfHeight, halfWidth / aspect);
    // Zoom about the focus: the in-plane offset of the head's centre from
    // the focus shrinks by the zoom, so the focus keeps its screen place.
    double toCentre[3] = { centre[0] - f[0], centre[1] - f[1], centre[2] - f[2] };
    const double along = vtkMath::Dot(toCentre, dop);
    double look[3];
    for (int i = 0; i < 3; ++i)
    {
      look[i] = f[i] + (toCentre[i] - along * dop[i]) / this->SliceZoom;
    }
    vtkCamera* camera = this->Renderers[v]->GetActiveCamera();
    camera->ParallelProjectionOn();
    camera->SetFocalPoint(look);
    camera->SetPosition(look[0] - CameraDistance * dop[0], look[1] - CameraDistance * dop[1],
      look[2] - CameraDistance * dop[2]);
    camera->SetViewUp(up[0], up[1], up[2]);
    camera->SetParallelScale(scale / this->SliceZoom);
    this->Renderers[v]->ResetCameraClippingRange();
    this->Annotations[v]->Update();
  }
  // 3D: from anterior-right-superior, the whole head in view, turning about the focus.
  vtkCamera* camera = this->GetSceneCamera();
  camera->SetFocalPoint(f[0], f[1], f[2]);
  camera->SetPosition(f[0] + 0.45 * 400.0, f[1] + 1.0 * 400.0, f[2] + 0.5 * 400.0);
  camera->SetViewUp(0.0, 0.0, 1.0);
  this->Renderers[Scene3D]->ResetCamera(this->SceneProp ? this->SceneProp->GetBounds() : nullptr);
  camera->SetFocalPoint(f[0], f[1], f[2]);
  camera->Zoom(1.15);
  this->Renderers[Scene3D]->ResetCameraClippingRange();
  this->UpdateMarker();
}

void vtkDBSQuadView::UpdateLegend()
{
  std::ostringstream text;
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    vtkDBSLead* lead = this->Leads[l];
    const double* t = lead->GetTarget();
    char target[96];
    std::snprintf(target, sizeof(target), "(%.1f, %.1f, %.1f)", t[0], t[1], t[2]);
    text << (l ? "\n" : "") << lead->GetName() << ": "
         << (lead->GetModel() ? lead->GetModel()->GetName() : "no model") << "\n   target "
         << target << " mm";
    bool any = false;
    for (int k = 0; k < lead->GetNumberOfContacts(); ++k)
    {
      const int state = lead->GetContactState(k);
      if (state == vtkDBSLead::Off)
      {
        continue;
      }
      text << (any ? ", " : "\n   ") << "C" << k << " "
           << (state == vtkDBSLead::Cathode ? "cathode" : "anode") << " "
           << Amplitude(lead->GetContactAmplitude(k), lead->GetContactUnit(k));
      any = true;
    }
    if (!any)
    {
      text << "\n   no active contact";
    }
  }
  this->Legend->SetInput(text.str().c_str());
}

void vtkDBSQuadView::UpdateMarker()
{
  // A square in the lower right corner of the 3D scene viewport.
  const double* vp = this->Renderers[Scene3D]->GetViewport();
  double side = 0.22 * std::min(vp[2] - vp[0], vp[3] - vp[1]);
  const int* size = this->Window ? this->Window->GetSize() : nullptr;
  double sx = side, sy = side;
  if (size && size[0] > 0 && size[1] > 0)
  {
    // Square in pixels.
    const double pixels = side * std::min(size[0], size[1]);
    sx = pixels / size[0];
    sy = pixels / size[1];
  }
  this->Marker->SetViewport(vp[2] - sx, vp[1], vp[2], vp[1] + sy);
  vtkCamera* scene = this->Renderers[Scene3D]->GetActiveCamera();
  double dop[3];
  scene->GetDirectionOfProjection(dop);
  vtkCamera* camera = this->Marker->GetActiveCamera();
  camera->SetFocalPoint(0.0, 0.0, 0.0);
  camera->SetPosition(-10.0 * dop[0], -10.0 * dop[1], -10.0 * dop[2]);
  camera->SetViewUp(scene->GetViewUp());
  camera->SetParallelScale(1.6);
  camera->SetClippingRange(1.0, 20.0);
}

void vtkDBSQuadView::SceneStarted(vtkObject*, unsigned long, void* self, void*)
{
  static_cast<vtkDBSQuadView*>(self)->UpdateMarker();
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
  if (interactor->GetRenderWindow() != this->GetRenderWindow())
  {
    interactor->SetRenderWindow(this->Window);
  }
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
  vtkPlane* planes[4] = { this->AxialPlane, this->SagittalPlane, this->CoronalPlane, nullptr };
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    for (int v = 0; v < 4; ++v)
    {
      auto widget = vtkSmartPointer<vtkDBSLeadWidget>::New();
      widget->SetInteractor(interactor);
      widget->SetDefaultRenderer(this->Renderers[v]);
      widget->SetCurrentRenderer(this->Renderers[v]);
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
  // Cameras first: the widgets place their handles through them.
  if (!this->Built && !this->Build())
  {
    return;
  }
  for (auto& widget : this->Widgets)
  {
    widget->On();
  }
  this->Buttons->On();
  if (this->ClipPlaneWidgetEnabled)
  {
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
  const size_t index = static_cast<size_t>(4 * lead + viewport);
  return lead >= 0 && viewport >= Axial && viewport <= Scene3D && index < this->Widgets.size()
    ? this->Widgets[index].Get()
    : nullptr;
}

vtkDBSLeadToggleButtons* vtkDBSQuadView::GetToggleButtons()
{
  return this->Buttons;
}

//------------------------------------------------------------------------------
void vtkDBSQuadView::Render()
{
  if (!this->Built && !this->Build())
  {
    return;
  }
  for (auto& overlay : this->Overlays)
  {
    overlay->SetSlabThickness(this->SlabThickness);
  }
  this->UpdateLegend();
  if (!this->HostWindow)
  {
    this->Window->SetOffScreenRendering(this->OffScreen ? 1 : 0);
  }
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
  std::string error;
  if (!dbs::WriteWindowPNG(this->Window, path, error))
  {
    vtkErrorMacro("cannot write " << path << (error.empty() ? "" : ": ") << error);
    return false;
  }
  return true;
}

void vtkDBSQuadView::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Focus: (" << this->Focus[0] << ", " << this->Focus[1] << ", " << this->Focus[2]
     << ") mm\n";
  os << indent << "SliceZoom: " << this->SliceZoom << "\n";
  os << indent << "DisplayConvention: "
     << (this->DisplayConvention == Radiological ? "Radiological" : "Neurological") << "\n";
  os << indent << "SlabThickness: " << this->SlabThickness << " mm\n";
  os << indent << "WindowPercentiles: " << this->WindowPercentiles[0] << ", "
     << this->WindowPercentiles[1] << "\n";
  os << indent << "BackgroundFraction: " << this->BackgroundFraction << "\n";
  os << indent << "SliceWindow in use: " << this->GreyWindow[0] << " .. " << this->GreyWindow[1]
     << "\n";
  os << indent << "ViewportRectangle: (" << this->ViewportRectangle[0] << ", "
     << this->ViewportRectangle[1] << ", " << this->ViewportRectangle[2] << ", "
     << this->ViewportRectangle[3] << ")\n";
  os << indent << "HostWindow: " << this->HostWindow << "\n";
  os << indent << "Leads: " << this->Leads.size() << "\n";
  os << indent << "OffScreen: " << this->OffScreen << "\n";
}
