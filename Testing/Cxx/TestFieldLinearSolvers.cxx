// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSFieldSolver's linear solvers against each other on nested structured
// Kuhn meshes of one labelled box (a 1 V contact, a floating contact, an
// insulating block, a region of conductivity contrast 1e6 or 1e-6, grounded
// outer boundary): the algebraic-multigrid (hypre) and PETSc back ends give
// the incomplete-Cholesky back end's potential and impedance to solver
// tolerance; AMG's iteration count stays nearly flat over three nested
// refinements while incomplete Cholesky's grows; abort works with each back
// end; a current-controlled contact (superposition) agrees; the automatic
// choice takes IC on a small mesh and AMG on a large one; a solver outside
// the enum is rejected.
//
// Run with the argument "petsc" (ctest runs it so, also under mpirun -n 2),
// only the PETSc comparison runs: every rank builds the same meshes and the
// reference solve, the PETSc solve is distributed over the ranks.
#include "vtkDBSFieldSolver.h"
#include "vtkDBSTestUtilities.h"
#include "vtkDBSVoxelTetraMesher.h"

#include "vtkCommand.h"
#include "vtkDataArray.h"
#include "vtkExecutive.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnstructuredGrid.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>

namespace
{
enum Label
{
  Tissue = 1,
  Contact = 2,
  Insulator = 3,
  Floating = 4,
  Contrast = 5
};

/// The label of the coarse 8^3 cell (i, j, k) of the unit box: every finer
/// mesh resolves exactly the same regions (nested geometry).
int CoarseLabel(int i, int j, int k)
{
  if (i >= 3 && i <= 4 && j >= 3 && j <= 4 && k >= 2 && k <= 3)
  {
    return Contact;
  }
  if (i >= 3 && i <= 4 && j >= 3 && j <= 4 && k == 5)
  {
    return Floating;
  }
  if (i == 1 && j >= 2 && j <= 5 && k >= 2 && k <= 5)
  {
    return Insulator;
  }
  if (i == 6 && j >= 1 && j <= 6 && k >= 1 && k <= 6)
  {
    return Contrast;
  }
  return Tissue;
}

/// Kuhn mesh of [0, 1]^3 mm with n = 8 * refinement cells per direction.
vtkSmartPointer<vtkUnstructuredGrid> Box(int refinement)
{
  const int n = 8 * refinement;
  const double h = 1.0 / n;
  vtkNew<vtkImageData> image;
  image->SetDimensions(n, n, n);
  image->SetSpacing(h, h, h);
  image->SetOrigin(0.5 * h, 0.5 * h, 0.5 * h);
  image->AllocateScalars(VTK_INT, 1);
  vtkDataArray* labels = image->GetPointData()->GetScalars();
  for (int k = 0; k < n; ++k)
  {
    for (int j = 0; j < n; ++j)
    {
      for (int i = 0; i < n; ++i)
      {
        labels->SetComponent((k * n + j) * n + i, 0,
          CoarseLabel(i / refinement, j / refinement, k / refinement));
      }
    }
  }
  vtkNew<vtkDBSVoxelTetraMesher> mesher;
  mesher->SetInputData(image);
  mesher->Update();
  auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
  grid->ShallowCopy(mesher->GetOutput());
  return grid;
}

struct Result
{
  bool Ok = false;
  int Iterations = 0;
  double Impedance = 0.0;
  double FloatingPotential = 0.0;
  vtkIdType Unknowns = 0;
  vtkSmartPointer<vtkDataArray> Potential;
};

vtkSmartPointer<vtkDBSFieldSolver> NewSolver(
  vtkUnstructuredGrid* mesh, int solver, double contrast, int order)
{
  auto field = vtkSmartPointer<vtkDBSFieldSolver>::New();
  field->SetInputData(mesh);
  field->SetOrder(order);
  field->SetLinearSolver(solver);
  field->SetTolerance(1e-10);
  field->SetLabelConductivity(Tissue, 0.2);
  field->SetLabelConductivity(Insulator, 0.0);
  field->SetLabelConductivity(Contrast, 0.2 * contrast);
  field->SetLabelPotential(Contact, 1.0);
  field->SetLabelFloating(Floating);
  return field;
}

Result Solve(vtkUnstructuredGrid* mesh, int solver, double contrast, int order = 1)
{
  Result r;
  auto field = NewSolver(mesh, solver, contrast, order);
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(field);
  r.Ok = field->GetExecutive()->Update() == 1;
  for (const auto& e : messages->Errors)
  {
    std::cerr << "solver " << solver << ": " << e << std::endl;
  }
  r.Iterations = field->GetNumberOfIterations();
  r.Impedance = field->GetContactImpedance(Contact);
  r.FloatingPotential = field->GetContactPotential(Floating);
  r.Unknowns = field->GetNumberOfUnknowns();
  r.Potential = field->GetOutput()->GetPointData()->GetArray("potential");
  return r;
}

/// Largest |difference| of two potential arrays over nodes with a value
/// (V; the contact is at 1 V), -1 when they do not match in size.
double PotentialDifference(const Result& a, const Result& b)
{
  if (!a.Potential || !b.Potential ||
    a.Potential->GetNumberOfTuples() != b.Potential->GetNumberOfTuples())
  {
    return -1.0;
  }
  double worst = 0.0;
  for (vtkIdType i = 0; i < a.Potential->GetNumberOfTuples(); ++i)
  {
    const double u = a.Potential->GetTuple1(i), v = b.Potential->GetTuple1(i);
    if (std::isnan(u) != std::isnan(v))
    {
      return 1.0; // one has a value where the other has none
    }
    if (!std::isnan(u))
    {
      worst = std::max(worst, std::abs(u - v));
    }
  }
  return worst;
}

/// The same answer as the reference to the solver tolerance: potentials to
/// 1e-7 V (tolerance 1e-10 on the scaled residual, times the condition
/// number of a few thousand), impedance and floating potential to 1e-7
/// relative.
void CheckSame(const Result& test, const Result& reference, const std::string& what)
{
  DBS_CHECK(test.Ok && reference.Ok, what << ": both solve");
  if (!test.Ok || !reference.Ok)
  {
    return;
  }
  const double dv = PotentialDifference(test, reference);
  DBS_CHECK(dv >= 0.0 && dv < 1e-7, what << ": potentials agree (max |dV| " << dv << " V)");
  DBS_CHECK(std::abs(test.Impedance / reference.Impedance - 1.0) < 1e-7,
    what << ": impedance " << test.Impedance << " vs " << reference.Impedance << " ohm");
  DBS_CHECK(std::abs(test.FloatingPotential - reference.FloatingPotential) < 1e-7,
    what << ": floating contact " << test.FloatingPotential << " vs "
         << reference.FloatingPotential << " V");
  DBS_CHECK(std::isfinite(reference.Impedance) && reference.Impedance > 0.0,
    what << ": a positive impedance (" << reference.Impedance << ")");
  DBS_CHECK(reference.FloatingPotential > 0.0 && reference.FloatingPotential < 1.0,
    what << ": the floating contact lies between ground and the contact ("
         << reference.FloatingPotential << " V)");
}

/// AMG against IC on three nested meshes, at both contrasts; AMG's
/// iterations nearly flat, IC's growing.
void TestAlgebraicMultigrid()
{
  for (double contrast : { 1e6, 1e-6 })
  {
    int amgIterations[3] = { 0, 0, 0 }, icIterations[3] = { 0, 0, 0 };
    for (int level = 0; level < 3; ++level)
    {
      auto mesh = Box(1 << level);
      const Result ic = Solve(mesh, vtkDBSFieldSolver::IncompleteCholesky, contrast);
      const Result amg = Solve(mesh, vtkDBSFieldSolver::AlgebraicMultigrid, contrast);
      CheckSame(amg, ic,
        "AMG vs IC, contrast " + std::to_string(contrast) + ", n = " + std::to_string(8 << level));
      amgIterations[level] = amg.Iterations;
      icIterations[level] = ic.Iterations;
      std::cout << "contrast " << contrast << " unknowns " << ic.Unknowns << ": IC "
                << ic.Iterations << " iterations, AMG " << amg.Iterations << std::endl;
    }
    const double amgRatio = static_cast<double>(amgIterations[2]) / amgIterations[0];
    const double icRatio = static_cast<double>(icIterations[2]) / icIterations[0];
    // Nearly flat: a few iterations more over 64x the unknowns (the coarsest
    // mesh, 300 unknowns, is solved almost exactly by its few levels), while
    // IC's count grows about 2x per halving of h.
    DBS_CHECK(amgIterations[0] > 0 && amgIterations[2] - amgIterations[0] <= 8 && amgRatio <= 2.0,
      "AMG iterations nearly flat over 64x the unknowns (" << amgIterations[0] << " -> "
                                                           << amgIterations[2] << ")");
    DBS_CHECK(icRatio >= 3.0 && icRatio > 1.5 * amgRatio,
      "IC's iterations grow faster than AMG's (IC " << icIterations[0] << " -> " << icIterations[2]
                                                   << ")");
  }
  // P2 on the middle mesh.
  auto mesh = Box(2);
  CheckSame(Solve(mesh, vtkDBSFieldSolver::AlgebraicMultigrid, 1e6, 2),
    Solve(mesh, vtkDBSFieldSolver::IncompleteCholesky, 1e6, 2), "AMG vs IC, P2");
}

/// Automatic: incomplete Cholesky below AutomaticMultigridUnknowns free
/// unknowns, multigrid from there on (where this build has hypre).
void TestAutomatic()
{
  for (int refinement : { 1, 3 })
  {
    auto mesh = Box(refinement);
    auto field = NewSolver(mesh, vtkDBSFieldSolver::Automatic, 1.0, 2);
    DBS_CHECK(field->GetExecutive()->Update() == 1, "automatic: solves");
    const bool large = field->GetNumberOfUnknowns() >= vtkDBSFieldSolver::AutomaticMultigridUnknowns;
    DBS_CHECK(large == (refinement == 3),
      "automatic: the test meshes lie on both sides of the switch (" << field->GetNumberOfUnknowns()
                                                                    << " unknowns)");
    const int expected = large ? vtkDBSFieldSolver::AlgebraicMultigrid
                               : vtkDBSFieldSolver::IncompleteCholesky;
    DBS_CHECK(field->GetLinearSolverUsed() == expected,
      "automatic at " << field->GetNumberOfUnknowns() << " unknowns used back end "
                      << field->GetLinearSolverUsed() << ", expected " << expected);
    auto same = NewSolver(mesh, expected, 1.0, 2);
    same->Update();
    DBS_CHECK(same->GetNumberOfIterations() == field->GetNumberOfIterations(),
      "automatic: the same iterations as the back end it chose");
  }
}

class AbortAfter : public vtkCommand
{
public:
  static AbortAfter* New() { return new AbortAfter; }
  void Execute(vtkObject* caller, unsigned long, void* data) override
  {
    if (*static_cast<double*>(data) >= 0.3)
    {
      static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1);
    }
  }
};

