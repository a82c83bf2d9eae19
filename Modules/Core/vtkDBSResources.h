// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSResources
 * @brief   Where DBSPlan's resource files are (electrode catalogue,
 *          conductivity tables, presets, cases): one rule for C++ hosts and
 *          for the Python package.
 *
 * GetDirectory() is, in order of precedence:
 * 1. SetDirectory() (a host that ships the resources elsewhere);
 * 2. the environment variable DBSPLAN_RESOURCE_DIR;
 * 3. the folder found relative to the loaded vtkDBSCore library: the
 *    installed layout `<prefix>/<libdir>/../<datadir>/dbsplan/Resources`
 *    (the relative path is fixed at configure time from the install
 *    directories), which the build tree mirrors (`build/share/dbsplan/
 *    Resources` links to the source Resources), so a build tree, an installed
 *    prefix and a relocated copy of that prefix all find their own files
 *    without any path into the source checkout compiled in.
 *
 * When none of them names an existing folder, GetDirectory() returns the
 * candidate of rule 3 anyway and GetErrorMessage() says what was looked for;
 * readers of a resource (vtkDBSElectrodeModel::Load) then fail with a message
 * naming the folder.
 *
 * @warning Rule 3 uses dladdr(), available on Linux and macOS.
 */

#ifndef vtkDBSResources_h
#define vtkDBSResources_h

#include "vtkDBSCoreModule.h" // For export macro
#include "vtkObject.h"

#include <string> // For std::string

class VTKDBSCORE_EXPORT vtkDBSResources : public vtkObject
{
public:
  static vtkDBSResources* New();
  vtkTypeMacro(vtkDBSResources, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The Resources folder (see the class description). An empty string
  /// restores the default rules.
  static void SetDirectory(const std::string& directory);
  static std::string GetDirectory();
  ///@}

  /// `GetDirectory() + "/" + relative`, e.g. GetPath("Electrodes").
  static std::string GetPath(const std::string& relative);

  /// The folder rule 3 derives from the loaded library ("" when the library
  /// cannot be located).
  static std::string GetLibraryRelativeDirectory();

  /// Why the last GetDirectory() found no existing folder ("" when it did).
  static std::string GetErrorMessage();

protected:
  vtkDBSResources() = default;
  ~vtkDBSResources() override = default;

private:
  vtkDBSResources(const vtkDBSResources&) = delete;
  void operator=(const vtkDBSResources&) = delete;
};

#endif
