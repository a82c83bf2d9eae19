// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSTetraMesher.h"

#include "dbsMesh3.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"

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
#include "vtkMatrix3x3.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkSMPTools.h"
#include "vtkStringArray.h"
#include "vtkUnstructuredGrid.h"
#include <vtksys/SystemInformation.hxx>

#include "dbsLeadCapsule.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkDBSTetraMesher);

namespace
{
/// One lead's exact solid and labels, world mm (see vtkDBSLeadVoxelizer).
struct LeadSolid
{
  glm::dvec3 Target, Axis, E1, E2, P1;
  double Radius = 0.0;
  double ShaftLength = 0.0;
  double Length = 0.0; // tip (s = 0) to the shaft's end
  const vtkDBSElectrodeModel* Model = nullptr;
  int Base = 0;
  std::string Name;

  bool Inside(const glm::dvec3& p) const
  {
    return dbs::InsideLeadCapsule(p, this->P1, this->Axis, this->ShaftLength, this->Radius);
  }

  int LabelAt(const glm::dvec3& p) const
  {
    const glm::dvec3 d = p - this->Target;
    const double s = glm::dot(d, this->Axis);
    double angle = glm::degrees(std::atan2(glm::dot(d, this->E2), glm::dot(d, this->E1)));
    angle = angle < 0.0 ? angle + 360.0 : angle;
    const int contact = this->Model->FindContact(s, angle);
    return contact < 0 ? this->Base : this->Base + 1 + contact;
  }

  /// The solid's radius at axial position s (the tip hemisphere below r).
  double RadiusAt(double s) const
  {
    const double r = this->Radius;
    return s >= r ? r : std::sqrt(std::max(0.0, r * r - (r - s) * (r - s)));
  }

  /// World point at axial position s, distance rho from the axis and angle
  /// (degrees) in the vtkDBSLead frame.
  glm::dvec3 At(double s, double rho, double angle) const
  {
    const double a = glm::radians(angle);
    return this->Target + s * this->Axis + rho * (std::cos(a) * this->E1 + std::sin(a) * this->E2);
  }

  /// World point at axial position s and angle (degrees) on the surface.
  glm::dvec3 Surface(double s, double angle) const
  {
    return this->At(s, this->RadiusAt(s), angle);
  }

  /// Axial position and angle (degrees, [0, 360)) of a world point.
  void Coordinates(const glm::dvec3& p, double& s, double& angle) const
  {
    const glm::dvec3 d = p - this->Target;
    s = glm::dot(d, this->Axis);
    angle = glm::degrees(std::atan2(glm::dot(d, this->E2), glm::dot(d, this->E1)));
    angle = angle < 0.0 ? angle + 360.0 : angle;
  }
};

/// A connected part of a lead's solid with one label: an axial interval
/// between contact boundaries (tip to the first contact, a contact, a gap,
/// the shaft above the last contact) and, where a ring is segmented, one
/// angular piece of it (a segment or the insulation between two).
struct LeadPiece
{
  double S0 = 0.0, S1 = 0.0; // axial interval (mm from the tip)
  double A0 = 0.0, A1 = 360.0; // angles (degrees), A0 < A1 <= A0 + 360
  int Label = 0;

