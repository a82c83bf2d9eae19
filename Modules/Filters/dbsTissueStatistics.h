// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The tissue statistics of vtkDBSSkullStrip: intensity histograms, Otsu's
// threshold, a three-class Gaussian mixture (two-threshold Otsu refined by
// EM) and the automatic estimate of the ventricle, grey- and white-matter
// intensities of a T1 MRI (Documentation/SkullStrip.md, "Tissue statistics
// from the histogram"). Private to DBS::Filters.
#ifndef dbsTissueStatistics_h
#define dbsTissueStatistics_h

#include <algorithm>
#include <array>
#include <vector>

namespace dbs
{
namespace tissue
{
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
