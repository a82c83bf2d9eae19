// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSElectrodeModel.h"

#include "vtkDBSResources.h"
#include "vtkObjectFactory.h"
#include "vtkStringArray.h"

#include "vtk_jsoncpp.h"
#include <vtksys/Directory.hxx>
#include <vtksys/SystemTools.hxx>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

vtkStandardNewMacro(vtkDBSElectrodeModel);

namespace
{
std::string& CatalogueOverride()
{
  static std::string directory;
  return directory;
}

// Angles are compared mod 360 in [0, 360).
double Wrap360(double a)
{
  double w = std::fmod(a, 360.0);
  return w < 0.0 ? w + 360.0 : w;
}

bool ParseJson(const std::string& text, Json::Value& root, std::string& error)
{
  Json::CharReaderBuilder builder;
  std::istringstream stream(text);
  return Json::parseFromStream(builder, stream, &root, &error);
}

bool ReadText(const std::string& path, std::string& text)
{
  std::ifstream file(path, std::ios::binary);
  if (!file)
  {
    return false;
  }
  std::ostringstream buffer;
  buffer << file.rdbuf();
  text = buffer.str();
  return true;
}

// name -> file for every readable catalogue file with a string "name".
std::map<std::string, std::string> ScanCatalogue(const std::string& directory)
{
  std::map<std::string, std::string> found;
  vtksys::Directory folder;
  if (!folder.Load(directory))
  {
    return found;
  }
  for (unsigned long i = 0; i < folder.GetNumberOfFiles(); ++i)
  {
    const std::string file = folder.GetFile(i);
    if (file.size() < 5 || file.compare(file.size() - 5, 5, ".json") != 0)
    {
      continue;
    }
    std::string text, error;
    Json::Value root;
    const std::string path = directory + "/" + file;
    if (ReadText(path, text) && ParseJson(text, root, error) && root.isObject() &&
      root["name"].isString())
    {
      found[root["name"].asString()] = path;
    }
  }
  return found;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSElectrodeModel::vtkDBSElectrodeModel() = default;
vtkDBSElectrodeModel::~vtkDBSElectrodeModel() = default;

//------------------------------------------------------------------------------
void vtkDBSElectrodeModel::SetCatalogueDirectory(const std::string& directory)
{
  CatalogueOverride() = directory;
}

std::string vtkDBSElectrodeModel::GetCatalogueDirectory()
{
  if (!CatalogueOverride().empty())
  {
    return CatalogueOverride();
  }
  return vtkDBSResources::GetPath("Electrodes");
}

void vtkDBSElectrodeModel::GetKnownModelNames(vtkStringArray* names)
{
  if (!names)
  {
    return;
  }
  names->Initialize();
  for (const auto& entry : ScanCatalogue(GetCatalogueDirectory()))
  {
    names->InsertNextValue(entry.first);
  }
}

//------------------------------------------------------------------------------
bool vtkDBSElectrodeModel::Load(const std::string& name)
{
  const std::string directory = GetCatalogueDirectory();
  const auto files = ScanCatalogue(directory);
  const auto it = files.find(name);
  if (it == files.end())
  {
    std::string known;
    for (const auto& entry : files)
    {
      known += (known.empty() ? "" : ", ") + entry.first;
    }
    this->Loaded = false;
    return this->ReportError("unknown electrode model '" + name +
      "'; known models: " + (known.empty() ? std::string("none") : known) +
      " (catalogue folder " + directory + ")");
  }
  return this->LoadFile(it->second);
}

bool vtkDBSElectrodeModel::LoadFile(const std::string& path)
{
  std::string text;
  if (!ReadText(path, text))
  {
    this->Loaded = false;
    return this->ReportError("cannot read electrode catalogue file " + path);
  }
  return this->LoadFromString(text, path);
}

bool vtkDBSElectrodeModel::ReportError(const std::string& message)
{
  this->ErrorMessage = message;
  vtkErrorMacro(<< message);
  return false;
}

bool vtkDBSElectrodeModel::LoadFromString(const std::string& text, const std::string& origin)
{
  this->Loaded = false;
  this->ErrorMessage.clear();
  Json::Value root;
  std::string error;
  if (!ParseJson(text, root, error) || !root.isObject())
  {
    return this->ReportError(origin + ": not a JSON object: " + error);
  }
  auto fail = [&](const std::string& message) { return this->ReportError(origin + ": " + message); };
  auto number = [&](const Json::Value& v, const char* key, double& out) {
    if (!v.isMember(key) || !v[key].isNumeric())
    {
      return false;
    }
    out = v[key].asDouble();
    return std::isfinite(out);
  };
  for (const char* key : { "name", "manufacturer", "source" })
  {
    if (!root[key].isString())
    {
      return fail(std::string("missing string '") + key + "'");
    }
  }
  this->Name = root["name"].asString();
  this->Manufacturer = root["manufacturer"].asString();
  this->Source = root["source"].asString();
  if (!number(root, "diameter_mm", this->Diameter))
  {
    return fail("missing number 'diameter_mm'");
  }
  const Json::Value& tip = root["tip"];
  if (!tip.isObject() || !tip["shape"].isString() || !number(tip, "length_mm", this->TipLength))
  {
    return fail("'tip' needs a string 'shape' and a number 'length_mm'");
  }
  this->TipShape = tip["shape"].asString();
  this->SegmentsPerRing = 1;
  if (root.isMember("segments_per_ring"))
  {
    if (!root["segments_per_ring"].isInt() || root["segments_per_ring"].asInt() < 1)
    {
      return fail("'segments_per_ring' must be a positive integer");
    }
    this->SegmentsPerRing = root["segments_per_ring"].asInt();
  }
  const Json::Value& contacts = root["contacts"];
  if (!contacts.isArray() || contacts.empty())
  {
    return fail("'contacts' must be a non-empty array");
  }
  this->Contacts.clear();
  for (Json::ArrayIndex i = 0; i < contacts.size(); ++i)
  {
    const Json::Value& c = contacts[i];
    Contact contact;
    if (!c.isObject() || !c["name"].isString() || !number(c, "start_mm", contact.Start) ||
      !number(c, "length_mm", contact.Length))
    {
      return fail("contacts[" + std::to_string(i) + "] needs 'name', 'start_mm' and 'length_mm'");
    }
    contact.Name = c["name"].asString();
    if (c.isMember("angle_extent_deg") || c.isMember("angle_start_deg"))
    {
      if (!number(c, "angle_start_deg", contact.AngleStart) ||
        !number(c, "angle_extent_deg", contact.AngleExtent))
      {
        return fail("contacts[" + std::to_string(i) +
          "]: a segment needs both 'angle_start_deg' and 'angle_extent_deg'");
      }
      contact.Segment = true;
      contact.AngleStart = Wrap360(contact.AngleStart);
    }
    this->Contacts.push_back(contact);
  }
  if (!this->CheckRules(origin))
  {
    return false;
  }
  this->Loaded = true;
  this->Modified();
  return true;
}

bool vtkDBSElectrodeModel::CheckRules(const std::string& origin)
{
  std::ostringstream problem;
  const double r = this->GetRadius();
  if (!(this->Diameter > 0.0))
  {
    problem << "diameter_mm must be positive, got " << this->Diameter;
  }
  else if (this->TipShape != "hemisphere")
  {
    problem << "tip.shape '" << this->TipShape << "' is not supported (only 'hemisphere')";
  }
  for (const Contact& c : this->Contacts)
  {
    if (!problem.str().empty())
    {
      break;
    }
    if (c.Start < 0.0 || !(c.Length > 0.0))
    {
      problem << "contact " << c.Name << ": start_mm " << c.Start << " / length_mm " << c.Length
              << " must be >= 0 / > 0";
    }
    else if (c.Start != 0.0 && c.Start < r)
    {
      problem << "contact " << c.Name << ": start_mm " << c.Start << " lies on the tip cap (radius "
              << r << ")";
    }
    else if (c.Start == 0.0 && c.Length < r)
    {
      problem << "contact " << c.Name << ": an active tip must be at least the radius (" << r
              << ") long";
    }
    else if (c.Segment && !(c.AngleExtent > 0.0 && c.AngleExtent < 360.0))
    {
      problem << "contact " << c.Name << ": angle_extent_deg " << c.AngleExtent
              << " must be in (0, 360)";
    }
  }
  // Group contacts by interval; intervals must not overlap, a group is one
  // ring or exactly SegmentsPerRing segments that do not overlap in angle.
  std::map<std::pair<double, double>, std::vector<const Contact*>> groups;
  for (const Contact& c : this->Contacts)
  {
    groups[{ c.Start, c.Start + c.Length }].push_back(&c);
  }
  const std::pair<double, double>* previous = nullptr;
  for (const auto& group : groups)
  {
    if (!problem.str().empty())
    {
      break;
    }
    if (previous && group.first.first < previous->second)
    {
      problem << "contacts overlap along the axis: [" << previous->first << ", "
              << previous->second << "] and [" << group.first.first << ", " << group.first.second
              << "] mm";
      break;
    }
    previous = &group.first;
    const auto& members = group.second;
    const bool ring = std::any_of(members.begin(), members.end(), [](const Contact* c) {
      return !c->Segment;
    });
    if (ring && members.size() > 1)
    {
      problem << "ring contact shares [" << group.first.first << ", " << group.first.second
              << "] mm with other contacts";
    }
    else if (!ring && static_cast<int>(members.size()) != this->SegmentsPerRing)
    {
      problem << "[" << group.first.first << ", " << group.first.second << "] mm holds "
              << members.size() << " segments, segments_per_ring is " << this->SegmentsPerRing;
    }
    else if (!ring)
    {
      std::vector<std::pair<double, double>> arcs;
      for (const Contact* c : members)
      {
        arcs.emplace_back(c->AngleStart, c->AngleExtent);
      }
      std::sort(arcs.begin(), arcs.end());
      for (size_t i = 0; i < arcs.size() && arcs.size() > 1; ++i)
      {
        const double next = arcs[(i + 1) % arcs.size()].first + (i + 1 == arcs.size() ? 360.0 : 0.0);
        if (arcs[i].first + arcs[i].second > next + 1e-9)
        {
          problem << "segments at [" << group.first.first << ", " << group.first.second
                  << "] mm overlap in angle";
          break;
        }
      }
    }
  }
  if (!problem.str().empty())
  {
    return this->ReportError(origin + ": " + this->Name + ": " + problem.str());
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSElectrodeModel::CheckIndex(int k, const char* what)
{
  if (k < 0 || k >= this->GetNumberOfContacts())
  {
    vtkErrorMacro(<< what << ": contact index " << k << " is out of range [0, "
                  << this->GetNumberOfContacts() - 1 << "] for model '" << this->Name << "'");
    return false;
  }
  return true;
}

const char* vtkDBSElectrodeModel::GetContactName(int k)
{
  return this->CheckIndex(k, "GetContactName") ? this->Contacts[k].Name.c_str() : "";
}

double vtkDBSElectrodeModel::GetContactStart(int k)
{
  return this->CheckIndex(k, "GetContactStart") ? this->Contacts[k].Start
                                                : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSElectrodeModel::GetContactEnd(int k)
{
  return this->CheckIndex(k, "GetContactEnd") ? this->Contacts[k].Start + this->Contacts[k].Length
                                              : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSElectrodeModel::GetContactLength(int k)
{
  return this->CheckIndex(k, "GetContactLength") ? this->Contacts[k].Length
                                                 : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSElectrodeModel::GetContactAngleStart(int k)
{
  return this->CheckIndex(k, "GetContactAngleStart") ? this->Contacts[k].AngleStart
                                                     : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSElectrodeModel::GetContactAngleExtent(int k)
{
  return this->CheckIndex(k, "GetContactAngleExtent") ? this->Contacts[k].AngleExtent
                                                      : std::numeric_limits<double>::quiet_NaN();
}

bool vtkDBSElectrodeModel::IsContactSegment(int k)
{
  return this->CheckIndex(k, "IsContactSegment") && this->Contacts[k].Segment;
}

double vtkDBSElectrodeModel::GetActiveLength() const
{
  double length = 0.0;
  for (const Contact& c : this->Contacts)
  {
    length = std::max(length, c.Start + c.Length);
  }
  return length;
}

bool vtkDBSElectrodeModel::ContactHoldsAngle(int k, double angleDegrees) const
{
  if (k < 0 || k >= this->GetNumberOfContacts())
  {
    return false;
  }
  const Contact& c = this->Contacts[k];
  if (!c.Segment)
  {
    return true;
  }
  return Wrap360(angleDegrees - c.AngleStart) <= c.AngleExtent;
}

int vtkDBSElectrodeModel::FindContact(double s, double angleDegrees) const
{
  for (int k = 0; k < this->GetNumberOfContacts(); ++k)
  {
    const Contact& c = this->Contacts[k];
    if (s >= c.Start && s <= c.Start + c.Length && this->ContactHoldsAngle(k, angleDegrees))
    {
      return k;
    }
  }
  return -1;
}

std::vector<double> vtkDBSElectrodeModel::GetAxialBreaks() const
{
  std::vector<double> breaks;
  for (const Contact& c : this->Contacts)
  {
    breaks.push_back(c.Start);
    breaks.push_back(c.Start + c.Length);
  }
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  return breaks;
}

std::vector<double> vtkDBSElectrodeModel::GetAngularBreaks() const
{
  std::vector<double> breaks;
  for (const Contact& c : this->Contacts)
  {
    if (c.Segment)
    {
      breaks.push_back(Wrap360(c.AngleStart));
      breaks.push_back(Wrap360(c.AngleStart + c.AngleExtent));
    }
  }
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end(),
                 [](double a, double b) { return std::abs(a - b) < 1e-9; }),
    breaks.end());
  return breaks;
}

//------------------------------------------------------------------------------
void vtkDBSElectrodeModel::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Loaded: " << this->Loaded << "\n";
  os << indent << "Name: " << this->Name << "\n";
  os << indent << "Manufacturer: " << this->Manufacturer << "\n";
  os << indent << "Diameter: " << this->Diameter << " mm\n";
  os << indent << "TipShape: " << this->TipShape << ", TipLength: " << this->TipLength << " mm\n";
  os << indent << "SegmentsPerRing: " << this->SegmentsPerRing << "\n";
  for (const Contact& c : this->Contacts)
  {
    os << indent << "Contact " << c.Name << ": [" << c.Start << ", " << c.Start + c.Length
       << "] mm";
    if (c.Segment)
    {
      os << ", arc " << c.AngleStart << " + " << c.AngleExtent << " deg";
    }
    os << "\n";
  }
}
