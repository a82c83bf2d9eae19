// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSFieldSolver
 * @brief   Finite-element solver for the stationary current problem
 *          div(sigma grad V) = 0 on a labelled tetrahedral mesh (P1 or P2
 *          Lagrange elements), with voltage-controlled, current-controlled and
 *          floating contacts.
 *
 * Method. Galerkin finite elements (e.g. Braess, "Finite Elements", ch. II;
 * for DBS: Butson & McIntyre, Clin Neurophysiol 2005): find V in the
 * Lagrange space V_h of order p = Order (1 or 2) with the Dirichlet data
 * such that  sum_T sigma_T int_T grad V . grad phi dx = 0  for every basis
 * function phi vanishing on the Dirichlet nodes. sigma_T is the conductivity
 * of tetrahedron T's label (S/m, SetLabelConductivity). Element matrices are
 * exact: P1 has constant gradients (K_ij = sigma |T| grad l_i . grad l_j,
 * l the barycentric coordinates); P2 (basis l_i(2 l_i - 1), 4 l_i l_j) uses
 * the 4-point degree-2 rule, exact for its quadratic integrand. Assembly is
 * parallel over cells (vtkSMPTools). The linear system K_FF u_F = -K_FD u_D
 * is solved (diagonally scaled to unit diagonal) by preconditioned conjugate
 * gradients behind dbs::field::LinearSolver: incomplete Cholesky (Eigen, the
 * default), algebraic multigrid (hypre BoomerAMG) or PETSc on MPI ranks
 * (SetLinearSolver; Documentation/Field.md, "Linear solver"). The relative residual of the scaled system is
 * checked after every solve: a solve that does not reach 10 x Tolerance is an
 * error and no field is returned.
 *
 * Error orders (smooth solution, quasi-uniform mesh, exact geometry): L2
 * error O(h^(p+1)), H1 / |E| error O(h^p). A curved interface or boundary
 * approximated by flat faces limits P2 to O(h^2).
 *
 * Input: vtkUnstructuredGrid of linear tetrahedra (VTK_TETRA) in mm with an
 * integer cell array "label" (the mesher's convention; the voxelizer's label
 * table "LabelNames" in field data is passed on).
 *
 * Boundary conditions:
 * - SetLabelPotential(label, V): every node of a cell with that label is a
 *   Dirichlet node (voltage-controlled contact; also used by the tests).
 * - SetLabelCurrent(label, A): current-controlled contact, equipotential at an
 *   unknown potential, total current A into the tissue. Solved by
 *   superposition: one base solve (current contacts at 0 V) plus one unit
 *   solve per current contact (it at 1 V, every other Dirichlet value 0);
 *   the contact potentials c solve G c = I - I_base with the transfer
 *   conductances G from the unit solves.
 * - SetLabelFloating(label): equipotential with zero net current (one
 *   shared unknown for all its nodes; zero net current is then the natural
 *   condition).
 * - Outer boundary (faces of one conducting cell only): with
 *   GroundOuterBoundary on, Dirichlet OuterBoundaryPotential, or the value of
 *   BoundaryPotentialFunction when one is set (exact solutions in the tests);
 *   off: insulating (zero normal current). A node that is both on the outer
 *   boundary and in a contact takes the contact's condition.
 * - Interfaces to labels with conductivity 0 (insulation) are insulating;
 *   nodes touched only by non-conducting cells have no potential (NaN).
 *
 * Outputs: the mesh (P1: the input's tetrahedra; P2: VTK_QUADRATIC_TETRA with
 * the edge nodes added) with point array "potential" (V), cell arrays "E"
 * (= -grad V at the cell centre, V/mm), "|E|" and "conductivity". After
 * Update: the current (A) and potential of each contact label, its impedance
 * (V_label - V_ground) / I_label, the iterations and residual, the volume of
 * tissue activated (mm^3: the volume of the conducting region where the
 * finite-element |E| >= VTAThreshold, integrated inside the cells by
 * octasection, see SetVTASubdivision).
 *
 * Units: with sigma in S/m and lengths in mm, currents are
 * 1e-3 * sum of reactions (S/m * mm = 1e-3 S).
 *
 * Abort: the solve checks AbortExecute between conjugate-gradient
 * iterations (and re-announces its progress every 16 iterations, so that a
 * progress observer can set it): RequestData then fails with an error that
 * says "aborted" and returns no field.
 *
 * @warning Memory: the element matrices are stored before assembly (16 or 100
 * doubles per cell). Nothing to solve (no contact condition and no boundary
 * function), no reference potential (only current and floating contacts
 * without a grounded boundary), a label without a conductivity, two contact
 * labels sharing a node, or non-tetrahedral cells are errors.
 */
