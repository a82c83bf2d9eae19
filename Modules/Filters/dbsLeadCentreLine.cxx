// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsLeadCentreLine.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>

namespace dbs
{
namespace
{
constexpr double Pi = 3.14159265358979323846;
constexpr size_t TangentPoints = 20; // table points over the 1 mm end tangents
}

glm::dvec3 CentreLine::Point(double s) const
{
  const double l = this->Length();
  if (s < 0.0)
  {
    return this->P.front() + s * glm::normalize(this->P[TangentPoints] - this->P.front());
  }
  if (s > l)
  {
    const size_t n = this->P.size();
    return this->P.back() +
      (s - l) * glm::normalize(this->P.back() - this->P[n - 1 - TangentPoints]);
  }
  const double x = s / Step;
  const size_t i = std::min(static_cast<size_t>(x), this->P.size() - 2);
  const double f = x - i;
  return (1.0 - f) * this->P[i] + f * this->P[i + 1];
}

glm::dvec3 CentreLine::Tangent(double s) const
{
  const double l = this->Length();
  const double a = std::clamp(s - 0.5, 0.0, l - 1.0), b = std::clamp(s + 0.5, 1.0, l);
  return glm::normalize(this->Point(b) - this->Point(a));
}

bool FitPolynomialCentreLine(
  const std::vector<double>& u, const std::vector<glm::dvec3>& q, int degree, CentreLine& line)
{
  const int n = static_cast<int>(u.size());
  if (n < 2 || q.size() != u.size())
  {
    return false;
  }
  degree = std::min(degree, std::max(1, n / 4));
  const double lo = u.front(), hi = u.back();
  const double mid = 0.5 * (lo + hi), half = std::max(0.5 * (hi - lo), 1e-6);
  const int m = degree + 1;
  Eigen::MatrixXd vandermonde(n, m);
  Eigen::MatrixXd rhs(n, 3);
  for (int j = 0; j < n; ++j)
  {
    const double w = (u[j] - mid) / half;
    double power = 1.0;
    for (int d = 0; d < m; ++d, power *= w)
    {
      vandermonde(j, d) = power;
    }
    rhs.row(j) << q[j].x, q[j].y, q[j].z;
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(vandermonde);
  if (qr.rank() < m)
  {
    return false;
  }
  const Eigen::MatrixXd coef = qr.solve(rhs); // m x 3
  auto eval = [&](double uu) {
    const double w = (uu - mid) / half;
    glm::dvec3 p(0.0);
    for (int a = 0; a < 3; ++a)
    {
      double v = 0.0;
      for (int d = m - 1; d >= 0; --d)
      {
        v = v * w + coef(d, a);
      }
      p[a] = v;
    }
    return p;
  };
  // Dense evaluation, then resampling by arc length.
  const int dense = std::max(200, static_cast<int>((hi - lo) / 0.01));
  std::vector<glm::dvec3> pts(dense + 1);
  std::vector<double> s(dense + 1, 0.0);
  for (int i = 0; i <= dense; ++i)
  {
    pts[i] = eval(lo + (hi - lo) * i / dense);
    if (i)
    {
      s[i] = s[i - 1] + glm::length(pts[i] - pts[i - 1]);
    }
  }
  const int count = std::max(2, static_cast<int>(s.back() / CentreLine::Step) + 1);
  line.P.resize(count);
  int seg = 0;
  for (int k = 0; k < count; ++k)
  {
    const double sk = k * CentreLine::Step;
    while (seg < dense - 1 && s[seg + 1] < sk)
    {
      ++seg;
    }
    const double f = std::clamp((sk - s[seg]) / std::max(s[seg + 1] - s[seg], 1e-12), 0.0, 1.0);
    line.P[k] = pts[seg] + f * (pts[seg + 1] - pts[seg]);
  }
  return line.P.size() > 2 * TangentPoints + 1; // at least 2 mm
}

void NormalPlane(const glm::dvec3& t, glm::dvec3& u, glm::dvec3& v)
{
  const glm::dvec3 helper = std::abs(t.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  u = glm::normalize(glm::cross(t, helper));
  v = glm::cross(t, u);
}

double DiskMean(const ImageSampler& sample, const CentreLine& line, double s, double radius)
{
  const glm::dvec3 p = line.Point(s), t = line.Tangent(s);
  glm::dvec3 u, v;
  NormalPlane(t, u, v);
  double sum = sample(p);
  for (int q = 0; q < 6; ++q)
  {
    const double a = q * Pi / 3.0;
    sum += sample(p + radius * (std::cos(a) * u + std::sin(a) * v));
  }
  return sum / 7.0;
}

double RingMedian(const ImageSampler& sample, const CentreLine& line, double s, double radius)
{
  const glm::dvec3 p = line.Point(s), t = line.Tangent(s);
  glm::dvec3 u, v;
  NormalPlane(t, u, v);
  std::array<double, 16> ring;
  for (int q = 0; q < 16; ++q)
  {
    const double a = q * Pi / 8.0;
    ring[q] = sample(p + radius * (std::cos(a) * u + std::sin(a) * v));
  }
  std::nth_element(ring.begin(), ring.begin() + 8, ring.end());
  return ring[8];
}
}
