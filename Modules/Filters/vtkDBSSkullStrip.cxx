// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSSkullStrip.h"

#include "dbsBinaryMorphology.h"

#include "vtkDataArray.h"
#include "vtkImageConnectivityFilter.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIdTypeArray.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <set>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkDBSSkullStrip);

namespace
{
namespace morph = dbs::morphology;

const char* const StepNames[vtkDBSSkullStrip::NumberOfSteps + 1] = { "", "threshold",
  "bridge erosion", "slice hole filling", "connection erosion", "largest component (marker)",
  "conditional dilation", "hole filling in all directions" };

// What one pass over the input learns about it, for validation.
struct InputScan
{
  double Min = std::numeric_limits<double>::infinity();
  double Max = -std::numeric_limits<double>::infinity();
  long long Finite = 0;
  long long BelowAirHU = 0; // voxels below -200: air in a CT, never in an MRI
  int DistinctValues = 0;   // counted up to a cap, integer types only
  bool IntegerType = false;
};

template <class T>
void ScanInput(const T* data, vtkIdType n, int distinctCap, InputScan& scan)
{
  struct Partial
  {
    double Min = std::numeric_limits<double>::infinity();
    double Max = -std::numeric_limits<double>::infinity();
    long long Finite = 0;
    long long Below = 0;
  };
  vtkSMPThreadLocal<Partial> local;
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    Partial& p = local.Local();
    for (vtkIdType i = begin; i < end; ++i)
    {
      const double v = static_cast<double>(data[i]);
      if (!std::isfinite(v))
      {
        continue;
      }
      ++p.Finite;
      p.Min = std::min(p.Min, v);
      p.Max = std::max(p.Max, v);
      p.Below += (v < -200.0);
    }
  });
  for (const Partial& p : local)
  {
    scan.Min = std::min(scan.Min, p.Min);
    scan.Max = std::max(scan.Max, p.Max);
    scan.Finite += p.Finite;
    scan.BelowAirHU += p.Below;
  }
  scan.IntegerType = std::numeric_limits<T>::is_integer;
  if (scan.IntegerType && distinctCap > 0)
  {
    // Stops as soon as the image has more values than a label image would.
    std::set<T> seen;
    for (vtkIdType i = 0; i < n && static_cast<int>(seen.size()) <= distinctCap; ++i)
    {
      seen.insert(data[i]);
    }
    scan.DistinctValues = static_cast<int>(seen.size());
  }
}

// A histogram of `bins` bins over [lo, hi].
struct Histogram
{
  double Lo = 0.0;
  double Width = 1.0;
  std::vector<double> Counts;
  double Centre(int b) const { return this->Lo + (b + 0.5) * this->Width; }
  int Bin(double v) const
  {
    const int b = static_cast<int>((v - this->Lo) / this->Width);
    return std::clamp(b, 0, static_cast<int>(this->Counts.size()) - 1);
  }
};

// Otsu's threshold (N. Otsu, IEEE Trans. SMC 9(1):62-66, 1979, eq. 18): the
// bin edge maximising the between-class variance.
double OtsuThreshold(const Histogram& h)
{
  const int n = static_cast<int>(h.Counts.size());
  double total = 0.0, sum = 0.0;
  for (int b = 0; b < n; ++b)
  {
    total += h.Counts[b];
    sum += h.Counts[b] * h.Centre(b);
  }
  double w0 = 0.0, s0 = 0.0, best = -1.0;
  int bestBin = 0;
  for (int b = 0; b < n - 1; ++b)
  {
    w0 += h.Counts[b];
    s0 += h.Counts[b] * h.Centre(b);
    const double w1 = total - w0;
    if (w0 <= 0.0 || w1 <= 0.0)
    {
      continue;
    }
    const double d = s0 / w0 - (sum - s0) / w1;
    const double between = w0 * w1 * d * d;
    if (between > best)
    {
      best = between;
      bestBin = b;
    }
  }
  return h.Lo + (bestBin + 1) * h.Width;
}

struct Gaussian
{
  double Weight, Mean, Sigma;
};

