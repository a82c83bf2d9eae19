// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSImageReader / vtkDBSImageWriter: world geometry survives a round trip
// through NIfTI (.nii, .nii.gz) and .vti for rotated and reflected directions;
// NRRD LPS headers come back in RAS; failures say what failed and leave no file.
#include "vtkDBSImageReader.h"
#include "vtkDBSImageWriter.h"
#include "vtkDBSTestUtilities.h"

#include "vtkImageData.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkShortArray.h"

#include <vtksys/Directory.hxx>
#include <vtksys/SystemTools.hxx>

#include <cmath>
#include <fstream>
#include <string>

namespace
{
// A small signed image whose every voxel value is distinct: i + 5j + 35k - 50.
vtkSmartPointer<vtkImageData> MakeImage(const double direction[9])
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  image->SetDimensions(5, 7, 4);
  image->SetSpacing(0.8, 1.1, 3.0);
  image->SetOrigin(-20.5, 13.25, 7.0);
  image->SetDirectionMatrix(direction);
  image->AllocateScalars(VTK_SHORT, 1);
  auto* values = static_cast<short*>(image->GetScalarPointer());
  for (int v = 0; v < 5 * 7 * 4; ++v)
  {
    values[v] = static_cast<short>(v - 50);
  }
  return image;
}

// Both images cover the same voxels in world space with the same values. The
// index order may differ: VTK's NIfTI reader reverses the slices of a file
// whose orientation is a reflection, and adjusts the geometry to match.
void CheckSame(vtkImageData* a, vtkImageData* b, const std::string& what)
{
  DBS_CHECK(a->GetNumberOfPoints() == b->GetNumberOfPoints(), what << ": number of voxels");
  DBS_CHECK(a->GetScalarType() == b->GetScalarType(), what << ": scalar type");
  if (a->GetNumberOfPoints() != b->GetNumberOfPoints())
  {
    return;
  }
  int extent[6], other[6];
  a->GetExtent(extent);
  b->GetExtent(other);
  double worst = 0.0;
  int mismatches = 0;
  for (int k = extent[4]; k <= extent[5]; ++k)
    for (int j = extent[2]; j <= extent[3]; ++j)
      for (int i = extent[0]; i <= extent[1]; ++i)
      {
        double world[3], index[3];
        a->TransformIndexToPhysicalPoint(i, j, k, world);
        b->TransformPhysicalPointToContinuousIndex(world, index);
        int nearest[3];
        for (int c = 0; c < 3; ++c)
        {
          nearest[c] = static_cast<int>(std::lround(index[c]));
          worst = std::max(worst, std::abs(index[c] - nearest[c]));
        }
        if (nearest[0] < other[0] || nearest[0] > other[1] || nearest[1] < other[2] ||
          nearest[1] > other[3] || nearest[2] < other[4] || nearest[2] > other[5] ||
          a->GetScalarComponentAsDouble(i, j, k, 0) !=
            b->GetScalarComponentAsDouble(nearest[0], nearest[1], nearest[2], 0))
        {
          ++mismatches;
        }
      }
  DBS_CHECK(worst < 1e-4, what << ": voxel centres off the other grid by up to " << worst << " voxels");
  DBS_CHECK(mismatches == 0, what << ": " << mismatches << " voxels differ");
}

vtkSmartPointer<vtkImageData> Read(const std::string& path, std::string* source = nullptr)
{
  vtkNew<vtkDBSImageReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  if (source)
  {
    *source = reader->GetOrientationSource();
  }
  auto copy = vtkSmartPointer<vtkImageData>::New();
  copy->DeepCopy(reader->GetOutput());
  return copy;
}

bool NoTemporaryFiles(const std::string& folder)
{
  vtksys::Directory listing;
  listing.Load(folder);
  for (unsigned long f = 0; f < listing.GetNumberOfFiles(); ++f)
  {
    if (std::string(listing.GetFile(f)).rfind(".tmp-", 0) == 0)
    {
      return false;
    }
  }
  return true;
}
} // namespace

