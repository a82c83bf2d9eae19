// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadVoxelizer.h"

#include "vtkCollection.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadGeometry.h"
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
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"

#include <glm/glm.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>

vtkStandardNewMacro(vtkDBSLeadVoxelizer);

namespace
{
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

/// The index-space box (clamped to the extent) holding the lead's solid
/// grown by `margin` (mm); false when it misses the extent.
bool IndexBox(const Grid& grid, const vtkDBSLeadGeometry* lead, double margin, int box[6])
{
  double bounds[6];
  lead->GetBounds(margin, bounds);
  const glm::dvec3 low(bounds[0], bounds[2], bounds[4]);
  const glm::dvec3 high(bounds[1], bounds[3], bounds[5]);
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
  return vtkDBSLeadGeometry::GetLabel(this->Leads, lead, contact);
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
  std::vector<vtkSmartPointer<vtkDBSLeadGeometry>> solids;
  int base = FirstLeadLabel;
  vtkNew<vtkStringArray> names;
  names->SetName("LabelNames");
  names->InsertNextValue("outside");
  names->InsertNextValue("brain");
  for (int l = 0; l < this->GetNumberOfLeads(); ++l)
  {
    vtkDBSLead* lead = this->GetLead(l);
    auto solid = vtkSmartPointer<vtkDBSLeadGeometry>::New();
    if (!lead->Validate() || !solid->Build(lead, base))
    {
      vtkErrorMacro("cannot voxelize: " << lead->GetValidationMessage());
      return 0;
    }
    base = solid->GetLastLabel() + 1;
    if (base - 1 > VTK_UNSIGNED_SHORT_MAX)
    {
      vtkErrorMacro("too many labels: lead '" << lead->GetName() << "' would need label "
                                              << base - 1 << " (at most 65535)");
      return 0;
    }
    for (int k = -1; k < solid->GetNumberOfContacts(); ++k)
    {
      names->InsertNextValue(solid->GetLabelName(k));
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
    const vtkDBSLeadGeometry* solid = solids[l];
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
            const int label = solid->GetLabelAt(glm::value_ptr(p));
            if (label >= 0)
            {
              out[Offset(grid.Extent, i, j, k)] = static_cast<unsigned short>(label);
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
            const int side = S == 1 ? (solid->IsInside(glm::value_ptr(p)) ? 1 : -1)
                                    : solid->ClassifyBall(glm::value_ptr(p), h);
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
                    const glm::dvec3 q = grid.World(
                      i + (a + 0.5) / S - 0.5, j + (b + 0.5) / S - 0.5, k + (c + 0.5) / S - 0.5);
                    inside += solid->IsInside(glm::value_ptr(q));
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
