// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadGeometry.h"

#include "vtkCollection.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkObjectFactory.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

vtkStandardNewMacro(vtkDBSLeadGeometry);

namespace
{
glm::dvec3 Vec(const double v[3])
{
  return glm::dvec3(v[0], v[1], v[2]);
}

void Store(const glm::dvec3& v, double out[3])
{
  out[0] = v.x;
  out[1] = v.y;
  out[2] = v.z;
}

void Copy(const double in[3], double out[3])
{
  std::copy(in, in + 3, out);
}

// Values closer than this (mm or degrees) are one cut.
constexpr double CutTolerance = 1e-9;

void SortUnique(std::vector<double>& values)
{
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end(),
                 [](double a, double b) { return std::abs(a - b) < CutTolerance; }),
    values.end());
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSLeadGeometry::vtkDBSLeadGeometry() = default;
vtkDBSLeadGeometry::~vtkDBSLeadGeometry() = default;

vtkDBSElectrodeModel* vtkDBSLeadGeometry::GetModel() const
{
  return this->Model;
}

void vtkDBSLeadGeometry::Clear()
{
  this->Built = false;
  this->LeadName.clear();
  this->Model = nullptr;
  this->NumberOfContacts = 0;
  this->Radius = this->Length = this->ShaftLength = 0.0;
  this->Pieces.clear();
}

//------------------------------------------------------------------------------
bool vtkDBSLeadGeometry::Build(vtkDBSLead* lead, int labelBase)
{
  this->Clear();
  this->Modified();
  if (!lead)
  {
    vtkErrorMacro("Build: no lead");
    return false;
  }
  if (labelBase < 0)
  {
    vtkErrorMacro("Build: lead '" << lead->GetName() << "': label base " << labelBase
                                  << " must be >= 0");
    return false;
  }
  if (!lead->Validate())
  {
    vtkErrorMacro("Build: " << lead->GetValidationMessage());
    return false;
  }
  vtkDBSElectrodeModel* model = lead->GetModel();
  this->LeadName = lead->GetName();
  this->Model = model;
  this->NumberOfContacts = model->GetNumberOfContacts();
  this->LabelBase = labelBase;
  lead->GetTarget(this->Target);
  lead->GetAxis(this->Axis);
  lead->GetReferenceDirection(this->E1);
  lead->GetSecondDirection(this->E2);
  this->Radius = model->GetRadius();
  Store(Vec(this->Target) + this->Radius * Vec(this->Axis), this->P1);
  this->Length = lead->GetLength();
  this->ShaftLength = this->Length - this->Radius;
  this->BuildPieces();
  this->Built = true;
  return true;
}

void vtkDBSLeadGeometry::BuildPieces()
{
  vtkDBSElectrodeModel* model = this->Model;
  const int n = this->NumberOfContacts;
  std::vector<double> cuts = { 0.0, this->Length };
  for (int k = 0; k < n; ++k)
  {
    cuts.push_back(model->GetContactStart(k));
    cuts.push_back(model->GetContactEnd(k));
  }
  SortUnique(cuts);
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i)
  {
    const double s0 = cuts[i], s1 = std::min(cuts[i + 1], this->Length);
    if (s1 - s0 < CutTolerance)
    {
      continue;
    }
    const double mid = 0.5 * (s0 + s1);
    // The edge angles of the segments whose interval holds this one.
    std::vector<double> bounds;
    for (int k = 0; k < n; ++k)
    {
      if (model->IsContactSegment(k) && model->GetContactStart(k) < mid &&
        model->GetContactEnd(k) > mid)
      {
        for (double a : { model->GetContactAngleStart(k),
               model->GetContactAngleStart(k) + model->GetContactAngleExtent(k) })
        {
          bounds.push_back(std::fmod(std::fmod(a, 360.0) + 360.0, 360.0));
        }
      }
    }
    SortUnique(bounds);
    if (bounds.empty())
    {
      bounds.push_back(0.0);
    }
    for (std::size_t j = 0; j < bounds.size(); ++j)
    {
      Piece piece;
      piece.S0 = s0;
      piece.S1 = s1;
      piece.A0 = bounds[j];
      piece.A1 = j + 1 < bounds.size() ? bounds[j + 1] : bounds[0] + 360.0;
      piece.Contact = this->ContactAt(mid, 0.5 * (piece.A0 + piece.A1));
      piece.Label = this->GetLabel(piece.Contact);
      piece.Kind = piece.Contact >= 0 ? ContactPiece : (s0 == 0.0 ? TipPiece : InsulationPiece);
      this->Pieces.push_back(piece);
    }
  }
}

