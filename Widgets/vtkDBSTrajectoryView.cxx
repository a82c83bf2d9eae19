// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSTrajectoryView.h"

#include "dbsViewAnnotation.h"

#include "vtkActor.h"
#include "vtkCamera.h"
#include "vtkCellArray.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadActor.h"
#include "vtkDBSLeadSliceOverlay.h"
#include "vtkImageData.h"
#include "vtkImageProperty.h"
#include "vtkImageResliceMapper.h"
#include "vtkImageSlice.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkObjectFactory.h"
#include "vtkPlane.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkPolyDataMapper.h"
#include "vtkProperty.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"

#include "vtkAutoInit.h"
VTK_MODULE_INIT(vtkRenderingOpenGL2);
VTK_MODULE_INIT(vtkRenderingFreeType);

#include <algorithm>
#include <cmath>
#include <cstdio>

vtkStandardNewMacro(vtkDBSTrajectoryView);

namespace
{
const char* const Captions[3] = { "Probe's eye", "In-line 1", "In-line 2" };
const double CaptionColour[3] = { 0.4, 0.85, 0.95 };
// The in-line views reach this far (mm) beyond the target and the entry.
const double InLineMargin = 10.0;
// Half length (mm) of the depth tick across the in-line views.
const double TickHalfLength = 8.0;
const double CameraDistance = 500.0;
} // namespace

//------------------------------------------------------------------------------
vtkDBSTrajectoryView::vtkDBSTrajectoryView()
{
  for (int v = 0; v < 3; ++v)
  {
    this->Renderers[v] = vtkSmartPointer<vtkRenderer>::New();
    this->Renderers[v]->SetBackground(0.0, 0.0, 0.0);
    this->Planes[v] = vtkSmartPointer<vtkPlane>::New();
    this->Annotations[v].reset(new dbs::SliceAnnotation);
    this->Annotations[v]->SetCaption(Captions[v], CaptionColour);
  }
  for (int t = 0; t < 2; ++t)
  {
    this->TickPoints[t] = vtkSmartPointer<vtkPoints>::New();
    this->TickPoints[t]->SetNumberOfPoints(2);
    vtkNew<vtkCellArray> line;
    const vtkIdType ids[2] = { 0, 1 };
    line->InsertNextCell(2, ids);
    vtkNew<vtkPolyData> poly;
    poly->SetPoints(this->TickPoints[t]);
    poly->SetLines(line);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(poly);
    this->DepthTicks[t] = vtkSmartPointer<vtkActor>::New();
    this->DepthTicks[t]->SetMapper(mapper);
    this->DepthTicks[t]->GetProperty()->SetColor(0.3, 0.9, 1.0);
    this->DepthTicks[t]->GetProperty()->SetLineWidth(2.0);
    this->DepthTicks[t]->GetProperty()->LightingOff();
    this->Renderers[t + 1]->AddViewProp(this->DepthTicks[t]);
  }
}

vtkDBSTrajectoryView::~vtkDBSTrajectoryView()
{
  for (auto& annotation : this->Annotations)
  {
    annotation->Detach();
  }
  if (this->Window)
  {
    for (auto& renderer : this->Renderers)
    {
      this->Window->RemoveRenderer(renderer);
    }
  }
}

void vtkDBSTrajectoryView::SetImage(vtkImageData* image)
{
  this->Image = image;
  this->Built = false;
  this->Modified();
}

vtkImageData* vtkDBSTrajectoryView::GetImage()
{
  return this->Image;
}

int vtkDBSTrajectoryView::AddLead(vtkDBSLead* lead)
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
  for (int v = 0; v < 3; ++v)
  {
    auto overlay = vtkSmartPointer<vtkDBSLeadSliceOverlay>::New();
    overlay->SetLeadActor(actor);
    overlay->SetSlicePlane(this->Planes[v]);
    overlay->SetSlabThickness(this->SlabThickness);
    overlay->AddToRenderer(this->Renderers[v]);
    this->Overlays.push_back(overlay);
  }
  this->Modified();
  return static_cast<int>(this->Leads.size()) - 1;
}

