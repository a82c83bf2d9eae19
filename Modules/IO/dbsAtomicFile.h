// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   dbs::AtomicFile
 * @brief   Writes a file so that readers see either the old file or the
 *          complete new one, never a half-written one.
 *
 * The content is written to a hidden temporary file in the target's own
 * folder (so the final rename is atomic on POSIX file systems), whose name
 * ends with the target's name (writers that pick a format or a compression
 * from the extension, as the NIfTI and PNG writers do, keep working).
 * Commit() renames it onto the target; an AtomicFile destroyed without a
 * successful Commit() removes its temporary file, so a failed or interrupted
 * write leaves nothing behind but what was there before.
 *
 * The one place for this rule in the C++ code: vtkDBSImageWriter,
 * vtkDBSMeditWriter and vtkDBSQuadView::WritePNG write through it (the Python
 * side has dbsplan's own helper for the files it writes itself).
 *
 * A plain C++ helper, not wrapped for Python.
 */
#ifndef dbsAtomicFile_h
#define dbsAtomicFile_h

#include "vtkDBSIOModule.h" // For export macro

#include <string>

namespace dbs
{

class VTKDBSIO_EXPORT AtomicFile
{
public:
  /// Prepares a temporary path beside `target`; nothing is created yet.
  explicit AtomicFile(const std::string& target);
  /// Removes the temporary file unless Commit() succeeded.
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// The file's final path, as given.
  const std::string& GetTarget() const { return this->Target; }
  /// Where to write the content: `<folder>/.tmp-<pid>-<random>-<name>`.
  const std::string& GetTemporaryPath() const { return this->Temporary; }
  /// The target's folder ("." for a bare name).
  const std::string& GetFolder() const { return this->Folder; }
  /// Whether the target's folder exists (writing cannot succeed otherwise).
  bool FolderExists() const;

  /// Renames the temporary file onto the target. False (and the temporary
  /// file removed) when the temporary file does not exist or the rename
  /// fails; `error`, when given, then says why in one line.
  bool Commit(std::string* error = nullptr);
  /// Removes the temporary file now (a failed write).
  void Discard();

private:
  std::string Target;
  std::string Folder;
  std::string Temporary;
  bool Committed = false;
};

} // namespace dbs

#endif
