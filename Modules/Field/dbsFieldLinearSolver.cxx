// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsFieldLinearSolver.h"

#include <Eigen/IterativeLinearSolvers>

#include <algorithm>
#include <cmath>

namespace dbs
{
namespace field
{
namespace
{
/// Thrown by InterruptiblePreconditioner to leave Eigen's CG loop.
struct Interruption
{
};

/// Eigen's CG applies its preconditioner exactly once per iteration: this
/// wrapper delegates to the real one (so the iterates are unchanged) and
/// asks the interruption check first, leaving the loop by an exception when
/// it says stop. Eigen's solvers hold their state in RAII objects.
template <class Inner>
class InterruptiblePreconditioner
{
public:
  using StorageIndex = int;
  enum
  {
    ColsAtCompileTime = Eigen::Dynamic,
    MaxColsAtCompileTime = Eigen::Dynamic
  };

  InterruptiblePreconditioner() = default;
  template <class MatrixType>
  explicit InterruptiblePreconditioner(const MatrixType& matrix)
  {
    this->compute(matrix);
  }
  template <class MatrixType>
  InterruptiblePreconditioner& analyzePattern(const MatrixType& matrix)
  {
    this->Real.analyzePattern(matrix);
    return *this;
  }
  template <class MatrixType>
  InterruptiblePreconditioner& factorize(const MatrixType& matrix)
  {
    this->Real.factorize(matrix);
    return *this;
  }
  template <class MatrixType>
  InterruptiblePreconditioner& compute(const MatrixType& matrix)
  {
    this->Real.compute(matrix);
    return *this;
  }
  template <class Rhs>
  Vector solve(const Eigen::MatrixBase<Rhs>& b) const
  {
    if (this->Check && this->Check(this->Applications++))
    {
      throw Interruption();
    }
    return this->Real.solve(b);
  }
  Eigen::ComputationInfo info() { return this->Real.info(); }

  Inner Real;
  std::function<bool(int)> Check;
  /// Preconditioner applications in the current solveWithGuess (one more
  /// than the iterations: CG applies it once before the first iteration).
  mutable int Applications = 0;
};

class EigenPCGSolver : public LinearSolver
{
public:
  bool Factorize(const SparseMatrix& original, std::string& message) override
  {
    // Symmetric diagonal scaling D^-1/2 A D^-1/2 (unit diagonal): the
    // residual is then measured row by row relative to each row's own
    // conductance, so a contrast of 1e12 between regions does not put a
    // rounding floor of eps * contrast under the relative residual.
    const Vector diagonal = original.diagonal();
    if (!(diagonal.minCoeff() > 0.0) || !diagonal.allFinite())
    {
      message = "the matrix has a non-positive or non-finite diagonal entry";
      return false;
    }
    this->Scale = diagonal.cwiseSqrt().cwiseInverse();
    this->Scaled = this->Scale.asDiagonal() * original * this->Scale.asDiagonal();
    const SparseMatrix& a = this->Scaled;
    this->Matrix = &a;
    this->UseJacobi = false;
    // Incomplete Cholesky keeps iteration counts far below Jacobi's on the
    // stiffness matrices of graded meshes and conductivity jumps (its
    // symmetric scaling makes it insensitive to the overall contrast).
    this->ICCG.setTolerance(this->Tolerance);
    this->ICCG.setMaxIterations(this->MaximumIterations);
    this->ICCG.compute(a);
    if (this->ICCG.preconditioner().Real.info() == Eigen::Success && this->ICCG.info() == Eigen::Success)
    {
      return true;
    }
    this->UseJacobi = true;
    this->JacobiCG.setTolerance(this->Tolerance);
    this->JacobiCG.setMaxIterations(this->MaximumIterations);
    this->JacobiCG.compute(a);
    if (this->JacobiCG.info() != Eigen::Success)
    {
      message = "neither the incomplete Cholesky nor the Jacobi preconditioner could be built";
      return false;
    }
    return true;
  }

