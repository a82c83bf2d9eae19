// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The tissue statistics of vtkDBSSkullStrip: intensity histograms, Otsu's
// threshold, a three-class Gaussian mixture (two-threshold Otsu refined by
// EM) and the automatic estimate of the ventricle, grey- and white-matter
// intensities of a T1 MRI (Documentation/SkullStrip.md, "Tissue statistics
// from the histogram"). Private to DBS::Filters.
#ifndef dbsTissueStatistics_h
#define dbsTissueStatistics_h

#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkType.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <vector>

namespace dbs
{
namespace tissue
{
/// Below this value a voxel is air in a CT in Hounsfield units (air -1000);
/// an MRI, or a CT stored with an offset (air 0), has no such voxel.
constexpr double AirHU = -200.0;
/// The fraction of voxels below AirHU above which an image is a CT in HU.
constexpr double HounsfieldAirFraction = 0.05;

/// What one pass over an image learns about it, for validation.
struct InputScan
{
  double Min = std::numeric_limits<double>::infinity();
  double Max = -std::numeric_limits<double>::infinity();
  long long Finite = 0;
  long long BelowAirHU = 0; // voxels below AirHU: air in a CT, never in an MRI
  int DistinctValues = 0;   // counted up to a cap, integer types only
  bool IntegerType = false;
};

/// Min, max, finite and air voxels of n values (distinct values of an
/// integer image counted up to distinctCap + 1; 0 skips the count).
template <class T>
void ScanInput(const T* data, vtkIdType n, int distinctCap, InputScan& scan)
{
  struct Partial
  {
    double Min = std::numeric_limits<double>::infinity();
    double Max = -std::numeric_limits<double>::infinity();
    long long Finite = 0;
    long long Below = 0;
  };
  vtkSMPThreadLocal<Partial> local;
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    Partial& p = local.Local();
    for (vtkIdType i = begin; i < end; ++i)
    {
      const double v = static_cast<double>(data[i]);
      if (!std::isfinite(v))
      {
        continue;
      }
      ++p.Finite;
      p.Min = std::min(p.Min, v);
      p.Max = std::max(p.Max, v);
      p.Below += (v < AirHU);
    }
  });
  for (const Partial& p : local)
  {
    scan.Min = std::min(scan.Min, p.Min);
    scan.Max = std::max(scan.Max, p.Max);
    scan.Finite += p.Finite;
    scan.BelowAirHU += p.Below;
  }
  scan.IntegerType = std::numeric_limits<T>::is_integer;
  if (scan.IntegerType && distinctCap > 0)
  {
    // Stops as soon as the image has more values than a label image would.
    std::set<T> seen;
    for (vtkIdType i = 0; i < n && static_cast<int>(seen.size()) <= distinctCap; ++i)
    {
      seen.insert(data[i]);
    }
    scan.DistinctValues = static_cast<int>(seen.size());
  }
}

/// Whether a scanned image is a CT in Hounsfield units: more than
/// HounsfieldAirFraction of its finite voxels below AirHU (air). vtkDBSSkullStrip
/// refuses such an image; vtkDBSLeadReconstruction refuses any other.
inline bool LooksLikeHounsfieldCT(const InputScan& scan)
{
  return scan.BelowAirHU > HounsfieldAirFraction * scan.Finite;
}

/// A histogram of Counts.size() bins of equal Width from Lo.
struct Histogram
{
  double Lo = 0.0;
  double Width = 1.0;
  std::vector<double> Counts;
  /// Centre of bin b.
  double Centre(int b) const { return this->Lo + (b + 0.5) * this->Width; }
  /// The bin of v, clamped to the first and last bins.
  int Bin(double v) const
  {
    const int b = static_cast<int>((v - this->Lo) / this->Width);
    return std::clamp(b, 0, static_cast<int>(this->Counts.size()) - 1);
  }
};

/// Otsu's threshold (N. Otsu, IEEE Trans. SMC 9(1):62-66, 1979, eq. 18):
/// the bin edge maximising the between-class variance.
double OtsuThreshold(const Histogram& h);

/// One class of a 1-D Gaussian mixture: weight (fraction), mean, standard deviation.
struct Gaussian
{
  double Weight, Mean, Sigma;
};

/// Three classes of a histogram, by increasing mean: two-threshold Otsu
/// (exhaustive search of the between-class variance, Otsu 1979 eq. 29 for
/// M = 3) as the start, refined by EM for a 1-D Gaussian mixture (Dempster,
/// Laird, Rubin 1977; the usual E-step responsibilities and M-step weighted
/// moments). EM is kept only while every class keeps a weight above 0.5 %;
/// otherwise the Otsu classes' own moments are returned. Sigmas are at
/// least one bin width.
std::array<Gaussian, 3> ThreeClasses(const Histogram& h);

/// What the automatic statistics found (intensities in the image's units).
struct Statistics
{
  double Ventricle = 0, VentricleSigma = 0, Grey = 0, White = 0, WhiteSigma = 0;
  double HeadThreshold = 0;     ///< Otsu threshold of the whole image
  long long CentralVoxels = 0;  ///< finite voxels in the central ellipsoid
};

/// The automatic tissue statistics of a T1 head image of dims[0] x dims[1]
/// x dims[2] voxels (x fastest) whose finite values lie in [lo, hi]: the
/// head is the part above the Otsu threshold of the 1024-bin histogram; its
/// robust bounding box (1st to 99th percentile of the head voxels'
/// coordinates per axis) gives a central ellipsoid with half the box's
/// half-extents; the three classes of the ellipsoid's 256-bin histogram
/// (0.5th to 99.5th percentile) give fluid (darkest) and grey matter; white
/// matter is the smoothed histogram's peak nearest the brightest class, its
/// sigma the half width at half maximum of the peak's upper flank over
/// sqrt(2 ln 2). Returns false (with HeadThreshold and CentralVoxels set as
/// far as they were reached) when there is no head, fewer than 27 central
/// voxels, or a constant central region. Instantiated for every
/// vtkTemplateMacro scalar type.
template <class T>
bool EstimateStatistics(const T* data, const int dims[3], double lo, double hi, Statistics& st);
} // namespace tissue
} // namespace dbs

#endif
