// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsResourceGuard.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

namespace
{
constexpr std::uint64_t Unlimited = std::numeric_limits<std::uint64_t>::max();

// One unsigned number from a file such as memory.max ("max" = unlimited).
bool ReadNumber(const std::string& path, std::uint64_t& value)
{
  std::ifstream in(path);
  std::string word;
  if (!(in >> word))
  {
    return false;
  }
  if (word == "max")
  {
    value = Unlimited;
    return true;
  }
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(word.c_str(), &end, 10);
  if (errno != 0 || end == word.c_str() || *end != '\0')
  {
    return false;
  }
  value = v;
  return true;
}

// The cgroup limit left to this process (Unlimited when there is none).
std::uint64_t CgroupAvailable(std::string& source)
{
  std::ifstream cgroups("/proc/self/cgroup");
  std::string line;
  std::uint64_t best = Unlimited;
  while (std::getline(cgroups, line))
  {
    // "0::/path" (v2) or "N:memory:/path" (v1).
    const auto first = line.find(':');
    const auto second = first == std::string::npos ? first : line.find(':', first + 1);
    if (second == std::string::npos)
    {
      continue;
    }
    const std::string controllers = line.substr(first + 1, second - first - 1);
    const std::string path = line.substr(second + 1);
    std::uint64_t limit = Unlimited, used = 0;
    std::string name;
    if (controllers.empty())
    {
      // v2: the limit of this group and of every group above it.
      // Mounted at /sys/fs/cgroup, or at /sys/fs/cgroup/unified beside v1.
      std::string group = path;
      while (true)
      {
        for (const char* mount : { "/sys/fs/cgroup", "/sys/fs/cgroup/unified" })
        {
          std::uint64_t l;
          if (ReadNumber(mount + group + "/memory.max", l) && l < limit)
          {
            limit = l;
            if (!ReadNumber(mount + group + "/memory.current", used))
            {
              used = 0;
            }
          }
        }
        if (group.empty() || group == "/")
        {
          break;
        }
        const auto slash = group.find_last_of('/');
        group = slash == 0 || slash == std::string::npos ? "" : group.substr(0, slash);
      }
      name = "cgroup memory.max";
    }
    else if (controllers.find("memory") != std::string::npos)
    {
      for (const std::string& root : { "/sys/fs/cgroup/memory" + path, std::string("/sys/fs/cgroup/memory") })
      {
        std::uint64_t l;
        if (ReadNumber(root + "/memory.limit_in_bytes", l) && l < limit)
        {
          limit = l;
          if (!ReadNumber(root + "/memory.usage_in_bytes", used))
          {
            used = 0;
          }
        }
      }
      name = "cgroup memory.limit_in_bytes";
    }
    // v1 reports "no limit" as a huge page-rounded number.
    if (limit < (std::uint64_t(1) << 62))
    {
      const std::uint64_t left = used < limit ? limit - used : 0;
      if (left < best)
      {
        best = left;
        source = name;
      }
    }
  }
  return best;
}
} // namespace

namespace dbs
{
//------------------------------------------------------------------------------
bool CheckedMultiply(std::uint64_t a, std::uint64_t b, std::uint64_t& product)
{
  if (a != 0 && b > Unlimited / a)
  {
    return false;
  }
  product = a * b;
  return true;
}

//------------------------------------------------------------------------------
bool CheckedProduct(const std::uint64_t* factors, int count, std::uint64_t& product)
{
  std::uint64_t p = 1;
  for (int i = 0; i < count; ++i)
  {
    if (!CheckedMultiply(p, factors[i], p))
    {
      return false;
    }
  }
  product = p;
  return true;
}

//------------------------------------------------------------------------------
std::uint64_t AvailableMemory(std::string* source)
{
  std::uint64_t best = Unlimited;
  std::string name = "none";
  struct rlimit limit;
  if (getrlimit(RLIMIT_AS, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
  {
    // What is already mapped counts against RLIMIT_AS: /proc/self/statm, pages.
    std::uint64_t pages = 0;
    std::ifstream statm("/proc/self/statm");
    statm >> pages;
    const std::uint64_t mapped = pages * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
    const std::uint64_t cap = static_cast<std::uint64_t>(limit.rlim_cur);
    best = mapped < cap ? cap - mapped : 0;
    name = "RLIMIT_AS";
  }
  std::string cgroupName;
  const std::uint64_t cgroup = CgroupAvailable(cgroupName);
  if (cgroup < best)
  {
    best = cgroup;
    name = cgroupName;
  }
  if (source)
  {
    *source = name;
  }
  return best;
}

//------------------------------------------------------------------------------
bool CheckAllocation(std::uint64_t bytes, const std::string& what, std::string& error)
{
  std::string source;
  const std::uint64_t available = AvailableMemory(&source);
  if (bytes <= available)
  {
    return true;
  }
  std::ostringstream message;
  message << what << " need " << bytes << " bytes, more than the " << available
          << " bytes this process may still allocate (memory limit: " << source << ")";
  error = message.str();
  return false;
}

//------------------------------------------------------------------------------
bool IsRegularFile(const std::string& path, std::string& error)
{
  struct stat status;
  if (stat(path.c_str(), &status) != 0)
  {
    error = std::string("does not exist (") + std::strerror(errno) + ")";
    return false;
  }
  if (S_ISREG(status.st_mode))
  {
    return true;
  }
  error = S_ISDIR(status.st_mode) ? "is a folder, not a file"
    : S_ISFIFO(status.st_mode)    ? "is a FIFO (named pipe), not a regular file"
    : S_ISSOCK(status.st_mode)    ? "is a socket, not a regular file"
    : (S_ISCHR(status.st_mode) || S_ISBLK(status.st_mode)) ? "is a device, not a regular file"
                                                            : "is not a regular file";
  return false;
}

//------------------------------------------------------------------------------
bool FileLength(const std::string& path, std::uint64_t& length)
{
  struct stat status;
  if (stat(path.c_str(), &status) != 0 || !S_ISREG(status.st_mode) || status.st_size < 0)
  {
    return false;
  }
  length = static_cast<std::uint64_t>(status.st_size);
  return true;
}
} // namespace dbs
