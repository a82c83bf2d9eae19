// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSAnisotropicDiffusion: stability limits, the maximum principle at,
// above and far above the limit and on extreme inputs, the linear limit
// against the heat equation's Gaussian, edge preservation, conservation,
// slice-wise stencils, NaN and parameter errors, scalar types.
#include "vtkDBSAnisotropicDiffusion.h"
#include "vtkDBSTestUtilities.h"

#include "vtkDoubleArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkMath.h"
#include "vtkNew.h"
#include "vtkPointData.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

namespace
{
vtkSmartPointer<vtkImageData> MakeImage(int nx, int ny, int nz, int type, const double spacing[3])
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(nx, ny, nz);
  image->SetSpacing(spacing[0], spacing[1], spacing[2]);
  image->SetOrigin(-0.5 * (nx - 1) * spacing[0], -0.5 * (ny - 1) * spacing[1], -0.5 * (nz - 1) * spacing[2]);
  image->AllocateScalars(type, 1);
  return image;
}

vtkSmartPointer<vtkImageData> Noise(int n, double low, double high, unsigned seed)
{
  const double one[3] = { 1, 1, 1 };
  auto image = MakeImage(n, n, n, VTK_FLOAT, one);
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> uniform(low, high);
  auto* v = static_cast<float*>(image->GetScalarPointer());
  for (vtkIdType i = 0; i < image->GetNumberOfPoints(); ++i)
  {
    v[i] = static_cast<float>(uniform(random));
  }
  return image;
}

struct Run
{
  vtkSmartPointer<vtkImageData> Output;
  bool Ok;
  std::vector<std::string> Errors;
  int Steps;
};

Run Diffuse(vtkImageData* input, int neighbourhood, int scheme, double tau, int iterations, double k,
  int policy = vtkDBSAnisotropicDiffusion::SplitSteps)
{
  vtkNew<vtkDBSAnisotropicDiffusion> filter;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(filter);
  filter->SetInputData(input);
  filter->SetNeighbourhood(neighbourhood);
  filter->SetScheme(scheme);
  filter->SetTimeStep(tau);
  filter->SetNumberOfIterations(iterations);
  filter->SetConductance(k);
  filter->SetStabilityPolicy(policy);
  filter->Update();
  Run run;
  run.Ok = messages->Errors.empty();
  run.Errors = messages->Errors;
  run.Steps = filter->GetNumberOfExecutedSteps();
  run.Output = vtkSmartPointer<vtkImageData>::New();
  run.Output->DeepCopy(filter->GetOutput());
  return run;
}

void Range(vtkImageData* image, double range[2])
{
  image->GetPointData()->GetScalars()->GetRange(range, 0);
}

double Sum(vtkImageData* image)
{
  vtkDataArray* s = image->GetPointData()->GetScalars();
  double total = 0.0;
  for (vtkIdType i = 0; i < s->GetNumberOfTuples(); ++i)
  {
    total += s->GetTuple1(i);
  }
  return total;
}

// A Gaussian blob of standard deviation sigma (mm) centred at the origin.
vtkSmartPointer<vtkImageData> Blob(int n, const double spacing[3], double sigma, int type)
{
  const int nz = static_cast<int>(std::lround((n - 1) * spacing[0] / spacing[2])) + 1;
  auto image = MakeImage(n, n, nz, type, spacing);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
      {
        double p[3];
        image->TransformIndexToPhysicalPoint(i, j, k, p);
        image->SetScalarComponentFromDouble(i, j, k, 0, 1000.0 * std::exp(-vtkMath::Dot(p, p) / (2 * sigma * sigma)));
      }
  return image;
}

