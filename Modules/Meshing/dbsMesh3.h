// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Private interface between vtkDBSTetraMesher and CGAL Mesh_3. Only
// dbsMesh3.cxx includes CGAL (its templates take minutes to compile), so the
// VTK side of the mesher and its users never see a CGAL header.
#ifndef dbsMesh3_h
#define dbsMesh3_h

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace dbs
{
namespace mesh3
{

/// A segment (local frame) from a point inside a part of the domain to a
/// point beyond it; where the labelling changes along it (the first change
/// from Inside, found by CGAL's bisection) becomes an initial surface vertex.
struct SeedSegment
{
  std::array<double, 3> Inside{};
  std::array<double, 3> Outside{};
};

/// Everything the mesher needs, in the image's local frame: a point's local
/// coordinates are Spacing * (i, j, k) (the extent's indices, no origin, no
/// direction); the caller maps the output points to world mm.
struct Input
{
  int Dimensions[3] = { 0, 0, 0 };
  int ExtentMin[3] = { 0, 0, 0 };
  double Spacing[3] = { 1, 1, 1 };
  /// Labels 0..255, x fastest. 0 is outside the domain.
  const std::uint8_t* Labels = nullptr;

  /// Optional exact labelling (e.g. the analytic leads): for a local point,
  /// the label it overrides the image with, or -1 to keep the image's label.
  /// Called only where the image label is not 0. Must be thread-safe.
  std::function<int(const double local[3])> Override;

  /// Feature curves (local frame) to protect; a closed curve repeats its
  /// first point at the end.
  std::vector<std::vector<std::array<double, 3>>> Features;
  double EdgeSize = 0.0; // protection ball spacing along the features

  /// Initial surface points on every part CGAL's random initial points may
  /// miss (every lead piece, every connected component of the image); a
  /// crossing closer than SeedSpacing (mm) to one already inserted, or in a
  /// protecting ball, is skipped.
  std::vector<SeedSegment> SeedSegments;
  double SeedSpacing = 0.05;

  /// Criteria (mm, degrees), as CGAL's Mesh_criteria_3 names them.
  double FacetAngle = 30.0;
  double FacetSize = 3.0;
  double FacetDistance = 2.0;
  double CellRadiusEdgeRatio = 3.0;
  double CellSize = 4.0;
  /// Per-label size bound (mm; 0 = none): caps the cell size inside the
  /// label, and the facet size (and a fiftieth of it the facet distance) of every
  /// surface patch the label bounds.
  std::array<double, 256> LabelSize{};
  /// Optional size field (mm, local frame; must be thread-safe): caps the
  /// cell size and the facet size at every point, on top of the per-label
  /// sizes (the mesher's size graded to the contact edges). Empty: none.
  std::function<double(const double local[3])> SizeField;

  /// Absolute precision (mm) of the surface points CGAL finds by bisection.
  double ErrorBound = 1e-3;

  bool Lloyd = false, Odt = false, Perturb = true, Exude = true;
  /// Seconds per optimiser; 0 = no limit (deterministic).
  double OptimiserTimeLimit = 0.0;
  unsigned int Seed = 0;
  /// CGAL::Parallel_tag (TBB threads): faster, not reproducible.
  bool Parallel = false;

  /// Called between the stages with a fraction in [0, 1] and the stage name.
  std::function<void(double, const char*)> Progress;
  /// Whether to stop (the filter's AbortExecute): asked between the stages,
  /// and every StopPollSeconds during the refinement from a watcher thread,
  /// which stops CGAL through its stop flag. Must be thread-safe.
  std::function<bool()> Stop;
  double StopPollSeconds = 0.02;
};

struct Output
{
  std::vector<double> Points;          // 3 per point, local frame
  std::vector<std::int64_t> Tetrahedra; // 4 per cell, positively oriented
  std::vector<int> TetrahedronLabels;
  std::vector<std::int64_t> Triangles;  // 3 per boundary/interface facet
  std::vector<int> TriangleLabels;      // 2 per facet: (higher, lower); normal points from the first to the second
  std::string Error;
  /// Input::Stop said stop: no mesh (Error says at which stage).
  bool Aborted = false;
  double RefinementSeconds = 0.0;
  double OptimisationSeconds = 0.0;
  std::size_t SeedPoints = 0; // initial points inserted from the seed segments
};

/// Runs CGAL make_mesh_3 (then the optimisers asked for) on a
/// Labeled_mesh_domain_3 over the image (CGAL's labelled trilinear
/// interpolation, as create_labeled_image_mesh_domain builds it) with the
/// override on top. False (and Output::Error) on failure.
bool Generate(const Input& input, Output& output);

/// True when the module was built with TBB (Input::Parallel works).
bool ParallelAvailable();

#ifdef DBS_MESH3_PARALLEL
/// The CGAL::Parallel_tag instantiation (dbsMesh3Parallel.cxx).
bool GenerateParallel(const Input& input, Output& output);
#endif

}
}

#endif