// Three classes of a histogram: two-threshold Otsu (exhaustive search of the
// between-class variance, Otsu 1979 eq. 29 for M = 3) as the start, refined by
// EM for a 1-D Gaussian mixture (Dempster, Laird, Rubin 1977; the usual
// E-step responsibilities and M-step weighted moments). EM is kept only
// while every class keeps a weight above 0.5 %; otherwise the Otsu classes'
// own moments are used.
std::array<Gaussian, 3> ThreeClasses(const Histogram& h)
{
  const int n = static_cast<int>(h.Counts.size());
  std::vector<double> w(n + 1, 0.0), s(n + 1, 0.0), q(n + 1, 0.0);
  for (int b = 0; b < n; ++b)
  {
    const double x = h.Centre(b);
    w[b + 1] = w[b] + h.Counts[b];
    s[b + 1] = s[b] + h.Counts[b] * x;
    q[b + 1] = q[b] + h.Counts[b] * x * x;
  }
  auto part = [&](int a, int b, double& weight, double& mean, double& var) {
    weight = w[b] - w[a];
    mean = weight > 0 ? (s[b] - s[a]) / weight : 0.0;
    var = weight > 0 ? std::max(0.0, (q[b] - q[a]) / weight - mean * mean) : 0.0;
  };
  double best = -1.0;
  int t1 = 1, t2 = 2;
  for (int a = 1; a < n - 1; ++a)
  {
    for (int b = a + 1; b < n; ++b)
    {
      double score = 0.0;
      bool ok = true;
      for (auto [lo, hi] : { std::pair<int, int>{ 0, a }, { a, b }, { b, n } })
      {
        const double weight = w[hi] - w[lo];
        if (weight <= 0)
        {
          ok = false;
          break;
        }
        const double sum = s[hi] - s[lo];
        score += sum * sum / weight; // between-class variance up to constants
      }
      if (ok && score > best)
      {
        best = score;
        t1 = a;
        t2 = b;
      }
    }
  }
  std::array<Gaussian, 3> g;
  const int edges[4] = { 0, t1, t2, n };
  for (int c = 0; c < 3; ++c)
  {
    double weight, mean, var;
    part(edges[c], edges[c + 1], weight, mean, var);
    g[c] = { weight / std::max(w[n], 1.0), mean, std::max(std::sqrt(var), h.Width) };
  }
  const std::array<Gaussian, 3> otsu = g;
  const double pi2 = std::sqrt(2.0 * vtkMath::Pi());
  for (int iteration = 0; iteration < 100; ++iteration)
  {
    std::array<double, 3> sw{}, sx{}, sxx{};
    for (int b = 0; b < n; ++b)
    {
      if (h.Counts[b] <= 0)
      {
        continue;
      }
      const double x = h.Centre(b);
      double p[3], total = 0.0;
      for (int c = 0; c < 3; ++c)
      {
        const double z = (x - g[c].Mean) / g[c].Sigma;
        p[c] = g[c].Weight / (g[c].Sigma * pi2) * std::exp(-0.5 * z * z);
        total += p[c];
      }
      if (total <= 0)
      {
        continue;
      }
      for (int c = 0; c < 3; ++c)
      {
        const double r = h.Counts[b] * p[c] / total;
        sw[c] += r;
        sx[c] += r * x;
        sxx[c] += r * x * x;
      }
    }
    bool degenerate = false;
    std::array<Gaussian, 3> next;
    for (int c = 0; c < 3; ++c)
    {
      if (sw[c] < 0.005 * w[n])
      {
        degenerate = true;
        break;
      }
      const double mean = sx[c] / sw[c];
      const double var = std::max(0.0, sxx[c] / sw[c] - mean * mean);
      next[c] = { sw[c] / w[n], mean, std::max(std::sqrt(var), h.Width) };
    }
    if (degenerate)
    {
      return otsu;
    }
    const double change = std::abs(next[0].Mean - g[0].Mean) + std::abs(next[2].Mean - g[2].Mean);
    g = next;
    if (change < 1e-3 * h.Width)
    {
      break;
    }
  }
  std::sort(g.begin(), g.end(), [](const Gaussian& a, const Gaussian& b) { return a.Mean < b.Mean; });
  return g;
}

struct Statistics
{
  double Ventricle = 0, VentricleSigma = 0, Grey = 0, White = 0, WhiteSigma = 0;
  double HeadThreshold = 0;
  long long CentralVoxels = 0;
};

