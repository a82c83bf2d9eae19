// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSFieldSolver.h"

#include "dbsFieldLinearSolver.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkCellTypes.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkImplicitFunction.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkUnstructuredGrid.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

vtkStandardNewMacro(vtkDBSFieldSolver);
vtkCxxSetObjectMacro(vtkDBSFieldSolver, BoundaryPotentialFunction, vtkImplicitFunction);

namespace
{
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
// VTK_QUADRATIC_TETRA's edge order (nodes 4..9).
constexpr int EdgeVertices[6][2] = { { 0, 1 }, { 1, 2 }, { 0, 2 }, { 0, 3 }, { 1, 3 }, { 2, 3 } };

/// Barycentric gradients of tetrahedron x (rows 0..3) and its signed 6 x volume.
double BarycentricGradients(const double x[4][3], double g[4][3])
{
  double j[3][3];
  for (int c = 0; c < 3; ++c)
  {
    for (int r = 0; r < 3; ++r)
    {
      j[r][c] = x[c + 1][r] - x[0][r];
    }
  }
  const double det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1]) -
    j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0]) +
    j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
  if (det == 0.0)
  {
    return 0.0;
  }
  // Rows of J^-1 are the gradients of l1, l2, l3 (cofactors / det).
  const double inv = 1.0 / det;
  g[1][0] = (j[1][1] * j[2][2] - j[1][2] * j[2][1]) * inv;
  g[1][1] = (j[0][2] * j[2][1] - j[0][1] * j[2][2]) * inv;
  g[1][2] = (j[0][1] * j[1][2] - j[0][2] * j[1][1]) * inv;
  g[2][0] = (j[1][2] * j[2][0] - j[1][0] * j[2][2]) * inv;
  g[2][1] = (j[0][0] * j[2][2] - j[0][2] * j[2][0]) * inv;
  g[2][2] = (j[0][2] * j[1][0] - j[0][0] * j[1][2]) * inv;
  g[3][0] = (j[1][0] * j[2][1] - j[1][1] * j[2][0]) * inv;
  g[3][1] = (j[0][1] * j[2][0] - j[0][0] * j[2][1]) * inv;
  g[3][2] = (j[0][0] * j[1][1] - j[0][1] * j[1][0]) * inv;
  for (int c = 0; c < 3; ++c)
  {
    g[0][c] = -(g[1][c] + g[2][c] + g[3][c]);
  }
  return det;
}

/// Basis values and gradients at barycentric point l (P1: 4, P2: 10, VTK order).
void Basis(int order, const double l[4], const double g[4][3], double phi[10], double dphi[10][3])
{
  if (order == 1)
  {
    for (int a = 0; a < 4; ++a)
    {
      phi[a] = l[a];
      for (int c = 0; c < 3; ++c)
      {
        dphi[a][c] = g[a][c];
      }
    }
    return;
  }
  for (int a = 0; a < 4; ++a)
  {
    phi[a] = l[a] * (2.0 * l[a] - 1.0);
    for (int c = 0; c < 3; ++c)
    {
      dphi[a][c] = (4.0 * l[a] - 1.0) * g[a][c];
    }
  }
  for (int e = 0; e < 6; ++e)
  {
    const int i = EdgeVertices[e][0], k = EdgeVertices[e][1];
    phi[4 + e] = 4.0 * l[i] * l[k];
    for (int c = 0; c < 3; ++c)
    {
      dphi[4 + e][c] = 4.0 * (l[k] * g[i][c] + l[i] * g[k][c]);
    }
  }
}

uint64_t EdgeKey(vtkIdType a, vtkIdType b)
{
  if (a > b)
  {
    std::swap(a, b);
  }
  return (static_cast<uint64_t>(a) << 32) | static_cast<uint64_t>(b);
}

double Seconds(std::chrono::steady_clock::time_point since)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}
} // namespace

/// The state kept after a solve for ComputeErrorNorms.
struct vtkDBSFieldSolver::Solution
{
  int Order = 1;
  int Local = 4;
  std::vector<std::array<double, 3>> Vertices; // cell corner coordinates are read from here
  std::vector<vtkIdType> CellNodes;           // Local nodes per cell
  std::vector<double> CellSigma;
  std::vector<double> NodeValue;
};

vtkDBSFieldSolver::vtkDBSFieldSolver() = default;

vtkDBSFieldSolver::~vtkDBSFieldSolver()
{
  this->SetBoundaryPotentialFunction(nullptr);
}

