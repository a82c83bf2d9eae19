// DBSPlan — BSD 3-Clause licence, see LICENSE.
// CGAL Mesh_3 behind dbsMesh3.h, as a template over CGAL's concurrency tag.
// Included by exactly two translation units: dbsMesh3.cxx instantiates it
// with CGAL::Sequential_tag, dbsMesh3Parallel.cxx (built only when TBB is
// found) with CGAL::Parallel_tag. Each instantiation of Mesh_3 costs about
// a gigabyte of compiler memory, so they live in separate files.
#ifndef dbsMesh3Generate_h
#define dbsMesh3Generate_h

#include "dbsMesh3.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Image_3.h>
#include <CGAL/Labeled_mesh_domain_3.h>
#include <CGAL/Mesh_3/Image_to_labeled_function_wrapper.h>
#include <CGAL/Mesh_complex_3_in_triangulation_3.h>
#include <CGAL/Mesh_criteria_3.h>
#include <CGAL/Mesh_domain_with_polyline_features_3.h>
#include <CGAL/Mesh_triangulation_3.h>
#include <CGAL/make_mesh_3.h>
#include <CGAL/refine_mesh_3.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <thread>
#include <unordered_map>

namespace dbs
{
namespace mesh3
{
namespace
{
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using ImageDomain = CGAL::Labeled_mesh_domain_3<K>;
using Domain = CGAL::Mesh_domain_with_polyline_features_3<ImageDomain>;
using Point = K::Point_3;

/// A size bound that is the global criterion, capped by the per-label sizes
/// of the subdomain (cells) or of both sides of the surface patch (facets).
struct LabelSizeField
{
  using FT = K::FT;
  using Index = Domain::Index;

  const Domain* MeshDomain = nullptr;
  const std::array<double, 256>* Sizes = nullptr;
  double Global = 0.0;
  double Factor = 1.0; // applied to the per-label size (0.02, i.e. 1/50, for the facet distance)
  /// The graded size field (Input::SizeField), or null (the facet distance takes none).
  const std::function<double(const double*)>* Field = nullptr;

  double Cap(double value, int label) const
  {
    if (label >= 0 && label < 256 && (*this->Sizes)[label] > 0.0)
    {
      value = std::min(value, this->Factor * (*this->Sizes)[label]);
    }
    return value;
  }

  FT operator()(const Point& point, const int dimension, const Index& index) const
  {
    double value = this->Global;
    if (this->Field && *this->Field && dimension >= 2)
    {
      const double q[3] = { point.x(), point.y(), point.z() };
      value = std::min(value, (*this->Field)(q));
    }
    if (dimension == 3)
    {
      value = this->Cap(value, this->MeshDomain->subdomain_index(index));
    }
    else if (dimension == 2)
    {
      const auto patch = this->MeshDomain->surface_patch_index(index);
      value = this->Cap(this->Cap(value, patch.first), patch.second);
    }
    return value;
  }
};

void Report(const Input& input, double fraction, const char* stage)
{
  if (input.Progress)
  {
    input.Progress(fraction, stage);
  }
}

/// While alive, asks Input::Stop every StopPollSeconds from its own thread
/// and raises the flag CGAL's refinement checks between its steps.
class StopWatcher
{
public:
  explicit StopWatcher(const Input& input)
  {
    if (!input.Stop)
    {
      return;
    }
    const auto poll = std::chrono::duration<double>(std::max(1e-3, input.StopPollSeconds));
    this->Thread = std::thread([this, &input, poll] {
      while (!this->Done.load())
      {
        if (input.Stop())
        {
          this->Flag.store(true);
          return;
        }
        std::this_thread::sleep_for(poll);
      }
    });
  }
  ~StopWatcher()
  {
    this->Done.store(true);
    if (this->Thread.joinable())
    {
      this->Thread.join();
    }
  }
  StopWatcher(const StopWatcher&) = delete;
  StopWatcher& operator=(const StopWatcher&) = delete;

