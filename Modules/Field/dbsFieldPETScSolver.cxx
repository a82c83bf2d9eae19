// DBSPlan — BSD 3-Clause licence, see LICENSE.
// The PETSc back end of dbsFieldLinearSolver.h (built with DBSPLAN_HAVE_PETSC):
// KSPCG + hypre BoomerAMG (or GAMG) on PETSC_COMM_WORLD. Every rank holds the
// whole assembled matrix (the pipeline runs on every rank) and inserts its
// block of rows into one distributed MPIAIJ matrix; the solution is gathered
// back to every rank.
#include "dbsFieldLinearSolver.h"

#include <petscksp.h>

#include <cstdlib>
#include <sstream>
#include <vector>

namespace dbs
{
namespace field
{
namespace
{
void FinalizePETSc()
{
  PetscBool finalized = PETSC_FALSE;
  PetscFinalized(&finalized);
  if (!finalized)
  {
    PetscFinalize();
  }
}

/// PETSc objects may only be destroyed while PETSc is alive.
bool PETScAlive()
{
  PetscBool initialized = PETSC_FALSE, finalized = PETSC_FALSE;
  PetscInitialized(&initialized);
  PetscFinalized(&finalized);
  return initialized && !finalized;
}

bool EnsurePETSc(std::string& message)
{
  PetscBool initialized = PETSC_FALSE;
  PetscInitialized(&initialized);
  if (initialized)
  {
    return true;
  }
  PetscBool finalized = PETSC_FALSE;
  PetscFinalized(&finalized);
  if (finalized)
  {
    message = "PETSc was finalised already in this process";
    return false;
  }
  // A library inside a host program (Python, a Qt window) leaves the
  // signals to the host.
  PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr);
  if (PetscInitializeNoArguments() != 0)
  {
    message = "PETSc could not be initialised";
    return false;
  }
  std::atexit(FinalizePETSc);
  return true;
}

/// Sets a PETSc option under the solver's prefix unless the user gave it.
void DefaultOption(const char* name, const char* value)
{
  PetscBool given = PETSC_FALSE;
  PetscOptionsHasName(nullptr, nullptr, name, &given);
  if (!given)
  {
    PetscOptionsSetValue(nullptr, name, value);
  }
}

/// Whether every rank of PETSC_COMM_WORLD holds a bitwise identical matrix
/// (size, pattern and values hashed; FNV-1a).
bool SameOnEveryRank(const SparseMatrix& a)
{
  unsigned long long hash = 1469598103934665603ull;
  auto mix = [&hash](const void* data, size_t bytes) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i)
    {
      hash = (hash ^ p[i]) * 1099511628211ull;
    }
  };
  const long long sizes[2] = { static_cast<long long>(a.rows()),
    static_cast<long long>(a.nonZeros()) };
  mix(sizes, sizeof(sizes));
  mix(a.outerIndexPtr(), sizeof(int) * (a.outerSize() + 1));
  mix(a.innerIndexPtr(), sizeof(int) * a.nonZeros());
  mix(a.valuePtr(), sizeof(double) * a.nonZeros());
  unsigned long long low = hash, high = hash;
  MPI_Allreduce(MPI_IN_PLACE, &low, 1, MPI_UNSIGNED_LONG_LONG, MPI_MIN, PETSC_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &high, 1, MPI_UNSIGNED_LONG_LONG, MPI_MAX, PETSC_COMM_WORLD);
  return low == high;
}

#define DBS_PETSC(call)                                                                            \
  do                                                                                               \
  {                                                                                                \
    if ((call) != 0)                                                                               \
    {                                                                                              \
      message = std::string("PETSc: ") + #call + " failed";                                        \
      return false;                                                                                \
    }                                                                                              \
  } while (false)

class PETScSolver : public LinearSolver
{
public:
  ~PETScSolver() override
  {
    if (!PETScAlive())
    {
      return; // at exit after PetscFinalize: the process frees everything
    }
    KSPDestroy(&this->Krylov);
    VecScatterDestroy(&this->Gather);
    VecDestroy(&this->Full);
    VecDestroy(&this->X);
    VecDestroy(&this->B);
    MatDestroy(&this->A);
    if (this->DefaultContext)
    {
      KSPConvergedDefaultDestroy(this->DefaultContext);
    }
  }