//------------------------------------------------------------------------------
int vtkDBSLeadGeometry::GetLabel(int contact) const
{
  if (contact < -1 || contact >= this->NumberOfContacts)
  {
    return -1;
  }
  return this->LabelBase + 1 + contact;
}

std::string vtkDBSLeadGeometry::GetLabelName(int contact)
{
  if (contact < -1 || contact >= this->NumberOfContacts)
  {
    vtkErrorMacro("GetLabelName: contact " << contact << " is out of range [-1, "
                                           << this->NumberOfContacts - 1 << "]");
    return std::string();
  }
  if (contact < 0)
  {
    return this->LeadName + "/insulation";
  }
  return this->LeadName + "/contact " + this->Model->GetContactName(contact);
}

int vtkDBSLeadGeometry::GetLabel(vtkCollection* leads, int lead, int contact)
{
  if (!leads || lead < 0 || lead >= leads->GetNumberOfItems())
  {
    return -1;
  }
  int base = FirstLeadLabel;
  for (int l = 0; l <= lead; ++l)
  {
    vtkDBSLead* item = vtkDBSLead::SafeDownCast(leads->GetItemAsObject(l));
    if (!item)
    {
      return -1;
    }
    const int n = item->GetNumberOfContacts();
    if (l == lead)
    {
      return contact < -1 || contact >= n ? -1 : base + 1 + contact;
    }
    base += 1 + n;
  }
  return -1;
}

//------------------------------------------------------------------------------
void vtkDBSLeadGeometry::GetTarget(double target[3]) const
{
  Copy(this->Target, target);
}

void vtkDBSLeadGeometry::GetAxis(double axis[3]) const
{
  Copy(this->Axis, axis);
}

void vtkDBSLeadGeometry::GetReferenceDirection(double e1[3]) const
{
  Copy(this->E1, e1);
}

void vtkDBSLeadGeometry::GetSecondDirection(double e2[3]) const
{
  Copy(this->E2, e2);
}

void vtkDBSLeadGeometry::GetTipCentre(double p1[3]) const
{
  Copy(this->P1, p1);
}

double vtkDBSLeadGeometry::GetVolume() const
{
  const double r = this->Radius;
  return M_PI * r * r * this->ShaftLength + 2.0 / 3.0 * M_PI * r * r * r;
}

double vtkDBSLeadGeometry::GetRadiusAt(double s) const
{
  const double r = this->Radius;
  if (s > this->Length)
  {
    return 0.0;
  }
  return s >= r ? r : std::sqrt(std::max(0.0, r * r - (r - s) * (r - s)));
}

void vtkDBSLeadGeometry::GetBounds(double margin, double bounds[6]) const
{
  const glm::dvec3 p1 = Vec(this->P1);
  const glm::dvec3 p2 = p1 + this->ShaftLength * Vec(this->Axis);
  const double r = this->Radius + margin;
  const glm::dvec3 low = glm::min(p1, p2) - glm::dvec3(r);
  const glm::dvec3 high = glm::max(p1, p2) + glm::dvec3(r);
  for (int a = 0; a < 3; ++a)
  {
    bounds[2 * a] = low[a];
    bounds[2 * a + 1] = high[a];
  }
}