  SolveReport Solve(const Vector& unscaledB, Vector& unscaledX) override
  {
    const Vector b = this->Scale.cwiseProduct(unscaledB);
    Vector x = unscaledX.size() == b.size() ? Vector(unscaledX.cwiseQuotient(this->Scale))
                                            : Vector(Vector::Zero(b.size()));
    SolveReport report = this->SolveScaled(b, x);
    unscaledX = this->Scale.cwiseProduct(x);
    return report;
  }

  SolveReport SolveScaled(const Vector& b, Vector& x)
  {
    SolveReport report;
    const double bnorm = b.norm();
    if (bnorm == 0.0)
    {
      // Zero data: the exact solution is zero (CG would divide by |b|).
      x.setZero(b.size());
      report.Converged = true;
      report.Preconditioner = this->UseJacobi ? "jacobi" : "incomplete-cholesky";
      return report;
    }
    report.Preconditioner = this->UseJacobi ? "jacobi" : "incomplete-cholesky";
    // CG's recursively updated residual drifts from the true one at large
    // conductivity contrasts: restart from the current iterate (with the
    // true residual) until the true residual meets the tolerance or the
    // iteration budget is spent.
    for (int restart = 0; restart < 20; ++restart)
    {
      const int budget = this->MaximumIterations - report.Iterations;
      if (budget <= 0)
      {
        break;
      }
      const int done = report.Iterations;
      auto check = [this, done](int applications) {
        return this->Check && this->Check(done + std::max(0, applications - 1));
      };
      try
      {
        if (this->UseJacobi)
        {
          this->JacobiCG.preconditioner().Check = check;
          this->JacobiCG.preconditioner().Applications = 0;
          this->JacobiCG.setTolerance(this->Tolerance);
          this->JacobiCG.setMaxIterations(budget);
          x = this->JacobiCG.solveWithGuess(b, x);
          report.Iterations += static_cast<int>(this->JacobiCG.iterations());
        }
        else
        {
          this->ICCG.preconditioner().Check = check;
          this->ICCG.preconditioner().Applications = 0;
          this->ICCG.setTolerance(this->Tolerance);
          this->ICCG.setMaxIterations(budget);
          x = this->ICCG.solveWithGuess(b, x);
          report.Iterations += static_cast<int>(this->ICCG.iterations());
        }
      }
      catch (const Interruption&)
      {
        report.Interrupted = true;
        report.Converged = false;
        return report;
      }
      report.RelativeResidual = (b - (*this->Matrix) * x).norm() / bnorm;
      report.Converged = std::isfinite(report.RelativeResidual) &&
        report.RelativeResidual <= 10.0 * this->Tolerance && x.allFinite();
      if (report.Converged || !x.allFinite())
      {
        break;
      }
    }
    return report;
  }

  void SetTolerance(double tolerance) override { this->Tolerance = tolerance; }
  void SetMaximumIterations(int iterations) override { this->MaximumIterations = iterations; }
  void SetInterruptionCheck(std::function<bool(int)> check) override
  {
    this->Check = std::move(check);
  }

private:
  using ICPreconditioner = Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>>;
  const SparseMatrix* Matrix = nullptr;
  SparseMatrix Scaled;
  Vector Scale;
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper,
    InterruptiblePreconditioner<ICPreconditioner>>
    ICCG;
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper,
    InterruptiblePreconditioner<Eigen::DiagonalPreconditioner<double>>>
    JacobiCG;
  std::function<bool(int)> Check;
  bool UseJacobi = false;
  double Tolerance = 1e-10;
  int MaximumIterations = 10000;
};
} // namespace

std::unique_ptr<LinearSolver> NewEigenPCGSolver()
{
  return std::unique_ptr<LinearSolver>(new EigenPCGSolver);
}
} // namespace field
} // namespace dbs