/// AbortExecute set by a progress observer stops the solve of each back end.
void TestAbort(int solver, const char* name)
{
  auto mesh = Box(2);
  auto field = NewSolver(mesh, solver, 1.0, 2);
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(field);
  vtkNew<AbortAfter> abort;
  field->AddObserver(vtkCommand::ProgressEvent, abort);
  DBS_CHECK(field->GetExecutive()->Update() == 0, name << ": an aborted solve fails");
  DBS_CHECK(messages->ErrorContains("aborted"), name << ": says aborted");
  DBS_CHECK(field->GetOutput()->GetNumberOfCells() == 0, name << ": no field after an abort");
}

void TestSetter()
{
  vtkNew<vtkDBSFieldSolver> field;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(field);
  field->SetLinearSolver(vtkDBSFieldSolver::PETSc);
  field->SetLinearSolver(7);
  DBS_CHECK(field->GetLinearSolver() == vtkDBSFieldSolver::PETSc, "7 is rejected, not stored");
  DBS_CHECK(messages->ErrorContains("linear solver 7"), "the error names the value");
  DBS_CHECK(std::string(field->GetLinearSolverAsString()) == "petsc", "the name");
  DBS_CHECK(vtkDBSFieldSolver::IsLinearSolverAvailable(vtkDBSFieldSolver::IncompleteCholesky),
    "IC is always built");
  DBS_CHECK(!vtkDBSFieldSolver::IsLinearSolverAvailable(4), "4 is no solver");
  DBS_CHECK(vtkDBSFieldSolver::IsLinearSolverAvailable(vtkDBSFieldSolver::Automatic),
    "the automatic choice is always available (IC without hypre)");
  field->SetLinearSolver(vtkDBSFieldSolver::Automatic);
  DBS_CHECK(std::string(field->GetLinearSolverAsString()) == "auto", "the automatic name");
  DBS_CHECK(field->GetLinearSolverUsed() == -1, "no back end used before an update");
}

