// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSPostOpCTSource.h"

#include "dbsCheckedSetter.h"

#include "dbsCounterRandom.h"
#include "dbsImageFrame.h"

#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"

#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

vtkStandardNewMacro(vtkDBSPostOpCTSource);

namespace
{
constexpr double Pi = 3.14159265358979323846;
constexpr double TableStep = 0.05;   // mm between centre-line table entries
constexpr double SliceStep = 0.1;    // mm between cross-sections of the solid
constexpr int RingsPerSection = 3;   // equal-area rings of a cross-section
constexpr int PointsPerRing = 12;
constexpr double StreakWidth = 0.5;  // mm, standard deviation across a streak
constexpr double StreakDecay = 10.0; // mm, amplitude * d / (d + rho)
constexpr int StreaksPerSlice = 6;
constexpr int NoiseStream = 11;      // noise stream of dbs::random (the head phantom uses 0-2)
constexpr int StreakStream = 12;

// vtkDBSLead's reference direction (its one home) for a unit axis turned by
// `rotation` degrees; `frame` is a scratch lead without a model.
glm::dvec3 ReferenceDirection(vtkDBSLead* frame, const glm::dvec3& axis, double rotation)
{
  frame->SetTarget(0.0, 0.0, 0.0);
  frame->SetEntry(axis.x, axis.y, axis.z);
  frame->SetRotation(rotation);
  double e1[3];
  frame->GetReferenceDirection(e1);
  return glm::dvec3(e1[0], e1[1], e1[2]);
}
} // namespace

/// A lead's path (arc-length table of the bent centre line) and its solid
/// as weighted point samples.
struct vtkDBSPostOpCTSource::LeadPath
{
  vtkSmartPointer<vtkDBSElectrodeModel> Model;
  glm::dvec3 Tip, Entry, Bow;
  double Rotation = 0.0;
  double Length = 0.0; // total arc length (intracranial + extracranial)
  std::vector<glm::dvec3> Points, Tangents; // every TableStep mm of arc length

  void Build(double extracranial)
  {
    // c(u) = T + u (E - T) + 4 u (1 - u) B, sampled finely in u, then
    // resampled uniformly in arc length.
    const glm::dvec3 chord = this->Entry - this->Tip;
    const int n = std::max(200, static_cast<int>(glm::length(chord) / 0.005));
    std::vector<double> s(n + 1, 0.0);
    std::vector<glm::dvec3> c(n + 1);
    for (int i = 0; i <= n; ++i)
    {
      const double u = static_cast<double>(i) / n;
      c[i] = this->Tip + u * chord + 4.0 * u * (1.0 - u) * this->Bow;
      if (i > 0)
      {
        s[i] = s[i - 1] + glm::length(c[i] - c[i - 1]);
      }
    }
    const double inside = s[n];
    const glm::dvec3 endTangent = glm::normalize(chord - 4.0 * this->Bow);
    this->Length = inside + extracranial;
    const int m = static_cast<int>(std::ceil(this->Length / TableStep)) + 1;
    this->Points.resize(m);
    this->Tangents.resize(m);
    int seg = 0;
    for (int j = 0; j < m; ++j)
    {
      const double sj = std::min(j * TableStep, this->Length);
      if (sj <= inside)
      {
        while (seg < n - 1 && s[seg + 1] < sj)
        {
          ++seg;
        }
        const double f = (sj - s[seg]) / std::max(s[seg + 1] - s[seg], 1e-12);
        this->Points[j] = c[seg] + f * (c[seg + 1] - c[seg]);
        const double u = (seg + f) / n;
        this->Tangents[j] = glm::normalize(chord + (4.0 - 8.0 * u) * this->Bow);
      }
      else
      {
        this->Points[j] = this->Entry + (sj - inside) * endTangent;
        this->Tangents[j] = endTangent;
      }
    }
  }

  void At(double s, glm::dvec3& p, glm::dvec3& t) const
  {
    const double x = std::clamp(s, 0.0, this->Length) / TableStep;
    const int i = std::min(static_cast<int>(x), static_cast<int>(this->Points.size()) - 2);
    const double f = x - i;
    p = (1.0 - f) * this->Points[i] + f * this->Points[i + 1];
    t = glm::normalize((1.0 - f) * this->Tangents[i] + f * this->Tangents[i + 1]);
  }