  double MidS() const { return 0.5 * (this->S0 + this->S1); }
  double MidAngle() const { return 0.5 * (this->A0 + this->A1); }
  bool Contains(double s, double angle) const
  {
    if (s < this->S0 || s > this->S1)
    {
      return false;
    }
    double a = angle;
    while (a < this->A0)
    {
      a += 360.0;
    }
    return a <= this->A1;
  }
};

/// The pieces of a lead, from its catalogue model.
std::vector<LeadPiece> LeadPieces(const LeadSolid& solid)
{
  vtkDBSElectrodeModel* model = const_cast<vtkDBSElectrodeModel*>(solid.Model);
  std::vector<double> cuts = { 0.0, solid.Length };
  for (int k = 0; k < model->GetNumberOfContacts(); ++k)
  {
    cuts.push_back(model->GetContactStart(k));
    cuts.push_back(model->GetContactEnd(k));
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end(),
               [](double a, double b) { return std::abs(a - b) < 1e-9; }),
    cuts.end());
  std::vector<LeadPiece> pieces;
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i)
  {
    const double s0 = cuts[i], s1 = std::min(cuts[i + 1], solid.Length);
    if (s1 - s0 < 1e-9)
    {
      continue;
    }
    const double mid = 0.5 * (s0 + s1);
    std::vector<double> bounds;
    for (int k = 0; k < model->GetNumberOfContacts(); ++k)
    {
      if (model->IsContactSegment(k) && model->GetContactStart(k) < mid &&
        model->GetContactEnd(k) > mid)
      {
        for (double a : { model->GetContactAngleStart(k),
               model->GetContactAngleStart(k) + model->GetContactAngleExtent(k) })
        {
          bounds.push_back(std::fmod(std::fmod(a, 360.0) + 360.0, 360.0));
        }
      }
    }
    std::sort(bounds.begin(), bounds.end());
    bounds.erase(std::unique(bounds.begin(), bounds.end(),
                   [](double a, double b) { return std::abs(a - b) < 1e-9; }),
      bounds.end());
    if (bounds.empty())
    {
      bounds.push_back(0.0);
    }
    for (std::size_t j = 0; j < bounds.size(); ++j)
    {
      LeadPiece piece;
      piece.S0 = s0;
      piece.S1 = s1;
      piece.A0 = bounds[j];
      piece.A1 = j + 1 < bounds.size() ? bounds[j + 1] : bounds[0] + 360.0;
      const double rho = 0.5 * solid.RadiusAt(mid);
      piece.Label = solid.LabelAt(solid.At(mid, rho, piece.MidAngle()));
      pieces.push_back(piece);
    }
  }
  return pieces;
}