void vtkDBSTrajectoryView::SetDisplayConvention(int convention)
{
  if (convention != 0 && convention != 1)
  {
    vtkErrorMacro("SetDisplayConvention: " << convention
                                           << " is neither Radiological (0) nor Neurological (1)");
    return;
  }
  this->DisplayConvention = convention;
  this->Modified();
}

void vtkDBSTrajectoryView::SetSliceWindow(double low, double high)
{
  this->SliceLow = low;
  this->SliceHigh = high;
  this->Built = false;
  this->Modified();
}

void vtkDBSTrajectoryView::GetSliceWindow(double window[2])
{
  window[0] = this->GreyWindow[0];
  window[1] = this->GreyWindow[1];
}

//------------------------------------------------------------------------------
void vtkDBSTrajectoryView::SetRenderWindow(vtkRenderWindow* window)
{
  if (window && window == this->Window.Get())
  {
    return;
  }
  if (this->Window)
  {
    for (auto& renderer : this->Renderers)
    {
      this->Window->RemoveRenderer(renderer);
    }
  }
  this->Window = window;
  this->HostWindow = window != nullptr;
  if (window)
  {
    this->LayoutViewports();
  }
  this->Modified();
}

vtkRenderWindow* vtkDBSTrajectoryView::GetRenderWindow()
{
  if (!this->Window)
  {
    this->Window = vtkSmartPointer<vtkRenderWindow>::New();
    this->Window->SetSize(900, 300);
    this->Window->SetMultiSamples(0); // as vtkDBSQuadView's own window
    this->HostWindow = false;
    this->LayoutViewports();
  }
  return this->Window;
}

void vtkDBSTrajectoryView::SetViewportRectangle(double xmin, double ymin, double xmax, double ymax)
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

void vtkDBSTrajectoryView::LayoutViewports()
{
  const double* r = this->ViewportRectangle;
  const double w = (r[2] - r[0]) / 3.0;
  for (int v = 0; v < 3; ++v)
  {
    this->Renderers[v]->SetViewport(r[0] + v * w, r[1], r[0] + (v + 1) * w, r[3]);
    if (!this->Window->HasRenderer(this->Renderers[v]))
    {
      this->Window->AddRenderer(this->Renderers[v]);
    }
  }
}

vtkRenderer* vtkDBSTrajectoryView::GetRenderer(int viewport)
{
  return viewport >= 0 && viewport < 3 ? this->Renderers[viewport].Get() : nullptr;
}

void vtkDBSTrajectoryView::SetSize(int width, int height)
{
  if (this->HostWindow)
  {
    vtkWarningMacro("SetSize: the host's window keeps its size");
    return;
  }
  this->GetRenderWindow()->SetSize(width, height);
}

vtkPlane* vtkDBSTrajectoryView::GetSlicePlane(int viewport)
{
  return viewport >= 0 && viewport < 3 ? this->Planes[viewport].Get() : nullptr;
}

std::string vtkDBSTrajectoryView::GetOrientationLetters(int viewport, int edge)
{
  return viewport >= 0 && viewport < 3 ? this->Annotations[viewport]->GetLetter(edge) : "";
}