/// A current-controlled contact (superposition: a base solve and a unit
/// solve through the same preconditioner) gives IC's contact potential.
void TestCurrentControlled(int solver, const char* name)
{
  auto mesh = Box(1);
  double potential[2] = { 0.0, 0.0 };
  const int solvers[2] = { vtkDBSFieldSolver::IncompleteCholesky, solver };
  for (int k = 0; k < 2; ++k)
  {
    auto field = NewSolver(mesh, solvers[k], 1e6, 2);
    field->SetLabelCurrent(Contact, 1e-3);
    DBS_CHECK(field->GetExecutive()->Update() == 1, name << ": current-controlled solve");
    DBS_CHECK(field->GetNumberOfSolves() == 2, name << ": base and unit solve");
    potential[k] = field->GetContactPotential(Contact);
  }
  DBS_CHECK(std::abs(potential[1] / potential[0] - 1.0) < 1e-7,
    name << ": contact potential at 1 mA " << potential[1] << " vs IC " << potential[0] << " V");
}

/// PETSc (on however many ranks this runs) against IC, P1 and P2.
void TestPETSc()
{
  for (int order = 1; order <= 2; ++order)
  {
    auto mesh = Box(2);
    const Result ic = Solve(mesh, vtkDBSFieldSolver::IncompleteCholesky, 1e6, order);
    const Result petsc = Solve(mesh, vtkDBSFieldSolver::PETSc, 1e6, order);
    CheckSame(petsc, ic, "PETSc vs IC, P" + std::to_string(order));
    std::cout << "PETSc P" << order << " unknowns " << ic.Unknowns << ": IC " << ic.Iterations
              << " iterations, PETSc " << petsc.Iterations << std::endl;
  }
  TestAbort(vtkDBSFieldSolver::PETSc, "PETSc");
  TestCurrentControlled(vtkDBSFieldSolver::PETSc, "PETSc");

  // Ranks that assembled different systems (here: another contrast on each
  // rank) are an error on every rank, not a wrong answer.
  const char* size = std::getenv("OMPI_COMM_WORLD_SIZE");
  const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
  if (size && rank && std::atoi(size) > 1)
  {
    auto mesh = Box(1);
    auto field = NewSolver(mesh, vtkDBSFieldSolver::PETSc, std::atoi(rank) == 0 ? 1e6 : 1e3, 1);
    vtkNew<dbstest::MessageCollector> messages;
    messages->Watch(field);
    DBS_CHECK(field->GetExecutive()->Update() == 0, "different matrices on the ranks fail");
    DBS_CHECK(messages->ErrorContains("different matrices"), "and say so");
  }
}
} // namespace

int TestFieldLinearSolvers(int argc, char* argv[])
{
  const bool petscOnly = argc > 2 && std::strcmp(argv[2], "petsc") == 0;
  for (int solver : { vtkDBSFieldSolver::AlgebraicMultigrid, vtkDBSFieldSolver::PETSc })
  {
    DBS_CHECK(vtkDBSFieldSolver::IsLinearSolverAvailable(solver),
      "this build has linear solver " << solver << " (configure with hypre and PETSc)");
  }
  if (!petscOnly)
  {
    TestSetter();
    TestAlgebraicMultigrid();
    TestAutomatic();
    TestAbort(vtkDBSFieldSolver::IncompleteCholesky, "IC");
    TestAbort(vtkDBSFieldSolver::AlgebraicMultigrid, "AMG");
    TestCurrentControlled(vtkDBSFieldSolver::AlgebraicMultigrid, "AMG");
  }
  TestPETSc();
  return dbstest::Summary("TestFieldLinearSolvers");
}

int main(int argc, char* argv[])
{
  return TestFieldLinearSolvers(argc, argv);
}