  double LastContactEnd() const
  {
    double end = 0.0;
    for (int k = 0; k < this->Model->GetNumberOfContacts(); ++k)
    {
      end = std::max(end, this->Model->GetContactEnd(k));
    }
    return end;
  }

  double FirstContactStart() const
  {
    double start = std::numeric_limits<double>::infinity();
    for (int k = 0; k < this->Model->GetNumberOfContacts(); ++k)
    {
      start = std::min(start, this->Model->GetContactStart(k));
    }
    return start;
  }
};

namespace
{
using LeadPath = vtkDBSPostOpCTSource::LeadPath;

// Densities and marker of the solid (HU above tissue).
struct Material
{
  double Contact, Shaft, Tip, Marker, MarkerStart, MarkerEnd, MarkerHalfArc;
};

double Density(const LeadPath& lead, const Material& m, double firstStart, double s, double angle)
{
  if (lead.Model->FindContact(s, angle) >= 0)
  {
    return m.Contact;
  }
  if (lead.Model->GetSegmentsPerRing() > 1 && s >= m.MarkerStart && s <= m.MarkerEnd)
  {
    double a = std::fmod(angle, 360.0);
    a = a > 180.0 ? a - 360.0 : (a < -180.0 ? a + 360.0 : a);
    if (std::abs(a) <= m.MarkerHalfArc)
    {
      return m.Marker;
    }
  }
  return s < firstStart ? m.Tip : m.Shaft;
}

// The solid of a lead as weighted points (HU * mm^3), grouped by cross-section.
struct SolidSamples
{
  std::vector<glm::dvec3> Points;
  std::vector<double> Weights;
  std::vector<glm::dvec3> Centres; // every SliceStep mm: cross-section centres
  int PerSection = RingsPerSection * PointsPerRing;
};

SolidSamples SampleSolid(const LeadPath& lead, const Material& m)
{
  SolidSamples out;
  const double r = lead.Model->GetRadius();
  const double firstStart = lead.FirstContactStart();
  const int sections = static_cast<int>(lead.Length / SliceStep);
  vtkNew<vtkDBSLead> frame;
  out.Points.reserve(static_cast<size_t>(sections) * out.PerSection);
  for (int i = 0; i < sections; ++i)
  {
    const double s = (i + 0.5) * SliceStep;
    const double rho = s < r ? std::sqrt(std::max(0.0, r * r - (r - s) * (r - s))) : r;
    glm::dvec3 c, t;
    lead.At(s, c, t);
    const glm::dvec3 e1 = ReferenceDirection(frame, t, lead.Rotation);
    const glm::dvec3 e2 = glm::cross(t, e1);
    // Angles are measured from the rotated reference direction, as in vtkDBSLead.
    const double area = Pi * rho * rho / out.PerSection;
    out.Centres.push_back(c);
    for (int ring = 0; ring < RingsPerSection; ++ring)
    {
      const double radius = rho * std::sqrt((ring + 0.5) / RingsPerSection);
      for (int q = 0; q < PointsPerRing; ++q)
      {
        const double angle = (q + 0.5 + 0.5 * ring) * 360.0 / PointsPerRing;
        const double a = angle * Pi / 180.0;
        out.Points.push_back(c + radius * (std::cos(a) * e1 + std::sin(a) * e2));
        out.Weights.push_back(Density(lead, m, firstStart, s, angle) * area * SliceStep);
      }
    }
  }
  return out;
}

using dbs::ImageFrame;

// Adds the PSF-blurred solid of one lead to `metal` (HU).
void BlurSolid(const SolidSamples& solid, const ImageFrame& f, const double sigma[3],
  std::vector<float>& metal)
{
  const double cutoff = 4.0 * std::max({ sigma[0], sigma[1], sigma[2] }) + 0.5;
  glm::dvec3 lo(1e300), hi(-1e300);
  for (const glm::dvec3& p : solid.Points)
  {
    const glm::dvec3 q = f.Index(p);
    lo = glm::min(lo, q);
    hi = glm::max(hi, q);
  }
  int range[6];
  for (int a = 0; a < 3; ++a)
  {
    const double margin = cutoff / f.Spacing[a];
    range[2 * a] = std::max(f.Extent[2 * a], static_cast<int>(std::floor(lo[a] - margin)));
    range[2 * a + 1] = std::min(f.Extent[2 * a + 1], static_cast<int>(std::ceil(hi[a] + margin)));
    if (range[2 * a] > range[2 * a + 1])
    {
      return; // the lead is outside the image
    }
  }
  // Coarse centres every 1 mm to find the sections near a voxel quickly.
  const int stride = static_cast<int>(std::lround(1.0 / SliceStep));
  const int sections = static_cast<int>(solid.Centres.size());
  const double norm = 1.0 / (std::pow(2.0 * Pi, 1.5) * sigma[0] * sigma[1] * sigma[2]);
  const glm::dvec3 inv2(
    0.5 / (sigma[0] * sigma[0]), 0.5 / (sigma[1] * sigma[1]), 0.5 / (sigma[2] * sigma[2]));
  const glm::dmat3 toImage = glm::transpose(f.D);
  const int ny = range[3] - range[2] + 1;
  const int nz = range[5] - range[4] + 1;
  vtkSMPTools::For(0, static_cast<vtkIdType>(ny) * nz, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType row = begin; row < end; ++row)
    {
      const int j = range[2] + static_cast<int>(row % ny);
      const int k = range[4] + static_cast<int>(row / ny);
      for (int i = range[0]; i <= range[1]; ++i)
      {
        const glm::dvec3 x = f.World(i, j, k);
        double best = 1e300;
        int nearest = 0;
        for (int c = 0; c < sections; c += stride)
        {
          const glm::dvec3 d = x - solid.Centres[c];
          const double d2 = glm::dot(d, d);
          if (d2 < best)
          {
            best = d2;
            nearest = c;
          }
        }
        const double reach = cutoff + 1.0;
        if (std::sqrt(best) > reach + 0.5)
        {
          continue;
        }
        const int c0 = std::max(0, nearest - static_cast<int>((reach + 1.0) / SliceStep));
        const int c1 = std::min(sections - 1, nearest + static_cast<int>((reach + 1.0) / SliceStep));
        double sum = 0.0;
        for (int c = c0; c <= c1; ++c)
        {
          const size_t base = static_cast<size_t>(c) * solid.PerSection;
          for (int q = 0; q < solid.PerSection; ++q)
          {
            const glm::dvec3 d = toImage * (x - solid.Points[base + q]);
            const double e = d.x * d.x * inv2.x + d.y * d.y * inv2.y + d.z * d.z * inv2.z;
            if (e < 8.0)
            {
              sum += solid.Weights[base + q] * std::exp(-e);
            }
          }
        }
        metal[f.Offset(i, j, k)] += static_cast<float>(sum * norm);
      }
    }
  });
}

