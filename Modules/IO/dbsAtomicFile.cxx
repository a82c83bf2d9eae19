// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsAtomicFile.h"

#include <vtksys/SystemTools.hxx>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>

#include <unistd.h>

namespace dbs
{

AtomicFile::AtomicFile(const std::string& target)
  : Target(target)
{
  this->Folder = vtksys::SystemTools::GetFilenamePath(target);
  if (this->Folder.empty())
  {
    this->Folder = ".";
  }
  // Process id and a random number: two writers of the same target (two
  // processes, or two threads of one) never share a temporary file.
  std::random_device random;
  std::ostringstream name;
  name << this->Folder << "/.tmp-" << getpid() << "-" << std::hex << random() << "-"
       << vtksys::SystemTools::GetFilenameName(target);
  this->Temporary = name.str();
}

AtomicFile::~AtomicFile()
{
  if (!this->Committed)
  {
    this->Discard();
  }
}

bool AtomicFile::FolderExists() const
{
  return vtksys::SystemTools::FileIsDirectory(this->Folder);
}

bool AtomicFile::Commit(std::string* error)
{
  if (!vtksys::SystemTools::FileExists(this->Temporary))
  {
    if (error)
    {
      *error = "nothing was written to '" + this->Temporary + "'";
    }
    return false;
  }
  if (std::rename(this->Temporary.c_str(), this->Target.c_str()) != 0)
  {
    const std::string reason = std::strerror(errno);
    this->Discard();
    if (error)
    {
      *error = "cannot move the written file onto '" + this->Target + "': " + reason;
    }
    return false;
  }
  this->Committed = true;
  return true;
}

void AtomicFile::Discard()
{
  std::remove(this->Temporary.c_str());
}

} // namespace dbs