  bool Factorize(const SparseMatrix& original, std::string& message) override
  {
    if (!EnsurePETSc(message) || !ScaleSymmetric(original, this->Scale, this->Scaled, message))
    {
      return false;
    }
    const SparseMatrix& a = this->Scaled;
    const PetscInt n = static_cast<PetscInt>(a.rows());
    PetscMPIInt size = 1, rank = 0;
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
    if (size > 1 && !SameOnEveryRank(a))
    {
      message = "PETSc: the MPI ranks assembled different matrices (every rank must build the "
                "same mesh: a non-deterministic mesher, e.g. CGAL's parallel meshing, or "
                "different inputs?)";
      return false;
    }
    // Rows [First, First + Local) on this rank: n / size each, the first
    // n % size ranks one more.
    this->Local = n / size + (rank < n % size ? 1 : 0);
    this->First = rank * (n / size) + std::min<PetscInt>(rank, n % size);
    const PetscInt last = this->First + this->Local;
    std::vector<PetscInt> diagonal(this->Local, 0), offDiagonal(this->Local, 0);
    const int* outer = a.outerIndexPtr();
    const int* inner = a.innerIndexPtr();
    for (PetscInt r = this->First; r < last; ++r)
    {
      for (int k = outer[r]; k < outer[r + 1]; ++k)
      {
        ++(inner[k] >= this->First && inner[k] < last ? diagonal : offDiagonal)[r - this->First];
      }
    }
    DBS_PETSC(MatCreateAIJ(PETSC_COMM_WORLD, this->Local, this->Local, n, n, 0, diagonal.data(), 0,
      offDiagonal.data(), &this->A));
    DBS_PETSC(MatSetOption(this->A, MAT_SYMMETRIC, PETSC_TRUE));
    DBS_PETSC(MatSetOption(this->A, MAT_SPD, PETSC_TRUE));
    // Column r of the symmetric matrix in compressed columns is its row r.
    std::vector<PetscInt> columns;
    for (PetscInt r = this->First; r < last; ++r)
    {
      columns.assign(inner + outer[r], inner + outer[r + 1]);
      DBS_PETSC(MatSetValues(this->A, 1, &r, static_cast<PetscInt>(columns.size()),
        columns.data(), a.valuePtr() + outer[r], INSERT_VALUES));
    }
    DBS_PETSC(MatAssemblyBegin(this->A, MAT_FINAL_ASSEMBLY));
    DBS_PETSC(MatAssemblyEnd(this->A, MAT_FINAL_ASSEMBLY));
    DBS_PETSC(MatCreateVecs(this->A, &this->X, &this->B));
    DBS_PETSC(VecScatterCreateToAll(this->X, &this->Gather, &this->Full));

    DBS_PETSC(KSPCreate(PETSC_COMM_WORLD, &this->Krylov));
    DBS_PETSC(KSPSetOptionsPrefix(this->Krylov, "dbsfield_"));
    DBS_PETSC(KSPSetOperators(this->Krylov, this->A, this->A));
    DBS_PETSC(KSPSetType(this->Krylov, KSPCG));
    // The convergence norm is the true (unpreconditioned) residual of the
    // scaled system, as in the Eigen back ends.
    DBS_PETSC(KSPSetNormType(this->Krylov, KSP_NORM_UNPRECONDITIONED));
    PC pc;
    DBS_PETSC(KSPGetPC(this->Krylov, &pc));
    PetscBool hypre = PETSC_FALSE;
    PetscHasExternalPackage("hypre", &hypre);
    if (hypre)
    {
      // The settings of the in-process AMG back end (dbsFieldHypre.h).
      DefaultOption("-dbsfield_pc_hypre_boomeramg_coarsen_type", "HMIS");
      DefaultOption("-dbsfield_pc_hypre_boomeramg_strong_threshold", "0.25");
      DefaultOption("-dbsfield_pc_hypre_boomeramg_interp_type", "ext+i");
      DefaultOption("-dbsfield_pc_hypre_boomeramg_P_max", "4");
      DefaultOption("-dbsfield_pc_hypre_boomeramg_relax_type_all", "symmetric-SOR/Jacobi");
      DBS_PETSC(PCSetType(pc, PCHYPRE));
      DBS_PETSC(PCHYPRESetType(pc, "boomeramg"));
    }
    else
    {
      DBS_PETSC(PCSetType(pc, PCGAMG));
    }
    DBS_PETSC(KSPSetFromOptions(this->Krylov));
    DBS_PETSC(KSPConvergedDefaultCreate(&this->DefaultContext));
    DBS_PETSC(KSPSetConvergenceTest(this->Krylov, &PETScSolver::Converged, this, nullptr));
    DBS_PETSC(KSPSetUp(this->Krylov));
    PCType type;
    DBS_PETSC(PCGetType(pc, &type));
    std::ostringstream name;
    name << "petsc-" << type << (std::string(type) == PCHYPRE ? "-boomeramg" : "") << " on "
         << size << (size == 1 ? " rank" : " ranks");
    this->Name = name.str();
    return true;
  }

