// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsFieldLinearSolver.h
 * @brief   The small interface between vtkDBSFieldSolver and a sparse
 *          symmetric positive definite linear solver.
 *
 * The field solver assembles A (the stiffness matrix restricted to the free
 * unknowns) once, calls Factorize once and Solve once per right-hand side
 * (superposition of unit solves reuses the preconditioner). A distributed
 * back end (PETSc KSP + GAMG, say) implements the same three calls.
 *
 * The only back end here is dbs::field::EigenPCGSolver: on the diagonally
 * scaled system D^-1/2 A D^-1/2 (unit diagonal), Eigen's conjugate
 * gradients with an incomplete Cholesky preconditioner (Eigen's
 * IncompleteCholesky: Lin & Moré's limited-memory IC with diagonal scaling
 * and a shift on breakdown, AMD ordering). Should the factorisation fail it
 * falls back to Jacobi and says so in the report.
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

/// Preconditioned conjugate gradients (Eigen).
std::unique_ptr<LinearSolver> NewEigenPCGSolver();
} // namespace field
} // namespace dbs

#endif
