// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSLeadSource: for every catalogue model and several orientations the
// mesh is closed and manifold (vtkFeatureEdges finds no boundary or
// non-manifold edge), consistently and outwardly oriented (every directed edge
// once, its reverse once; positive signed volume), every contact spans exactly
// its catalogue interval and arc, and the enclosed volume converges to the
// analytic pi r^2 (L - r) + 2/3 pi r^3 at second order.
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDBSLeadSource.h"
#include "vtkDBSTestUtilities.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDataArray.h"
#include "vtkFeatureEdges.h"
#include "vtkFieldData.h"
#include "vtkIdList.h"
#include "vtkMassProperties.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkPolyData.h"
#include "vtkStringArray.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace
{
constexpr double Pi = 3.14159265358979323846;

struct Orientation
{
  double Target[3];
  double Entry[3];
  double Rotation;
};

const Orientation Orientations[] = {
  { { 12.0, -3.0, -4.0 }, { 35.0, 25.0, 62.0 }, 0.0 },   // typical STN trajectory
  { { 0.0, 0.0, 0.0 }, { 0.0, 0.0, 40.0 }, 37.0 },       // along +z
  { { 5.0, 5.0, 5.0 }, { -35.0, 5.0, 5.0 }, -120.0 },    // along -x
  { { 0.0, 0.0, 0.0 }, { 0.0, 30.0, 0.0 }, 10.0 },       // along +y (reference from +z)
  { { -1.0, 2.0, 3.0 }, { -20.0, -11.0, -27.0 }, 200.0 } // pointing down and back
};

double SignedVolume(vtkPolyData* mesh)
{
  double volume = 0.0;
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < mesh->GetNumberOfCells(); ++c)
  {
    mesh->GetCellPoints(c, ids);
    double p[3][3];
    for (int k = 0; k < 3; ++k)
    {
      mesh->GetPoint(ids->GetId(k), p[k]);
    }
    volume += (p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1]) -
                p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0]) +
                p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0])) /
      6.0;
  }
  return volume;
}

int OpenEdges(vtkPolyData* mesh)
{
  vtkNew<vtkFeatureEdges> edges;
  edges->SetInputData(mesh);
  edges->BoundaryEdgesOn();
  edges->NonManifoldEdgesOn();
  edges->FeatureEdgesOff();
  edges->ManifoldEdgesOff();
  edges->Update();
  return static_cast<int>(edges->GetOutput()->GetNumberOfCells());
}

bool ConsistentlyOriented(vtkPolyData* mesh)
{
  std::map<std::pair<vtkIdType, vtkIdType>, int> directed;
  vtkNew<vtkIdList> ids;
  for (vtkIdType c = 0; c < mesh->GetNumberOfCells(); ++c)
  {
    mesh->GetCellPoints(c, ids);
    for (int k = 0; k < 3; ++k)
    {
      ++directed[{ ids->GetId(k), ids->GetId((k + 1) % 3) }];
    }
  }
  for (const auto& edge : directed)
  {
    const auto reverse = directed.find({ edge.first.second, edge.first.first });
    if (edge.second != 1 || reverse == directed.end() || reverse->second != 1)
    {
      return false;
    }
  }
  return true;
}

void CheckContacts(vtkDBSLead* lead, vtkPolyData* mesh, const std::string& what)
{
  vtkDBSElectrodeModel* model = lead->GetModel();
  const int n = model->GetNumberOfContacts();
  std::vector<double> low(n + 1, 1e300), high(n + 1, -1e300);
  std::vector<int> cells(n + 1, 0);
  vtkDataArray* part = mesh->GetCellData()->GetArray("Part");
  DBS_CHECK(part != nullptr, what << ": Part array");
  if (!part)
  {
    return;
  }
  vtkNew<vtkIdList> ids;
  bool arcsHold = true;
  for (vtkIdType c = 0; c < mesh->GetNumberOfCells(); ++c)
  {
    const int k = static_cast<int>(part->GetTuple1(c));
    ++cells[k];
    mesh->GetCellPoints(c, ids);
    for (int i = 0; i < 3; ++i)
    {
      double p[3], f[3];
      mesh->GetPoint(ids->GetId(i), p);
      lead->WorldToLead(p, f);
      low[k] = std::min(low[k], f[0]);
      high[k] = std::max(high[k], f[0]);
      if (k > 0 && model->IsContactSegment(k - 1) && f[1] > 1e-9)
      {
        // Within its arc, allowing the rounding of the world coordinates.
        const double start = model->GetContactAngleStart(k - 1);
        const double extent = model->GetContactAngleExtent(k - 1);
        double offset = std::fmod(f[2] - start + 720.0, 360.0);
        if (offset > 360.0 - 1e-7)
        {
          offset -= 360.0;
        }
        arcsHold = arcsHold && offset >= -1e-7 && offset <= extent + 1e-7;
      }
    }
  }
  DBS_CHECK(arcsHold, what << ": segment cells lie within their arcs");
  for (int k = 0; k < n; ++k)
  {
    DBS_CHECK(cells[k + 1] > 0, what << ": contact " << k << " has cells");
    DBS_CHECK_NEAR(low[k + 1], model->GetContactStart(k), 1e-9,
      what << ": contact " << k << " starts at its catalogue position");
    DBS_CHECK_NEAR(high[k + 1], model->GetContactEnd(k), 1e-9,
      what << ": contact " << k << " ends at its catalogue position");
  }
  DBS_CHECK_NEAR(*std::min_element(low.begin(), low.end()), 0.0, 1e-9,
    what << ": the mesh starts at the target");
  DBS_CHECK_NEAR(high[0], lead->GetLength(), 1e-9, what << ": the mesh ends at the entry");
}

