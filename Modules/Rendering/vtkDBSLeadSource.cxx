// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadSource.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDoubleArray.h"
#include "vtkFieldData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkStringArray.h"

#include <glm/glm.hpp>
#include <glm/gtc/constants.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

vtkStandardNewMacro(vtkDBSLeadSource);
vtkCxxSetObjectMacro(vtkDBSLeadSource, Lead, vtkDBSLead);

namespace
{
// Angles closer than this (degrees) to a segment edge are replaced by the edge,
// so no sliver triangles appear next to an edge.
constexpr double AngleMergeTolerance = 1e-6;

std::vector<double> RingAngles(int resolution, const std::vector<double>& edges)
{
  std::vector<double> angles(edges);
  for (int i = 0; i < resolution; ++i)
  {
    const double a = 360.0 * i / resolution;
    const bool nearEdge = std::any_of(edges.begin(), edges.end(), [a](double e) {
      const double d = std::abs(a - e);
      return std::min(d, 360.0 - d) < AngleMergeTolerance;
    });
    if (!nearEdge)
    {
      angles.push_back(a);
    }
  }
  std::sort(angles.begin(), angles.end());
  return angles;
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSLeadSource::vtkDBSLeadSource()
{
  this->SetNumberOfInputPorts(0);
}

vtkDBSLeadSource::~vtkDBSLeadSource()
{
  this->SetLead(nullptr);
}

vtkMTimeType vtkDBSLeadSource::GetMTime()
{
  vtkMTimeType t = this->Superclass::GetMTime();
  if (this->Lead)
  {
    t = std::max(t, this->Lead->GetMTime());
    if (this->Lead->GetModel())
    {
      t = std::max(t, this->Lead->GetModel()->GetMTime());
    }
  }
  return t;
}

//------------------------------------------------------------------------------
int vtkDBSLeadSource::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkPolyData* output = vtkPolyData::GetData(outputVector, 0);
  if (!this->Lead)
  {
    vtkErrorMacro("no lead set (SetLead)");
    return 0;
  }
  if (!this->Lead->Validate())
  {
    vtkErrorMacro("cannot mesh: " << this->Lead->GetValidationMessage());
    return 0;
  }
  vtkDBSElectrodeModel* model = this->Lead->GetModel();
  const double r = model->GetRadius();
  const double length = this->Lead->GetLength();

  double t[3], a[3], e1[3], e2[3];
  this->Lead->GetTarget(t);
  this->Lead->GetAxis(a);
  this->Lead->GetReferenceDirection(e1);
  this->Lead->GetSecondDirection(e2);
  const glm::dvec3 target(t[0], t[1], t[2]), axis(a[0], a[1], a[2]);
  const glm::dvec3 u1(e1[0], e1[1], e1[2]), u2(e2[0], e2[1], e2[2]);

  const std::vector<double> angles = RingAngles(this->Resolution, model->GetAngularBreaks());
  const vtkIdType m = static_cast<vtkIdType>(angles.size());
  std::vector<glm::dvec3> radial(m);
  for (vtkIdType j = 0; j < m; ++j)
  {
    const double phi = glm::radians(angles[j]);
    radial[j] = std::cos(phi) * u1 + std::sin(phi) * u2;
  }

  // Rings as (s, radius, normal-axial-component, normal-radial-component).
  struct Ring
  {
    double S, Radius, NormalAxial, NormalRadial;
  };
  std::vector<Ring> rings;
  const int capRings = std::max(2, this->Resolution / 4);
  for (int i = 1; i <= capRings; ++i)
  {
    const double polar = 0.5 * glm::pi<double>() * i / capRings;
    rings.push_back({ i == capRings ? r : r * (1.0 - std::cos(polar)),
      i == capRings ? r : r * std::sin(polar), -std::cos(polar), std::sin(polar) });
  }
  for (double s : model->GetAxialBreaks())
  {
    if (s > r && s < length)
    {
      rings.push_back({ s, r, 0.0, 1.0 });
    }
  }
  rings.push_back({ length, r, 0.0, 1.0 });

  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  vtkNew<vtkDoubleArray> normals;
  normals->SetName("Normals");
  normals->SetNumberOfComponents(3);
  const vtkIdType ringCount = static_cast<vtkIdType>(rings.size());
  points->Allocate(ringCount * m + 2);
  normals->Allocate(3 * (ringCount * m + 2));
  auto addPoint = [&](const glm::dvec3& p, const glm::dvec3& n) {
    points->InsertNextPoint(p.x, p.y, p.z);
    normals->InsertNextTuple3(n.x, n.y, n.z);
  };
  addPoint(target, -axis); // the pole, point 0
  for (const Ring& ring : rings)
  {
    for (vtkIdType j = 0; j < m; ++j)
    {
      addPoint(target + ring.S * axis + ring.Radius * radial[j],
        ring.NormalAxial * axis + ring.NormalRadial * radial[j]);
    }
  }
  const vtkIdType entryCentre = points->GetNumberOfPoints();
  addPoint(target + length * axis, axis);
  auto ringPoint = [m](vtkIdType ring, vtkIdType j) { return 1 + ring * m + (j % m); };

  // Part of a triangle: the contact holding its centre in (s, angle), found
  // from the ring interval and the angular interval it lies in.
  vtkNew<vtkIntArray> parts;
  parts->SetName("Part");
  vtkNew<vtkCellArray> triangles;
  triangles->AllocateEstimate(2 * (ringCount + 1) * m, 3);
  auto midAngle = [&](vtkIdType j) {
    const double next = j + 1 < m ? angles[j + 1] : angles[0] + 360.0;
    return 0.5 * (angles[j] + next);
  };
  auto part = [&](double s, vtkIdType j) { return model->FindContact(s, midAngle(j)) + 1; };
  auto addTriangle = [&](vtkIdType p0, vtkIdType p1, vtkIdType p2, int value) {
    const vtkIdType ids[3] = { p0, p1, p2 };
    triangles->InsertNextCell(3, ids);
    parts->InsertNextValue(value);
  };
  // Tip fan: pole, then the first ring in decreasing angle, so the normal
  // points away from the entry.
  for (vtkIdType j = 0; j < m; ++j)
  {
    addTriangle(0, ringPoint(0, j + 1), ringPoint(0, j), part(0.5 * rings[0].S, j));
  }
  for (vtkIdType i = 0; i + 1 < ringCount; ++i)
  {
    const double s = 0.5 * (rings[i].S + rings[i + 1].S);
    for (vtkIdType j = 0; j < m; ++j)
    {
      const int value = part(s, j);
      const vtkIdType a0 = ringPoint(i, j), b0 = ringPoint(i, j + 1);
      const vtkIdType a1 = ringPoint(i + 1, j), b1 = ringPoint(i + 1, j + 1);
      addTriangle(a0, b0, b1, value);
      addTriangle(a0, b1, a1, value);
    }
  }
  // The entry disc is insulation (its centre is beyond every contact).
  for (vtkIdType j = 0; j < m; ++j)
  {
    addTriangle(entryCentre, ringPoint(ringCount - 1, j), ringPoint(ringCount - 1, j + 1), 0);
  }

  vtkNew<vtkStringArray> names;
  names->SetName("PartNames");
  names->InsertNextValue("insulation");
  for (int k = 0; k < model->GetNumberOfContacts(); ++k)
  {
    names->InsertNextValue(std::string("contact ") + model->GetContactName(k));
  }

  output->SetPoints(points);
  output->SetPolys(triangles);
  output->GetPointData()->SetNormals(normals);
  output->GetCellData()->AddArray(parts);
  output->GetCellData()->SetActiveScalars("Part");
  output->GetFieldData()->AddArray(names);
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSLeadSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Lead: " << (this->Lead ? this->Lead->GetName() : "(none)") << "\n";
  os << indent << "Resolution: " << this->Resolution << "\n";
}
