// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadVoxelizer.h"

#include "vtkCollection.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationDoubleVectorKey.h"
#include "vtkInformationVector.h"
#include "vtkMatrix3x3.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"

#include "dbsLeadCapsule.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>

vtkStandardNewMacro(vtkDBSLeadVoxelizer);

namespace
{
/// One lead in the form the voxel loops need (world mm).
struct LeadSolid
{
  glm::dvec3 Target, Axis, E1, E2, P1;
  double Radius = 0.0;
  double ShaftLength = 0.0; // |P2 - P1|
  const vtkDBSElectrodeModel* Model = nullptr;
  int Base = 0; // insulation label; contact k is Base + 1 + k

  /// The reference's shaft test (U in [0, 1], distance to the axis <= r)
  /// written with t = U |P2 - P1|, plus the tip ball around P1.
  bool Inside(const glm::dvec3& p) const
  {
    return dbs::InsideLeadCapsule(p, this->P1, this->Axis, this->ShaftLength, this->Radius);
  }

  /// -1: a ball of radius h around p is wholly outside, +1: wholly inside,
  /// 0: it may cross the surface.
  int Classify(const glm::dvec3& p, double h) const
  {
    const glm::dvec3 d = p - this->P1;
    const double t = glm::dot(d, this->Axis);
    const double radial = glm::length(d - t * this->Axis);
    const double centre = glm::length(d);
    const double r = this->Radius;
    if (t > this->ShaftLength + h || radial > r + h || (t < 0.0 && centre > r + h))
    {
      return -1;
    }
    if (centre <= r - h || (t >= h && t <= this->ShaftLength - h && radial <= r - h))
    {
      return 1;
    }
    return 0;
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
};

/// Index (continuous) <-> world mm through origin, spacing and direction.
struct Grid
{
  glm::dmat3 IndexToWorld; // direction * diag(spacing)
  glm::dmat3 WorldToIndex;
  glm::dvec3 Origin;
  int Extent[6];

  glm::dvec3 World(double i, double j, double k) const
  {
    return this->Origin + this->IndexToWorld * glm::dvec3(i, j, k);
  }
  glm::dvec3 Index(const glm::dvec3& p) const { return this->WorldToIndex * (p - this->Origin); }
};

template <class T>
void MaskToLabels(const T* in, unsigned short* out, vtkIdType n)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType v = begin; v < end; ++v)
    {
      out[v] = in[v] != static_cast<T>(0) ? vtkDBSLeadVoxelizer::Brain : vtkDBSLeadVoxelizer::Outside;
    }
  });
}

/// The index-space box (clamped to the extent) holding the capsule of radius
/// r + margin (mm) around P1..P2; false when it misses the extent.
bool IndexBox(const Grid& grid, const LeadSolid& lead, double margin, int box[6])
{
  const glm::dvec3 p2 = lead.P1 + lead.ShaftLength * lead.Axis;
  const double r = lead.Radius + margin;
  const glm::dvec3 low = glm::min(lead.P1, p2) - glm::dvec3(r);
  const glm::dvec3 high = glm::max(lead.P1, p2) + glm::dvec3(r);
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
  for (int c = 0; c < 8; ++c)
  {
    const glm::dvec3 corner((c & 1) ? high.x : low.x, (c & 2) ? high.y : low.y, (c & 4) ? high.z : low.z);
    const glm::dvec3 index = grid.Index(corner);
    lo = glm::min(lo, index);
    hi = glm::max(hi, index);
  }
  for (int a = 0; a < 3; ++a)
  {
    box[2 * a] = std::max(grid.Extent[2 * a], static_cast<int>(std::floor(lo[a])));
    box[2 * a + 1] = std::min(grid.Extent[2 * a + 1], static_cast<int>(std::ceil(hi[a])));
    if (box[2 * a] > box[2 * a + 1])
    {
      return false;
    }
  }
  return true;
}