void vtkDBSFieldSolver::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Order: " << this->Order << "\n";
  os << indent << "Tolerance: " << this->Tolerance << "\n";
  os << indent << "MaximumIterations: " << this->MaximumIterations << "\n";
  os << indent << "GroundOuterBoundary: " << this->GroundOuterBoundary << "\n";
  os << indent << "OuterBoundaryPotential: " << this->OuterBoundaryPotential << "\n";
  os << indent << "BoundaryPotentialFunction: " << this->BoundaryPotentialFunction << "\n";
  os << indent << "VTAThreshold: " << this->VTAThreshold << "\n";
  for (const auto& c : this->Conductivities)
  {
    os << indent << "Conductivity of label " << c.first << ": " << c.second << " S/m\n";
  }
  static const char* types[] = { "potential (V)", "current (A)", "floating" };
  for (const auto& c : this->Conditions)
  {
    os << indent << "Label " << c.first << ": " << types[c.second.Type] << " " << c.second.Value
       << "\n";
  }
  os << indent << "Iterations: " << this->Iterations << " in " << this->Solves << " solve(s)\n";
  os << indent << "Residual: " << this->Residual << "\n";
  os << indent << "Unknowns: " << this->Unknowns << "\n";
}

void vtkDBSFieldSolver::SetLabelConductivity(int label, double sigma)
{
  if (!std::isfinite(sigma) || sigma < 0.0)
  {
    vtkErrorMacro("conductivity of label " << label << " is " << sigma
                                           << " S/m; it must be finite and >= 0");
    return;
  }
  this->Conductivities[label] = sigma;
  this->Modified();
}

double vtkDBSFieldSolver::GetLabelConductivity(int label) const
{
  const auto it = this->Conductivities.find(label);
  return it == this->Conductivities.end() ? -1.0 : it->second;
}

void vtkDBSFieldSolver::RemoveAllLabelConductivities()
{
  this->Conductivities.clear();
  this->Modified();
}

void vtkDBSFieldSolver::SetLabelPotential(int label, double volts)
{
  if (!std::isfinite(volts) || std::abs(volts) > 1e6)
  {
    vtkErrorMacro("potential of label " << label << " is " << volts
                                        << " V; it must be finite, |V| <= 1e6");
    return;
  }
  this->Conditions[label] = Condition{ 0, volts };
  this->Modified();
}

void vtkDBSFieldSolver::SetLabelCurrent(int label, double amperes)
{
  if (!std::isfinite(amperes) || std::abs(amperes) > 1e3)
  {
    vtkErrorMacro("current of label " << label << " is " << amperes
                                      << " A; it must be finite, |I| <= 1e3");
    return;
  }
  this->Conditions[label] = Condition{ 1, amperes };
  this->Modified();
}

void vtkDBSFieldSolver::SetLabelFloating(int label)
{
  this->Conditions[label] = Condition{ 2, 0.0 };
  this->Modified();
}

void vtkDBSFieldSolver::RemoveLabelCondition(int label)
{
  if (this->Conditions.erase(label))
  {
    this->Modified();
  }
}

void vtkDBSFieldSolver::RemoveAllLabelConditions()
{
  this->Conditions.clear();
  this->Modified();
}

double vtkDBSFieldSolver::GetContactCurrent(int label) const
{
  const auto it = this->Results.find(label);
  return it == this->Results.end() ? NaN : it->second.Current;
}

double vtkDBSFieldSolver::GetContactPotential(int label) const
{
  const auto it = this->Results.find(label);
  return it == this->Results.end() ? NaN : it->second.Potential;
}

double vtkDBSFieldSolver::GetContactImpedance(int label) const
{
  const auto it = this->Results.find(label);
  if (it == this->Results.end() || it->second.Current == 0.0)
  {
    return NaN;
  }
  const double ground = this->GroundOuterBoundary ? this->OuterBoundaryPotential : 0.0;
  return (it->second.Potential - ground) / it->second.Current;
}

int vtkDBSFieldSolver::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkUnstructuredGrid");
  return 1;
}