// Adds the streaks of one lead to `metal`: in each slice k of the third
// axis the lead crosses, lines through the crossing point.
void AddStreaks(const LeadPath& lead, int leadIndex, const ImageFrame& f, double amplitude,
  unsigned int seed, std::vector<float>& metal)
{
  if (amplitude <= 0.0)
  {
    return;
  }
  // Continuous slice index of every table point of the lead.
  std::vector<glm::dvec3> index(lead.Points.size());
  for (size_t p = 0; p < lead.Points.size(); ++p)
  {
    index[p] = f.Index(lead.Points[p]);
  }
  const int nz = f.Extent[5] - f.Extent[4] + 1;
  vtkSMPTools::For(0, nz, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType kk = begin; kk < end; ++kk)
    {
      const int k = f.Extent[4] + static_cast<int>(kk);
      bool found = false;
      glm::dvec2 cross(0.0);
      for (size_t p = 1; p < index.size() && !found; ++p)
      {
        const double z0 = index[p - 1].z - k, z1 = index[p].z - k;
        if ((z0 <= 0.0 && z1 > 0.0) || (z0 > 0.0 && z1 <= 0.0))
        {
          const double t = z0 / (z0 - z1);
          cross = glm::dvec2(index[p - 1].x + t * (index[p].x - index[p - 1].x),
            index[p - 1].y + t * (index[p].y - index[p - 1].y));
          found = true;
        }
      }
      if (!found)
      {
        continue;
      }
      double angle[StreaksPerSlice];
      for (int q = 0; q < StreaksPerSlice; ++q)
      {
        const std::uint64_t key = (static_cast<std::uint64_t>(seed) << 40) ^
          (static_cast<std::uint64_t>(StreakStream) << 32) ^
          (static_cast<std::uint64_t>(leadIndex) << 24) ^ (static_cast<std::uint64_t>(k) << 4) ^
          static_cast<std::uint64_t>(q);
        angle[q] = Pi * dbs::random::Uniform(key);
      }
      for (int j = f.Extent[2]; j <= f.Extent[3]; ++j)
      {
        for (int i = f.Extent[0]; i <= f.Extent[1]; ++i)
        {
          const double dx = (i - cross.x) * f.Spacing[0];
          const double dy = (j - cross.y) * f.Spacing[1];
          const double rho = std::sqrt(dx * dx + dy * dy);
          const double theta = std::atan2(dy, dx);
          double v = 0.0;
          for (int q = 0; q < StreaksPerSlice; ++q)
          {
            const double off = rho * std::sin(theta - angle[q]);
            v += ((q % 2) ? -1.0 : 1.0) * std::exp(-off * off / (2.0 * StreakWidth * StreakWidth));
          }
          metal[f.Offset(i, j, k)] += static_cast<float>(amplitude * v * StreakDecay / (StreakDecay + rho));
        }
      }
    }
  });
}

