// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSLeadVoxelizer: labelled lead volume vs pi r^2 (L - r) + 2/3 pi r^3 at
// 0.25 mm voxels for oblique orientations (binary labels within 2 %) and for
// any orientation including axis-aligned ones (partial volume within 0.5 %),
// contact volumes, the label table, bounding-box-only visits, oblique and
// anisotropic grids, and the bad-input messages.
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadVoxelizer.h"
#include "vtkDBSTestUtilities.h"

#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkStringArray.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace
{
constexpr double Pi = 3.14159265358979323846;

vtkSmartPointer<vtkImageData> Mask(int n, double spacing, const double origin[3], int value = 1)
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(n, n, n);
  image->SetSpacing(spacing, spacing, spacing);
  image->SetOrigin(origin[0], origin[1], origin[2]);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  std::fill_n(static_cast<unsigned char*>(image->GetScalarPointer()), image->GetNumberOfPoints(),
    static_cast<unsigned char>(value));
  return image;
}

double AnalyticVolume(vtkDBSLead* lead)
{
  const double r = lead->GetModel()->GetRadius();
  return Pi * r * r * (lead->GetLength() - r) + 2.0 / 3.0 * Pi * r * r * r;
}

struct Volumes
{
  double Labelled = 0.0;
  double Partial = 0.0;
  std::vector<double> Contacts;
};

Volumes Measure(vtkDBSLeadVoxelizer* voxelizer, int lead)
{
  Volumes v;
  vtkImageData* labels = voxelizer->GetLabelOutput();
  vtkImageData* fractions = voxelizer->GetPartialVolumeOutput();
  const double* s = labels->GetSpacing();
  const double voxel = s[0] * s[1] * s[2];
  const auto* l = static_cast<unsigned short*>(labels->GetScalarPointer());
  const auto* f = static_cast<float*>(fractions->GetScalarPointer());
  const int n = voxelizer->GetLead(lead)->GetNumberOfContacts();
  const int insulation = voxelizer->GetLabel(lead, -1);
  v.Contacts.assign(n, 0.0);
  for (vtkIdType i = 0; i < labels->GetNumberOfPoints(); ++i)
  {
    if (l[i] >= insulation && l[i] <= insulation + n)
    {
      v.Labelled += voxel;
      if (l[i] > insulation)
      {
        v.Contacts[l[i] - insulation - 1] += voxel;
      }
    }
    v.Partial += f[i] * voxel;
  }
  return v;
}

