// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSFieldSolver.h"

#include "dbsResourceGuard.h"

#include "dbsFieldLinearSolver.h"
#include "dbsTetraBasis.h"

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
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkUnstructuredGrid.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>

vtkStandardNewMacro(vtkDBSFieldSolver);
vtkCxxSetObjectMacro(vtkDBSFieldSolver, BoundaryPotentialFunction, vtkImplicitFunction);

namespace
{
namespace tetra = dbs::tetra;
using dbs::field::SparseMatrix;
using dbs::field::Vector;

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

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

/// What one update works on, step by step: the mesh read into arrays, the
/// node numbering, the element matrices, the node roles, the global system
/// and the solution.
struct vtkDBSFieldSolver::Problem
{
  vtkUnstructuredGrid* Input = nullptr;
  vtkDataArray* Labels = nullptr; // the cell array "label"
  vtkIdType NumberOfCells = 0;
  vtkIdType NumberOfPoints = 0;
  int Order = 1;
  int Local = 4; // nodes per cell

  // Cells: conductivity (S/m) and the index of the contact condition (-1 none).
  std::vector<double> CellSigma;
  // With a four-component conductivity array: the values at the 4 quadrature
  // points of each cell (empty otherwise); CellSigma holds their mean.
  std::vector<double> PointSigma;
  std::vector<int> CellCondition;
  // The contact conditions in label order, and their types (Condition::Type).
  std::vector<int> ConditionLabels;
  std::vector<int> ConditionType;

  // Nodes: the mesh points, then (P2) one per unique edge.
  std::vector<vtkIdType> CellNodes; // Local nodes per cell, VTK order
  std::vector<uint64_t> Edges;      // the edge nodes' keys, sorted
  vtkIdType NumberOfNodes = 0;
  std::vector<std::array<double, 3>> Vertices;

  // Element stiffness matrices (Local x Local per cell; freed by the assembly).
  std::vector<double> ElementMatrices;
  std::vector<double> CellVolume; // mm^3, 0 for non-conducting or degenerate cells
  std::vector<char> CellDegenerate;

  // Node roles: NodeCondition -1 none, >= 0 a contact condition, Outer the
  // grounded outer boundary; inactive nodes touch no contact and no conductor.
  int Outer = 0;
  std::vector<int> NodeCondition;
  std::vector<char> NodeActive;
  // Unknown and Dirichlet numbers per node (-1 none), the floating
  // conditions' unknowns, the node of each Dirichlet number.
  std::vector<int> Unknown, Dirichlet, FloatingUnknown, DirichletNode;
  int NumberOfFree = 0;
  int NumberOfDirichlet = 0;

  // A = K_FF, B = K_FD, Bt = B^T, C = K_DD, and the solver prepared on A.
  SparseMatrix A, B, Bt, C;
  std::unique_ptr<dbs::field::LinearSolver> Solver;
  Vector OuterValues; // outer-boundary potential per Dirichlet number

  // The solution: each condition's potential (V) and current (A), the
  // unknowns, the Dirichlet values and the value of every node.
  std::vector<double> Values;
  std::vector<double> Currents;
  Vector UF, UD;
  std::vector<double> NodeValue;

  bool IsConducting(vtkIdType c) const
  {
    return this->CellSigma[c] > 0.0 && !this->CellDegenerate[c];
  }

  void CellCorners(vtkIdType c, double x[4][3]) const
  {
    for (int a = 0; a < 4; ++a)
    {
      const auto& v = this->Vertices[this->CellNodes[c * this->Local + a]];
      std::copy(v.begin(), v.end(), x[a]);
    }
  }

  void NodePosition(vtkIdType node, double x[3]) const
  {
    if (node < this->NumberOfPoints)
    {
      std::copy(this->Vertices[node].begin(), this->Vertices[node].end(), x);
      return;
    }
    const uint64_t key = this->Edges[node - this->NumberOfPoints];
    const auto& a = this->Vertices[key >> 32];
    const auto& b = this->Vertices[key & 0xffffffffu];
    for (int k = 0; k < 3; ++k)
    {
      x[k] = 0.5 * (a[k] + b[k]);
    }
  }

  /// One solve with the Dirichlet data of a scenario: labelValue per
  /// condition, the outer boundary's values when withOuter (else 0).
  dbs::field::SolveReport Solve(
    const std::vector<double>& labelValue, bool withOuter, Vector& uF, Vector& uD) const
  {
    uD.resize(this->NumberOfDirichlet);
    for (int d = 0; d < this->NumberOfDirichlet; ++d)
    {
      const int cond = this->NodeCondition[this->DirichletNode[d]];
      uD[d] = cond == this->Outer ? (withOuter ? this->OuterValues[d] : 0.0) : labelValue[cond];
    }
    Vector b = -(this->B * uD);
    uF = Vector::Zero(this->NumberOfFree);
    return this->Solver->Solve(b, uF);
  }