#ifndef vtkDBSFieldSolver_h
#define vtkDBSFieldSolver_h

#include "vtkDBSFieldModule.h" // For export macro
#include "vtkUnstructuredGridAlgorithm.h"

#include <map>    // For the label tables
#include <memory> // For the solution state
#include <string> // For the cell conductivity array name
#include <vector> // For the solution state

class vtkDataArray;
class vtkImplicitFunction;
class vtkUnstructuredGrid;

class VTKDBSFIELD_EXPORT vtkDBSFieldSolver : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkDBSFieldSolver* New();
  vtkTypeMacro(vtkDBSFieldSolver, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Element order: 1 (P1, linear) or 2 (P2, quadratic). Default 1.
  vtkSetClampMacro(Order, int, 1, 2);
  vtkGetMacro(Order, int);
  ///@}

  ///@{
  /// Relative residual tolerance of the conjugate gradients (default 1e-10).
  vtkSetClampMacro(Tolerance, double, 1e-15, 1e-2);
  vtkGetMacro(Tolerance, double);
  ///@}

  ///@{
  /// Iteration limit per solve (default 20000).
  vtkSetClampMacro(MaximumIterations, int, 1, 100000000);
  vtkGetMacro(MaximumIterations, int);
  ///@}

  /// The linear solvers (dbs::field::Backend has the same numbers).
  enum LinearSolvers
  {
    IncompleteCholesky = 0, ///< Eigen CG + incomplete Cholesky (default)
    AlgebraicMultigrid = 1, ///< Eigen CG + one hypre BoomerAMG V-cycle
    PETSc = 2,              ///< PETSc KSPCG + BoomerAMG on PETSC_COMM_WORLD (mpirun)
    /// AlgebraicMultigrid from AutomaticMultigridUnknowns free unknowns up
    /// (when this build has hypre), IncompleteCholesky below
    Automatic = 3
  };
  /// Where Automatic switches to multigrid: below it incomplete Cholesky's
  /// set-up + solve is the cheaper one on the graded 3389 meshes
  /// (Documentation/Benchmarks/solver.md), and it needs no MPI start.
  enum
  {
    AutomaticMultigridUnknowns = 50000
  };

  ///@{
  /// Linear solver (default IncompleteCholesky). A value outside the enum
  /// is an error and is not stored; one that this build lacks (hypre and
  /// PETSc are optional) fails the update with an error naming it.
  void SetLinearSolver(int solver);
  vtkGetMacro(LinearSolver, int);
  void SetLinearSolverToIncompleteCholesky() { this->SetLinearSolver(IncompleteCholesky); }
  void SetLinearSolverToAlgebraicMultigrid() { this->SetLinearSolver(AlgebraicMultigrid); }
  void SetLinearSolverToPETSc() { this->SetLinearSolver(PETSc); }
  /// "incomplete-cholesky", "amg", "petsc" or "auto".
  const char* GetLinearSolverAsString();
  /// The back end the last update used (Automatic resolved; -1 before one).
  vtkGetMacro(LinearSolverUsed, int);
  /// Whether this build has the linear solver.
  static bool IsLinearSolverAvailable(int solver);
  ///@}

  ///@{
  /// Conductivity of a label in S/m (0: non-conducting, e.g. insulation).
  /// A negative or non-finite value is an error and is not stored.
  void SetLabelConductivity(int label, double siemensPerMetre);
  double GetLabelConductivity(int label) const; ///< -1 when not set
  void RemoveAllLabelConductivities();
  ///@}

  ///@{
  /// Name of a cell array of conductivities (S/m, e.g. sampled from a tissue
  /// map) used for every cell whose label has no SetLabelConductivity and no
  /// contact condition; a label's conductivity, when set, wins (insulation,
  /// metal). One component: one value per cell. Four components: the values
  /// at the cell's four degree-2 quadrature points (barycentric
  /// (a, b, b, b) ... (b, b, b, a), a = 0.5854101966249685, the order of the
  /// corners), which P2's stiffness integrates point by point, so that a
  /// cell crossed by a tissue border weights each tissue where it lies
  /// (P1, with constant gradients, takes their mean). Empty (default): no
  /// such array. A named array missing from the input or of another number
  /// of components, or a negative or non-finite value in a cell that uses
  /// it, is an error.
  vtkSetStdStringFromCharMacro(CellConductivityArrayName);
  vtkGetCharFromStdStringMacro(CellConductivityArrayName);
  ///@}

  ///@{
  /// Contact conditions per label (see the class description). Setting one
  /// replaces the label's previous condition.
  void SetLabelPotential(int label, double volts);
  void SetLabelCurrent(int label, double amperes);
  void SetLabelFloating(int label);
  void RemoveLabelCondition(int label);
  void RemoveAllLabelConditions();
  ///@}

  ///@{
  /// Dirichlet condition on the outer boundary (default on, 0 V).
  vtkSetMacro(GroundOuterBoundary, bool);
  vtkGetMacro(GroundOuterBoundary, bool);
  vtkBooleanMacro(GroundOuterBoundary, bool);
  vtkSetClampMacro(OuterBoundaryPotential, double, -1e6, 1e6);
  vtkGetMacro(OuterBoundaryPotential, double);
  ///@}

  ///@{
  /// Outer-boundary potential as a function of position (V; mm), used
  /// instead of OuterBoundaryPotential when set and GroundOuterBoundary is on.
  void SetBoundaryPotentialFunction(vtkImplicitFunction* function);
  vtkGetObjectMacro(BoundaryPotentialFunction, vtkImplicitFunction);
  ///@}

  ///@{
  /// |E| threshold of the volume of tissue activated, V/mm (default 0.2).
  vtkSetClampMacro(VTAThreshold, double, 0.0, 1e12);
  vtkGetMacro(VTAThreshold, double);
  ///@}

  ///@{
  /// Levels of octasection for the VTA integral (default 4; [0, 8], others
  /// are rejected with an error). The activated volume is the volume where
  /// the finite-element |E| (affine E per P2 cell) reaches VTAThreshold:
  /// cells that the threshold surface may cross are split into 8 children
  /// of equal volume, recursively, children wholly above or below are
  /// decided exactly (|E| is convex), the last level by its centroid. 0: the
  /// cell-centre test (a whole cell counts when its centre value passes).
  void SetVTASubdivision(int levels);
  vtkGetMacro(VTASubdivision, int);
  ///@}

  ///@{
  /// Results of the last Update.
  int GetNumberOfIterations() const { return this->Iterations; } ///< sum over solves
  int GetNumberOfSolves() const { return this->Solves; }
  double GetResidual() const { return this->Residual; } ///< largest relative residual
  vtkIdType GetNumberOfUnknowns() const { return this->Unknowns; }
  double GetAssemblySeconds() const { return this->AssemblySeconds; }
  double GetSolveSeconds() const { return this->SolveSeconds; }
  /// The linear solver's preconditioner set-up (part of the assembly seconds).
  double GetSetupSeconds() const { return this->SetupSeconds; }
  double GetMinimumPotential() const { return this->PotentialRange[0]; }
  double GetMaximumPotential() const { return this->PotentialRange[1]; }
  double GetActivatedVolume() const { return this->ActivatedVolume; } ///< mm^3
  /**
   * The VTA rule of GetActivatedVolume applied to a field given from outside
   * (a superposition of solved fields, dbsplan.superposition): the volume
   * where |E| >= threshold for E affine in each cell, given by its values at
   * the cell's 4 corners (`cornerFields`: one tuple of 12 components per
   * cell, corner-major, V/mm), with the cells' volumes (`volumes`, mm^3),
   * by the same recursive octasection to `subdivision` levels ([0, 8]).
   * Returns -1 (and says why) on arrays that do not match or bad arguments.
   */
  static double ActivatedVolumeOfCornerFields(vtkDataArray* cornerFields, vtkDataArray* volumes,
    double threshold, int subdivision);
  double GetConductingVolume() const { return this->ConductingVolume; } ///< mm^3
  /// Current (A) from a contact label into the tissue (NaN if not a contact).
  double GetContactCurrent(int label) const;
  /// Potential (V) of a contact label (solved for current and floating ones).
  double GetContactPotential(int label) const;
  /// (V_label - V_ground) / I_label in ohms (NaN when no current flows).
  double GetContactImpedance(int label) const;
  /// Current (A) into the grounded outer boundary (negative: flowing out of the tissue).
  double GetOuterBoundaryCurrent() const { return this->OuterCurrent; }
  ///@}

  /// L2 and H1-seminorm errors of the last solution against an exact
  /// potential (its EvaluateGradient must be grad V), over the conducting
  /// cells with a degree-7 conical Gauss rule (64 points per cell):
  /// norms = { |u - u_h|_L2, |u|_L2, |grad(u - u_h)|_L2, |grad u|_L2 }.
  /// Returns false without a solution.
  bool ComputeErrorNorms(vtkImplicitFunction* exact, double norms[4]);

protected:
  vtkDBSFieldSolver();
  ~vtkDBSFieldSolver() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSFieldSolver(const vtkDBSFieldSolver&) = delete;
  void operator=(const vtkDBSFieldSolver&) = delete;

  struct Condition
  {
    int Type; // 0 potential, 1 current, 2 floating
    double Value;
  };
  struct ContactResult
  {
    double Current;
    double Potential;
  };
  struct Solution;
  struct Problem; // the state of one update, passed from step to step

  ///@{
  /// The steps of RequestData, in order; those returning int give 0 after
  /// a vtkErrorMacro.
  void ClearResults();
  /// Mesh, label array, cell types, and that some contact drives a current.
  int ValidateInput(vtkUnstructuredGrid* input, Problem& p);
  /// Per cell: conductivity and contact condition (a label needs one of them).
  int ClassifyCells(Problem& p);
  /// Node numbers: the mesh points, then (P2) the unique edges.
  void NumberNodes(Problem& p);
  /// Element stiffness matrices and volumes (parallel); degenerate cells left out.
  void ComputeElementMatrices(Problem& p);
  /// Contact nodes and active nodes; touching contact labels are an error.
  int MarkContactNodes(Problem& p);
  /// Nodes on the outer boundary faces (with GroundOuterBoundary).
  void MarkOuterBoundary(Problem& p);
  /// Free, floating and Dirichlet numbering.
  int NumberUnknowns(Problem& p);
  /// The global matrices K_FF, K_FD, K_DD; a free node without conductor is an error.
  int AssembleSystem(Problem& p);
  /// The preconditioned conjugate-gradient solver on K_FF.
  int PrepareLinearSolver(Problem& p);
  /// The base solve and, for current-controlled contacts, the superposition.
  int SolveContacts(Problem& p);
  /// Node values, contact currents and potentials, potential range.
  void CollectResults(Problem& p);
  /// The output mesh and its arrays; activated and conducting volumes.
  void WriteOutput(const Problem& p, vtkUnstructuredGrid* output);
  /// The volume where |E| >= VTAThreshold (sub-cell octasection).
  double IntegrateActivatedVolume(const Problem& p) const;
  /// What ComputeErrorNorms needs.
  void KeepSolution(Problem& p);
  ///@}

  int Order = 1;
  int LinearSolver = IncompleteCholesky;
  int LinearSolverUsed = -1;
  double Tolerance = 1e-10;
  int MaximumIterations = 20000;
  bool GroundOuterBoundary = true;
  double OuterBoundaryPotential = 0.0;
  vtkImplicitFunction* BoundaryPotentialFunction = nullptr;
  double VTAThreshold = 0.2;
  int VTASubdivision = 4;
  std::map<int, double> Conductivities;
  std::string CellConductivityArrayName;
  std::map<int, Condition> Conditions;

  int Iterations = 0;
  int Solves = 0;
  double Residual = 0.0;
  vtkIdType Unknowns = 0;
  double AssemblySeconds = 0.0;
  double SolveSeconds = 0.0;
  double SetupSeconds = 0.0;
  double PotentialRange[2] = { 0.0, 0.0 };
  double ActivatedVolume = 0.0;
  double ConductingVolume = 0.0;
  double OuterCurrent = 0.0;
  std::map<int, ContactResult> Results;
  std::unique_ptr<Solution> Last;
};

#endif
