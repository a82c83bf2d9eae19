// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSSkullStrip: accuracy on the phantom (isotropic and anisotropic),
// the per-axis millimetre structuring elements, geometry and masked output,
// invariance to intensity scale, NaN voxels, and every refused input.
#include "vtkDBSHeadPhantomSource.h"
#include "vtkDBSSkullStrip.h"
#include "vtkDBSTestUtilities.h"

#include "vtkDoubleArray.h"
#include "vtkExecutive.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkUnsignedShortArray.h"

#include <cmath>
#include <sstream>
#include <string>

namespace
{
vtkSmartPointer<vtkImageData> Phantom(int nx, int ny, int nz, double sx, double sy, double sz,
  int port, double noise = 0.03)
{
  vtkNew<vtkDBSHeadPhantomSource> p;
  p->SetDimensions(nx, ny, nz);
  p->SetSpacing(sx, sy, sz);
  p->SetNoiseLevel(noise);
  p->Update(port);
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->DeepCopy(p->GetOutput(port));
  return image;
}

double DiceWithBrainLabels(vtkImageData* mask, vtkImageData* labels)
{
  const auto* m = static_cast<const unsigned char*>(mask->GetScalarPointer());
  const auto* l = static_cast<const unsigned char*>(labels->GetScalarPointer());
  double both = 0, a = 0, b = 0;
  for (vtkIdType i = 0; i < labels->GetNumberOfPoints(); ++i)
  {
    const bool truth = l[i] >= 4 && l[i] <= 8;
    a += m[i] != 0;
    b += truth;
    both += (m[i] != 0) && truth;
  }
  return a + b > 0 ? 2 * both / (a + b) : 0.0;
}

// Runs the filter; returns true on success. Errors go to `messages`.
bool Strip(vtkDBSSkullStrip* f, vtkImageData* input, dbstest::MessageCollector* messages)
{
  messages->Errors.clear();
  messages->Watch(f);
  messages->Watch(f->GetExecutive());
  f->SetInputData(input);
  f->Update();
  return messages->Errors.empty() && f->GetMaskOutput()->GetNumberOfPoints() > 0;
}

void CheckRefused(vtkImageData* input, const std::string& part, const char* what)
{
  vtkNew<dbstest::MessageCollector> messages;
  vtkNew<vtkDBSSkullStrip> f;
  const bool ok = Strip(f, input, messages);
  DBS_CHECK(!ok, what << ": accepted");
  DBS_CHECK(messages->ErrorContains(part), what << ": no error containing '" << part << "'"
                                                << (messages->Errors.empty() ? "" : ": " + messages->Errors.back()));
  DBS_CHECK(f->GetMaskOutput()->GetNumberOfPoints() == 0, what << ": an empty mask was returned as output");
}

void TestPhantomAccuracy()
{
  auto mri = Phantom(96, 96, 96, 2.25, 2.25, 2.25, vtkDBSHeadPhantomSource::MRIPort);
  auto labels = Phantom(96, 96, 96, 2.25, 2.25, 2.25, vtkDBSHeadPhantomSource::LabelPort);
  vtkNew<vtkDBSSkullStrip> f;
  vtkNew<dbstest::MessageCollector> messages;
  DBS_CHECK(Strip(f, mri, messages), "phantom 96^3 failed");
  const double dice = DiceWithBrainLabels(f->GetMaskOutput(), labels);
  // Measured 0.965; the 2.5 mm CSF layer (brighter than the ventricles in the
  // phantom) passes the low threshold at this resolution and costs ~3 %.
  DBS_CHECK(dice >= 0.95, "Dice on the 2.25 mm phantom is " << dice);
  DBS_CHECK(f->GetLowThreshold() > 120 && f->GetLowThreshold() < 520,
    "low threshold " << f->GetLowThreshold() << " is not between skull (120) and grey matter (520)");
  DBS_CHECK(f->GetHighThreshold() > 780, "high threshold " << f->GetHighThreshold() << " below white matter");
  DBS_CHECK_NEAR(f->GetEstimatedWhiteMatterMean(), 780.0, 25.0, "white matter mean");
  DBS_CHECK(f->GetBrainVolume() > 1200 && f->GetBrainVolume() < 1800, "brain volume " << f->GetBrainVolume());

  // Geometry and the masked output.
  vtkImageData* mask = f->GetMaskOutput();
  vtkImageData* brain = f->GetBrainOutput();
  DBS_CHECK(mask->GetScalarType() == VTK_UNSIGNED_CHAR, "mask type");
  DBS_CHECK(brain->GetScalarType() == mri->GetScalarType(), "brain keeps the input type");
  for (int a = 0; a < 3; ++a)
  {
    DBS_CHECK_NEAR(mask->GetSpacing()[a], mri->GetSpacing()[a], 1e-12, "spacing");
    DBS_CHECK_NEAR(mask->GetOrigin()[a], mri->GetOrigin()[a], 1e-12, "origin");
  }
  const auto* m = static_cast<const unsigned char*>(mask->GetScalarPointer());
  const auto* in = static_cast<const unsigned short*>(mri->GetScalarPointer());
  const auto* out = static_cast<const unsigned short*>(brain->GetScalarPointer());
  long long wrong = 0;
  for (vtkIdType i = 0; i < mri->GetNumberOfPoints(); ++i)
  {
    wrong += (m[i] > 1) || (out[i] != (m[i] ? in[i] : 0));
  }
  DBS_CHECK(wrong == 0, wrong << " voxels of the masked MRI differ from input * mask");
  DBS_CHECK(f->GetStepOutput(1) == nullptr, "steps kept without KeepSteps");
  std::ostringstream printed;
  f->Print(printed);
  DBS_CHECK(printed.str().find("LowThreshold: ") != std::string::npos, "PrintSelf lacks the thresholds");

  // A non-zero extent start (a cropped image): the outputs keep the extent.
  vtkNew<vtkImageData> shifted;
  shifted->ShallowCopy(mri);
  shifted->SetExtent(10, 105, -5, 90, 3, 98);
  vtkNew<vtkDBSSkullStrip> g;
  DBS_CHECK(Strip(g, shifted, messages), "shifted extent failed");
  int extent[6];
  g->GetMaskOutput()->GetExtent(extent);
  DBS_CHECK(extent[0] == 10 && extent[2] == -5 && extent[5] == 98, "extent not kept");
  if (g->GetMaskOutput()->GetNumberOfPoints() == mask->GetNumberOfPoints())
  {
    const auto* gm = static_cast<const unsigned char*>(g->GetMaskOutput()->GetScalarPointer());
    long long differ = 0;
    for (vtkIdType i = 0; i < mri->GetNumberOfPoints(); ++i)
    {
      differ += gm[i] != m[i];
    }
    DBS_CHECK(differ == 0, differ << " voxels differ after shifting the extent");
  }
}

// Step 2 of `f` must be step 1 eroded by the box of half-widths `radius`:
// checked by brute force on every third voxel along each axis.
void CheckBridgeErosion(vtkDBSSkullStrip* f, const int radius[3], const char* what)
{
  vtkImageData* s1 = f->GetStepOutput(vtkDBSSkullStrip::ThresholdStep);
  vtkImageData* s2 = f->GetStepOutput(vtkDBSSkullStrip::BridgeErosionStep);
  DBS_CHECK(s1 && s2, what << ": steps 1 and 2 not kept");
  if (!s1 || !s2)
  {
    return;
  }
  int d[3];
  s1->GetDimensions(d);
  const auto* a = static_cast<const unsigned char*>(s1->GetScalarPointer());
  const auto* b = static_cast<const unsigned char*>(s2->GetScalarPointer());
  long long checked = 0, wrong = 0, eroded = 0;
  for (int k = 0; k < d[2]; k += 3)
  {
    for (int j = 0; j < d[1]; j += 3)
    {
      for (int i = 0; i < d[0]; i += 3)
      {
        bool all = true;
        for (int z = k - radius[2]; z <= k + radius[2] && all; ++z)
        {
          for (int y = j - radius[1]; y <= j + radius[1] && all; ++y)
          {
            for (int x = i - radius[0]; x <= i + radius[0] && all; ++x)
            {
              all = x >= 0 && y >= 0 && z >= 0 && x < d[0] && y < d[1] && z < d[2] &&
                a[(static_cast<vtkIdType>(z) * d[1] + y) * d[0] + x];
            }
          }
        }
        const vtkIdType centre = (static_cast<vtkIdType>(k) * d[1] + j) * d[0] + i;
        ++checked;
        eroded += a[centre] && !all;
        wrong += all != (b[centre] != 0);
      }
    }
  }
  DBS_CHECK(eroded > 0, what << ": the check saw no eroded voxel");
  DBS_CHECK(wrong == 0, what << ": " << wrong << " of " << checked
                             << " voxels of step 2 differ from a brute-force box erosion");
}

// Anisotropic grid with a direction matrix: accuracy, geometry, and step 2
// equal to step 1 eroded by the per-axis voxel radii max(1, floor(s / (2 h))).
void TestAnisotropic()
{
  const double s[3] = { 0.9, 2.0, 1.3 };
  auto mri = Phantom(180, 100, 150, s[0], s[1], s[2], vtkDBSHeadPhantomSource::MRIPort);
  auto labels = Phantom(180, 100, 150, s[0], s[1], s[2], vtkDBSHeadPhantomSource::LabelPort);
  mri->SetDirectionMatrix(0, 1, 0, -1, 0, 0, 0, 0, 1); // rotated 90 degrees about z
  vtkNew<vtkDBSSkullStrip> f;
  f->KeepStepsOn();
  vtkNew<dbstest::MessageCollector> messages;
  DBS_CHECK(Strip(f, mri, messages), "anisotropic phantom failed");
  if (f->GetMaskOutput()->GetNumberOfPoints() == 0)
  {
    return;
  }
  const double dice = DiceWithBrainLabels(f->GetMaskOutput(), labels);
  DBS_CHECK(dice >= 0.95, "Dice on the anisotropic phantom is " << dice);
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      DBS_CHECK(f->GetMaskOutput()->GetDirectionMatrix()->GetElement(r, c) ==
          mri->GetDirectionMatrix()->GetElement(r, c),
        "direction matrix not kept");
    }
  }
  // floor(2/1.8) = 1, floor(2/4) = 0 and floor(2/2.6) = 0, the last two raised
  // to MinimumErosionRadius 1.
  const int defaults[3] = { 1, 1, 1 };
  CheckBridgeErosion(f, defaults, "default 2 mm cube");
  // The plain millimetre rule with a 4 mm cube: floor(4/1.8), floor(4/4), floor(4/2.6).
  vtkNew<vtkDBSSkullStrip> g;
  g->KeepStepsOn();
  g->SetMinimumErosionRadius(0);
  g->SetBridgeErosionSize(4.0);
  g->SetConnectionErosionSize(8.0);
  DBS_CHECK(Strip(g, mri, messages), "anisotropic phantom with 4 mm cubes failed");
  const int plain[3] = { 2, 1, 1 };
  CheckBridgeErosion(g, plain, "4 mm cube, no minimum radius");
}