template <class T>
void Compose(const T* in, const std::vector<float>& metal, vtkIdType n, double noise,
  unsigned int seed, double maximum, short* out)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      double v = static_cast<double>(in[i]) + metal[i];
      if (noise > 0.0)
      {
        double n1, n2;
        dbs::random::Normals(seed, NoiseStream, i, n1, n2);
        v += noise * n1;
      }
      v = std::isfinite(v) ? std::clamp(v, -1024.0, maximum) : -1024.0;
      out[i] = static_cast<short>(std::lround(v));
    }
  });
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSPostOpCTSource::vtkDBSPostOpCTSource()
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(1);
}

//------------------------------------------------------------------------------
vtkDBSPostOpCTSource::~vtkDBSPostOpCTSource() = default;


//------------------------------------------------------------------------------
// Setters that refuse a value outside their range (dbsCheckedSetter.h).
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, ContactHU, double, 0.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, ShaftHU, double, 0.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, TipHU, double, 0.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, MarkerHU, double, 0.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, MarkerGap, double, 0.0, 10.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, MarkerLength, double, 0.1, 10.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, MarkerArc, double, 10.0, 350.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, InPlaneFWHM, double, 0.05, 5.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, SliceFWHM, double, 0.0, 10.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, StreakHU, double, 0.0, 2000.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, NoiseHU, double, 0.0, 500.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, MaximumHU, double, 1000.0, 32767.0)
DBS_CHECKED_SETTER(vtkDBSPostOpCTSource, ExtracranialLength, double, 0.0, 100.0)

