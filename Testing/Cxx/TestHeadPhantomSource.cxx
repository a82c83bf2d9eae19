// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSHeadPhantomSource: geometry, anatomy at known points, tissue values,
// the CT->MRI matrix, determinism across threads and extents, clamping.
#include "vtkDBSHeadPhantomSource.h"
#include "vtkDBSTestUtilities.h"

#include "vtkDataArray.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"

#include <sstream>

namespace
{
// Scalar of the voxel whose centre is nearest to a world point.
double ValueAt(vtkImageData* image, const double world[3])
{
  int ijk[3];
  double pcoords[3];
  double p[3] = { world[0], world[1], world[2] };
  if (!image->ComputeStructuredCoordinates(p, ijk, pcoords))
  {
    return -99999.0;
  }
  for (int a = 0; a < 3; ++a)
  {
    ijk[a] += pcoords[a] > 0.5 ? 1 : 0;
  }
  return image->GetScalarComponentAsDouble(ijk[0], ijk[1], ijk[2], 0);
}

bool SameScalars(vtkImageData* a, vtkImageData* b)
{
  vtkDataArray* x = a->GetPointData()->GetScalars();
  vtkDataArray* y = b->GetPointData()->GetScalars();
  if (x->GetNumberOfValues() != y->GetNumberOfValues())
  {
    return false;
  }
  for (vtkIdType i = 0; i < x->GetNumberOfValues(); ++i)
  {
    if (x->GetVariantValue(i) != y->GetVariantValue(i))
    {
      return false;
    }
  }
  return true;
}
} // namespace

