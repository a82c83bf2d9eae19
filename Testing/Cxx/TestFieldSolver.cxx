// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSFieldSolver against closed forms (method of exact solutions):
// concentric spheres and coaxial cylinders on structured Kuhn meshes of a box
// away from the singularity (P1 L2 order ~2, P2 ~3), a two-layer sphere with
// a conductivity jump on a radially mapped mesh (contrasts 1e-6 .. 1e6,
// maximum principle), a 0.1 mm encapsulation layer, contact currents and impedance against 4 pi sigma B,
// current-controlled and floating contacts, the resampler and VTA, the
// parametric field source, and the error cases.
#include "vtkDBSAnalyticPotential.h"
#include "vtkDBSFieldResampler.h"
#include "vtkDBSFieldSolver.h"
#include "vtkDBSLead.h"
#include "vtkDBSParametricFieldSource.h"
#include "vtkDBSTestUtilities.h"
#include "vtkDBSVoxelTetraMesher.h"

#include "vtkCellData.h"
#include "vtkCommand.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkImageData.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace
{
constexpr double Pi = 3.14159265358979323846;

/// Kuhn mesh of the box origin + [0, n h]^3 with labels from the voxel centres.
vtkSmartPointer<vtkUnstructuredGrid> Box(
  int n, double h, const double origin[3], const std::function<int(const double*)>& label)
{
  vtkNew<vtkImageData> image;
  image->SetDimensions(n, n, n);
  image->SetSpacing(h, h, h);
  image->SetOrigin(origin[0] + 0.5 * h, origin[1] + 0.5 * h, origin[2] + 0.5 * h);
  image->AllocateScalars(VTK_INT, 1);
  for (vtkIdType i = 0; i < image->GetNumberOfPoints(); ++i)
  {
    double x[3];
    image->GetPoint(i, x);
    image->GetPointData()->GetScalars()->SetComponent(i, 0, label(x));
  }
  vtkNew<vtkDBSVoxelTetraMesher> mesher;
  mesher->SetInputData(image);
  mesher->Update();
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->ShallowCopy(mesher->GetOutput());
  return grid;
}

/// Spherical wedge a <= r <= R, theta in [0.6, 1.4], phi in [0.2, 1.0]
/// (radially mapped Kuhn mesh, n cells per direction); label 1 for r < b,
/// 2 beyond (b on a grid plane when (b - a)/(R - a) n is an integer).
vtkSmartPointer<vtkUnstructuredGrid> Wedge(int n, double a, double b, double outer)
{
  const double o[3] = { 0.0, 0.0, 0.0 };
  auto grid = Box(n, 1.0 / n, o, [&](const double* u) { return a + u[0] * (outer - a) < b ? 1 : 2; });
  vtkPoints* points = grid->GetPoints();
  for (vtkIdType i = 0; i < points->GetNumberOfPoints(); ++i)
  {
    double u[3];
    points->GetPoint(i, u);
    const double r = a + u[0] * (outer - a), t = 0.6 + 0.8 * u[1], p = 0.2 + 0.8 * u[2];
    points->SetPoint(i, r * std::sin(t) * std::cos(p), r * std::sin(t) * std::sin(p), r * std::cos(t));
  }
  return grid;
}

struct Run
{
  double L2 = 0.0, H1 = 0.0;
  bool Ok = false;
  vtkIdType Unknowns = 0;
};

/// The solver on `mesh` (labels 1 and 2 with sigma1, sigma2) with Dirichlet
/// data from `exact` on the whole boundary, updated; `ok` says whether it solved.
vtkSmartPointer<vtkDBSFieldSolver> SolveExact(vtkUnstructuredGrid* mesh, int order,
  vtkDBSAnalyticPotential* exact, double sigma1, double sigma2, bool& ok)
{
  auto solver = vtkSmartPointer<vtkDBSFieldSolver>::New();
  solver->SetInputData(mesh);
  solver->SetOrder(order);
  solver->SetLabelConductivity(1, sigma1);
  solver->SetLabelConductivity(2, sigma2);
  solver->SetBoundaryPotentialFunction(exact);
  solver->SetTolerance(1e-12);
  ok = solver->GetExecutive()->Update() == 1;
  return solver;
}

/// The closed form of the two-layer sphere (sigma1 on a < r < b, sigma2 on b < r < R).
vtkSmartPointer<vtkDBSAnalyticPotential> TwoLayerSphere(
  double a, double b, double outer, double sigma1, double sigma2)
{
  auto exact = vtkSmartPointer<vtkDBSAnalyticPotential>::New();
  exact->SetKind(vtkDBSAnalyticPotential::TwoLayerSphere);
  exact->SetInnerRadius(a);
  exact->SetInterfaceRadius(b);
  exact->SetOuterRadius(outer);
  exact->SetInnerConductivity(sigma1);
  exact->SetOuterConductivity(sigma2);
  return exact;
}

Run Solve(vtkUnstructuredGrid* mesh, int order, vtkDBSAnalyticPotential* exact, double sigma1,
  double sigma2)
{
  Run run;
  auto solver = SolveExact(mesh, order, exact, sigma1, sigma2, run.Ok);
  double norms[4] = { 0, 0, 0, 0 };
  if (run.Ok && solver->ComputeErrorNorms(exact, norms))
  {
    run.L2 = norms[0] / norms[1];
    run.H1 = norms[2] / norms[3];
  }
  run.Unknowns = solver->GetNumberOfUnknowns();
  return run;
}

void TestConvergence(vtkDBSAnalyticPotential* exact, const double origin[3], const char* name)
{
  for (int order = 1; order <= 2; ++order)
  {
    const int n0 = order == 1 ? 4 : 2;
    Run coarse, fine;
    coarse = Solve(Box(n0, 1.0 / n0, origin, [](const double*) { return 1; }), order, exact, 0.2, 0.2);
    fine = Solve(Box(2 * n0, 0.5 / n0, origin, [](const double*) { return 1; }), order, exact, 0.2, 0.2);
    Run finer = Solve(Box(4 * n0, 0.25 / n0, origin, [](const double*) { return 1; }), order, exact, 0.2, 0.2);
    DBS_CHECK(coarse.Ok && fine.Ok && finer.Ok, name << " P" << order << " solves");
    const double l2 = std::log2(fine.L2 / finer.L2);
    const double h1 = std::log2(fine.H1 / finer.H1);
    std::cout << name << " P" << order << ": L2 " << coarse.L2 << " " << fine.L2 << " " << finer.L2
              << " (order " << l2 << "), H1 " << finer.H1 << " (order " << h1 << ")\n";
    DBS_CHECK(l2 > order + 0.8 && l2 < order + 1.3, name << " P" << order << " L2 order " << l2);
    DBS_CHECK(h1 > order - 0.2 && h1 < order + 0.4, name << " P" << order << " H1 order " << h1);
  }
}

void TestTwoLayer()
{
  const double a = 0.5, b = 1.0, outer = 2.0;
  for (double ratio : { 1e-6, 1e-2, 1.0, 1e2, 1e6 })
  {
    auto exact = TwoLayerSphere(a, b, outer, 0.2, 0.2 * ratio);
    double errors[2];
    for (int level = 0; level < 2; ++level)
    {
      const int n = 6 << level;
      auto mesh = Wedge(n, a, b, outer);
      bool ok = false;
      auto solver = SolveExact(mesh, 1, exact, 0.2, 0.2 * ratio, ok);
      DBS_CHECK(ok, "two-layer sphere, contrast " << ratio << ", n " << n);
      double norms[4];
      solver->ComputeErrorNorms(exact, norms);
      errors[level] = norms[0] / norms[1];
      // Maximum principle: boundary data lie in [0, 1].
      DBS_CHECK(solver->GetMinimumPotential() >= -1e-9 && solver->GetMaximumPotential() <= 1 + 1e-9,
        "maximum principle at contrast " << ratio << ": [" << solver->GetMinimumPotential() << ", "
                                         << solver->GetMaximumPotential() << "]");
      std::cout << "two-layer contrast " << ratio << " n " << n << ": L2 " << errors[level]
                << ", " << solver->GetNumberOfIterations() << " iterations, residual "
                << solver->GetResidual() << "\n";
    }
    DBS_CHECK(errors[1] < 0.35 * errors[0] && errors[1] < 0.03,
      "two-layer contrast " << ratio << " converges: " << errors[0] << " -> " << errors[1]);
  }
}

/// A 0.1 mm encapsulation layer around a contact (a = 0.6 mm, b = 0.7 mm,
/// ground at R = 2.6 mm, tissue 0.2 S/m): the chronic 0.1 S/m layer, and a
/// near-insulating scar (2e-4 S/m) that takes 99.6 % of the voltage drop in
/// 1/20 of the radial extent. One and two P1 cells across the layer: the
/// potential on the layer's outer surface, the L2 error and its order.
void TestEncapsulationLayer()
{
  const double a = 0.6, b = 0.7, outer = 2.6, tissue = 0.2;
  for (double layer : { 0.1, 2e-4 })
  {
    auto exact = TwoLayerSphere(a, b, outer, layer, tissue);
    double errors[2];
    for (int level = 0; level < 2; ++level)
    {
      const int n = 20 << level; // the interface on a grid plane: (b - a) / (R - a) n = 1, 2
      auto mesh = Wedge(n, a, b, outer);
      bool ok = false;
      auto solver = SolveExact(mesh, 1, exact, layer, tissue, ok);
      DBS_CHECK(ok, "encapsulation " << layer << " S/m, n " << n << " solves");
      if (!ok)
      {
        return;
      }
      double norms[4];
      solver->ComputeErrorNorms(exact, norms);
      errors[level] = norms[0] / norms[1];
      DBS_CHECK(solver->GetMinimumPotential() >= -1e-9 && solver->GetMaximumPotential() <= 1 + 1e-9,
        "maximum principle with encapsulation " << layer);
      // The nodes on the layer's outer surface r = b against V(b).
      vtkDataArray* v = solver->GetOutput()->GetPointData()->GetArray("potential");
      const double vb = exact->EvaluateFunction(b, 0.0, 0.0);
      double worst = 0.0;
      for (vtkIdType i = 0; i < mesh->GetNumberOfPoints(); ++i)
      {
        double x[3];
        mesh->GetPoint(i, x);
        if (std::abs(std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) - b) < 1e-9)
        {
          worst = std::max(worst, std::abs(v->GetComponent(i, 0) - vb));
        }
      }
      std::cout << "encapsulation " << layer << " S/m, n " << n << ": V(b) " << vb
                << ", worst node error " << worst << ", L2 " << errors[level] << ", "
                << solver->GetNumberOfIterations() << " iterations\n";
      DBS_CHECK(worst < 0.01, "encapsulation " << layer << " S/m, n " << n
                                                << ": V(b) off by " << worst << " (exact " << vb << ")");
    }
    const double order = std::log2(errors[0] / errors[1]);
    DBS_CHECK(order > 1.7 && order < 2.5, "encapsulation " << layer << " S/m: L2 order " << order);
  }
}

