// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsTissueStatistics.h"

#include "vtkMath.h"
#include "vtkType.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace dbs
{
namespace tissue
{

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

namespace
{
// The head's robust bounding box from the per-axis counts of head voxels
// (1st to 99th percentile of their coordinates): the centre and half of
// the half-extents (at least half a voxel) of the central ellipsoid.
void CentralEllipsoid(const std::array<std::vector<long long>, 3>& marginal, long long head,
  const int dims[3], double centre[3], double half[3])
{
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
}

// The classes of the central region's values (reordered): fluid and grey
// matter from the three-class mixture, white matter from the histogram's
// peak.
bool CentralClasses(std::vector<double>& values, Statistics& st)
{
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
} // namespace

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
  CentralEllipsoid(marginal, head, dims, centre, half);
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
  return CentralClasses(values, st);
}

// Every scalar type of vtkTemplateMacro (vtkIdType is one of them).
template bool EstimateStatistics(const double*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const float*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const long long*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(
  const unsigned long long*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const long*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const unsigned long*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const int*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const unsigned int*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const short*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const unsigned short*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const char*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const signed char*, const int[3], double, double, Statistics&);
template bool EstimateStatistics(const unsigned char*, const int[3], double, double, Statistics&);
} // namespace tissue
} // namespace dbs