  /// Currents (A) of every condition and of the outer boundary for a
  /// solution: the reactions at the Dirichlet nodes (S/m x mm = 1e-3 S).
  void ContactCurrents(const Vector& uF, const Vector& uD, std::vector<double>& perCondition,
    double& outerCurrent) const
  {
    const Vector r = this->Bt * uF + this->C * uD;
    perCondition.assign(this->ConditionLabels.size(), 0.0);
    outerCurrent = 0.0;
    for (int d = 0; d < this->NumberOfDirichlet; ++d)
    {
      const int cond = this->NodeCondition[this->DirichletNode[d]];
      (cond == this->Outer ? outerCurrent : perCondition[cond]) += 1e-3 * r[d];
    }
  }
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
  os << indent << "LinearSolver: " << this->GetLinearSolverAsString() << "\n";
  os << indent << "Tolerance: " << this->Tolerance << "\n";
  os << indent << "MaximumIterations: " << this->MaximumIterations << "\n";
  os << indent << "GroundOuterBoundary: " << this->GroundOuterBoundary << "\n";
  os << indent << "OuterBoundaryPotential: " << this->OuterBoundaryPotential << "\n";
  os << indent << "BoundaryPotentialFunction: " << this->BoundaryPotentialFunction << "\n";
  os << indent << "VTAThreshold: " << this->VTAThreshold << "\n";
  os << indent << "CellConductivityArrayName: " << this->CellConductivityArrayName << "\n";
  os << indent << "VTASubdivision: " << this->VTASubdivision << "\n";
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

void vtkDBSFieldSolver::SetLinearSolver(int solver)
{
  if (solver < IncompleteCholesky || solver > Automatic)
  {
    vtkErrorMacro("linear solver " << solver << " is not one of 0 (incomplete Cholesky), 1 "
                                      "(algebraic multigrid), 2 (PETSc), 3 (automatic)");
    return;
  }
  if (solver != this->LinearSolver)
  {
    this->LinearSolver = solver;
    this->Modified();
  }
}

const char* vtkDBSFieldSolver::GetLinearSolverAsString()
{
  return this->LinearSolver == Automatic
    ? "auto"
    : dbs::field::BackendName(static_cast<dbs::field::Backend>(this->LinearSolver));
}

bool vtkDBSFieldSolver::IsLinearSolverAvailable(int solver)
{
  return solver == Automatic ||
    (solver >= IncompleteCholesky && solver <= PETSc &&
      dbs::field::IsBackendAvailable(static_cast<dbs::field::Backend>(solver)));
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

//------------------------------------------------------------------------------
// RequestData and its steps: validate, classify the cells, number the nodes,
// element matrices, node roles (contacts, outer boundary), unknowns, global
// system, solve (superposition for current-controlled contacts), results,
// output mesh.
int vtkDBSFieldSolver::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkUnstructuredGrid* input = vtkUnstructuredGrid::GetData(inputVector[0]);
  vtkUnstructuredGrid* output = vtkUnstructuredGrid::GetData(outputVector);
  this->ClearResults();
  Problem problem;
  if (!this->ValidateInput(input, problem))
  {
    return 0;
  }

  const auto assemblyStart = std::chrono::steady_clock::now();
  if (!this->ClassifyCells(problem))
  {
    return 0;
  }
  this->NumberNodes(problem);
  this->ComputeElementMatrices(problem);
  if (!this->MarkContactNodes(problem))
  {
    return 0;
  }
  if (this->GroundOuterBoundary)
  {
    this->MarkOuterBoundary(problem);
  }
  if (!this->NumberUnknowns(problem) || !this->AssembleSystem(problem))
  {
    return 0;
  }
  const auto setupStart = std::chrono::steady_clock::now();
  if (!this->PrepareLinearSolver(problem))
  {
    return 0;
  }
  this->SetupSeconds = Seconds(setupStart);
  this->AssemblySeconds = Seconds(assemblyStart);

  const auto solveStart = std::chrono::steady_clock::now();
  if (!this->SolveContacts(problem))
  {
    return 0;
  }
  this->SolveSeconds = Seconds(solveStart);

  this->CollectResults(problem);
  this->WriteOutput(problem, output);
  this->KeepSolution(problem);
  this->UpdateProgress(1.0);
  return 1;
}

void vtkDBSFieldSolver::SetVTASubdivision(int levels)
{
  if (levels < 0 || levels > 8)
  {
    vtkErrorMacro("SetVTASubdivision: " << levels << " is out of range [0, 8] (octasection levels)");
    return;
  }
  if (this->VTASubdivision != levels)
  {
    this->VTASubdivision = levels;
    this->Modified();
  }
}

void vtkDBSFieldSolver::ClearResults()
{
  this->Results.clear();
  this->Last.reset();
  this->Iterations = 0;
  this->LinearSolverUsed = -1;
  this->Solves = 0;
  this->Residual = 0.0;
  this->Unknowns = 0;
  this->ActivatedVolume = 0.0;
  this->ConductingVolume = 0.0;
  this->OuterCurrent = 0.0;
  this->SetupSeconds = 0.0;
}

int vtkDBSFieldSolver::ValidateInput(vtkUnstructuredGrid* input, Problem& p)
{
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
  p.Input = input;
  p.Labels = labelArray;
  p.NumberOfCells = ncells;
  p.NumberOfPoints = npoints;
  p.Order = this->Order;
  p.Local = tetra::NumberOfNodes(p.Order);
  return 1;
}

int vtkDBSFieldSolver::ClassifyCells(Problem& p)
{
  const vtkIdType ncells = p.NumberOfCells;
  p.CellSigma.assign(ncells, 0.0);
  p.CellCondition.assign(ncells, -1);
  std::map<int, int> conditionIndex;
  for (const auto& c : this->Conditions)
  {
    conditionIndex[c.first] = static_cast<int>(p.ConditionLabels.size());
    p.ConditionLabels.push_back(c.first);
    p.ConditionType.push_back(c.second.Type);
  }
  vtkDataArray* cellSigma = nullptr;
  if (!this->CellConductivityArrayName.empty())
  {
    cellSigma = p.Input->GetCellData()->GetArray(this->CellConductivityArrayName.c_str());
    if (!cellSigma ||
      (cellSigma->GetNumberOfComponents() != 1 && cellSigma->GetNumberOfComponents() != 4))
    {
      vtkErrorMacro("the mesh has no cell array '"
        << this->CellConductivityArrayName
        << "' of 1 or 4 components (CellConductivityArrayName)");
      return 0;
    }
  }
  const int points = cellSigma ? cellSigma->GetNumberOfComponents() : 1;
  p.PointSigma.clear();
  if (points == 4)
  {
    p.PointSigma.assign(static_cast<size_t>(ncells) * 4, 0.0);
  }
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const double value = p.Labels->GetComponent(c, 0);
    const int label = static_cast<int>(std::lround(value));
    const auto ci = conditionIndex.find(label);
    p.CellCondition[c] = ci == conditionIndex.end() ? -1 : ci->second;
    const auto it = this->Conductivities.find(label);
    if (it == this->Conductivities.end() && cellSigma && p.CellCondition[c] < 0)
    {
      double mean = 0.0;
      for (int q = 0; q < points; ++q)
      {
        const double sigma = cellSigma->GetComponent(c, q);
        if (!(sigma >= 0.0 && std::isfinite(sigma)))
        {
          vtkErrorMacro("cell " << c << " (label " << label << ") has conductivity " << sigma
                                << " in '" << this->CellConductivityArrayName
                                << "'; expected a finite value >= 0 S/m");
          return 0;
        }
        if (points == 4)
        {
          p.PointSigma[c * 4 + q] = sigma;
        }
        mean += sigma / points;
      }
      p.CellSigma[c] = mean;
    }
    else if (it == this->Conductivities.end())
    {
      if (p.CellCondition[c] < 0)
      {
        vtkErrorMacro("label " << label << " (cell " << c
                               << ") has no conductivity (SetLabelConductivity)");
        return 0;
      }
      p.CellSigma[c] = 0.0; // a contact without a conductivity: metal, all nodes constrained
    }
    else
    {
      p.CellSigma[c] = it->second;
    }
    if (!p.PointSigma.empty() && (it != this->Conductivities.end() || p.CellCondition[c] >= 0))
    {
      std::fill_n(&p.PointSigma[c * 4], 4, p.CellSigma[c]);
    }
  }
  return 1;
}

void vtkDBSFieldSolver::NumberNodes(Problem& p)
{
  // The vertices, then (P2) the unique edges in the order of their keys.
  const vtkIdType ncells = p.NumberOfCells, npoints = p.NumberOfPoints;
  const int nloc = p.Local;
  std::vector<vtkIdType>& cellNodes = p.CellNodes;
  cellNodes.resize(static_cast<size_t>(ncells) * nloc);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const vtkIdType* pts;
    vtkIdType n;
    p.Input->GetCellPoints(c, n, pts);
    for (int a = 0; a < 4; ++a)
    {
      cellNodes[c * nloc + a] = pts[a];
    }
  }
  std::vector<uint64_t>& edges = p.Edges;
  if (p.Order == 2)
  {
    edges.resize(static_cast<size_t>(ncells) * 6);
    vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType c = begin; c < end; ++c)
      {
        for (int e = 0; e < 6; ++e)
        {
          edges[c * 6 + e] = EdgeKey(cellNodes[c * nloc + tetra::EdgeVertices[e][0]],
            cellNodes[c * nloc + tetra::EdgeVertices[e][1]]);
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
  p.NumberOfNodes = npoints + static_cast<vtkIdType>(edges.size());
  p.Vertices.resize(npoints);
  for (vtkIdType v = 0; v < npoints; ++v)
  {
    p.Input->GetPoint(v, p.Vertices[v].data());
  }
}

void vtkDBSFieldSolver::ComputeElementMatrices(Problem& p)
{
  // Exact stiffness matrices, in parallel: P1 one point (constant
  // gradients), P2 the 4-point degree-2 rule.
  const vtkIdType ncells = p.NumberOfCells;
  const int order = p.Order, nloc = p.Local;
  const int nq = order == 1 ? 1 : 4;
  const double qa = 0.5854101966249685, qb = 0.1381966011250105;
  const double ql[4][4] = { { qa, qb, qb, qb }, { qb, qa, qb, qb }, { qb, qb, qa, qb },
    { qb, qb, qb, qa } };
  const size_t nk = static_cast<size_t>(nloc) * nloc;
  p.ElementMatrices.assign(static_cast<size_t>(ncells) * nk, 0.0);
  p.CellVolume.assign(ncells, 0.0);
  p.CellDegenerate.assign(ncells, 0);
  vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
    double x[4][3], g[4][3], phi[10], dphi[10][3];
    for (vtkIdType c = begin; c < end; ++c)
    {
      if (p.CellSigma[c] <= 0.0)
      {
        continue;
      }
      double longest = 0.0;
      p.CellCorners(c, x);
      for (const auto& e : tetra::EdgeVertices)
      {
        double d2 = 0.0;
        for (int k = 0; k < 3; ++k)
        {
          d2 += (x[e[0]][k] - x[e[1]][k]) * (x[e[0]][k] - x[e[1]][k]);
        }
        longest = std::max(longest, d2);
      }
      const double det = tetra::BarycentricGradients(x, g);
      // Zero volume (coplanar corners): no gradient exists. Slivers with a
      // tiny but positive volume are kept: their matrices stay positive
      // semi-definite.
      if (!(std::abs(det) > 1e-13 * longest * std::sqrt(longest)) || !std::isfinite(det))
      {
        p.CellDegenerate[c] = 1;
        continue;
      }
      const double volume = std::abs(det) / 6.0;
      p.CellVolume[c] = volume;
      double* k = &p.ElementMatrices[c * nk];
      for (int q = 0; q < nq; ++q)
      {
        const double* l = order == 1 ? ql[0] : ql[q];
        tetra::Basis(order, l, g, phi, dphi);
        // P2 with conductivities per quadrature point: each point's own.
        const double sigma =
          order == 2 && !p.PointSigma.empty() ? p.PointSigma[c * 4 + q] : p.CellSigma[c];
        const double w = sigma * volume / nq;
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
    degenerate += p.CellDegenerate[c];
  }
  if (degenerate > 0)
  {
    vtkWarningMacro(<< degenerate << " tetrahedra of zero volume were left out of the assembly");
  }
}

int vtkDBSFieldSolver::MarkContactNodes(Problem& p)
{
  // Every node of a contact cell takes its condition; a node is active when
  // a contact or a conducting cell touches it.
  const vtkIdType ncells = p.NumberOfCells;
  const int nloc = p.Local;
  p.Outer = static_cast<int>(p.ConditionLabels.size());
  p.NodeCondition.assign(p.NumberOfNodes, -1);
  p.NodeActive.assign(p.NumberOfNodes, 0);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    const bool conducting = p.IsConducting(c);
    for (int a = 0; a < nloc; ++a)
    {
      const vtkIdType node = p.CellNodes[c * nloc + a];
      if (p.CellCondition[c] >= 0)
      {
        if (p.NodeCondition[node] >= 0 && p.NodeCondition[node] != p.CellCondition[c])
        {
          vtkErrorMacro("contact labels " << p.ConditionLabels[p.NodeCondition[node]] << " and "
                                          << p.ConditionLabels[p.CellCondition[c]]
                                          << " share node " << node << " (they touch)");
          return 0;
        }
        p.NodeCondition[node] = p.CellCondition[c];
        p.NodeActive[node] = 1;
      }
      if (conducting)
      {
        p.NodeActive[node] = 1;
      }
    }
  }
  return 1;
}

void vtkDBSFieldSolver::MarkOuterBoundary(Problem& p)
{
  // Boundary faces: sorted vertex triples that occur once over all cells.
  // Their nodes not already in a contact take the outer condition.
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
  const vtkIdType ncells = p.NumberOfCells;
  const int nloc = p.Local;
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
            f.v[k++] = p.CellNodes[c * nloc + a];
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
    if (j == i + 1 && p.IsConducting(faces[i].cell))
    {
      const vtkIdType c = faces[i].cell;
      for (int a = 0; a < nloc; ++a)
      {
        // Face nodes: the vertices other than the opposite one, and the
        // edges not touching it.
        const bool onFace = a < 4 ? a != faces[i].opposite
                                  : tetra::EdgeVertices[a - 4][0] != faces[i].opposite &&
            tetra::EdgeVertices[a - 4][1] != faces[i].opposite;
        const vtkIdType node = p.CellNodes[c * nloc + a];
        if (onFace && p.NodeCondition[node] < 0)
        {
          p.NodeCondition[node] = p.Outer;
        }
      }
    }
    i = j;
  }
}

int vtkDBSFieldSolver::NumberUnknowns(Problem& p)
{
  // Free nodes, then one unknown per floating label; Dirichlet nodes
  // (potential, current, outer) numbered separately.
  const vtkIdType nnodes = p.NumberOfNodes;
  const std::vector<int>& conditionType = p.ConditionType;
  p.Unknown.assign(nnodes, -1);
  p.Dirichlet.assign(nnodes, -1);
  int nfree = 0, ndir = 0;
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (!p.NodeActive[node])
    {
      continue;
    }
    const int cond = p.NodeCondition[node];
    if (cond < 0)
    {
      p.Unknown[node] = nfree++;
    }
    else if (cond == p.Outer || conditionType[cond] != 2)
    {
      p.Dirichlet[node] = ndir++;
    }
  }
  p.FloatingUnknown.assign(p.ConditionLabels.size(), -1);
  for (size_t k = 0; k < p.ConditionLabels.size(); ++k)
  {
    if (conditionType[k] == 2)
    {
      p.FloatingUnknown[k] = nfree++;
    }
  }
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    const int cond = p.NodeCondition[node];
    if (p.NodeActive[node] && cond >= 0 && cond != p.Outer && conditionType[cond] == 2)
    {
      p.Unknown[node] = p.FloatingUnknown[cond];
    }
  }
  if (nfree == 0)
  {
    vtkErrorMacro("every node of the mesh is constrained: there is no unknown to solve for");
    return 0;
  }
  p.DirichletNode.assign(ndir, 0);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (p.Dirichlet[node] >= 0)
    {
      p.DirichletNode[p.Dirichlet[node]] = static_cast<int>(node);
    }
  }
  if (ndir == 0)
  {
    vtkErrorMacro("no node carries a Dirichlet condition (the contact labels are not in the mesh"
                  " and the outer boundary is not grounded)");
    return 0;
  }
  p.NumberOfFree = nfree;
  p.NumberOfDirichlet = ndir;
  return 1;
}

