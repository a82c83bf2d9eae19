// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsFieldHypre.h"

#include <HYPRE.h>
#include <HYPRE_parcsr_ls.h>
#include <_hypre_parcsr_ls.h>
#include <_hypre_parcsr_mv.h>
#include <mpi.h>

#include <cstdlib>
#include <cstring>
#include <vector>

namespace dbs
{
namespace field
{
namespace
{
void FinalizeMPI()
{
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized)
  {
    MPI_Finalize();
  }
}

/// hypre objects may only be destroyed while MPI is alive.
bool MPIAlive()
{
  int initialized = 0, finalized = 0;
  MPI_Initialized(&initialized);
  MPI_Finalized(&finalized);
  return initialized && !finalized;
}
} // namespace

bool EnsureMPI(std::string& message)
{
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (initialized)
  {
    return true;
  }
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided) != MPI_SUCCESS)
  {
    message = "MPI could not be initialised (needed by hypre and PETSc)";
    return false;
  }
  std::atexit(FinalizeMPI);
  return true;
}

struct BoomerAMG::Internal
{
  HYPRE_IJMatrix IJ = nullptr;
  HYPRE_ParCSRMatrix Matrix = nullptr;
  HYPRE_IJVector IJb = nullptr, IJx = nullptr;
  HYPRE_ParVector B = nullptr, X = nullptr;
  HYPRE_Solver Solver = nullptr;
  int N = 0;
  int Levels = 0;
  double Complexity = 0.0;

  ~Internal()
  {
    if (!MPIAlive())
    {
      return; // at exit after MPI_Finalize: the process frees everything
    }
    if (this->Solver)
    {
      HYPRE_BoomerAMGDestroy(this->Solver);
    }
    if (this->IJb)
    {
      HYPRE_IJVectorDestroy(this->IJb);
    }
    if (this->IJx)
    {
      HYPRE_IJVectorDestroy(this->IJx);
    }
    if (this->IJ)
    {
      HYPRE_IJMatrixDestroy(this->IJ);
    }
  }

  HYPRE_IJVector NewVector(HYPRE_ParVector& par) const
  {
    HYPRE_IJVector v = nullptr;
    HYPRE_IJVectorCreate(MPI_COMM_SELF, 0, this->N - 1, &v);
    HYPRE_IJVectorSetObjectType(v, HYPRE_PARCSR);
    HYPRE_IJVectorInitialize(v);
    HYPRE_IJVectorAssemble(v);
    void* object = nullptr;
    HYPRE_IJVectorGetObject(v, &object);
    par = static_cast<HYPRE_ParVector>(object);
    HYPRE_ParVectorSetConstantValues(par, 0.0);
    return v;
  }
};

BoomerAMG::BoomerAMG() = default;
BoomerAMG::~BoomerAMG() = default;