vtkIdType Offset(const int extent[6], int i, int j, int k)
{
  const vtkIdType nx = extent[1] - extent[0] + 1;
  const vtkIdType ny = extent[3] - extent[2] + 1;
  return (i - extent[0]) + nx * ((j - extent[2]) + ny * static_cast<vtkIdType>(k - extent[4]));
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSLeadVoxelizer::vtkDBSLeadVoxelizer()
  : Leads(vtkCollection::New())
{
  this->SetNumberOfOutputPorts(2);
}

vtkDBSLeadVoxelizer::~vtkDBSLeadVoxelizer()
{
  this->Leads->Delete();
}

void vtkDBSLeadVoxelizer::AddLead(vtkDBSLead* lead)
{
  if (lead)
  {
    this->Leads->AddItem(lead);
    this->Modified();
  }
}

void vtkDBSLeadVoxelizer::RemoveAllLeads()
{
  this->Leads->RemoveAllItems();
  this->Modified();
}

int vtkDBSLeadVoxelizer::GetNumberOfLeads()
{
  return this->Leads->GetNumberOfItems();
}

vtkDBSLead* vtkDBSLeadVoxelizer::GetLead(int index)
{
  return vtkDBSLead::SafeDownCast(this->Leads->GetItemAsObject(index));
}

int vtkDBSLeadVoxelizer::GetLabel(int lead, int contact)
{
  if (lead < 0 || lead >= this->GetNumberOfLeads())
  {
    return -1;
  }
  int base = FirstLeadLabel;
  for (int l = 0; l < lead; ++l)
  {
    base += 1 + this->GetLead(l)->GetNumberOfContacts();
  }
  const int n = this->GetLead(lead)->GetNumberOfContacts();
  if (contact < -1 || contact >= n)
  {
    return -1;
  }
  return base + 1 + contact;
}

vtkIdType vtkDBSLeadVoxelizer::GetNumberOfLabelledVoxels(int lead) const
{
  return lead >= 0 && lead < static_cast<int>(this->LabelledVoxels.size()) ? this->LabelledVoxels[lead]
                                                                           : 0;
}

vtkMTimeType vtkDBSLeadVoxelizer::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    t = std::max(t, this->GetLead(l)->GetMTime());
  }
  return t;
}

