// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsMetalComponents.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

namespace dbs
{
std::vector<MetalComponent> LabelMetalComponents(
  const ImageFrame& f, const std::vector<float>& v, double t, double gap)
{
  const int nx = f.Size(0), ny = f.Size(1), nz = f.Size(2);
  std::vector<vtkIdType> metal;
  for (vtkIdType id = 0; id < static_cast<vtkIdType>(v.size()); ++id)
  {
    if (v[id] >= t)
    {
      metal.push_back(id);
    }
  }
  // Neighbour offsets (in voxels) within the gap, by the image's spacing.
  const int r[3] = { std::max(1, static_cast<int>(gap / f.Spacing[0])),
    std::max(1, static_cast<int>(gap / f.Spacing[1])),
    std::max(1, static_cast<int>(gap / f.Spacing[2])) };
  std::vector<std::array<int, 3>> offsets;
  for (int dk = -r[2]; dk <= r[2]; ++dk)
  {
    for (int dj = -r[1]; dj <= r[1]; ++dj)
    {
      for (int di = -r[0]; di <= r[0]; ++di)
      {
        const double x = di * f.Spacing[0], y = dj * f.Spacing[1], z = dk * f.Spacing[2];
        const bool adjacent = std::abs(di) <= 1 && std::abs(dj) <= 1 && std::abs(dk) <= 1;
        if ((di || dj || dk) && (adjacent || x * x + y * y + z * z <= gap * gap))
        {
          offsets.push_back({ di, dj, dk });
        }
      }
    }
  }
  std::unordered_map<vtkIdType, int> label;
  label.reserve(metal.size() * 2);
  for (vtkIdType id : metal)
  {
    label[id] = 0;
  }
  std::vector<MetalComponent> out;
  std::vector<vtkIdType> stack;
  for (vtkIdType seed : metal)
  {
    if (label[seed])
    {
      continue;
    }
    MetalComponent c;
    const int name = static_cast<int>(out.size()) + 1;
    label[seed] = name;
    stack.assign(1, seed);
    while (!stack.empty())
    {
      const vtkIdType id = stack.back();
      stack.pop_back();
      c.Voxels.push_back(id);
      const int i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny),
                k = static_cast<int>(id / (static_cast<vtkIdType>(nx) * ny));
      for (const auto& d : offsets)
      {
        const int a = i + d[0], b = j + d[1], cc = k + d[2];
        if (a < 0 || b < 0 || cc < 0 || a >= nx || b >= ny || cc >= nz)
        {
          continue;
        }
        const vtkIdType o = a + static_cast<vtkIdType>(nx) * (b + static_cast<vtkIdType>(ny) * cc);
        auto it = label.find(o);
        if (it != label.end() && !it->second)
        {
          it->second = name;
          stack.push_back(o);
        }
      }
    }
    out.push_back(std::move(c));
  }
  return out;
}
}