int vtkDBSFieldSolver::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  using namespace dbs::field;
  vtkUnstructuredGrid* input = vtkUnstructuredGrid::GetData(inputVector[0]);
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outputVector);
  this->Results.clear();
  this->Last.reset();
  this->Iterations = 0;
  this->Solves = 0;
  this->Residual = 0.0;
  this->Unknowns = 0;
  this->ActivatedVolume = 0.0;
  this->ConductingVolume = 0.0;
  this->OuterCurrent = 0.0;

  // ---- validation ---------------------------------------------------------
  const vtkIdType ncells = input ? input->GetNumberOfCells() : 0;
  const vtkIdType npoints = input ? input->GetNumberOfPoints() : 0;
  if (ncells == 0 || npoints < 4)
  {
    vtkErrorMacro("the mesh is empty (" << ncells << " cells, " << npoints << " points)");
    return 0;
  }
  if (npoints >= (vtkIdType(1) << 31))
  {
    vtkErrorMacro("the mesh has " << npoints << " points; at most 2^31 - 1 are supported");
    return 0;
  }
  vtkDataArray* labelArray = input->GetCellData()->GetArray("label");
  if (!labelArray || labelArray->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("the mesh has no one-component cell array \"label\"");
    return 0;
  }
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    if (input->GetCellType(c) != VTK_TETRA)
    {
      vtkErrorMacro("cell " << c << " is of type " << input->GetCellType(c)
                            << " (" << vtkCellTypes::GetClassNameFromTypeId(input->GetCellType(c))
                            << "); only linear tetrahedra (VTK_TETRA) are accepted");
      return 0;
    }
  }
  bool anySource = this->BoundaryPotentialFunction && this->GroundOuterBoundary;
  bool anyReference = this->GroundOuterBoundary;
  for (const auto& c : this->Conditions)
  {
    anySource = anySource || c.second.Type != 2;
    anyReference = anyReference || c.second.Type == 0;
  }
  if (!anySource)
  {
    vtkErrorMacro("nothing to solve: no contact has a potential or a current (all contacts off)");
    return 0;
  }
  if (!anyReference)
  {
    vtkErrorMacro("no reference potential: with the outer boundary insulating, at least one "
                  "contact must be voltage-controlled");
    return 0;
  }

  const auto assemblyStart = std::chrono::steady_clock::now();
  const int order = this->Order;
  const int nloc = order == 1 ? 4 : 10;
  std::vector<int> cellLabel(ncells);
  std::vector<double> cellSigma(ncells);
  std::vector<int> cellCondition(ncells, -1); // index into conditionLabels
  std::vector<int> conditionLabels;
  std::map<int, int> conditionIndex;
  for (const auto& c : this->Conditions)
  {
    conditionIndex[c.first] = static_cast<int>(conditionLabels.size());
    conditionLabels.push_back(c.first);
  }
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const double value = labelArray->GetComponent(c, 0);
    const int label = static_cast<int>(std::lround(value));
    cellLabel[c] = label;
    const auto ci = conditionIndex.find(label);
    cellCondition[c] = ci == conditionIndex.end() ? -1 : ci->second;
    const auto it = this->Conductivities.find(label);
    if (it == this->Conductivities.end())
    {
      if (cellCondition[c] < 0)
      {
        vtkErrorMacro("label " << label << " (cell " << c
                               << ") has no conductivity (SetLabelConductivity)");
        return 0;
      }
      cellSigma[c] = 0.0; // a contact without a conductivity: metal, all nodes constrained
    }
    else
    {
      cellSigma[c] = it->second;
    }
  }

  // ---- nodes: vertices, then (P2) the unique edges -------------------------
  std::vector<vtkIdType> cellNodes(static_cast<size_t>(ncells) * nloc);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const vtkIdType* pts;
    vtkIdType n;
    input->GetCellPoints(c, n, pts);
    for (int a = 0; a < 4; ++a)
    {
      cellNodes[c * nloc + a] = pts[a];
    }
  }
  std::vector<uint64_t> edges;
  if (order == 2)
  {
    edges.resize(static_cast<size_t>(ncells) * 6);
    vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType c = begin; c < end; ++c)
      {
        for (int e = 0; e < 6; ++e)
        {
          edges[c * 6 + e] = EdgeKey(
            cellNodes[c * nloc + EdgeVertices[e][0]], cellNodes[c * nloc + EdgeVertices[e][1]]);
        }
      }
    });
    std::vector<uint64_t> keys(edges);
    vtkSMPTools::Sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType c = begin; c < end; ++c)
      {
        for (int e = 0; e < 6; ++e)
        {
          const auto it = std::lower_bound(keys.begin(), keys.end(), edges[c * 6 + e]);
          cellNodes[c * nloc + 4 + e] = npoints + (it - keys.begin());
        }
      }
    });
    edges.swap(keys);
  }
  const vtkIdType nnodes = npoints + static_cast<vtkIdType>(edges.size());
  std::vector<std::array<double, 3>> vertices(npoints);
  for (vtkIdType p = 0; p < npoints; ++p)
  {
    input->GetPoint(p, vertices[p].data());
  }
  auto nodePosition = [&](vtkIdType node, double x[3]) {
    if (node < npoints)
    {
      std::copy(vertices[node].begin(), vertices[node].end(), x);
      return;
    }
    const uint64_t key = edges[node - npoints];
    const auto& a = vertices[key >> 32];
    const auto& b = vertices[key & 0xffffffffu];
    for (int k = 0; k < 3; ++k)
    {
      x[k] = 0.5 * (a[k] + b[k]);
    }
  };

  // ---- element matrices (parallel) ----------------------------------------
  const int nq = order == 1 ? 1 : 4;
  const double qa = 0.5854101966249685, qb = 0.1381966011250105;
  const double ql[4][4] = { { qa, qb, qb, qb }, { qb, qa, qb, qb }, { qb, qb, qa, qb },
    { qb, qb, qb, qa } };
  const size_t nk = static_cast<size_t>(nloc) * nloc;
  std::vector<double> local(static_cast<size_t>(ncells) * nk, 0.0);
  std::vector<double> cellVolume(ncells, 0.0);
  std::vector<char> cellDegenerate(ncells, 0);
  vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
    double x[4][3], g[4][3], phi[10], dphi[10][3];
    for (vtkIdType c = begin; c < end; ++c)
    {
      if (cellSigma[c] <= 0.0)
      {
        continue;
      }
      double longest = 0.0;
      for (int a = 0; a < 4; ++a)
      {
        std::copy(vertices[cellNodes[c * nloc + a]].begin(), vertices[cellNodes[c * nloc + a]].end(),
          x[a]);
      }
      for (const auto& e : EdgeVertices)
      {
        double d2 = 0.0;
        for (int k = 0; k < 3; ++k)
        {
          d2 += (x[e[0]][k] - x[e[1]][k]) * (x[e[0]][k] - x[e[1]][k]);
        }
        longest = std::max(longest, d2);
      }
      const double det = BarycentricGradients(x, g);
      // Zero volume (coplanar corners): no gradient exists. Slivers with a
      // tiny but positive volume are kept: their matrices stay positive
      // semi-definite.
      if (!(std::abs(det) > 1e-13 * longest * std::sqrt(longest)) || !std::isfinite(det))
      {
        cellDegenerate[c] = 1;
        continue;
      }
      const double volume = std::abs(det) / 6.0;
      cellVolume[c] = volume;
      double* k = &local[c * nk];
      for (int q = 0; q < nq; ++q)
      {
        const double* l = order == 1 ? ql[0] : ql[q];
        Basis(order, l, g, phi, dphi);
        const double w = cellSigma[c] * volume / nq;
        for (int a = 0; a < nloc; ++a)
        {
          for (int b = 0; b < nloc; ++b)
          {
            k[a * nloc + b] +=
              w * (dphi[a][0] * dphi[b][0] + dphi[a][1] * dphi[b][1] + dphi[a][2] * dphi[b][2]);
          }
        }
      }
    }
  });
  int degenerate = 0;
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    degenerate += cellDegenerate[c];
  }
  if (degenerate > 0)
  {
    vtkWarningMacro(<< degenerate << " tetrahedra of zero volume were left out of the assembly");
  }

  // ---- node roles -----------------------------------------------------------
  // condition[node]: -1 none, >= 0 index of the label condition, outer = size.
  const int outer = static_cast<int>(conditionLabels.size());
  std::vector<int> nodeCondition(nnodes, -1);
  std::vector<char> nodeActive(nnodes, 0);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const bool conducting = cellSigma[c] > 0.0 && !cellDegenerate[c];
    for (int a = 0; a < nloc; ++a)
    {
      const vtkIdType node = cellNodes[c * nloc + a];
      if (cellCondition[c] >= 0)
      {
        if (nodeCondition[node] >= 0 && nodeCondition[node] != cellCondition[c])
        {
          vtkErrorMacro("contact labels " << conditionLabels[nodeCondition[node]] << " and "
                                          << conditionLabels[cellCondition[c]]
                                          << " share node " << node << " (they touch)");
          return 0;
        }
        nodeCondition[node] = cellCondition[c];
        nodeActive[node] = 1;
      }
      if (conducting)
      {
        nodeActive[node] = 1;
      }
    }
  }
  if (this->GroundOuterBoundary)
  {
    // Boundary faces: sorted vertex triples that occur once over all cells.
    struct Face
    {
      vtkIdType v[3];
      vtkIdType cell;
      int opposite;
      bool operator<(const Face& o) const
      {
        return std::lexicographical_compare(v, v + 3, o.v, o.v + 3);
      }
    };
    std::vector<Face> faces(static_cast<size_t>(ncells) * 4);
    vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType c = begin; c < end; ++c)
      {
        for (int o = 0; o < 4; ++o)
        {
          Face& f = faces[c * 4 + o];
          int k = 0;
          for (int a = 0; a < 4; ++a)
          {
            if (a != o)
            {
              f.v[k++] = cellNodes[c * nloc + a];
            }
          }
          std::sort(f.v, f.v + 3);
          f.cell = c;
          f.opposite = o;
        }
      }
    });
    vtkSMPTools::Sort(faces.begin(), faces.end());
    for (size_t i = 0; i < faces.size();)
    {
      size_t j = i + 1;
      while (j < faces.size() && std::equal(faces[i].v, faces[i].v + 3, faces[j].v))
      {
        ++j;
      }
      if (j == i + 1 && cellSigma[faces[i].cell] > 0.0 && !cellDegenerate[faces[i].cell])
      {
        const vtkIdType c = faces[i].cell;
        for (int a = 0; a < nloc; ++a)
        {
          // Face nodes: the vertices other than the opposite one, and the
          // edges not touching it.
          const bool onFace = a < 4 ? a != faces[i].opposite
                                    : EdgeVertices[a - 4][0] != faces[i].opposite &&
              EdgeVertices[a - 4][1] != faces[i].opposite;
          const vtkIdType node = cellNodes[c * nloc + a];
          if (onFace && nodeCondition[node] < 0)
          {
            nodeCondition[node] = outer;
          }
        }
      }
      i = j;
    }
  }

  // Unknown numbering: free nodes, then one unknown per floating label;
  // Dirichlet nodes (potential, current, outer) numbered separately.
  std::vector<int> conditionType(conditionLabels.size());
  for (size_t k = 0; k < conditionLabels.size(); ++k)
  {
    conditionType[k] = this->Conditions[conditionLabels[k]].Type;
  }
  std::vector<int> unknown(nnodes, -1), dirichlet(nnodes, -1);
  int nfree = 0, ndir = 0;
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (!nodeActive[node])
    {
      continue;
    }
    const int cond = nodeCondition[node];
    if (cond < 0)
    {
      unknown[node] = nfree++;
    }
    else if (cond == outer || conditionType[cond] != 2)
    {
      dirichlet[node] = ndir++;
    }
  }
  std::vector<int> floatingUnknown(conditionLabels.size(), -1);
  for (size_t k = 0; k < conditionLabels.size(); ++k)
  {
    if (conditionType[k] == 2)
    {
      floatingUnknown[k] = nfree++;
    }
  }
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    const int cond = nodeCondition[node];
    if (nodeActive[node] && cond >= 0 && cond != outer && conditionType[cond] == 2)
    {
      unknown[node] = floatingUnknown[cond];
    }
  }
  if (nfree == 0)
  {
    vtkErrorMacro("every node of the mesh is constrained: there is no unknown to solve for");
    return 0;
  }
  std::vector<int> dirichletNode(ndir);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (dirichlet[node] >= 0)
    {
      dirichletNode[dirichlet[node]] = static_cast<int>(node);
    }
  }
  if (ndir == 0)
  {
    vtkErrorMacro("no node carries a Dirichlet condition (the contact labels are not in the mesh"
                  " and the outer boundary is not grounded)");
    return 0;
  }

  // ---- global matrices --------------------------------------------------------
  using Triplet = Eigen::Triplet<double, int>;
  std::vector<Triplet> tA, tB, tC;
  tA.reserve(static_cast<size_t>(ncells) * nk);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    if (cellSigma[c] <= 0.0 || cellDegenerate[c])
    {
      continue;
    }
    const double* k = &local[c * nk];
    const vtkIdType* nodes = &cellNodes[c * nloc];
    for (int a = 0; a < nloc; ++a)
    {
      const int ua = unknown[nodes[a]], da = dirichlet[nodes[a]];
      for (int b = 0; b < nloc; ++b)
      {
        const int ub = unknown[nodes[b]], db = dirichlet[nodes[b]];
        const double v = k[a * nloc + b];
        if (ua >= 0 && ub >= 0)
        {
          tA.emplace_back(ua, ub, v);
        }
        else if (ua >= 0 && db >= 0)
        {
          tB.emplace_back(ua, db, v);
        }
        else if (da >= 0 && db >= 0)
        {
          tC.emplace_back(da, db, v);
        }
      }
    }
  }
  std::vector<double>().swap(local);
  SparseMatrix A(nfree, nfree), B(nfree, ndir), C(ndir, ndir);
  A.setFromTriplets(tA.begin(), tA.end());
  std::vector<Triplet>().swap(tA);
  B.setFromTriplets(tB.begin(), tB.end());
  C.setFromTriplets(tC.begin(), tC.end());
  // A free node without any conducting neighbour (e.g. a floating label of
  // metal only surrounded by insulation) would make A singular.
  for (int i = 0; i < nfree; ++i)
  {
    if (!(A.coeff(i, i) > 0.0))
    {
      vtkErrorMacro("unknown " << i << " has no conducting cell around it (a floating contact "
                                  "enclosed in insulation?): the system is singular");
      return 0;
    }
  }
  SparseMatrix Bt = B.transpose();
  this->Unknowns = nfree;
  this->UpdateProgress(0.3);

  std::unique_ptr<LinearSolver> solver = NewEigenPCGSolver();
  solver->SetTolerance(this->Tolerance);
  solver->SetMaximumIterations(this->MaximumIterations);
  std::string message;
  if (!solver->Factorize(A, message))
  {
    vtkErrorMacro("the linear solver failed: " << message);
    return 0;
  }
  this->AssemblySeconds = Seconds(assemblyStart);
  const auto solveStart = std::chrono::steady_clock::now();

  // ---- solves ------------------------------------------------------------------
  // Dirichlet data of a scenario: label values per condition index, the outer
  // boundary's values per node when `withOuter`.
  Vector outerValues = Vector::Zero(ndir);
  for (int d = 0; d < ndir; ++d)
  {
    if (nodeCondition[dirichletNode[d]] == outer)
    {
      double x[3];
      nodePosition(dirichletNode[d], x);
      outerValues[d] = this->BoundaryPotentialFunction
        ? this->BoundaryPotentialFunction->EvaluateFunction(x)
        : this->OuterBoundaryPotential;
    }
  }
  std::string failure;
  auto solveFor = [&](const std::vector<double>& labelValue, bool withOuter, Vector& uF,
                    Vector& uD) -> bool {
    uD.resize(ndir);
    for (int d = 0; d < ndir; ++d)
    {
      const int cond = nodeCondition[dirichletNode[d]];
      uD[d] = cond == outer ? (withOuter ? outerValues[d] : 0.0) : labelValue[cond];
    }
    Vector b = -(B * uD);
    uF = Vector::Zero(nfree);
    const SolveReport report = solver->Solve(b, uF);
    ++this->Solves;
    this->Iterations += report.Iterations;
    this->Residual = std::max(this->Residual, report.RelativeResidual);
    if (!report.Converged)
    {
      std::ostringstream s;
      s << "the conjugate gradients (" << report.Preconditioner << ") did not converge: relative "
        << "residual " << report.RelativeResidual << " after " << report.Iterations
        << " iterations (tolerance " << this->Tolerance << ", limit " << this->MaximumIterations
        << "); no field is returned";
      failure = s.str();
      return false;
    }
    return true;
  };
  // Currents (A) of every condition and of the outer boundary for a solution.
  auto currents = [&](const Vector& uF, const Vector& uD, std::vector<double>& perCondition,
                    double& outerCurrent) {
    const Vector r = Bt * uF + C * uD;
    perCondition.assign(conditionLabels.size(), 0.0);
    outerCurrent = 0.0;
    for (int d = 0; d < ndir; ++d)
    {
      const int cond = nodeCondition[dirichletNode[d]];
      (cond == outer ? outerCurrent : perCondition[cond]) += 1e-3 * r[d];
    }
  };

  std::vector<double> values(conditionLabels.size(), 0.0);
  std::vector<int> currentControlled;
  for (size_t k = 0; k < conditionLabels.size(); ++k)
  {
    if (conditionType[k] == 0)
    {
      values[k] = this->Conditions[conditionLabels[k]].Value;
    }
    else if (conditionType[k] == 1)
    {
      currentControlled.push_back(static_cast<int>(k));
    }
  }
  Vector uF, uD;
  if (!solveFor(values, true, uF, uD))
  {
    vtkErrorMacro(<< failure);
    return 0;
  }
  std::vector<double> baseCurrents;
  double baseOuter;
  currents(uF, uD, baseCurrents, baseOuter);
  const int m = static_cast<int>(currentControlled.size());
  if (m > 0)
  {
    // Superposition: unit solves give the transfer conductances G (A/V).
    std::vector<Vector> unitF(m), unitD(m);
    Eigen::MatrixXd G(m, m);
    Eigen::VectorXd rhs(m);
    for (int j = 0; j < m; ++j)
    {
      std::vector<double> unit(conditionLabels.size(), 0.0);
      unit[currentControlled[j]] = 1.0;
      if (!solveFor(unit, false, unitF[j], unitD[j]))
      {
        vtkErrorMacro(<< failure);
        return 0;
      }
      std::vector<double> unitCurrents;
      double unitOuter;
      currents(unitF[j], unitD[j], unitCurrents, unitOuter);
      for (int i = 0; i < m; ++i)
      {
        G(i, j) = unitCurrents[currentControlled[i]];
      }
      this->UpdateProgress(0.3 + 0.6 * (j + 1) / m);
    }
    for (int i = 0; i < m; ++i)
    {
      rhs[i] = this->Conditions[conditionLabels[currentControlled[i]]].Value -
        baseCurrents[currentControlled[i]];
    }
    const Eigen::VectorXd weights = G.fullPivLu().solve(rhs);
    if (!weights.allFinite() || (G * weights - rhs).norm() > 1e-8 * (rhs.norm() + 1e-300))
    {
      vtkErrorMacro("the current-controlled contacts are not independent (their transfer "
                    "conductance matrix is singular)");
      return 0;
    }
    for (int j = 0; j < m; ++j)
    {
      uF += weights[j] * unitF[j];
      uD += weights[j] * unitD[j];
      values[currentControlled[j]] = weights[j];
    }
    currents(uF, uD, baseCurrents, baseOuter);
  }
  this->SolveSeconds = Seconds(solveStart);
  this->OuterCurrent = baseOuter;

  // ---- results -----------------------------------------------------------------
  std::vector<double> nodeValue(nnodes, NaN);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (unknown[node] >= 0)
    {
      nodeValue[node] = uF[unknown[node]];
    }
    else if (dirichlet[node] >= 0)
    {
      nodeValue[node] = uD[dirichlet[node]];
    }
  }
  for (size_t k = 0; k < conditionLabels.size(); ++k)
  {
    double potential = values[k];
    if (conditionType[k] == 2)
    {
      potential = uF[floatingUnknown[k]];
    }
    this->Results[conditionLabels[k]] = ContactResult{ baseCurrents[k], potential };
  }
  this->PotentialRange[0] = std::numeric_limits<double>::infinity();
  this->PotentialRange[1] = -std::numeric_limits<double>::infinity();
  for (double v : nodeValue)
  {
    if (std::isfinite(v))
    {
      this->PotentialRange[0] = std::min(this->PotentialRange[0], v);
      this->PotentialRange[1] = std::max(this->PotentialRange[1], v);
    }
  }

  // ---- output mesh -------------------------------------------------------------
  output->CopyStructure(input);
  output->GetFieldData()->ShallowCopy(input->GetFieldData());
  output->GetCellData()->AddArray(labelArray);
  if (order == 2)
  {
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    points->SetNumberOfPoints(nnodes);
    for (vtkIdType node = 0; node < nnodes; ++node)
    {
      double x[3];
      nodePosition(node, x);
      points->SetPoint(node, x);
    }
    vtkNew<vtkCellArray> cells;
    cells->AllocateExact(ncells, ncells * 10);
    for (vtkIdType c = 0; c < ncells; ++c)
    {
      cells->InsertNextCell(10, &cellNodes[c * 10]);
    }
    output->SetPoints(points);
    output->SetCells(VTK_QUADRATIC_TETRA, cells);
  }
  vtkNew<vtkDoubleArray> potential;
  potential->SetName("potential");
  potential->SetNumberOfValues(nnodes);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    potential->SetValue(node, nodeValue[node]);
  }
  output->GetPointData()->AddArray(potential);
  output->GetPointData()->SetActiveScalars("potential");

  vtkNew<vtkDoubleArray> field;
  field->SetName("E");
  field->SetNumberOfComponents(3);
  field->SetNumberOfTuples(ncells);
  vtkNew<vtkDoubleArray> magnitude;
  magnitude->SetName("|E|");
  magnitude->SetNumberOfValues(ncells);
  vtkNew<vtkDoubleArray> conductivity;
  conductivity->SetName("conductivity");
  conductivity->SetNumberOfValues(ncells);
  vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
    double x[4][3], g[4][3], phi[10], dphi[10][3];
    const double centre[4] = { 0.25, 0.25, 0.25, 0.25 };
    for (vtkIdType c = begin; c < end; ++c)
    {
      double e[3] = { 0.0, 0.0, 0.0 };
      conductivity->SetValue(c, cellSigma[c]);
      if (cellSigma[c] > 0.0 && !cellDegenerate[c])
      {
        for (int a = 0; a < 4; ++a)
        {
          std::copy(vertices[cellNodes[c * nloc + a]].begin(),
            vertices[cellNodes[c * nloc + a]].end(), x[a]);
        }
        BarycentricGradients(x, g);
        Basis(order, centre, g, phi, dphi);
        for (int a = 0; a < nloc; ++a)
        {
          const double v = nodeValue[cellNodes[c * nloc + a]];
          for (int k = 0; k < 3; ++k)
          {
            e[k] -= v * dphi[a][k];
          }
        }
      }
      field->SetTypedTuple(c, e);
      magnitude->SetValue(c, std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
    }
  });
  output->GetCellData()->AddArray(field);
  output->GetCellData()->AddArray(magnitude);
  output->GetCellData()->AddArray(conductivity);
  output->GetCellData()->SetActiveScalars("|E|");
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    this->ConductingVolume += cellVolume[c];
    if (cellVolume[c] > 0.0 && magnitude->GetValue(c) >= this->VTAThreshold)
    {
      this->ActivatedVolume += cellVolume[c];
    }
  }

  this->Last.reset(new Solution);
  this->Last->Order = order;
  this->Last->Local = nloc;
  this->Last->Vertices.swap(vertices);
  this->Last->CellNodes.swap(cellNodes);
  this->Last->CellSigma.swap(cellSigma);
  this->Last->NodeValue.swap(nodeValue);
  this->UpdateProgress(1.0);
  return 1;
}