//------------------------------------------------------------------------------
int vtkDBSPostOpCTSource::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSPostOpCTSource::AddLead(const char* model, const double tip[3], const double entry[3],
  const double bow[3], double rotationDeg)
{
  for (int a = 0; a < 3; ++a)
  {
    if (!std::isfinite(tip[a]) || !std::isfinite(entry[a]) || !std::isfinite(bow[a]))
    {
      vtkErrorMacro("AddLead: tip, entry and bow must be finite.");
      return -1;
    }
  }
  if (!std::isfinite(rotationDeg) || std::abs(rotationDeg) > 360.0)
  {
    vtkErrorMacro("AddLead: rotation " << rotationDeg << " deg is outside [-360, 360].");
    return -1;
  }
  auto lead = std::make_shared<LeadPath>();
  lead->Model = vtkSmartPointer<vtkDBSElectrodeModel>::New();
  if (!model || !lead->Model->Load(model))
  {
    vtkErrorMacro("AddLead: " << lead->Model->GetErrorMessage());
    return -1;
  }
  lead->Tip = glm::dvec3(tip[0], tip[1], tip[2]);
  lead->Entry = glm::dvec3(entry[0], entry[1], entry[2]);
  const glm::dvec3 chord = lead->Entry - lead->Tip;
  const double length = glm::length(chord);
  if (!(length >= 20.0))
  {
    vtkErrorMacro("AddLead: the lead is " << length << " mm long; at least 20 mm are needed.");
    return -1;
  }
  const glm::dvec3 axis = chord / length;
  const glm::dvec3 b(bow[0], bow[1], bow[2]);
  lead->Bow = b - glm::dot(b, axis) * axis;
  if (glm::length(lead->Bow) > 0.25 * length)
  {
    vtkErrorMacro("AddLead: the bow " << glm::length(lead->Bow) << " mm exceeds a quarter of the "
                                      << length << " mm lead.");
    return -1;
  }
  lead->Rotation = rotationDeg;
  lead->Build(this->ExtracranialLength);
  this->Leads.push_back(lead);
  this->Modified();
  return static_cast<int>(this->Leads.size()) - 1;
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::RemoveAllLeads()
{
  if (!this->Leads.empty())
  {
    this->Leads.clear();
    this->Modified();
  }
}

//------------------------------------------------------------------------------
const vtkDBSPostOpCTSource::LeadPath* vtkDBSPostOpCTSource::CheckLead(int lead) const
{
  if (lead < 0 || lead >= static_cast<int>(this->Leads.size()))
  {
    vtkErrorMacro("Lead " << lead << " is out of range [0, " << this->Leads.size() << ").");
    return nullptr;
  }
  return this->Leads[lead].get();
}

//------------------------------------------------------------------------------
const char* vtkDBSPostOpCTSource::GetLeadModel(int lead) const
{
  const LeadPath* l = this->CheckLead(lead);
  return l ? l->Model->GetName() : "";
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::GetTip(int lead, double tip[3]) const
{
  const LeadPath* l = this->CheckLead(lead);
  for (int a = 0; a < 3; ++a)
  {
    tip[a] = l ? l->Tip[a] : std::numeric_limits<double>::quiet_NaN();
  }
}

//------------------------------------------------------------------------------
double vtkDBSPostOpCTSource::GetLeadLength(int lead) const
{
  const LeadPath* l = this->CheckLead(lead);
  return l ? l->Length : std::numeric_limits<double>::quiet_NaN();
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::GetCentreLinePoint(
  int lead, double s, double point[3], double tangent[3]) const
{
  const LeadPath* l = this->CheckLead(lead);
  glm::dvec3 p(std::numeric_limits<double>::quiet_NaN()), t(p);
  if (l)
  {
    l->At(s, p, t);
  }
  for (int a = 0; a < 3; ++a)
  {
    point[a] = p[a];
    tangent[a] = t[a];
  }
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::GetCentreLine(int lead, double step, vtkPoints* points) const
{
  const LeadPath* l = this->CheckLead(lead);
  if (!l || !points || !(step > 0.0))
  {
    return;
  }
  points->Reset();
  for (double s = 0.0; s <= l->Length + 1e-9; s += step)
  {
    glm::dvec3 p, t;
    l->At(s, p, t);
    points->InsertNextPoint(p.x, p.y, p.z);
  }
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::GetContactCentre(int lead, int contact, double centre[3]) const
{
  const LeadPath* l = this->CheckLead(lead);
  glm::dvec3 p(std::numeric_limits<double>::quiet_NaN()), t(p);
  if (l && contact >= 0 && contact < l->Model->GetNumberOfContacts())
  {
    l->At(0.5 * (l->Model->GetContactStart(contact) + l->Model->GetContactEnd(contact)), p, t);
  }
  else if (l)
  {
    vtkErrorMacro("Contact " << contact << " is out of range for " << l->Model->GetName() << ".");
  }
  for (int a = 0; a < 3; ++a)
  {
    centre[a] = p[a];
  }
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::GetMarkerDirection(int lead, double direction[3]) const
{
  const LeadPath* l = this->CheckLead(lead);
  glm::dvec3 d(0.0);
  if (l && l->Model->GetSegmentsPerRing() > 1)
  {
    glm::dvec3 p, t;
    l->At(l->LastContactEnd() + this->MarkerGap + 0.5 * this->MarkerLength, p, t);
    vtkNew<vtkDBSLead> frame;
    d = ReferenceDirection(frame, t, l->Rotation);
  }
  for (int a = 0; a < 3; ++a)
  {
    direction[a] = d[a];
  }
}

//------------------------------------------------------------------------------
double vtkDBSPostOpCTSource::GetLeadRotation(int lead) const
{
  const LeadPath* l = this->CheckLead(lead);
  return l ? l->Rotation : std::numeric_limits<double>::quiet_NaN();
}

//------------------------------------------------------------------------------
int vtkDBSPostOpCTSource::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  vtkDataObject::SetPointDataActiveScalarInfo(outputVector->GetInformationObject(0), VTK_SHORT, 1);
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSPostOpCTSource::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  vtkDataArray* scalars = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!scalars || scalars->GetNumberOfComponents() != 1 || input->GetDataDimension() != 3)
  {
    vtkErrorMacro("The input must be a 3-D CT image with one scalar component (HU).");
    return 0;
  }
  const ImageFrame f(input);
  const vtkIdType n = scalars->GetNumberOfTuples();
  std::vector<float> metal(static_cast<size_t>(n), 0.0f);

  // PSF: Gaussian sigmas along the image axes (FWHM / 2.3548), plus the box
  // averaging of a voxel (h^2 / 12).
  const double fwhm[3] = { this->InPlaneFWHM, this->InPlaneFWHM,
    this->SliceFWHM > 0.0 ? this->SliceFWHM : f.Spacing[2] };
  double sigma[3];
  for (int a = 0; a < 3; ++a)
  {
    const double g = fwhm[a] / 2.354820045;
    sigma[a] = std::sqrt(g * g + f.Spacing[a] * f.Spacing[a] / 12.0);
  }
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    const LeadPath& lead = *this->Leads[l];
    const double lastEnd = lead.LastContactEnd();
    const Material m{ this->ContactHU, this->ShaftHU, this->TipHU, this->MarkerHU,
      lastEnd + this->MarkerGap, lastEnd + this->MarkerGap + this->MarkerLength,
      0.5 * this->MarkerArc };
    BlurSolid(SampleSolid(lead, m), f, sigma, metal);
    this->UpdateProgress((l + 0.5) / std::max<size_t>(1, this->Leads.size()) * 0.9);
    if (this->AbortExecute)
    {
      vtkErrorMacro("Aborted while drawing lead " << l << ".");
      return 0;
    }
    AddStreaks(lead, static_cast<int>(l), f, this->StreakHU, this->Seed, metal);
    this->UpdateProgress((l + 1.0) / std::max<size_t>(1, this->Leads.size()) * 0.9);
  }
  output->SetExtent(const_cast<int*>(f.Extent));
  output->SetOrigin(f.Origin);
  output->SetSpacing(f.Spacing);
  output->SetDirectionMatrix(input->GetDirectionMatrix());
  output->AllocateScalars(VTK_SHORT, 1);
  output->GetPointData()->GetScalars()->SetName("PostOpCT");
  short* out = static_cast<short*>(output->GetScalarPointer());
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(Compose(static_cast<const VTK_TT*>(scalars->GetVoidPointer(0)), metal, n,
      this->NoiseHU, this->Seed, this->MaximumHU, out));
    default:
      vtkErrorMacro("Unsupported input scalar type " << scalars->GetDataTypeAsString() << ".");
      return 0;
  }
  this->UpdateProgress(1.0);
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSPostOpCTSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Leads: " << this->Leads.size() << "\n";
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    const LeadPath& p = *this->Leads[l];
    os << indent << "  " << p.Model->GetName() << " tip (" << p.Tip.x << ", " << p.Tip.y << ", "
       << p.Tip.z << ") bow " << glm::length(p.Bow) << " mm, rotation " << p.Rotation << "\n";
  }
  os << indent << "ContactHU: " << this->ContactHU << "\n";
  os << indent << "ShaftHU: " << this->ShaftHU << "\n";
  os << indent << "TipHU: " << this->TipHU << "\n";
  os << indent << "MarkerHU: " << this->MarkerHU << "\n";
  os << indent << "MarkerGap: " << this->MarkerGap << "\n";
  os << indent << "MarkerLength: " << this->MarkerLength << "\n";
  os << indent << "MarkerArc: " << this->MarkerArc << "\n";
  os << indent << "InPlaneFWHM: " << this->InPlaneFWHM << "\n";
  os << indent << "SliceFWHM: " << this->SliceFWHM << "\n";
  os << indent << "StreakHU: " << this->StreakHU << "\n";
  os << indent << "NoiseHU: " << this->NoiseHU << "\n";
  os << indent << "MaximumHU: " << this->MaximumHU << "\n";
  os << indent << "ExtracranialLength: " << this->ExtracranialLength << "\n";
  os << indent << "Seed: " << this->Seed << "\n";
}
