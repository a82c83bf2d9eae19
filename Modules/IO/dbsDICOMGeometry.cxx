// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsDICOMGeometry.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace dbs
{
namespace
{
using Vec = std::array<double, 3>;

double Dot(const Vec& a, const Vec& b)
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

Vec Cross(const Vec& a, const Vec& b)
{
  return { { a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0] } };
}

Vec Sub(const Vec& a, const Vec& b)
{
  return { { a[0] - b[0], a[1] - b[1], a[2] - b[2] } };
}

double Norm(const Vec& a)
{
  return std::sqrt(Dot(a, a));
}

std::string Show(const double* v, int n)
{
  std::ostringstream out;
  out << "(";
  for (int i = 0; i < n; ++i)
  {
    out << (i ? ", " : "") << v[i];
  }
  out << ")";
  return out.str();
}

bool AllFinite(const double* v, int n)
{
  return std::all_of(v, v + n, [](double x) { return std::isfinite(x); });
}

// Step 1: every slice has the attributes, with finite values.
bool CheckPresent(const std::vector<DICOMSlice>& slices, std::string& error)
{
  for (const DICOMSlice& s : slices)
  {
    const char* missing = !s.HasPosition  ? "ImagePositionPatient (0020,0032)"
      : !s.HasOrientation                 ? "ImageOrientationPatient (0020,0037)"
      : !s.HasPixelSpacing                ? "PixelSpacing (0028,0030)"
                                          : nullptr;
    if (missing)
    {
      error = s.Where + " has no " + missing + ": not an image with patient geometry";
      return false;
    }
    if (!AllFinite(s.Position.data(), 3) || !AllFinite(s.Orientation.data(), 6) ||
      !AllFinite(s.PixelSpacing.data(), 2))
    {
      error = s.Where + " has a non-finite position, orientation or pixel spacing";
      return false;
    }
    if (!(s.PixelSpacing[0] >= 1e-6 && s.PixelSpacing[0] <= 1e6 && s.PixelSpacing[1] >= 1e-6 &&
          s.PixelSpacing[1] <= 1e6))
    {
      error = s.Where + ": PixelSpacing " + Show(s.PixelSpacing.data(), 2) +
        " mm is outside [1e-6, 1e6] mm";
      return false;
    }
  }
  return true;
}

// Steps 2 and 3: one orthonormal orientation and one pixel spacing.
bool CheckOrientation(const std::vector<DICOMSlice>& slices, Vec& row, Vec& column,
  std::string& error)
{
  const DICOMSlice& first = slices.front();
  row = { { first.Orientation[0], first.Orientation[1], first.Orientation[2] } };
  column = { { first.Orientation[3], first.Orientation[4], first.Orientation[5] } };
  if (std::abs(Norm(row) - 1) > 1e-3 || std::abs(Norm(column) - 1) > 1e-3 ||
    std::abs(Dot(row, column)) > 1e-3)
  {
    error = first.Where + ": ImageOrientationPatient " + Show(first.Orientation.data(), 6) +
      " is not two orthogonal unit vectors";
    return false;
  }
  const double rn = Norm(row), cn = Norm(column);
  for (int a = 0; a < 3; ++a)
  {
    row[a] /= rn;
    column[a] /= cn;
  }
  for (const DICOMSlice& s : slices)
  {
    for (int i = 0; i < 6; ++i)
    {
      if (std::abs(s.Orientation[i] - first.Orientation[i]) > 1e-4)
      {
        error = "mixed orientations in one series: " + s.Where + " has ImageOrientationPatient " +
          Show(s.Orientation.data(), 6) + ", " + first.Where + " has " +
          Show(first.Orientation.data(), 6);
        return false;
      }
    }
    for (int i = 0; i < 2; ++i)
    {
      if (std::abs(s.PixelSpacing[i] - first.PixelSpacing[i]) > 1e-4 * first.PixelSpacing[i])
      {
        error = "mixed pixel spacings in one series: " + s.Where + " has PixelSpacing " +
          Show(s.PixelSpacing.data(), 2) + ", " + first.Where + " has " +
          Show(first.PixelSpacing.data(), 2);
        return false;
      }
    }
  }
  return true;
}

// Steps 4 and 5: monotonic, uniform steps along the normal.
bool CheckSpacing(const std::vector<DICOMSlice>& slices, const Vec& normal, double& step,
  double& deviation, std::string& error)
{
  const std::size_t n = slices.size();
  std::vector<double> along(n), steps(n - 1);
  for (std::size_t k = 0; k < n; ++k)
  {
    along[k] = Dot(normal, slices[k].Position);
  }
  for (std::size_t k = 0; k + 1 < n; ++k)
  {
    steps[k] = along[k + 1] - along[k];
  }
  std::vector<double> sizes(n - 1);
  std::transform(steps.begin(), steps.end(), sizes.begin(), [](double s) { return std::abs(s); });
  std::vector<double> sorted = sizes;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  const double tolerance = std::max(0.01, 1e-3 * median);
  for (std::size_t k = 0; k + 1 < n; ++k)
  {
    std::ostringstream where;
    where << slices[k].Where << " and " << slices[k + 1].Where << " (at " << along[k] << " and "
          << along[k + 1] << " mm along the slice normal)";
    if (sizes[k] <= tolerance)
    {
      error = "two slices at one position: " + where.str() +
        "; the series holds several volumes (time points, echoes), which DBSPlan does not read";
      return false;
    }
    if ((steps[k] > 0) != (steps[0] > 0))
    {
      error = "the slices do not step in one direction along the slice normal: " + where.str();
      return false;
    }
  }
  if (median <= tolerance)
  {
    error = "the slice positions do not advance along the slice normal";
    return false;
  }
  deviation = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k)
  {
    deviation = std::max(deviation, std::abs(sizes[k] - median));
    if (std::abs(sizes[k] - median) <= tolerance)
    {
      continue;
    }
    std::ostringstream out;
    const double ratio = sizes[k] / median;
    const double whole = std::round(ratio);
    if (whole >= 2 && std::abs(sizes[k] - whole * median) <= tolerance)
    {
      out << "missing slice(s): " << whole - 1 << " slice(s) missing between " << slices[k].Where
          << " and " << slices[k + 1].Where << " (a step of " << sizes[k] << " mm where the "
          << "series steps " << median << " mm)";
    }
    else
    {
      const auto range = std::minmax_element(sizes.begin(), sizes.end());
      out << "non-uniform slice spacing: steps along the slice normal from " << *range.first
          << " to " << *range.second << " mm (median " << median << " mm; " << slices[k].Where
          << " to " << slices[k + 1].Where << " steps " << sizes[k]
          << " mm); resample it to a uniform grid first";
    }
    error = out.str();
    return false;
  }
  step = steps[0] > 0 ? median : -median;
  return true;
}