//------------------------------------------------------------------------------
bool vtkDBSTrajectoryView::Build()
{
  if (!this->Image || !this->Image->GetPointData()->GetScalars())
  {
    vtkErrorMacro("no image to show (SetImage)");
    return false;
  }
  this->GetRenderWindow();
  this->Plain = vtkSmartPointer<vtkImageData>::New();
  this->Plain->ShallowCopy(this->Image);
  this->Plain->SetOrigin(0.0, 0.0, 0.0);
  vtkNew<vtkMatrix3x3> identity;
  this->Plain->SetDirectionMatrix(identity);
  if (this->SliceHigh > this->SliceLow)
  {
    this->GreyWindow[0] = this->SliceLow;
    this->GreyWindow[1] = this->SliceHigh;
  }
  else
  {
    dbs::TissueWindow(this->Image, 1.0, 99.0, 0.1, this->GreyWindow);
  }
  vtkNew<vtkMatrix4x4> placement;
  dbs::ImagePlacement(this->Image, placement);
  for (int v = 0; v < 3; ++v)
  {
    if (this->Slices[v])
    {
      this->Renderers[v]->RemoveViewProp(this->Slices[v]);
    }
    vtkNew<vtkImageResliceMapper> mapper;
    mapper->SetInputData(this->Plain);
    mapper->SetSlicePlane(this->Planes[v]);
    mapper->SliceFacesCameraOff();
    mapper->SliceAtFocalPointOff();
    this->Slices[v] = vtkSmartPointer<vtkImageSlice>::New();
    this->Slices[v]->SetMapper(mapper);
    this->Slices[v]->GetProperty()->SetColorWindow(this->GreyWindow[1] - this->GreyWindow[0]);
    this->Slices[v]->GetProperty()->SetColorLevel(0.5 * (this->GreyWindow[0] + this->GreyWindow[1]));
    this->Slices[v]->GetProperty()->SetInterpolationTypeToLinear();
    this->Slices[v]->SetUserMatrix(placement);
    this->Renderers[v]->AddViewProp(this->Slices[v]);
    this->Annotations[v]->Attach(this->Renderers[v]);
  }
  this->Built = true;
  return true;
}

