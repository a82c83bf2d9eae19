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

#include <array>
#include <atomic>
#include <cmath>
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
  const vtkDBSElectrodeModel* Model = nullptr;
  int Base = 0;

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

  /// World point at axial position s and angle (degrees) on the surface.
  glm::dvec3 Surface(double s, double angle) const
  {
    const double r = this->Radius;
    const double rho = s >= r ? r : std::sqrt(std::max(0.0, r * r - (r - s) * (r - s)));
    const double a = glm::radians(angle);
    return this->Target + s * this->Axis + rho * (std::cos(a) * this->E1 + std::sin(a) * this->E2);
  }
};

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
    s.Model = model;
    s.Base = base;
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
  os << indent << "Leads: " << this->Leads->GetNumberOfItems() << "\n";
  os << indent << "EstimatedNumberOfCells: " << this->EstimatedNumberOfCells << "\n";
  os << indent << "LastStage: " << this->LastStage << "\n";
}
