// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "dbsReaderErrors.h"

#include "vtkAlgorithm.h"
#include "vtkCallbackCommand.h"
#include "vtkExecutive.h"
#include "vtkNew.h"

namespace dbs
{
//------------------------------------------------------------------------------
void QuietExecutive(vtkAlgorithm* algorithm)
{
  // A command without a callback: observing the event is enough for
  // vtkErrorMacro not to print it.
  vtkNew<vtkCallbackCommand> consume;
  algorithm->GetExecutive()->AddObserver(vtkCommand::ErrorEvent, consume);
}

//------------------------------------------------------------------------------
void ErrorCollector::Execute(vtkObject*, unsigned long event, void* data)
{
  const std::string message = data ? static_cast<const char*>(data) : "";
  (event == vtkCommand::ErrorEvent ? this->Errors : this->Warnings).push_back(message);
}

//------------------------------------------------------------------------------
void ErrorCollector::Watch(vtkObject* object)
{
  object->AddObserver(vtkCommand::ErrorEvent, this);
  object->AddObserver(vtkCommand::WarningEvent, this);
  if (vtkAlgorithm* algorithm = vtkAlgorithm::SafeDownCast(object))
  {
    QuietExecutive(algorithm);
  }
}

//------------------------------------------------------------------------------
std::string ErrorCollector::LastError() const
{
  if (this->Errors.empty())
  {
    return "";
  }
  std::string text = this->Errors.back();
  const auto prefix = text.find("): ");
  if (prefix != std::string::npos)
  {
    text = text.substr(prefix + 3);
  }
  // One line: newlines inside the message become spaces.
  for (char& c : text)
  {
    if (c == '\n' || c == '\r')
    {
      c = ' ';
    }
  }
  const auto last = text.find_last_not_of(" .");
  return last == std::string::npos ? "" : text.substr(0, last + 1);
}
} // namespace dbs