// The automatic tissue statistics (class documentation): Otsu head
// threshold, robust head box, central ellipsoid, three classes.
template <class T>
bool EstimateStatistics(const T* data, const int dims[3], double lo, double hi, Statistics& st)
{
  const vtkIdType n = static_cast<vtkIdType>(dims[0]) * dims[1] * dims[2];
  Histogram all;
  all.Counts.assign(1024, 0.0);
  all.Lo = lo;
  all.Width = (hi - lo) / 1024.0;
  std::array<std::vector<long long>, 3> marginal;
  for (int a = 0; a < 3; ++a)
  {
    marginal[a].assign(dims[a], 0);
  }
  for (vtkIdType i = 0; i < n; ++i)
  {
    const double v = static_cast<double>(data[i]);
    if (std::isfinite(v))
    {
      all.Counts[all.Bin(v)] += 1.0;
    }
  }
  st.HeadThreshold = OtsuThreshold(all);
  long long head = 0;
  for (int k = 0; k < dims[2]; ++k)
  {
    for (int j = 0; j < dims[1]; ++j)
    {
      const T* row = data + (static_cast<vtkIdType>(k) * dims[1] + j) * dims[0];
      for (int i = 0; i < dims[0]; ++i)
      {
        if (static_cast<double>(row[i]) > st.HeadThreshold)
        {
          ++marginal[0][i];
          ++marginal[1][j];
          ++marginal[2][k];
          ++head;
        }
      }
    }
  }
  if (head == 0)
  {
    return false;
  }
  double centre[3], half[3];
  for (int a = 0; a < 3; ++a)
  {
    long long cumulative = 0;
    int first = 0, last = dims[a] - 1;
    bool firstSet = false;
    for (int x = 0; x < dims[a]; ++x)
    {
      cumulative += marginal[a][x];
      if (!firstSet && cumulative > 0.01 * head)
      {
        first = x;
        firstSet = true;
      }
      if (cumulative <= 0.99 * head)
      {
        last = x + 1;
      }
    }
    last = std::min(last, dims[a] - 1);
    centre[a] = 0.5 * (first + last);
    // Half of the box's half-extent, at least half a voxel.
    half[a] = std::max(0.25 * (last - first), 0.5);
  }
  std::vector<double> values;
  for (int k = 0; k < dims[2]; ++k)
  {
    const double z = (k - centre[2]) / half[2];
    if (std::abs(z) > 1.0)
    {
      continue;
    }
    for (int j = 0; j < dims[1]; ++j)
    {
      const double y = (j - centre[1]) / half[1];
      if (y * y + z * z > 1.0)
      {
        continue;
      }
      const T* row = data + (static_cast<vtkIdType>(k) * dims[1] + j) * dims[0];
      for (int i = 0; i < dims[0]; ++i)
      {
        const double x = (i - centre[0]) / half[0];
        const double v = static_cast<double>(row[i]);
        if (x * x + y * y + z * z <= 1.0 && std::isfinite(v))
        {
          values.push_back(v);
        }
      }
    }
  }
  st.CentralVoxels = static_cast<long long>(values.size());
  if (values.size() < 27)
  {
    return false;
  }
  // 256 bins between the 0.5th and 99.5th percentiles: hot voxels and the
  // odd air pocket do not stretch the bins.
  const size_t a = values.size() / 200, b = values.size() - 1 - values.size() / 200;
  std::nth_element(values.begin(), values.begin() + a, values.end());
  const double vlo = values[a];
  std::nth_element(values.begin(), values.begin() + b, values.end());
  const double vhi = values[b];
  if (!(vhi > vlo))
  {
    return false;
  }
  Histogram central;
  central.Counts.assign(256, 0.0);
  central.Lo = vlo;
  central.Width = (vhi - vlo) / 256.0;
  for (double v : values)
  {
    if (v >= vlo && v <= vhi)
    {
      central.Counts[central.Bin(v)] += 1.0;
    }
  }
  const std::array<Gaussian, 3> g = ThreeClasses(central);
  st.Ventricle = g[0].Mean;
  st.VentricleSigma = g[0].Sigma;
  st.Grey = g[1].Mean;
  // White matter fills most of the central region, so a mixture tends to
  // split its one peak into two classes and to underestimate its spread.
  // The peak itself is sharper evidence: the local maximum of the smoothed
  // histogram nearest the brightest class, and the width of its upper flank
  // (grey matter lies below it), sigma = HWHM / sqrt(2 ln 2).
  std::vector<double> smooth(central.Counts.size(), 0.0);
  const int nb = static_cast<int>(central.Counts.size());
  for (int b = 0; b < nb; ++b)
  {
    double sum = 0.0, weight = 0.0;
    for (int d = -3; d <= 3; ++d)
    {
      if (b + d >= 0 && b + d < nb)
      {
        const double w = 4.0 - std::abs(d);
        sum += w * central.Counts[b + d];
        weight += w;
      }
    }
    smooth[b] = sum / weight;
  }
  int peak = central.Bin(g[2].Mean);
  for (bool moved = true; moved;)
  {
    moved = false;
    for (int step : { -1, 1 })
    {
      if (peak + step >= 0 && peak + step < nb && smooth[peak + step] > smooth[peak])
      {
        peak += step;
        moved = true;
      }
    }
  }
  int upper = peak;
  while (upper + 1 < nb && smooth[upper] > 0.5 * smooth[peak])
  {
    ++upper;
  }
  st.White = central.Centre(peak);
  st.WhiteSigma = std::max((upper - peak) * central.Width / std::sqrt(2.0 * std::log(2.0)), central.Width);
  return true;
}

