// DBSPlan — BSD 3-Clause licence, see LICENSE.
// libFuzzer target: vtkDBSMeditReader on a .mesh file (issue 18). A read may
// fail; it may not crash, overflow, leak or hang.
#include "dbsFuzzFile.h"
#include "vtkDBSMeditReader.h"
#include "vtkNew.h"
#include "vtkUnstructuredGrid.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  const std::string path = dbsfuzz::WriteInput(data, size, ".mesh");
  vtkNew<vtkDBSMeditReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  if (vtkUnstructuredGrid* grid = reader->GetOutput())
  {
    double bounds[6];
    grid->GetBounds(bounds);
  }
  return 0;
}