/// Wedge with the innermost cell layer as a contact (label 3): its current
/// against the closed form times the wedge's solid angle.
void TestContactCurrent()
{
  const int n = 24;
  const double a = 0.5, outer = 2.0;
  const double contactRadius = a + (outer - a) / n; // the contact's outer surface
  auto mesh = Wedge(n, a, 0.0, outer);
  vtkDataArray* labels = mesh->GetCellData()->GetArray("label");
  vtkNew<vtkDBSAnalyticPotential> exact;
  exact->SetInnerRadius(contactRadius);
  exact->SetOuterRadius(outer);
  exact->SetInnerPotential(-1.0);
  exact->SetInnerConductivity(0.2);
  for (vtkIdType c = 0; c < mesh->GetNumberOfCells(); ++c)
  {
    double bounds[6];
    mesh->GetCell(c)->GetBounds(bounds);
    double centre[3] = { 0, 0, 0 };
    vtkIdType npts;
    const vtkIdType* pts;
    mesh->GetCellPoints(c, npts, pts);
    double rmax = 0.0;
    for (int k = 0; k < 4; ++k)
    {
      double x[3];
      mesh->GetPoint(pts[k], x);
      rmax = std::max(rmax, std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]));
      centre[0] += x[0];
    }
    if (rmax < contactRadius + 1e-9)
    {
      labels->SetComponent(c, 0, 3);
    }
  }
  const double solidAngle = 0.8 * (std::cos(0.6) - std::cos(1.4));
  const double expected = exact->GetTotalCurrent() * solidAngle / (4 * Pi);

  vtkNew<vtkDBSFieldSolver> solver;
  solver->SetInputData(mesh);
  solver->SetOrder(2);
  solver->SetLabelConductivity(2, 0.2);
  solver->SetLabelPotential(3, -1.0);
  solver->SetBoundaryPotentialFunction(exact);
  DBS_CHECK(solver->GetExecutive()->Update() == 1, "contact solve");
  const double current = solver->GetContactCurrent(3);
  std::cout << "contact current " << current << " A, closed form " << expected << " A\n";
  DBS_CHECK(std::abs(current - expected) < 0.01 * std::abs(expected), "contact current");
  DBS_CHECK(std::abs(solver->GetContactImpedance(3) - (-1.0 / current)) < 1e-9 / std::abs(current),
    "impedance = V / I");

  // The same current prescribed: the contact comes back at -1 V.
  vtkNew<vtkDBSFieldSolver> controlled;
  controlled->SetInputData(mesh);
  controlled->SetOrder(2);
  controlled->SetLabelConductivity(2, 0.2);
  controlled->SetLabelCurrent(3, current);
  controlled->SetBoundaryPotentialFunction(exact);
  DBS_CHECK(controlled->GetExecutive()->Update() == 1, "current-controlled solve");
  DBS_CHECK_NEAR(controlled->GetContactPotential(3), -1.0, 1e-6, "current-controlled potential");
  DBS_CHECK_NEAR(controlled->GetContactCurrent(3), current, 1e-9 * std::abs(current),
    "current-controlled current");
  DBS_CHECK(controlled->GetNumberOfSolves() == 2, "one base and one unit solve");
}

