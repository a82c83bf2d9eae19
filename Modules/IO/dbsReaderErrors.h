// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsReaderErrors.h
 * @brief   One error line per failed read. Private to DBS::IO.
 *
 * When an algorithm's RequestInformation or RequestData returns 0, VTK's
 * executive reports "Algorithm ... returned failure for request:" followed by
 * a 10-25 line dump of the pipeline request. The readers have already said
 * what is wrong in one line, so QuietExecutive gives the executive an
 * ErrorEvent observer that consumes that dump. ErrorCollector gathers the
 * messages of a VTK reader used inside ours (vtkNIFTIImageReader,
 * vtkXMLImageDataReader and its XML parser) so that they come out once, as
 * part of our own message, instead of being printed by the inner object.
 */
#ifndef dbsReaderErrors_h
#define dbsReaderErrors_h

#include "vtkCommand.h"

#include <string>
#include <vector>

class vtkAlgorithm;

namespace dbs
{
/// Consumes the executive's "returned failure for request" dump of `algorithm`.
void QuietExecutive(vtkAlgorithm* algorithm);

/// Collects ErrorEvent (and WarningEvent) messages of the objects it observes.
class ErrorCollector : public vtkCommand
{
public:
  static ErrorCollector* New() { return new ErrorCollector; }
  void Execute(vtkObject* caller, unsigned long event, void* data) override;

  /// Observes the errors and warnings of `object` (and quiets its executive
  /// when it is an algorithm).
  void Watch(vtkObject* object);

  /// The sentence of the last error, without VTK's "ERROR: In file, line"
  /// and "Class (0x...): " prefix; "" when there was none.
  std::string LastError() const;

  std::vector<std::string> Errors;
  std::vector<std::string> Warnings;

private:
  ErrorCollector() = default;
};
} // namespace dbs

#endif
