// DBSPlan — BSD 3-Clause licence, see LICENSE.
// Electrode catalogue and lead model: every catalogue file loads with the
// published figures, unknown names list the known ones, bad catalogue entries
// and bad leads are refused with messages naming the problem, and the lead
// frame is orthonormal with angles measured as documented.
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDBSTestUtilities.h"

#include "vtkNew.h"
#include "vtkStringArray.h"

#include <cmath>
#include <limits>

namespace
{
void TestCatalogue()
{
  vtkNew<vtkStringArray> names;
  vtkDBSElectrodeModel::GetKnownModelNames(names);
  DBS_CHECK(names->GetNumberOfValues() >= 7, "at least 7 catalogue models, found "
              << names->GetNumberOfValues() << " in " << vtkDBSElectrodeModel::GetCatalogueDirectory());
  for (vtkIdType i = 0; i < names->GetNumberOfValues(); ++i)
  {
    vtkNew<vtkDBSElectrodeModel> model;
    DBS_CHECK(model->Load(names->GetValue(i)), "loads " << names->GetValue(i));
    DBS_CHECK(model->GetNumberOfContacts() == 4 || model->GetNumberOfContacts() == 8,
      names->GetValue(i) << " has 4 or 8 contacts");
  }

  // Published figures (issue 5): 3389 and 3387.
  vtkNew<vtkDBSElectrodeModel> m3389;
  DBS_CHECK(m3389->Load("Medtronic 3389"), "3389 loads");
  DBS_CHECK_NEAR(m3389->GetDiameter(), 1.27, 1e-12, "3389 diameter");
  DBS_CHECK_NEAR(m3389->GetContactStart(0), 1.5, 1e-12, "3389 first contact from the tip");
  DBS_CHECK_NEAR(m3389->GetContactLength(0), 1.5, 1e-12, "3389 contact length");
  DBS_CHECK_NEAR(m3389->GetContactStart(1) - m3389->GetContactEnd(0), 0.5, 1e-12, "3389 spacing");
  vtkNew<vtkDBSElectrodeModel> m3387;
  DBS_CHECK(m3387->Load("Medtronic 3387"), "3387 loads");
  DBS_CHECK_NEAR(m3387->GetContactStart(3) - m3387->GetContactEnd(2), 1.5, 1e-12, "3387 spacing");
  vtkNew<vtkDBSElectrodeModel> m3391;
  DBS_CHECK(m3391->Load("Medtronic 3391"), "3391 loads");
  DBS_CHECK_NEAR(m3391->GetActiveLength(), 25.5, 1e-12, "3391 span 24 mm from 1.5 mm");

  // Directional: 1-3-3-1 with three segments per ring that do not overlap.
  vtkNew<vtkDBSElectrodeModel> sensight;
  DBS_CHECK(sensight->Load("Medtronic SenSight B33005"), "SenSight loads");
  DBS_CHECK(sensight->GetSegmentsPerRing() == 3, "SenSight is directional");
  DBS_CHECK(!sensight->IsContactSegment(0) && sensight->IsContactSegment(1) &&
      sensight->IsContactSegment(6) && !sensight->IsContactSegment(7),
    "SenSight 1-3-3-1 layout");
  DBS_CHECK(sensight->FindContact(3.5, sensight->GetContactAngleStart(2) + 1.0) == 2,
    "segment 1b holds its own arc");
  // In the 0.25 mm gap between two segments there is insulation.
  const double gap = sensight->GetContactAngleStart(1) + sensight->GetContactAngleExtent(1) + 5.0;
  DBS_CHECK(sensight->FindContact(3.5, gap) == -1, "gap between segments is insulation");
  DBS_CHECK(sensight->FindContact(2.75, 0.0) == -1, "between rings is insulation");
  DBS_CHECK(sensight->GetAngularBreaks().size() == 6, "six segment edges");

  vtkNew<vtkDBSElectrodeModel> boston;
  DBS_CHECK(boston->Load("Boston Scientific Vercise Cartesia Directional"), "Cartesia loads");
  DBS_CHECK(boston->GetContactStart(0) == 0.0, "Cartesia contact 1 is the active tip");
  DBS_CHECK(boston->FindContact(0.0, 123.0) == 0, "the tip end belongs to the tip contact");

  // Unknown model: the error lists the known names.
  vtkNew<vtkDBSElectrodeModel> unknown;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(unknown);
  DBS_CHECK(!unknown->Load("Medtronic 9999"), "unknown model refused");
  DBS_CHECK(messages->ErrorContains("unknown electrode model 'Medtronic 9999'"), "names the model");
  DBS_CHECK(messages->ErrorContains("Medtronic 3389") && messages->ErrorContains("Abbott Infinity 6172"),
    "lists the known models");
  DBS_CHECK(!unknown->IsLoaded(), "not loaded after a failure");

  // Out-of-range contact index.
  vtkNew<dbstest::MessageCollector> indexMessages;
  indexMessages->Watch(m3389);
  DBS_CHECK(std::isnan(m3389->GetContactStart(4)), "index 4 of a 4-contact lead is NaN");
  DBS_CHECK(indexMessages->ErrorContains("contact index 4 is out of range [0, 3] for model 'Medtronic 3389'"),
    "index message names the range and the model");

  // Broken catalogue entries.
  struct Bad
  {
    const char* Json;
    const char* Expected;
  };
  const Bad bad[] = {
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":-1,"
      "\"tip\":{\"shape\":\"hemisphere\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":1,"
      "\"length_mm\":1}]}",
      "diameter_mm must be positive" },
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":1.27,"
      "\"tip\":{\"shape\":\"hemisphere\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":1,"
      "\"length_mm\":1.5},{\"name\":\"1\",\"start_mm\":2,\"length_mm\":1}]}",
      "overlap along the axis" },
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":1.27,"
      "\"tip\":{\"shape\":\"hemisphere\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":0.3,"
      "\"length_mm\":1.5}]}",
      "lies on the tip cap" },
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":1.27,\"segments_per_ring\":3,"
      "\"tip\":{\"shape\":\"hemisphere\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":1,"
      "\"length_mm\":1.5,\"angle_start_deg\":0,\"angle_extent_deg\":200},{\"name\":\"1\",\"start_mm\":1,"
      "\"length_mm\":1.5,\"angle_start_deg\":120,\"angle_extent_deg\":90},{\"name\":\"2\",\"start_mm\":1,"
      "\"length_mm\":1.5,\"angle_start_deg\":240,\"angle_extent_deg\":90}]}",
      "overlap in angle" },
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":1.27,\"segments_per_ring\":3,"
      "\"tip\":{\"shape\":\"hemisphere\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":1,"
      "\"length_mm\":1.5,\"angle_start_deg\":0,\"angle_extent_deg\":90}]}",
      "holds 1 segments" },
    { "{\"name\":\"x\",\"manufacturer\":\"m\",\"source\":\"s\",\"diameter_mm\":1.27,"
      "\"tip\":{\"shape\":\"cone\",\"length_mm\":1},\"contacts\":[{\"name\":\"0\",\"start_mm\":1,"
      "\"length_mm\":1.5}]}",
      "tip.shape 'cone' is not supported" },
    { "not json", "not a JSON object" },
  };
  for (const Bad& b : bad)
  {
    vtkNew<vtkDBSElectrodeModel> model;
    vtkNew<dbstest::MessageCollector> collected;
    collected->Watch(model);
    DBS_CHECK(!model->LoadFromString(b.Json, "inline"), "refused: " << b.Expected);
    DBS_CHECK(collected->ErrorContains(b.Expected), "message says: " << b.Expected);
  }
}

