// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSTetraMesher.h"

#include "dbsCheckedSetter.h"
#include "dbsMesh3.h"
#include "dbsResourceGuard.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadGeometry.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkCollection.h"
#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkIdTypeArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkStringArray.h"
#include "vtkUnstructuredGrid.h"

#include <glm/glm.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkDBSTetraMesher);

namespace
{
/// The smallest FacetSize / FacetDistance, as a fraction of the smallest voxel
/// (dbsplan.meshing.MINIMUM_FRACTION_OF_VOXEL is the same bound).
constexpr double MinimumFacetFractionOfVoxel = 1.0e-3;

/// Local frame (Spacing * ijk) <-> world (Origin + Direction * local).
struct Frame
{
  glm::dmat3 Direction{ 1.0 };
  glm::dvec3 Origin{ 0.0 };
  glm::dvec3 World(const double local[3]) const
  {
    return this->Origin + this->Direction * glm::dvec3(local[0], local[1], local[2]);
  }
  std::array<double, 3> Local(const glm::dvec3& world) const
  {
    const glm::dvec3 q = glm::transpose(this->Direction) * (world - this->Origin);
    return { q.x, q.y, q.z };
  }
};

/// Copies the input's labels into uint8, checking the range and integrality.
/// Returns the index of the first bad voxel (or -1) and its value.
template <class T>
vtkIdType ToLabels(const T* in, vtkIdType n, std::uint8_t* out, double& bad)
{
  std::atomic<vtkIdType> first(n);
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType v = begin; v < end; ++v)
    {
      const double value = static_cast<double>(in[v]);
      if (!(value >= 0.0 && value <= 255.0) || value != std::floor(value))
      {
        vtkIdType current = first.load();
        while (v < current && !first.compare_exchange_weak(current, v))
        {
        }
        return;
      }
      out[v] = static_cast<std::uint8_t>(value);
    }
  });
  if (first.load() < n)
  {
    bad = static_cast<double>(in[first.load()]);
    return first.load();
  }
  return -1;
}

/// Initial-point segments for every 6-connected component of every label of
/// the image: from the component's deepest voxel (farthest, in 6-steps, from
/// another label or the image's faces) along the six axis directions to the
/// first voxel of another label (or one beyond the image).
void AddComponentSeeds(const std::vector<std::uint8_t>& labels, const int dims[3],
  const double spacing[3], const int extentMin[3], std::vector<dbs::mesh3::SeedSegment>& seeds,
  vtkIdType& components)
{
  const vtkIdType nx = dims[0], ny = dims[1], nz = dims[2];
  const vtkIdType n = nx * ny * nz;
  const vtkIdType strides[3] = { 1, nx, nx * ny };
  auto ijk = [&](vtkIdType v, int c[3]) {
    c[0] = static_cast<int>(v % nx);
    c[1] = static_cast<int>((v / nx) % ny);
    c[2] = static_cast<int>(v / (nx * ny));
  };
  // The 6 neighbours of voxel v inside the image, in a fixed order.
  auto forNeighbours = [&](vtkIdType v, auto&& visit) {
    int c[3];
    ijk(v, c);
    for (int a = 0; a < 3; ++a)
    {
      for (int d : { -1, 1 })
      {
        if (c[a] + d >= 0 && c[a] + d < dims[a])
        {
          visit(v + d * strides[a]);
        }
      }
    }
  };
  constexpr std::uint16_t unset = 0xFFFF;
  std::vector<std::uint16_t> depth(static_cast<std::size_t>(n), unset);
  std::vector<vtkIdType> queue;
  for (vtkIdType v = 0; v < n; ++v)
  {
    int c[3];
    ijk(v, c);
    bool edge = false;
    for (int a = 0; a < 3 && !edge; ++a)
    {
      edge = c[a] == 0 || c[a] == dims[a] - 1 || labels[v - strides[a]] != labels[v] ||
        labels[v + strides[a]] != labels[v];
    }
    if (edge)
    {
      depth[v] = 0;
      queue.push_back(v);
    }
  }
  for (std::size_t head = 0; head < queue.size(); ++head)
  {
    const vtkIdType v = queue[head];
    forNeighbours(v, [&](vtkIdType w) {
      if (depth[w] == unset && labels[w] == labels[v])
      {
        depth[w] = static_cast<std::uint16_t>(std::min<int>(depth[v] + 1, unset - 1));
        queue.push_back(w);
      }
    });
  }
  std::vector<std::int32_t> component(static_cast<std::size_t>(n), -1);
  std::vector<vtkIdType> stack;
  components = 0;
  for (vtkIdType start = 0; start < n; ++start)
  {
    if (component[start] >= 0)
    {
      continue;
    }
    const std::int32_t id = static_cast<std::int32_t>(components++);
    vtkIdType deepest = start;
    component[start] = id;
    stack.assign(1, start);
    while (!stack.empty())
    {
      const vtkIdType v = stack.back();
      stack.pop_back();
      if (depth[v] > depth[deepest])
      {
        deepest = v;
      }
      forNeighbours(v, [&](vtkIdType w) {
        if (component[w] < 0 && labels[w] == labels[start])
        {
          component[w] = id;
          stack.push_back(w);
        }
      });
    }
    int c[3];
    ijk(deepest, c);
    for (int a = 0; a < 3; ++a)
    {
      for (int d : { -1, 1 })
      {
        int e[3] = { c[0], c[1], c[2] };
        do
        {
          e[a] += d;
        } while (e[a] >= 0 && e[a] < dims[a] &&
          labels[e[0] + nx * (e[1] + ny * static_cast<vtkIdType>(e[2]))] == labels[deepest]);
        dbs::mesh3::SeedSegment seed;
        for (int b = 0; b < 3; ++b)
        {
          seed.Inside[b] = (c[b] + extentMin[b]) * spacing[b];
          seed.Outside[b] = (e[b] + extentMin[b]) * spacing[b];
        }
        seeds.push_back(seed);
      }
    }
  }
}

/// Volume of a regular tetrahedron whose circumradius is `radius`:
/// edge = 4 R / sqrt(6), V = edge^3 / (6 sqrt(2)).
double RegularTetrahedronVolume(double radius)
{
  const double edge = 4.0 * radius / std::sqrt(6.0);
  return edge * edge * edge / (6.0 * std::sqrt(2.0));
}