bool BoomerAMG::Setup(
  int n, const int* outer, const int* inner, const double* values, std::string& message)
{
  if (!EnsureMPI(message))
  {
    return false;
  }
  this->I.reset(new Internal);
  Internal& h = *this->I;
  h.N = n;
  if (n <= 0)
  {
    message = "BoomerAMG: empty matrix";
    return false;
  }
  std::vector<HYPRE_Int> rows(n), sizes(n);
  std::vector<HYPRE_BigInt> bigRows(n);
  for (int i = 0; i < n; ++i)
  {
    rows[i] = i;
    bigRows[i] = i;
    sizes[i] = outer[i + 1] - outer[i];
  }
  const std::vector<HYPRE_BigInt> columns(inner, inner + outer[n]);
  HYPRE_IJMatrixCreate(MPI_COMM_SELF, 0, n - 1, 0, n - 1, &h.IJ);
  HYPRE_IJMatrixSetObjectType(h.IJ, HYPRE_PARCSR);
  HYPRE_IJMatrixSetRowSizes(h.IJ, sizes.data());
  HYPRE_IJMatrixInitialize(h.IJ);
  // Column j of the symmetric matrix in compressed columns is its row j.
  if (HYPRE_IJMatrixSetValues(h.IJ, n, sizes.data(), bigRows.data(), columns.data(), values) ||
    HYPRE_IJMatrixAssemble(h.IJ))
  {
    message = "BoomerAMG: hypre could not assemble the matrix";
    return false;
  }
  void* object = nullptr;
  HYPRE_IJMatrixGetObject(h.IJ, &object);
  h.Matrix = static_cast<HYPRE_ParCSRMatrix>(object);
  h.IJb = h.NewVector(h.B);
  h.IJx = h.NewVector(h.X);

  HYPRE_BoomerAMGCreate(&h.Solver);
  HYPRE_BoomerAMGSetPrintLevel(h.Solver, 0);
  HYPRE_BoomerAMGSetCoarsenType(h.Solver, 10); // HMIS
  HYPRE_BoomerAMGSetStrongThreshold(h.Solver, 0.25);
  HYPRE_BoomerAMGSetInterpType(h.Solver, 6); // extended+i
  HYPRE_BoomerAMGSetPMaxElmts(h.Solver, 4);
  HYPRE_BoomerAMGSetRelaxType(h.Solver, 6); // symmetric hybrid Gauss-Seidel
  HYPRE_BoomerAMGSetNumSweeps(h.Solver, 1);
  HYPRE_BoomerAMGSetRelaxOrder(h.Solver, 0);
  // On the finest level ILU(1) replaces Gauss-Seidel. The graded CGAL
  // meshes keep their slivers, and P2 cells that are flat and lie against a
  // non-conducting region (insulation, an insulating contact) carry
  // low-energy modes localised on their 4-6 edge and vertex unknowns
  // (eigenvalues of the scaled matrix 10-30x below the smoothest global
  // mode). A point smoother hardly reduces them (low energy) and classical
  // interpolation, which follows the negative couplings, does not represent
  // them (half of a P2 matrix's couplings are positive): CG then needed
  // 34-146 iterations depending on where the slivers fell. An incomplete
  // factorisation solves such small local blocks almost exactly; with one
  // level of fill the iterations stay at 16-31 over 34 k .. 1.06 M unknowns
  // of the 3389 study (Documentation/Benchmarks/solver.md). The
  // factorisation of a symmetric matrix with a symmetric pattern is
  // symmetric, so the V-cycle stays symmetric as CG needs.
  HYPRE_BoomerAMGSetSmoothType(h.Solver, 5); // ILU (hypre's ParILU)
  HYPRE_BoomerAMGSetSmoothNumLevels(h.Solver, 1);
  HYPRE_BoomerAMGSetILULevel(h.Solver, 1);
  HYPRE_BoomerAMGSetMaxIter(h.Solver, 1); // one V-cycle per application
  HYPRE_BoomerAMGSetTol(h.Solver, 0.0);
  if (HYPRE_BoomerAMGSetup(h.Solver, h.Matrix, h.B, h.X))
  {
    HYPRE_ClearAllErrors();
    message = "BoomerAMG: hypre could not build the multigrid hierarchy";
    return false;
  }
  auto* data = static_cast<hypre_ParAMGData*>(static_cast<void*>(h.Solver));
  const int levels = hypre_ParAMGDataNumLevels(data);
  h.Levels = levels;
  // Operator complexity: nonzeros of all levels over those of the finest.
  double total = 0.0;
  for (int l = 0; l < levels; ++l)
  {
    hypre_ParCSRMatrix* level = hypre_ParAMGDataAArray(data)[l];
    total += static_cast<double>(hypre_CSRMatrixNumNonzeros(hypre_ParCSRMatrixDiag(level)) +
      hypre_CSRMatrixNumNonzeros(hypre_ParCSRMatrixOffd(level)));
  }
  h.Complexity = total / static_cast<double>(outer[n]);
  return true;
}

void BoomerAMG::Apply(const double* r, double* z) const
{
  Internal& h = *this->I;
  double* b = hypre_VectorData(hypre_ParVectorLocalVector(reinterpret_cast<hypre_ParVector*>(h.B)));
  double* x = hypre_VectorData(hypre_ParVectorLocalVector(reinterpret_cast<hypre_ParVector*>(h.X)));
  std::memcpy(b, r, sizeof(double) * h.N);
  std::memset(x, 0, sizeof(double) * h.N);
  HYPRE_BoomerAMGSolve(h.Solver, h.Matrix, h.B, h.X);
  HYPRE_ClearAllErrors(); // "not converged" after its single cycle is expected
  std::memcpy(z, x, sizeof(double) * h.N);
}

int BoomerAMG::GetLevels() const
{
  return this->I ? this->I->Levels : 0;
}

double BoomerAMG::GetOperatorComplexity() const
{
  return this->I ? this->I->Complexity : 0.0;
}
} // namespace field
} // namespace dbs