/// Human-readable name of a piece ("left/insulation s 0-1.5 mm").
std::string PieceName(const LeadSolid& solid, const LeadPiece& piece, vtkStringArray* names)
{
  std::ostringstream os;
  if (names && names->GetNumberOfValues() > piece.Label)
  {
    os << names->GetValue(piece.Label);
  }
  else
  {
    os << solid.Name << (piece.Label == solid.Base ? "/insulation" : "/contact");
  }
  os << " (label " << piece.Label << ", s " << piece.S0 << "-" << piece.S1 << " mm";
  if (piece.A1 - piece.A0 < 360.0)
  {
    os << ", " << piece.A0 << "-" << piece.A1 << " deg";
  }
  os << ")";
  return os.str();
}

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
    int c[3];
    ijk(v, c);
    for (int a = 0; a < 3; ++a)
    {
      for (int d : { -1, 1 })
      {
        if (c[a] + d < 0 || c[a] + d >= dims[a])
        {
          continue;
        }
        const vtkIdType w = v + d * strides[a];
        if (depth[w] == unset && labels[w] == labels[v])
        {
          depth[w] = static_cast<std::uint16_t>(std::min<int>(depth[v] + 1, unset - 1));
          queue.push_back(w);
        }
      }
    }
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
      int c[3];
      ijk(v, c);
      for (int a = 0; a < 3; ++a)
      {
        for (int d : { -1, 1 })
        {
          if (c[a] + d < 0 || c[a] + d >= dims[a])
          {
            continue;
          }
          const vtkIdType w = v + d * strides[a];
          if (component[w] < 0 && labels[w] == labels[start])
          {
            component[w] = id;
            stack.push_back(w);
          }
        }
      }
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
}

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

  // --- criteria --------------------------------------------------------------
  const std::pair<const char*, double> criteria[] = { { "FacetAngle", this->FacetAngle },
    { "FacetSize", this->FacetSize }, { "FacetDistance", this->FacetDistance },
    { "CellRadiusEdgeRatio", this->CellRadiusEdgeRatio }, { "CellSize", this->CellSize } };
  for (const auto& c : criteria)
  {
    if (!(c.second > 0.0))
    {
      vtkErrorMacro(<< c.first << " is " << c.second
                    << ": every meshing criterion must be > 0 (negative values clamp to 0)");
      return 0;
    }
  }

  // --- the image ---------------------------------------------------------------
  vtkDataArray* scalars = input->GetPointData()->GetScalars();
  int dims[3];
  input->GetDimensions(dims);
  const vtkIdType n = input->GetNumberOfPoints();
  if (!scalars || n == 0 || scalars->GetNumberOfTuples() != n)
  {
    vtkErrorMacro("the label image is empty (" << n << " voxels, "
                                               << (scalars ? "" : "no ") << "scalars)");
    return 0;
  }
  if (scalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("the label image has " << scalars->GetNumberOfComponents()
                                         << " components; it must have 1");
    return 0;
  }
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    vtkErrorMacro("the label image is " << dims[0] << " x " << dims[1] << " x " << dims[2]
                                        << " voxels: meshing needs a 3D image (at least 2 "
                                           "voxels along every axis)");
    return 0;
  }
  double spacing[3];
  input->GetSpacing(spacing);
  for (int a = 0; a < 3; ++a)
  {
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
    {
      vtkErrorMacro("spacing[" << a << "] is " << spacing[a] << ": it must be finite and > 0");
      return 0;
    }
  }
  Frame frame;
  {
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
          return 0;
        }
      }
    }
  }

  std::vector<std::uint8_t> labels(n);
  double badValue = 0.0;
  vtkIdType bad = -1;
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(bad = ToLabels(
                       static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)), n, labels.data(), badValue));
    default:
      vtkErrorMacro("unsupported scalar type " << scalars->GetDataTypeAsString());
      return 0;
  }
  if (bad >= 0)
  {
    int ext[6];
    input->GetExtent(ext);
    const vtkIdType i = bad % dims[0], j = (bad / dims[0]) % dims[1], k = bad / (dims[0] * dims[1]);
    vtkErrorMacro("label " << badValue << " at voxel (" << ext[0] + i << ", " << ext[2] + j << ", "
                           << ext[4] + k
                           << ") is out of range: labels must be integers in [0, 255]");
    return 0;
  }
  std::array<vtkIdType, 256> counts{};
  for (std::uint8_t l : labels)
  {
    ++counts[l];
  }
  int distinct = 0, only = 0;
  for (int l = 0; l < 256; ++l)
  {
    if (counts[l] > 0)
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
    return 0;
  }

  // --- leads -------------------------------------------------------------------
  vtkStringArray* names =
    vtkStringArray::SafeDownCast(input->GetFieldData()->GetAbstractArray("LabelNames"));
  std::vector<LeadSolid> solids;
  int base = 2; // vtkDBSLeadVoxelizer's numbering
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    vtkDBSLead* lead = this->GetLead(l);
    if (!lead->Validate())
    {
      vtkErrorMacro(<< lead->GetValidationMessage());
      return 0;
    }
    vtkDBSElectrodeModel* model = lead->GetModel();
    const int last = base + model->GetNumberOfContacts();
    if (last > 255)
    {
      vtkErrorMacro("lead '" << lead->GetName() << "' would need label " << last
                             << ": labels must be <= 255");
      return 0;
    }
    if (names)
    {
      const std::string expected = std::string(lead->GetName()) + "/insulation";
      if (names->GetNumberOfValues() <= last || names->GetValue(base) != expected)
      {
        vtkErrorMacro("the input's LabelNames do not match lead '"
          << lead->GetName() << "': label " << base << " should be '" << expected << "' but is '"
          << (names->GetNumberOfValues() > base ? names->GetValue(base) : std::string("(none)"))
          << "' (leads must be added in the voxelizer's order)");
        return 0;
      }
    }
    LeadSolid s;
    double v[3];
    lead->GetTarget(v);
    s.Target = glm::dvec3(v[0], v[1], v[2]);
    lead->GetAxis(v);
    s.Axis = glm::dvec3(v[0], v[1], v[2]);
    lead->GetReferenceDirection(v);
    s.E1 = glm::dvec3(v[0], v[1], v[2]);
    lead->GetSecondDirection(v);
    s.E2 = glm::dvec3(v[0], v[1], v[2]);
    s.Radius = model->GetRadius();
    s.P1 = s.Target + s.Radius * s.Axis;
    s.ShaftLength = lead->GetLength() - s.Radius;
    s.Length = lead->GetLength();
    s.Model = model;
    s.Base = base;
    s.Name = lead->GetName() ? lead->GetName() : "";
    solids.push_back(s);
    base = last + 1;
  }
  const int firstLeadLabel = 2, lastLeadLabel = base - 1;
  if (!solids.empty())
  {
    // Voxels the image labels as a lead get the tissue around them (the
    // exact lead replaces them): the most frequent non-lead label among
    // their 6 neighbours, filled inwards until none is left. A lead voxel
    // outside the brain thus becomes 0, inside it 1.
    const vtkIdType sx = 1, sy = dims[0], sz = static_cast<vtkIdType>(dims[0]) * dims[1];
    auto isLead = [&](std::uint8_t l) { return l >= firstLeadLabel && l <= lastLeadLabel; };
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
          labels[v] = 1;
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
    counts.fill(0);
    for (std::uint8_t l : labels)
    {
      ++counts[l];
    }
  }

  // --- per-label sizes and the memory estimate ---------------------------------
  dbs::mesh3::Input in;
  for (int a = 0; a < 3; ++a)
  {
    in.Dimensions[a] = dims[a];
    in.Spacing[a] = spacing[a];
  }
  {
    int ext[6];
    input->GetExtent(ext);
    in.ExtentMin[0] = ext[0];
    in.ExtentMin[1] = ext[2];
    in.ExtentMin[2] = ext[4];
  }
  in.Labels = labels.data();
  in.FacetAngle = this->FacetAngle;
  in.FacetSize = this->FacetSize;
  in.FacetDistance = this->FacetDistance;
  in.CellRadiusEdgeRatio = this->CellRadiusEdgeRatio;
  in.CellSize = this->CellSize;
  if (this->LeadCellSize > 0.0)
  {
    for (int l = firstLeadLabel; l <= lastLeadLabel; ++l)
    {
      in.LabelSize[l] = this->LeadCellSize;
    }
  }
  if (this->InsulationCellSize > 0.0)
  {
    for (const LeadSolid& solid : solids)
    {
      in.LabelSize[solid.Base] = this->InsulationCellSize;
    }
  }
  for (const auto& entry : this->LabelCellSizes)
  {
    in.LabelSize[entry.first] = entry.second;
  }
  auto sizeOf = [&](int l) {
    return in.LabelSize[l] > 0.0 ? std::min(in.LabelSize[l], this->CellSize) : this->CellSize;
  };
  const double voxel = spacing[0] * spacing[1] * spacing[2];
  double cells = 0.0;
  for (int l = 1; l < 256; ++l)
  {
    cells += counts[l] * voxel / RegularTetrahedronVolume(sizeOf(l));
  }
  for (const LeadSolid& s : solids)
  {
    const double r = s.Radius;
    const double volume = M_PI * r * r * s.ShaftLength + 2.0 / 3.0 * M_PI * r * r * r;
    cells += volume / RegularTetrahedronVolume(sizeOf(s.Base));
  }
  // Refinement leaves cells well below the size bound near surfaces: twice
  // the regular-tetrahedron count, about 1 KiB per cell (CGAL's cells and
  // vertices plus this filter's copies).
  this->EstimatedNumberOfCells = 2.0 * cells;
  this->EstimatedMemory = this->EstimatedNumberOfCells * 1024.0 / (1024.0 * 1024.0);
  double limit = this->MemoryLimit;
  if (limit <= 0.0)
  {
    vtksys::SystemInformation info;
    limit = (info.GetHostMemoryTotal() - info.GetHostMemoryUsed()) / 1024.0;
  }
  if (this->EstimatedMemory > limit)
  {
    vtkErrorMacro("the mesh would need about " << this->EstimatedMemory << " MiB ("
                                               << this->EstimatedNumberOfCells
                                               << " cells estimated) but " << limit
                                               << " MiB are available: raise CellSize or the "
                                                  "per-label cell sizes");
    return 0;
  }

  // --- the exact leads and their edges -----------------------------------------
  if (!solids.empty())
  {
    in.Override = [&solids, &frame](const double local[3]) -> int {
      const glm::dvec3 p = frame.World(local);
      int label = -1;
      for (const LeadSolid& s : solids)
      {
        if (s.Inside(p))
        {
          label = s.LabelAt(p); // the lead added last wins, as in the voxelizer
        }
      }
      return label;
    };
  }
  auto labelAtWorld = [&](const glm::dvec3& w) -> int {
    const std::array<double, 3> q = frame.Local(w);
    int ijk[3];
    for (int a = 0; a < 3; ++a)
    {
      ijk[a] = static_cast<int>(std::lround(q[a] / spacing[a])) - in.ExtentMin[a];
      if (ijk[a] < 0 || ijk[a] >= dims[a])
      {
        return 0;
      }
    }
    return labels[ijk[0] + static_cast<vtkIdType>(dims[0]) * (ijk[1] + static_cast<vtkIdType>(dims[1]) * ijk[2])];
  };
  double edgeSize = this->FacetSize;
  for (const LeadSolid& s : solids)
  {
    edgeSize = std::min(edgeSize, sizeOf(s.Base));
    for (int k = 0; k < s.Model->GetNumberOfContacts(); ++k)
    {
      edgeSize = std::min(edgeSize, sizeOf(s.Base + 1 + k));
    }
  }
  if (this->ProtectLeadEdges)
  {
    for (const LeadSolid& s : solids)
    {
      vtkDBSElectrodeModel* model = const_cast<vtkDBSElectrodeModel*>(s.Model);
      for (int k = 0; k < model->GetNumberOfContacts(); ++k)
      {
        const bool segment = model->IsContactSegment(k);
        const double a0 = segment ? model->GetContactAngleStart(k) : 0.0;
        const double extent = segment ? model->GetContactAngleExtent(k) : 360.0;
        std::vector<std::vector<glm::dvec3>> curves;
        for (double sv : { model->GetContactStart(k), model->GetContactEnd(k) })
        {
          // No edge at the very tip (a contact that starts at s = 0).
          if (sv < 1e-6 * s.Radius)
          {
            continue;
          }
          // Fine polylines: their chords are the feature geometry.
          const int steps = std::max(8, static_cast<int>(std::ceil(extent / 2.0)));
          std::vector<glm::dvec3> arc;
          for (int i = 0; i <= steps; ++i)
          {
            // The last angle exactly a0 + extent: it must be the very point
            // where the segment's side line ends (a shared corner).
            arc.push_back(s.Surface(sv, i == steps ? a0 + extent : a0 + extent * i / steps));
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
                s.Surface(i == 0 ? s0 : (i == steps ? s1 : s0 + (s1 - s0) * i / steps), angle));
            }
            curves.push_back(line);
          }
        }
        for (const auto& curve : curves)
        {
          // Only curves wholly inside the image's non-zero labels.
          bool inside = true;
          for (const auto& p : curve)
          {
            inside = inside && labelAtWorld(p) != 0;
          }
          if (!inside)
          {
            continue;
          }
          std::vector<std::array<double, 3>> local;
          for (const auto& p : curve)
          {
            local.push_back(frame.Local(p));
          }
          in.Features.push_back(local);
        }
      }
    }
  }
  // --- initial points on every part ---------------------------------------------
  // CGAL's initial points (random rays from the box centre) can miss a part
  // much smaller than the box; a part without a vertex on its surface is
  // meshed as its surroundings. Every lead piece and every connected
  // component of the image gets segments whose surface crossings become
  // initial vertices (dbs::mesh3::InsertSeeds).
  std::vector<std::vector<LeadPiece>> pieces;
  for (const LeadSolid& solid : solids)
  {
    pieces.push_back(LeadPieces(solid));
  }
  double smallestSize = this->CellSize;
  for (int l = 1; l < 256; ++l)
  {
    smallestSize = std::min(smallestSize, sizeOf(l));
  }
  in.SeedSpacing = 0.05 * smallestSize;
  this->NumberOfImageComponents = 0;
  if (this->SeedEveryPart)
  {
    auto add = [&](const glm::dvec3& a, const glm::dvec3& b) {
      in.SeedSegments.push_back({ frame.Local(a), frame.Local(b) });
    };
    for (std::size_t l = 0; l < solids.size(); ++l)
    {
      const LeadSolid& solid = solids[l];
      for (const LeadPiece& piece : pieces[l])
      {
        const double mid = piece.MidS(), rho = solid.RadiusAt(mid), r = solid.Radius;
        const double arc = piece.A1 - piece.A0;
        std::vector<double> around, along;
        if (arc >= 360.0)
        {
          around = { 0.0, 60.0, 120.0, 180.0, 240.0, 300.0 };
          along = { 30.0, 150.0, 270.0 };
        }
        else
        {
          around.push_back(piece.MidAngle());
          for (double a = piece.A0 + 30.0; a < piece.A1 - 29.0; a += 60.0)
          {
            if (std::abs(a - piece.MidAngle()) > 15.0)
            {
              around.push_back(a);
            }
          }
          along.push_back(piece.MidAngle());
        }
        // Out through the lead's surface.
        for (double a : around)
        {
          add(solid.At(mid, 0.5 * rho, a), solid.At(mid, 1.5 * r, a));
        }
        // Across the interface above (into the middle of the next interval,
        // or beyond the shaft's end) and, for the tip piece, out through the
        // tip.
        double above = piece.S1 + r;
        for (const LeadPiece& other : pieces[l])
        {
          if (std::abs(other.S0 - piece.S1) < 1e-9)
          {
            above = other.MidS();
          }
        }
        for (double a : along)
        {
          add(solid.At(mid, 0.5 * rho, a), solid.At(above, 0.5 * rho, a));
          if (piece.S0 < 1e-9)
          {
            add(solid.At(mid, 0.5 * rho, a), solid.At(-0.5 * r, 0.5 * rho, a));
          }
        }
        // Across the sides of a segment (or of the insulation between two).
        if (arc < 360.0)
        {
          const double d = std::min(10.0, 0.25 * arc);
          add(solid.At(mid, 0.6 * rho, piece.A0 + d), solid.At(mid, 0.6 * rho, piece.A0 - d));
          add(solid.At(mid, 0.6 * rho, piece.A1 - d), solid.At(mid, 0.6 * rho, piece.A1 + d));
        }
      }
    }
    AddComponentSeeds(labels, dims, spacing, in.ExtentMin, in.SeedSegments,
      this->NumberOfImageComponents);
  }
  in.Parallel = this->Parallel;
  if (this->Parallel && !dbs::mesh3::ParallelAvailable())
  {
    vtkErrorMacro("Parallel is on but DBSPlan was built without TBB (install libtbb-dev and "
                  "reconfigure): turn Parallel off");
    return 0;
  }

  in.EdgeSize = edgeSize;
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

  // --- mesh --------------------------------------------------------------------
  this->UpdateProgress(0.0);
  dbs::mesh3::Output out;
  if (!dbs::mesh3::Generate(in, out))
  {
    vtkErrorMacro("meshing failed after stage '" << this->LastStage << "': " << out.Error);
    return 0;
  }
  this->RefinementTime = out.RefinementSeconds;
  this->NumberOfSeedPoints = static_cast<vtkIdType>(out.SeedPoints);
  this->OptimisationTime = out.OptimisationSeconds;
  const vtkIdType nTets = static_cast<vtkIdType>(out.TetrahedronLabels.size());
  if (nTets == 0)
  {
    vtkErrorMacro("CGAL made no tetrahedron: the criteria (CellSize " << this->CellSize
                                                                     << ", FacetSize " << this->FacetSize
                                                                     << ") cannot resolve the labels");
    return 0;
  }
  // Every label the input holds (and every lead label whose region the
  // domain holds) must carry cells; a missing one is a label CGAL failed on.
  std::array<vtkIdType, 256> meshed{};
  for (int l : out.TetrahedronLabels)
  {
    ++meshed[l & 255];
  }
  std::array<bool, 256> expected{};
  for (int l = 1; l < 256; ++l)
  {
    expected[l] = counts[l] > 0 && !(solids.size() && l >= firstLeadLabel && l <= lastLeadLabel);
  }
  for (const LeadSolid& s : solids)
  {
    for (int k = 0; k < s.Model->GetNumberOfContacts(); ++k)
    {
      vtkDBSElectrodeModel* model = const_cast<vtkDBSElectrodeModel*>(s.Model);
      const double mid = 0.5 * (model->GetContactStart(k) + model->GetContactEnd(k));
      const glm::dvec3 centre = s.Target + mid * s.Axis; // on the axis: inside the lead
      if (labelAtWorld(centre) != 0)
      {
        expected[s.Base + 1 + k] = true;
      }
    }
  }
  // Every lead piece whose centre lies in the domain must hold cells of its
  // label (a piece can go missing while its label exists elsewhere, as the
  // tip insulation below the first contact did before the seeding).
  if (!solids.empty())
  {
    std::vector<std::vector<char>> found(solids.size());
    for (std::size_t l = 0; l < solids.size(); ++l)
    {
      found[l].assign(pieces[l].size(), 0);
    }
    for (vtkIdType c = 0; c < nTets; ++c)
    {
      const int label = out.TetrahedronLabels[c];
      if (label < firstLeadLabel || label > lastLeadLabel)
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
      const glm::dvec3 w = frame.World(centroid);
      for (std::size_t l = 0; l < solids.size(); ++l)
      {
        const LeadSolid& solid = solids[l];
        if (label < solid.Base || label > solid.Base + solid.Model->GetNumberOfContacts())
        {
          continue;
        }
        double sAxial, angle;
        solid.Coordinates(w, sAxial, angle);
        // A cell's centroid may lie a little outside the piece its
        // circumcentre (which set its label) is in.
        const double margin = 0.5 * sizeOf(label);
        const double angleMargin = glm::degrees(margin / solid.Radius);
        for (std::size_t k = 0; k < pieces[l].size(); ++k)
        {
          LeadPiece wide = pieces[l][k];
          wide.S0 -= margin;
          wide.S1 += margin;
          if (wide.A1 - wide.A0 < 360.0)
          {
            wide.A0 -= angleMargin;
            wide.A1 += angleMargin;
          }
          if (wide.Label == label && wide.Contains(sAxial, angle))
          {
            found[l][k] = 1;
          }
        }
      }
    }
    for (std::size_t l = 0; l < solids.size(); ++l)
    {
      for (std::size_t k = 0; k < pieces[l].size(); ++k)
      {
        const LeadPiece& piece = pieces[l][k];
        const LeadSolid& solid = solids[l];
        const glm::dvec3 centre =
          solid.At(piece.MidS(), 0.5 * solid.RadiusAt(piece.MidS()), piece.MidAngle());
        const std::array<double, 3> local = frame.Local(centre);
        const bool inDomain = labelAtWorld(centre) != 0 && in.Override(local.data()) == piece.Label;
        if (inDomain && !found[l][k])
        {
          vtkErrorMacro("lead piece " << PieceName(solid, piece, names)
                                      << " has no tetrahedron in the mesh: CGAL did not find this "
                                         "part of the lead (lower LeadCellSize)");
          return 0;
        }
      }
    }
  }
  for (int l = 1; l < 256; ++l)
  {
    if (expected[l] && meshed[l] == 0)
    {
      std::string name = names && names->GetNumberOfValues() > l ? names->GetValue(l) : "";
      vtkErrorMacro("label " << l << (name.empty() ? "" : " ('" + name + "')")
                             << " has no tetrahedron in the mesh (" << counts[l]
                             << " voxels): the criteria cannot resolve it; lower CellSize or "
                                "set a smaller cell size for this label");
      return 0;
    }
  }

  // --- outputs -------------------------------------------------------------------
  const vtkIdType nPoints = static_cast<vtkIdType>(out.Points.size() / 3);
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
  grid->GetFieldData()->DeepCopy(input->GetFieldData());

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
  boundary->GetFieldData()->DeepCopy(input->GetFieldData());
  this->LastStage = "done";
  this->UpdateProgress(1.0);
  return 1;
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