//------------------------------------------------------------------------------
void vtkDBSLeadGeometry::WorldToLead(const double point[3], double lead[3]) const
{
  const glm::dvec3 d = Vec(point) - Vec(this->Target);
  const double x = glm::dot(d, Vec(this->E1));
  const double y = glm::dot(d, Vec(this->E2));
  lead[0] = glm::dot(d, Vec(this->Axis));
  lead[1] = std::sqrt(x * x + y * y);
  const double angle = glm::degrees(std::atan2(y, x));
  lead[2] = angle < 0.0 ? angle + 360.0 : angle;
}

void vtkDBSLeadGeometry::LeadToWorld(const double lead[3], double point[3]) const
{
  const double a = glm::radians(lead[2]);
  Store(Vec(this->Target) + lead[0] * Vec(this->Axis) +
      lead[1] * (std::cos(a) * Vec(this->E1) + std::sin(a) * Vec(this->E2)),
    point);
}

void vtkDBSLeadGeometry::GetSurfacePoint(double s, double angleDegrees, double point[3]) const
{
  const double lead[3] = { s, this->GetRadiusAt(s), angleDegrees };
  this->LeadToWorld(lead, point);
}

//------------------------------------------------------------------------------
bool vtkDBSLeadGeometry::IsInside(const double point[3]) const
{
  const glm::dvec3 axis = Vec(this->Axis);
  const glm::dvec3 d = Vec(point) - Vec(this->P1);
  const double t = glm::dot(d, axis);
  const double r = this->Radius;
  if (t < 0.0)
  {
    return glm::dot(d, d) <= r * r;
  }
  if (t > this->ShaftLength)
  {
    return false;
  }
  const glm::dvec3 radial = d - t * axis;
  return glm::dot(radial, radial) <= r * r;
}

int vtkDBSLeadGeometry::ClassifyBall(const double centre[3], double radius) const
{
  const glm::dvec3 axis = Vec(this->Axis);
  const glm::dvec3 d = Vec(centre) - Vec(this->P1);
  const double t = glm::dot(d, axis);
  const double radial = glm::length(d - t * axis);
  const double distance = glm::length(d);
  const double r = this->Radius;
  const double h = radius;
  if (t > this->ShaftLength + h || radial > r + h || (t < 0.0 && distance > r + h))
  {
    return -1;
  }
  if (distance <= r - h || (t >= h && t <= this->ShaftLength - h && radial <= r - h))
  {
    return 1;
  }
  return 0;
}

int vtkDBSLeadGeometry::ContactAt(double s, double angleDegrees) const
{
  return this->Model ? this->Model->FindContact(s, angleDegrees) : -1;
}

int vtkDBSLeadGeometry::GetLabelAt(const double point[3]) const
{
  if (!this->Built || !this->IsInside(point))
  {
    return -1;
  }
  const glm::dvec3 d = Vec(point) - Vec(this->Target);
  const double s = glm::dot(d, Vec(this->Axis));
  double angle =
    glm::degrees(std::atan2(glm::dot(d, Vec(this->E2)), glm::dot(d, Vec(this->E1))));
  angle = angle < 0.0 ? angle + 360.0 : angle;
  return this->GetLabel(this->ContactAt(s, angle));
}

//------------------------------------------------------------------------------
bool vtkDBSLeadGeometry::CheckPiece(int piece, const char* what) const
{
  if (piece < 0 || piece >= this->GetNumberOfPieces())
  {
    vtkErrorMacro(<< what << ": piece " << piece << " is out of range [0, "
                  << this->GetNumberOfPieces() - 1 << "]");
    return false;
  }
  return true;
}

