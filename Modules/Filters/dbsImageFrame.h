// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Voxel <-> world map of a vtkImageData (world = Origin + D (Spacing o ijk),
// Documentation/Architecture.md "World coordinates") and trilinear sampling,
// shared by vtkDBSPostOpCTSource and vtkDBSLeadReconstruction. Private to
// DBS::Filters.
#ifndef dbsImageFrame_h
#define dbsImageFrame_h

#include "vtkImageData.h"
#include "vtkMatrix3x3.h"

#include <glm/glm.hpp>

#include <cmath>
#include <vector>

namespace dbs
{
/// The geometry of an image: extent, origin, spacing and direction matrix.
struct ImageFrame
{
  double Origin[3] = { 0.0, 0.0, 0.0 };
  double Spacing[3] = { 1.0, 1.0, 1.0 };
  int Extent[6] = { 0, 0, 0, 0, 0, 0 };
  glm::dmat3 D{ 1.0 }; // columns: the image axes in world

  explicit ImageFrame(vtkImageData* image)
  {
    image->GetOrigin(this->Origin);
    image->GetSpacing(this->Spacing);
    image->GetExtent(this->Extent);
    vtkMatrix3x3* dir = image->GetDirectionMatrix();
    for (int r = 0; r < 3; ++r)
    {
      for (int c = 0; c < 3; ++c)
      {
        this->D[c][r] = dir->GetElement(r, c);
      }
    }
  }
  /// World point of a (continuous) index.
  glm::dvec3 World(double i, double j, double k) const
  {
    return glm::dvec3(this->Origin[0], this->Origin[1], this->Origin[2]) +
      this->D * glm::dvec3(i * this->Spacing[0], j * this->Spacing[1], k * this->Spacing[2]);
  }
  /// Continuous index of a world point.
  glm::dvec3 Index(const glm::dvec3& p) const
  {
    const glm::dvec3 q =
      glm::transpose(this->D) * (p - glm::dvec3(this->Origin[0], this->Origin[1], this->Origin[2]));
    return glm::dvec3(q.x / this->Spacing[0], q.y / this->Spacing[1], q.z / this->Spacing[2]);
  }
  int Size(int axis) const { return this->Extent[2 * axis + 1] - this->Extent[2 * axis] + 1; }
  /// Offset of voxel (i, j, k) in the scalar array.
  vtkIdType Offset(int i, int j, int k) const
  {
    return (i - this->Extent[0]) +
      static_cast<vtkIdType>(this->Size(0)) *
      ((j - this->Extent[2]) + static_cast<vtkIdType>(this->Size(1)) * (k - this->Extent[4]));
  }
  /// Whether a voxel lies on the extent's boundary.
  bool OnBorder(int i, int j, int k) const
  {
    return i == this->Extent[0] || i == this->Extent[1] || j == this->Extent[2] ||
      j == this->Extent[3] || k == this->Extent[4] || k == this->Extent[5];
  }
};

/// Trilinear sampling of a float copy of an image; `outside` beyond it.
struct ImageSampler
{
  const ImageFrame& Frame;
  const std::vector<float>& Values;
  double Outside;

  double operator()(const glm::dvec3& world) const
  {
    const glm::dvec3 x = this->Frame.Index(world);
    const int i0 = static_cast<int>(std::floor(x.x)), j0 = static_cast<int>(std::floor(x.y)),
              k0 = static_cast<int>(std::floor(x.z));
    const int* e = this->Frame.Extent;
    if (i0 < e[0] || j0 < e[2] || k0 < e[4] || i0 + 1 > e[1] || j0 + 1 > e[3] || k0 + 1 > e[5])
    {
      return this->Outside;
    }
    const double fx = x.x - i0, fy = x.y - j0, fz = x.z - k0;
    const vtkIdType o = this->Frame.Offset(i0, j0, k0);
    const vtkIdType sx = 1, sy = this->Frame.Size(0),
                    sz = static_cast<vtkIdType>(this->Frame.Size(0)) * this->Frame.Size(1);
    auto v = [&](vtkIdType d) { return static_cast<double>(this->Values[o + d]); };
    const double c00 = v(0) + fx * (v(sx) - v(0));
    const double c10 = v(sy) + fx * (v(sy + sx) - v(sy));
    const double c01 = v(sz) + fx * (v(sz + sx) - v(sz));
    const double c11 = v(sz + sy) + fx * (v(sz + sy + sx) - v(sz + sy));
    const double c0 = c00 + fy * (c10 - c00);
    const double c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }
};
} // namespace dbs

#endif
