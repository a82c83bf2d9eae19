// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The centre line of a lead's CT artefact: a smooth curve tabulated by arc
// length, its least-squares polynomial fit, and the image statistics taken
// on planes normal to it. Private to DBS::Filters (vtkDBSLeadReconstruction).
#ifndef dbsLeadCentreLine_h
#define dbsLeadCentreLine_h

#include "dbsImageFrame.h"

#include <glm/glm.hpp>

#include <vector>

namespace dbs
{
/// A smooth centre line as a table of points every `Step` mm of arc length,
/// continued straight along its end tangents beyond both ends (so that the
/// profile can be sampled past the artefact's tip).
struct CentreLine
{
  static constexpr double Step = 0.05; ///< mm of arc length between table points

  std::vector<glm::dvec3> P;

  double Length() const { return (this->P.size() - 1) * Step; }
  /// The point at arc length s (mm from the first table point; any s).
  glm::dvec3 Point(double s) const;
  /// The unit tangent at s, as the chord over 1 mm (smooths the table's kinks).
  glm::dvec3 Tangent(double s) const;
};

/// Least-squares polynomial of `degree` (lowered to n/4 for few points)
/// through the points q_j at parameters u_j (ascending), tabulated by arc
/// length from u_front to u_back. The parameter is scaled to [-1, 1] and the
/// fit solved by column-pivoting QR of the Vandermonde matrix (Eigen), which
/// stays accurate where the normal equations lose digits at degree 5-6. False
/// when the fit is rank deficient or the curve is shorter than 2 mm (the end
/// tangents need 1 mm at each end).
bool FitPolynomialCentreLine(
  const std::vector<double>& u, const std::vector<glm::dvec3>& q, int degree, CentreLine& line);

/// Two unit vectors normal to the unit vector `t` (a right-handed frame).
void NormalPlane(const glm::dvec3& t, glm::dvec3& u, glm::dvec3& v);

/// The mean of the image over a disk of `radius` mm normal to the line at s
/// (its centre and 6 points on its rim).
double DiskMean(const ImageSampler& sample, const CentreLine& line, double s, double radius);

/// The median of the image on a ring of `radius` mm normal to the line at s
/// (16 points).
double RingMedian(const ImageSampler& sample, const CentreLine& line, double s, double radius);
}

#endif
