// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsFieldLinearSolver.h
 * @brief   The small interface between vtkDBSFieldSolver and a sparse
 *          symmetric positive definite linear solver, and its back ends.
 *
 * The field solver assembles A (the stiffness matrix restricted to the free
 * unknowns) once, calls Factorize once and Solve once per right-hand side
 * (superposition of unit solves reuses the preconditioner).
 *
 * Every back end solves the diagonally scaled system D^-1/2 A D^-1/2 (unit
 * diagonal) by preconditioned conjugate gradients and measures convergence
 * with the same true relative residual |D^-1/2 (b - A x)| / |D^-1/2 b|, so
 * their answers agree to the solver tolerance:
 *
 * - IncompleteCholesky (Eigen): Eigen's ConjugateGradient with Eigen's
 *   IncompleteCholesky (Lin & Moré's limited-memory IC with diagonal scaling
 *   and a shift on breakdown, AMD ordering). Should the factorisation fail it
 *   falls back to Jacobi and says so in the report. Always built.
 * - AlgebraicMultigrid (hypre): the same Eigen conjugate gradients with one
 *   BoomerAMG V-cycle as the preconditioner (classical Ruge–Stüben AMG,
 *   HMIS coarsening, extended+i interpolation, ILU(1) smoothing on the
 *   finest level and symmetric hybrid Gauss–Seidel below it), in this
 *   process. Built when hypre is found.
 * - PETSc: PETSc's KSPCG with hypre BoomerAMG (PCHYPRE; GAMG where PETSc
 *   has no hypre) on PETSC_COMM_WORLD: under `mpirun -n N` every rank runs
 *   the same pipeline (mesh and assembly replicated), hands its block of
 *   rows to one distributed matrix, and the Krylov solve and the
 *   preconditioner run on the N ranks; the solution is gathered back to
 *   every rank. Options under the prefix `dbsfield_` (PETSC_OPTIONS, e.g.
 *   `-dbsfield_pc_type gamg`) override the defaults. Built when PETSc is found.
 *
 * MPI (needed by hypre and PETSc) is initialised on the first use of those
 * back ends when the program has not done it, and finalised at exit.
 */
#ifndef dbsFieldLinearSolver_h
#define dbsFieldLinearSolver_h

#include <Eigen/Sparse>

#include <functional>
#include <memory>
#include <string>

namespace dbs
{
namespace field
{
using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Vector = Eigen::VectorXd;

/// What one solve did.
struct SolveReport
{
  bool Converged = false;
  int Iterations = 0;
  /// |D^-1/2 (b - A x)| / |D^-1/2 b| with D = diag(A) (0 for b = 0)
  double RelativeResidual = 0.0;
  std::string Preconditioner;
  /// The interruption check asked to stop (x is then the last iterate).
  bool Interrupted = false;
};

/// A solver for A x = b with A symmetric positive definite.
class LinearSolver
{
public:
  virtual ~LinearSolver() = default;
  /// Analyses and preconditions A (kept by reference: A must outlive Solve).
  /// Returns false with a message when A cannot be handled.
  virtual bool Factorize(const SparseMatrix& a, std::string& message) = 0;
  /// Solves A x = b to the relative tolerance; x holds the initial guess.
  virtual SolveReport Solve(const Vector& b, Vector& x) = 0;
  virtual void SetTolerance(double tolerance) = 0;
  virtual void SetMaximumIterations(int iterations) = 0;
  /// Called once per iteration with the iterations done so far in this
  /// Solve; returning true stops the solve (SolveReport::Interrupted). The
  /// field solver reports progress and honours AbortExecute through it.
  virtual void SetInterruptionCheck(std::function<bool(int)> check) = 0;
};

/// scale = diag(A)^-1/2 and scaled = diag(scale) A diag(scale) (unit
/// diagonal, compressed), shared by every back end; false with a message
/// when a diagonal entry is not positive and finite.
bool ScaleSymmetric(const SparseMatrix& a, Vector& scale, SparseMatrix& scaled, std::string& message);

/// The back ends (vtkDBSFieldSolver::SetLinearSolver uses the same numbers).
enum class Backend
{
  IncompleteCholesky = 0,
  AlgebraicMultigrid = 1,
  PETSc = 2
};

/// "incomplete-cholesky", "amg" or "petsc".
const char* BackendName(Backend backend);
/// Whether this build has the back end (hypre and PETSc are optional).
bool IsBackendAvailable(Backend backend);
/// A new solver of that back end, or nullptr with a message naming it when
/// this build does not have it (never a silent replacement).
std::unique_ptr<LinearSolver> NewLinearSolver(Backend backend, std::string& message);

/// Preconditioned conjugate gradients (Eigen, incomplete Cholesky).
std::unique_ptr<LinearSolver> NewEigenPCGSolver();

/// Conjugate gradients (Eigen) with a hypre BoomerAMG V-cycle; nullptr
/// without hypre.
std::unique_ptr<LinearSolver> NewHypreAMGSolver();

/// PETSc KSPCG + hypre BoomerAMG (or GAMG) on PETSC_COMM_WORLD; nullptr
/// without PETSc.
std::unique_ptr<LinearSolver> NewPETScSolver();

/// Number of MPI ranks of PETSC_COMM_WORLD and this process's rank
/// (initialises PETSc; 1 and 0 without PETSc).
int PETScRanks();
int PETScRank();
} // namespace field
} // namespace dbs

#endif
