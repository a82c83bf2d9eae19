// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSTetraMesher
 * @brief   Tetrahedral mesh of a label image (brain, leads, tissues) by CGAL
 *          Mesh_3, with the leads as exact geometry instead of voxels.
 *
 * Method (Jamin, Alliez, Yvinec, Boissonnat, "CGALmesh: a generic framework
 * for Delaunay mesh generation", ACM TOMS 41(4), 2015; Rineau & Yvinec 2007):
 * Delaunay refinement of a restricted Delaunay triangulation. The domain is a
 * labelling function f: R^3 -> {0..255}, 0 outside. Over the image it is what
 * CGAL's Labeled_mesh_domain_3::create_labeled_image_mesh_domain builds: the
 * label whose indicator function, trilinearly interpolated, is largest
 * (smooth interfaces halfway between voxel centres). Inside each lead added
 * with AddLead() (and where the image is not 0) f is the lead's exact label:
 * vtkDBSLeadGeometry's solid (shaft: distance to the axis <= r for
 * 0 <= t <= |P2 - P1|, tip: |p - P1| <= r) split into contacts by the
 * catalogue's axial intervals and arcs in the vtkDBSLead frame. The edges of
 * every contact (rings where contact meets insulation, segment sides) are
 * protected as 1D features (protecting balls, Cheng, Dey & Ramos 2007), so
 * the contact surfaces end exactly on the catalogue's boundaries. Voxels
 * that the image labels as a lead first get the tissue around them (the
 * most frequent non-lead label of their 6 neighbours, filled inwards), so a
 * lead voxel outside the brain becomes 0 and one inside becomes brain.
 *
 * Criteria, named as CGAL names them (Mesh_criteria_3): FacetAngle (lower
 * bound on surface triangle angles, degrees), FacetSize (upper bound on the
 * radius of a surface Delaunay ball, mm), FacetDistance (upper bound on the
 * distance between a facet's circumcentre and its Delaunay ball centre, mm),
 * CellRadiusEdgeRatio (circumradius / shortest edge), CellSize (circumradius
 * bound, mm). A per-label size s_L (SetLabelCellSize, and LeadCellSize for
 * every lead label) caps the cell size inside label L at s_L and, on a
 * surface between labels L1 and L2, the facet size at min(s_L1, s_L2) and
 * the facet distance at a fiftieth of it: fine at the contacts, coarse far
 * away. With EdgeCellSize > 0 a size field graded to the contact edges,
 * s(d) = EdgeCellSize + SizeGrading * d (d the distance to the nearest
 * contact edge), caps the cell and facet sizes everywhere (Babuska & Kellogg
 * style grading towards an edge singularity; see SetEdgeCellSize). Optimisers after refinement, in CGAL's order: Lloyd, ODT (off by
 * default), perturbation and exudation (on).
 *
 * Output port 0: vtkUnstructuredGrid of linear tetrahedra (VTK_TETRA,
 * positive volume) in world mm (origin, spacing and direction honoured),
 * cell data "label" (int: the label values), the input's field data (the
 * voxelizer's "LabelNames") copied unchanged. Port 1: vtkPolyData of the
 * boundary and interface triangles on the same points, cell data "labels"
 * (2 ints: the higher and the lower label on the two sides, 0 outside); each
 * triangle's normal points from its first label into the second.
 *
 * Input: a single-component image, labels 0..255 (integer values of any
 * scalar type), at least 2 voxels along each axis and at least two distinct
 * values. With leads, their labels follow vtkDBSLeadVoxelizer's numbering
 * (2, then per lead insulation and contacts); when the input has a
 * "LabelNames" table it must agree. Errors (no output): empty or 2D image,
 * a single value, labels out of range or non-integral, a criterion <= 0, a
 * non-orthonormal direction matrix, an invalid lead, an estimated memory
 * above the limit, a label present in the input that no tetrahedron carries
 * (named: the criteria cannot resolve it), or a CGAL failure.
 *
 * Initial points: CGAL's own (protecting balls on the contact edges, random
 * rays from the box centre) miss parts much smaller than the image, which
 * are then meshed as their surroundings; so every lead piece (tip, contact,
 * insulation gap, segment) and every 6-connected component of the image
 * gets vertices on its surface before the refinement: the first crossing
 * of the labelling along short segments from inside the part outwards
 * (SeedEveryPart). After meshing, every lead piece whose centre is in the
 * domain must carry tetrahedra of its label (else an error names it). The
 * pieces are vtkDBSLeadGeometry's.
 *
 * RequestData runs these steps in order, each a private method: check the
 * criteria, read the label image, add the leads (their geometry and
 * labels), replace the image's lead voxels by their tissue, set the
 * per-label sizes, add the exact leads (labelling, protected edges and the
 * graded size field), estimate the memory, add the initial points, generate the mesh (CGAL), check
 * the lead pieces and the labels, fill the outputs.
 *
 * Sequential (CGAL::Sequential_tag) by default: for a given Seed the mesh is
 * the same on every run. Parallel (CGAL::Parallel_tag, TBB) when built with
 * TBB and Parallel is on: valid meshes, not reproducible.
 *
 * @warning CGAL's refinement terminates for FacetAngle <= 30 and
 * CellRadiusEdgeRatio >= 2; other values may not terminate. Slivers may
 * survive exudation (see the quality report's dihedral angles). The
 * interfaces of image labels are as smooth as labelled trilinear
 * interpolation makes them: their volume errors are the voxelization's.
 * Memory is estimated from the label volumes and the size bounds, a rough
 * (about 2x) figure.
 *
 * Abort: AbortExecute, set by a progress observer (asked between CGAL's
 * stages) or by another thread at any time (a watcher stops CGAL's
 * refinement through its stop flag within 20 ms), makes RequestData fail
 * with an error that says "aborted" and return no mesh.
 * @warning CGAL's optimisers (Lloyd, ODT, perturb, exude) have no stop flag:
 * an abort while one runs takes effect when it ends (exude is most of the
 * meshing time at the default criteria).
 */

#ifndef vtkDBSTetraMesher_h
#define vtkDBSTetraMesher_h

#include "vtkDBSMeshingModule.h" // For export macro
#include "vtkUnstructuredGridAlgorithm.h"

#include <map>    // For the per-label sizes
#include <string> // For the last stage

class vtkCollection;
class vtkDBSLead;
class vtkImageData;
class vtkPolyData;
class vtkUnstructuredGrid;

class VTKDBSMESHING_EXPORT vtkDBSTetraMesher : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkDBSTetraMesher* New();
  vtkTypeMacro(vtkDBSTetraMesher, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum OutputPort
  {
    MeshPort = 0,
    BoundaryPort = 1
  };

  ///@{
  /// CGAL's Mesh_criteria_3 bounds (degrees, mm, ratio). The setters refuse
  /// a value outside its range with an error and keep the previous value:
  /// FacetAngle [0, 30] degrees and CellRadiusEdgeRatio [2, 1e6] (where
  /// CGAL's refinement is proven to terminate), the sizes [0, 1e6] mm. A
  /// criterion of 0 is an error at execution, and so is a FacetSize or
  /// FacetDistance below 1e-3 of the smallest voxel (it resolves nothing the
  /// labels hold, and CGAL's edge protection would not end).
  void SetFacetAngle(double value);
  vtkGetMacro(FacetAngle, double);
  void SetFacetSize(double value);
  vtkGetMacro(FacetSize, double);
  void SetFacetDistance(double value);
  vtkGetMacro(FacetDistance, double);
  void SetCellRadiusEdgeRatio(double value);
  vtkGetMacro(CellRadiusEdgeRatio, double);
  void SetCellSize(double value);
  vtkGetMacro(CellSize, double);
  ///@}

  ///@{
  /// Per-label size bound (mm) for label 1..255; 0 removes it. An explicit
  /// label size wins over LeadCellSize.
  void SetLabelCellSize(int label, double size);
  double GetLabelCellSize(int label) const;
  void RemoveAllLabelCellSizes();
  ///@}

  ///@{
  /// Size bound (mm) for every lead label (insulation and contacts); 0: none.
  void SetLeadCellSize(double value);
  vtkGetMacro(LeadCellSize, double);
  ///@}

  ///@{
  /// Size bound (mm) for the leads' insulation labels instead of
  /// LeadCellSize (0: LeadCellSize). The contacts keep LeadCellSize; a
  /// coarser insulation spares the long shaft's fine surface.
  void SetInsulationCellSize(double value);
  vtkGetMacro(InsulationCellSize, double);
  ///@}

  ///@{
  /// Size graded to the contact edges (off when EdgeCellSize is 0, the
  /// default): the cell size (circumradius) and facet size bound at a point
  /// at distance d (mm) from the nearest contact edge (the rings where a
  /// contact meets insulation, a segment's sides) is
  ///   s(d) = EdgeCellSize + SizeGrading * d,
  /// on top of CellSize, FacetSize and the per-label sizes (the smallest
  /// bound wins); the protecting balls along the edges are spaced at
  /// EdgeCellSize. The potential near an edge between a Dirichlet contact
  /// and insulation behaves like d^(1/2) (a re-entrant Dirichlet-Neumann
  /// corner of angle pi), so the field error is concentrated there; a
  /// size that grows linearly away from the edge resolves it at a cost of
  /// O(1 / (SizeGrading^2 EdgeCellSize)) cells per mm of edge.
  /// The setters reject values out of range ([0, 1e3] mm; (0, 10]) with an
  /// error and keep the previous value.
  void SetEdgeCellSize(double millimetres);
  vtkGetMacro(EdgeCellSize, double);
  void SetSizeGrading(double millimetresPerMillimetre);
  vtkGetMacro(SizeGrading, double);
  /// The graded bound s at a world point (mm) for the leads added: what
  /// the criteria use (+inf when grading is off or there are no leads).
  double EvaluateGradedSize(const double world[3]);
  ///@}

  ///@{
  /// Absolute precision (mm) of the surface points found by bisection
  /// (CGAL's relative_error_bound times the image box diagonal).
  void SetErrorBound(double value);
  vtkGetMacro(ErrorBound, double);
  ///@}

  ///@{
  /// Protect the contacts' edges as 1D features (on by default).
  vtkSetMacro(ProtectLeadEdges, bool);
  vtkGetMacro(ProtectLeadEdges, bool);
  vtkBooleanMacro(ProtectLeadEdges, bool);
  ///@}

  ///@{
  /// Optimisers (CGAL names): Lloyd and ODT smoothing off, perturbation and
  /// exudation on by default; OptimiserTimeLimit (s) for each, 0: none (a
  /// time limit makes the mesh depend on the machine's speed).
  vtkSetMacro(Lloyd, bool);
  vtkGetMacro(Lloyd, bool);
  vtkBooleanMacro(Lloyd, bool);
  vtkSetMacro(Odt, bool);
  vtkGetMacro(Odt, bool);
  vtkBooleanMacro(Odt, bool);
  vtkSetMacro(Perturb, bool);
  vtkGetMacro(Perturb, bool);
  vtkBooleanMacro(Perturb, bool);
  vtkSetMacro(Exude, bool);
  vtkGetMacro(Exude, bool);
  vtkBooleanMacro(Exude, bool);
  void SetOptimiserTimeLimit(double value);
  vtkGetMacro(OptimiserTimeLimit, double);
  ///@}

  ///@{
  /// Seed of CGAL's random generator (same seed, same mesh).
  vtkSetMacro(Seed, unsigned int);
  vtkGetMacro(Seed, unsigned int);
  ///@}

  ///@{
  /// Initial points on every part (on by default): every lead piece (tip,
  /// contacts, insulation between them, segments) and every 6-connected
  /// component of the image gets a vertex on its surface before refinement.
  /// Off: CGAL's own initial points only (random rays from the box centre,
  /// as make_mesh_3 places them), which can miss a part much smaller than
  /// the image; kept for comparison and diagnosis.
  vtkSetMacro(SeedEveryPart, bool);
  vtkGetMacro(SeedEveryPart, bool);
  vtkBooleanMacro(SeedEveryPart, bool);
  ///@}

  ///@{
  /// Parallel refinement and optimisation (CGAL::Parallel_tag, TBB threads;
  /// off by default). The parallel mesh is valid but not reproducible: it
  /// depends on the thread schedule. An error when DBSPlan was built
  /// without TBB (see ParallelAvailable()).
  vtkSetMacro(Parallel, bool);
  vtkGetMacro(Parallel, bool);
  vtkBooleanMacro(Parallel, bool);
  static bool ParallelAvailable();
  ///@}

  ///@{
  /// Memory limit (MiB) for the estimate; 0 = what this process may still
  /// allocate (dbs::AvailableMemory: RLIMIT_AS, cgroup limit), not the machine's free memory.
  void SetMemoryLimit(double value);
  vtkGetMacro(MemoryLimit, double);
  ///@}

  ///@{
  /// The leads meshed as exact geometry (kept by reference).
  void AddLead(vtkDBSLead* lead);
  void RemoveAllLeads();
  int GetNumberOfLeads();
  vtkDBSLead* GetLead(int index);
  ///@}

  ///@{
  /// The last execution's estimate (cells, MiB) and the stage reached.
  vtkGetMacro(EstimatedNumberOfCells, double);
  vtkGetMacro(EstimatedMemory, double);
  vtkGetMacro(RefinementTime, double);
  vtkGetMacro(OptimisationTime, double);
  vtkGetMacro(NumberOfSeedPoints, vtkIdType);
  vtkGetMacro(NumberOfImageComponents, vtkIdType);
  const char* GetLastStage() const { return this->LastStage.c_str(); }
  ///@}

  /// The boundary and interface triangles (port 1).
  vtkPolyData* GetBoundaryOutput();

  vtkMTimeType GetMTime() override;

protected:
  vtkDBSTetraMesher();
  ~vtkDBSTetraMesher() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int FillOutputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSTetraMesher(const vtkDBSTetraMesher&) = delete;
  void operator=(const vtkDBSTetraMesher&) = delete;

  /// The state of one execution, handed from step to step (the .cxx).
  struct Work;

  ///@{
  /// The steps of RequestData, in order; those returning bool report an
  /// error and return false when the execution must stop.
  bool CheckCriteria();
  bool CheckSurfaceCriteria(const Work& work);
  bool ReadLabelImage(vtkImageData* input, Work& work);
  bool AddLeads(Work& work);
  void ReplaceLeadVoxels(Work& work);
  void SetSizes(Work& work);
  void AddExactLeads(Work& work);
  bool EstimateMemory(Work& work);
  void AddInitialPoints(Work& work);
  bool GenerateMesh(Work& work);
  bool CheckLeadPieces(Work& work);
  bool CheckLabels(Work& work);
  void FillOutputs(Work& work, vtkUnstructuredGrid* grid, vtkPolyData* boundary);
  ///@}

  double FacetAngle = 30.0;
  double FacetSize = 3.0;
  double FacetDistance = 2.0;
  double CellRadiusEdgeRatio = 3.0;
  double CellSize = 4.0;
  double LeadCellSize = 0.3;
  double InsulationCellSize = 0.0;
  double EdgeCellSize = 0.0;
  double SizeGrading = 0.25;
  bool ProtectLeadEdges = true;
  bool Lloyd = false;
  bool Odt = false;
  bool Perturb = true;
  bool Exude = true;
  double OptimiserTimeLimit = 0.0;
  unsigned int Seed = 0;
  double MemoryLimit = 0.0;
  double ErrorBound = 1.0e-3;
  bool SeedEveryPart = true;
  bool Parallel = false;
  vtkIdType NumberOfSeedPoints = 0;
  vtkIdType NumberOfImageComponents = 0;
  double RefinementTime = 0.0;
  double OptimisationTime = 0.0;
  std::map<int, double> LabelCellSizes;
  vtkCollection* Leads;
  double EstimatedNumberOfCells = 0.0;
  double EstimatedMemory = 0.0;
  std::string LastStage;
};

#endif