// Step 6: the positions lie along the normal through the first (no shear).
bool CheckShear(const std::vector<DICOMSlice>& slices, const Vec& normal, std::string& error)
{
  const Vec& p0 = slices.front().Position;
  for (std::size_t k = 1; k < slices.size(); ++k)
  {
    const Vec d = Sub(slices[k].Position, p0);
    const double a = Dot(d, normal);
    const Vec inPlane = { { d[0] - a * normal[0], d[1] - a * normal[1], d[2] - a * normal[2] } };
    const double offset = Norm(inPlane);
    if (offset > 0.01 + 1e-4 * std::abs(a))
    {
      const double degrees = std::atan2(offset, std::abs(a)) * 180.0 / 3.14159265358979323846;
      std::ostringstream out;
      out << "gantry tilt (sheared stack): " << slices[k].Where << " lies " << offset
          << " mm off the slice normal through " << slices.front().Where << " (a shear of "
          << std::fixed << std::setprecision(1) << degrees
          << " degrees); DBSPlan does not de-shear tilted CT series";
      error = out.str();
      return false;
    }
  }
  return true;
}
} // namespace

//------------------------------------------------------------------------------
bool ComputeDICOMGeometry(const std::vector<DICOMSlice>& slices, double singleSliceThickness,
  DICOMGeometry& geometry, std::string& error)
{
  if (slices.empty())
  {
    error = "the series has no slices";
    return false;
  }
  Vec row, column;
  if (!CheckPresent(slices, error) || !CheckOrientation(slices, row, column, error))
  {
    return false;
  }
  const Vec normal = Cross(row, column);
  double step = singleSliceThickness;
  geometry.MaximumStepDeviation = 0.0;
  if (slices.size() > 1)
  {
    if (!CheckSpacing(slices, normal, step, geometry.MaximumStepDeviation, error) ||
      !CheckShear(slices, normal, error))
    {
      return false;
    }
  }
  else if (!(std::isfinite(step) && step >= 1e-6 && step <= 1e6))
  {
    step = 1.0;
  }
  const double sign = step > 0 ? 1.0 : -1.0;
  const Vec slice = { { sign * normal[0], sign * normal[1], sign * normal[2] } };
  // LPS -> RAS: negate x and y.
  const double flip[3] = { -1.0, -1.0, 1.0 };
  for (int r = 0; r < 3; ++r)
  {
    geometry.Direction[3 * r + 0] = flip[r] * row[r];
    geometry.Direction[3 * r + 1] = flip[r] * column[r];
    geometry.Direction[3 * r + 2] = flip[r] * slice[r];
    geometry.Origin[r] = flip[r] * slices.front().Position[r];
  }
  geometry.Spacing = { { slices.front().PixelSpacing[1], slices.front().PixelSpacing[0],
    std::abs(step) } };
  return true;
}
} // namespace dbs