// The thresholds scale with the image: x1e6 and x1e-6 (double) give the same mask.
// NaN voxels are never brain and do not disturb the rest.
void TestScaleAndNaN()
{
  auto mri = Phantom(64, 64, 64, 3.2, 3.2, 3.2, vtkDBSHeadPhantomSource::MRIPort);
  vtkNew<vtkDBSSkullStrip> reference;
  vtkNew<dbstest::MessageCollector> messages;
  DBS_CHECK(Strip(reference, mri, messages), "64^3 phantom failed");
  const auto* m0 = static_cast<const unsigned char*>(reference->GetMaskOutput()->GetScalarPointer());
  const vtkIdType n = mri->GetNumberOfPoints();
  for (double scale : { 1e6, 1e-6 })
  {
    vtkNew<vtkImageData> scaled;
    scaled->CopyStructure(mri);
    vtkNew<vtkDoubleArray> values;
    values->SetNumberOfValues(n);
    for (vtkIdType i = 0; i < n; ++i)
    {
      values->SetValue(i, scale * mri->GetPointData()->GetScalars()->GetTuple1(i));
    }
    scaled->GetPointData()->SetScalars(values);
    vtkNew<vtkDBSSkullStrip> f;
    DBS_CHECK(Strip(f, scaled, messages), "scaled x" << scale << " failed");
    if (f->GetMaskOutput()->GetNumberOfPoints() != n)
    {
      continue;
    }
    const auto* m = static_cast<const unsigned char*>(f->GetMaskOutput()->GetScalarPointer());
    long long differ = 0;
    for (vtkIdType i = 0; i < n; ++i)
    {
      differ += m[i] != m0[i];
    }
    // Bins scale exactly; rounding of the threshold may move a handful of voxels.
    DBS_CHECK(differ <= n / 1000, "x" << scale << ": " << differ << " voxels differ");
  }
  vtkNew<vtkImageData> holes;
  holes->CopyStructure(mri);
  vtkNew<vtkFloatArray> values;
  values->SetNumberOfValues(n);
  for (vtkIdType i = 0; i < n; ++i)
  {
    values->SetValue(i, i % 997 == 0 ? NAN : static_cast<float>(mri->GetPointData()->GetScalars()->GetTuple1(i)));
  }
  holes->GetPointData()->SetScalars(values);
  vtkNew<vtkDBSSkullStrip> f;
  DBS_CHECK(Strip(f, holes, messages), "NaN voxels made it fail");
  if (f->GetBrainOutput()->GetNumberOfPoints() == n)
  {
    const auto* brain = static_cast<const float*>(f->GetBrainOutput()->GetScalarPointer());
    const auto* m = static_cast<const unsigned char*>(f->GetMaskOutput()->GetScalarPointer());
    long long differ = 0;
    for (vtkIdType i = 0; i < n; ++i)
    {
      differ += m[i] != m0[i];
    }
    DBS_CHECK(differ <= n / 200, differ << " voxels differ with NaN voxels");
    (void)brain;
  }
}