/// Human-readable name of a lead piece ("left/insulation (label 2, s 0-1.5 mm)").
std::string PieceName(vtkDBSLeadGeometry* lead, int piece, vtkStringArray* names)
{
  std::ostringstream os;
  const int label = lead->GetPieceLabel(piece);
  if (names && names->GetNumberOfValues() > label)
  {
    os << names->GetValue(label);
  }
  else
  {
    os << lead->GetLabelName(lead->GetPieceContact(piece));
  }
  const double a0 = lead->GetPieceAngleStart(piece), a1 = lead->GetPieceAngleEnd(piece);
  os << " (label " << label << ", s " << lead->GetPieceStart(piece) << "-"
     << lead->GetPieceEnd(piece) << " mm";
  if (a1 - a0 < 360.0)
  {
    os << ", " << a0 << "-" << a1 << " deg";
  }
  os << ")";
  return os.str();
}

/// World point at axial position s, distance rho from the axis and angle
/// (degrees) in a lead's frame.
/// The contact edges as the graded size field sees them: closed curves
/// (rings) as exact circles, open ones (a segment's arcs and side lines) as
/// their polylines; all in one frame (the mesher's local frame).
struct EdgeDistance
{
  struct Circle
  {
    glm::dvec3 Centre, Normal;
    double Radius;
  };
  std::vector<Circle> Circles;
  std::vector<std::vector<glm::dvec3>> Polylines;

  void Add(const std::vector<glm::dvec3>& curve)
  {
    if (curve.size() > 3 && glm::length(curve.front() - curve.back()) < 1e-12)
    {
      // A ring: centre, normal and radius of the polyline's points.
      glm::dvec3 centre(0.0);
      for (std::size_t i = 0; i + 1 < curve.size(); ++i)
      {
        centre += curve[i];
      }
      centre /= static_cast<double>(curve.size() - 1);
      glm::dvec3 normal(0.0);
      double radius = 0.0;
      for (std::size_t i = 0; i + 1 < curve.size(); ++i)
      {
        normal += glm::cross(curve[i] - centre, curve[i + 1] - centre);
        radius += glm::length(curve[i] - centre);
      }
      this->Circles.push_back(
        { centre, glm::normalize(normal), radius / static_cast<double>(curve.size() - 1) });
    }
    else if (!curve.empty())
    {
      this->Polylines.push_back(curve);
    }
  }

  bool Empty() const { return this->Circles.empty() && this->Polylines.empty(); }

  /// Distance (mm) from p to the nearest edge.
  double operator()(const glm::dvec3& p) const
  {
    double best2 = std::numeric_limits<double>::infinity();
    for (const Circle& c : this->Circles)
    {
      const glm::dvec3 q = p - c.Centre;
      const double axial = glm::dot(q, c.Normal);
      const double radial = glm::length(q - axial * c.Normal) - c.Radius;
      best2 = std::min(best2, axial * axial + radial * radial);
    }
    for (const auto& line : this->Polylines)
    {
      for (std::size_t i = 0; i + 1 < line.size(); ++i)
      {
        const glm::dvec3 ab = line[i + 1] - line[i];
        const double l2 = glm::dot(ab, ab);
        const double t = l2 > 0.0 ? glm::clamp(glm::dot(p - line[i], ab) / l2, 0.0, 1.0) : 0.0;
        const glm::dvec3 d = p - (line[i] + t * ab);
        best2 = std::min(best2, glm::dot(d, d));
      }
    }
    return std::sqrt(best2);
  }
};

/// The contact edges of a lead (world mm): rings where a contact meets
/// insulation (closed: the first point repeated) and a segment's arcs and
/// side lines, as fine polylines whose chords are the feature geometry.
std::vector<std::vector<glm::dvec3>> ContactEdges(vtkDBSLeadGeometry* lead)
{
  std::vector<std::vector<glm::dvec3>> curves;
  vtkDBSElectrodeModel* model = lead->GetModel();
  auto surface = [&lead](double s, double angle) {
    glm::dvec3 p;
    lead->GetSurfacePoint(s, angle, glm::value_ptr(p));
    return p;
  };
  for (int k = 0; k < model->GetNumberOfContacts(); ++k)
  {
    const bool segment = model->IsContactSegment(k);
    const double a0 = segment ? model->GetContactAngleStart(k) : 0.0;
    const double extent = segment ? model->GetContactAngleExtent(k) : 360.0;
    for (double sv : { model->GetContactStart(k), model->GetContactEnd(k) })
    {
      // No edge at the very tip (a contact that starts at s = 0).
      if (sv < 1e-6 * lead->GetRadius())
      {
        continue;
      }
      const int steps = std::max(8, static_cast<int>(std::ceil(extent / 2.0)));
      std::vector<glm::dvec3> arc;
      for (int i = 0; i <= steps; ++i)
      {
        // The last angle exactly a0 + extent: it must be the very point
        // where the segment's side line ends (a shared corner).
        arc.push_back(surface(sv, i == steps ? a0 + extent : a0 + extent * i / steps));
      }
      if (!segment)
      {
        arc.back() = arc.front(); // closed: the first point repeated
      }
      curves.push_back(arc);
    }
    if (segment)
    {
      for (double angle : { a0, a0 + extent })
      {
        const double s0 = model->GetContactStart(k), s1 = model->GetContactEnd(k);
        std::vector<glm::dvec3> line;
        const int steps = std::max(2, static_cast<int>(std::ceil((s1 - s0) / 0.05)));
        for (int i = 0; i <= steps; ++i)
        {
          line.push_back(
            surface(i == 0 ? s0 : (i == steps ? s1 : s0 + (s1 - s0) * i / steps), angle));
        }
        curves.push_back(line);
      }
    }
  }
  return curves;
}

glm::dvec3 LeadPoint(const vtkDBSLeadGeometry* lead, double s, double rho, double angle)
{
  const double coordinates[3] = { s, rho, angle };
  glm::dvec3 p;
  lead->LeadToWorld(coordinates, glm::value_ptr(p));
  return p;
}
} // namespace

/// The state of one execution, handed from step to step of RequestData.
struct vtkDBSTetraMesher::Work
{
  vtkImageData* Image = nullptr;
  int Dimensions[3] = { 0, 0, 0 };
  double Spacing[3] = { 1.0, 1.0, 1.0 };
  vtkIdType NumberOfVoxels = 0;
  Frame World;
  /// The labels the domain uses (lead voxels replaced by their tissue), and
  /// their voxel counts.
  std::vector<std::uint8_t> Labels;
  std::array<vtkIdType, 256> Counts{};
  /// The input's "LabelNames" (may be null).
  vtkStringArray* Names = nullptr;
  /// The exact leads and the labels they use.
  std::vector<vtkSmartPointer<vtkDBSLeadGeometry>> Leads;
  int FirstLeadLabel = vtkDBSLeadGeometry::FirstLeadLabel;
  int LastLeadLabel = vtkDBSLeadGeometry::FirstLeadLabel - 1;
  dbs::mesh3::Input In;
  dbs::mesh3::Output Out;
  /// The contact edges in the local frame (the graded size field's distance).
  EdgeDistance Edges;

