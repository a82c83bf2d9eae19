// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsViewAnnotation.h"

#include "dbsAtomicFile.h"

#include "vtkActor2D.h"
#include "vtkCallbackCommand.h"
#include "vtkCamera.h"
#include "vtkCellArray.h"
#include "vtkCoordinate.h"
#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkPointData.h"
#include "vtkMath.h"
#include "vtkPNGWriter.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkPolyDataMapper2D.h"
#include "vtkProperty2D.h"
#include "vtkRenderWindow.h"
#include "vtkRenderer.h"
#include "vtkTextActor.h"
#include "vtkTextProperty.h"
#include "vtkWindowToImageFilter.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <vector>

namespace
{
// Below sin(22.5 deg) a direction component is not named.
const double SecondLetterThreshold = 0.3826834;

vtkSmartPointer<vtkTextActor> Text(int size, double x, double y, int horizontal, int vertical)
{
  auto actor = vtkSmartPointer<vtkTextActor>::New();
  vtkTextProperty* p = actor->GetTextProperty();
  p->SetFontSize(size);
  p->SetColor(0.92, 0.92, 0.92);
  p->SetJustification(horizontal);
  p->SetVerticalJustification(vertical);
  p->ShadowOn();
  actor->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  actor->GetPositionCoordinate()->SetValue(x, y);
  return actor;
}
} // namespace

namespace dbs
{
void TissueWindow(vtkImageData* image, double lowPercentile, double highPercentile,
  double backgroundFraction, double window[2])
{
  vtkDataArray* scalars = image->GetPointData()->GetScalars();
  const vtkIdType n = scalars->GetNumberOfTuples();
  const vtkIdType stride = std::max<vtkIdType>(1, n / 2000000);
  std::vector<double> values;
  values.reserve(static_cast<size_t>(n / stride + 1));
  for (vtkIdType i = 0; i < n; i += stride)
  {
    values.push_back(scalars->GetComponent(i, 0));
  }
  auto percentile = [](std::vector<double>& v, double p) {
    const size_t k = static_cast<size_t>(std::llround(p / 100.0 * (v.size() - 1)));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
  };
  double range[2];
  scalars->GetRange(range, 0);
  const double top = percentile(values, 99.5);
  const double background = range[0] + backgroundFraction * (top - range[0]);
  std::vector<double> tissue;
  tissue.reserve(values.size());
  for (double v : values)
  {
    if (v > background)
    {
      tissue.push_back(v);
    }
  }
  if (tissue.size() < 2)
  {
    tissue = values;
  }
  const double low = percentile(tissue, lowPercentile);
  double high = percentile(tissue, highPercentile);
  if (!(high > low))
  {
    high = low + 1.0; // a constant image: any window shows it
  }
  window[0] = low;
  window[1] = high;
}

void ImagePlacement(vtkImageData* image, vtkMatrix4x4* placement)
{
  vtkMatrix3x3* d = image->GetDirectionMatrix();
  const double* origin = image->GetOrigin();
  placement->Identity();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      placement->SetElement(r, c, d->GetElement(r, c));
    }
    placement->SetElement(r, 3, origin[r]);
  }
}

bool WriteWindowPNG(vtkRenderWindow* window, const std::string& path, std::string& error)
{
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  AtomicFile file(path);
  vtkNew<vtkPNGWriter> writer;
  writer->SetInputConnection(grab->GetOutputPort());
  writer->SetFileName(file.GetTemporaryPath().c_str());
  writer->Write();
  if (writer->GetErrorCode() != 0)
  {
    error.clear();
    return false;
  }
  return file.Commit(&error);
}

std::string OrientationLetters(const double direction[3])
{
  static const char* const positive[3] = { "R", "A", "S" };
  static const char* const negative[3] = { "L", "P", "I" };
  double d[3] = { direction[0], direction[1], direction[2] };
  if (vtkMath::Normalize(d) == 0.0)
  {
    return "";
  }
  std::array<int, 3> order = { 0, 1, 2 };
  std::sort(order.begin(), order.end(),
    [&d](int a, int b) { return std::fabs(d[a]) > std::fabs(d[b]); });
  std::string letters;
  for (int k = 0; k < 2; ++k)
  {
    const int axis = order[k];
    if (k == 0 || std::fabs(d[axis]) > SecondLetterThreshold)
    {
      letters += d[axis] >= 0.0 ? positive[axis] : negative[axis];
    }
  }
  return letters;
}

SliceAnnotation::SliceAnnotation()
{
  this->Observer->SetCallback(&SliceAnnotation::OnStart);
  this->Observer->SetClientData(this);
  this->Caption = Text(14, 0.03, 0.97, VTK_TEXT_LEFT, VTK_TEXT_TOP);
  // Bottom right, above the bottom edge's orientation letter (which it
  // would cover in a small viewport).
  this->Note = Text(10, 0.97, 0.085, VTK_TEXT_RIGHT, VTK_TEXT_BOTTOM);
  this->Letters[0] = Text(16, 0.015, 0.5, VTK_TEXT_LEFT, VTK_TEXT_CENTERED);
  this->Letters[1] = Text(16, 0.985, 0.5, VTK_TEXT_RIGHT, VTK_TEXT_CENTERED);
  this->Letters[2] = Text(16, 0.5, 0.985, VTK_TEXT_CENTERED, VTK_TEXT_TOP);
  this->Letters[3] = Text(16, 0.5, 0.015, VTK_TEXT_CENTERED, VTK_TEXT_BOTTOM);
  for (auto& letter : this->Letters)
  {
    letter->GetTextProperty()->BoldOn();
    letter->GetTextProperty()->SetColor(1.0, 0.85, 0.3);
  }
  // The bar: a line with end ticks, in normalized viewport coordinates.
  this->BarPoints = vtkSmartPointer<vtkPoints>::New();
  this->BarPoints->SetNumberOfPoints(6);
  vtkNew<vtkCellArray> lines;
  const vtkIdType segments[3][2] = { { 0, 1 }, { 2, 3 }, { 4, 5 } };
  for (const auto& s : segments)
  {
    lines->InsertNextCell(2, s);
  }
  vtkNew<vtkPolyData> bar;
  bar->SetPoints(this->BarPoints);
  bar->SetLines(lines);
  vtkNew<vtkCoordinate> normalized;
  normalized->SetCoordinateSystemToNormalizedViewport();
  vtkNew<vtkPolyDataMapper2D> mapper;
  mapper->SetInputData(bar);
  mapper->SetTransformCoordinate(normalized);
  this->Bar = vtkSmartPointer<vtkActor2D>::New();
  this->Bar->SetMapper(mapper);
  this->Bar->GetProperty()->SetColor(1.0, 0.85, 0.3);
  this->Bar->GetProperty()->SetLineWidth(2.0);
  this->BarLabel = Text(11, 0.05, 0.06, VTK_TEXT_LEFT, VTK_TEXT_BOTTOM);
  this->BarLabel->GetTextProperty()->SetColor(1.0, 0.85, 0.3);
}

