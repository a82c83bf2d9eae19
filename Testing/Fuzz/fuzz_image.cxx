// DBSPlan — BSD 3-Clause licence, see LICENSE.
// libFuzzer target: vtkDBSImageReader on a file of the extension
// DBS_FUZZ_EXTENSION (".nii", ".nrrd", ".vti": one executable each,
// CMakeLists.txt) (issue 18). A read may fail (it must, for most inputs); it
// may not crash, overflow, leak or hang.
#include "dbsFuzzFile.h"
#include "vtkDBSImageReader.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkDataArray.h"
#include "vtkPointData.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  const std::string path = dbsfuzz::WriteInput(data, size, DBS_FUZZ_EXTENSION);
  vtkNew<vtkDBSImageReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  // Touch what a caller would: the header's geometry and the voxels.
  vtkImageData* image = reader->GetOutput();
  double range[2];
  if (image && image->GetPointData() && image->GetPointData()->GetScalars())
  {
    image->GetPointData()->GetScalars()->GetRange(range);
  }
  return 0;
}