  bool IsLeadLabel(int label) const
  {
    return !this->Leads.empty() && label >= this->FirstLeadLabel && label <= this->LastLeadLabel;
  }

  /// The size bound (mm) inside label l: its own bound capped by CellSize.
  double SizeOf(int l) const
  {
    return this->In.LabelSize[l] > 0.0 ? std::min(this->In.LabelSize[l], this->In.CellSize)
                                       : this->In.CellSize;
  }

  /// The domain's image label at the voxel nearest to a world point (0
  /// outside the image).
  int LabelAtWorld(const glm::dvec3& w) const
  {
    const std::array<double, 3> q = this->World.Local(w);
    int ijk[3];
    for (int a = 0; a < 3; ++a)
    {
      ijk[a] = static_cast<int>(std::lround(q[a] / this->Spacing[a])) - this->In.ExtentMin[a];
      if (ijk[a] < 0 || ijk[a] >= this->Dimensions[a])
      {
        return 0;
      }
    }
    return this->Labels[ijk[0] +
      static_cast<vtkIdType>(this->Dimensions[0]) *
        (ijk[1] + static_cast<vtkIdType>(this->Dimensions[1]) * ijk[2])];
  }
};

vtkDBSTetraMesher::vtkDBSTetraMesher()
  : Leads(vtkCollection::New())
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(2);
}

vtkDBSTetraMesher::~vtkDBSTetraMesher()
{
  this->Leads->Delete();
}

int vtkDBSTetraMesher::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

int vtkDBSTetraMesher::FillOutputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkDataObject::DATA_TYPE_NAME(),
    port == MeshPort ? "vtkUnstructuredGrid" : "vtkPolyData");
  return 1;
}

bool vtkDBSTetraMesher::ParallelAvailable()
{
  return dbs::mesh3::ParallelAvailable();
}

vtkPolyData* vtkDBSTetraMesher::GetBoundaryOutput()
{
  return vtkPolyData::SafeDownCast(this->GetOutputDataObject(BoundaryPort));
}

void vtkDBSTetraMesher::SetLabelCellSize(int label, double size)
{
  if (label < 1 || label > 255)
  {
    vtkErrorMacro("SetLabelCellSize: label " << label << " is out of range [1, 255]");
    return;
  }
  if (!(size >= 0.0) || size > 1.0e6)
  {
    vtkErrorMacro("SetLabelCellSize: size " << size << " for label " << label
                                            << " is out of range [0, 1e6] mm");
    return;
  }
  if (size == 0.0)
  {
    this->LabelCellSizes.erase(label);
  }
  else
  {
    this->LabelCellSizes[label] = size;
  }
  this->Modified();
}

void vtkDBSTetraMesher::SetEdgeCellSize(double millimetres)
{
  if (!(millimetres >= 0.0 && millimetres <= 1.0e3))
  {
    vtkErrorMacro("SetEdgeCellSize: " << millimetres
                                      << " mm is out of range [0, 1000] (0: no grading)");
    return;
  }
  if (this->EdgeCellSize != millimetres)
  {
    this->EdgeCellSize = millimetres;
    this->Modified();
  }
}

// The documented ranges (vtkDBSTetraMesher.h); outside them: an error, the
// old value kept (dbsCheckedSetter.h).
DBS_CHECKED_SETTER(vtkDBSTetraMesher, FacetAngle, double, 0.0, 30.0)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, FacetSize, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, FacetDistance, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, CellRadiusEdgeRatio, double, 2.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, CellSize, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, LeadCellSize, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, InsulationCellSize, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, ErrorBound, double, 1.0e-9, 1.0e3)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, OptimiserTimeLimit, double, 0.0, 1.0e6)
DBS_CHECKED_SETTER(vtkDBSTetraMesher, MemoryLimit, double, 0.0, 1.0e9)

void vtkDBSTetraMesher::SetSizeGrading(double millimetresPerMillimetre)
{
  if (!(millimetresPerMillimetre > 0.0 && millimetresPerMillimetre <= 10.0))
  {
    vtkErrorMacro("SetSizeGrading: " << millimetresPerMillimetre
                                     << " is out of range (0, 10] (mm of size per mm of distance)");
    return;
  }
  if (this->SizeGrading != millimetresPerMillimetre)
  {
    this->SizeGrading = millimetresPerMillimetre;
    this->Modified();
  }
}

double vtkDBSTetraMesher::EvaluateGradedSize(const double world[3])
{
  EdgeDistance edges;
  for (int i = 0; i < this->Leads->GetNumberOfItems(); ++i)
  {
    vtkNew<vtkDBSLeadGeometry> geometry;
    vtkDBSLead* lead = vtkDBSLead::SafeDownCast(this->Leads->GetItemAsObject(i));
    if (!lead || !geometry->Build(lead, vtkDBSLeadGeometry::FirstLeadLabel))
    {
      continue;
    }
    for (const auto& curve : ContactEdges(geometry.GetPointer()))
    {
      edges.Add(curve);
    }
  }
  if (this->EdgeCellSize <= 0.0 || edges.Empty())
  {
    return std::numeric_limits<double>::infinity();
  }
  return this->EdgeCellSize +
    this->SizeGrading * edges(glm::dvec3(world[0], world[1], world[2]));
}

double vtkDBSTetraMesher::GetLabelCellSize(int label) const
{
  auto it = this->LabelCellSizes.find(label);
  return it == this->LabelCellSizes.end() ? 0.0 : it->second;
}

void vtkDBSTetraMesher::RemoveAllLabelCellSizes()
{
  if (!this->LabelCellSizes.empty())
  {
    this->LabelCellSizes.clear();
    this->Modified();
  }
}

void vtkDBSTetraMesher::AddLead(vtkDBSLead* lead)
{
  if (lead)
  {
    this->Leads->AddItem(lead);
    this->Modified();
  }
}

void vtkDBSTetraMesher::RemoveAllLeads()
{
  if (this->Leads->GetNumberOfItems() > 0)
  {
    this->Leads->RemoveAllItems();
    this->Modified();
  }
}

int vtkDBSTetraMesher::GetNumberOfLeads()
{
  return this->Leads->GetNumberOfItems();
}