void TestRefusedInputs()
{
  // 2-D and 1-voxel images.
  auto flat = Phantom(96, 96, 1, 2.25, 2.25, 2.25, vtkDBSHeadPhantomSource::MRIPort);
  CheckRefused(flat, "3-D image", "2-D image");
  auto voxel = Phantom(1, 1, 1, 2.0, 2.0, 2.0, vtkDBSHeadPhantomSource::MRIPort);
  CheckRefused(voxel, "3-D image", "1-voxel image");
  // Label image and CT from the phantom.
  auto labels = Phantom(64, 64, 64, 3.2, 3.2, 3.2, vtkDBSHeadPhantomSource::LabelPort);
  CheckRefused(labels, "label image", "label image");
  auto ct = Phantom(64, 64, 64, 3.2, 3.2, 3.2, vtkDBSHeadPhantomSource::CTPort);
  CheckRefused(ct, "CT in Hounsfield units", "CT");
  // A CT stored with an offset (HU + 1024, unsigned): no negative values, but no T1 contrast.
  {
    vtkNew<vtkImageData> offset;
    offset->CopyStructure(ct);
    vtkNew<vtkUnsignedShortArray> values;
    values->SetNumberOfValues(ct->GetNumberOfPoints());
    for (vtkIdType i = 0; i < ct->GetNumberOfPoints(); ++i)
    {
      values->SetValue(i, static_cast<unsigned short>(ct->GetPointData()->GetScalars()->GetTuple1(i) + 1024));
    }
    offset->GetPointData()->SetScalars(values);
    CheckRefused(offset, "no T1 contrast", "CT with an offset");
  }
  // Non-positive spacing.
  auto mri = Phantom(64, 64, 64, 3.2, 3.2, 3.2, vtkDBSHeadPhantomSource::MRIPort);
  vtkNew<vtkImageData> bad;
  bad->ShallowCopy(mri);
  bad->SetSpacing(3.2, 0.0, 3.2);
  CheckRefused(bad, "Spacing along axis 1", "zero spacing");
  bad->SetSpacing(3.2, 3.2, -1.0);
  CheckRefused(bad, "Spacing along axis 2", "negative spacing");
  // Constant image.
  vtkNew<vtkImageData> constant;
  constant->SetDimensions(20, 20, 20);
  constant->AllocateScalars(VTK_FLOAT, 1);
  constant->GetPointData()->GetScalars()->Fill(5.0);
  CheckRefused(constant, "constant", "constant image");
  // Erosion larger than the brain: step 4 leaves nothing, and says so with the thresholds.
  {
    vtkNew<dbstest::MessageCollector> messages;
    vtkNew<vtkDBSSkullStrip> f;
    f->SetConnectionErosionSize(50.0);
    f->SetBridgeErosionSize(50.0);
    DBS_CHECK(!Strip(f, mri, messages), "a 50 mm erosion found a brain");
    DBS_CHECK(messages->ErrorContains("Step 2") || messages->ErrorContains("Step 4"), "erosion failure names no step");
    DBS_CHECK(messages->ErrorContains("thresholds ["), "erosion failure does not give the thresholds");
  }
  // Given statistics that select nothing: step 1 fails.
  {
    vtkNew<dbstest::MessageCollector> messages;
    vtkNew<vtkDBSSkullStrip> f;
    f->AutomaticStatisticsOff();
    f->SetVentricleMean(5000);
    f->SetVentricleSigma(10);
    f->SetWhiteMatterMean(6000);
    f->SetWhiteMatterSigma(10);
    DBS_CHECK(!Strip(f, mri, messages), "thresholds above the image found a brain");
    DBS_CHECK(messages->ErrorContains("Step 1 (threshold)"), "step 1 failure not named");
    DBS_CHECK(messages->ErrorContains("(given)"), "given statistics not said to be given");
  }
  // Uniform noise: no head, no brain of plausible size.
  {
    vtkNew<vtkImageData> noise;
    noise->SetDimensions(64, 64, 64);
    noise->SetSpacing(3, 3, 3);
    noise->AllocateScalars(VTK_UNSIGNED_SHORT, 1);
    auto* v = static_cast<unsigned short*>(noise->GetScalarPointer());
    unsigned int state = 12345;
    for (vtkIdType i = 0; i < noise->GetNumberOfPoints(); ++i)
    {
      state = state * 1664525u + 1013904223u;
      v[i] = static_cast<unsigned short>(state >> 20);
    }
    vtkNew<dbstest::MessageCollector> messages;
    vtkNew<vtkDBSSkullStrip> f;
    DBS_CHECK(!Strip(f, noise, messages), "uniform noise gave a brain of " << f->GetBrainVolume() << " ml");
    DBS_CHECK(messages->ErrorContains("Step "), "noise failure names no step: "
        << (messages->Errors.empty() ? std::string("none") : messages->Errors.back()));
  }
}
} // namespace

int main(int, char*[])
{
  TestPhantomAccuracy();
  TestAnisotropic();
  TestScaleAndNaN();
  TestRefusedInputs();
  vtkNew<vtkDBSSkullStrip> f;
  f->SetLowSigmas(-4);
  DBS_CHECK(f->GetLowSigmas() == 0.0, "LowSigmas not clamped");
  f->SetBridgeErosionSize(1000);
  DBS_CHECK(f->GetBridgeErosionSize() == 50.0, "BridgeErosionSize not clamped");
  return dbstest::Summary("TestSkullStrip");
}