void TestFloatingAndEdges()
{
  // Slab 0 <= x <= 2: contact (label 3) at x < 0.25 at 1 V, a floating block
  // (label 4) in the middle, insulating sides, ground at the far end only.
  const double o[3] = { 0.0, 0.0, 0.0 };
  auto mesh = Box(8, 0.25, o, [](const double* x) {
    if (x[0] < 0.25)
      return 3;
    if (x[0] > 0.75 && x[0] < 1.25 && x[1] > 0.5 && x[1] < 1.5 && x[2] > 0.5 && x[2] < 1.5)
      return 4;
    if (x[0] > 1.75)
      return 5;
    return 1;
  });
  vtkNew<vtkDBSFieldSolver> solver;
  solver->SetInputData(mesh);
  solver->GroundOuterBoundaryOff();
  solver->SetLabelConductivity(1, 0.2);
  solver->SetLabelPotential(3, 1.0);
  solver->SetLabelPotential(5, 0.0);
  solver->SetLabelFloating(4);
  DBS_CHECK(solver->GetExecutive()->Update() == 1, "floating solve");
  const double vf = solver->GetContactPotential(4);
  DBS_CHECK(vf > 0.0 && vf < 1.0, "floating potential between the contacts: " << vf);
  DBS_CHECK(std::abs(solver->GetContactCurrent(4)) < 1e-9 * std::abs(solver->GetContactCurrent(3)),
    "floating contact carries no net current");
  DBS_CHECK_NEAR(solver->GetContactCurrent(3), -solver->GetContactCurrent(5),
    1e-8 * std::abs(solver->GetContactCurrent(3)), "current conservation");
  // Every node of the floating block has its potential.
  vtkDataArray* v = solver->GetOutput()->GetPointData()->GetArray("potential");
  vtkDataArray* labels = solver->GetOutput()->GetCellData()->GetArray("label");
  double spread = 0.0;
  for (vtkIdType c = 0; c < mesh->GetNumberOfCells(); ++c)
  {
    if (labels->GetComponent(c, 0) == 4)
    {
      vtkIdType npts;
      const vtkIdType* pts;
      solver->GetOutput()->GetCellPoints(c, npts, pts);
      for (vtkIdType k = 0; k < npts; ++k)
      {
        spread = std::max(spread, std::abs(v->GetComponent(pts[k], 0) - vf));
      }
    }
  }
  DBS_CHECK(spread < 1e-12, "floating block equipotential, spread " << spread);
  DBS_CHECK(solver->GetMinimumPotential() >= -1e-12 && solver->GetMaximumPotential() <= 1 + 1e-12,
    "maximum principle with a floating contact");

  // Contact touching the outer boundary (label 3 is on the x = 0 face) with
  // the boundary grounded: the contact keeps its potential.
  vtkNew<vtkDBSFieldSolver> touching;
  touching->SetInputData(mesh);
  touching->SetLabelConductivity(1, 0.2);
  touching->SetLabelConductivity(5, 0.2);
  touching->SetLabelConductivity(4, 0.0);
  touching->SetLabelPotential(3, 2.0);
  DBS_CHECK(touching->GetExecutive()->Update() == 1, "contact on the outer boundary");
  DBS_CHECK_NEAR(touching->GetMaximumPotential(), 2.0, 1e-12, "contact keeps its potential");

  // Zero amplitude: zero field, not an error.
  vtkNew<vtkDBSFieldSolver> zero;
  zero->SetInputData(mesh);
  zero->SetLabelConductivity(1, 0.2);
  zero->SetLabelConductivity(4, 0.2);
  zero->SetLabelConductivity(5, 0.2);
  zero->SetLabelPotential(3, 0.0);
  DBS_CHECK(zero->GetExecutive()->Update() == 1, "zero amplitude");
  DBS_CHECK(zero->GetMaximumPotential() == 0.0 && zero->GetMinimumPotential() == 0.0,
    "zero amplitude gives zero potential");
  DBS_CHECK(zero->GetActivatedVolume() == 0.0, "zero amplitude activates nothing");

  // Extreme conductivity contrast inside the slab (1e-6 vs 1e6 S/m).
  vtkNew<vtkDBSFieldSolver> stiff;
  stiff->SetInputData(mesh);
  stiff->SetLabelConductivity(1, 1e-6);
  stiff->SetLabelConductivity(4, 1e6);
  stiff->SetLabelConductivity(5, 1.0);
  stiff->SetLabelPotential(3, 1.0);
  stiff->SetMaximumIterations(5000);
  DBS_CHECK(stiff->GetExecutive()->Update() == 1, "contrast 1e12 converges");
  DBS_CHECK(stiff->GetMinimumPotential() >= -1e-9 && stiff->GetMaximumPotential() <= 1 + 1e-9,
    "maximum principle at contrast 1e12");
}