vtkDBSLead* vtkDBSTetraMesher::GetLead(int index)
{
  return vtkDBSLead::SafeDownCast(this->Leads->GetItemAsObject(index));
}

vtkMTimeType vtkDBSTetraMesher::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    t = std::max(t, this->GetLead(l)->GetMTime());
  }
  return t;
}

//------------------------------------------------------------------------------
int vtkDBSTetraMesher::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkUnstructuredGrid* grid = vtkUnstructuredGrid::GetData(outputVector, MeshPort);
  vtkPolyData* boundary = vtkPolyData::GetData(outputVector, BoundaryPort);
  this->EstimatedNumberOfCells = 0.0;
  this->EstimatedMemory = 0.0;
  this->LastStage = "validation";
  if (!input || !grid || !boundary)
  {
    vtkErrorMacro("no input image or no output");
    return 0;
  }
  Work work;
  if (!this->CheckCriteria() || !this->ReadLabelImage(input, work) ||
    !this->CheckSurfaceCriteria(work) || !this->AddLeads(work))
  {
    return 0;
  }
  this->ReplaceLeadVoxels(work);
  this->SetSizes(work);
  this->AddExactLeads(work);
  if (!this->EstimateMemory(work))
  {
    return 0;
  }
  this->AddInitialPoints(work);
  if (!this->GenerateMesh(work) || !this->CheckLeadPieces(work) || !this->CheckLabels(work))
  {
    return 0;
  }
  this->FillOutputs(work, grid, boundary);
  this->LastStage = "done";
  this->UpdateProgress(1.0);
  return 1;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::CheckCriteria()
{
  const std::pair<const char*, double> criteria[] = { { "FacetAngle", this->FacetAngle },
    { "FacetSize", this->FacetSize }, { "FacetDistance", this->FacetDistance },
    { "CellRadiusEdgeRatio", this->CellRadiusEdgeRatio }, { "CellSize", this->CellSize } };
  for (const auto& c : criteria)
  {
    if (!(c.second > 0.0))
    {
      vtkErrorMacro(<< c.first << " is " << c.second
                    << ": every meshing criterion must be > 0");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::CheckSurfaceCriteria(const Work& work)
{
  // Facets far below the voxel resolve nothing the labels hold (the surface
  // is interpolated between voxel centres), and CGAL's edge protection then
  // runs without end (issue 18): the same bound as dbsplan.meshing.
  const double voxel = std::min({ work.Spacing[0], work.Spacing[1], work.Spacing[2] });
  const double smallest = MinimumFacetFractionOfVoxel * voxel;
  const std::pair<const char*, double> criteria[] = { { "FacetSize", this->FacetSize },
    { "FacetDistance", this->FacetDistance } };
  for (const auto& c : criteria)
  {
    if (c.second < smallest)
    {
      vtkErrorMacro(<< c.first << " " << c.second << " mm is below " << MinimumFacetFractionOfVoxel
                    << " x the smallest voxel (" << voxel << " mm): allowed [" << smallest
                    << ", 1e6] mm on this image");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::ReadLabelImage(vtkImageData* input, Work& work)
{
  work.Image = input;
  vtkDataArray* scalars = input->GetPointData()->GetScalars();
  int* dims = work.Dimensions;
  input->GetDimensions(dims);
  const vtkIdType n = input->GetNumberOfPoints();
  work.NumberOfVoxels = n;
  if (!scalars || n == 0 || scalars->GetNumberOfTuples() != n)
  {
    vtkErrorMacro("the label image is empty (" << n << " voxels, "
                                               << (scalars ? "" : "no ") << "scalars)");
    return false;
  }
  if (scalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("the label image has " << scalars->GetNumberOfComponents()
                                         << " components; it must have 1");
    return false;
  }
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    vtkErrorMacro("the label image is " << dims[0] << " x " << dims[1] << " x " << dims[2]
                                        << " voxels: meshing needs a 3D image (at least 2 "
                                           "voxels along every axis)");
    return false;
  }
  input->GetSpacing(work.Spacing);
  for (int a = 0; a < 3; ++a)
  {
    if (!(work.Spacing[a] > 0.0) || !std::isfinite(work.Spacing[a]))
    {
      vtkErrorMacro(
        "spacing[" << a << "] is " << work.Spacing[a] << ": it must be finite and > 0");
      return false;
    }
  }
  Frame& frame = work.World;
  vtkMatrix3x3* d = input->GetDirectionMatrix();
  double origin[3];
  input->GetOrigin(origin);
  for (int r = 0; r < 3; ++r)
  {
    frame.Origin[r] = origin[r];
    for (int c = 0; c < 3; ++c)
    {
      frame.Direction[c][r] = d->GetElement(r, c); // glm is column-major
    }
  }
  const glm::dmat3 dtd = glm::transpose(frame.Direction) * frame.Direction;
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      if (std::abs(dtd[c][r] - (r == c ? 1.0 : 0.0)) > 1e-6)
      {
        vtkErrorMacro("the direction matrix is not orthonormal (D^T D differs from the "
                      "identity by "
          << std::abs(dtd[c][r] - (r == c ? 1.0 : 0.0)) << ")");
        return false;
      }
    }
  }

  work.Labels.resize(n);
  double badValue = 0.0;
  vtkIdType bad = -1;
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(bad = ToLabels(static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)), n,
                       work.Labels.data(), badValue));
    default:
      vtkErrorMacro("unsupported scalar type " << scalars->GetDataTypeAsString());
      return false;
  }
  if (bad >= 0)
  {
    int ext[6];
    input->GetExtent(ext);
    const vtkIdType i = bad % dims[0], j = (bad / dims[0]) % dims[1], k = bad / (dims[0] * dims[1]);
    vtkErrorMacro("label " << badValue << " at voxel (" << ext[0] + i << ", " << ext[2] + j << ", "
                           << ext[4] + k
                           << ") is out of range: labels must be integers in [0, 255]");
    return false;
  }
  work.Counts.fill(0);
  for (std::uint8_t l : work.Labels)
  {
    ++work.Counts[l];
  }
  int distinct = 0, only = 0;
  for (int l = 0; l < 256; ++l)
  {
    if (work.Counts[l] > 0)
    {
      ++distinct;
      only = l;
    }
  }
  if (distinct < 2)
  {
    vtkErrorMacro("the label image holds the single value " << only
                                                            << ": meshing needs at least two "
                                                               "labels (e.g. 0 outside and 1 brain)");
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::AddLeads(Work& work)
{
  work.Names =
    vtkStringArray::SafeDownCast(work.Image->GetFieldData()->GetAbstractArray("LabelNames"));
  vtkStringArray* names = work.Names;
  int base = vtkDBSLeadGeometry::FirstLeadLabel; // vtkDBSLeadVoxelizer's numbering
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    vtkDBSLead* lead = this->GetLead(l);
    auto geometry = vtkSmartPointer<vtkDBSLeadGeometry>::New();
    if (!lead->Validate() || !geometry->Build(lead, base))
    {
      vtkErrorMacro(<< lead->GetValidationMessage());
      return false;
    }
    const int last = geometry->GetLastLabel();
    if (last > 255)
    {
      vtkErrorMacro("lead '" << lead->GetName() << "' would need label " << last
                             << ": labels must be <= 255");
      return false;
    }
    if (names)
    {
      const std::string expected = geometry->GetLabelName(-1);
      if (names->GetNumberOfValues() <= last || names->GetValue(base) != expected)
      {
        vtkErrorMacro("the input's LabelNames do not match lead '"
          << lead->GetName() << "': label " << base << " should be '" << expected << "' but is '"
          << (names->GetNumberOfValues() > base ? names->GetValue(base) : std::string("(none)"))
          << "' (leads must be added in the voxelizer's order)");
        return false;
      }
    }
    work.Leads.push_back(geometry);
    base = last + 1;
  }
  work.LastLeadLabel = base - 1;
  return true;
}

//------------------------------------------------------------------------------
void vtkDBSTetraMesher::ReplaceLeadVoxels(Work& work)
{
  if (work.Leads.empty())
  {
    return;
  }
  // Voxels the image labels as a lead get the tissue around them (the
  // exact lead replaces them): the most frequent non-lead label among
  // their 6 neighbours, filled inwards until none is left. A lead voxel
  // outside the brain thus becomes 0, inside it 1.
  std::vector<std::uint8_t>& labels = work.Labels;
  const int* dims = work.Dimensions;
  const vtkIdType n = work.NumberOfVoxels;
  const vtkIdType sx = 1, sy = dims[0], sz = static_cast<vtkIdType>(dims[0]) * dims[1];
  auto isLead = [&](std::uint8_t l) { return work.IsLeadLabel(l); };
  std::vector<vtkIdType> pending;
  for (vtkIdType v = 0; v < n; ++v)
  {
    if (isLead(labels[v]))
    {
      pending.push_back(v);
    }
  }
  while (!pending.empty())
  {
    std::vector<std::pair<vtkIdType, std::uint8_t>> resolved;
    std::vector<vtkIdType> still;
    for (vtkIdType v : pending)
    {
      const vtkIdType i = v % dims[0], j = (v / dims[0]) % dims[1], k = v / sz;
      std::array<int, 256> votes{};
      int best = -1, bestVotes = 0;
      auto vote = [&](bool inside, vtkIdType w) {
        if (inside && !isLead(labels[w]))
        {
          const int c = ++votes[labels[w]];
          if (c > bestVotes || (c == bestVotes && labels[w] > best))
          {
            best = labels[w];
            bestVotes = c;
          }
        }
      };
      vote(i > 0, v - sx);
      vote(i + 1 < dims[0], v + sx);
      vote(j > 0, v - sy);
      vote(j + 1 < dims[1], v + sy);
      vote(k > 0, v - sz);
      vote(k + 1 < dims[2], v + sz);
      if (best >= 0)
      {
        resolved.emplace_back(v, static_cast<std::uint8_t>(best));
      }
      else
      {
        still.push_back(v);
      }
    }
    if (resolved.empty())
    {
      // Nothing but lead around (the image is all lead): brain.
      for (vtkIdType v : still)
      {
        labels[v] = vtkDBSLeadGeometry::BrainLabel;
      }
      break;
    }
    for (const auto& r : resolved)
    {
      labels[r.first] = r.second;
    }
    pending.swap(still);
  }
  // The counts now describe the tissue image the domain uses.
  work.Counts.fill(0);
  for (std::uint8_t l : labels)
  {
    ++work.Counts[l];
  }
}

//------------------------------------------------------------------------------
void vtkDBSTetraMesher::SetSizes(Work& work)
{
  dbs::mesh3::Input& in = work.In;
  int ext[6];
  work.Image->GetExtent(ext);
  for (int a = 0; a < 3; ++a)
  {
    in.Dimensions[a] = work.Dimensions[a];
    in.Spacing[a] = work.Spacing[a];
    in.ExtentMin[a] = ext[2 * a];
  }
  in.Labels = work.Labels.data();
  in.FacetAngle = this->FacetAngle;
  in.FacetSize = this->FacetSize;
  in.FacetDistance = this->FacetDistance;
  in.CellRadiusEdgeRatio = this->CellRadiusEdgeRatio;
  in.CellSize = this->CellSize;
  if (this->LeadCellSize > 0.0)
  {
    for (int l = work.FirstLeadLabel; l <= work.LastLeadLabel; ++l)
    {
      in.LabelSize[l] = this->LeadCellSize;
    }
  }
  if (this->InsulationCellSize > 0.0)
  {
    for (const auto& lead : work.Leads)
    {
      in.LabelSize[lead->GetLabelBase()] = this->InsulationCellSize;
    }
  }
  for (const auto& entry : this->LabelCellSizes)
  {
    in.LabelSize[entry.first] = entry.second;
  }
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::EstimateMemory(Work& work)
{
  const double* spacing = work.Spacing;
  const double voxel = spacing[0] * spacing[1] * spacing[2];
  double cells = 0.0;
  if (work.In.SizeField)
  {
    // Each voxel at the graded size of its centre, plus the cells within a
    // voxel of each edge (a tube around a ring of radius R, sizes
    // h0 + g d: 2 pi R * int 2 pi d dd / V(h0 + g d)).
    const double vmax = std::max({ spacing[0], spacing[1], spacing[2] });
    for (int k = 0; k < work.Dimensions[2]; ++k)
      for (int j = 0; j < work.Dimensions[1]; ++j)
        for (int i = 0; i < work.Dimensions[0]; ++i)
        {
          const vtkIdType v =
            i + static_cast<vtkIdType>(work.Dimensions[0]) * (j + static_cast<vtkIdType>(work.Dimensions[1]) * k);
          const int l = work.Labels[v];
          if (l == 0)
          {
            continue;
          }
          const double q[3] = { (i + work.In.ExtentMin[0]) * spacing[0],
            (j + work.In.ExtentMin[1]) * spacing[1], (k + work.In.ExtentMin[2]) * spacing[2] };
          cells += voxel / RegularTetrahedronVolume(std::min(work.SizeOf(l), work.In.SizeField(q)));
        }
    const double h0 = this->EdgeCellSize, g = this->SizeGrading;
    const int steps = 64;
    for (const auto& c : work.Edges.Circles)
    {
      for (int t = 0; t < steps; ++t)
      {
        const double d = (t + 0.5) * vmax / steps;
        cells += 2.0 * vtkMath::Pi() * c.Radius * 2.0 * vtkMath::Pi() * d * (vmax / steps) /
          RegularTetrahedronVolume(h0 + g * d);
      }
    }
  }
  else
  {
    for (int l = 1; l < 256; ++l)
    {
      cells += work.Counts[l] * voxel / RegularTetrahedronVolume(work.SizeOf(l));
    }
  }
  for (const auto& lead : work.Leads)
  {
    cells += lead->GetVolume() / RegularTetrahedronVolume(work.SizeOf(lead->GetLabelBase()));
  }
  // Refinement leaves cells well below the size bound near surfaces: twice
  // the regular-tetrahedron count, about 1 KiB per cell (CGAL's cells and
  // vertices plus this filter's copies).
  this->EstimatedNumberOfCells = 2.0 * cells;
  this->EstimatedMemory = this->EstimatedNumberOfCells * 1024.0 / (1024.0 * 1024.0);
  // The process's own limit (RLIMIT_AS, cgroup), not the machine's free
  // memory: a process under a 4 GiB limit on a 64 GiB machine has 4 GiB.
  double limit = this->MemoryLimit;
  std::string source = "MemoryLimit";
  if (limit <= 0.0)
  {
    const std::uint64_t available = dbs::AvailableMemory(&source);
    limit = available / (1024.0 * 1024.0);
  }
  if (this->EstimatedMemory > limit)
  {
    vtkErrorMacro("the mesh would need about " << this->EstimatedMemory << " MiB ("
                                               << this->EstimatedNumberOfCells
                                               << " cells estimated) but " << limit
                                               << " MiB are available (limit: " << source
                                               << "): raise CellSize or the "
                                                  "per-label cell sizes");
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkDBSTetraMesher::AddExactLeads(Work& work)
{
  dbs::mesh3::Input& in = work.In;
  if (!work.Leads.empty())
  {
    const Work& job = work;
    in.Override = [&job](const double local[3]) -> int {
      const glm::dvec3 p = job.World.World(local);
      int label = -1;
      for (const auto& lead : job.Leads)
      {
        const int l = lead->GetLabelAt(glm::value_ptr(p));
        if (l >= 0)
        {
          label = l; // the lead added last wins, as in the voxelizer
        }
      }
      return label;
    };
  }
  double edgeSize = this->FacetSize;
  for (const auto& lead : work.Leads)
  {
    for (int k = -1; k < lead->GetNumberOfContacts(); ++k)
    {
      edgeSize = std::min(edgeSize, work.SizeOf(lead->GetLabel(k)));
    }
  }
  if (this->EdgeCellSize > 0.0)
  {
    edgeSize = std::min(edgeSize, this->EdgeCellSize);
  }
  in.EdgeSize = edgeSize;
  // The contacts' edges: rings where a contact meets insulation, and the
  // side lines of segments; protected as features and, with EdgeCellSize,
  // the graded size field's distance.
  for (const auto& lead : work.Leads)
  {
    for (const auto& curve : ContactEdges(lead))
    {
      std::vector<std::array<double, 3>> local;
      std::vector<glm::dvec3> localPoints;
      // Only curves wholly inside the image's non-zero labels are features.
      bool inside = true;
      for (const auto& p : curve)
      {
        inside = inside && work.LabelAtWorld(p) != 0;
        local.push_back(work.World.Local(p));
        localPoints.emplace_back(local.back()[0], local.back()[1], local.back()[2]);
      }
      work.Edges.Add(localPoints);
      if (inside && this->ProtectLeadEdges)
      {
        in.Features.push_back(local);
      }
    }
  }
  if (this->EdgeCellSize > 0.0 && !work.Edges.Empty())
  {
    const EdgeDistance* edges = &work.Edges;
    const double h0 = this->EdgeCellSize, grading = this->SizeGrading;
    in.SizeField = [edges, h0, grading](const double local[3]) {
      return h0 + grading * (*edges)(glm::dvec3(local[0], local[1], local[2]));
    };
  }
}

//------------------------------------------------------------------------------
void vtkDBSTetraMesher::AddInitialPoints(Work& work)
{
  // CGAL's initial points (random rays from the box centre) can miss a part
  // much smaller than the box; a part without a vertex on its surface is
  // meshed as its surroundings. Every lead piece and every connected
  // component of the image gets segments whose surface crossings become
  // initial vertices (dbs::mesh3::InsertSeeds).
  dbs::mesh3::Input& in = work.In;
  double smallestSize = this->CellSize;
  for (int l = 1; l < 256; ++l)
  {
    smallestSize = std::min(smallestSize, work.SizeOf(l));
  }
  in.SeedSpacing = 0.05 * smallestSize;
  this->NumberOfImageComponents = 0;
  if (!this->SeedEveryPart)
  {
    return;
  }
  auto add = [&](const glm::dvec3& a, const glm::dvec3& b) {
    in.SeedSegments.push_back({ work.World.Local(a), work.World.Local(b) });
  };
  for (const auto& lead : work.Leads)
  {
    const vtkDBSLeadGeometry* g = lead;
    for (int piece = 0; piece < g->GetNumberOfPieces(); ++piece)
    {
      const double s0 = g->GetPieceStart(piece), s1 = g->GetPieceEnd(piece);
      const double a0 = g->GetPieceAngleStart(piece), a1 = g->GetPieceAngleEnd(piece);
      const double mid = 0.5 * (s0 + s1), rho = g->GetRadiusAt(mid), r = g->GetRadius();
      const double midAngle = 0.5 * (a0 + a1);
      const double arc = a1 - a0;
      std::vector<double> around, along;
      if (arc >= 360.0)
      {
        around = { 0.0, 60.0, 120.0, 180.0, 240.0, 300.0 };
        along = { 30.0, 150.0, 270.0 };
      }
      else
      {
        around.push_back(midAngle);
        for (double a = a0 + 30.0; a < a1 - 29.0; a += 60.0)
        {
          if (std::abs(a - midAngle) > 15.0)
          {
            around.push_back(a);
          }
        }
        along.push_back(midAngle);
      }
      // Out through the lead's surface.
      for (double a : around)
      {
        add(LeadPoint(g, mid, 0.5 * rho, a), LeadPoint(g, mid, 1.5 * r, a));
      }
      // Across the interface above (into the middle of the next interval,
      // or beyond the shaft's end) and, for the tip piece, out through the
      // tip.
      double above = s1 + r;
      for (int other = 0; other < g->GetNumberOfPieces(); ++other)
      {
        if (std::abs(g->GetPieceStart(other) - s1) < 1e-9)
        {
          above = 0.5 * (g->GetPieceStart(other) + g->GetPieceEnd(other));
        }
      }
      for (double a : along)
      {
        add(LeadPoint(g, mid, 0.5 * rho, a), LeadPoint(g, above, 0.5 * rho, a));
        if (s0 < 1e-9)
        {
          add(LeadPoint(g, mid, 0.5 * rho, a), LeadPoint(g, -0.5 * r, 0.5 * rho, a));
        }
      }
      // Across the sides of a segment (or of the insulation between two).
      if (arc < 360.0)
      {
        const double d = std::min(10.0, 0.25 * arc);
        add(LeadPoint(g, mid, 0.6 * rho, a0 + d), LeadPoint(g, mid, 0.6 * rho, a0 - d));
        add(LeadPoint(g, mid, 0.6 * rho, a1 - d), LeadPoint(g, mid, 0.6 * rho, a1 + d));
      }
    }
  }
  AddComponentSeeds(work.Labels, work.Dimensions, work.Spacing, in.ExtentMin, in.SeedSegments,
    this->NumberOfImageComponents);
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::GenerateMesh(Work& work)
{
  dbs::mesh3::Input& in = work.In;
  in.Parallel = this->Parallel;
  if (this->Parallel && !dbs::mesh3::ParallelAvailable())
  {
    vtkErrorMacro("Parallel is on but DBSPlan was built without TBB (install libtbb-dev and "
                  "reconfigure): turn Parallel off");
    return false;
  }
  in.ErrorBound = this->ErrorBound;
  in.Lloyd = this->Lloyd;
  in.Odt = this->Odt;
  in.Perturb = this->Perturb;
  in.Exude = this->Exude;
  in.OptimiserTimeLimit = this->OptimiserTimeLimit;
  in.Seed = this->Seed;
  in.Progress = [this](double fraction, const char* stage) {
    this->LastStage = stage;
    this->UpdateProgress(fraction);
  };
  // A progress observer (between the stages) or another thread (at any time,
  // the refinement included) may set AbortExecute: CGAL then stops.
  in.Stop = [this]() { return this->AbortExecute != 0; };

  this->UpdateProgress(0.0);
  dbs::mesh3::Output& out = work.Out;
  if (!dbs::mesh3::Generate(in, out))
  {
    if (out.Aborted)
    {
      vtkErrorMacro("meshing " << out.Error << "; no mesh is returned");
      return false;
    }
    vtkErrorMacro("meshing failed after stage '" << this->LastStage << "': " << out.Error);
    return false;
  }
  this->RefinementTime = out.RefinementSeconds;
  this->NumberOfSeedPoints = static_cast<vtkIdType>(out.SeedPoints);
  this->OptimisationTime = out.OptimisationSeconds;
  if (out.TetrahedronLabels.empty())
  {
    vtkErrorMacro("CGAL made no tetrahedron: the criteria (CellSize " << this->CellSize
                                                                     << ", FacetSize " << this->FacetSize
                                                                     << ") cannot resolve the labels");
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::CheckLeadPieces(Work& work)
{
  // Every lead piece whose centre lies in the domain must hold cells of its
  // label (a piece can go missing while its label exists elsewhere, as the
  // tip insulation below the first contact did before the seeding).
  if (work.Leads.empty())
  {
    return true;
  }
  const dbs::mesh3::Output& out = work.Out;
  const vtkIdType nTets = static_cast<vtkIdType>(out.TetrahedronLabels.size());
  std::vector<std::vector<char>> found(work.Leads.size());
  for (std::size_t l = 0; l < work.Leads.size(); ++l)
  {
    found[l].assign(work.Leads[l]->GetNumberOfPieces(), 0);
  }
  for (vtkIdType c = 0; c < nTets; ++c)
  {
    const int label = out.TetrahedronLabels[c];
    if (label < work.FirstLeadLabel || label > work.LastLeadLabel)
    {
      continue;
    }
    double centroid[3] = { 0.0, 0.0, 0.0 };
    for (int v = 0; v < 4; ++v)
    {
      for (int a = 0; a < 3; ++a)
      {
        centroid[a] += 0.25 * out.Points[3 * out.Tetrahedra[4 * c + v] + a];
      }
    }
    const glm::dvec3 w = work.World.World(centroid);
    for (std::size_t l = 0; l < work.Leads.size(); ++l)
    {
      const vtkDBSLeadGeometry* lead = work.Leads[l];
      if (label < lead->GetLabelBase() || label > lead->GetLastLabel())
      {
        continue;
      }
      double coordinates[3]; // s, distance from the axis, angle
      lead->WorldToLead(glm::value_ptr(w), coordinates);
      // A cell's centroid may lie a little outside the piece its
      // circumcentre (which set its label) is in.
      const double margin = 0.5 * work.SizeOf(label);
      const double angleMargin = glm::degrees(margin / lead->GetRadius());
      for (int k = 0; k < lead->GetNumberOfPieces(); ++k)
      {
        if (lead->GetPieceLabel(k) == label &&
          lead->PieceContains(k, coordinates[0], coordinates[2], margin, angleMargin))
        {
          found[l][k] = 1;
        }
      }
    }
  }
  for (std::size_t l = 0; l < work.Leads.size(); ++l)
  {
    vtkDBSLeadGeometry* lead = work.Leads[l];
    for (int k = 0; k < lead->GetNumberOfPieces(); ++k)
    {
      glm::dvec3 centre;
      lead->GetPieceCentre(k, glm::value_ptr(centre));
      const std::array<double, 3> local = work.World.Local(centre);
      const bool inDomain =
        work.LabelAtWorld(centre) != 0 && work.In.Override(local.data()) == lead->GetPieceLabel(k);
      if (inDomain && !found[l][k])
      {
        vtkErrorMacro("lead piece " << PieceName(lead, k, work.Names)
                                    << " has no tetrahedron in the mesh: CGAL did not find this "
                                       "part of the lead (lower LeadCellSize)");
        return false;
      }
    }
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSTetraMesher::CheckLabels(Work& work)
{
  // Every label the input holds (and every lead label whose region the
  // domain holds) must carry cells; a missing one is a label CGAL failed on.
  std::array<vtkIdType, 256> meshed{};
  for (int l : work.Out.TetrahedronLabels)
  {
    ++meshed[l & 255];
  }
  std::array<bool, 256> expected{};
  for (int l = 1; l < 256; ++l)
  {
    expected[l] = work.Counts[l] > 0 && !work.IsLeadLabel(l);
  }
  for (const auto& lead : work.Leads)
  {
    vtkDBSElectrodeModel* model = lead->GetModel();
    for (int k = 0; k < lead->GetNumberOfContacts(); ++k)
    {
      // On the axis, mid-contact: inside the lead.
      const double mid = 0.5 * (model->GetContactStart(k) + model->GetContactEnd(k));
      if (work.LabelAtWorld(LeadPoint(lead, mid, 0.0, 0.0)) != 0)
      {
        expected[lead->GetLabel(k)] = true;
      }
    }
  }
  vtkStringArray* names = work.Names;
  for (int l = 1; l < 256; ++l)
  {
    if (expected[l] && meshed[l] == 0)
    {
      std::string name = names && names->GetNumberOfValues() > l ? names->GetValue(l) : "";
      vtkErrorMacro("label " << l << (name.empty() ? "" : " ('" + name + "')")
                             << " has no tetrahedron in the mesh (" << work.Counts[l]
                             << " voxels): the criteria cannot resolve it; lower CellSize or "
                                "set a smaller cell size for this label");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkDBSTetraMesher::FillOutputs(Work& work, vtkUnstructuredGrid* grid, vtkPolyData* boundary)
{
  const dbs::mesh3::Output& out = work.Out;
  const Frame& frame = work.World;
  const vtkIdType nPoints = static_cast<vtkIdType>(out.Points.size() / 3);
  const vtkIdType nTets = static_cast<vtkIdType>(out.TetrahedronLabels.size());
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(nPoints);
  vtkSMPTools::For(0, nPoints, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      const glm::dvec3 w = frame.World(&out.Points[3 * i]);
      points->SetPoint(i, w.x, w.y, w.z);
    }
  });
  auto makeCells = [](const std::vector<std::int64_t>& ids, int perCell) {
    vtkNew<vtkIdTypeArray> offsets, connectivity;
    const vtkIdType count = static_cast<vtkIdType>(ids.size()) / perCell;
    offsets->SetNumberOfValues(count + 1);
    connectivity->SetNumberOfValues(static_cast<vtkIdType>(ids.size()));
    for (vtkIdType c = 0; c <= count; ++c)
    {
      offsets->SetValue(c, c * perCell);
    }
    for (std::size_t i = 0; i < ids.size(); ++i)
    {
      connectivity->SetValue(static_cast<vtkIdType>(i), static_cast<vtkIdType>(ids[i]));
    }
    vtkSmartPointer<vtkCellArray> cellArray = vtkSmartPointer<vtkCellArray>::New();
    cellArray->SetData(offsets, connectivity);
    return cellArray;
  };
  grid->Initialize();
  grid->SetPoints(points);
  grid->SetCells(VTK_TETRA, makeCells(out.Tetrahedra, 4));
  vtkNew<vtkIntArray> cellLabels;
  cellLabels->SetName("label");
  cellLabels->SetNumberOfValues(nTets);
  for (vtkIdType c = 0; c < nTets; ++c)
  {
    cellLabels->SetValue(c, out.TetrahedronLabels[c]);
  }
  grid->GetCellData()->AddArray(cellLabels);
  grid->GetCellData()->SetActiveScalars("label");
  grid->GetFieldData()->DeepCopy(work.Image->GetFieldData());

  boundary->Initialize();
  boundary->SetPoints(points);
  boundary->SetPolys(makeCells(out.Triangles, 3));
  vtkNew<vtkIntArray> pairs;
  pairs->SetName("labels");
  pairs->SetNumberOfComponents(2);
  pairs->SetNumberOfTuples(static_cast<vtkIdType>(out.TriangleLabels.size() / 2));
  for (std::size_t i = 0; i < out.TriangleLabels.size(); ++i)
  {
    pairs->SetValue(static_cast<vtkIdType>(i), out.TriangleLabels[i]);
  }
  boundary->GetCellData()->AddArray(pairs);
  boundary->GetFieldData()->DeepCopy(work.Image->GetFieldData());
}


void vtkDBSTetraMesher::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FacetAngle: " << this->FacetAngle << "\n";
  os << indent << "FacetSize: " << this->FacetSize << "\n";
  os << indent << "FacetDistance: " << this->FacetDistance << "\n";
  os << indent << "CellRadiusEdgeRatio: " << this->CellRadiusEdgeRatio << "\n";
  os << indent << "CellSize: " << this->CellSize << "\n";
  os << indent << "LeadCellSize: " << this->LeadCellSize << "\n";
  os << indent << "InsulationCellSize: " << this->InsulationCellSize << "\n";
  os << indent << "LabelCellSizes:";
  for (const auto& entry : this->LabelCellSizes)
  {
    os << " " << entry.first << "=" << entry.second;
  }
  os << "\n";
  os << indent << "EdgeCellSize: " << this->EdgeCellSize << "\n";
  os << indent << "SizeGrading: " << this->SizeGrading << "\n";
  os << indent << "ProtectLeadEdges: " << this->ProtectLeadEdges << "\n";
  os << indent << "Lloyd: " << this->Lloyd << "  Odt: " << this->Odt
     << "  Perturb: " << this->Perturb << "  Exude: " << this->Exude << "\n";
  os << indent << "OptimiserTimeLimit: " << this->OptimiserTimeLimit << "\n";
  os << indent << "Seed: " << this->Seed << "\n";
  os << indent << "MemoryLimit: " << this->MemoryLimit << "\n";
  os << indent << "ErrorBound: " << this->ErrorBound << "\n";
  os << indent << "SeedEveryPart: " << this->SeedEveryPart << "\n";
  os << indent << "Parallel: " << this->Parallel << "\n";
  os << indent << "NumberOfSeedPoints: " << this->NumberOfSeedPoints << "\n";
  os << indent << "NumberOfImageComponents: " << this->NumberOfImageComponents << "\n";
  os << indent << "Leads: " << this->Leads->GetNumberOfItems() << "\n";
  os << indent << "EstimatedNumberOfCells: " << this->EstimatedNumberOfCells << "\n";
  os << indent << "LastStage: " << this->LastStage << "\n";
}
