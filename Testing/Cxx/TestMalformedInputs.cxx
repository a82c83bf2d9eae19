// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Malformed inputs (issue 18) read by the C++ readers, each in a forked child
// with a 60 s alarm and a 4 GiB address-space limit, so that a crash, an abort
// or a hang is a failed check and not a dead test: every read must fail with
// an error naming the field, exit normally, and never crash. The Python test
// test_malformed_inputs.py holds the full list through `dbsplan info`; this
// one runs without Python (and so under a sanitizer build).
#include "vtkDBSImageReader.h"
#include "vtkDBSMeditReader.h"
#include "vtkDBSTestUtilities.h"

#include "vtkNew.h"

#include <vtksys/SystemTools.hxx>

#include <array>
#include <cstdint>
#include <iterator>
#include <limits>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>


#if defined(__SANITIZE_ADDRESS__)
#define DBS_ADDRESS_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DBS_ADDRESS_SANITIZER 1
#endif
#endif
#ifndef DBS_ADDRESS_SANITIZER
#define DBS_ADDRESS_SANITIZER 0
#endif
namespace
{
std::string Folder;

void Write(const std::string& name, const std::string& bytes)
{
  std::ofstream(Folder + "/" + name, std::ios::binary) << bytes;
}

template <class T>
void Put(std::string& b, std::size_t offset, T value)
{
  std::memcpy(&b[offset], &value, sizeof(T));
}

// A little-endian NIfTI-1 file of float voxels, 4^3 by default.
std::string Nifti1(short datatype, short bitpix, std::array<short, 4> dim, float pixdim1, float sformOffset,
  std::size_t dataBytes)
{
  std::string b(352, '\0');
  Put<std::int32_t>(b, 0, 348);
  for (int i = 0; i < 4; ++i)
  {
    Put<std::int16_t>(b, 40 + 2 * i, dim[i]);
  }
  for (int i = 4; i < 8; ++i)
  {
    Put<std::int16_t>(b, 40 + 2 * i, 1);
  }
  Put<std::int16_t>(b, 70, datatype);
  Put<std::int16_t>(b, 72, bitpix);
  const float pixdim[8] = { 1, pixdim1, 1, 1, 0, 0, 0, 0 };
  for (int i = 0; i < 8; ++i)
  {
    Put<float>(b, 76 + 4 * i, pixdim[i]);
  }
  Put<float>(b, 108, 352.0f);
  Put<float>(b, 112, 1.0f);
  Put<std::int16_t>(b, 254, 1); // sform_code
  const float srow[12] = { 1, 0, 0, sformOffset, 0, 1, 0, 0, 0, 0, 1, 0 };
  for (int i = 0; i < 12; ++i)
  {
    Put<float>(b, 280 + 4 * i, srow[i]);
  }
  std::memcpy(&b[344], "n+1\0", 4);
  return b + std::string(dataBytes, '\0');
}

// Reads `name` in a forked child; true when the child exited normally with a
// failed read whose error holds `expected`.
bool RefusedInChild(const std::string& name, const std::string& expected, bool medit = false)
{
  const std::string path = Folder + "/" + name;
  const std::string report = path + ".error";
  std::fflush(nullptr);
  const pid_t child = fork();
  if (child == 0)
  {
    alarm(60);
#if !DBS_ADDRESS_SANITIZER
    // AddressSanitizer reserves terabytes of address space for its shadow
    // memory, so RLIMIT_AS cannot be set under it; its allocator limit
    // (ASAN_OPTIONS max_allocation_size_mb, set by the sanitized runs) does
    // the same job there.
    struct rlimit limit = { 4ull << 30, 4ull << 30 };
    setrlimit(RLIMIT_AS, &limit);
#endif
    vtkNew<dbstest::MessageCollector> errors;
    if (medit)
    {
      vtkNew<vtkDBSMeditReader> reader;
      errors->Watch(reader);
      reader->SetFileName(path.c_str());
      reader->Update();
    }
    else
    {
      vtkNew<vtkDBSImageReader> reader;
      errors->Watch(reader);
      reader->SetFileName(path.c_str());
      reader->Update();
    }
    std::ofstream(report) << (errors->Errors.empty() ? "" : errors->Errors.back());
    _exit(errors->Errors.empty() ? 0 : 2);
  }
  int status = 0;
  waitpid(child, &status, 0);
  if (!WIFEXITED(status))
  {
    std::cerr << name << ": killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : -1)
              << std::endl;
    return false;
  }
  std::ifstream in(report);
  const std::string message((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (WEXITSTATUS(status) != 2 || message.find(expected) == std::string::npos)
  {
    std::cerr << name << ": exit " << WEXITSTATUS(status) << ", error '" << message << "', expected '"
              << expected << "'" << std::endl;
    return false;
  }
  return true;
}
} // namespace

int TestMalformedInputs(int argc, char* argv[])
{
  Folder = (argc > 1 ? std::string(argv[1]) : std::string(".")) + "/TestMalformedInputs";
  vtksys::SystemTools::RemoveADirectory(Folder);
  vtksys::SystemTools::MakeDirectory(Folder);
  const float inf = std::numeric_limits<float>::infinity();

  // Item 1: an unknown datatype segfaulted in vtkNIFTIImageReader.
  Write("datatype.nii", Nifti1(9999, 32, { 3, 4, 4, 4 }, 1, 0, 256));
  DBS_CHECK(RefusedInChild("datatype.nii", "datatype 9999"), "unknown datatype");
  // Item 2: sizes far beyond the file aborted with bad_alloc.
  Write("huge.nii", Nifti1(16, 32, { 3, 4096, 4096, 4096 }, 1, 0, 600));
  DBS_CHECK(RefusedInChild("huge.nii", "the file holds 952"), "4096^3 in 1 KB");
  Write("huge.vti", "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\">\n"
                    "<ImageData WholeExtent=\"0 99999 0 99999 0 99999\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n"
                    "<Piece Extent=\"0 99999 0 99999 0 99999\"><PointData Scalars=\"s\">\n"
                    "<DataArray type=\"Float32\" Name=\"s\" format=\"ascii\">0 1</DataArray>\n"
                    "</PointData></Piece></ImageData></VTKFile>\n");
  DBS_CHECK(RefusedInChild("huge.vti", "WholeExtent 0 99999"), "VTI extent");
  // Items 14, 17: pixdim 0, an infinite sform offset, dim[1] = 0.
  Write("pixdim.nii", Nifti1(16, 32, { 3, 4, 4, 4 }, 0, 0, 256));
  DBS_CHECK(RefusedInChild("pixdim.nii", "pixdim[1] is 0"), "pixdim 0");
  Write("sform.nii", Nifti1(16, 32, { 3, 4, 4, 4 }, 1, inf, 256));
  DBS_CHECK(RefusedInChild("sform.nii", "srow_x[3] is inf"), "sform offset inf");
  Write("dim.nii", Nifti1(16, 32, { 3, 0, 4, 4 }, 1, 0, 256));
  DBS_CHECK(RefusedInChild("dim.nii", "dim[1] is 0"), "dim[1] 0");

  // Items 3, 9, 12: NRRD.
  const std::string head = "NRRD0004\ntype: uchar\nencoding: raw\n";
  Write("stod.nrrd", head + "dimension: 3\nsizes: 2 2 2\nspacings: abc 1 1\n\n" + std::string(8, '\0'));
  DBS_CHECK(RefusedInChild("stod.nrrd", "'abc' is not a finite number"), "spacings abc");
  Write("range.nrrd", head + "dimension: 3\nsizes: 2 2 2\nspacings: 1e400 1 1\n\n" + std::string(8, '\0'));
  DBS_CHECK(RefusedInChild("range.nrrd", "'1e400'"), "spacings 1e400");
  Write("negative.nrrd", head + "dimension: 4\nsizes: -3 8 8 8\n\n" + std::string(8, '\0'));
  DBS_CHECK(RefusedInChild("negative.nrrd", "-3 components"), "sizes -3");
  Write("zero.nrrd", head + "dimension: 4\nsizes: 0 8 8 8\n\n" + std::string(512, '\0'));
  DBS_CHECK(RefusedInChild("zero.nrrd", "0 components"), "sizes 0");
  Write("big.nrrd", head + "dimension: 3\nsizes: 4096 4096 4096\n\n" + std::string(8, '\0'));
  DBS_CHECK(RefusedInChild("big.nrrd", "need 68719476736 bytes"), "sizes 4096^3");
  Write("wrap.nrrd", head + "dimension: 3\nsizes: 1073741824 1073741824 1073741824\n\n");
  DBS_CHECK(RefusedInChild("wrap.nrrd", "overflow"), "sizes wrapping to 0 bytes");
  Write("escape.nhdr", head + "dimension: 3\nsizes: 2 2 2\ndata file: ../escape.raw\n\n");
  DBS_CHECK(RefusedInChild("escape.nhdr", "leaves the header's folder"), "data file ..");
  Write("absolute.nhdr", head + "dimension: 3\nsizes: 2 2 2\ndata file: /etc/passwd\n\n");
  DBS_CHECK(RefusedInChild("absolute.nhdr", "is an absolute path"), "data file /etc/passwd");

  // Item 17: a FIFO used to block for ever.
  mkfifo((Folder + "/pipe.nii").c_str(), 0600);
  DBS_CHECK(RefusedInChild("pipe.nii", "FIFO"), "FIFO input");

  // Items 4, 15: Medit.
  const std::string medit = "MeshVersionFormatted 2\nDimension 3\n";
  Write("formfeed.mesh", medit + "Vertices\n\f4\n");
  DBS_CHECK(RefusedInChild("formfeed.mesh", "ends early", true), "form feed");
  Write("overflow.mesh", medit + "Vertices 6148914691236517206\n0 0 0 1\n");
  DBS_CHECK(RefusedInChild("overflow.mesh", "6148914691236517206", true), "3 * count overflow");
  Write("label.mesh", medit + "Vertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n1 2 3 4 1\n"
                              "# label 1000000000000 x\nEnd\n");
  DBS_CHECK(RefusedInChild("label.mesh", "[0, 65535]", true), "huge label");
  Write("empty.mesh", medit);
  DBS_CHECK(RefusedInChild("empty.mesh", "no tetrahedra", true), "cut after the header");
  Write("index.mesh", medit + "Vertices\n4\n0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\nTetrahedra\n1\n"
                              "1 2 3 4 99999999999\nEnd\n");
  DBS_CHECK(RefusedInChild("index.mesh", "reference 99999999999", true), "reference beyond 32 bits");

  if (dbstest::Failures() == 0)
  {
    std::cout << "TestMalformedInputs: all checks passed" << std::endl;
  }
  return dbstest::Failures() == 0 ? 0 : 1;
}

int main(int argc, char* argv[])
{
  return TestMalformedInputs(argc, argv);
}
