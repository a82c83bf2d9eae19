// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsFieldLinearSolver.h"

#ifdef DBSPLAN_HAVE_HYPRE
#include "dbsFieldHypre.h"
#endif

#include <Eigen/IterativeLinearSolvers>

#include <algorithm>
#include <cmath>
#include <cstdio>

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

#ifdef DBSPLAN_HAVE_HYPRE
/// A BoomerAMG V-cycle in Eigen's preconditioner concept.
class AMGPreconditioner
{
public:
  template <class MatrixType>
  AMGPreconditioner& analyzePattern(const MatrixType&)
  {
    return *this;
  }
  template <class MatrixType>
  AMGPreconditioner& factorize(const MatrixType& matrix)
  {
    return this->compute(matrix);
  }
  template <class MatrixType>
  AMGPreconditioner& compute(const MatrixType& matrix)
  {
    // A is symmetric: its compressed columns are its compressed rows.
    this->Ok = matrix.isCompressed() &&
      this->Hierarchy.Setup(static_cast<int>(matrix.rows()), matrix.outerIndexPtr(),
        matrix.innerIndexPtr(), matrix.valuePtr(), this->Message);
    if (!matrix.isCompressed())
    {
      this->Message = "BoomerAMG: the matrix is not compressed";
    }
    return *this;
  }
  template <class Rhs>
  Vector solve(const Eigen::MatrixBase<Rhs>& b) const
  {
    const Vector r = b;
    Vector z(r.size());
    this->Hierarchy.Apply(r.data(), z.data());
    return z;
  }
  Eigen::ComputationInfo info() { return this->Ok ? Eigen::Success : Eigen::NumericalIssue; }

  BoomerAMG Hierarchy;
  bool Ok = false;
  std::string Message;
};
#endif

/// Eigen's conjugate gradients with one preconditioner, restarted from the
/// true residual until it meets the tolerance.
template <class Inner>
class ScaledCG
{
public:
  using Solver = Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper,
    InterruptiblePreconditioner<Inner>>;

  /// Builds the preconditioner of the scaled matrix a; false on failure.
  bool Compute(const SparseMatrix& a)
  {
    this->Matrix = &a;
    this->CG.compute(a);
    return this->CG.preconditioner().Real.info() == Eigen::Success &&
      this->CG.info() == Eigen::Success;
  }

  SolveReport Run(const Vector& b, Vector& x, double tolerance, int maximumIterations,
    const std::function<bool(int)>& userCheck)
  {
    SolveReport report;
    const double bnorm = b.norm();
    // CG's recursively updated residual drifts from the true one at large
    // conductivity contrasts: restart from the current iterate (with the
    // true residual) until the true residual meets the tolerance or the
    // iteration budget is spent.
    for (int restart = 0; restart < 20; ++restart)
    {
      const int budget = maximumIterations - report.Iterations;
      if (budget <= 0)
      {
        break;
      }
      const int done = report.Iterations;
      this->CG.preconditioner().Check = [&userCheck, done](int applications) {
        return userCheck && userCheck(done + std::max(0, applications - 1));
      };
      this->CG.preconditioner().Applications = 0;
      this->CG.setTolerance(tolerance);
      this->CG.setMaxIterations(budget);
      try
      {
        x = this->CG.solveWithGuess(b, x);
      }
      catch (const Interruption&)
      {
        this->CG.preconditioner().Check = nullptr;
        report.Interrupted = true;
        report.Converged = false;
        return report;
      }
      this->CG.preconditioner().Check = nullptr;
      report.Iterations += static_cast<int>(this->CG.iterations());
      report.RelativeResidual = (b - (*this->Matrix) * x).norm() / bnorm;
      report.Converged = std::isfinite(report.RelativeResidual) &&
        report.RelativeResidual <= 10.0 * tolerance && x.allFinite();
      if (report.Converged || !x.allFinite())
      {
        break;
      }
    }
    return report;
  }

  Solver CG;

private:
  const SparseMatrix* Matrix = nullptr;
};

/// What the Eigen back ends share: the symmetric diagonal scaling
/// D^-1/2 A D^-1/2 (unit diagonal) and the zero right-hand side.
class ScaledEigenSolver : public LinearSolver
{
public:
  bool Factorize(const SparseMatrix& original, std::string& message) override
  {
    return ScaleSymmetric(original, this->Scale, this->Scaled, message) &&
      this->Prepare(this->Scaled, message);
  }

  SolveReport Solve(const Vector& unscaledB, Vector& unscaledX) override
  {
    const Vector b = this->Scale.cwiseProduct(unscaledB);
    Vector x = unscaledX.size() == b.size() ? Vector(unscaledX.cwiseQuotient(this->Scale))
                                            : Vector(Vector::Zero(b.size()));
    SolveReport report;
    if (b.norm() == 0.0)
    {
      // Zero data: the exact solution is zero (CG would divide by |b|).
      x.setZero(b.size());
      report.Converged = true;
    }
    else
    {
      report = this->SolveScaled(b, x);
    }
    report.Preconditioner = this->Name();
    unscaledX = this->Scale.cwiseProduct(x);
    return report;
  }

  void SetTolerance(double tolerance) override { this->Tolerance = tolerance; }
  void SetMaximumIterations(int iterations) override { this->MaximumIterations = iterations; }
  void SetInterruptionCheck(std::function<bool(int)> check) override
  {
    this->Check = std::move(check);
  }

protected:
  /// Builds the preconditioner of the scaled matrix.
  virtual bool Prepare(const SparseMatrix& scaled, std::string& message) = 0;
  virtual SolveReport SolveScaled(const Vector& b, Vector& x) = 0;
  virtual std::string Name() const = 0;

