// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The lead solid as the voxelizer and the mesher both test it: a cylinder
// of radius r from the tip-sphere centre P1 along the unit axis, closed by
// the hemispherical tip around P1 (the design thesis's shaft test
// U in [0, 1], distance to the axis <= r, written with t = U |P2 - P1|).
#ifndef dbsLeadCapsule_h
#define dbsLeadCapsule_h

#include <glm/glm.hpp> // For glm::dvec3

namespace dbs
{
inline bool InsideLeadCapsule(const glm::dvec3& p, const glm::dvec3& p1, const glm::dvec3& axis,
  double shaftLength, double radius)
{
  const glm::dvec3 d = p - p1;
  const double t = glm::dot(d, axis);
  if (t < 0.0)
  {
    return glm::dot(d, d) <= radius * radius;
  }
  if (t > shaftLength)
  {
    return false;
  }
  const glm::dvec3 radial = d - t * axis;
  return glm::dot(radial, radial) <= radius * radius;
}
} // namespace dbs

#endif