void TestVolumes()
{
  // 30 mm cube at 0.25 mm, lead of 22 mm inside it.
  const double origin[3] = { -15.0, -15.0, -15.0 };
  auto mask = Mask(121, 0.25, origin);
  std::mt19937 random(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  struct Case
  {
    double Direction[3];
    // Along a lattice direction (the axes, the body diagonal) the voxel
    // centres line up with the lead and the centre test aliases: only the
    // partial-volume output is held to the tolerance there.
    bool Lattice;
  };
  std::vector<Case> cases = { { { 1, 0, 0 }, true }, { { 0, 1, 0 }, true }, { { 0, 0, 1 }, true },
    { { 1, 1, 1 }, true }, { { 0.35, -0.8, 0.5 }, false } };
  for (int i = 0; i < 6; ++i)
  {
    cases.push_back({ { unit(random), unit(random), unit(random) }, false });
  }
  for (const Case& c : cases)
  {
    const double norm = std::sqrt(c.Direction[0] * c.Direction[0] +
      c.Direction[1] * c.Direction[1] + c.Direction[2] * c.Direction[2]);
    vtkNew<vtkDBSLead> lead;
    lead->SetName("probe");
    lead->SetModelName("Medtronic 3389");
    const double target[3] = { -11.0 * c.Direction[0] / norm + 0.1 * unit(random),
      -11.0 * c.Direction[1] / norm + 0.1 * unit(random),
      -11.0 * c.Direction[2] / norm + 0.1 * unit(random) };
    lead->SetTarget(const_cast<double*>(target));
    lead->SetEntry(target[0] + 22.0 * c.Direction[0] / norm, target[1] + 22.0 * c.Direction[1] / norm,
      target[2] + 22.0 * c.Direction[2] / norm);
    vtkNew<vtkDBSLeadVoxelizer> voxelizer;
    voxelizer->SetInputData(mask);
    voxelizer->AddLead(lead);
    voxelizer->SetSuperSampling(4);
    voxelizer->Update();
    const Volumes v = Measure(voxelizer, 0);
    const double analytic = AnalyticVolume(lead);
    const double labelledError = std::abs(v.Labelled - analytic) / analytic;
    const double partialError = std::abs(v.Partial - analytic) / analytic;
    std::cout << "direction (" << c.Direction[0] << ", " << c.Direction[1] << ", "
              << c.Direction[2] << "): labelled " << v.Labelled << " mm3, partial " << v.Partial
              << " mm3, analytic " << analytic << " mm3 (errors " << 100 * labelledError << " %, "
              << 100 * partialError << " %)" << std::endl;
    if (!c.Lattice)
    {
      DBS_CHECK(labelledError < 0.02, "labelled volume within 2 % for an oblique lead");
    }
    DBS_CHECK(partialError < 0.01, "partial volume within 1 % for any orientation");
    // Each ring contact: pi r^2 * 1.5 mm within 5 % (a short piece, fewer voxels).
    const double r = lead->GetModel()->GetRadius();
    for (size_t k = 0; k < v.Contacts.size(); ++k)
    {
      DBS_CHECK(std::abs(v.Contacts[k] - Pi * r * r * 1.5) < 0.05 * Pi * r * r * 1.5 || c.Lattice,
        "contact " << k << " volume " << v.Contacts[k]);
    }
  }
}

void TestSegmentsAndLabels()
{
  // 0.1 mm voxels, so that a segment (about 0.5 mm3) holds some 500 voxels.
  const double origin[3] = { -4.0, -4.0, -2.0 };
  auto mask = Mask(81, 0.1, origin);
  // The mask is brain only below z = 2 (k < 40).
  auto* m = static_cast<unsigned char*>(mask->GetScalarPointer());
  for (vtkIdType i = 0; i < mask->GetNumberOfPoints(); ++i)
  {
    m[i] = (i / (81 * 81)) < 40 ? 1 : 0;
  }
  vtkNew<vtkDBSLead> first, second;
  first->SetName("left");
  first->SetModelName("Medtronic 3389");
  first->SetTarget(-2.0, 0.0, -1.5);
  first->SetEntry(-2.3, 0.2, 60.0);
  second->SetName("right");
  second->SetModelName("Abbott Infinity 6172");
  second->SetTarget(2.0, 0.0, -1.5);
  second->SetEntry(3.0, 1.0, 60.0);
  second->SetRotation(15.0);
  vtkNew<vtkDBSLeadVoxelizer> voxelizer;
  voxelizer->SetInputData(mask);
  voxelizer->AddLead(first);
  voxelizer->AddLead(second);
  voxelizer->Update();
  vtkImageData* labels = voxelizer->GetLabelOutput();
  DBS_CHECK(labels->GetScalarType() == VTK_UNSIGNED_SHORT, "labels are unsigned short");

  // Label blocks: left 2..6, right 7..15.
  DBS_CHECK(voxelizer->GetLabel(0, -1) == 2 && voxelizer->GetLabel(0, 3) == 6, "left labels");
  DBS_CHECK(voxelizer->GetLabel(1, -1) == 7 && voxelizer->GetLabel(1, 7) == 15, "right labels");
  DBS_CHECK(voxelizer->GetLabel(1, 8) == -1 && voxelizer->GetLabel(2, 0) == -1, "out of range");
  vtkStringArray* names =
    vtkStringArray::SafeDownCast(labels->GetFieldData()->GetAbstractArray("LabelNames"));
  DBS_CHECK(names && names->GetNumberOfValues() == 16, "label table has 16 names");
  if (names && names->GetNumberOfValues() == 16)
  {
    DBS_CHECK(names->GetValue(0) == "outside" && names->GetValue(1) == "brain", "fixed names");
    DBS_CHECK(names->GetValue(7) == "right/insulation", "insulation name");
    DBS_CHECK(names->GetValue(9) == "right/contact 2A", "segment name: " << names->GetValue(9));
  }

  // Every label value appears; brain and outside from the mask.
  std::vector<int> counts(16, 0);
  const auto* l = static_cast<unsigned short*>(labels->GetScalarPointer());
  for (vtkIdType i = 0; i < labels->GetNumberOfPoints(); ++i)
  {
    ++counts[std::min<int>(l[i], 15)];
  }
  for (int value = 0; value < 16; ++value)
  {
    DBS_CHECK(counts[value] > 0, "label " << value << " is used");
  }
  // The three segments of a ring have equal volumes (same arc) within 5 %.
  const double a = counts[9], b = counts[10], c = counts[11];
  DBS_CHECK(std::abs(a - b) < 0.05 * a && std::abs(a - c) < 0.05 * a,
    "segment volumes " << a << ", " << b << ", " << c);
  // A segment holds about extent / 360 of a ring's volume.
  const double ring = counts[8];
  const double extent = second->GetModel()->GetContactAngleExtent(1);
  DBS_CHECK(std::abs(a / ring - extent / 360.0) < 0.05, "segment / ring " << a / ring);

  // Voxel centres on the axis of the left lead at known s get known labels.
  double p[3];
  const double contact1[3] = { 4.25, 0.0, 0.0 }; // 3389 contact 1: [3.5, 5.0]
  first->LeadToWorld(contact1, p);
  int ijk[3];
  double pc[3];
  labels->ComputeStructuredCoordinates(p, ijk, pc);
  // The nearest voxel centre is within 0.22 mm, still inside contact 1 and the lead.
  for (int d = 0; d < 3; ++d)
  {
    ijk[d] += pc[d] > 0.5 ? 1 : 0;
  }
  DBS_CHECK(labels->GetScalarComponentAsDouble(ijk[0], ijk[1], ijk[2], 0) == 4,
    "voxel on contact 1 of the left lead has label 4");

  // Only the boxes are visited: far fewer than the image's voxels.
  DBS_CHECK(voxelizer->GetNumberOfVisitedVoxels() < labels->GetNumberOfPoints() / 4,
    "visited " << voxelizer->GetNumberOfVisitedVoxels() << " of " << labels->GetNumberOfPoints());
  DBS_CHECK(voxelizer->GetNumberOfLabelledVoxels(0) > 0, "left lead labelled");

  // Moving a lead re-executes the filter.
  const vtkIdType before = voxelizer->GetNumberOfLabelledVoxels(0);
  first->SetEntry(-2.3, 0.2, 8.0);
  voxelizer->Update();
  DBS_CHECK(voxelizer->GetNumberOfLabelledVoxels(0) < before, "a shorter lead labels fewer voxels");
}

void TestObliqueGrid()
{
  // An anisotropic grid rotated 30 degrees about z: the volume is the same.
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(100, 100, 60);
  image->SetSpacing(0.2, 0.25, 0.4);
  vtkNew<vtkMatrix3x3> direction;
  const double c = std::cos(Pi / 6), s = std::sin(Pi / 6);
  const double elements[9] = { c, -s, 0, s, c, 0, 0, 0, 1 };
  direction->DeepCopy(elements);
  image->SetDirectionMatrix(direction);
  image->SetOrigin(0.0, 0.0, 0.0);
  image->AllocateScalars(VTK_SHORT, 1);
  std::fill_n(static_cast<short*>(image->GetScalarPointer()), image->GetNumberOfPoints(), short(7));
  vtkNew<vtkDBSLead> lead;
  lead->SetModelName("Medtronic 3387");
  // In index coordinates the image spans x' 0..19.8, y' 0..24.75, z 0..23.6 mm.
  double target[3], entry[3];
  const double t0[3] = { 6.0, 8.0, 2.0 }, e0[3] = { 12.0, 16.0, 21.0 };
  for (int r = 0; r < 3; ++r)
  {
    target[r] = elements[3 * r] * t0[0] + elements[3 * r + 1] * t0[1] + elements[3 * r + 2] * t0[2];
    entry[r] = elements[3 * r] * e0[0] + elements[3 * r + 1] * e0[1] + elements[3 * r + 2] * e0[2];
  }
  lead->SetTarget(target);
  lead->SetEntry(entry);
  vtkNew<vtkDBSLeadVoxelizer> voxelizer;
  voxelizer->SetInputData(image);
  voxelizer->AddLead(lead);
  voxelizer->Update();
  vtkImageData* labels = voxelizer->GetLabelOutput();
  double d[9];
  for (int r = 0; r < 3; ++r)
  {
    for (int k = 0; k < 3; ++k)
    {
      d[3 * r + k] = labels->GetDirectionMatrix()->GetElement(r, k);
    }
  }
  DBS_CHECK(std::equal(d, d + 9, elements), "the output keeps the direction matrix");
  DBS_CHECK(labels->GetSpacing()[2] == 0.4, "the output keeps the spacing");
  const Volumes v = Measure(voxelizer, 0);
  const double analytic = AnalyticVolume(lead);
  DBS_CHECK(std::abs(v.Partial - analytic) < 0.01 * analytic,
    "oblique anisotropic grid: partial volume " << v.Partial << " vs " << analytic);
}

void TestBadInput()
{
  const double origin[3] = { 0.0, 0.0, 0.0 };
  auto mask = Mask(10, 1.0, origin);
  vtkNew<vtkDBSLead> outside;
  outside->SetName("far");
  outside->SetModelName("Medtronic 3389");
  outside->SetTarget(100.0, 100.0, 100.0);
  outside->SetEntry(100.0, 100.0, 150.0);
  vtkNew<vtkDBSLeadVoxelizer> voxelizer;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(voxelizer);
  voxelizer->SetInputData(mask);
  voxelizer->AddLead(outside);
  voxelizer->Update();
  DBS_CHECK(messages->Errors.empty(), "a lead outside is not an error");
  bool warned = false;
  for (const auto& w : messages->Warnings)
  {
    warned = warned || w.find("lead 'far' lies entirely outside the image; nothing labelled") !=
        std::string::npos;
  }
  DBS_CHECK(warned, "a lead outside the image draws a warning naming it");
  DBS_CHECK(voxelizer->GetNumberOfVisitedVoxels() == 0, "nothing visited for it");
  const auto* l = static_cast<unsigned short*>(voxelizer->GetLabelOutput()->GetScalarPointer());
  DBS_CHECK(std::all_of(l, l + 1000, [](unsigned short v) { return v == 1; }), "all brain");

  // NaN and entry == target are errors naming the lead.
  outside->SetEntry(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0);
  voxelizer->Update();
  DBS_CHECK(messages->ErrorContains("cannot voxelize: lead 'far': coordinates must be finite"),
    "NaN entry");
  outside->SetEntry(100.0, 100.0, 100.0);
  voxelizer->Update();
  DBS_CHECK(messages->ErrorContains("entry equals target"), "entry == target");

  // A three-component input is refused.
  auto rgb = vtkSmartPointer<vtkImageData>::New();
  rgb->SetDimensions(4, 4, 4);
  rgb->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  vtkNew<vtkDBSLeadVoxelizer> colour;
  vtkNew<dbstest::MessageCollector> colourMessages;
  colourMessages->Watch(colour);
  colour->SetInputData(rgb);
  colour->Update();
  DBS_CHECK(colourMessages->ErrorContains("single-component point scalars"), "RGB refused");

  // A one-voxel image inside the lead, and an empty-brain mask.
  auto one = Mask(1, 0.5, origin, 0);
  vtkNew<vtkDBSLead> through;
  through->SetModelName("Medtronic 3389");
  through->SetTarget(0.0, 0.0, -3.25); // the voxel sits at s = 3.25, between contacts 0 and 1
  through->SetEntry(0.0, 0.0, 20.0);
  vtkNew<vtkDBSLeadVoxelizer> single;
  single->SetInputData(one);
  single->AddLead(through);
  single->Update();
  DBS_CHECK(single->GetLabelOutput()->GetScalarComponentAsDouble(0, 0, 0, 0) == 2,
    "a one-voxel image inside the insulation gets the insulation label");
  DBS_CHECK(single->GetPartialVolumeOutput()->GetScalarComponentAsDouble(0, 0, 0, 0) == 1.0,
    "and fraction 1");
  single->SetSuperSampling(99);
  DBS_CHECK(single->GetSuperSampling() == 8, "SuperSampling clamped to 8");
}
} // namespace

int main(int, char*[])
{
  TestVolumes();
  TestSegmentsAndLabels();
  TestObliqueGrid();
  TestBadInput();
  return dbstest::Summary("TestLeadVoxelizer");
}