int vtkDBSFieldSolver::AssembleSystem(Problem& p)
{
  // K_FF (A), K_FD (B) and K_DD (C) from the element matrices, which are
  // freed afterwards.
  using Triplet = Eigen::Triplet<double, int>;
  const vtkIdType ncells = p.NumberOfCells;
  const int nloc = p.Local, nfree = p.NumberOfFree, ndir = p.NumberOfDirichlet;
  const size_t nk = static_cast<size_t>(nloc) * nloc;
  std::vector<Triplet> tA, tB, tC;
  // The triplets, then the compressed matrix beside them: checked against
  // the process's memory limit before the first allocation (issue 18).
  std::uint64_t triplets = 0, bytes = 0;
  std::string memoryError;
  if (!dbs::CheckedMultiply(static_cast<std::uint64_t>(ncells), nk, triplets) ||
    !dbs::CheckedMultiply(triplets, 2 * sizeof(Triplet), bytes) ||
    !dbs::CheckAllocation(bytes,
      "the stiffness matrix of " + std::to_string(ncells) + " cells", memoryError))
  {
    vtkErrorMacro(<< (memoryError.empty() ? "the stiffness matrix size overflows" : memoryError));
    return 0;
  }
  tA.reserve(static_cast<size_t>(ncells) * nk);
  for (vtkIdType c = 0; c < ncells; ++c)
  {
    if (!p.IsConducting(c))
    {
      continue;
    }
    const double* k = &p.ElementMatrices[c * nk];
    const vtkIdType* nodes = &p.CellNodes[c * nloc];
    for (int a = 0; a < nloc; ++a)
    {
      const int ua = p.Unknown[nodes[a]], da = p.Dirichlet[nodes[a]];
      for (int b = 0; b < nloc; ++b)
      {
        const int ub = p.Unknown[nodes[b]], db = p.Dirichlet[nodes[b]];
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
  std::vector<double>().swap(p.ElementMatrices);
  p.A.resize(nfree, nfree);
  p.B.resize(nfree, ndir);
  p.C.resize(ndir, ndir);
  p.A.setFromTriplets(tA.begin(), tA.end());
  std::vector<Triplet>().swap(tA);
  p.B.setFromTriplets(tB.begin(), tB.end());
  p.C.setFromTriplets(tC.begin(), tC.end());
  // A free node without any conducting neighbour (e.g. a floating label of
  // metal only surrounded by insulation) would make A singular.
  for (int i = 0; i < nfree; ++i)
  {
    if (!(p.A.coeff(i, i) > 0.0))
    {
      vtkErrorMacro("unknown " << i << " has no conducting cell around it (a floating contact "
                                  "enclosed in insulation?): the system is singular");
      return 0;
    }
  }
  p.Bt = p.B.transpose();
  this->Unknowns = nfree;
  this->UpdateProgress(0.3);
  return 1;
}

int vtkDBSFieldSolver::PrepareLinearSolver(Problem& p)
{
  int backend = this->LinearSolver;
  if (backend == Automatic)
  {
    backend = p.NumberOfFree >= AutomaticMultigridUnknowns &&
        dbs::field::IsBackendAvailable(dbs::field::Backend::AlgebraicMultigrid)
      ? AlgebraicMultigrid
      : IncompleteCholesky;
  }
  this->LinearSolverUsed = backend;
  std::string message;
  p.Solver = dbs::field::NewLinearSolver(static_cast<dbs::field::Backend>(backend), message);
  if (!p.Solver)
  {
    vtkErrorMacro(<< message);
    return 0;
  }
  p.Solver->SetTolerance(this->Tolerance);
  p.Solver->SetMaximumIterations(this->MaximumIterations);
  // Between CG iterations: re-announce the progress now and then, so that an
  // observer can set AbortExecute (a stale interactive solve), and stop when
  // it has.
  p.Solver->SetInterruptionCheck([this](int iterations) {
    if (iterations % 16 == 0)
    {
      this->UpdateProgress(this->GetProgress());
    }
    return this->AbortExecute != 0;
  });
  if (!p.Solver->Factorize(p.A, message))
  {
    vtkErrorMacro("the linear solver failed: " << message);
    return 0;
  }
  return 1;
}

int vtkDBSFieldSolver::SolveContacts(Problem& p)
{
  const int ndir = p.NumberOfDirichlet;
  p.OuterValues = Vector::Zero(ndir);
  for (int d = 0; d < ndir; ++d)
  {
    if (p.NodeCondition[p.DirichletNode[d]] == p.Outer)
    {
      double x[3];
      p.NodePosition(p.DirichletNode[d], x);
      p.OuterValues[d] = this->BoundaryPotentialFunction
        ? this->BoundaryPotentialFunction->EvaluateFunction(x)
        : this->OuterBoundaryPotential;
    }
  }

  // The base solve: voltage-controlled contacts at their potentials,
  // current-controlled ones at 0 V.
  const size_t nconditions = p.ConditionLabels.size();
  std::vector<double>& values = p.Values;
  values.assign(nconditions, 0.0);
  std::vector<int> currentControlled;
  for (size_t k = 0; k < nconditions; ++k)
  {
    if (p.ConditionType[k] == 0)
    {
      values[k] = this->Conditions[p.ConditionLabels[k]].Value;
    }
    else if (p.ConditionType[k] == 1)
    {
      currentControlled.push_back(static_cast<int>(k));
    }
  }
  // One solve of K_FF u_F = -K_FD u_D, counted; a solve that does not
  // converge is an error.
  auto solve = [&](const std::vector<double>& labelValue, bool withOuter, Vector& uF,
                 Vector& uD) -> bool {
    const dbs::field::SolveReport report = p.Solve(labelValue, withOuter, uF, uD);
    ++this->Solves;
    this->Iterations += report.Iterations;
    this->Residual = std::max(this->Residual, report.RelativeResidual);
    if (report.Interrupted)
    {
      vtkErrorMacro(<< "aborted (AbortExecute) in linear solve " << this->Solves << " after "
                    << report.Iterations << " conjugate-gradient iterations; no field is returned");
      return false;
    }
    if (!report.Converged)
    {
      vtkErrorMacro(<< "the conjugate gradients (" << report.Preconditioner
                    << ") did not converge: relative residual " << report.RelativeResidual
                    << " after " << report.Iterations << " iterations (tolerance "
                    << this->Tolerance << ", limit " << this->MaximumIterations
                    << "); no field is returned");
      return false;
    }
    return true;
  };
  Vector& uF = p.UF;
  Vector& uD = p.UD;
  if (!solve(values, true, uF, uD))
  {
    return 0;
  }
  std::vector<double>& baseCurrents = p.Currents;
  double baseOuter;
  p.ContactCurrents(uF, uD, baseCurrents, baseOuter);
  const int m = static_cast<int>(currentControlled.size());
  if (m > 0)
  {
    // Superposition: unit solves give the transfer conductances G (A/V).
    std::vector<Vector> unitF(m), unitD(m);
    Eigen::MatrixXd G(m, m);
    Eigen::VectorXd rhs(m);
    for (int j = 0; j < m; ++j)
    {
      std::vector<double> unit(nconditions, 0.0);
      unit[currentControlled[j]] = 1.0;
      if (!solve(unit, false, unitF[j], unitD[j]))
      {
        return 0;
      }
      std::vector<double> unitCurrents;
      double unitOuter;
      p.ContactCurrents(unitF[j], unitD[j], unitCurrents, unitOuter);
      for (int i = 0; i < m; ++i)
      {
        G(i, j) = unitCurrents[currentControlled[i]];
      }
      this->UpdateProgress(0.3 + 0.6 * (j + 1) / m);
    }
    for (int i = 0; i < m; ++i)
    {
      rhs[i] = this->Conditions[p.ConditionLabels[currentControlled[i]]].Value -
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
    p.ContactCurrents(uF, uD, baseCurrents, baseOuter);
  }
  this->OuterCurrent = baseOuter;
  return 1;
}

void vtkDBSFieldSolver::CollectResults(Problem& p)
{
  // Node values, each contact's current and potential, the potential range.
  const vtkIdType nnodes = p.NumberOfNodes;
  p.NodeValue.assign(nnodes, NaN);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    if (p.Unknown[node] >= 0)
    {
      p.NodeValue[node] = p.UF[p.Unknown[node]];
    }
    else if (p.Dirichlet[node] >= 0)
    {
      p.NodeValue[node] = p.UD[p.Dirichlet[node]];
    }
  }
  for (size_t k = 0; k < p.ConditionLabels.size(); ++k)
  {
    double potential = p.Values[k];
    if (p.ConditionType[k] == 2)
    {
      potential = p.UF[p.FloatingUnknown[k]];
    }
    this->Results[p.ConditionLabels[k]] = ContactResult{ p.Currents[k], potential };
  }
  this->PotentialRange[0] = std::numeric_limits<double>::infinity();
  this->PotentialRange[1] = -std::numeric_limits<double>::infinity();
  for (double v : p.NodeValue)
  {
    if (std::isfinite(v))
    {
      this->PotentialRange[0] = std::min(this->PotentialRange[0], v);
      this->PotentialRange[1] = std::max(this->PotentialRange[1], v);
    }
  }
}

void vtkDBSFieldSolver::WriteOutput(const Problem& p, vtkUnstructuredGrid* output)
{
  // The mesh (P2: with the edge nodes, as VTK_QUADRATIC_TETRA), "potential"
  // at the nodes, "E", "|E|" and "conductivity" per cell, the volumes.
  const vtkIdType ncells = p.NumberOfCells, nnodes = p.NumberOfNodes;
  const int order = p.Order, nloc = p.Local;
  output->CopyStructure(p.Input);
  output->GetFieldData()->ShallowCopy(p.Input->GetFieldData());
  output->GetCellData()->AddArray(p.Labels);
  if (order == 2)
  {
    vtkNew<vtkPoints> points;
    points->SetDataTypeToDouble();
    points->SetNumberOfPoints(nnodes);
    for (vtkIdType node = 0; node < nnodes; ++node)
    {
      double x[3];
      p.NodePosition(node, x);
      points->SetPoint(node, x);
    }
    vtkNew<vtkCellArray> cells;
    cells->AllocateExact(ncells, ncells * 10);
    for (vtkIdType c = 0; c < ncells; ++c)
    {
      cells->InsertNextCell(10, &p.CellNodes[c * 10]);
    }
    output->SetPoints(points);
    output->SetCells(VTK_QUADRATIC_TETRA, cells);
  }
  vtkNew<vtkDoubleArray> potential;
  potential->SetName("potential");
  potential->SetNumberOfValues(nnodes);
  for (vtkIdType node = 0; node < nnodes; ++node)
  {
    potential->SetValue(node, p.NodeValue[node]);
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
      conductivity->SetValue(c, p.CellSigma[c]);
      if (p.IsConducting(c))
      {
        p.CellCorners(c, x);
        tetra::BarycentricGradients(x, g);
        tetra::Basis(order, centre, g, phi, dphi);
        for (int a = 0; a < nloc; ++a)
        {
          const double v = p.NodeValue[p.CellNodes[c * nloc + a]];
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
    this->ConductingVolume += p.CellVolume[c];
  }
  this->ActivatedVolume = this->IntegrateActivatedVolume(p);
}

namespace
{
/// Volume fraction of a tetrahedron where |E| >= t, E affine with corner
/// values e[4][3], by recursive octasection (Bey 1995: the 4 corner children
/// and the octahedron split along the 0-2 / 1-3 midpoint diagonal, all of
/// volume 1/8) to `depth` levels. A child is decided exactly when it can
/// be: |E| is convex, so max_corners |E| < t means none of it; and
/// |E(x)| >= |E(c)| - max_a |E_a - E(c)| (c the centroid), so that bound
/// >= t means all of it. Only children the surface |E| = t may cross are
/// split; at the last level the centroid decides.
double ActivatedFraction(const double e[4][3], double t, int depth)
{
  double centre[3] = { 0.0, 0.0, 0.0 };
  for (int a = 0; a < 4; ++a)
  {
    for (int k = 0; k < 3; ++k)
    {
      centre[k] += 0.25 * e[a][k];
    }
  }
  const double mc = std::sqrt(centre[0] * centre[0] + centre[1] * centre[1] + centre[2] * centre[2]);
  double maxCorner = 0.0, spread = 0.0;
  for (int a = 0; a < 4; ++a)
  {
    double m2 = 0.0, d2 = 0.0;
    for (int k = 0; k < 3; ++k)
    {
      m2 += e[a][k] * e[a][k];
      d2 += (e[a][k] - centre[k]) * (e[a][k] - centre[k]);
    }
    maxCorner = std::max(maxCorner, std::sqrt(m2));
    spread = std::max(spread, std::sqrt(d2));
  }
  if (maxCorner < t)
  {
    return 0.0;
  }
  if (mc - spread >= t)
  {
    return 1.0;
  }
  if (depth <= 0)
  {
    return mc >= t ? 1.0 : 0.0;
  }
  // Corners 0-3, then the midpoints 01 02 03 12 13 23 (indices 4-9).
  double n[10][3];
  static const int mid[6][2] = { { 0, 1 }, { 0, 2 }, { 0, 3 }, { 1, 2 }, { 1, 3 }, { 2, 3 } };
  for (int a = 0; a < 4; ++a)
  {
    for (int k = 0; k < 3; ++k)
    {
      n[a][k] = e[a][k];
    }
  }
  for (int m = 0; m < 6; ++m)
  {
    for (int k = 0; k < 3; ++k)
    {
      n[4 + m][k] = 0.5 * (e[mid[m][0]][k] + e[mid[m][1]][k]);
    }
  }
  static const int children[8][4] = { { 0, 4, 5, 6 }, { 4, 1, 7, 8 }, { 5, 7, 2, 9 },
    { 6, 8, 9, 3 }, { 4, 5, 6, 8 }, { 4, 5, 7, 8 }, { 5, 6, 8, 9 }, { 5, 7, 8, 9 } };
  double fraction = 0.0;
  for (const auto& child : children)
  {
    double ce[4][3];
    for (int a = 0; a < 4; ++a)
    {
      for (int k = 0; k < 3; ++k)
      {
        ce[a][k] = n[child[a]][k];
      }
    }
    fraction += 0.125 * ActivatedFraction(ce, t, depth - 1);
  }
  return fraction;
}
}

double vtkDBSFieldSolver::ActivatedVolumeOfCornerFields(vtkDataArray* cornerFields,
  vtkDataArray* volumes, double threshold, int subdivision)
{
  if (!cornerFields || !volumes || cornerFields->GetNumberOfComponents() != 12 ||
    volumes->GetNumberOfComponents() != 1 ||
    cornerFields->GetNumberOfTuples() != volumes->GetNumberOfTuples())
  {
    vtkGenericWarningMacro("ActivatedVolumeOfCornerFields: expected one 12-component tuple of "
                           "corner fields and one volume per cell");
    return -1.0;
  }
  if (!(threshold > 0.0) || subdivision < 0 || subdivision > 8)
  {
    vtkGenericWarningMacro("ActivatedVolumeOfCornerFields: threshold " << threshold
                           << " must be > 0 and subdivision " << subdivision << " in [0, 8]");
    return -1.0;
  }
  vtkSMPThreadLocal<double> partial(0.0);
  vtkSMPTools::For(0, volumes->GetNumberOfTuples(), [&](vtkIdType begin, vtkIdType end) {
    double& sum = partial.Local();
    double values[12], e[4][3];
    for (vtkIdType c = begin; c < end; ++c)
    {
      const double volume = volumes->GetComponent(c, 0);
      if (!(volume > 0.0))
      {
        continue;
      }
      cornerFields->GetTuple(c, values);
      for (int a = 0; a < 4; ++a)
      {
        for (int k = 0; k < 3; ++k)
        {
          e[a][k] = values[3 * a + k];
        }
      }
      sum += volume * ActivatedFraction(e, threshold, subdivision);
    }
  });
  double total = 0.0;
  for (double value : partial)
  {
    total += value;
  }
  return total;
}

double vtkDBSFieldSolver::IntegrateActivatedVolume(const Problem& p) const
{
  // E = -grad V is affine in a P2 cell (constant in P1): its corner values
  // determine it, and the VTA is the volume of {|E| >= threshold} of that
  // field, integrated cell by cell (ActivatedFraction), not the volume of
  // the cells whose centre value passes.
  const int order = p.Order, nloc = p.Local;
  const double t = this->VTAThreshold;
  const int depth = this->VTASubdivision;
  const vtkIdType ncells = p.NumberOfCells;
  vtkSMPThreadLocal<double> partial(0.0);
  vtkSMPTools::For(0, ncells, [&](vtkIdType begin, vtkIdType end) {
    double& sum = partial.Local();
    double x[4][3], g[4][3], phi[10], dphi[10][3], e[4][3];
    for (vtkIdType c = begin; c < end; ++c)
    {
      if (!p.IsConducting(c) || !(p.CellVolume[c] > 0.0))
      {
        continue;
      }
      p.CellCorners(c, x);
      tetra::BarycentricGradients(x, g);
      for (int corner = 0; corner < 4; ++corner)
      {
        double l[4] = { 0.0, 0.0, 0.0, 0.0 };
        l[corner] = 1.0;
        tetra::Basis(order, l, g, phi, dphi);
        for (int k = 0; k < 3; ++k)
        {
          e[corner][k] = 0.0;
        }
        for (int a = 0; a < nloc; ++a)
        {
          const double v = p.NodeValue[p.CellNodes[c * nloc + a]];
          for (int k = 0; k < 3; ++k)
          {
            e[corner][k] -= v * dphi[a][k];
          }
        }
      }
      sum += p.CellVolume[c] * ActivatedFraction(e, t, depth);
    }
  });
  double total = 0.0;
  for (double value : partial)
  {
    total += value;
  }
  return total;
}

void vtkDBSFieldSolver::KeepSolution(Problem& p)
{
  this->Last.reset(new Solution);
  this->Last->Order = p.Order;
  this->Last->Local = p.Local;
  this->Last->Vertices.swap(p.Vertices);
  this->Last->CellNodes.swap(p.CellNodes);
  this->Last->CellSigma.swap(p.CellSigma);
  this->Last->NodeValue.swap(p.NodeValue);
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
    const double det = tetra::BarycentricGradients(x, g);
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
          tetra::Basis(s.Order, l, g, phi, dphi);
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
