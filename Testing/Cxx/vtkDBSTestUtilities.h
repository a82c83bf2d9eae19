// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Small helpers shared by the C++ tests: a checking macro that reports the
// line and keeps going, and an observer that collects VTK error messages.
#ifndef vtkDBSTestUtilities_h
#define vtkDBSTestUtilities_h

#include "vtkCommand.h"
#include "vtkObject.h"

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

namespace dbstest
{
inline int& Failures()
{
  static int failures = 0;
  return failures;
}
} // namespace dbstest

#define DBS_CHECK(condition, message)                                                              \
  do                                                                                               \
  {                                                                                                \
    if (!(condition))                                                                              \
    {                                                                                              \
      std::cerr << __FILE__ << ":" << __LINE__ << ": check failed: " #condition " — " << message   \
                << std::endl;                                                                      \
      ++dbstest::Failures();                                                                       \
    }                                                                                              \
  } while (false)

#define DBS_CHECK_NEAR(a, b, tolerance, message)                                                   \
  DBS_CHECK(std::abs((a) - (b)) <= (tolerance),                                                    \
    message << " (" << (a) << " vs " << (b) << ", tolerance " << (tolerance) << ")")

namespace dbstest
{
/// Collects the messages of ErrorEvent and WarningEvent, so tests can assert
/// that a failure said the right thing (and keep the test log quiet).
class MessageCollector : public vtkCommand
{
public:
  static MessageCollector* New() { return new MessageCollector; }
  void Execute(vtkObject*, unsigned long event, void* data) override
  {
    const std::string text = data ? static_cast<const char*>(data) : "";
    (event == vtkCommand::ErrorEvent ? this->Errors : this->Warnings).push_back(text);
  }
  void Watch(vtkObject* object)
  {
    object->AddObserver(vtkCommand::ErrorEvent, this);
    object->AddObserver(vtkCommand::WarningEvent, this);
  }
  bool ErrorContains(const std::string& part) const
  {
    for (const auto& e : this->Errors)
    {
      if (e.find(part) != std::string::npos)
      {
        return true;
      }
    }
    return false;
  }
  std::vector<std::string> Errors;
  std::vector<std::string> Warnings;
};

inline int Summary(const char* name)
{
  if (Failures() == 0)
  {
    std::cout << name << ": all checks passed" << std::endl;
    return 0;
  }
  std::cerr << name << ": " << Failures() << " check(s) failed" << std::endl;
  return 1;
}
} // namespace dbstest

#endif