// Largest deviation from the heat equation's solution for the blob after time t:
// sigma^2 -> sigma^2 + 2t, amplitude (sigma0/sigma)^3; relative to the initial peak.
double HeatError(vtkImageData* result, double sigma0, double t)
{
  const double s2 = sigma0 * sigma0 + 2.0 * t;
  const double amplitude = 1000.0 * std::pow(sigma0 * sigma0 / s2, 1.5);
  int dims[3];
  result->GetDimensions(dims);
  double worst = 0.0;
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i)
      {
        double p[3];
        result->TransformIndexToPhysicalPoint(i, j, k, p);
        const double exact = amplitude * std::exp(-vtkMath::Dot(p, p) / (2 * s2));
        worst = std::max(worst, std::abs(result->GetScalarComponentAsDouble(i, j, k, 0) - exact));
      }
  return worst / 1000.0;
}
} // namespace

int main(int, char*[])
{
  using F = vtkDBSAnisotropicDiffusion;
  const double one[3] = { 1, 1, 1 };

  // Stability limits for 1 mm voxels and for a 1 x 1 x 3 mm volume.
  DBS_CHECK_NEAR(F::ComputeMaximumStableTimeStep(4, one), 0.25, 1e-12, "4-neighbour limit");
  DBS_CHECK_NEAR(F::ComputeMaximumStableTimeStep(6, one), 1.0 / 6.0, 1e-12, "6-neighbour limit");
  DBS_CHECK_NEAR(F::ComputeMaximumStableTimeStep(8, one), 0.3, 1e-12, "8-neighbour limit");
  DBS_CHECK_NEAR(F::ComputeMaximumStableTimeStep(26, one), 30.0 / 128.0, 1e-12, "26-neighbour limit");
  const double thick[3] = { 1, 1, 3 };
  DBS_CHECK_NEAR(F::ComputeMaximumStableTimeStep(6, thick), 1.0 / (2.0 * (2.0 + 1.0 / 9.0)), 1e-12,
    "6-neighbour limit, 3 mm slices");
  DBS_CHECK(F::ComputeMaximumStableTimeStep(5, one) == 0.0, "no limit for an unknown stencil");

  // Constant images stay constant, exactly, for every stencil and scheme.
  for (int nb : { 4, 6, 8, 26 })
  {
    for (int scheme : { F::Explicit, F::AOS })
    {
      auto flat = MakeImage(9, 8, 7, VTK_SHORT, thick);
      flat->GetPointData()->GetScalars()->Fill(-321);
      Run run = Diffuse(flat, nb, scheme, 2.0, 3, 5.0);
      double range[2];
      Range(run.Output, range);
      DBS_CHECK(run.Ok && range[0] == -321 && range[1] == -321,
        "constant image stays constant (nb " << nb << ", scheme " << scheme << ")");
      DBS_CHECK(run.Output->GetScalarType() == VTK_FLOAT, "short input gives float output");
    }
  }

  // Maximum principle and conservation on noise: at the limit, above it (split),
  // far above it, and for the unconditionally stable AOS with a huge step.
  auto noise = Noise(20, 0.0, 1000.0, 7);
  const double mass = Sum(noise);
  for (int nb : { 4, 6, 8, 26 })
  {
    const double limit = F::ComputeMaximumStableTimeStep(nb, one);
    for (double factor : { 1.0, 1.7, 40.0 })
    {
      Run run = Diffuse(noise, nb, F::Explicit, limit * factor, 2, 50.0);
      double range[2];
      Range(run.Output, range);
      DBS_CHECK(run.Ok && range[0] >= 0.0 && range[1] <= 1000.0,
        "explicit stays in [0, 1000] at " << factor << " x limit, nb " << nb << ": [" << range[0]
                                          << ", " << range[1] << "]");
      DBS_CHECK(run.Steps == 2 * static_cast<int>(std::ceil(factor - 1e-9)),
        "split into " << run.Steps << " stable sub-steps at " << factor << " x limit");
      DBS_CHECK_NEAR(Sum(run.Output), mass, 1e-4 * mass, "explicit conserves the total, nb " << nb);
    }
    Run aos = Diffuse(noise, nb, F::AOS, 500.0, 2, 50.0);
    double range[2];
    Range(aos.Output, range);
    DBS_CHECK(aos.Ok && range[0] >= 0.0 && range[1] <= 1000.0,
      "AOS stays in [0, 1000] with tau = 500, nb " << nb);
    DBS_CHECK_NEAR(Sum(aos.Output), mass, 1e-4 * mass, "AOS conserves the total, nb " << nb);
    // With K far above the noise's gradients, a long time flattens it.
    // (4 and 8 neighbours flatten each slice to its own mean: look at one slice.)
    Run flat = Diffuse(noise, nb, F::AOS, 500.0, 10, 1e9);
    double low = 1e300, high = -1e300;
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 20; ++i)
      {
        const double v = flat.Output->GetScalarComponentAsDouble(i, j, 10, 0);
        low = std::min(low, v);
        high = std::max(high, v);
      }
    DBS_CHECK(high - low < 10.0, "AOS with a long linear diffusion flattens noise, nb "
                                   << nb << ": [" << low << ", " << high << "]");
  }

  // Extreme values: huge and tiny magnitudes stay bounded and finite.
  for (double scale : { 1e30, 1e-30 })
  {
    auto extreme = Noise(12, -scale, scale, 3);
    for (int scheme : { F::Explicit, F::AOS })
    {
      // K = scale / 10, at least the smallest Conductance (1e-30): a smaller K
      // is refused now, no longer clamped.
      Run run = Diffuse(extreme, 6, scheme, 0.5, 3, std::max(scale * 0.1, 1e-30));
      double range[2];
      Range(run.Output, range);
      DBS_CHECK(run.Ok && std::isfinite(range[0]) && std::isfinite(range[1]) &&
          range[0] >= -scale && range[1] <= scale,
        "extreme values " << scale << " stay in range, scheme " << scheme);
    }
  }

  // The explicit scheme refuses an unstable step when asked to.
  {
    Run run = Diffuse(noise, 6, F::Explicit, 0.2, 1, 10.0, F::Error);
    DBS_CHECK(!run.Ok && !run.Errors.empty() && run.Errors[0].find("exceeds") != std::string::npos &&
        run.Errors[0].find("0.1666") != std::string::npos,
      "Error policy names the limit");
  }

  // Linear limit (huge K) = heat equation: a Gaussian of sigma0 = 2.5 mm
  // widens to sqrt(sigma0^2 + 2 t), isotropic and on 1 x 1 x 2 mm voxels.
  {
    const double t = 2.0;
    auto blob = Blob(29, one, 2.5, VTK_FLOAT);
    Run six = Diffuse(blob, 6, F::Explicit, 1.0 / 6.0, 12, 1e12);
    DBS_CHECK(HeatError(six.Output, 2.5, t) < 0.01, "6-neighbour heat error " << HeatError(six.Output, 2.5, t));
    Run many = Diffuse(blob, 26, F::Explicit, 1.0 / 6.0, 12, 1e12);
    DBS_CHECK(HeatError(many.Output, 2.5, t) < 0.01, "26-neighbour heat error " << HeatError(many.Output, 2.5, t));
    // AOS is first order in time: a 5 x smaller step gives a ~5 x smaller error.
    Run coarse = Diffuse(blob, 6, F::AOS, 0.5, 4, 1e12);
    Run fine = Diffuse(blob, 6, F::AOS, 0.1, 20, 1e12);
    const double coarseError = HeatError(coarse.Output, 2.5, t), fineError = HeatError(fine.Output, 2.5, t);
    DBS_CHECK(fineError < 0.025, "AOS heat error " << fineError << " at tau 0.1");
    DBS_CHECK(fineError < coarseError / 3.0,
      "AOS error falls with the step: " << coarseError << " -> " << fineError);
    const double slab[3] = { 1, 1, 2 };
    auto anisotropic = Blob(29, slab, 2.5, VTK_DOUBLE);
    Run aniso = Diffuse(anisotropic, 6, F::Explicit, 0.4, 5, 1e12);
    DBS_CHECK(aniso.Output->GetScalarType() == VTK_DOUBLE, "double input gives double output");
    DBS_CHECK(HeatError(aniso.Output, 2.5, t) < 0.015,
      "anisotropic-spacing heat error " << HeatError(aniso.Output, 2.5, t));
    // Ignoring the spacing would be visibly wrong: the same data treated as
    // 1 mm cubes diffuses too much along z.
    anisotropic->SetSpacing(1, 1, 1);
    Run wrong = Diffuse(anisotropic, 6, F::Explicit, 0.4, 5, 1e12);
    anisotropic->SetSpacing(1, 1, 2);
    wrong.Output->SetSpacing(1, 1, 2);
    wrong.Output->SetOrigin(anisotropic->GetOrigin());
    DBS_CHECK(HeatError(wrong.Output, 2.5, t) > 0.03, "the heat test detects a wrong spacing");
  }

  // A step edge of 100 survives K = 1 (per mm); K = 1e6 blurs it.
  {
    auto step = MakeImage(30, 6, 6, VTK_FLOAT, one);
    for (int k = 0; k < 6; ++k)
      for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 30; ++i)
          step->SetScalarComponentFromDouble(i, j, k, 0, i < 15 ? 0.0 : 100.0);
    Run sharp = Diffuse(step, 6, F::Explicit, 1.0 / 6.0, 60, 1.0);
    Run soft = Diffuse(step, 6, F::Explicit, 1.0 / 6.0, 60, 1e6);
    const double a = sharp.Output->GetScalarComponentAsDouble(14, 3, 3, 0);
    const double b = sharp.Output->GetScalarComponentAsDouble(15, 3, 3, 0);
    DBS_CHECK(a < 1.0 && b > 99.0, "edge survives a small K: " << a << " | " << b);
    DBS_CHECK(soft.Output->GetScalarComponentAsDouble(14, 3, 3, 0) > 20.0, "large K blurs the edge");
    Run sharpAOS = Diffuse(step, 6, F::AOS, 5.0, 2, 1.0);
    DBS_CHECK(sharpAOS.Output->GetScalarComponentAsDouble(14, 3, 3, 0) < 1.0, "AOS keeps the edge too");
  }

  // 4 and 8 neighbours work within slices: slices of different constant value
  // do not mix; 6 neighbours do mix them.
  {
    auto layers = MakeImage(8, 8, 5, VTK_FLOAT, one);
    for (int k = 0; k < 5; ++k)
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i)
          layers->SetScalarComponentFromDouble(i, j, k, 0, 10.0 * k);
    for (int nb : { 4, 8 })
    {
      Run run = Diffuse(layers, nb, F::Explicit, 0.2, 5, 1e6);
      DBS_CHECK(run.Output->GetScalarComponentAsDouble(3, 3, 2, 0) == 20.0, "no mixing across slices, nb " << nb);
    }
    Run mixed = Diffuse(layers, 6, F::Explicit, 0.1, 5, 1e6);
    DBS_CHECK(mixed.Output->GetScalarComponentAsDouble(3, 3, 0, 0) > 0.5, "6 neighbours mix slices");
  }

  // One voxel: nothing to diffuse, no failure.
  {
    auto single = MakeImage(1, 1, 1, VTK_UNSIGNED_CHAR, one);
    single->GetPointData()->GetScalars()->Fill(200);
    Run run = Diffuse(single, 26, F::AOS, 3.0, 2, 1.0);
    DBS_CHECK(run.Ok && run.Output->GetScalarComponentAsDouble(0, 0, 0, 0) == 200.0, "one-voxel image");
  }

  // Bad input: NaN names the first bad voxel; unknown stencil; two components.
  {
    auto bad = Noise(10, 0.0, 1.0, 1);
    bad->SetScalarComponentFromDouble(3, 4, 5, 0, std::numeric_limits<double>::quiet_NaN());
    bad->SetScalarComponentFromDouble(7, 8, 9, 0, std::numeric_limits<double>::infinity());
    Run run = Diffuse(bad, 6, F::Explicit, 0.1, 1, 1.0);
    DBS_CHECK(!run.Ok && run.Errors[0].find("(3, 4, 5)") != std::string::npos &&
        run.Errors[0].find("nan") != std::string::npos,
      "NaN error names the first bad voxel");
    DBS_CHECK(run.Output->GetPointData()->GetScalars() == nullptr,
      "a failed run leaves no image (not the unfiltered input)");
    Run stencil = Diffuse(noise, 5, F::Explicit, 0.1, 1, 1.0);
    DBS_CHECK(!stencil.Ok && stencil.Errors[0].find("Neighbourhood 5") != std::string::npos, "unknown stencil");
    auto vectors = MakeImage(4, 4, 4, VTK_FLOAT, one);
    vectors->AllocateScalars(VTK_FLOAT, 3);
    Run components = Diffuse(vectors, 6, F::Explicit, 0.1, 1, 1.0);
    DBS_CHECK(!components.Ok && components.Errors[0].find("3 components") != std::string::npos, "components");
  }

  // Out-of-range properties are errors and keep the old value (no clamp).
  vtkNew<F> filter;
  vtkNew<dbstest::MessageCollector> setterMessages;
  setterMessages->Watch(filter);
  filter->SetTimeStep(-1.0);
  filter->SetTimeStep(1e9);
  filter->SetTimeStep(std::nan(""));
  filter->SetNumberOfIterations(-3);
  filter->SetConductance(-5.0);
  filter->SetScheme(7);
  filter->SetStabilityPolicy(-1);
  filter->SetConductanceFunction(2);
  filter->SetMaximumNumberOfSteps(0.0);
  DBS_CHECK(filter->GetTimeStep() == 0.0625 && filter->GetNumberOfIterations() == 5 &&
      filter->GetConductance() == 10.0 && filter->GetScheme() == F::Explicit &&
      filter->GetStabilityPolicy() == F::SplitSteps && filter->GetConductanceFunction() == F::Exponential &&
      filter->GetMaximumNumberOfSteps() == 100000.0,
    "refused setters keep the old values");
  DBS_CHECK(setterMessages->Errors.size() == 9 && setterMessages->ErrorContains("TimeStep 1e+09 is out of range") &&
      setterMessages->ErrorContains("Conductance -5 is out of range"),
    "each refused setter is one error naming the value (" << setterMessages->Errors.size() << ")");

  // TimeStep 1e6 with SplitSteps: the sub-step count is computed and refused
  // before any work (6e6 sub-steps per iteration at 1 mm, 6-neighbourhood).
  {
    auto small = MakeImage(4, 4, 4, VTK_FLOAT, one);
    const double unit[3] = { 1.0, 1.0, 1.0 };
    vtkNew<F> probe;
    probe->SetTimeStep(1e6);
    probe->SetNumberOfIterations(5);
    DBS_CHECK_NEAR(probe->ComputeNumberOfSteps(unit), 3.0e7, 1.0, "5 x 6e6 steps computed");
    Run huge = Diffuse(small, 6, F::Explicit, 1e6, 5, 10.0);
    DBS_CHECK(!huge.Ok && huge.Steps == 0 && huge.Errors[0].find("3e+07 steps") != std::string::npos &&
        huge.Errors[0].find("MaximumNumberOfSteps 100000") != std::string::npos,
      "1e6 s with SplitSteps is refused naming the count: " << (huge.Errors.empty() ? "" : huge.Errors[0]));
  }
  std::ostringstream printed;
  filter->Print(printed);
  DBS_CHECK(printed.str().find("MaximumStableTimeStep") != std::string::npos, "PrintSelf");
  return dbstest::Summary("TestAnisotropicDiffusion");
}
