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

// One forward-Euler step: out = u + tau * sum_j w c (u_j - u_i).
template <class T>
void ExplicitStep(const T* u, T* out, const Grid& g, const std::vector<Edge>& edges, double tau,
  double inverseK, bool exponential)
{
  const int ne = static_cast<int>(edges.size());
  std::vector<vtkIdType> offset(ne);
  std::vector<T> weight(ne), scale(ne);
  for (int e = 0; e < ne; ++e)
  {
    offset[e] = edges[e].Step[0] + static_cast<vtkIdType>(g.N[0]) *
      (edges[e].Step[1] + static_cast<vtkIdType>(g.N[1]) * edges[e].Step[2]);
    weight[e] = static_cast<T>(edges[e].Weight * tau);
    scale[e] = static_cast<T>(edges[e].InverseLength * inverseK);
  }
  // Edges that leave the image carry no flux (zero-flux boundary); voxels
  // away from the border take a path without the bounds checks.
  int reach[3] = { 0, 0, 0 };
  for (const Edge& e : edges)
  {
    for (int a = 0; a < 3; ++a)
    {
      reach[a] = std::max(reach[a], std::abs(e.Step[a]));
    }
  }
  const vtkIdType rows = static_cast<vtkIdType>(g.N[1]) * g.N[2];
  vtkSMPTools::For(0, rows, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType row = begin; row < end; ++row)
    {
      const int j = static_cast<int>(row % g.N[1]);
      const int k = static_cast<int>(row / g.N[1]);
      const bool rowInterior =
        j >= reach[1] && j < g.N[1] - reach[1] && k >= reach[2] && k < g.N[2] - reach[2];
      const vtkIdType base = row * g.N[0];
      const int first = rowInterior ? std::min(reach[0], g.N[0]) : g.N[0];
      const int last = rowInterior ? std::max(first, g.N[0] - reach[0]) : g.N[0];
      auto checked = [&](int i) {
        const vtkIdType p = base + i;
        const T ui = u[p];
        T sum = 0;
        for (int e = 0; e < ne; ++e)
        {
          const int* s = edges[e].Step;
          for (int sign = -1; sign <= 1; sign += 2)
          {
            if (g.Inside(i + sign * s[0], j + sign * s[1], k + sign * s[2]))
            {
              const T d = u[p + sign * offset[e]] - ui;
              sum += weight[e] * Conductance<T>(d, scale[e], exponential) * d;
            }
          }
        }
        out[p] = ui + sum;
      };
      for (int i = 0; i < first; ++i)
      {
        checked(i);
      }
      for (int i = first; i < last; ++i)
      {
        const vtkIdType p = base + i;
        const T ui = u[p];
        T sum = 0;
        for (int e = 0; e < ne; ++e)
        {
          const T dp = u[p + offset[e]] - ui;
          const T dm = u[p - offset[e]] - ui;
          sum += weight[e] *
            (Conductance<T>(dp, scale[e], exponential) * dp +
              Conductance<T>(dm, scale[e], exponential) * dm);
        }
        out[p] = ui + sum;
      }
      for (int i = std::max(last, first); i < g.N[0]; ++i)
      {
        checked(i);
      }
    }
  });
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
    // keeps a step equal to the limit from being split by rounding).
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
        starts.push_back(LineStarts(g, e));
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
}