void TestErrors()
{
  const double o[3] = { 0.0, 0.0, 0.0 };
  auto mesh = Box(3, 1.0, o, [](const double* x) { return x[0] < 1 ? 3 : 1; });
  vtkNew<dbstest::MessageCollector> messages;
  {
    vtkNew<vtkDBSFieldSolver> solver;
    messages->Watch(solver);
    solver->SetInputData(mesh);
    solver->SetLabelConductivity(1, 0.2);
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "all contacts off fails");
    DBS_CHECK(messages->ErrorContains("nothing to solve"), "says nothing to solve");
    solver->SetLabelCurrent(3, 1e-3);
    solver->GroundOuterBoundaryOff();
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "no reference fails");
    DBS_CHECK(messages->ErrorContains("no reference potential"), "says no reference");
    solver->RemoveAllLabelConditions();
    solver->GroundOuterBoundaryOn();
    solver->SetLabelPotential(3, 1.0);
    solver->RemoveAllLabelConductivities();
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "missing conductivity fails");
    DBS_CHECK(messages->ErrorContains("label 1"), "names the label without conductivity");
    solver->SetLabelConductivity(1, -1.0);
    DBS_CHECK(messages->ErrorContains("must be finite and >= 0"), "negative conductivity refused");
    solver->SetLabelConductivity(1, std::numeric_limits<double>::quiet_NaN());
    DBS_CHECK(solver->GetLabelConductivity(1) == -1.0, "NaN conductivity not stored");
    solver->SetLabelConductivity(1, 0.2);
    solver->SetTolerance(1e-15);
    solver->SetMaximumIterations(1);
    auto big = Box(8, 0.25, o, [](const double* x) { return x[0] < 0.25 ? 3 : 1; });
    solver->SetInputData(big);
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "unconverged solve fails");
    DBS_CHECK(messages->ErrorContains("did not converge"), "says it did not converge");
    DBS_CHECK(solver->GetOutput()->GetNumberOfCells() == 0, "no field returned unconverged");
  }
  {
    vtkNew<vtkUnstructuredGrid> bad;
    bad->DeepCopy(mesh);
    bad->GetCellData()->RemoveArray("label");
    vtkNew<vtkDBSFieldSolver> solver;
    messages->Watch(solver);
    solver->SetInputData(bad);
    solver->SetLabelPotential(3, 1.0);
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "missing label array fails");
    DBS_CHECK(messages->ErrorContains("\"label\""), "names the label array");
    vtkNew<vtkUnstructuredGrid> hex;
    hex->DeepCopy(mesh);
    const vtkIdType quad[4] = { 0, 1, 2, 3 };
    hex->InsertNextCell(VTK_QUAD, 4, quad);
    vtkDataArray* labels = hex->GetCellData()->GetArray("label");
    labels->InsertNextTuple1(1);
    solver->SetInputData(hex);
    DBS_CHECK(solver->GetExecutive()->Update() == 0, "non-tetrahedral cell fails");
    DBS_CHECK(messages->ErrorContains("only linear tetrahedra"), "names the cell type");
  }
  {
    // A zero-volume tetrahedron (four coplanar points) is left out with a warning.
    vtkNew<vtkUnstructuredGrid> flat;
    flat->DeepCopy(mesh);
    const vtkIdType ids[4] = { 0, 1, 2, 3 };
    const vtkIdType p0 = flat->GetPoints()->InsertNextPoint(0.3, 0.3, 0.3);
    const vtkIdType p1 = flat->GetPoints()->InsertNextPoint(0.6, 0.3, 0.3);
    const vtkIdType p2 = flat->GetPoints()->InsertNextPoint(0.3, 0.6, 0.3);
    const vtkIdType p3 = flat->GetPoints()->InsertNextPoint(0.6, 0.6, 0.3);
    (void)ids;
    const vtkIdType cell[4] = { p0, p1, p2, p3 };
    flat->InsertNextCell(VTK_TETRA, 4, cell);
    flat->GetCellData()->GetArray("label")->InsertNextTuple1(1);
    vtkNew<vtkDBSFieldSolver> solver;
    messages->Watch(solver);
    solver->SetInputData(flat);
    solver->SetLabelConductivity(1, 0.2);
    solver->SetLabelPotential(3, 1.0);
    // Its four points touch no other cell: no potential (NaN) there, and
    // the solve itself succeeds.
    const int ok = solver->GetExecutive()->Update();
    DBS_CHECK(ok == 1, "a zero-volume cell does not stop the solve");
    DBS_CHECK(!messages->Warnings.empty(), "the zero-volume cell is reported");
    DBS_CHECK(std::isnan(solver->GetOutput()->GetPointData()->GetArray("potential")->GetComponent(p0, 0)),
      "its isolated nodes have no potential");
  }
}

