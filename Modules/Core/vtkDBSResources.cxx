// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSResources.h"

#include "vtkObjectFactory.h"

#include <vtksys/SystemTools.hxx>

#include <cstdlib>
#include <mutex>

#include <dlfcn.h>

vtkStandardNewMacro(vtkDBSResources);

namespace
{
std::mutex& Lock()
{
  static std::mutex lock;
  return lock;
}

std::string& Override()
{
  static std::string directory;
  return directory;
}

std::string& LastError()
{
  static std::string message;
  return message;
}

// Any function of this library: dladdr() maps its address to the library file.
void LibraryAnchor() {}
}

void vtkDBSResources::SetDirectory(const std::string& directory)
{
  std::lock_guard<std::mutex> guard(Lock());
  Override() = directory;
}

std::string vtkDBSResources::GetLibraryRelativeDirectory()
{
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&LibraryAnchor), &info) == 0 || !info.dli_fname)
  {
    return std::string();
  }
  const std::string library = vtksys::SystemTools::GetRealPath(info.dli_fname);
  const std::string folder = vtksys::SystemTools::GetFilenamePath(library);
  return vtksys::SystemTools::CollapseFullPath(DBSPLAN_RESOURCES_FROM_LIBDIR, folder);
}

std::string vtkDBSResources::GetDirectory()
{
  std::string overridden;
  {
    std::lock_guard<std::mutex> guard(Lock());
    overridden = Override();
  }
  std::string candidate;
  std::string origin;
  if (!overridden.empty())
  {
    candidate = overridden;
    origin = "vtkDBSResources::SetDirectory";
  }
  else if (const char* environment = std::getenv("DBSPLAN_RESOURCE_DIR"); environment && *environment)
  {
    candidate = environment;
    origin = "$DBSPLAN_RESOURCE_DIR";
  }
  else
  {
    candidate = GetLibraryRelativeDirectory();
    origin = "the folder beside the vtkDBSCore library";
  }
  std::string error;
  if (candidate.empty())
  {
    error = "cannot locate the vtkDBSCore library to find the resources; set DBSPLAN_RESOURCE_DIR";
  }
  else if (!vtksys::SystemTools::FileIsDirectory(candidate))
  {
    error = "resource folder '" + candidate + "' (" + origin +
      ") does not exist; set DBSPLAN_RESOURCE_DIR to the installed share/dbsplan/Resources";
  }
  {
    std::lock_guard<std::mutex> guard(Lock());
    LastError() = error;
  }
  return candidate;
}

std::string vtkDBSResources::GetPath(const std::string& relative)
{
  return GetDirectory() + "/" + relative;
}

std::string vtkDBSResources::GetErrorMessage()
{
  std::lock_guard<std::mutex> guard(Lock());
  return LastError();
}

void vtkDBSResources::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Directory: " << GetDirectory() << "\n";
  os << indent << "LibraryRelativeDirectory: " << GetLibraryRelativeDirectory() << "\n";
}