  SolveReport Solve(const Vector& unscaledB, Vector& unscaledX) override
  {
    SolveReport report;
    report.Preconditioner = this->Name;
    const Vector b = this->Scale.cwiseProduct(unscaledB);
    Vector x = unscaledX.size() == b.size() ? Vector(unscaledX.cwiseQuotient(this->Scale))
                                            : Vector(Vector::Zero(b.size()));
    const double bnorm = b.norm();
    if (bnorm == 0.0)
    {
      unscaledX.setZero(b.size());
      report.Converged = true;
      return report;
    }
    // As in the Eigen back ends: restart from the true residual until it
    // meets the tolerance (CG's recursive residual drifts at high contrast).
    for (int restart = 0; restart < 20; ++restart)
    {
      const int budget = this->MaximumIterations - report.Iterations;
      if (budget <= 0)
      {
        break;
      }
      this->Done = report.Iterations;
      this->Interrupted = false;
      if (!this->Run(b, x, budget, report.Iterations))
      {
        report.Converged = false;
        break;
      }
      if (this->Interrupted)
      {
        report.Interrupted = true;
        report.Converged = false;
        break;
      }
      report.RelativeResidual = (b - this->Scaled * x).norm() / bnorm;
      report.Converged = std::isfinite(report.RelativeResidual) &&
        report.RelativeResidual <= 10.0 * this->Tolerance && x.allFinite();
      if (report.Converged || !x.allFinite())
      {
        break;
      }
    }
    unscaledX = this->Scale.cwiseProduct(x);
    return report;
  }

  void SetTolerance(double tolerance) override { this->Tolerance = tolerance; }
  void SetMaximumIterations(int iterations) override { this->MaximumIterations = iterations; }
  void SetInterruptionCheck(std::function<bool(int)> check) override
  {
    this->Check = std::move(check);
  }

private:
  /// One KSPSolve from x (every rank's full vector) with `budget`
  /// iterations; x gathered back. False on a PETSc error.
  bool Run(const Vector& b, Vector& x, int budget, int& iterations)
  {
    std::string message;
    auto load = [this](Vec v, const Vector& from) {
      PetscScalar* data = nullptr;
      if (VecGetArray(v, &data) != 0)
      {
        return false;
      }
      std::copy(from.data() + this->First, from.data() + this->First + this->Local, data);
      return VecRestoreArray(v, &data) == 0;
    };
    if (!load(this->B, b) || !load(this->X, x) ||
      KSPSetTolerances(this->Krylov, this->Tolerance, 0.0, PETSC_DEFAULT, budget) != 0 ||
      KSPSetInitialGuessNonzero(this->Krylov, PETSC_TRUE) != 0 ||
      KSPSolve(this->Krylov, this->B, this->X) != 0)
    {
      return false;
    }
    PetscInt its = 0;
    KSPGetIterationNumber(this->Krylov, &its);
    iterations += static_cast<int>(its);
    if (VecScatterBegin(this->Gather, this->X, this->Full, INSERT_VALUES, SCATTER_FORWARD) != 0 ||
      VecScatterEnd(this->Gather, this->X, this->Full, INSERT_VALUES, SCATTER_FORWARD) != 0)
    {
      return false;
    }
    const PetscScalar* full = nullptr;
    if (VecGetArrayRead(this->Full, &full) != 0)
    {
      return false;
    }
    std::copy(full, full + x.size(), x.data());
    return VecRestoreArrayRead(this->Full, &full) == 0;
  }

  /// PETSc's default test, then the interruption check, agreed on by every
  /// rank (an abort on one stops all).
  static PetscErrorCode Converged(
    KSP ksp, PetscInt it, PetscReal rnorm, KSPConvergedReason* reason, void* context)
  {
    auto* self = static_cast<PETScSolver*>(context);
    PetscErrorCode error = KSPConvergedDefault(ksp, it, rnorm, reason, self->DefaultContext);
    if (error != 0)
    {
      return error;
    }
    int stop = self->Check && self->Check(self->Done + static_cast<int>(it)) ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &stop, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
    if (stop)
    {
      self->Interrupted = true;
      *reason = KSP_DIVERGED_NULL; // any negative reason ends KSPSolve
    }
    return 0;
  }

  SparseMatrix Scaled;
  Vector Scale;
  Mat A = nullptr;
  Vec B = nullptr, X = nullptr, Full = nullptr;
  VecScatter Gather = nullptr;
  KSP Krylov = nullptr;
  void* DefaultContext = nullptr;
  PetscInt First = 0, Local = 0;
  std::string Name = "petsc";
  std::function<bool(int)> Check;
  int Done = 0;
  bool Interrupted = false;
  double Tolerance = 1e-10;
  int MaximumIterations = 10000;
};
} // namespace

std::unique_ptr<LinearSolver> NewPETScSolver()
{
  return std::unique_ptr<LinearSolver>(new PETScSolver);
}

int PETScRanks()
{
  std::string message;
  PetscMPIInt size = 1;
  if (EnsurePETSc(message))
  {
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
  }
  return size;
}

int PETScRank()
{
  std::string message;
  PetscMPIInt rank = 0;
  if (EnsurePETSc(message))
  {
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  }
  return rank;
}
} // namespace field
} // namespace dbs
