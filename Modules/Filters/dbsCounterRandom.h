// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Counter-based random numbers of the phantoms (vtkDBSHeadPhantomSource,
// vtkDBSPostOpCTSource): the value for a voxel depends only on (seed, stream,
// index), never on thread scheduling or the requested extent. The mixer is
// the splitmix64 finaliser (Steele, Lea, Flood, OOPSLA 2014); normal numbers
// by Box-Muller. Private to DBS::Filters.
#ifndef dbsCounterRandom_h
#define dbsCounterRandom_h

#include <cmath>
#include <cstdint>

namespace dbs
{
namespace random
{
/// The splitmix64 finaliser of x.
inline std::uint64_t Mix(std::uint64_t x)
{
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// 53 random bits in (0, 1): never exactly 0, so log() of it is finite.
inline double Uniform(std::uint64_t key)
{
  return ((Mix(key) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/// Two independent standard normal numbers for (seed, stream, index).
inline void Normals(unsigned int seed, int stream, long long index, double& n1, double& n2)
{
  const std::uint64_t base =
    Mix((static_cast<std::uint64_t>(seed) << 32) ^ static_cast<std::uint64_t>(stream)) ^
    (static_cast<std::uint64_t>(index) * 2);
  const double u1 = Uniform(base);
  const double u2 = Uniform(base + 1);
  const double r = std::sqrt(-2.0 * std::log(u1));
  constexpr double twoPi = 6.283185307179586476925286766559;
  n1 = r * std::cos(twoPi * u2);
  n2 = r * std::sin(twoPi * u2);
}
} // namespace random
} // namespace dbs

#endif