template <class T>
void Threshold(const T* data, vtkIdType n, double lo, double hi, morph::Mask& out)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      const double v = static_cast<double>(data[i]);
      out[i] = (v >= lo && v <= hi); // NaN compares false: never brain
    }
  });
}

template <class T>
void ApplyMask(const T* data, const std::uint8_t* mask, vtkIdType n, T* out)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      out[i] = mask[i] ? data[i] : static_cast<T>(0);
    }
  });
}

// Keeps the largest face-connected component (vtkImageConnectivityFilter);
// returns its voxel count.
long long KeepLargestComponent(morph::Mask& mask, const int dims[3])
{
  vtkNew<vtkImageData> image;
  image->SetDimensions(dims[0], dims[1], dims[2]);
  vtkNew<vtkUnsignedCharArray> array;
  // Shares the buffer: the filter only reads it.
  array->SetArray(mask.data(), static_cast<vtkIdType>(mask.size()), 1);
  image->GetPointData()->SetScalars(array);
  vtkNew<vtkImageConnectivityFilter> connectivity;
  connectivity->SetInputData(image);
  connectivity->SetScalarRange(1, 1);
  connectivity->SetExtractionModeToLargestRegion();
  connectivity->SetLabelModeToConstantValue();
  connectivity->SetLabelConstantValue(1);
  connectivity->SetLabelScalarTypeToUnsignedChar();
  connectivity->Update();
  if (connectivity->GetNumberOfExtractedRegions() == 0)
  {
    std::fill(mask.begin(), mask.end(), 0);
    return 0;
  }
  const auto* labels = static_cast<const std::uint8_t*>(
    connectivity->GetOutput()->GetPointData()->GetScalars()->GetVoidPointer(0));
  std::copy(labels, labels + mask.size(), mask.begin());
  return connectivity->GetExtractedRegionSizes()->GetValue(0);
}
} // namespace

struct vtkDBSSkullStrip::Internals
{
  vtkSmartPointer<vtkImageData> Steps[vtkDBSSkullStrip::NumberOfSteps + 1];
  double Seconds[vtkDBSSkullStrip::NumberOfSteps + 2] = {};
};

//------------------------------------------------------------------------------
vtkDBSSkullStrip::vtkDBSSkullStrip()
  : BridgeErosionSize(2.0)
  , ConnectionErosionSize(6.0)
  , ReconstructionMargin(1.0)
  , MinimumErosionRadius(1)
  , MaximumSliceHoleArea(1000.0)
  , AutomaticStatistics(true)
  , VentricleMean(0.0)
  , VentricleSigma(0.0)
  , WhiteMatterMean(0.0)
  , WhiteMatterSigma(0.0)
  , LowSigmas(0.0)
  , HighSigmas(3.0)
  , MinimumBrainVolume(100.0)
  , MaximumBrainVolume(2500.0)
  , MaximumLabelValues(64)
  , KeepSteps(false)
  , LowThreshold(0.0)
  , HighThreshold(0.0)
  , EstimatedVentricleMean(0.0)
  , EstimatedVentricleSigma(0.0)
  , EstimatedGreyMatterMean(0.0)
  , EstimatedWhiteMatterMean(0.0)
  , EstimatedWhiteMatterSigma(0.0)
  , BrainVolume(0.0)
  , Internal(new Internals)
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(2);
}

