// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file  dbsFuzzFile.h
 * @brief What every reader fuzz target shares: the fuzzer's bytes as a file
 *        with the reader's suffix (the readers take file names), read once.
 *
 * The file lives in a private folder of this process under $TMPDIR (each
 * libFuzzer worker is its own process). VTK's own messages are silenced: a
 * malformed input is expected to fail with an error, and only a crash, a
 * sanitizer report, a leak or a hang (libFuzzer's -timeout) is a finding.
 */
#ifndef dbsFuzzFile_h
#define dbsFuzzFile_h

#include "vtkObject.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

namespace dbsfuzz
{
/// Writes `data` to <private folder>/input<suffix> and returns that path.
inline std::string WriteInput(const std::uint8_t* data, std::size_t size, const char* suffix)
{
  static std::string folder;
  if (folder.empty())
  {
    vtkObject::GlobalWarningDisplayOff();
    const char* tmp = std::getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/dbsfuzz-XXXXXX";
    if (!mkdtemp(&pattern[0]))
    {
      std::perror("mkdtemp");
      std::abort();
    }
    folder = pattern;
  }
  const std::string path = folder + "/input" + suffix;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || (size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0)
  {
    std::perror("write fuzz input");
    std::abort();
  }
  return path;
}
} // namespace dbsfuzz

#endif
