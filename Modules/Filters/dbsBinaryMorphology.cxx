// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsBinaryMorphology.h"

#include "vtkSMPTools.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace dbs
{
namespace morphology
{

int CubeRadius(double sizeMM, double spacing)
{
  if (!(sizeMM > 0.0) || !(spacing > 0.0))
  {
    return 0;
  }
  // 2r+1 nearest to n = size/spacing, ties up: r = floor(n/2). The small
  // epsilon keeps 2 mm / (2/3 mm) = 2.9999.. from dropping to r = 1 by rounding noise.
  return static_cast<int>(std::floor(sizeMM / spacing / 2.0 + 1e-9));
}

namespace
{
// One 1-D pass along `axis`: every line of the volume along that axis is
// copied out, filtered with a prefix sum, and written back.
void BoxPass(Mask& mask, const int dims[3], int axis, int r, bool dilate)
{
  if (r <= 0)
  {
    return;
  }
  const long long stride[3] = { 1, dims[0], static_cast<long long>(dims[0]) * dims[1] };
  const int n = dims[axis];
  const int a1 = (axis + 1) % 3;
  const int a2 = (axis + 2) % 3;
  const long long lines = static_cast<long long>(dims[a1]) * dims[a2];
  std::uint8_t* data = mask.data();
  vtkSMPTools::For(0, lines, [&](long long begin, long long end) {
    std::vector<int> prefix(n + 1);
    std::vector<std::uint8_t> line(n);
    for (long long l = begin; l < end; ++l)
    {
      const long long u = l % dims[a1];
      const long long v = l / dims[a1];
      std::uint8_t* p = data + u * stride[a1] + v * stride[a2];
      const long long s = stride[axis];
      prefix[0] = 0;
      for (int x = 0; x < n; ++x)
      {
        line[x] = p[x * s];
        prefix[x + 1] = prefix[x] + (line[x] != 0);
      }
      for (int x = 0; x < n; ++x)
      {
        const int lo = std::max(0, x - r);
        const int hi = std::min(n - 1, x + r);
        const int ones = prefix[hi + 1] - prefix[lo];
        // Erosion: the whole window, including the part outside the image
        // (background), must be set.
        p[x * s] = dilate ? (ones > 0) : (ones == 2 * r + 1);
      }
    }
  });
}
} // namespace

void Box(Mask& mask, const int dims[3], const int radius[3], bool dilate)
{
  for (int axis = 0; axis < 3; ++axis)
  {
    BoxPass(mask, dims, axis, radius[axis], dilate);
  }
}

void FillSliceHoles(Mask& mask, const int dims[3], int axis, long long maxHolePixels)
{
  const long long stride[3] = { 1, dims[0], static_cast<long long>(dims[0]) * dims[1] };
  // The slice's own axes: u (columns) is the lower remaining axis, v (rows) the higher.
  const int u = axis == 0 ? 1 : 0;
  const int v = axis == 2 ? 1 : 2;
  const int w = dims[u];
  const int h = dims[v];
  std::uint8_t* data = mask.data();
  vtkSMPTools::For(0, dims[axis], [&](int begin, int end) {
    // One pixel of background around the slice, so one seed reaches all of
    // the outside, and the floodFill mask that OpenCV needs (2 larger again).
    cv::Mat slice(h + 2, w + 2, CV_8UC1);
    for (int c = begin; c < end; ++c)
    {
      slice.setTo(0);
      std::uint8_t* base = data + c * stride[axis];
      bool any = false;
      for (int y = 0; y < h; ++y)
      {
        std::uint8_t* row = slice.ptr<std::uint8_t>(y + 1) + 1;
        const std::uint8_t* src = base + y * stride[v];
        for (int x = 0; x < w; ++x)
        {
          row[x] = src[x * stride[u]] ? 1 : 0;
          any = any || row[x];
        }
      }
      if (!any)
      {
        continue;
      }
      // 4-connected background, the dual of the 8-connected foreground, so a
      // diagonal gap in a ring does not let the outside leak into the hole.
      cv::floodFill(slice, cv::Point(0, 0), cv::Scalar(2), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
      if (maxHolePixels > 0)
      {
        // Holes larger than the limit are given back to the outside (value 2).
        cv::Mat holes = (slice == 0);
        cv::Mat labels, stats, centroids;
        const int count = cv::connectedComponentsWithStats(holes, labels, stats, centroids, 4, CV_32S);
        for (int y = 0; y < slice.rows; ++y)
        {
          std::uint8_t* row = slice.ptr<std::uint8_t>(y);
          const int* label = labels.ptr<int>(y);
          for (int x = 0; x < slice.cols; ++x)
          {
            if (label[x] > 0 && label[x] < count &&
              stats.at<int>(label[x], cv::CC_STAT_AREA) > maxHolePixels)
            {
              row[x] = 2;
            }
          }
        }
      }
      for (int y = 0; y < h; ++y)
      {
        const std::uint8_t* row = slice.ptr<std::uint8_t>(y + 1) + 1;
        std::uint8_t* dst = base + y * stride[v];
        for (int x = 0; x < w; ++x)
        {
          if (row[x] == 0)
          {
            dst[x * stride[u]] = 1;
          }
        }
      }
    }
  });
}

long long Count(const Mask& mask)
{
  return std::count_if(mask.begin(), mask.end(), [](std::uint8_t m) { return m != 0; });
}

} // namespace morphology
} // namespace dbs
