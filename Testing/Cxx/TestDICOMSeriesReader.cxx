// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSDICOMSeriesReader without Python: an oblique MR series written by
// vtkDICOM's own writer (vtkDICOMWriter + vtkDICOMMRGenerator, a second
// writer beside the pydicom series of test_dicom.py) reads back with every
// voxel at F · PatientMatrix · (spacing ∘ ijk) (F = diag(-1, -1, 1): LPS to
// RAS) and its value; a series with a slice removed, an empty folder and an
// out-of-range ScanDepth are refused with their message.
#include "vtkDBSDICOMSeriesReader.h"
#include "vtkDBSTestUtilities.h"

#include "vtkDICOMMRGenerator.h"
#include "vtkDICOMWriter.h"
#include "vtkImageData.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkSmartPointer.h"
#include "vtkTransform.h"

#include <vtksys/Directory.hxx>
#include <vtksys/SystemTools.hxx>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace
{
const int Dims[3] = { 9, 7, 6 };
const double Spacing[3] = { 0.8, 1.1, 2.0 };

vtkSmartPointer<vtkImageData> MakeImage()
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(Dims[0], Dims[1], Dims[2]);
  image->SetSpacing(Spacing[0], Spacing[1], Spacing[2]);
  image->AllocateScalars(VTK_SHORT, 1);
  auto* values = static_cast<short*>(image->GetScalarPointer());
  for (int v = 0; v < Dims[0] * Dims[1] * Dims[2]; ++v)
  {
    values[v] = static_cast<short>(3 * v - 200);
  }
  return image;
}

bool WriteSeries(vtkImageData* image, vtkMatrix4x4* patient, const std::string& folder)
{
  vtksys::SystemTools::RemoveADirectory(folder);
  vtksys::SystemTools::MakeDirectory(folder);
  vtkNew<vtkDICOMMRGenerator> generator;
  vtkNew<vtkDICOMWriter> writer;
  writer->SetInputData(image);
  writer->SetGenerator(generator);
  writer->SetPatientMatrix(patient);
  writer->SetMemoryRowOrderToFileNative();
  writer->SetSeriesDescription("oblique T1");
  writer->SetFilePrefix(folder.c_str());
  writer->SetFilePattern("%s/IM%04.4d.dcm");
  writer->Write();
  return writer->GetErrorCode() == 0;
}
} // namespace

int main(int argc, char* argv[])
{
  const std::string root = std::string(argc > 1 ? argv[1] : ".") + "/TestDICOMSeriesReader";
  vtkSmartPointer<vtkImageData> image = MakeImage();
  vtkNew<vtkTransform> oblique; // data mm -> patient LPS mm
  oblique->Translate(-30.0, 12.5, 40.0);
  oblique->RotateZ(17.0);
  oblique->RotateX(-9.0);
  oblique->RotateY(6.0);
  vtkNew<vtkMatrix4x4> patient;
  patient->DeepCopy(oblique->GetMatrix());
  DBS_CHECK(WriteSeries(image, patient, root + "/oblique"), "vtkDICOMWriter wrote the series");

  // 1. Geometry and values.
  vtkNew<vtkDBSDICOMSeriesReader> reader;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(reader);
  reader->SetDirectoryName((root + "/oblique").c_str());
  reader->Update();
  DBS_CHECK(messages->Errors.empty(), "no error: " << (messages->Errors.empty() ? "" : messages->Errors[0]));
  DBS_CHECK(reader->GetNumberOfSeries() == 1, "one series, got " << reader->GetNumberOfSeries());
  DBS_CHECK(reader->GetSeriesDescription(0) == "oblique T1", reader->GetSeriesDescription(0));
  vtkImageData* out = reader->GetOutput();
  int dims[3];
  out->GetDimensions(dims);
  DBS_CHECK(dims[0] == Dims[0] && dims[1] == Dims[1] && dims[2] == Dims[2],
    dims[0] << " x " << dims[1] << " x " << dims[2]);
  const double flip[3] = { -1.0, -1.0, 1.0 };
  double worst = 0.0;
  int wrongValues = 0;
  for (int k = 0; k < Dims[2] && dims[2] == Dims[2]; ++k)
  {
    for (int j = 0; j < Dims[1]; ++j)
    {
      for (int i = 0; i < Dims[0]; ++i)
      {
        const int ijk[3] = { i, j, k };
        double world[3];
        out->TransformIndexToPhysicalPoint(ijk, world);
        const double data[4] = { i * Spacing[0], j * Spacing[1], k * Spacing[2], 1.0 };
        double lps[4];
        patient->MultiplyPoint(data, lps);
        for (int a = 0; a < 3; ++a)
        {
          worst = std::max(worst, std::abs(world[a] - flip[a] * lps[a]));
        }
        const double expected = image->GetScalarComponentAsDouble(i, j, k, 0);
        wrongValues += out->GetScalarComponentAsDouble(i, j, k, 0) != expected;
      }
    }
  }
  DBS_CHECK(worst < 1e-3, "every voxel at F * PatientMatrix * (spacing * ijk), worst " << worst << " mm");
  DBS_CHECK(wrongValues == 0, wrongValues << " voxels with the wrong value");

  // 2. A missing slice is refused, naming the gap.
  DBS_CHECK(WriteSeries(image, patient, root + "/gap"), "vtkDICOMWriter wrote the second series");
  vtksys::Directory listing;
  listing.Load(root + "/gap");
  std::vector<std::string> files;
  for (unsigned long f = 0; f < listing.GetNumberOfFiles(); ++f)
  {
    const std::string name = listing.GetFile(f);
    if (name.size() > 4 && name.substr(name.size() - 4) == ".dcm")
    {
      files.push_back(root + "/gap/" + name);
    }
  }
  std::sort(files.begin(), files.end());
  DBS_CHECK(files.size() == static_cast<std::size_t>(Dims[2]), files.size() << " files written");
  if (files.size() > 3)
  {
    vtksys::SystemTools::RemoveFile(files[2]);
  }
  vtkNew<vtkDBSDICOMSeriesReader> gap;
  vtkNew<dbstest::MessageCollector> gapMessages;
  gapMessages->Watch(gap);
  gap->SetDirectoryName((root + "/gap").c_str());
  gap->Update();
  DBS_CHECK(gapMessages->ErrorContains("1 slice(s) missing"), "the missing slice is named");

  // 3. An empty folder; 4. ScanDepth out of range is refused and kept.
  vtksys::SystemTools::MakeDirectory(root + "/empty");
  vtkNew<vtkDBSDICOMSeriesReader> empty;
  vtkNew<dbstest::MessageCollector> emptyMessages;
  emptyMessages->Watch(empty);
  empty->SetDirectoryName((root + "/empty").c_str());
  empty->Update();
  DBS_CHECK(emptyMessages->ErrorContains("holds no DICOM image series"), "empty folder refused");
  empty->SetScanDepth(65);
  DBS_CHECK(empty->GetScanDepth() == 8 && emptyMessages->ErrorContains("outside [0, 64]"),
    "ScanDepth 65 refused, kept " << empty->GetScanDepth());
  return dbstest::Summary("TestDICOMSeriesReader");
}