//------------------------------------------------------------------------------
int vtkDBSLeadVoxelizer::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  const int types[2] = { VTK_UNSIGNED_SHORT, VTK_FLOAT };
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    for (vtkInformationDoubleVectorKey* key : { vtkDataObject::SPACING(), vtkDataObject::ORIGIN(),
           vtkDataObject::DIRECTION() })
    {
      if (inInfo->Has(key))
      {
        outInfo->CopyEntry(inInfo, key);
      }
    }
    if (inInfo->Has(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()))
    {
      outInfo->CopyEntry(inInfo, vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT());
    }
    vtkDataObject::SetPointDataActiveScalarInfo(outInfo, types[port], 1);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSLeadVoxelizer::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0], 0);
  vtkImageData* labels = vtkImageData::GetData(outputVector, LabelPort);
  vtkImageData* fractions = vtkImageData::GetData(outputVector, PartialVolumePort);
  this->VisitedVoxels = 0;
  this->LabelledVoxels.assign(this->GetNumberOfLeads(), 0);
  if (!input || !labels || !fractions)
  {
    vtkErrorMacro("missing input or output image");
    return 0;
  }
  vtkDataArray* mask = input->GetPointData()->GetScalars();
  if (!mask || mask->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("the input needs single-component point scalars (the brain mask), got "
      << (mask ? mask->GetNumberOfComponents() : 0) << " components");
    return 0;
  }

  // Leads first: every one must be valid, and the labels must fit.
  std::vector<LeadSolid> solids;
  int base = FirstLeadLabel;
  vtkNew<vtkStringArray> names;
  names->SetName("LabelNames");
  names->InsertNextValue("outside");
  names->InsertNextValue("brain");
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    vtkDBSLead* lead = this->GetLead(l);
    if (!lead->Validate())
    {
      vtkErrorMacro("cannot voxelize: " << lead->GetValidationMessage());
      return 0;
    }
    vtkDBSElectrodeModel* model = lead->GetModel();
    LeadSolid solid;
    double t[3], a[3], e1[3], e2[3];
    lead->GetTarget(t);
    lead->GetAxis(a);
    lead->GetReferenceDirection(e1);
    lead->GetSecondDirection(e2);
    solid.Target = glm::dvec3(t[0], t[1], t[2]);
    solid.Axis = glm::dvec3(a[0], a[1], a[2]);
    solid.E1 = glm::dvec3(e1[0], e1[1], e1[2]);
    solid.E2 = glm::dvec3(e2[0], e2[1], e2[2]);
    solid.Radius = model->GetRadius();
    solid.P1 = solid.Target + solid.Radius * solid.Axis;
    solid.ShaftLength = lead->GetLength() - solid.Radius;
    solid.Model = model;
    solid.Base = base;
    base += 1 + model->GetNumberOfContacts();
    if (base - 1 > VTK_UNSIGNED_SHORT_MAX)
    {
      vtkErrorMacro("too many labels: lead '" << lead->GetName() << "' would need label "
                                              << base - 1 << " (at most 65535)");
      return 0;
    }
    names->InsertNextValue(std::string(lead->GetName()) + "/insulation");
    for (int k = 0; k < model->GetNumberOfContacts(); ++k)
    {
      names->InsertNextValue(
        std::string(lead->GetName()) + "/contact " + model->GetContactName(k));
    }
    solids.push_back(solid);
  }

  // Output geometry: the input's grid.
  vtkInformation* labelInfo = outputVector->GetInformationObject(LabelPort);
  vtkInformation* fractionInfo = outputVector->GetInformationObject(PartialVolumePort);
  this->AllocateOutputData(labels, labelInfo);
  this->AllocateOutputData(fractions, fractionInfo);
  for (vtkImageData* out : { labels, fractions })
  {
    out->SetDirectionMatrix(input->GetDirectionMatrix());
    out->SetSpacing(input->GetSpacing());
    out->SetOrigin(input->GetOrigin());
  }
  labels->GetPointData()->GetScalars()->SetName("Labels");
  fractions->GetPointData()->GetScalars()->SetName("LeadFraction");
  labels->GetFieldData()->AddArray(names);

  Grid grid;
  labels->GetExtent(grid.Extent);
  int inExtent[6];
  input->GetExtent(inExtent);
  for (int a = 0; a < 3; ++a)
  {
    if (grid.Extent[2 * a] < inExtent[2 * a] || grid.Extent[2 * a + 1] > inExtent[2 * a + 1])
    {
      vtkErrorMacro("the requested extent is not inside the input's extent");
      return 0;
    }
  }
  const double* spacing = input->GetSpacing();
  const double* origin = input->GetOrigin();
  vtkMatrix3x3* direction = input->GetDirectionMatrix();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      grid.IndexToWorld[c][r] = direction->GetElement(r, c) * spacing[c]; // glm is column-major
    }
  }
  if (std::abs(glm::determinant(grid.IndexToWorld)) < 1e-300)
  {
    vtkErrorMacro("the input's spacing / direction matrix is singular");
    return 0;
  }
  grid.WorldToIndex = glm::inverse(grid.IndexToWorld);
  grid.Origin = glm::dvec3(origin[0], origin[1], origin[2]);

  unsigned short* out = static_cast<unsigned short*>(labels->GetScalarPointer());
  float* fraction = static_cast<float*>(fractions->GetScalarPointer());
  const vtkIdType n = labels->GetNumberOfPoints();
  std::fill(fraction, fraction + n, 0.0f);
  if (std::equal(grid.Extent, grid.Extent + 6, inExtent))
  {
    switch (mask->GetDataType())
    {
      vtkTemplateMacro(MaskToLabels(static_cast<const VTK_TT*>(mask->GetVoidPointer(0)), out, n));
      default:
        vtkErrorMacro("unsupported input scalar type " << mask->GetDataTypeAsString());
        return 0;
    }
  }
  else
  {
    // A sub-extent: read the mask voxel by voxel (rare; streaming only).
    for (int k = grid.Extent[4]; k <= grid.Extent[5]; ++k)
    {
      for (int j = grid.Extent[2]; j <= grid.Extent[3]; ++j)
      {
        for (int i = grid.Extent[0]; i <= grid.Extent[1]; ++i)
        {
          out[Offset(grid.Extent, i, j, k)] =
            mask->GetComponent(Offset(inExtent, i, j, k), 0) != 0.0 ? Brain : Outside;
        }
      }
    }
  }
  this->UpdateProgress(0.1);

  // Half the voxel diagonal: the radius of a voxel's circumscribed sphere.
  const double h = 0.5 * glm::length(grid.IndexToWorld * glm::dvec3(1.0));
  const int S = this->SuperSampling;
  for (size_t l = 0; l < solids.size(); ++l)
  {
    const LeadSolid& solid = solids[l];
    vtkDBSLead* lead = this->GetLead(static_cast<int>(l));
    int box[6];
    if (!IndexBox(grid, solid, 0.0, box))
    {
      vtkWarningMacro("lead '" << lead->GetName()
                               << "' lies entirely outside the image; nothing labelled for it");
      continue;
    }
    this->VisitedVoxels += static_cast<vtkIdType>(box[1] - box[0] + 1) * (box[3] - box[2] + 1) *
      (box[5] - box[4] + 1);
    std::atomic<vtkIdType> labelled(0);
    vtkSMPTools::For(box[4], box[5] + 1, [&](int kBegin, int kEnd) {
      vtkIdType count = 0;
      for (int k = kBegin; k < kEnd; ++k)
      {
        for (int j = box[2]; j <= box[3]; ++j)
        {
          for (int i = box[0]; i <= box[1]; ++i)
          {
            const glm::dvec3 p = grid.World(i, j, k);
            if (solid.Inside(p))
            {
              out[Offset(grid.Extent, i, j, k)] = static_cast<unsigned short>(solid.LabelAt(p));
              ++count;
            }
          }
        }
      }
      labelled += count;
    });
    this->LabelledVoxels[l] = labelled;
    if (labelled == 0)
    {
      vtkWarningMacro("lead '" << lead->GetName()
                               << "' holds no voxel centre of the image; nothing labelled for it");
    }

    // Partial volume: voxels whose cube may touch the lead (one voxel more).
    int wide[6];
    IndexBox(grid, solid, h, wide);
    vtkSMPTools::For(wide[4], wide[5] + 1, [&](int kBegin, int kEnd) {
      for (int k = kBegin; k < kEnd; ++k)
      {
        for (int j = wide[2]; j <= wide[3]; ++j)
        {
          for (int i = wide[0]; i <= wide[1]; ++i)
          {
            const glm::dvec3 p = grid.World(i, j, k);
            const int side = S == 1 ? (solid.Inside(p) ? 1 : -1) : solid.Classify(p, h);
            float f = side > 0 ? 1.0f : 0.0f;
            if (side == 0)
            {
              int inside = 0;
              for (int c = 0; c < S; ++c)
              {
                for (int b = 0; b < S; ++b)
                {
                  for (int a = 0; a < S; ++a)
                  {
                    inside += solid.Inside(grid.World(i + (a + 0.5) / S - 0.5,
                      j + (b + 0.5) / S - 0.5, k + (c + 0.5) / S - 0.5));
                  }
                }
              }
              f = static_cast<float>(inside) / static_cast<float>(S * S * S);
            }
            float& v = fraction[Offset(grid.Extent, i, j, k)];
            v = std::max(v, f);
          }
        }
      }
    });
    this->UpdateProgress(0.1 + 0.9 * (l + 1) / solids.size());
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSLeadVoxelizer::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Leads: " << this->Leads->GetNumberOfItems() << "\n";
  os << indent << "SuperSampling: " << this->SuperSampling << "\n";
  os << indent << "VisitedVoxels: " << this->VisitedVoxels << "\n";
}
