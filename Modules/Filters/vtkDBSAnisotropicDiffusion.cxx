// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSAnisotropicDiffusion.h"

#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

vtkStandardNewMacro(vtkDBSAnisotropicDiffusion);

namespace
{
// One stencil direction; the stencil uses it both ways (+d and -d).
struct Edge
{
  int Step[3];           // index offset
  double Weight;         // w, 1/mm^2
  double InverseLength; // 1 / |d| in 1/mm, for the edge gradient
};

// The weights that make sum_j w_ij (u_j - u_i) a consistent Laplacian for
// the spacing h (Documentation/Preprocessing.md, "Stencils").
std::vector<Edge> BuildStencil(int neighbourhood, const double h[3])
{
  std::vector<Edge> edges;
  auto add = [&edges, h](int dx, int dy, int dz, double weight) {
    const double l2 = dx * dx * h[0] * h[0] + dy * dy * h[1] * h[1] + dz * dz * h[2] * h[2];
    edges.push_back(Edge{ { dx, dy, dz }, weight, 1.0 / std::sqrt(l2) });
  };
  const double h2[3] = { h[0] * h[0], h[1] * h[1], h[2] * h[2] };
  switch (neighbourhood)
  {
    case 4:
      add(1, 0, 0, 1.0 / h2[0]);
      add(0, 1, 0, 1.0 / h2[1]);
      break;
    case 6:
      add(1, 0, 0, 1.0 / h2[0]);
      add(0, 1, 0, 1.0 / h2[1]);
      add(0, 0, 1, 1.0 / h2[2]);
      break;
    case 8:
    {
      const double beta = 1.0 / (6.0 * std::max(h2[0], h2[1]));
      add(1, 0, 0, 1.0 / h2[0] - 2.0 * beta);
      add(0, 1, 0, 1.0 / h2[1] - 2.0 * beta);
      add(1, 1, 0, beta);
      add(1, -1, 0, beta);
      break;
    }
    case 26:
    {
      // Planes xy, xz, yz: face-diagonal weight per plane.
      const double bxy = 1.0 / (10.0 * std::max(h2[0], h2[1]));
      const double bxz = 1.0 / (10.0 * std::max(h2[0], h2[2]));
      const double byz = 1.0 / (10.0 * std::max(h2[1], h2[2]));
      const double delta = 1.0 / (30.0 * std::max({ h2[0], h2[1], h2[2] }));
      add(1, 0, 0, 1.0 / h2[0] - 2.0 * (bxy + bxz) - 4.0 * delta);
      add(0, 1, 0, 1.0 / h2[1] - 2.0 * (bxy + byz) - 4.0 * delta);
      add(0, 0, 1, 1.0 / h2[2] - 2.0 * (bxz + byz) - 4.0 * delta);
      add(1, 1, 0, bxy);
      add(1, -1, 0, bxy);
      add(1, 0, 1, bxz);
      add(1, 0, -1, bxz);
      add(0, 1, 1, byz);
      add(0, 1, -1, byz);
      add(1, 1, 1, delta);
      add(1, 1, -1, delta);
      add(1, -1, 1, delta);
      add(1, -1, -1, delta);
      break;
    }
    default:
      break;
  }
  return edges;
}

struct Grid
{
  int N[3];
  vtkIdType Count() const { return static_cast<vtkIdType>(N[0]) * N[1] * N[2]; }
  bool Inside(int i, int j, int k) const
  {
    return i >= 0 && j >= 0 && k >= 0 && i < N[0] && j < N[1] && k < N[2];
  }
  vtkIdType Index(int i, int j, int k) const
  {
    return i + static_cast<vtkIdType>(N[0]) * (j + static_cast<vtkIdType>(N[1]) * k);
  }
};

// c for the edge difference d, with gradientScale = 1 / (edge length * K).
// s = d * scale is formed before squaring, so huge differences saturate c to
// 0 instead of overflowing d^2.
template <class T>
inline T Conductance(T d, T gradientScale, bool exponential)
{
  const T s = d * gradientScale;
  const T s2 = s * s;
  return exponential ? std::exp(-s2) : T(1) / (T(1) + s2);
}

// exp(x) for x <= 0 in float, branch-free so that loops using it vectorise:
// Cody-Waite range reduction to r in [-ln2/2, ln2/2], a degree-6 Taylor
// polynomial, and 2^n assembled in the exponent bits. Relative error below
// 3e-7 (float rounding is 6e-8); x below -87 returns exp(-87) ~ 1.6e-38,
// which multiplies a difference and vanishes in the sum like an exact 0.
inline float ExpNonPositive(float x)
{
  x = x < -87.0f ? -87.0f : x;
  const float t = x * 1.442695041f - 0.5f;
  const int n = static_cast<int>(t); // t < 0: truncation rounds up, so n = round(x log2 e)
  const float nf = static_cast<float>(n);
  const float r = (x - nf * 0.693145752f) - nf * 1.428606820e-6f;
  float p = 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const std::int32_t bits = (n + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return p * scale;
}

// flux[i] = w c(d_i) d_i, d_i = plus[i] - centre[i], for one edge direction
// along a run of a row: a plain loop the compiler vectorises (AVX2 where the
// CPU has it, chosen at run time).
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void EdgeFluxFloat(const float* __restrict centre, const float* __restrict plus,
  float* __restrict flux, int n, float weight, float scale, bool exponential)
{
  if (exponential)
  {
    for (int i = 0; i < n; ++i)
    {
      const float d = plus[i] - centre[i];
      const float s = d * scale;
      flux[i] = weight * ExpNonPositive(-s * s) * d;
    }
  }
  else
  {
    for (int i = 0; i < n; ++i)
    {
      const float d = plus[i] - centre[i];
      const float s = d * scale;
      flux[i] = weight * d / (1.0f + s * s);
    }
  }
}

template <class T>
void EdgeFlux(const T* centre, const T* plus, T* flux, int n, T weight, T scale, bool exponential)
{
  for (int i = 0; i < n; ++i)
  {
    const T d = plus[i] - centre[i];
    flux[i] = weight * Conductance<T>(d, scale, exponential) * d;
  }
}

inline void EdgeFlux(const float* centre, const float* plus, float* flux, int n, float weight,
  float scale, bool exponential)
{
  EdgeFluxFloat(centre, plus, flux, n, weight, scale, exponential);
}

// One forward-Euler step: out = u + tau * sum_j w c (u_j - u_i), written as
// a sum of edge fluxes so that each edge's conductance is computed once:
// F_e(p) = tau w c(u[p+o] - u[p]) (u[p+o] - u[p]) flows into p and out of
// p + o. Slabs of slices run in parallel; each keeps the fluxes of its
// current and previous slice. Edges leaving the image carry no flux (the
// zero-flux boundary).
template <class T>
void ExplicitStep(const T* u, T* out, const Grid& g, const std::vector<Edge>& edges, double tau,
  double inverseK, bool exponential)
{
  // Orient each edge so that p - o comes earlier in memory order (previous
  // slice, previous row, or earlier in the row): the flux that p receives
  // from p - o is then already computed when p is updated.
  struct OrientedEdge
  {
    int D[3];
    vtkIdType Offset;
    T Weight, Scale;
  };
  const int nx = g.N[0], ny = g.N[1], nz = g.N[2];
  const vtkIdType slice = static_cast<vtkIdType>(nx) * ny;
  std::vector<OrientedEdge> oriented;
  for (const Edge& e : edges)
  {
    int d[3] = { e.Step[0], e.Step[1], e.Step[2] };
    if (d[2] < 0 || (d[2] == 0 && (d[1] < 0 || (d[1] == 0 && d[0] < 0))))
    {
      d[0] = -d[0];
      d[1] = -d[1];
      d[2] = -d[2];
    }
    oriented.push_back(OrientedEdge{ { d[0], d[1], d[2] }, d[0] + nx * (d[1] + static_cast<vtkIdType>(ny) * d[2]),
      static_cast<T>(tau * e.Weight), static_cast<T>(e.InverseLength * inverseK) });
  }
  const int ne = static_cast<int>(oriented.size());

  // Fluxes F_e of every voxel of slice k into buffer F (ne slices).
  auto sliceFluxes = [&](int k, T* F, bool onlyBetweenSlices) {
    for (int e = 0; e < ne; ++e)
    {
      const OrientedEdge& o = oriented[e];
      T* Fe = F + e * slice;
      if (onlyBetweenSlices && o.D[2] == 0)
      {
        continue;
      }
      std::fill(Fe, Fe + slice, T(0));
      if (k + o.D[2] >= nz)
      {
        continue;
      }
      const int i0 = std::max(0, -o.D[0]), i1 = std::min(nx, nx - o.D[0]);
      const int j0 = std::max(0, -o.D[1]), j1 = std::min(ny, ny - o.D[1]);
      for (int j = j0; j < j1; ++j)
      {
        const T* centre = u + k * slice + static_cast<vtkIdType>(j) * nx + i0;
        EdgeFlux(centre, centre + o.Offset, Fe + static_cast<vtkIdType>(j) * nx + i0, i1 - i0,
          o.Weight, o.Scale, exponential);
      }
    }
  };

  struct SlabBuffers
  {
    std::vector<T> Current, Previous;
  };
  vtkSMPThreadLocal<SlabBuffers> buffers;
  vtkSMPTools::For(0, nz, [&](vtkIdType k0, vtkIdType k1) {
    SlabBuffers& b = buffers.Local();
    b.Current.resize(ne * slice);
    b.Previous.resize(ne * slice);
    if (k0 > 0)
    {
      sliceFluxes(static_cast<int>(k0 - 1), b.Previous.data(), true);
    }
    for (int k = static_cast<int>(k0); k < k1; ++k)
    {
      sliceFluxes(k, b.Current.data(), false);
      for (int j = 0; j < ny; ++j)
      {
        const vtkIdType row = k * slice + static_cast<vtkIdType>(j) * nx;
        T* target = out + row;
        std::copy(u + row, u + row + nx, target);
        for (int e = 0; e < ne; ++e)
        {
          const OrientedEdge& o = oriented[e];
          const T* given = b.Current.data() + e * slice + static_cast<vtkIdType>(j) * nx;
          for (int i = 0; i < nx; ++i)
          {
            target[i] += given[i];
          }
          // Received from p - o: computed in this slice, or the previous one.
          const int js = j - o.D[1];
          if (js < 0 || js >= ny || k - o.D[2] < 0)
          {
            continue;
          }
          const T* source = (o.D[2] > 0 ? b.Previous : b.Current).data() + e * slice +
            static_cast<vtkIdType>(js) * nx - o.D[0];
          const int i0 = std::max(0, o.D[0]), i1 = std::min(nx, nx + o.D[0]);
          for (int i = i0; i < i1; ++i)
          {
            target[i] -= source[i];
          }
        }
      }
      std::swap(b.Current, b.Previous);
    }
  });
}

// 0, 1, 2 for an edge along x, y, z; -1 for a diagonal.
int EdgeAxis(const Edge& e)
{
  const int* s = e.Step;
  return (s[1] == 0 && s[2] == 0) ? 0 : (s[0] == 0 && s[2] == 0) ? 1 : (s[0] == 0 && s[1] == 0) ? 2 : -1;
}

// Lines of the AOS scheme along one stencil direction: the first voxel of
// each (its predecessor lies outside the image).
std::vector<vtkIdType> LineStarts(const Grid& g, const Edge& edge)
{
  std::vector<vtkIdType> starts;
  const int* s = edge.Step;
  for (int k = 0; k < g.N[2]; ++k)
  {
    for (int j = 0; j < g.N[1]; ++j)
    {
      for (int i = 0; i < g.N[0]; ++i)
      {
        if (!g.Inside(i - s[0], j - s[1], k - s[2]))
        {
          starts.push_back(g.Index(i, j, k));
        }
      }
    }
  }
  return starts;
}

struct LineBuffers
{
  std::vector<vtkIdType> Index;
  std::vector<double> Value, Lower, Diagonal, Upper;
};

// coefficient[i] = weight c(d_i), d_i = plus[i] - centre[i]: the
// off-diagonal magnitudes of an AOS system, vectorised like EdgeFluxFloat.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void EdgeCoefficientFloat(const float* __restrict centre, const float* __restrict plus,
  float* __restrict coefficient, int n, float weight, float scale, bool exponential)
{
  for (int i = 0; i < n; ++i)
  {
    const float s = (plus[i] - centre[i]) * scale;
    coefficient[i] = weight * (exponential ? ExpNonPositive(-s * s) : 1.0f / (1.0f + s * s));
  }
}

template <class T>
void EdgeCoefficient(const T* centre, const T* plus, T* coefficient, int n, T weight, T scale,
  bool exponential)
{
  for (int i = 0; i < n; ++i)
  {
    coefficient[i] = weight * Conductance<T>(plus[i] - centre[i], scale, exponential);
  }
}

inline void EdgeCoefficient(const float* centre, const float* plus, float* coefficient, int n,
  float weight, float scale, bool exponential)
{
  EdgeCoefficientFloat(centre, plus, coefficient, n, weight, scale, exponential);
}

// Solves (I - m tau A) x = u for `width` parallel lines at once and adds
// (x - u) / m to out. Line element (q, i) is at base + q * stride + i, so
// for lines along y or z the inner loops run over contiguous x and
// vectorise. Thomas algorithm with a = m tau w c on the edges:
// diagonal 1 + a_{q-1} + a_q, off-diagonals -a_{q-1}, -a_q. It solves for
// the increment delta = x - u, i.e. (I - m tau A) delta = m tau A u, whose
// right side is built from differences: where u is constant it is exactly
// 0, and float keeps the increment's precision instead of u's.
template <class T>
struct BatchBuffers
{
  std::vector<T> A, C, D;
};

template <class T>
void SolveLines(const T* u, T* out, vtkIdType base, vtkIdType stride, int length, int width,
  T mtw, T scale, T inverseM, bool exponential, BatchBuffers<T>& b)
{
  const std::size_t plane = static_cast<std::size_t>(width);
  b.A.assign(plane * length, T(0));
  b.C.resize(plane * length);
  b.D.resize(plane * length);
  for (int q = 0; q + 1 < length; ++q)
  {
    const T* centre = u + base + q * stride;
    EdgeCoefficient(centre, centre + stride, b.A.data() + q * plane, width, mtw, scale, exponential);
  }
  // Forward elimination: C = modified upper diagonal, D = modified right
  // side, the right side being a_{q-1} (u_{q-1} - u_q) + a_q (u_{q+1} - u_q).
  {
    const T* a = b.A.data();
    const T* value = u + base;
    const T* above = length > 1 ? value + stride : value;
    for (int i = 0; i < width; ++i)
    {
      const T diagonal = T(1) + a[i];
      b.C[i] = -a[i] / diagonal;
      b.D[i] = a[i] * (above[i] - value[i]) / diagonal;
    }
  }
  for (int q = 1; q < length; ++q)
  {
    const T* previousA = b.A.data() + (q - 1) * plane;
    const T* a = b.A.data() + q * plane;
    const T* previousC = b.C.data() + (q - 1) * plane;
    const T* previousD = b.D.data() + (q - 1) * plane;
    T* c = b.C.data() + q * plane;
    T* d = b.D.data() + q * plane;
    const T* value = u + base + q * stride;
    const T* below = value - stride;
    const T* above = q + 1 < length ? value + stride : value; // a_q = 0 on the last element
    for (int i = 0; i < width; ++i)
    {
      const T diagonal = T(1) + previousA[i] + a[i] + previousA[i] * previousC[i];
      const T right = previousA[i] * (below[i] - value[i]) + a[i] * (above[i] - value[i]);
      c[i] = -a[i] / diagonal;
      d[i] = (right + previousA[i] * previousD[i]) / diagonal;
    }
  }
  // Back substitution (delta overwrites D), then accumulate.
  for (int q = length - 2; q >= 0; --q)
  {
    const T* c = b.C.data() + q * plane;
    const T* next = b.D.data() + (q + 1) * plane;
    T* d = b.D.data() + q * plane;
    for (int i = 0; i < width; ++i)
    {
      d[i] -= c[i] * next[i];
    }
  }
  for (int q = 0; q < length; ++q)
  {
    const T* delta = b.D.data() + q * plane;
    T* target = out + base + q * stride;
    for (int i = 0; i < width; ++i)
    {
      target[i] += delta[i] * inverseM;
    }
  }
}

// The AOS term of one axis direction: x lines one row at a time, y lines a
// slice at a time, z lines a row of x at a time.
template <class T>
void AxisLines(const T* u, T* out, const Grid& g, int axis, T mtw, T scale, T inverseM, bool exponential)
{
  const int nx = g.N[0], ny = g.N[1], nz = g.N[2];
  const vtkIdType slice = static_cast<vtkIdType>(nx) * ny;
  vtkSMPThreadLocal<BatchBuffers<T>> buffers;
  if (axis == 0)
  {
    vtkSMPTools::For(0, static_cast<vtkIdType>(ny) * nz, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType row = begin; row < end; ++row)
      {
        SolveLines(u, out, row * nx, 1, nx, 1, mtw, scale, inverseM, exponential, buffers.Local());
      }
    });
  }
  else if (axis == 1)
  {
    vtkSMPTools::For(0, nz, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType k = begin; k < end; ++k)
      {
        SolveLines(u, out, k * slice, nx, ny, nx, mtw, scale, inverseM, exponential, buffers.Local());
      }
    });
  }
  else
  {
    vtkSMPTools::For(0, ny, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType j = begin; j < end; ++j)
      {
        SolveLines(u, out, j * nx, slice, nz, nx, mtw, scale, inverseM, exponential, buffers.Local());
      }
    });
  }
}

