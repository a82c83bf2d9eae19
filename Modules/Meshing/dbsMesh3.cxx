// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The only translation unit that includes CGAL (see dbsMesh3.h).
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

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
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
// Sequential: the result depends only on the input and the seed.
using Tr = CGAL::Mesh_triangulation_3<Domain, CGAL::Default, CGAL::Sequential_tag>::type;
using C3t3 =
  CGAL::Mesh_complex_3_in_triangulation_3<Tr, Domain::Corner_index, Domain::Curve_index>;
using Criteria = CGAL::Mesh_criteria_3<Tr>;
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
  double Factor = 1.0; // applied to the per-label size (1/10 for distances)

  double Cap(double value, int label) const
  {
    if (label >= 0 && label < 256 && (*this->Sizes)[label] > 0.0)
    {
      value = std::min(value, this->Factor * (*this->Sizes)[label]);
    }
    return value;
  }

  FT operator()(const Point&, const int dimension, const Index& index) const
  {
    double value = this->Global;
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

Point Bare(const Tr::Vertex_handle& v)
{
  return v->point().point();
}
}

bool Generate(const Input& input, Output& output)
{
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

    LabelSizeField cellSize{ &domain, &input.LabelSize, input.CellSize, 1.0 };
    LabelSizeField facetSize{ &domain, &input.LabelSize, input.FacetSize, 1.0 };
    // A lead (r = 0.635 mm) needs chords of about r / 4 for its volume within
  // 1 %: a sagitta of 1/50 of the label size (6 um at 0.3 mm).
  LabelSizeField facetDistance{ &domain, &input.LabelSize, input.FacetDistance, 0.02 };
    const double edgeSize = input.EdgeSize > 0.0 ? input.EdgeSize : input.FacetSize;
    namespace p = CGAL::parameters;
    const Criteria criteria(p::edge_size = edgeSize, p::facet_angle = input.FacetAngle,
      p::facet_size = facetSize, p::facet_distance = facetDistance,
      p::cell_radius_edge_ratio = input.CellRadiusEdgeRatio, p::cell_size = cellSize);

    // Refinement only; the optimisers run one by one below, so that each is
    // a run-time choice (not a template instantiation) and reports progress.
    const auto start = std::chrono::steady_clock::now();
    C3t3 c3t3 = CGAL::make_mesh_3<C3t3>(domain, criteria, p::no_perturb(), p::no_exude(),
      p::no_lloyd(), p::no_odt());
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
    if (input.Odt)
    {
      CGAL::odt_optimize_mesh_3(c3t3, domain, p::time_limit = limit);
    }
    Report(input, 0.7, "odt");
    if (input.Perturb)
    {
      CGAL::perturb_mesh_3(c3t3, domain, p::time_limit = limit);
    }
    Report(input, 0.8, "perturb");
    if (input.Exude)
    {
      CGAL::exude_mesh_3(c3t3, p::time_limit = limit);
    }
    output.OptimisationSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - refined).count();
    Report(input, 0.9, "exude");

    // Export: vertices in first-use order, cells positively oriented.
    std::unordered_map<Tr::Vertex_handle, std::int64_t> ids;
    auto id = [&](const Tr::Vertex_handle& v) {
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
      Tr::Vertex_handle v[4] = { c->vertex(0), c->vertex(1), c->vertex(2), c->vertex(3) };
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
    auto cellLabel = [&](const Tr::Cell_handle& c) {
      return c3t3.is_in_complex(c) ? static_cast<int>(c3t3.subdomain_index(c)) : 0;
    };
    for (auto f = c3t3.facets_in_complex_begin(); f != c3t3.facets_in_complex_end(); ++f)
    {
      Tr::Cell_handle c = f->first;
      int i = f->second;
      Tr::Cell_handle m = c->neighbor(i);
      int a = cellLabel(c), b = cellLabel(m);
      if (a < b)
      {
        // Seen from the higher label's cell.
        const int j = m->index(c);
        c = m;
        i = j;
        std::swap(a, b);
      }
      Tr::Vertex_handle v[3];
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