  std::atomic<bool> Flag{ false };

private:
  std::atomic<bool> Done{ false };
  std::thread Thread;
};

/// True (and the output marked aborted) when Input::Stop says stop.
bool Stopped(const Input& input, Output& output, const char* stage)
{
  if (input.Stop && input.Stop())
  {
    output.Aborted = true;
    output.Error = std::string("aborted (AbortExecute) at stage '") + stage + "'";
    return true;
  }
  return false;
}

template <class VertexHandle>
Point Bare(const VertexHandle& v)
{
  return v->point().point();
}

/// Inserts the surface crossing of every seed segment as an initial vertex
/// (dimension 2, its surface patch), unless it lies in a protecting ball of
/// the features or within `spacing` of a seed already inserted. CGAL's own
/// initial points (random rays from the box centre) miss components much
/// smaller than the box, e.g. the 1.6 mm^3 tip insulation below a lead's
/// first contact; a component without a vertex on its surface is never
/// seen by the refinement and is meshed as its surroundings.
template <class C3t3>
std::size_t InsertSeeds(
  C3t3& c3t3, const Domain& domain, const std::function<int(const Point&)>& label, const Input& input)
{
  using Tr = typename C3t3::Triangulation;
  auto& tr = c3t3.triangulation();
  // The protecting balls (weighted vertices) placed on the features.
  std::vector<std::pair<Point, double>> balls;
  for (auto v = tr.finite_vertices_begin(); v != tr.finite_vertices_end(); ++v)
  {
    const double w = CGAL::to_double(v->point().weight());
    if (w > 0.0)
    {
      balls.emplace_back(Bare(v), w);
    }
  }
  const double spacing = std::max(input.SeedSpacing, 1e-9);
  std::unordered_map<std::int64_t, std::vector<Point>> grid;
  auto key = [spacing](const Point& p, int dx, int dy, int dz) {
    const std::int64_t i = static_cast<std::int64_t>(std::floor(p.x() / spacing)) + dx;
    const std::int64_t j = static_cast<std::int64_t>(std::floor(p.y() / spacing)) + dy;
    const std::int64_t k = static_cast<std::int64_t>(std::floor(p.z() / spacing)) + dz;
    return (i * 73856093) ^ (j * 19349663) ^ (k * 83492791);
  };
  auto crowded = [&](const Point& p) {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
        {
          auto it = grid.find(key(p, dx, dy, dz));
          if (it == grid.end())
          {
            continue;
          }
          for (const Point& q : it->second)
          {
            if (CGAL::squared_distance(p, q) < spacing * spacing)
            {
              return true;
            }
          }
        }
    return false;
  };
  const auto intersect = domain.construct_intersection_object();
  const auto weighted = tr.geom_traits().construct_weighted_point_3_object();
  std::size_t inserted = 0;
  for (const SeedSegment& seed : input.SeedSegments)
  {
    const Point a(seed.Inside[0], seed.Inside[1], seed.Inside[2]);
    const Point b(seed.Outside[0], seed.Outside[1], seed.Outside[2]);
    // Both ends in the same label (or both outside): no crossing to seed.
    const int la = label(a), lb = label(b);
    if (la == lb || (la == 0 && lb == 0))
    {
      continue;
    }
    const auto hit = intersect(typename K::Segment_3(a, b));
    if (std::get<2>(hit) == 0)
    {
      continue;
    }
    const Point p = std::get<0>(hit);
    bool inBall = false;
    for (const auto& ball : balls)
    {
      inBall = inBall || CGAL::squared_distance(p, ball.first) <= ball.second;
    }
    if (inBall || crowded(p))
    {
      continue;
    }
    const typename Tr::Vertex_handle v = tr.insert(weighted(p));
    if (v == typename Tr::Vertex_handle())
    {
      continue; // hidden by a weighted vertex
    }
    c3t3.set_dimension(v, 2);
    c3t3.set_index(v, std::get<1>(hit));
    grid[key(p, 0, 0, 0)].push_back(p);
    ++inserted;
  }
  return inserted;
}
}

template <class ConcurrencyTag>
bool GenerateWith(const Input& input, Output& output)
{
  using Tr = typename CGAL::Mesh_triangulation_3<Domain, CGAL::Default, ConcurrencyTag>::type;
  using C3t3 =
    CGAL::Mesh_complex_3_in_triangulation_3<Tr, Domain::Corner_index, Domain::Curve_index>;
  using Criteria = CGAL::Mesh_criteria_3<Tr>;

  output = Output();
  const std::size_t n = static_cast<std::size_t>(input.Dimensions[0]) * input.Dimensions[1] *
    input.Dimensions[2];
  try
  {
    // The image as CGAL's Image_3 (it owns a copy; translation = the
    // extent's first voxel in the local frame).
    _image* raw = _createImage(input.Dimensions[0], input.Dimensions[1], input.Dimensions[2], 1,
      input.Spacing[0], input.Spacing[1], input.Spacing[2], 1, WK_FIXED, SGN_UNSIGNED);
    if (!raw)
    {
      output.Error = "cannot allocate the CGAL image";
      return false;
    }
    std::memcpy(raw->data, input.Labels, n);
    raw->tx = static_cast<float>(input.ExtentMin[0] * input.Spacing[0]);
    raw->ty = static_cast<float>(input.ExtentMin[1] * input.Spacing[1]);
    raw->tz = static_cast<float>(input.ExtentMin[2] * input.Spacing[2]);
    CGAL::Image_3 image(raw);

    // What create_labeled_image_mesh_domain builds (labelled trilinear
    // interpolation: the label whose indicator interpolates highest), with
    // the exact override on top.
    CGAL::Mesh_3::Image_to_labeled_function_wrapper<unsigned char, int, int> imageLabel(image);
    const auto& override = input.Override;
    const std::function<int(const Point&)> label = [imageLabel, &override](const Point& p) -> int {
      const int l = imageLabel(p);
      if (l != 0 && override)
      {
        const double q[3] = { p.x(), p.y(), p.z() };
        const int o = override(q);
        if (o >= 0)
        {
          return o;
        }
      }
      return l;
    };

    double lo[3], hi[3], diagonal2 = 0.0;
    for (int a = 0; a < 3; ++a)
    {
      lo[a] = (input.ExtentMin[a] - 1.0) * input.Spacing[a];
      hi[a] = (input.ExtentMin[a] + input.Dimensions[a]) * input.Spacing[a];
      diagonal2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    const CGAL::Bbox_3 box(lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    // CGAL's bound is relative to the box diagonal; its default (1e-3) would
    // place surface points 0.2 mm off on a head-sized box, a third of a lead
    // radius. An absolute bound (1 um by default) costs a few more bisection
    // steps.
    const double relativeError = input.ErrorBound / std::sqrt(diagonal2);

    CGAL::get_default_random() = CGAL::Random(input.Seed);
    CGAL::Random random(input.Seed);
    const std::function<bool(int)> null = [](int l) { return l == 0; };
    Domain domain(label, box, K::FT(relativeError), null, &random);

    if (!input.Features.empty())
    {
      std::vector<std::vector<Point>> curves;
      for (const auto& curve : input.Features)
      {
        std::vector<Point> points;
        for (const auto& p : curve)
        {
          points.emplace_back(p[0], p[1], p[2]);
        }
        curves.push_back(std::move(points));
      }
      domain.add_features(curves.begin(), curves.end());
    }
    Report(input, 0.05, "domain");

    LabelSizeField cellSize{ &domain, &input.LabelSize, input.CellSize, 1.0, &input.SizeField };
    LabelSizeField facetSize{ &domain, &input.LabelSize, input.FacetSize, 1.0, &input.SizeField };
    // A lead (r = 0.635 mm) needs chords of about r / 4 for its volume within
    // 1 %: a sagitta of 1/50 of the label size (6 um at 0.3 mm).
    LabelSizeField facetDistance{ &domain, &input.LabelSize, input.FacetDistance, 0.02 };
    const double edgeSize = input.EdgeSize > 0.0 ? input.EdgeSize : input.FacetSize;
    namespace p = CGAL::parameters;
    const Criteria criteria(p::edge_size = edgeSize, p::facet_angle = input.FacetAngle,
      p::facet_size = facetSize, p::facet_distance = facetDistance,
      p::cell_radius_edge_ratio = input.CellRadiusEdgeRatio, p::cell_size = cellSize);

    // Initial points, as make_mesh_3 places them (protecting balls on the
    // features, then CGAL's random surface points when there are no
    // features), plus one surface point per seed segment: every lead part
    // and every connected component of the image (see InsertSeeds).
    const auto start = std::chrono::steady_clock::now();
    C3t3 c3t3;
    if (!input.Features.empty())
    {
      CGAL::Mesh_3::internal::init_c3t3_with_features(c3t3, domain, criteria);
    }
    output.SeedPoints = InsertSeeds(c3t3, domain, label, input);
    if (input.Features.empty() || c3t3.triangulation().dimension() != 3)
    {
      CGAL::Mesh_3::internal::init_c3t3(c3t3, domain, criteria, -1);
    }
    Report(input, 0.1, "initial points");
    if (Stopped(input, output, "initial points"))
    {
      return false;
    }
    // Refinement only; the optimisers run one by one below, so that each is
    // a run-time choice (not a template instantiation) and reports progress.
    // A watcher stops it through CGAL's stop flag when Input::Stop says so.
    {
      StopWatcher watcher(input);
      CGAL::refine_mesh_3(c3t3, domain, criteria, p::no_perturb(), p::no_exude(), p::no_lloyd(),
        p::no_odt(), p::no_reset_c3t3(),
        p::mesh_3_options(p::pointer_to_stop_atomic_boolean = &watcher.Flag));
      if (watcher.Flag.load())
      {
        output.Aborted = true;
        output.Error = "aborted (AbortExecute) during the refinement";
        return false;
      }
    }
    const auto refined = std::chrono::steady_clock::now();
    output.RefinementSeconds = std::chrono::duration<double>(refined - start).count();
    Report(input, 0.6, "refinement");
    // 0: no limit. (make_mesh_3 would stop each optimiser after the
    // refinement's time, which makes the mesh depend on the machine's speed.)
    const double limit = input.OptimiserTimeLimit;
    if (input.Lloyd)
    {
      CGAL::lloyd_optimize_mesh_3(c3t3, domain, p::time_limit = limit);
    }
    Report(input, 0.65, "lloyd");
    if (Stopped(input, output, "lloyd"))
    {
      return false;
    }
    if (input.Odt)
    {
      CGAL::odt_optimize_mesh_3(c3t3, domain, p::time_limit = limit);
    }
    Report(input, 0.7, "odt");
    if (Stopped(input, output, "odt"))
    {
      return false;
    }
    if (input.Perturb)
    {
      CGAL::perturb_mesh_3(c3t3, domain, p::time_limit = limit);
    }
    Report(input, 0.8, "perturb");
    if (Stopped(input, output, "perturb"))
    {
      return false;
    }
    if (input.Exude)
    {
      CGAL::exude_mesh_3(c3t3, p::time_limit = limit);
    }
    output.OptimisationSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - refined).count();
    Report(input, 0.9, "exude");
    if (Stopped(input, output, "exude"))
    {
      return false;
    }

    // Export: vertices in first-use order, cells positively oriented.
    std::unordered_map<typename Tr::Vertex_handle, std::int64_t> ids;
    auto id = [&](const typename Tr::Vertex_handle& v) {
      auto it = ids.find(v);
      if (it != ids.end())
      {
        return it->second;
      }
      const std::int64_t next = static_cast<std::int64_t>(ids.size());
      ids.emplace(v, next);
      const Point q = Bare(v);
      output.Points.insert(output.Points.end(), { q.x(), q.y(), q.z() });
      return next;
    };
    output.Tetrahedra.reserve(4 * c3t3.number_of_cells_in_complex());
    for (auto c = c3t3.cells_in_complex_begin(); c != c3t3.cells_in_complex_end(); ++c)
    {
      typename Tr::Vertex_handle v[4] = { c->vertex(0), c->vertex(1), c->vertex(2), c->vertex(3) };
      if (CGAL::orientation(Bare(v[0]), Bare(v[1]), Bare(v[2]), Bare(v[3])) == CGAL::NEGATIVE)
      {
        std::swap(v[2], v[3]);
      }
      for (const auto& vertex : v)
      {
        output.Tetrahedra.push_back(id(vertex));
      }
      output.TetrahedronLabels.push_back(static_cast<int>(c3t3.subdomain_index(c)));
    }
    auto cellLabel = [&](const typename Tr::Cell_handle& c) {
      return c3t3.is_in_complex(c) ? static_cast<int>(c3t3.subdomain_index(c)) : 0;
    };
    for (auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    {
      typename Tr::Cell_handle c = f->first;
      int i = f->second;
      typename Tr::Cell_handle m = c->neighbor(i);
      int a = cellLabel(c), b = cellLabel(m);
      if (a < b)
      {
        // Seen from the higher label's cell.
        const int j = m->index(c);
        c = m;
        i = j;
        std::swap(a, b);
      }
      typename Tr::Vertex_handle v[3];
      for (int k = 0, t = 0; k < 4; ++k)
      {
        if (k != i)
        {
          v[t++] = c->vertex(k);
        }
      }
      // Normal away from the first label: the opposite vertex is behind it.
      if (CGAL::orientation(Bare(v[0]), Bare(v[1]), Bare(v[2]), Bare(c->vertex(i))) ==
        CGAL::POSITIVE)
      {
        std::swap(v[1], v[2]);
      }
      for (const auto& vertex : v)
      {
        output.Triangles.push_back(id(vertex));
      }
      output.TriangleLabels.insert(output.TriangleLabels.end(), { a, b });
    }
    Report(input, 1.0, "export");
  }
  catch (const std::exception& e)
  {
    output.Error = std::string("CGAL failed: ") + e.what();
    return false;
  }
  return true;
}

}
}

#endif