/// An observer that sets AbortExecute once progress passes `at`.
class AbortAt : public vtkCommand
{
public:
  static AbortAt* New() { return new AbortAt; }
  void Execute(vtkObject* caller, unsigned long, void* data) override
  {
    ++this->Calls;
    if (*static_cast<double*>(data) >= this->At)
    {
      static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1);
    }
  }
  double At = 0.0;
  int Calls = 0;
};

/// AbortExecute set from a progress observer stops the solve between CG
/// iterations: an error that says "aborted", no output, fewer iterations than
/// the finished solve; the same solver then runs to the end again.
void TestAbort()
{
  const double o[3] = { 0.0, 0.0, 0.0 };
  auto mesh = Box(16, 0.25, o, [](const double* x) { return x[0] < 0.5 ? 3 : 1; });
  vtkNew<dbstest::MessageCollector> messages;
  vtkNew<vtkDBSFieldSolver> solver;
  messages->Watch(solver);
  solver->SetInputData(mesh);
  solver->SetOrder(2);
  solver->SetLabelConductivity(1, 0.2);
  solver->SetLabelPotential(3, 1.0);
  solver->SetTolerance(1e-12);
  DBS_CHECK(solver->GetExecutive()->Update() == 1, "the full solve runs");
  const int fullIterations = solver->GetNumberOfIterations();
  DBS_CHECK(fullIterations > 16, "the full solve needs more than 16 iterations (" << fullIterations << ")");

  vtkNew<AbortAt> abort;
  abort->At = 0.3; // the solve starts at 0.3: abort in the first CG iterations
  const unsigned long tag = solver->AddObserver(vtkCommand::ProgressEvent, abort);
  solver->Modified();
  DBS_CHECK(solver->GetExecutive()->Update() == 0, "an aborted solve fails");
  DBS_CHECK(messages->ErrorContains("aborted"), "says aborted");
  DBS_CHECK(solver->GetOutput()->GetNumberOfCells() == 0, "no field after an abort");
  DBS_CHECK(solver->GetNumberOfIterations() < fullIterations,
    "stopped early (" << solver->GetNumberOfIterations() << " of " << fullIterations << " iterations)");

  solver->RemoveObserver(tag);
  solver->Modified();
  DBS_CHECK(solver->GetExecutive()->Update() == 1, "runs again after an abort");
  DBS_CHECK(solver->GetNumberOfIterations() == fullIterations, "same iterations as before");
}