int main(int argc, char* argv[])
{
  const std::string folder = std::string(argc > 1 ? argv[1] : ".") + "/TestImageIO";
  vtksys::SystemTools::RemoveADirectory(folder);
  vtksys::SystemTools::MakeDirectory(folder);

  const double c = std::cos(0.5), s = std::sin(0.5);
  const double rotation[9] = { c, -s, 0, s, c, 0, 0, 0, 1 };    // 28.6 deg about z
  const double reflection[9] = { -c, -s, 0, -s, c, 0, 0, 0, 1 }; // determinant -1
  const double identity[9] = { 1, 0, 0, 0, 1, 0, 0, 0, 1 };

  for (const char* extension : { ".nii", ".nii.gz", ".vti" })
  {
    for (const double* direction : { identity, rotation, reflection })
    {
      const std::string name = std::string(direction == identity ? "identity"
          : direction == rotation                                ? "rotation"
                                                                 : "reflection") +
        extension;
      auto image = MakeImage(direction);
      vtkNew<vtkDBSImageWriter> writer;
      writer->SetInputData(image);
      writer->SetFileName((folder + "/" + name).c_str());
      DBS_CHECK(writer->Write() == 1, name << ": write succeeds");
      std::string source;
      auto back = Read(folder + "/" + name, &source);
      CheckSame(image, back, name);
      if (std::string(extension) != ".vti")
      {
        DBS_CHECK(source == "sform", name << ": geometry from the sform (got " << source << ")");
      }
    }
  }
  DBS_CHECK(NoTemporaryFiles(folder), "no temporary files are left behind");

  // The qform alone (PreferQForm) gives the same geometry for a rotation.
  {
    vtkNew<vtkDBSImageReader> reader;
    reader->SetFileName((folder + "/rotation.nii.gz").c_str());
    reader->PreferQFormOn();
    reader->Update();
    DBS_CHECK(std::string(reader->GetOrientationSource()) == "qform", "PreferQForm reads the qform");
    CheckSame(MakeImage(rotation), reader->GetOutput(), "qform");
  }

  // NRRD in LPS with a detached header: directions and origin converted to RAS,
  // data not flipped.
  {
    const std::string header = folder + "/lps.nhdr";
    std::ofstream out(header);
    out << "NRRD0004\ntype: short\ndimension: 3\nspace: left-posterior-superior\n"
           "sizes: 5 7 4\nspace directions: (-0.8,0,0) (0,-1.1,0) (0,0,3)\n"
           "space origin: (20.5,-13.25,7)\nendian: little\nencoding: raw\n"
           "data file: lps.raw\n\n";
    out.close();
    auto image = MakeImage(identity);
    std::ofstream raw(folder + "/lps.raw", std::ios::binary);
    raw.write(static_cast<const char*>(image->GetScalarPointer()), 5 * 7 * 4 * sizeof(short));
    raw.close();
    std::string source;
    auto back = Read(header, &source);
    DBS_CHECK(source == "nrrd space directions", "NRRD geometry source (got " << source << ")");
    CheckSame(image, back, "nrrd lps");
  }

  // Failures name the file and the problem, and write nothing.
  {
    vtkNew<vtkDBSImageReader> reader;
    vtkNew<dbstest::MessageCollector> messages;
    messages->Watch(reader);
    reader->SetFileName((folder + "/missing.nii.gz").c_str());
    reader->Update();
    DBS_CHECK(messages->ErrorContains("missing.nii.gz") && messages->ErrorContains("does not exist"),
      "missing file error names the file");

    const std::string text = folder + "/notes.txt";
    std::ofstream(text) << "not an image";
    vtkNew<vtkDBSImageReader> wrongFormat;
    vtkNew<dbstest::MessageCollector> formatMessages;
    formatMessages->Watch(wrongFormat);
    wrongFormat->SetFileName(text.c_str());
    wrongFormat->Update();
    DBS_CHECK(formatMessages->ErrorContains("unknown image format"), "unknown format error");

    const std::string corrupt = folder + "/corrupt.nii";
    std::ofstream(corrupt) << "garbage that is no NIfTI header";
    vtkNew<vtkDBSImageReader> corruptReader;
    vtkNew<dbstest::MessageCollector> corruptMessages;
    corruptMessages->Watch(corruptReader);
    corruptReader->SetFileName(corrupt.c_str());
    corruptReader->Update();
    DBS_CHECK(corruptMessages->ErrorContains("not a readable NIfTI"), "corrupt NIfTI error");

    vtkNew<vtkDBSImageWriter> writer;
    vtkNew<dbstest::MessageCollector> writeMessages;
    writeMessages->Watch(writer);
    writer->SetInputData(MakeImage(identity));
    const std::string nowhere = folder + "/no/such/folder/out.nii.gz";
    writer->SetFileName(nowhere.c_str());
    DBS_CHECK(writer->Write() == 0, "writing into a missing folder fails");
    DBS_CHECK(writeMessages->ErrorContains("does not exist"), "write error names the folder");
    writer->SetFileName((folder + "/out.mha").c_str());
    DBS_CHECK(writer->Write() == 0, "an unsupported extension fails");
    DBS_CHECK(!vtksys::SystemTools::FileExists(folder + "/out.mha"), "nothing written for .mha");
  }
  return dbstest::Summary("TestImageIO");
}
