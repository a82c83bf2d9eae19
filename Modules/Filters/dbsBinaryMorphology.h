// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Binary morphology on a dense 0/1 voxel buffer (x fastest, then y, then z),
// the pieces of vtkDBSSkullStrip that are not single VTK filters. Private to
// DBS::Filters.
#ifndef dbsBinaryMorphology_h
#define dbsBinaryMorphology_h

#include <cstdint>
#include <vector>

namespace dbs
{
namespace morphology
{
using Mask = std::vector<std::uint8_t>;

/// Voxel radius along an axis for a cube edge of `sizeMM` on an axis of
/// `spacing` mm: the nearest odd voxel count 2r+1 to sizeMM/spacing, ties
/// rounded up (a 2 mm edge is 1 voxel at 2 mm, 3 voxels at 1 mm and 0.66 mm).
int CubeRadius(double sizeMM, double spacing);

/// Erosion (dilate = false) or dilation by the box of half-widths radius[3]
/// (chessboard ball, 26-connected element), as three 1-D passes. Each pass
/// counts the set voxels of a sliding window from a running prefix sum, so
/// the cost is O(1) per voxel and pass whatever the radius. Voxels outside
/// the image count as background: an object touching the border erodes from
/// there too.
void Box(Mask& mask, const int dims[3], const int radius[3], bool dilate);

/// Fills the holes of every 2-D slice normal to `axis` (0, 1, 2): background
/// not 4-connected to the slice border becomes foreground (OpenCV floodFill
/// from a one-pixel frame around the slice). With maxHolePixels > 0 only
/// holes (4-connected) of at most that many pixels are filled.
void FillSliceHoles(Mask& mask, const int dims[3], int axis, long long maxHolePixels = 0);

/// Number of set voxels.
long long Count(const Mask& mask);
} // namespace morphology
} // namespace dbs

#endif