void TestResampler()
{
  const double origin[3] = { 1.0, 1.0, 1.0 };
  vtkNew<vtkDBSAnalyticPotential> exact;
  exact->SetInnerRadius(0.5);
  exact->SetOuterRadius(4.0);
  auto mesh = Box(8, 0.125, origin, [](const double*) { return 1; });
  vtkNew<vtkDBSFieldSolver> solver;
  solver->SetInputData(mesh);
  solver->SetOrder(2);
  solver->SetLabelConductivity(1, 0.2);
  solver->SetBoundaryPotentialFunction(exact);
  solver->SetVTAThreshold(0.12);
  DBS_CHECK(solver->GetExecutive()->Update() == 1, "resampler: solve");
  vtkNew<vtkImageData> grid;
  grid->SetDimensions(21, 21, 21);
  grid->SetSpacing(0.05, 0.05, 0.05);
  grid->SetOrigin(1.0, 1.0, 1.0);
  vtkNew<vtkDBSFieldResampler> resampler;
  resampler->SetInputData(grid);
  resampler->SetSourceConnection(solver->GetOutputPort());
  resampler->SetVTAThreshold(0.12);
  resampler->Update();
  double worst = 0.0;
  vtkImageData* v = resampler->GetPotentialOutput();
  for (vtkIdType i = 0; i < v->GetNumberOfPoints(); ++i)
  {
    double x[3];
    v->GetPoint(i, x);
    worst = std::max(worst, std::abs(v->GetPointData()->GetScalars()->GetComponent(i, 0) -
                              exact->EvaluateFunction(x)));
  }
  DBS_CHECK(resampler->GetNumberOfCoveredVoxels() == 21 * 21 * 21, "every voxel located");
  DBS_CHECK(worst < 2e-4, "resampled P2 potential error " << worst);
  // |E| of the exact field is B / r^2 with B = 1 / (1/a - 1/R): the VTA is
  // the part of the box with r <= sqrt(B / 0.12), near the corner (1, 1, 1).
  const double solverVolume = solver->GetActivatedVolume();
  const double imageVolume = resampler->GetActivatedVolume();
  std::cout << "VTA: cells " << solverVolume << " mm^3, image " << imageVolume << " mm^3\n";
  DBS_CHECK(solverVolume > 0.0 && solverVolume < 1.0, "part of the box is activated");
  DBS_CHECK(std::abs(imageVolume - solverVolume) < 0.15 * solverVolume + 0.02,
    "image VTA close to the cell VTA");
}