double vtkDBSLeadGeometry::GetPieceStart(int piece) const
{
  return this->CheckPiece(piece, "GetPieceStart") ? this->Pieces[piece].S0
                                                  : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSLeadGeometry::GetPieceEnd(int piece) const
{
  return this->CheckPiece(piece, "GetPieceEnd") ? this->Pieces[piece].S1
                                                : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSLeadGeometry::GetPieceAngleStart(int piece) const
{
  return this->CheckPiece(piece, "GetPieceAngleStart") ? this->Pieces[piece].A0
                                                       : std::numeric_limits<double>::quiet_NaN();
}

double vtkDBSLeadGeometry::GetPieceAngleEnd(int piece) const
{
  return this->CheckPiece(piece, "GetPieceAngleEnd") ? this->Pieces[piece].A1
                                                     : std::numeric_limits<double>::quiet_NaN();
}

int vtkDBSLeadGeometry::GetPieceKind(int piece) const
{
  return this->CheckPiece(piece, "GetPieceKind") ? this->Pieces[piece].Kind : -1;
}

int vtkDBSLeadGeometry::GetPieceContact(int piece) const
{
  return this->CheckPiece(piece, "GetPieceContact") ? this->Pieces[piece].Contact : -1;
}

int vtkDBSLeadGeometry::GetPieceLabel(int piece) const
{
  return this->CheckPiece(piece, "GetPieceLabel") ? this->Pieces[piece].Label : -1;
}

void vtkDBSLeadGeometry::GetPieceCentre(int piece, double point[3]) const
{
  if (!this->CheckPiece(piece, "GetPieceCentre"))
  {
    point[0] = point[1] = point[2] = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  const Piece& p = this->Pieces[piece];
  const double mid = 0.5 * (p.S0 + p.S1);
  const double lead[3] = { mid, 0.5 * this->GetRadiusAt(mid), 0.5 * (p.A0 + p.A1) };
  this->LeadToWorld(lead, point);
}

bool vtkDBSLeadGeometry::PieceContains(
  int piece, double s, double angleDegrees, double axialMargin, double angleMargin) const
{
  if (!this->CheckPiece(piece, "PieceContains"))
  {
    return false;
  }
  const Piece& p = this->Pieces[piece];
  if (s < p.S0 - axialMargin || s > p.S1 + axialMargin)
  {
    return false;
  }
  double a0 = p.A0, a1 = p.A1;
  if (a1 - a0 < 360.0)
  {
    a0 -= angleMargin;
    a1 += angleMargin;
  }
  double a = angleDegrees;
  while (a < a0)
  {
    a += 360.0;
  }
  return a <= a1;
}

int vtkDBSLeadGeometry::FindPiece(const double point[3]) const
{
  const int label = this->GetLabelAt(point);
  if (label < 0)
  {
    return -1;
  }
  double lead[3];
  this->WorldToLead(point, lead);
  // On the solid, s lies in [0, L] up to rounding.
  const double s = std::min(std::max(lead[0], 0.0), this->Length);
  int found = -1;
  for (int i = 0; i < this->GetNumberOfPieces(); ++i)
  {
    if (this->PieceContains(i, s, lead[2], 0.0, 0.0))
    {
      if (this->Pieces[i].Label == label)
      {
        return i;
      }
      found = found < 0 ? i : found;
    }
  }
  return found;
}

//------------------------------------------------------------------------------
void vtkDBSLeadGeometry::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Built: " << this->Built << "\n";
  os << indent << "Lead: " << this->LeadName << "\n";
  os << indent << "Model: " << (this->Model ? this->Model->GetName() : "(none)") << "\n";
  os << indent << "LabelBase: " << this->LabelBase << ", LastLabel: " << this->GetLastLabel()
     << "\n";
  os << indent << "Target: (" << this->Target[0] << ", " << this->Target[1] << ", "
     << this->Target[2] << ") mm, Axis: (" << this->Axis[0] << ", " << this->Axis[1] << ", "
     << this->Axis[2] << ")\n";
  os << indent << "Radius: " << this->Radius << " mm, Length: " << this->Length << " mm\n";
  static const char* kinds[] = { "tip", "insulation", "contact" };
  for (const Piece& p : this->Pieces)
  {
    os << indent << "Piece " << kinds[p.Kind] << " (label " << p.Label << "): s " << p.S0 << "-"
       << p.S1 << " mm";
    if (p.A1 - p.A0 < 360.0)
    {
      os << ", " << p.A0 << "-" << p.A1 << " deg";
    }
    os << "\n";
  }
}