// One AOS step: out = (1/m) sum_l (I - m tau A_l(u))^-1 u, each system
// tridiagonal along the lines of direction l (Thomas algorithm; the matrix
// is strictly diagonally dominant, so no pivoting is needed). It is summed as
// out = u + sum_l (v_l - u) / m: the same value, but a region where nothing
// diffuses (v_l = u) stays exact instead of collecting rounding from m terms.
template <class T>
void AOSStep(const T* u, T* out, const Grid& g, const std::vector<Edge>& edges,
  const std::vector<std::vector<vtkIdType>>& starts, double tau, double inverseK, bool exponential)
{
  const int m = static_cast<int>(edges.size());
  std::copy(u, u + g.Count(), out);
  vtkSMPThreadLocal<LineBuffers> buffers;
  for (int l = 0; l < m; ++l)
  {
    const Edge& edge = edges[l];
    const double mtw = m * tau * edge.Weight;
    const double scale = edge.InverseLength * inverseK;
    const vtkIdType offset = edge.Step[0] +
      static_cast<vtkIdType>(g.N[0]) * (edge.Step[1] + static_cast<vtkIdType>(g.N[1]) * edge.Step[2]);
    const int axis = EdgeAxis(edge);
    if (axis >= 0)
    {
      AxisLines(u, out, g, axis, static_cast<T>(mtw), static_cast<T>(scale), static_cast<T>(1.0 / m),
        exponential);
      continue;
    }
    // Diagonal directions: walk each line through an index list.
    const std::vector<vtkIdType>& lineStarts = starts[l];
    vtkSMPTools::For(0, static_cast<vtkIdType>(lineStarts.size()), [&](vtkIdType begin, vtkIdType end) {
      LineBuffers& b = buffers.Local();
      for (vtkIdType s = begin; s < end; ++s)
      {
        // Walk the line.
        b.Index.clear();
        vtkIdType p = lineStarts[s];
        int i = static_cast<int>(p % g.N[0]);
        int j = static_cast<int>((p / g.N[0]) % g.N[1]);
        int k = static_cast<int>(p / (static_cast<vtkIdType>(g.N[0]) * g.N[1]));
        while (g.Inside(i, j, k))
        {
          b.Index.push_back(p);
          p += offset;
          i += edge.Step[0];
          j += edge.Step[1];
          k += edge.Step[2];
        }
        const std::size_t n = b.Index.size();
        b.Value.resize(n);
        b.Lower.assign(n, 0.0);
        b.Upper.assign(n, 0.0);
        b.Diagonal.assign(n, 1.0);
        for (std::size_t q = 0; q < n; ++q)
        {
          b.Value[q] = static_cast<double>(u[b.Index[q]]);
        }
        for (std::size_t q = 0; q + 1 < n; ++q)
        {
          const double d = b.Value[q + 1] - b.Value[q];
          const double a = mtw * Conductance<double>(d, scale, exponential);
          b.Upper[q] = -a;
          b.Lower[q + 1] = -a;
          b.Diagonal[q] += a;
          b.Diagonal[q + 1] += a;
        }
        // Thomas: forward elimination, back substitution (in place).
        for (std::size_t q = 1; q < n; ++q)
        {
          const double f = b.Lower[q] / b.Diagonal[q - 1];
          b.Diagonal[q] -= f * b.Upper[q - 1];
          b.Value[q] -= f * b.Value[q - 1];
        }
        b.Value[n - 1] /= b.Diagonal[n - 1];
        for (std::size_t q = n - 1; q-- > 0;)
        {
          b.Value[q] = (b.Value[q] - b.Upper[q] * b.Value[q + 1]) / b.Diagonal[q];
        }
        for (std::size_t q = 0; q < n; ++q)
        {
          const vtkIdType p = b.Index[q];
          out[p] += static_cast<T>((b.Value[q] - static_cast<double>(u[p])) / m);
        }
      }
    });
  }
}