void TestLead()
{
  vtkNew<vtkDBSLead> lead;
  lead->SetName("right");
  DBS_CHECK(lead->SetModelName("Medtronic SenSight B33005"), "model by name");
  DBS_CHECK(lead->GetNumberOfContacts() == 8, "contacts follow the model");
  lead->SetTarget(12.0, -3.0, -4.0);
  lead->SetEntry(35.0, 25.0, 62.0);
  lead->SetRotation(30.0);
  DBS_CHECK(lead->Validate(), "a good lead validates: " << lead->GetValidationMessage());

  // The frame is orthonormal and right-handed; e1 lies in the plane of the
  // axis and +y turned by the rotation.
  double a[3], e1[3], e2[3];
  lead->GetAxis(a);
  lead->GetReferenceDirection(e1);
  lead->GetSecondDirection(e2);
  auto dot = [](const double* u, const double* v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; };
  DBS_CHECK_NEAR(dot(a, a), 1.0, 1e-12, "unit axis");
  DBS_CHECK_NEAR(dot(a, e1), 0.0, 1e-12, "e1 normal to the axis");
  DBS_CHECK_NEAR(dot(e1, e2), 0.0, 1e-12, "e1 normal to e2");
  const double cross[3] = { a[1] * e1[2] - a[2] * e1[1], a[2] * e1[0] - a[0] * e1[2],
    a[0] * e1[1] - a[1] * e1[0] };
  DBS_CHECK_NEAR(dot(cross, e2), 1.0, 1e-12, "e2 = a x e1");
  lead->SetRotation(0.0);
  double r0[3];
  lead->GetReferenceDirection(r0);
  DBS_CHECK(r0[1] > 0.0, "unrotated reference points anterior");
  lead->SetRotation(30.0);
  DBS_CHECK_NEAR(dot(r0, e1), std::cos(30.0 * 3.14159265358979 / 180.0), 1e-12, "rotation by 30 deg");

  // World <-> lead frame round trip.
  const double frame[3] = { 4.25, 0.68, 200.0 };
  double world[3], back[3];
  lead->LeadToWorld(frame, world);
  lead->WorldToLead(world, back);
  DBS_CHECK_NEAR(back[0], 4.25, 1e-9, "s round trip");
  DBS_CHECK_NEAR(back[1], 0.68, 1e-9, "radius round trip");
  DBS_CHECK_NEAR(back[2], 200.0, 1e-9, "angle round trip");

  // A lead along y uses +z.
  vtkNew<vtkDBSLead> along;
  along->SetModelName("Medtronic 3389");
  along->SetEntry(0.0, 50.0, 0.0);
  double ref[3];
  along->GetReferenceDirection(ref);
  DBS_CHECK_NEAR(ref[2], 1.0, 1e-12, "lead along y: reference +z");

  // Contacts.
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(lead);
  DBS_CHECK(lead->SetContact(2, vtkDBSLead::Cathode, -2.5, vtkDBSLead::Volt), "set cathode");
  DBS_CHECK(lead->GetContactState(2) == vtkDBSLead::Cathode, "state kept");
  DBS_CHECK(lead->GetContactAmplitude(2) == -2.5, "amplitude kept");
  DBS_CHECK(lead->SetContact(3, vtkDBSLead::Off, 7.0, vtkDBSLead::MilliAmpere), "set off");
  DBS_CHECK(lead->GetContactAmplitude(3) == 0.0, "off has no amplitude");
  DBS_CHECK(!lead->SetContact(8, vtkDBSLead::Anode, 1.0, vtkDBSLead::Volt), "index 8 refused");
  DBS_CHECK(messages->ErrorContains("lead 'right': contact index 8 is out of range [0, 7]"),
    "index message names the lead and the range");
  DBS_CHECK(!lead->SetContact(1, vtkDBSLead::Anode, 30.0, vtkDBSLead::Volt), "30 V refused");
  DBS_CHECK(messages->ErrorContains("amplitude 30 V is out of range"), "amplitude message");
  DBS_CHECK(!lead->SetContact(1, 7, 1.0, vtkDBSLead::Volt), "state 7 refused");

  // Bad leads.
  lead->SetEntry(12.0, -3.0, -4.0);
  DBS_CHECK(!lead->Validate(), "entry == target refused");
  DBS_CHECK(messages->ErrorContains("lead 'right': entry equals target (12, -3, -4)"),
    "entry == target message");
  lead->SetEntry(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0);
  DBS_CHECK(!lead->Validate(), "NaN refused");
  DBS_CHECK(messages->ErrorContains("coordinates must be finite"), "NaN message");
  lead->SetEntry(12.0, -3.0, 0.0);
  DBS_CHECK(!lead->Validate(), "shorter than the active length refused");
  DBS_CHECK(messages->ErrorContains("active length"), "short lead message");
  DBS_CHECK(!lead->SetModelName("Acme 1"), "unknown model refused");
  DBS_CHECK(messages->ErrorContains("lead 'right': unknown electrode model 'Acme 1'; known models:"),
    "unknown model message names the lead and lists the models");
  vtkNew<vtkDBSLead> empty;
  vtkNew<dbstest::MessageCollector> emptyMessages;
  emptyMessages->Watch(empty);
  DBS_CHECK(!empty->Validate(), "a lead without a model is refused");
  DBS_CHECK(emptyMessages->ErrorContains("has no electrode model"), "no-model message");
}

void TestCatalogueDirectory()
{
  const std::string original = vtkDBSElectrodeModel::GetCatalogueDirectory();
  vtkDBSElectrodeModel::SetCatalogueDirectory("/nonexistent/folder");
  vtkNew<vtkDBSElectrodeModel> model;
  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(model);
  DBS_CHECK(!model->Load("Medtronic 3389"), "nothing in an empty catalogue");
  DBS_CHECK(messages->ErrorContains("known models: none (catalogue folder /nonexistent/folder)"),
    "says which folder it searched");
  vtkDBSElectrodeModel::SetCatalogueDirectory("");
  DBS_CHECK(vtkDBSElectrodeModel::GetCatalogueDirectory() == original, "empty string restores");
}
} // namespace

int main(int, char*[])
{
  TestCatalogue();
  TestLead();
  TestCatalogueDirectory();
  return dbstest::Summary("TestElectrodeModel");
}