void TestParametricSource()
{
  vtkNew<vtkDBSLead> lead;
  DBS_CHECK(lead->SetModelName("Medtronic 3389"), "3389 model");
  lead->SetTarget(0, 0, 0);
  lead->SetEntry(0, 0, 50);
  lead->SetContact(1, vtkDBSLead::Cathode, -2.0, vtkDBSLead::Volt);
  vtkNew<vtkImageData> grid;
  grid->SetDimensions(21, 21, 41);
  grid->SetSpacing(0.5, 0.5, 0.5);
  grid->SetOrigin(-5, -5, -5);
  vtkNew<vtkDBSParametricFieldSource> source;
  source->SetInputData(grid);
  source->AddLead(lead);
  source->Update();
  DBS_CHECK(source->GetNumberOfActiveContacts() == 1, "one active contact");
  // Contact 1 of a 3389 spans 3.5 .. 5.0 mm from the tip: centre at z = 4.25.
  double range[2];
  source->GetOutput()->GetPointData()->GetScalars()->GetRange(range);
  DBS_CHECK_NEAR(range[0], 0.25, 1e-5, "nearest voxel centre 0.25 mm from the contact centre");
  source->SetProfile(vtkDBSParametricFieldSource::PointSource);
  source->Update();
  double x[3] = { 3.0, 0.0, 4.25 };
  const double* o = grid->GetOrigin();
  const int ijk[3] = { static_cast<int>((x[0] - o[0]) / 0.5), static_cast<int>((x[1] - o[1]) / 0.5),
    static_cast<int>(std::lround((x[2] - o[2]) / 0.5)) };
  (void)ijk;
  vtkIdType id = grid->FindPoint(3.0, 0.0, 4.5);
  const double value = source->GetOutput()->GetPointData()->GetScalars()->GetComponent(id, 0);
  const double expected = 2.0 * 0.635 / (3.0 * 3.0 + 0.25 * 0.25);
  DBS_CHECK_NEAR(value, expected, 1e-4, "point-source |E| = U r0 / r^2");
  lead->SetContact(1, vtkDBSLead::Off, 0.0, vtkDBSLead::Volt);
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(source);
  DBS_CHECK(source->GetExecutive()->Update() == 0, "no active contact fails");
  DBS_CHECK(messages->ErrorContains("no active contact"), "says so");
}
} // namespace

int TestFieldSolver(int, char*[])
{
  {
    vtkNew<vtkDBSAnalyticPotential> spheres;
    spheres->SetInnerRadius(0.5);
    spheres->SetOuterRadius(4.0);
    const double origin[3] = { 1.0, 1.0, 1.0 };
    TestConvergence(spheres, origin, "concentric spheres");
    vtkNew<vtkDBSAnalyticPotential> cylinders;
    cylinders->SetKind(vtkDBSAnalyticPotential::CoaxialCylinders);
    cylinders->SetInnerRadius(0.5);
    cylinders->SetOuterRadius(4.0);
    const double corigin[3] = { 1.0, 0.5, 0.0 };
    TestConvergence(cylinders, corigin, "coaxial cylinders");
  }
  TestTwoLayer();
  TestEncapsulationLayer();
  TestContactCurrent();
  TestFloatingAndEdges();
  TestErrors();
  TestAbort();
  TestResampler();
  TestParametricSource();
  return dbstest::Summary("TestFieldSolver");
}

int main(int argc, char* argv[])
{
  return TestFieldSolver(argc, argv);
}