// Copies the input into the working type; returns the index of the first
// non-finite voxel, or -1.
template <class In, class T>
vtkIdType ConvertInput(const In* in, T* out, vtkIdType n)
{
  std::atomic<vtkIdType> firstBad(std::numeric_limits<vtkIdType>::max());
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType v = begin; v < end; ++v)
    {
      const double value = static_cast<double>(in[v]);
      out[v] = static_cast<T>(value);
      if (!std::isfinite(value))
      {
        vtkIdType seen = firstBad.load();
        while (v < seen && !firstBad.compare_exchange_weak(seen, v))
        {
        }
        break; // later voxels of this chunk cannot be first
      }
    }
  });
  const vtkIdType bad = firstBad.load();
  return bad == std::numeric_limits<vtkIdType>::max() ? -1 : bad;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSAnisotropicDiffusion::vtkDBSAnisotropicDiffusion()
  : NumberOfIterations(5)
  , TimeStep(0.0625)
  , Conductance(10.0)
  , ConductanceFunction(Exponential)
  , Neighbourhood(6)
  , Scheme(Explicit)
  , StabilityPolicy(SplitSteps)
  , MaximumStableTimeStep(0.0)
  , NumberOfExecutedSteps(0)
{
}

//------------------------------------------------------------------------------
// Setters refuse an out-of-range value with an error and keep the old one:
// a silent clamp (TimeStep 1e9 -> 1e6, Conductance -5 -> 1e-30) would run a
// different filter than the one asked for.
void vtkDBSAnisotropicDiffusion::SetNumberOfIterations(int iterations)
{
  if (iterations < 0 || iterations > 100000)
  {
    vtkErrorMacro("NumberOfIterations " << iterations << " is out of range [0, 100000]; kept "
                                        << this->NumberOfIterations << ".");
    return;
  }
  if (iterations != this->NumberOfIterations)
  {
    this->NumberOfIterations = iterations;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetTimeStep(double tau)
{
  if (!(tau >= 1e-9 && tau <= 1e6))
  {
    vtkErrorMacro("TimeStep " << tau << " is out of range [1e-09, 1e+06]; kept " << this->TimeStep
                              << ".");
    return;
  }
  if (tau != this->TimeStep)
  {
    this->TimeStep = tau;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetConductance(double k)
{
  if (!(k >= 1e-30 && k <= 1e30))
  {
    vtkErrorMacro("Conductance " << k << " is out of range [1e-30, 1e+30]; kept "
                                 << this->Conductance << ".");
    return;
  }
  if (k != this->Conductance)
  {
    this->Conductance = k;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetConductanceFunction(int function)
{
  if (function != Exponential && function != Rational)
  {
    vtkErrorMacro("ConductanceFunction " << function
                                         << " is not Exponential (0) or Rational (1); kept "
                                         << this->ConductanceFunction << ".");
    return;
  }
  if (function != this->ConductanceFunction)
  {
    this->ConductanceFunction = function;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetScheme(int scheme)
{
  if (scheme != Explicit && scheme != AOS)
  {
    vtkErrorMacro("Scheme " << scheme << " is not Explicit (0) or AOS (1); kept " << this->Scheme
                            << ".");
    return;
  }
  if (scheme != this->Scheme)
  {
    this->Scheme = scheme;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetStabilityPolicy(int policy)
{
  if (policy != SplitSteps && policy != Error)
  {
    vtkErrorMacro("StabilityPolicy " << policy << " is not SplitSteps (0) or Error (1); kept "
                                     << this->StabilityPolicy << ".");
    return;
  }
  if (policy != this->StabilityPolicy)
  {
    this->StabilityPolicy = policy;
    this->Modified();
  }
}

void vtkDBSAnisotropicDiffusion::SetMaximumNumberOfSteps(double steps)
{
  if (!(steps >= 1.0 && steps <= 1e9))
  {
    vtkErrorMacro("MaximumNumberOfSteps " << steps << " is out of range [1, 1e+09]; kept "
                                          << this->MaximumNumberOfSteps << ".");
    return;
  }
  if (steps != this->MaximumNumberOfSteps)
  {
    this->MaximumNumberOfSteps = steps;
    this->Modified();
  }
}

//------------------------------------------------------------------------------
double vtkDBSAnisotropicDiffusion::ComputeNumberOfSteps(const double spacing[3]) const
{
  const double tauMax = ComputeMaximumStableTimeStep(this->Neighbourhood, spacing);
  double steps = this->NumberOfIterations;
  if (this->Scheme == Explicit && this->StabilityPolicy == SplitSteps && tauMax > 0.0 &&
    this->TimeStep > tauMax)
  {
    steps *= std::ceil(this->TimeStep / tauMax * (1.0 - 1e-12));
  }
  return steps;
}

//------------------------------------------------------------------------------
double vtkDBSAnisotropicDiffusion::ComputeMaximumStableTimeStep(
  int neighbourhood, const double spacing[3])
{
  double total = 0.0;
  for (const Edge& e : BuildStencil(neighbourhood, spacing))
  {
    total += 2.0 * e.Weight; // both neighbours along the direction
  }
  return total > 0.0 ? 1.0 / total : 0.0;
}

//------------------------------------------------------------------------------
int vtkDBSAnisotropicDiffusion::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  double spacing[3] = { 1, 1, 1 };
  inInfo->Get(vtkDataObject::SPACING(), spacing);
  this->MaximumStableTimeStep = ComputeMaximumStableTimeStep(this->Neighbourhood, spacing);
  int inputType = VTK_DOUBLE;
  if (vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
        inInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS))
  {
    inputType = scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE());
  }
  vtkDataObject::SetPointDataActiveScalarInfo(
    outInfo, inputType == VTK_DOUBLE ? VTK_DOUBLE : VTK_FLOAT, 1);
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSAnisotropicDiffusion::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Diffusion couples every voxel to every other: it needs the whole input.
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int whole[6];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSAnisotropicDiffusion::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  this->NumberOfExecutedSteps = 0;
  vtkDataArray* inScalars = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!inScalars)
  {
    vtkErrorMacro("The input has no point scalars to diffuse.");
    return 0;
  }
  if (inScalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("The input has " << inScalars->GetNumberOfComponents()
                                   << " components; anisotropic diffusion needs exactly 1.");
    return 0;
  }
  if (this->Neighbourhood != 4 && this->Neighbourhood != 6 && this->Neighbourhood != 8 &&
    this->Neighbourhood != 26)
  {
    vtkErrorMacro("Neighbourhood " << this->Neighbourhood << " is not one of 4, 8 (in-slice), 6, 26 (3D).");
    return 0;
  }
  double spacing[3];
  input->GetSpacing(spacing);
  for (int a = 0; a < 3; ++a)
  {
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
    {
      vtkErrorMacro("Spacing along axis " << a << " is " << spacing[a] << " mm; it must be positive.");
      return 0;
    }
  }
  const std::vector<Edge> edges = BuildStencil(this->Neighbourhood, spacing);
  const double tauMax = ComputeMaximumStableTimeStep(this->Neighbourhood, spacing);
  this->MaximumStableTimeStep = tauMax;

  int steps = this->NumberOfIterations;
  double tau = this->TimeStep;
  if (this->Scheme == Explicit && tau > tauMax)
  {
    if (this->StabilityPolicy == Error)
    {
      vtkErrorMacro("TimeStep " << tau << " exceeds the explicit scheme's stability limit " << tauMax
                                << " for Neighbourhood " << this->Neighbourhood << " and spacing ("
                                << spacing[0] << ", " << spacing[1] << ", " << spacing[2]
                                << ") mm; use a smaller step, the AOS scheme, or the "
                                   "SplitSteps policy.");
      return 0;
    }
    // Equal sub-steps no larger than tau_max (a relative slack of 1e-12
    // keeps a step equal to the limit from being split by rounding). The
    // count is computed in double and checked before any work.
    const double total = this->ComputeNumberOfSteps(spacing);
    if (total > this->MaximumNumberOfSteps)
    {
      vtkErrorMacro("TimeStep " << tau << " is " << tau / tauMax
                                << " times the explicit stability limit " << tauMax
                                << " for Neighbourhood " << this->Neighbourhood << " and spacing ("
                                << spacing[0] << ", " << spacing[1] << ", " << spacing[2]
                                << ") mm: SplitSteps would run " << total << " steps ("
                                << this->NumberOfIterations << " iterations x "
                                << total / std::max(1, this->NumberOfIterations)
                                << " sub-steps), more than MaximumNumberOfSteps "
                                << this->MaximumNumberOfSteps
                                << "; use a smaller step or the AOS scheme.");
      return 0;
    }
    const int split = static_cast<int>(std::ceil(tau / tauMax * (1.0 - 1e-12)));
    steps *= split;
    tau /= split;
  }

  int extent[6];
  input->GetExtent(extent);
  output->SetExtent(extent);
  output->AllocateScalars(inScalars->GetDataType() == VTK_DOUBLE ? VTK_DOUBLE : VTK_FLOAT, 1);
  output->GetPointData()->GetScalars()->SetName(inScalars->GetName() ? inScalars->GetName() : "scalars");
  Grid g{ { extent[1] - extent[0] + 1, extent[3] - extent[2] + 1, extent[5] - extent[4] + 1 } };
  const vtkIdType n = g.Count();
  const double inverseK = 1.0 / this->Conductance;
  const bool exponential = this->ConductanceFunction == Exponential;

  auto run = [&](auto* result) -> bool {
    using T = std::remove_pointer_t<decltype(result)>;
    vtkIdType bad = -1;
    switch (inScalars->GetDataType())
    {
      vtkTemplateMacro(bad = ConvertInput(static_cast<const VTK_TT*>(inScalars->GetVoidPointer(0)), result, n));
      default:
        vtkErrorMacro("Unsupported input scalar type " << inScalars->GetDataTypeAsString() << ".");
        return false;
    }
    if (bad >= 0)
    {
      const int i = static_cast<int>(bad % g.N[0]) + extent[0];
      const int j = static_cast<int>((bad / g.N[0]) % g.N[1]) + extent[2];
      const int k = static_cast<int>(bad / (static_cast<vtkIdType>(g.N[0]) * g.N[1])) + extent[4];
      vtkErrorMacro("Input voxel (" << i << ", " << j << ", " << k << ") is "
                                    << inScalars->GetComponent(bad, 0)
                                    << "; diffusion needs finite values everywhere.");
      return false;
    }
    std::vector<T> scratch(static_cast<std::size_t>(n));
    T* current = result;
    T* next = scratch.data();
    std::vector<std::vector<vtkIdType>> starts;
    if (this->Scheme == AOS)
    {
      for (const Edge& e : edges)
      {
        // Axis directions are solved in batches and need no start list.
        starts.push_back(EdgeAxis(e) >= 0 ? std::vector<vtkIdType>() : LineStarts(g, e));
      }
    }
    for (int step = 0; step < steps && !this->AbortExecute; ++step)
    {
      if (this->Scheme == AOS)
      {
        AOSStep(current, next, g, edges, starts, tau, inverseK, exponential);
      }
      else
      {
        ExplicitStep(current, next, g, edges, tau, inverseK, exponential);
      }
      std::swap(current, next);
      ++this->NumberOfExecutedSteps;
      this->UpdateProgress(static_cast<double>(step + 1) / steps);
    }
    if (current != result)
    {
      std::copy(current, current + n, result);
    }
    return true;
  };

  vtkDataArray* outScalars = output->GetPointData()->GetScalars();
  const bool ok = outScalars->GetDataType() == VTK_DOUBLE
    ? run(static_cast<double*>(outScalars->GetVoidPointer(0)))
    : run(static_cast<float*>(outScalars->GetVoidPointer(0)));
  if (!ok)
  {
    // A failed execution leaves no image behind (it would hold the input
    // copied for the first step, unfiltered).
    output->Initialize();
    return 0;
  }
  if (ok && this->AbortExecute)
  {
    // A half-diffused image is no result: nothing is returned.
    vtkErrorMacro("aborted (AbortExecute) after " << this->NumberOfExecutedSteps
                                                  << " diffusion steps; no output is returned.");
    output->Initialize();
    return 0;
  }
  return ok ? 1 : 0;
}

//------------------------------------------------------------------------------
void vtkDBSAnisotropicDiffusion::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "NumberOfIterations: " << this->NumberOfIterations << "\n";
  os << indent << "TimeStep (s, unit diffusivity): " << this->TimeStep << "\n";
  os << indent << "Conductance K (intensity/mm): " << this->Conductance << "\n";
  os << indent << "ConductanceFunction: "
     << (this->ConductanceFunction == Exponential ? "Exponential" : "Rational") << "\n";
  os << indent << "Neighbourhood: " << this->Neighbourhood << "\n";
  os << indent << "Scheme: " << (this->Scheme == Explicit ? "Explicit" : "AOS") << "\n";
  os << indent << "StabilityPolicy: " << (this->StabilityPolicy == SplitSteps ? "SplitSteps" : "Error")
     << "\n";
  os << indent << "MaximumStableTimeStep: " << this->MaximumStableTimeStep << "\n";
  os << indent << "NumberOfExecutedSteps: " << this->NumberOfExecutedSteps << "\n";
  os << indent << "MaximumNumberOfSteps: " << this->MaximumNumberOfSteps << "\n";
}