int main(int, char*[])
{
  vtkNew<vtkDBSHeadPhantomSource> phantom;
  phantom->SetDimensions(80, 96, 88);
  phantom->SetSpacing(2.5, 2.5, 2.5);
  // Outputs are made on demand: Update() makes the MRI only.
  phantom->Update();
  vtkImageData* mri = phantom->GetMRIOutput();
  vtkImageData* ct = phantom->GetCTOutput();
  vtkImageData* labels = phantom->GetLabelOutput();
  DBS_CHECK(mri->GetNumberOfPoints() == 80 * 96 * 88, "Update() makes the MRI");
  DBS_CHECK(ct->GetNumberOfPoints() == 0 && labels->GetNumberOfPoints() == 0,
    "Update() leaves CT and labels unmade");
  const vtkMTimeType mriTime = mri->GetMTime();
  phantom->Update(vtkDBSHeadPhantomSource::CTPort);
  phantom->Update(vtkDBSHeadPhantomSource::LabelPort);
  DBS_CHECK(ct->GetNumberOfPoints() == 80 * 96 * 88, "Update(CTPort) makes the CT");
  DBS_CHECK(labels->GetNumberOfPoints() == 80 * 96 * 88, "Update(LabelPort) makes the labels");
  DBS_CHECK(mri->GetMTime() == mriTime, "making the CT does not remake the MRI");

  // Grid centred on the origin, with the requested size and scalar types.
  int dims[3];
  mri->GetDimensions(dims);
  DBS_CHECK(dims[0] == 80 && dims[1] == 96 && dims[2] == 88, "dimensions");
  DBS_CHECK_NEAR(mri->GetOrigin()[0], -0.5 * 79 * 2.5, 1e-12, "origin x");
  DBS_CHECK_NEAR(mri->GetOrigin()[2], -0.5 * 87 * 2.5, 1e-12, "origin z");
  DBS_CHECK(mri->GetScalarType() == VTK_UNSIGNED_SHORT, "MRI is unsigned short");
  DBS_CHECK(ct->GetScalarType() == VTK_SHORT, "CT is signed short");
  DBS_CHECK(labels->GetScalarType() == VTK_UNSIGNED_CHAR, "labels are unsigned char");
  auto* names = vtkStringArray::SafeDownCast(labels->GetFieldData()->GetAbstractArray("LabelNames"));
  DBS_CHECK(names && names->GetNumberOfValues() == vtkDBSHeadPhantomSource::NumberOfLabels,
    "label names in field data");

  // Anatomy at known points (RAS mm).
  const double rightSTN[3] = { 12, -3, -4 }, leftSTN[3] = { -12, -3, -4 };
  const double skullTop[3] = { 0, -12, 8 + 84 - 8.5 }, corner[3] = { 95, 115, 100 };
  DBS_CHECK(ValueAt(labels, rightSTN) == vtkDBSHeadPhantomSource::RightSTN, "right STN label");
  DBS_CHECK(ValueAt(labels, leftSTN) == vtkDBSHeadPhantomSource::LeftSTN, "left STN label");
  DBS_CHECK(ValueAt(labels, skullTop) == vtkDBSHeadPhantomSource::Skull, "skull at the vertex");
  DBS_CHECK(ValueAt(labels, corner) == vtkDBSHeadPhantomSource::Background, "air in the corner");

  // Mean MRI signal per tissue is the tissue's T1 value within noise and
  // partial volume; T1 contrast order WM > GM > CSF.
  double sum[vtkDBSHeadPhantomSource::NumberOfLabels] = {};
  long count[vtkDBSHeadPhantomSource::NumberOfLabels] = {};
  vtkDataArray* m = mri->GetPointData()->GetScalars();
  vtkDataArray* l = labels->GetPointData()->GetScalars();
  for (vtkIdType i = 0; i < m->GetNumberOfTuples(); ++i)
  {
    const int label = static_cast<int>(l->GetTuple1(i));
    sum[label] += m->GetTuple1(i);
    ++count[label];
  }
  for (int label = 0; label < vtkDBSHeadPhantomSource::NumberOfLabels; ++label)
  {
    DBS_CHECK(count[label] > 0, "tissue " << vtkDBSHeadPhantomSource::GetLabelName(label) << " present");
  }
  const double wm = sum[5] / count[5], gm = sum[4] / count[4], csf = sum[3] / count[3];
  DBS_CHECK_NEAR(wm, 780.0, 780.0 * 0.03, "white matter signal");
  DBS_CHECK(wm > gm && gm > csf, "T1 contrast order WM " << wm << " > GM " << gm << " > CSF " << csf);
  DBS_CHECK(sum[0] / count[0] < 60.0, "air is dark (Rician floor only)");

  // The CT shows the anatomy through CTToMRI: the CT voxel at inverse(M)*p
  // holds the tissue found at p in the MRI.
  vtkNew<vtkMatrix4x4> ctToMRI, mriToCT;
  phantom->GetCTToMRIMatrix(ctToMRI);
  DBS_CHECK(!ctToMRI->IsIdentity(), "default CT->MRI matrix is not the identity");
  vtkMatrix4x4::Invert(ctToMRI, mriToCT);
  double p[4] = { skullTop[0], skullTop[1], skullTop[2], 1 }, q[4];
  mriToCT->MultiplyPoint(p, q);
  DBS_CHECK_NEAR(ValueAt(ct, q), 1100.0, 200.0, "bone in the CT where the MRI has skull");
  DBS_CHECK_NEAR(ValueAt(ct, corner), -1000.0, 50.0, "air in the CT");
  double rotated[4] = { rightSTN[0], rightSTN[1], rightSTN[2], 1 };
  mriToCT->MultiplyPoint(rotated, q);
  DBS_CHECK_NEAR(ValueAt(ct, q), 42.0, 40.0, "soft tissue HU at the mapped STN");

  // Determinism: same seed and a single thread, or a sub-extent, give the
  // same voxels; another seed does not.
  vtkNew<vtkDBSHeadPhantomSource> again;
  again->SetDimensions(80, 96, 88);
  again->SetSpacing(2.5, 2.5, 2.5);
  vtkSMPTools::Initialize(1);
  again->Update(vtkDBSHeadPhantomSource::MRIPort);
  again->Update(vtkDBSHeadPhantomSource::CTPort);
  vtkSMPTools::Initialize(0);
  DBS_CHECK(SameScalars(mri, again->GetMRIOutput()), "MRI identical with one thread");
  DBS_CHECK(SameScalars(ct, again->GetCTOutput()), "CT identical with one thread");

  vtkNew<vtkDBSHeadPhantomSource> streamed;
  streamed->SetDimensions(80, 96, 88);
  streamed->SetSpacing(2.5, 2.5, 2.5);
  const int sub[6] = { 10, 30, 40, 50, 20, 21 };
  streamed->UpdateExtent(sub);
  vtkImageData* part = streamed->GetMRIOutput();
  bool sameVoxels = true;
  for (int k = sub[4]; k <= sub[5]; ++k)
    for (int j = sub[2]; j <= sub[3]; ++j)
      for (int i = sub[0]; i <= sub[1]; ++i)
        sameVoxels = sameVoxels &&
          part->GetScalarComponentAsDouble(i, j, k, 0) == mri->GetScalarComponentAsDouble(i, j, k, 0);
  DBS_CHECK(sameVoxels, "a requested sub-extent holds the same voxels as the whole image");

  vtkNew<vtkDBSHeadPhantomSource> otherSeed;
  otherSeed->SetDimensions(80, 96, 88);
  otherSeed->SetSpacing(2.5, 2.5, 2.5);
  otherSeed->SetSeed(2);
  otherSeed->Update();
  DBS_CHECK(!SameScalars(mri, otherSeed->GetMRIOutput()), "another seed gives other noise");

  // A one-voxel phantom is a valid image whose voxel lies in the brain.
  vtkNew<vtkDBSHeadPhantomSource> clean;
  clean->SetDimensions(1, 1, 1);
  clean->Update(-1);
  DBS_CHECK(clean->GetMRIOutput()->GetNumberOfPoints() == 1, "a one-voxel phantom");
  const double oneLabel = clean->GetLabelOutput()->GetScalarComponentAsDouble(0, 0, 0, 0);
  DBS_CHECK(oneLabel == vtkDBSHeadPhantomSource::WhiteMatter || oneLabel == vtkDBSHeadPhantomSource::GreyMatter,
    "the origin lies in the brain (label " << oneLabel << ")");

  // Clamped setters, NaN included.
  phantom->SetDimensions(0, 5000, 3);
  int* clamped = phantom->GetDimensions();
  DBS_CHECK(clamped[0] == 1 && clamped[1] == 1024 && clamped[2] == 3, "dimensions clamped");
  phantom->SetSpacing(std::nan(""), 0.0, 100.0);
  double* spacing = phantom->GetSpacing();
  DBS_CHECK(spacing[0] == 0.05 && spacing[1] == 0.05 && spacing[2] == 50.0, "spacing clamped");
  phantom->SetNoiseLevel(7.0);
  DBS_CHECK(phantom->GetNoiseLevel() == 1.0, "noise level clamped");

  std::ostringstream printed;
  phantom->Print(printed);
  DBS_CHECK(printed.str().find("CTRotation") != std::string::npos, "PrintSelf lists the properties");

  return dbstest::Summary("TestHeadPhantomSource");
}