  SparseMatrix Scaled;
  Vector Scale;
  std::function<bool(int)> Check;
  double Tolerance = 1e-10;
  int MaximumIterations = 10000;
};

class EigenPCGSolver : public ScaledEigenSolver
{
protected:
  bool Prepare(const SparseMatrix& a, std::string& message) override
  {
    // Incomplete Cholesky keeps iteration counts far below Jacobi's on the
    // stiffness matrices of graded meshes and conductivity jumps (its
    // symmetric scaling makes it insensitive to the overall contrast).
    this->UseJacobi = false;
    if (this->IC.Compute(a))
    {
      return true;
    }
    this->UseJacobi = true;
    if (!this->Jacobi.Compute(a))
    {
      message = "neither the incomplete Cholesky nor the Jacobi preconditioner could be built";
      return false;
    }
    return true;
  }
  SolveReport SolveScaled(const Vector& b, Vector& x) override
  {
    return this->UseJacobi
      ? this->Jacobi.Run(b, x, this->Tolerance, this->MaximumIterations, this->Check)
      : this->IC.Run(b, x, this->Tolerance, this->MaximumIterations, this->Check);
  }
  std::string Name() const override { return this->UseJacobi ? "jacobi" : "incomplete-cholesky"; }

private:
  ScaledCG<Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>>> IC;
  ScaledCG<Eigen::DiagonalPreconditioner<double>> Jacobi;
  bool UseJacobi = false;
};

#ifdef DBSPLAN_HAVE_HYPRE
class HypreAMGSolver : public ScaledEigenSolver
{
protected:
  bool Prepare(const SparseMatrix& a, std::string& message) override
  {
    if (!this->AMG.Compute(a))
    {
      message = this->AMG.CG.preconditioner().Real.Message;
      return false;
    }
    return true;
  }
  SolveReport SolveScaled(const Vector& b, Vector& x) override
  {
    return this->AMG.Run(b, x, this->Tolerance, this->MaximumIterations, this->Check);
  }
  std::string Name() const override
  {
    const BoomerAMG& amg = this->AMG.CG.preconditioner().Real.Hierarchy;
    char text[96];
    std::snprintf(text, sizeof(text), "hypre-boomeramg, %d levels, operator complexity %.2f",
      amg.GetLevels(), amg.GetOperatorComplexity());
    return text;
  }

private:
  ScaledCG<AMGPreconditioner> AMG;
};
#endif
} // namespace

bool ScaleSymmetric(const SparseMatrix& a, Vector& scale, SparseMatrix& scaled, std::string& message)
{
  // The residual is then measured row by row relative to each row's own
  // conductance, so a contrast of 1e12 between regions does not put a
  // rounding floor of eps * contrast under the relative residual.
  const Vector diagonal = a.diagonal();
  if (!(diagonal.minCoeff() > 0.0) || !diagonal.allFinite())
  {
    message = "the matrix has a non-positive or non-finite diagonal entry";
    return false;
  }
  scale = diagonal.cwiseSqrt().cwiseInverse();
  scaled = scale.asDiagonal() * a * scale.asDiagonal();
  scaled.makeCompressed();
  return true;
}

std::unique_ptr<LinearSolver> NewEigenPCGSolver()
{
  return std::unique_ptr<LinearSolver>(new EigenPCGSolver);
}

std::unique_ptr<LinearSolver> NewHypreAMGSolver()
{
#ifdef DBSPLAN_HAVE_HYPRE
  return std::unique_ptr<LinearSolver>(new HypreAMGSolver);
#else
  return nullptr;
#endif
}

const char* BackendName(Backend backend)
{
  switch (backend)
  {
    case Backend::IncompleteCholesky:
      return "incomplete-cholesky";
    case Backend::AlgebraicMultigrid:
      return "amg";
    case Backend::PETSc:
      return "petsc";
  }
  return "unknown";
}

bool IsBackendAvailable(Backend backend)
{
  switch (backend)
  {
    case Backend::IncompleteCholesky:
      return true;
    case Backend::AlgebraicMultigrid:
#ifdef DBSPLAN_HAVE_HYPRE
      return true;
#else
      return false;
#endif
    case Backend::PETSc:
#ifdef DBSPLAN_HAVE_PETSC
      return true;
#else
      return false;
#endif
  }
  return false;
}

std::unique_ptr<LinearSolver> NewLinearSolver(Backend backend, std::string& message)
{
  std::unique_ptr<LinearSolver> solver;
  switch (backend)
  {
    case Backend::IncompleteCholesky:
      solver = NewEigenPCGSolver();
      break;
    case Backend::AlgebraicMultigrid:
      solver = NewHypreAMGSolver();
      if (!solver)
      {
        message = "the linear solver 'amg' (hypre BoomerAMG) is not in this build (hypre was "
                  "not found when DBSPlan was configured; Debian: libhypre-dev)";
      }
      break;
    case Backend::PETSc:
      solver = NewPETScSolver();
      if (!solver)
      {
        message = "the linear solver 'petsc' is not in this build (PETSc was not found when "
                  "DBSPlan was configured; Debian: libpetsc-real-dev)";
      }
      break;
  }
  return solver;
}

#ifndef DBSPLAN_HAVE_PETSC
std::unique_ptr<LinearSolver> NewPETScSolver()
{
  return nullptr;
}

int PETScRanks()
{
  return 1;
}

int PETScRank()
{
  return 0;
}
#endif
} // namespace field
} // namespace dbs