SliceAnnotation::~SliceAnnotation()
{
  this->Detach();
}

void SliceAnnotation::Attach(vtkRenderer* renderer)
{
  this->Detach();
  this->Renderer = renderer;
  if (!renderer)
  {
    return;
  }
  renderer->AddViewProp(this->Caption);
  renderer->AddViewProp(this->Note);
  for (auto& letter : this->Letters)
  {
    renderer->AddViewProp(letter);
  }
  renderer->AddViewProp(this->Bar);
  renderer->AddViewProp(this->BarLabel);
  this->Tag = renderer->AddObserver(vtkCommand::StartEvent, this->Observer);
}

void SliceAnnotation::Detach()
{
  if (!this->Renderer)
  {
    return;
  }
  this->Renderer->RemoveObserver(this->Tag);
  this->Renderer->RemoveViewProp(this->Caption);
  this->Renderer->RemoveViewProp(this->Note);
  for (auto& letter : this->Letters)
  {
    this->Renderer->RemoveViewProp(letter);
  }
  this->Renderer->RemoveViewProp(this->Bar);
  this->Renderer->RemoveViewProp(this->BarLabel);
  this->Renderer = nullptr;
}

void SliceAnnotation::SetCaption(const std::string& text, const double rgb[3])
{
  this->Caption->SetInput(text.c_str());
  this->Caption->GetTextProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
}

void SliceAnnotation::SetNote(const std::string& text)
{
  this->Note->SetInput(text.c_str());
  this->Note->SetVisibility(text.empty() ? 0 : 1);
}

std::string SliceAnnotation::GetLetter(int edge) const
{
  return edge >= 0 && edge < 4 && this->Letters[edge]->GetInput() ? this->Letters[edge]->GetInput()
                                                                   : "";
}

void SliceAnnotation::OnStart(vtkObject*, unsigned long, void* self, void*)
{
  static_cast<SliceAnnotation*>(self)->Update();
}

void SliceAnnotation::Update()
{
  if (!this->Renderer || !this->Renderer->IsActiveCameraCreated())
  {
    return;
  }
  vtkCamera* camera = this->Renderer->GetActiveCamera();
  double dop[3], up[3], right[3];
  camera->GetDirectionOfProjection(dop);
  camera->GetViewUp(up);
  vtkMath::Cross(dop, up, right);
  vtkMath::Normalize(right);
  vtkMath::Cross(right, dop, up); // view up made orthogonal
  vtkMath::Normalize(up);
  const double left[3] = { -right[0], -right[1], -right[2] };
  const double down[3] = { -up[0], -up[1], -up[2] };
  this->Letters[0]->SetInput(OrientationLetters(left).c_str());
  this->Letters[1]->SetInput(OrientationLetters(right).c_str());
  this->Letters[2]->SetInput(OrientationLetters(up).c_str());
  this->Letters[3]->SetInput(OrientationLetters(down).c_str());

  const int* size = this->Renderer->GetSize();
  const bool show = camera->GetParallelProjection() && size[0] > 0 && size[1] > 0;
  this->Bar->SetVisibility(show ? 1 : 0);
  this->BarLabel->SetVisibility(show ? 1 : 0);
  if (!show)
  {
    return;
  }
  const double heightMm = 2.0 * camera->GetParallelScale();
  const double widthMm = heightMm * size[0] / size[1];
  static const double lengths[] = { 100.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0 };
  double length = lengths[6];
  for (double l : lengths)
  {
    if (l <= 0.25 * widthMm)
    {
      length = l;
      break;
    }
  }
  this->BarLength = length;
  const double x0 = 0.05, y0 = 0.05;
  const double x1 = x0 + length / widthMm;
  const double tick = 6.0 / size[1]; // 6 pixels
  this->BarPoints->SetPoint(0, x0, y0, 0.0);
  this->BarPoints->SetPoint(1, x1, y0, 0.0);
  this->BarPoints->SetPoint(2, x0, y0, 0.0);
  this->BarPoints->SetPoint(3, x0, y0 + tick, 0.0);
  this->BarPoints->SetPoint(4, x1, y0, 0.0);
  this->BarPoints->SetPoint(5, x1, y0 + tick, 0.0);
  this->BarPoints->Modified();
  std::ostringstream label;
  label << length << " mm";
  this->BarLabel->SetInput(label.str().c_str());
  this->BarLabel->GetPositionCoordinate()->SetValue(x0, y0 + 1.5 * tick);
}
} // namespace dbs
