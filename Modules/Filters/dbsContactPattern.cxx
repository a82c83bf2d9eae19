// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsContactPattern.h"

#include "vtkDBSElectrodeModel.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

namespace dbs
{
namespace
{
// Box [a, b] blurred by a Gaussian of standard deviation sigma, at x.
inline double BlurredBox(double x, double a, double b, double sigma)
{
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  return 0.5 * (std::erf((x - a) * k) - std::erf((x - b) * k));
}
}

ContactPattern ContactPattern::Of(
  vtkDBSElectrodeModel* model, double markerStart, double markerEnd, double markerFraction)
{
  ContactPattern p;
  const int nc = model->GetNumberOfContacts();
  p.FirstStart = std::numeric_limits<double>::infinity();
  for (int k = 0; k < nc; ++k)
  {
    p.FirstStart = std::min(p.FirstStart, model->GetContactStart(k));
    p.LastEnd = std::max(p.LastEnd, model->GetContactEnd(k));
  }
  std::vector<double> breaks = model->GetAxialBreaks();
  const double r = model->GetRadius();
  for (int q = 1; q <= 4; ++q)
  {
    breaks.push_back(r * q / 4.0); // the cap in 4 pieces
  }
  breaks.push_back(0.0);
  const bool directional = model->GetSegmentsPerRing() > 1;
  if (directional)
  {
    breaks.push_back(markerStart);
    breaks.push_back(markerEnd);
  }
  breaks.push_back(1000.0);
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end(),
                 [](double a, double b) { return std::abs(a - b) < 1e-9; }),
    breaks.end());
  for (size_t i = 0; i + 1 < breaks.size(); ++i)
  {
    const double a = breaks[i], b = breaks[i + 1];
    if (a < 0.0)
    {
      continue;
    }
    const double mid = 0.5 * (a + b);
    double cover = 0.0;
    for (int k = 0; k < nc; ++k)
    {
      if (mid >= model->GetContactStart(k) && mid <= model->GetContactEnd(k))
      {
        cover += model->GetContactAngleExtent(k) / 360.0;
      }
    }
    if (directional && mid >= markerStart && mid <= markerEnd)
    {
      cover += markerFraction; // the marker is as dense as a contact
    }
    cover = std::min(cover, 1.0);
    const double area = mid < r ? (r * r - (r - mid) * (r - mid)) / (r * r) : 1.0;
    p.Pieces.push_back({ a, b, cover * area, mid >= p.FirstStart ? (1.0 - cover) * area : 0.0,
      mid < p.FirstStart ? (1.0 - cover) * area : 0.0 });
  }
  return p;
}

ContactPatternFit FitContactPattern(const ContactPattern& pattern, const std::vector<double>& s,
  const std::vector<double>& profile, double tipGuess, double tipSearch, double tipStep)
{
  ContactPatternFit best;
  const int n = static_cast<int>(s.size());
  if (n == 0 || profile.size() != s.size())
  {
    return best;
  }
  const Eigen::Map<const Eigen::VectorXd> y(profile.data(), n);
  const double tss = (y.array() - y.mean()).square().sum();
  if (!(tss > 0.0))
  {
    return best;
  }
  static const double sigmas[] = { 0.3, 0.45, 0.6, 0.75, 0.9, 1.05, 1.2 };
  const int steps = static_cast<int>(std::lround(tipSearch / tipStep));
  Eigen::MatrixXd reg(n, 4); // background, contact, shaft, tip
  for (double sigma : sigmas)
  {
    for (int q = -steps; q <= steps; ++q)
    {
      const double tip = tipGuess + q * tipStep;
      for (int i = 0; i < n; ++i)
      {
        double c = 0.0, sh = 0.0, tp = 0.0;
        const double x = s[i] - tip;
        for (const ContactPattern::Piece& piece : pattern.Pieces)
        {
          if (x < piece.A - 4.0 * sigma || x > piece.B + 4.0 * sigma)
          {
            continue;
          }
          const double w = BlurredBox(x, piece.A, piece.B, sigma);
          c += w * piece.Contact;
          sh += w * piece.Shaft;
          tp += w * piece.Tip;
        }
        reg.row(i) << 1.0, c, sh, tp;
      }
      // Normal equations of four regressors (well conditioned: the pieces
      // barely overlap); the tip regressor may vanish when the tip lies
      // outside the profile, hence the tiny ridge.
      Eigen::Matrix4d ata = reg.transpose() * reg;
      ata.diagonal().array() += 1e-9 * (ata.diagonal().array() + 1.0);
      const Eigen::LDLT<Eigen::Matrix4d> ldlt(ata);
      if (ldlt.info() != Eigen::Success)
      {
        continue;
      }
      const Eigen::Vector4d x = ldlt.solve(reg.transpose() * y);
      if (!(x[1] > 0.0) || !(x[1] > x[2]))
      {
        continue; // contacts must be brighter than the shaft
      }
      const double rss = (y - reg * x).squaredNorm();
      if (rss / tss < best.Residual)
      {
        best.Residual = rss / tss;
        best.Tip = tip;
        best.Sigma = sigma;
      }
    }
  }
  return best;
}
}