vtkDBSSkullStrip::~vtkDBSSkullStrip()
{
  delete this->Internal;
}

const char* vtkDBSSkullStrip::GetStepName(int step)
{
  return (step >= 1 && step <= NumberOfSteps) ? StepNames[step] : "";
}

vtkImageData* vtkDBSSkullStrip::GetStepOutput(int step)
{
  return (step >= 1 && step <= NumberOfSteps) ? this->Internal->Steps[step].Get() : nullptr;
}

double vtkDBSSkullStrip::GetStepSeconds(int step) const
{
  return (step >= 0 && step <= NumberOfSteps + 1) ? this->Internal->Seconds[step] : 0.0;
}

int vtkDBSSkullStrip::FillInputPortInformation(int port, vtkInformation* info)
{
  if (port == 0)
  {
    info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
    return 1;
  }
  return 0;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int extent[6];
  double spacing[3], origin[3];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  inInfo->Get(vtkDataObject::SPACING(), spacing);
  inInfo->Get(vtkDataObject::ORIGIN(), origin);
  int inputType = VTK_DOUBLE;
  if (vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
        inInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS))
  {
    inputType = scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE());
  }
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
    if (inInfo->Has(vtkDataObject::DIRECTION()))
    {
      outInfo->Set(vtkDataObject::DIRECTION(), inInfo->Get(vtkDataObject::DIRECTION()), 9);
    }
    vtkDataObject::SetPointDataActiveScalarInfo(
      outInfo, port == MaskPort ? VTK_UNSIGNED_CHAR : inputType, 1);
  }
  return 1;
}