bool vtkDBSTrajectoryView::Place()
{
  if (this->SelectedLead < 0 || this->SelectedLead >= this->GetNumberOfLeads())
  {
    vtkErrorMacro("no lead " << this->SelectedLead << " to follow (" << this->GetNumberOfLeads()
                             << " added)");
    return false;
  }
  vtkDBSLead* lead = this->Leads[this->SelectedLead];
  const double* target = lead->GetTarget();
  const double* entry = lead->GetEntry();
  double a[3] = { entry[0] - target[0], entry[1] - target[1], entry[2] - target[2] };
  const double length = vtkMath::Normalize(a);
  if (length <= 0.0)
  {
    vtkErrorMacro("lead '" << lead->GetName() << "': target and entry coincide");
    return false;
  }
  // In-line 1 holds the axis and the A-P direction; seen from the left.
  const double anterior[3] = { 0.0, 1.0, 0.0 };
  const double superior[3] = { 0.0, 0.0, 1.0 };
  double n1[3];
  vtkMath::Cross(a, anterior, n1);
  if (vtkMath::Normalize(n1) < 1e-3) // a lead along A-P: the axis and S-I then
  {
    vtkMath::Cross(a, superior, n1);
    vtkMath::Normalize(n1);
  }
  if (n1[0] < 0.0)
  {
    vtkMath::MultiplyScalar(n1, -1.0);
  }
  // In-line 2: through the axis, perpendicular to in-line 1; radiological
  // from the front (looking posterior), neurological from behind.
  double n2[3];
  vtkMath::Cross(a, n1, n2);
  vtkMath::Normalize(n2);
  const bool radiological = this->DisplayConvention == 0;
  if ((n2[1] > 0.0) == radiological)
  {
    vtkMath::MultiplyScalar(n2, -1.0);
  }
  // The probe's eye: down the lead, anterior up (superior for an A-P lead).
  const double dopProbe[3] = { -a[0], -a[1], -a[2] };
  double up[3] = { anterior[0], anterior[1], anterior[2] };
  if (std::fabs(vtkMath::Dot(up, a)) > 0.99)
  {
    up[0] = superior[0];
    up[1] = superior[1];
    up[2] = superior[2];
  }
  const double along = vtkMath::Dot(up, a);
  for (int i = 0; i < 3; ++i)
  {
    up[i] -= along * a[i];
  }
  vtkMath::Normalize(up);
  double probe[3], middle[3];
  for (int i = 0; i < 3; ++i)
  {
    probe[i] = target[i] + this->Depth * a[i];
    middle[i] = target[i] + 0.5 * length * a[i];
  }
  this->Planes[ProbesEye]->SetOrigin(probe);
  this->Planes[ProbesEye]->SetNormal(a);
  this->Planes[InLine1]->SetOrigin(middle);
  this->Planes[InLine1]->SetNormal(n1);
  this->Planes[InLine2]->SetOrigin(middle);
  this->Planes[InLine2]->SetNormal(n2);

  const double* dops[3] = { dopProbe, n1, n2 };
  const double* ups[3] = { up, a, a };
  const double* centres[3] = { probe, middle, middle };
  const double halfHeights[3] = { 0.5 * this->FieldOfView, 0.5 * length + InLineMargin,
    0.5 * length + InLineMargin };
  const int* size = this->Window->GetSize();
  for (int v = 0; v < 3; ++v)
  {
    const double* vp = this->Renderers[v]->GetViewport();
    double aspect = 1.0;
    if (size[0] > 0 && size[1] > 0)
    {
      aspect = (vp[2] - vp[0]) * size[0] / std::max(1e-9, (vp[3] - vp[1]) * size[1]);
    }
    // Probe's eye: FieldOfView wide and high; in-line: the whole path high.
    const double half = v == ProbesEye ? halfHeights[v] * std::max(1.0, 1.0 / aspect)
                                       : halfHeights[v];
    vtkCamera* camera = this->Renderers[v]->GetActiveCamera();
    camera->ParallelProjectionOn();
    camera->SetFocalPoint(centres[v][0], centres[v][1], centres[v][2]);
    camera->SetPosition(centres[v][0] - CameraDistance * dops[v][0],
      centres[v][1] - CameraDistance * dops[v][1], centres[v][2] - CameraDistance * dops[v][2]);
    camera->SetViewUp(ups[v][0], ups[v][1], ups[v][2]);
    camera->SetParallelScale(1.05 * half);
    this->Renderers[v]->ResetCameraClippingRange();
  }
  // The depth tick across each in-line view, just in front of its slice.
  const double* across[2] = { n2, n1 };
  for (int t = 0; t < 2; ++t)
  {
    const double* dop = dops[t + 1];
    double p0[3], p1[3];
    for (int i = 0; i < 3; ++i)
    {
      p0[i] = probe[i] - TickHalfLength * across[t][i] - 0.5 * dop[i];
      p1[i] = probe[i] + TickHalfLength * across[t][i] - 0.5 * dop[i];
    }
    this->TickPoints[t]->SetPoint(0, p0);
    this->TickPoints[t]->SetPoint(1, p1);
    this->TickPoints[t]->Modified();
  }
  char caption[96];
  std::snprintf(caption, sizeof(caption), "Probe's eye: %s, depth %.1f mm", lead->GetName(),
    this->Depth);
  this->Annotations[ProbesEye]->SetCaption(caption, CaptionColour);
  return true;
}

bool vtkDBSTrajectoryView::PlaceViews()
{
  if (!this->Built && !this->Build())
  {
    return false;
  }
  if (!this->Place())
  {
    return false;
  }
  for (auto& overlay : this->Overlays)
  {
    overlay->SetSlabThickness(this->SlabThickness);
  }
  return true;
}

void vtkDBSTrajectoryView::Render()
{
  if (!this->PlaceViews())
  {
    return;
  }
  if (!this->HostWindow)
  {
    this->Window->SetOffScreenRendering(this->OffScreen ? 1 : 0);
  }
  this->Window->Render();
}

bool vtkDBSTrajectoryView::WritePNG(const std::string& path)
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

void vtkDBSTrajectoryView::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Leads: " << this->Leads.size() << ", selected " << this->SelectedLead << "\n";
  os << indent << "Depth: " << this->Depth << " mm\n";
  os << indent << "FieldOfView: " << this->FieldOfView << " mm\n";
  os << indent << "SlabThickness: " << this->SlabThickness << " mm\n";
  os << indent << "DisplayConvention: " << (this->DisplayConvention == 0 ? "Radiological" : "Neurological")
     << "\n";
  os << indent << "HostWindow: " << this->HostWindow << "\n";
  os << indent << "OffScreen: " << this->OffScreen << "\n";
}