void CheckNormals(vtkDBSLead* lead, vtkPolyData* mesh, const std::string& what)
{
  vtkDataArray* normals = mesh->GetPointData()->GetNormals();
  DBS_CHECK(normals && normals->GetNumberOfTuples() == mesh->GetNumberOfPoints(),
    what << ": a normal per point");
  if (!normals)
  {
    return;
  }
  double t[3], a[3];
  lead->GetTarget(t);
  lead->GetAxis(a);
  bool unit = true, outward = true;
  const double r = lead->GetModel()->GetRadius();
  for (vtkIdType i = 0; i < mesh->GetNumberOfPoints(); ++i)
  {
    double n[3], p[3];
    normals->GetTuple(i, n);
    mesh->GetPoint(i, p);
    unit = unit && std::abs(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) - 1.0) < 1e-9;
    // Outward from the axis point nearest to p, or from the tip centre.
    double s = (p[0] - t[0]) * a[0] + (p[1] - t[1]) * a[1] + (p[2] - t[2]) * a[2];
    s = std::max(s, r);
    s = std::min(s, lead->GetLength() - 1e-6);
    double d = 0.0;
    for (int c = 0; c < 3; ++c)
    {
      d += n[c] * (p[c] - (t[c] + s * a[c]));
    }
    outward = outward && d >= -1e-9;
  }
  DBS_CHECK(unit, what << ": unit normals");
  DBS_CHECK(outward, what << ": normals point outward");
}

void TestAllModels()
{
  vtkNew<vtkStringArray> names;
  vtkDBSElectrodeModel::GetKnownModelNames(names);
  for (vtkIdType m = 0; m < names->GetNumberOfValues(); ++m)
  {
    int o = 0;
    for (const Orientation& orientation : Orientations)
    {
      const std::string what = names->GetValue(m) + " orientation " + std::to_string(o++);
      vtkNew<vtkDBSLead> lead;
      lead->SetModelName(names->GetValue(m));
      lead->SetTarget(const_cast<double*>(orientation.Target));
      lead->SetEntry(const_cast<double*>(orientation.Entry));
      lead->SetRotation(orientation.Rotation);
      vtkNew<vtkDBSLeadSource> source;
      source->SetLead(lead);
      source->SetResolution(64);
      source->Update();
      vtkPolyData* mesh = source->GetOutput();
      DBS_CHECK(mesh->GetNumberOfCells() > 0, what << ": has triangles");
      DBS_CHECK(OpenEdges(mesh) == 0, what << ": no boundary or non-manifold edges");
      DBS_CHECK(ConsistentlyOriented(mesh), what << ": consistently oriented");
      CheckContacts(lead, mesh, what);
      CheckNormals(lead, mesh, what);

      const double r = lead->GetModel()->GetRadius();
      const double analytic =
        Pi * r * r * (lead->GetLength() - r) + 2.0 / 3.0 * Pi * r * r * r;
      vtkNew<vtkMassProperties> mass;
      mass->SetInputData(mesh);
      mass->Update();
      const double signedVolume = SignedVolume(mesh);
      DBS_CHECK(signedVolume > 0.0, what << ": outward orientation (positive signed volume)");
      DBS_CHECK_NEAR(signedVolume, mass->GetVolume(), 1e-6 * analytic,
        what << ": signed volume equals vtkMassProperties' volume");
      DBS_CHECK(std::abs(mass->GetVolume() - analytic) < 0.002 * analytic,
        what << ": volume " << mass->GetVolume() << " within 0.2 % of " << analytic);

      vtkStringArray* partNames =
        vtkStringArray::SafeDownCast(mesh->GetFieldData()->GetAbstractArray("PartNames"));
      DBS_CHECK(partNames && partNames->GetNumberOfValues() == lead->GetNumberOfContacts() + 1,
        what << ": a part name per contact plus insulation");
    }
  }
}