bool vtkDBSFieldSolver::ComputeErrorNorms(vtkImplicitFunction* exact, double norms[4])
{
  if (!this->Last || !exact)
  {
    vtkErrorMacro("ComputeErrorNorms needs a solution (Update first) and an exact potential");
    return false;
  }
  // Conical product rule: Gauss-Legendre on [0,1]^3 mapped by the Duffy
  // collapse (u, v(1-u), w(1-u)(1-v)), Jacobian (1-u)^2 (1-v).
  const double gx[4] = { 0.0694318442029737, 0.3300094782075719, 0.6699905217924281,
    0.9305681557970263 };
  const double gw[4] = { 0.1739274225337269, 0.3260725774662731, 0.3260725774662731,
    0.1739274225337269 };
  const Solution& s = *this->Last;
  const vtkIdType ncells = static_cast<vtkIdType>(s.CellSigma.size());
  double sums[4] = { 0.0, 0.0, 0.0, 0.0 };
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    if (s.CellSigma[c] <= 0.0)
    {
      continue;
    }
    double x[4][3], g[4][3], phi[10], dphi[10][3];
    for (int a = 0; a < 4; ++a)
    {
      std::copy(s.Vertices[s.CellNodes[c * s.Local + a]].begin(),
        s.Vertices[s.CellNodes[c * s.Local + a]].end(), x[a]);
    }
    const double det = BarycentricGradients(x, g);
    if (det == 0.0)
    {
      continue;
    }
    const double volume6 = std::abs(det);
    for (int i = 0; i < 4; ++i)
    {
      for (int j = 0; j < 4; ++j)
      {
        for (int k = 0; k < 4; ++k)
        {
          const double u = gx[i], v = gx[j], w = gx[k];
          const double l1 = u, l2 = v * (1.0 - u), l3 = w * (1.0 - u) * (1.0 - v);
          const double l[4] = { 1.0 - l1 - l2 - l3, l1, l2, l3 };
          const double weight = gw[i] * gw[j] * gw[k] * (1.0 - u) * (1.0 - u) * (1.0 - v) * volume6;
          double p[3];
          for (int d = 0; d < 3; ++d)
          {
            p[d] = l[0] * x[0][d] + l[1] * x[1][d] + l[2] * x[2][d] + l[3] * x[3][d];
          }
          Basis(s.Order, l, g, phi, dphi);
          double uh = 0.0, guh[3] = { 0.0, 0.0, 0.0 };
          for (int a = 0; a < s.Local; ++a)
          {
            const double value = s.NodeValue[s.CellNodes[c * s.Local + a]];
            uh += value * phi[a];
            for (int d = 0; d < 3; ++d)
            {
              guh[d] += value * dphi[a][d];
            }
          }
          const double ue = exact->EvaluateFunction(p);
          double gue[3];
          exact->EvaluateGradient(p, gue);
          sums[0] += weight * (ue - uh) * (ue - uh);
          sums[1] += weight * ue * ue;
          for (int d = 0; d < 3; ++d)
          {
            sums[2] += weight * (gue[d] - guh[d]) * (gue[d] - guh[d]);
            sums[3] += weight * gue[d] * gue[d];
          }
        }
      }
    }
  }
  for (int k = 0; k < 4; ++k)
  {
    norms[k] = std::sqrt(sums[k]);
  }
  return true;
}