int vtkDBSSkullStrip::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Morphology and components need the whole image, whatever was asked for.
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int whole[6];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  using Clock = std::chrono::steady_clock;
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* maskOut = vtkImageData::GetData(outputVector, MaskPort);
  vtkImageData* brainOut = vtkImageData::GetData(outputVector, BrainPort);
  for (auto& s : this->Internal->Steps)
  {
    s = nullptr;
  }
  std::fill(std::begin(this->Internal->Seconds), std::end(this->Internal->Seconds), 0.0);
  this->LowThreshold = this->HighThreshold = this->BrainVolume = 0.0;
  if (!input || !maskOut || !brainOut)
  {
    vtkErrorMacro("Input or outputs are not vtkImageData.");
    return 0;
  }
  vtkDataArray* scalars = input->GetPointData()->GetScalars();
  int dims[3];
  input->GetDimensions(dims);
  double spacing[3];
  input->GetSpacing(spacing);

  // --- validation -----------------------------------------------------------
  if (!scalars)
  {
    vtkErrorMacro("The input has no point scalars; expected a T1 MRI.");
    return 0;
  }
  if (scalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("The input has " << scalars->GetNumberOfComponents()
                                   << " components per voxel; a T1 MRI has exactly 1.");
    return 0;
  }
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    vtkErrorMacro("The input is " << dims[0] << " x " << dims[1] << " x " << dims[2]
                                  << " voxels: skull stripping needs a 3-D image "
                                     "(at least 2 voxels along every axis).");
    return 0;
  }
  for (int a = 0; a < 3; ++a)
  {
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
    {
      vtkErrorMacro("Spacing along axis " << a << " is " << spacing[a]
                                          << " mm; every spacing must be finite and > 0.");
      return 0;
    }
  }
  const vtkIdType n = static_cast<vtkIdType>(dims[0]) * dims[1] * dims[2];
  void* inPtr = scalars->GetVoidPointer(0);
  auto started = Clock::now();
  auto lap = [&started](double& seconds) {
    const auto now = Clock::now();
    seconds = std::chrono::duration<double>(now - started).count();
    started = now;
  };

  InputScan scan;
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(ScanInput(static_cast<const VTK_TT*>(inPtr), n, this->MaximumLabelValues, scan));
    default:
      vtkErrorMacro("Unsupported scalar type " << scalars->GetDataTypeAsString() << ".");
      return 0;
  }
  if (scan.Finite == 0 || !(scan.Max > scan.Min))
  {
    vtkErrorMacro("The input is constant (" << (scan.Finite ? scan.Min : 0.0)
                                            << (scan.Finite ? "" : ", no finite voxel")
                                            << "): there is no tissue contrast to threshold.");
    return 0;
  }
  if (scan.IntegerType && this->MaximumLabelValues > 0 &&
    scan.DistinctValues <= this->MaximumLabelValues)
  {
    vtkErrorMacro("The input has only " << scan.DistinctValues << " distinct values ("
                                        << scan.Min << " .. " << scan.Max
                                        << "): it looks like a label image, not a T1 MRI "
                                           "(raise MaximumLabelValues if it really is one).");
    return 0;
  }
  if (scan.BelowAirHU > 0.05 * scan.Finite)
  {
    const double percent = std::round(1000.0 * scan.BelowAirHU / scan.Finite) / 10.0;
    vtkErrorMacro("" << percent << " % of the voxels are below -200 (minimum " << scan.Min
                     << "): this looks like a CT in Hounsfield units, not a T1 MRI; "
                        "pass the MRI of the case.");
    return 0;
  }

  // --- tissue statistics ----------------------------------------------------
  Statistics st;
  if (this->AutomaticStatistics)
  {
    bool ok = false;
    switch (scalars->GetDataType())
    {
      vtkTemplateMacro(
        ok = EstimateStatistics(static_cast<const VTK_TT*>(inPtr), dims, scan.Min, scan.Max, st));
    }
    if (!ok)
    {
      vtkErrorMacro("Step 1 (threshold): the tissue statistics could not be estimated (head "
                    "threshold "
        << st.HeadThreshold << ", " << st.CentralVoxels
        << " voxels in the central region); turn AutomaticStatistics off and give "
           "VentricleMean/Sigma and WhiteMatterMean/Sigma.");
      return 0;
    }
    // T1 contrast: white matter is several times brighter than fluid above
    // the air level (ratio 0.6-0.75 on the phantom and real heads). A CT
    // stored with an offset (air 0, soft tissue ~1040) has all brain tissue
    // within a few per cent of that distance.
    const double contrast = (st.White - st.Ventricle) / std::max(st.White - scan.Min, 1e-300);
    if (!(contrast >= 0.1))
    {
      vtkErrorMacro("Step 1 (threshold): the brain's classes (fluid "
        << st.Ventricle << ", white matter " << st.White << ") differ by only "
        << std::round(1000.0 * contrast) / 10.0 << " % of their distance from the background ("
        << scan.Min << "): no T1 contrast; this looks like a CT (Hounsfield units with an "
                       "offset) or a non-T1 image; pass the T1 MRI of the case, or give the "
                       "statistics (AutomaticStatistics off).");
      return 0;
    }
  }
  else
  {
    st.Ventricle = this->VentricleMean;
    st.VentricleSigma = this->VentricleSigma;
    st.White = this->WhiteMatterMean;
    st.WhiteSigma = this->WhiteMatterSigma;
    st.Grey = 0.5 * (st.Ventricle + st.White);
  }
  this->EstimatedVentricleMean = st.Ventricle;
  this->EstimatedVentricleSigma = st.VentricleSigma;
  this->EstimatedGreyMatterMean = st.Grey;
  this->EstimatedWhiteMatterMean = st.White;
  this->EstimatedWhiteMatterSigma = st.WhiteSigma;
  this->LowThreshold = st.Ventricle - this->LowSigmas * st.VentricleSigma;
  this->HighThreshold = st.White + this->HighSigmas * st.WhiteSigma;
  lap(this->Internal->Seconds[0]);

  // Every error from here on says which thresholds and statistics it used.
  std::ostringstream used;
  used << "thresholds [" << this->LowThreshold << ", " << this->HighThreshold << "] from ventricles "
       << st.Ventricle << " +- " << st.VentricleSigma << " and white matter " << st.White << " +- "
       << st.WhiteSigma << (this->AutomaticStatistics ? " (estimated from the histogram)" : " (given)");
  const std::string hint = this->AutomaticStatistics
    ? "; check that the input is a T1 MRI of a head, or give the statistics "
      "(AutomaticStatistics off)"
    : "; check the given statistics against the image's grey values";
  if (!(this->HighThreshold > this->LowThreshold))
  {
    vtkErrorMacro("Step 1 (threshold): empty intensity range, " << used.str() << hint << ".");
    return 0;
  }

  // --- the steps --------------------------------------------------------------
  int bridge[3], connection[3], reconstruction[3];
  for (int a = 0; a < 3; ++a)
  {
    // A bridge is at least one voxel thick, so an erosion meant to cut one
    // must take at least MinimumErosionRadius voxels whatever the spacing.
    const int least = this->MinimumErosionRadius;
    bridge[a] = this->BridgeErosionSize > 0
      ? std::max(least, morph::CubeRadius(this->BridgeErosionSize, spacing[a]))
      : 0;
    connection[a] = this->ConnectionErosionSize > 0
      ? std::max(least, morph::CubeRadius(this->ConnectionErosionSize, spacing[a]))
      : 0;
    const int margin = std::max(1, morph::CubeRadius(2.0 * this->ReconstructionMargin, spacing[a]));
    reconstruction[a] = bridge[a] + connection[a] + margin;
  }
  const double voxelML = spacing[0] * spacing[1] * spacing[2] / 1000.0;
  auto keep = [&](int step, const morph::Mask& m) {
    if (!this->KeepSteps)
    {
      return;
    }
    vtkNew<vtkImageData> image;
    image->CopyStructure(input);
    image->SetDirectionMatrix(input->GetDirectionMatrix());
    vtkNew<vtkUnsignedCharArray> array;
    array->SetName(StepNames[step]);
    array->SetNumberOfValues(n);
    std::copy(m.begin(), m.end(), array->GetPointer(0));
    image->GetPointData()->SetScalars(array);
    this->Internal->Steps[step] = image;
  };
  auto failIfEmpty = [&](int step, const morph::Mask& m, const char* why) {
    if (morph::Count(m) > 0)
    {
      return false;
    }
    vtkErrorMacro("Step " << step << " (" << StepNames[step] << ") left no voxel: " << why << "; "
                          << used.str() << hint << ".");
    return true;
  };

  morph::Mask threshold(n);
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(Threshold(static_cast<const VTK_TT*>(inPtr), n, this->LowThreshold,
      this->HighThreshold, threshold));
  }
  keep(ThresholdStep, threshold);
  lap(this->Internal->Seconds[1]);
  this->UpdateProgress(0.1);
  if (failIfEmpty(ThresholdStep, threshold, "no voxel lies between the thresholds"))
  {
    return 0;
  }

  morph::Mask work = threshold;
  morph::Box(work, dims, bridge, false);
  keep(BridgeErosionStep, work);
  lap(this->Internal->Seconds[2]);
  this->UpdateProgress(0.2);
  if (failIfEmpty(BridgeErosionStep, work, "the erosion removed the whole thresholded image"))
  {
    return 0;
  }

  // Slices normal to the axis of largest spacing: the acquisition's slices.
  int sliceAxis = 2;
  for (int a = 1; a >= 0; --a)
  {
    if (spacing[a] > spacing[sliceAxis] * (1.0 + 1e-6))
    {
      sliceAxis = a;
    }
  }
  const double pixelArea = spacing[0] * spacing[1] * spacing[2] / spacing[sliceAxis];
  const long long maxHole = this->MaximumSliceHoleArea > 0
    ? std::max<long long>(1, static_cast<long long>(this->MaximumSliceHoleArea / pixelArea))
    : 0;
  morph::FillSliceHoles(work, dims, sliceAxis, maxHole);
  keep(SliceFillStep, work);
  lap(this->Internal->Seconds[3]);
  this->UpdateProgress(0.3);

  morph::Box(work, dims, connection, false);
  keep(ConnectionErosionStep, work);
  lap(this->Internal->Seconds[4]);
  this->UpdateProgress(0.4);
  if (failIfEmpty(ConnectionErosionStep, work,
        "the brain region is thinner than the erosion cubes (or the thresholds miss it)"))
  {
    return 0;
  }

  KeepLargestComponent(work, dims);
  keep(MarkerStep, work);
  lap(this->Internal->Seconds[5]);
  this->UpdateProgress(0.55);
  if (failIfEmpty(MarkerStep, work, "no connected component"))
  {
    return 0;
  }

  morph::Box(work, dims, reconstruction, true);
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      work[i] = work[i] & threshold[i];
    }
  });
  KeepLargestComponent(work, dims);
  keep(ReconstructionStep, work);
  lap(this->Internal->Seconds[6]);
  this->UpdateProgress(0.75);
  if (failIfEmpty(ReconstructionStep, work, "the dilated marker does not meet the threshold image"))
  {
    return 0;
  }

  for (int axis = 0; axis < 3; ++axis)
  {
    morph::FillSliceHoles(work, dims, axis);
  }
  keep(FinalFillStep, work);
  lap(this->Internal->Seconds[7]);
  this->UpdateProgress(0.9);

  this->BrainVolume = morph::Count(work) * voxelML;
  if (this->BrainVolume < this->MinimumBrainVolume)
  {
    vtkErrorMacro("Step 7 (" << StepNames[FinalFillStep] << "): the brain found is only "
                             << this->BrainVolume << " ml, less than MinimumBrainVolume "
                             << this->MinimumBrainVolume << " ml; " << used.str() << hint << ".");
    return 0;
  }
  if (this->BrainVolume > this->MaximumBrainVolume)
  {
    vtkErrorMacro("Step 7 (" << StepNames[FinalFillStep] << "): the region found is "
                             << this->BrainVolume << " ml, more than MaximumBrainVolume "
                             << this->MaximumBrainVolume
                             << " ml: the erosions did not separate brain from scalp; "
                             << used.str() << "; try larger erosion sizes, or check the input"
                             << ".");
    return 0;
  }

  // --- step 8: outputs ----------------------------------------------------------
  // The whole input grid, whatever extent downstream asked for: the mask is
  // only meaningful as a whole.
  for (vtkImageData* out : { maskOut, brainOut })
  {
    out->SetExtent(input->GetExtent());
    out->SetSpacing(input->GetSpacing());
    out->SetOrigin(input->GetOrigin());
    out->SetDirectionMatrix(input->GetDirectionMatrix());
  }
  maskOut->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  brainOut->AllocateScalars(scalars->GetDataType(), 1);
  if (maskOut->GetNumberOfPoints() != n || brainOut->GetNumberOfPoints() != n ||
    brainOut->GetScalarType() != scalars->GetDataType())
  {
    vtkErrorMacro("Could not allocate the outputs (" << n << " voxels).");
    return 0;
  }
  maskOut->GetPointData()->GetScalars()->SetName("BrainMask");
  brainOut->GetPointData()->GetScalars()->SetName(
    scalars->GetName() ? scalars->GetName() : "Brain");
  std::copy(work.begin(), work.end(), static_cast<std::uint8_t*>(maskOut->GetScalarPointer()));
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(ApplyMask(static_cast<const VTK_TT*>(inPtr), work.data(), n,
      static_cast<VTK_TT*>(brainOut->GetScalarPointer())));
  }
  lap(this->Internal->Seconds[8]);
  this->UpdateProgress(1.0);
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSSkullStrip::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "BridgeErosionSize: " << this->BridgeErosionSize << " mm\n";
  os << indent << "ConnectionErosionSize: " << this->ConnectionErosionSize << " mm\n";
  os << indent << "MaximumSliceHoleArea: " << this->MaximumSliceHoleArea << " mm2\n";
  os << indent << "MinimumErosionRadius: " << this->MinimumErosionRadius << " voxels\n";
  os << indent << "ReconstructionMargin: " << this->ReconstructionMargin << " mm\n";
  os << indent << "AutomaticStatistics: " << (this->AutomaticStatistics ? "On" : "Off") << "\n";
  os << indent << "VentricleMean: " << this->VentricleMean << "\n";
  os << indent << "VentricleSigma: " << this->VentricleSigma << "\n";
  os << indent << "WhiteMatterMean: " << this->WhiteMatterMean << "\n";
  os << indent << "WhiteMatterSigma: " << this->WhiteMatterSigma << "\n";
  os << indent << "LowSigmas: " << this->LowSigmas << "\n";
  os << indent << "HighSigmas: " << this->HighSigmas << "\n";
  os << indent << "MinimumBrainVolume: " << this->MinimumBrainVolume << " ml\n";
  os << indent << "MaximumBrainVolume: " << this->MaximumBrainVolume << " ml\n";
  os << indent << "MaximumLabelValues: " << this->MaximumLabelValues << "\n";
  os << indent << "KeepSteps: " << (this->KeepSteps ? "On" : "Off") << "\n";
  os << indent << "LowThreshold: " << this->LowThreshold << "\n";
  os << indent << "HighThreshold: " << this->HighThreshold << "\n";
  os << indent << "BrainVolume: " << this->BrainVolume << " ml\n";
}