void TestConvergence()
{
  vtkNew<vtkDBSLead> lead;
  lead->SetModelName("Medtronic 3389");
  lead->SetTarget(1.0, 2.0, 3.0);
  lead->SetEntry(20.0, 30.0, 60.0);
  const double r = lead->GetModel()->GetRadius();
  const double analytic = Pi * r * r * (lead->GetLength() - r) + 2.0 / 3.0 * Pi * r * r * r;
  double previous = 0.0;
  for (int resolution : { 16, 32, 64, 128 })
  {
    vtkNew<vtkDBSLeadSource> source;
    source->SetLead(lead);
    source->SetResolution(resolution);
    vtkNew<vtkMassProperties> mass;
    mass->SetInputConnection(source->GetOutputPort());
    mass->Update();
    const double error = std::abs(mass->GetVolume() - analytic) / analytic;
    if (previous > 0.0)
    {
      // Second order: halving the angle step divides the error by about 4.
      DBS_CHECK(error < previous / 3.0 && error > previous / 5.0,
        "resolution " << resolution << ": error " << error << " vs " << previous);
    }
    previous = error;
  }
  // The inscribed polygon's area deficit (2 pi / N)^2 / 6 bounds the error.
  const double step = 2.0 * Pi / 128.0;
  DBS_CHECK(previous < 1.05 * step * step / 6.0, "volume error at resolution 128: " << previous);
}

void TestExtremes()
{
  // Far from the origin (1e5 mm): still closed; contacts within rounding of
  // the coordinates (1e5 * 1e-16 * a few).
  vtkNew<vtkDBSLead> far;
  far->SetModelName("Abbott Infinity 6172");
  far->SetTarget(1e5, -1e5, 1e5);
  far->SetEntry(1e5 + 10.0, -1e5 + 20.0, 1e5 + 30.0);
  vtkNew<vtkDBSLeadSource> source;
  source->SetLead(far);
  source->Update();
  DBS_CHECK(OpenEdges(source->GetOutput()) == 0, "far lead: closed");
  DBS_CHECK(ConsistentlyOriented(source->GetOutput()), "far lead: oriented");

  // Entry exactly at the active length: the last contact ends at the entry disc.
  vtkNew<vtkDBSLead> shortest;
  shortest->SetModelName("Medtronic 3389");
  shortest->SetEntry(0.0, 0.0, shortest->GetModel()->GetActiveLength());
  vtkNew<vtkDBSLeadSource> tight;
  tight->SetLead(shortest);
  tight->SetResolution(8);
  tight->Update();
  DBS_CHECK(OpenEdges(tight->GetOutput()) == 0, "shortest lead at resolution 8: closed");
  CheckContacts(shortest, tight->GetOutput(), "shortest lead");

  // Highest resolution.
  tight->SetResolution(1024);
  tight->Update();
  DBS_CHECK(OpenEdges(tight->GetOutput()) == 0, "resolution 1024: closed");
}

void TestPipelineAndErrors()
{
  vtkNew<vtkDBSLead> lead;
  lead->SetName("moving");
  lead->SetModelName("Medtronic 3387");
  lead->SetEntry(0.0, 0.0, 50.0);
  vtkNew<vtkDBSLeadSource> source;
  source->SetLead(lead);
  source->Update();
  double bounds[6];
  source->GetOutput()->GetBounds(bounds);
  DBS_CHECK_NEAR(bounds[5], 50.0, 1e-9, "entry at z = 50");
  lead->SetEntry(0.0, 0.0, 70.0);
  source->Update();
  source->GetOutput()->GetBounds(bounds);
  DBS_CHECK_NEAR(bounds[5], 70.0, 1e-9, "moving the lead re-executes the source");

  vtkNew<dbstest::MessageCollector> messages;
  messages->Watch(source);
  messages->Watch(lead);
  lead->SetEntry(0.0, 0.0, 0.0);
  source->Update();
  DBS_CHECK(messages->ErrorContains("cannot mesh: lead 'moving': entry equals target"),
    "an invalid lead is reported by name");
  vtkNew<vtkDBSLeadSource> empty;
  vtkNew<dbstest::MessageCollector> emptyMessages;
  emptyMessages->Watch(empty);
  empty->Update();
  DBS_CHECK(emptyMessages->ErrorContains("no lead set"), "a source without a lead says so");
  empty->SetResolution(2);
  DBS_CHECK(empty->GetResolution() == 8, "resolution clamped to 8");
}
} // namespace

int main(int, char*[])
{
  TestAllModels();
  TestConvergence();
  TestExtremes();
  TestPipelineAndErrors();
  return dbstest::Summary("TestLeadSource");
}
