// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsFieldHypre.h
 * @brief   One hypre BoomerAMG hierarchy of a symmetric sparse matrix, applied
 *          as a preconditioner (one V-cycle per application), in this process.
 *
 * Used by the AlgebraicMultigrid back end of dbsFieldLinearSolver.h. The
 * settings are the usual ones for 3D scalar elliptic problems as the hypre
 * manual (BoomerAMG section) recommends them for use inside CG: HMIS
 * coarsening with strength threshold 0.25, extended+i interpolation truncated
 * to 4 entries per row, symmetric hybrid Gauss–Seidel (relax type 6) with one
 * sweep down and up (a symmetric V-cycle, so CG stays valid), no aggressive
 * coarsening; on the finest level hypre's ILU(1) instead of Gauss–Seidel
 * (the sliver modes of graded P2 meshes, dbsFieldHypre.cxx and
 * Documentation/Field.md "Linear solver"). Built only when hypre was found
 * (DBSPLAN_HAVE_HYPRE).
 */
#ifndef dbsFieldHypre_h
#define dbsFieldHypre_h

#include <memory>
#include <string>

namespace dbs
{
namespace field
{
/// MPI_Init (thread level serialized) unless the program did it, with
/// MPI_Finalize at exit; false with a message when MPI cannot start.
bool EnsureMPI(std::string& message);

class BoomerAMG
{
public:
  BoomerAMG();
  ~BoomerAMG();
  BoomerAMG(const BoomerAMG&) = delete;
  BoomerAMG& operator=(const BoomerAMG&) = delete;

  /// The hierarchy of the n x n symmetric matrix given in compressed
  /// columns (= compressed rows, being symmetric). False with a message on
  /// failure.
  bool Setup(int n, const int* outer, const int* inner, const double* values, std::string& message);
  /// z = one V-cycle applied to r (both of size n).
  void Apply(const double* r, double* z) const;
  /// Levels of the hierarchy and its operator complexity (0 before Setup).
  int GetLevels() const;
  double GetOperatorComplexity() const;

private:
  struct Internal;
  std::unique_ptr<Internal> I;
};
} // namespace field
} // namespace dbs

#endif
