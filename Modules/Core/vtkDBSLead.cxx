// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLead.h"

#include "vtkDBSElectrodeModel.h"
#include "vtkCallbackCommand.h"
#include "vtkCommand.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <sstream>

vtkStandardNewMacro(vtkDBSLead);

namespace
{
// Amplitude limits of the case-file schema (dbsplan/case.py AMPLITUDE_LIMITS).
constexpr double MaximumVolts = 25.0;
constexpr double MaximumMilliAmperes = 25.5;
// Closer than this to the y axis (sin of the angle), the reference direction
// is taken from +z, so e1 never comes from a near-zero projection.
constexpr double ReferenceTolerance = 1e-3;

glm::dvec3 Vec(const double v[3])
{
  return glm::dvec3(v[0], v[1], v[2]);
}

struct Frame
{
  glm::dvec3 Axis;
  glm::dvec3 E1;
  glm::dvec3 E2;
};

Frame MakeFrame(const double target[3], const double entry[3], double rotationDegrees)
{
  Frame f;
  const glm::dvec3 d = Vec(entry) - Vec(target);
  const double length = glm::length(d);
  f.Axis = length > 0.0 ? d / length : glm::dvec3(0.0, 0.0, 1.0);
  glm::dvec3 up(0.0, 1.0, 0.0);
  if (glm::length(glm::cross(up, f.Axis)) < ReferenceTolerance)
  {
    up = glm::dvec3(0.0, 0.0, 1.0);
  }
  const glm::dvec3 e1 = glm::normalize(up - glm::dot(up, f.Axis) * f.Axis);
  const glm::dquat turn = glm::angleAxis(glm::radians(rotationDegrees), f.Axis);
  f.E1 = glm::normalize(turn * e1);
  f.E2 = glm::cross(f.Axis, f.E1);
  return f;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSLead::vtkDBSLead() = default;
vtkDBSLead::~vtkDBSLead() = default;

void vtkDBSLead::SetName(const char* name)
{
  const std::string value = name ? name : "";
  if (value != this->Name)
  {
    this->Name = value;
    this->Modified();
  }
}

//------------------------------------------------------------------------------
void vtkDBSLead::SetModel(vtkDBSElectrodeModel* model)
{
  if (this->Model == model)
  {
    return;
  }
  this->Model = model;
  this->Contacts.assign(model ? model->GetNumberOfContacts() : 0, ContactSetting());
  this->Modified();
}

bool vtkDBSLead::SetModelName(const std::string& name)
{
  vtkNew<vtkDBSElectrodeModel> model;
  // The model's own error lists the known names; it is re-reported under the
  // lead's name, so the model's copy is silenced by an observer.
  vtkNew<vtkCallbackCommand> silence;
  model->AddObserver(vtkCommand::ErrorEvent, silence);
  if (!model->Load(name))
  {
    vtkErrorMacro("lead '" << this->Name << "': " << model->GetErrorMessage());
    return false;
  }
  this->SetModel(model);
  return true;
}

int vtkDBSLead::GetNumberOfContacts() const
{
  return static_cast<int>(this->Contacts.size());
}

bool vtkDBSLead::SetContact(int k, int state, double amplitude, int unit)
{
  const char* name = this->Name.c_str();
  if (k < 0 || k >= this->GetNumberOfContacts())
  {
    vtkErrorMacro("lead '" << name << "': contact index " << k << " is out of range [0, "
                           << this->GetNumberOfContacts() - 1 << "]"
                           << (this->Model ? std::string(" for model '") + this->Model->GetName() + "'"
                                           : std::string(" (no model)")));
    return false;
  }
  if (state != Off && state != Cathode && state != Anode)
  {
    vtkErrorMacro("lead '" << name << "': contact " << k << ": state " << state
                           << " is not Off (0), Cathode (1) or Anode (2)");
    return false;
  }
  if (unit != Volt && unit != MilliAmpere)
  {
    vtkErrorMacro("lead '" << name << "': contact " << k << ": unit " << unit
                           << " is not Volt (0) or MilliAmpere (1)");
    return false;
  }
  const double limit = unit == Volt ? MaximumVolts : MaximumMilliAmperes;
  if (state != Off && !(std::abs(amplitude) <= limit))
  {
    vtkErrorMacro("lead '" << name << "': contact " << k << ": amplitude " << amplitude
                           << (unit == Volt ? " V" : " mA") << " is out of range [" << -limit
                           << ", " << limit << "]");
    return false;
  }
  ContactSetting& c = this->Contacts[k];
  c.State = state;
  c.Amplitude = state == Off ? 0.0 : amplitude;
  c.Unit = unit;
  this->Modified();
  return true;
}

int vtkDBSLead::GetContactState(int k) const
{
  return k >= 0 && k < this->GetNumberOfContacts() ? this->Contacts[k].State : Off;
}

double vtkDBSLead::GetContactAmplitude(int k) const
{
  return k >= 0 && k < this->GetNumberOfContacts() ? this->Contacts[k].Amplitude : 0.0;
}

int vtkDBSLead::GetContactUnit(int k) const
{
  return k >= 0 && k < this->GetNumberOfContacts() ? this->Contacts[k].Unit : Volt;
}

//------------------------------------------------------------------------------
bool vtkDBSLead::Validate()
{
  std::ostringstream problem;
  const double* t = this->Target;
  const double* e = this->Entry;
  const bool finite = std::isfinite(t[0]) && std::isfinite(t[1]) && std::isfinite(t[2]) &&
    std::isfinite(e[0]) && std::isfinite(e[1]) && std::isfinite(e[2]);
  if (!this->Model || !this->Model->IsLoaded())
  {
    problem << "has no electrode model";
  }
  else if (!finite)
  {
    problem << "coordinates must be finite, got target (" << t[0] << ", " << t[1] << ", " << t[2]
            << ") and entry (" << e[0] << ", " << e[1] << ", " << e[2] << ")";
  }
  else if (this->GetLength() == 0.0)
  {
    problem << "entry equals target (" << t[0] << ", " << t[1] << ", " << t[2] << ")";
  }
  else if (this->GetLength() < this->Model->GetActiveLength())
  {
    problem << "entry is " << this->GetLength() << " mm from the target; it must be at least the "
            << "active length of the " << this->Model->GetName() << " ("
            << this->Model->GetActiveLength() << " mm) away";
  }
  this->ValidationMessage = problem.str();
  if (!this->ValidationMessage.empty())
  {
    this->ValidationMessage =
      "lead '" + this->Name + "': " + this->ValidationMessage;
    vtkErrorMacro(<< this->ValidationMessage);
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
void vtkDBSLead::GetAxis(double axis[3]) const
{
  const Frame f = MakeFrame(this->Target, this->Entry, this->Rotation);
  axis[0] = f.Axis.x;
  axis[1] = f.Axis.y;
  axis[2] = f.Axis.z;
}

double vtkDBSLead::GetLength() const
{
  return glm::length(Vec(this->Entry) - Vec(this->Target));
}

void vtkDBSLead::GetReferenceDirection(double e1[3]) const
{
  const Frame f = MakeFrame(this->Target, this->Entry, this->Rotation);
  e1[0] = f.E1.x;
  e1[1] = f.E1.y;
  e1[2] = f.E1.z;
}

void vtkDBSLead::GetSecondDirection(double e2[3]) const
{
  const Frame f = MakeFrame(this->Target, this->Entry, this->Rotation);
  e2[0] = f.E2.x;
  e2[1] = f.E2.y;
  e2[2] = f.E2.z;
}

void vtkDBSLead::WorldToLead(const double point[3], double lead[3]) const
{
  const Frame f = MakeFrame(this->Target, this->Entry, this->Rotation);
  const glm::dvec3 d = Vec(point) - Vec(this->Target);
  const double s = glm::dot(d, f.Axis);
  const double x = glm::dot(d, f.E1);
  const double y = glm::dot(d, f.E2);
  lead[0] = s;
  lead[1] = std::sqrt(x * x + y * y);
  double angle = glm::degrees(std::atan2(y, x));
  lead[2] = angle < 0.0 ? angle + 360.0 : angle;
}

void vtkDBSLead::LeadToWorld(const double lead[3], double point[3]) const
{
  const Frame f = MakeFrame(this->Target, this->Entry, this->Rotation);
  const double angle = glm::radians(lead[2]);
  const glm::dvec3 p = Vec(this->Target) + lead[0] * f.Axis +
    lead[1] * (std::cos(angle) * f.E1 + std::sin(angle) * f.E2);
  point[0] = p.x;
  point[1] = p.y;
  point[2] = p.z;
}

//------------------------------------------------------------------------------
void vtkDBSLead::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Name: " << this->Name << "\n";
  os << indent << "Model: " << (this->Model ? this->Model->GetName() : "(none)") << "\n";
  os << indent << "Target: (" << this->Target[0] << ", " << this->Target[1] << ", "
     << this->Target[2] << ") mm\n";
  os << indent << "Entry: (" << this->Entry[0] << ", " << this->Entry[1] << ", " << this->Entry[2]
     << ") mm\n";
  os << indent << "Rotation: " << this->Rotation << " deg\n";
  static const char* states[] = { "off", "cathode", "anode" };
  for (int k = 0; k < this->GetNumberOfContacts(); ++k)
  {
    const ContactSetting& c = this->Contacts[k];
    os << indent << "Contact " << k << ": " << states[c.State] << " " << c.Amplitude
       << (c.Unit == Volt ? " V" : " mA") << "\n";
  }
}
