// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSLeadReconstruction.h"

#include "dbsCheckedSetter.h"
#include "dbsContactPattern.h"
#include "dbsLeadCentreLine.h"
#include "dbsMetalComponents.h"

#include "dbsImageFrame.h"
#include "dbsTissueStatistics.h"

#include "vtkCellArray.h"
#include "vtkCellData.h"
#include "vtkDBSElectrodeModel.h"
#include "vtkDBSLead.h"
#include "vtkDataArray.h"
#include "vtkDoubleArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkPoints.h"
#include "vtkPolyData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkStringArray.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

vtkStandardNewMacro(vtkDBSLeadReconstruction);

namespace
{
using dbs::ImageFrame;
using dbs::ImageSampler;
using Curve = dbs::CentreLine;
using Component = dbs::MetalComponent;
using dbs::NormalPlane;
using dbs::RingMedian;
using Result = vtkDBSLeadReconstruction::Result;
constexpr double Pi = 3.14159265358979323846;
constexpr double NaN = std::numeric_limits<double>::quiet_NaN();
constexpr double BoneHU = 300.0;          // voxels above it feed the bone percentile
constexpr double BonePercentile = 0.99;   // B of the threshold
constexpr double InSkullHU = 400.0;       // ring median: the curve is in bone
constexpr double OutOfSkullHU = 200.0;    // ... and has left it
constexpr double RingRadius = 5.0;        // mm around the curve for the skull test
constexpr double PastSkull = 5.0;         // mm fitted past the skull
constexpr double ProfileStep = 0.1;       // mm between profile samples
constexpr double ProfileRadius = 0.4;     // mm: the profile averages a small disk
constexpr double TipSearch = 1.5;         // mm around the artefact end for the model fit
constexpr double TipSearchStep = 0.05;    // mm
constexpr double OrientationSpreadFactor = 3.0;
constexpr double SaturatedWarning = 0.1; // metal voxels at the image maximum: a clamping scanner
constexpr double AmbiguousRatio = 1.25;   // next model's residual within 25 %: ambiguous

std::string Format(double v, int digits = 1)
{
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

} // namespace

//------------------------------------------------------------------------------
// Setters that refuse a value outside their range (dbsCheckedSetter.h).
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MetalThreshold, double, 0.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MetalFraction, double, 0.01, 0.9)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MinimumMetalContrast, double, 100.0, 100000.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MinimumLength, double, 2.0, 500.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MaximumRadius, double, 0.5, 20.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MergeDistance, double, 0.0, 10.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, PolynomialDegree, int, 1, 6)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, Iterations, int, 1, 10)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, SampleStep, double, 0.1, 5.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, CrossSectionRadius, double, 0.5, 10.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MarkerGap, double, 0.0, 10.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MarkerLength, double, 0.1, 10.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MarkerArc, double, 10.0, 350.0)
DBS_CHECKED_SETTER(vtkDBSLeadReconstruction, MaximumOrientationSpacing, double, 0.1, 5.0)

//------------------------------------------------------------------------------
vtkDBSLeadReconstruction::vtkDBSLeadReconstruction()
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(1);
}

//------------------------------------------------------------------------------
vtkDBSLeadReconstruction::~vtkDBSLeadReconstruction() = default;

//------------------------------------------------------------------------------
void vtkDBSLeadReconstruction::SetModelName(const char* name)
{
  const std::string value = name ? name : "";
  if (!value.empty())
  {
    vtkNew<vtkDBSElectrodeModel> model;
    if (!model->Load(value))
    {
      vtkErrorMacro("ModelName: " << model->GetErrorMessage());
      return;
    }
  }
  if (value != this->ModelName)
  {
    this->ModelName = value;
    this->Modified();
  }
}

//------------------------------------------------------------------------------
int vtkDBSLeadReconstruction::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

//------------------------------------------------------------------------------
const vtkDBSLeadReconstruction::Result* vtkDBSLeadReconstruction::CheckLead(int lead) const
{
  if (lead < 0 || lead >= static_cast<int>(this->Leads.size()))
  {
    vtkErrorMacro("Lead " << lead << " is out of range [0, " << this->Leads.size() << ").");
    return nullptr;
  }
  return &this->Leads[lead];
}

namespace
{
void Copy3(const double* from, double to[3])
{
  for (int a = 0; a < 3; ++a)
  {
    to[a] = from ? from[a] : NaN;
  }
}
}

void vtkDBSLeadReconstruction::GetTip(int lead, double tip[3]) const
{
  const Result* r = this->CheckLead(lead);
  Copy3(r ? r->Tip : nullptr, tip);
}
void vtkDBSLeadReconstruction::GetAxis(int lead, double axis[3]) const
{
  const Result* r = this->CheckLead(lead);
  Copy3(r ? r->Axis : nullptr, axis);
}
void vtkDBSLeadReconstruction::GetEnd(int lead, double end[3]) const
{
  const Result* r = this->CheckLead(lead);
  Copy3(r ? r->End : nullptr, end);
}
double vtkDBSLeadReconstruction::GetTrajectoryLength(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Length : NaN;
}
double vtkDBSLeadReconstruction::GetArtefactEnd(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->ArtefactEnd : NaN;
}
const char* vtkDBSLeadReconstruction::GetLeadModel(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Model.c_str() : "";
}
double vtkDBSLeadReconstruction::GetModelResidual(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Residual : NaN;
}
int vtkDBSLeadReconstruction::GetNumberOfContacts(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? static_cast<int>(r->Contacts.size() / 3) : 0;
}
void vtkDBSLeadReconstruction::GetContactCentre(int lead, int contact, double centre[3]) const
{
  const Result* r = this->CheckLead(lead);
  if (r && (contact < 0 || 3 * contact >= static_cast<int>(r->Contacts.size())))
  {
    vtkErrorMacro("Contact " << contact << " is out of range for lead " << lead << ".");
    r = nullptr;
  }
  Copy3(r ? r->Contacts.data() + 3 * contact : nullptr, centre);
}
double vtkDBSLeadReconstruction::GetRotation(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Rotation : NaN;
}
bool vtkDBSLeadReconstruction::GetOrientationResolved(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Resolved : false;
}
bool vtkDBSLeadReconstruction::GetLeavesImage(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->LeavesImage : false;
}
const char* vtkDBSLeadReconstruction::GetLeadNote(int lead) const
{
  const Result* r = this->CheckLead(lead);
  return r ? r->Note.c_str() : "";
}
const char* vtkDBSLeadReconstruction::GetRejectedNote(int k) const
{
  if (k < 0 || k >= static_cast<int>(this->Rejected.size()))
  {
    vtkErrorMacro("Rejected component " << k << " is out of range.");
    return "";
  }
  return this->Rejected[k].c_str();
}

namespace
{
// The filter's parameters, as the steps read them.
struct Params
{
  double MinimumLength, MaximumRadius, SampleStep, CrossSectionRadius, MarkerGap, MarkerLength,
    MarkerArc, MaximumOrientationSpacing;
  int PolynomialDegree, Iterations;
};

// What the principal axis analysis of a component finds.
struct Candidate
{
  glm::dvec3 Centre{ 0.0 }, Axis{ 0.0, 0.0, 1.0 }; // axis from the deep end outwards
  double Lo = 0.0, Hi = 0.0;                       // projections of the deep and far ends
  double Radius = 0.0;                             // equivalent radius (mm)
  bool DeepCut = false, FarCut = false;            // touches the image border there
};

Candidate Analyse(const ImageFrame& f, const std::vector<float>& v, double t,
  const Component& c, const glm::dvec3& head)
{
  Candidate out;
  const int nx = f.Size(0), ny = f.Size(1);
  auto world = [&](vtkIdType id, int& i, int& j, int& k) {
    i = f.Extent[0] + static_cast<int>(id % nx);
    j = f.Extent[2] + static_cast<int>((id / nx) % ny);
    k = f.Extent[4] + static_cast<int>(id / (static_cast<vtkIdType>(nx) * ny));
    return f.World(i, j, k);
  };
  double wsum = 0.0;
  int i, j, k;
  for (vtkIdType id : c.Voxels)
  {
    const double w = v[id] - t + 1.0;
    out.Centre += w * world(id, i, j, k);
    wsum += w;
  }
  out.Centre /= wsum;
  // Principal axis: power iteration on the weighted covariance.
  glm::dmat3 cov(0.0);
  for (vtkIdType id : c.Voxels)
  {
    const double w = v[id] - t + 1.0;
    const glm::dvec3 d = world(id, i, j, k) - out.Centre;
    cov += w * glm::outerProduct(d, d);
  }
  glm::dvec3 axis(0.3, 0.5, 0.8);
  for (int it = 0; it < 100; ++it)
  {
    axis = glm::normalize(cov * axis);
  }
  double lo = 1e300, hi = -1e300;
  for (vtkIdType id : c.Voxels)
  {
    const double u = glm::dot(world(id, i, j, k) - out.Centre, axis);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  // The deep end is the end nearer the head's centre.
  if (glm::length(out.Centre + hi * axis - head) < glm::length(out.Centre + lo * axis - head))
  {
    axis = -axis;
    std::swap(lo, hi);
    lo = -lo;
    hi = -hi;
  }
  if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(axis.x))
  {
    lo = hi = 0.0; // a single voxel (or one plane of them) has no axis
    axis = glm::dvec3(0.0, 0.0, 1.0);
  }
  out.Axis = axis;
  out.Lo = lo;
  out.Hi = hi;
  const double length = std::max(hi - lo, 1e-6);
  const double voxel = f.Spacing[0] * f.Spacing[1] * f.Spacing[2];
  out.Radius = std::sqrt(c.Voxels.size() * voxel / (Pi * length));
  for (vtkIdType id : c.Voxels)
  {
    const glm::dvec3 p = world(id, i, j, k);
    if (f.OnBorder(i, j, k))
    {
      const double u = glm::dot(p - out.Centre, axis);
      (u - lo < 0.25 * length ? out.DeepCut : out.FarCut) = true;
    }
  }
  return out;
}

// The intensity-weighted centroid of the cross-section normal to t at p
// (weights I - T where I >= T); false when no voxel there is metal.
bool CrossSectionCentroid(const ImageSampler& sample, const glm::dvec3& p, const glm::dvec3& t,
  double radius, double step, double threshold, glm::dvec3& centroid)
{
  glm::dvec3 u, v;
  NormalPlane(t, u, v);
  const int n = static_cast<int>(std::ceil(radius / step));
  glm::dvec3 sum(0.0);
  double wsum = 0.0;
  for (int b = -n; b <= n; ++b)
  {
    for (int a = -n; a <= n; ++a)
    {
      const double x = a * step, y = b * step;
      if (x * x + y * y > radius * radius)
      {
        continue;
      }
      const glm::dvec3 q = p + x * u + y * v;
      const double w = sample(q) - threshold;
      if (w > 0.0)
      {
        sum += w * q;
        wsum += w;
      }
    }
  }
  if (!(wsum > 0.0))
  {
    return false;
  }
  centroid = sum / wsum;
  return true;
}

// PaCER-like refinement: centroids of cross-sections along the current
// curve, a polynomial in arc length through them, repeated. The fitted part
// ends PastSkull mm after the curve leaves the skull (when it does).
bool FitTrajectory(const Params& P, const ImageFrame& f, const std::vector<float>& v,
  const ImageSampler& sample, double t, const Component& comp, const Candidate& cand,
  Curve& curve, bool& pastSkull)
{
  // Start: slab centroids along the principal axis.
  const double step = P.SampleStep;
  const int nx = f.Size(0), ny = f.Size(1);
  const int slabs = std::max(2, static_cast<int>((cand.Hi - cand.Lo) / step) + 1);
  std::vector<glm::dvec3> sum(slabs, glm::dvec3(0.0));
  std::vector<double> wsum(slabs, 0.0);
  for (vtkIdType id : comp.Voxels)
  {
    const int i = f.Extent[0] + static_cast<int>(id % nx);
    const int j = f.Extent[2] + static_cast<int>((id / nx) % ny);
    const int k = f.Extent[4] + static_cast<int>(id / (static_cast<vtkIdType>(nx) * ny));
    const glm::dvec3 p = f.World(i, j, k);
    const double u = glm::dot(p - cand.Centre, cand.Axis) - cand.Lo;
    const int slab = std::clamp(static_cast<int>(u / step), 0, slabs - 1);
    const double w = v[id] - t + 1.0;
    sum[slab] += w * p;
    wsum[slab] += w;
  }
  std::vector<double> us;
  std::vector<glm::dvec3> qs;
  for (int b = 0; b < slabs; ++b)
  {
    if (wsum[b] > 0.0)
    {
      us.push_back(b * step);
      qs.push_back(sum[b] / wsum[b]);
    }
  }
  if (!dbs::FitPolynomialCentreLine(us, qs, P.PolynomialDegree, curve))
  {
    return false;
  }
  const double planeStep = std::max(0.15, 0.5 * std::min({ f.Spacing[0], f.Spacing[1], f.Spacing[2] }));
  double fitEnd = std::numeric_limits<double>::infinity();
  pastSkull = false;
  for (int it = 0; it < P.Iterations; ++it)
  {
    const double length = std::min(curve.Length(), fitEnd);
    us.clear();
    qs.clear();
    for (double s = -2.0; s <= length + 1e-9; s += step)
    {
      glm::dvec3 c;
      if (CrossSectionCentroid(sample, curve.Point(s), curve.Tangent(s), P.CrossSectionRadius,
            planeStep, t, c))
      {
        us.push_back(s);
        qs.push_back(c);
      }
    }
    Curve next;
    if (us.size() < 8 || !dbs::FitPolynomialCentreLine(us, qs, P.PolynomialDegree, next))
    {
      return false;
    }
    curve = next;
    if (it == 0)
    {
      // Where the curve leaves the skull: the CT on a ring around it turns
      // from bone to soft tissue or air.
      bool inBone = false;
      for (double s = 10.0; s <= curve.Length(); s += step)
      {
        const double m = RingMedian(sample, curve, s, RingRadius);
        if (m > InSkullHU)
        {
          inBone = true;
        }
        else if (inBone && m < OutOfSkullHU)
        {
          fitEnd = s + PastSkull;
          pastSkull = true;
          break;
        }
      }
    }
  }
  if (pastSkull && curve.Length() > fitEnd)
  {
    curve.P.resize(static_cast<size_t>(fitEnd / Curve::Step) + 1);
  }
  return true;
}

// The artefact's end: where the profile along the curve, coming from the
// tissue beyond the deep end, reaches half-way to the distal peak.
bool ArtefactEnd(const std::vector<double>& s, const std::vector<double>& profile, double& end)
{
  double peak = -1e300;
  std::vector<double> background;
  for (size_t i = 0; i < s.size(); ++i)
  {
    if (s[i] >= -2.0 && s[i] <= 6.0)
    {
      peak = std::max(peak, profile[i]);
    }
    if (s[i] <= -5.0)
    {
      background.push_back(profile[i]);
    }
  }
  if (background.empty())
  {
    return false;
  }
  std::nth_element(background.begin(), background.begin() + background.size() / 2, background.end());
  const double half = 0.5 * (peak + background[background.size() / 2]);
  for (size_t i = 1; i < s.size(); ++i)
  {
    if (profile[i] >= half && profile[i - 1] < half)
    {
      end = s[i - 1] + (half - profile[i - 1]) / (profile[i] - profile[i - 1]) * (s[i] - s[i - 1]);
      return true;
    }
  }
  return false;
}

// First angular harmonic of the image around the curve at s, in the
// (e1, e2) frame projected normal to the local tangent.
glm::dvec2 Harmonic(const ImageSampler& sample, const Curve& c, double s, const glm::dvec3& e1)
{
  const glm::dvec3 p = c.Point(s), t = c.Tangent(s);
  const glm::dvec3 u = glm::normalize(e1 - glm::dot(e1, t) * t), v = glm::cross(t, u);
  glm::dvec2 h(0.0);
  double mean = 0.0;
  std::vector<double> values;
  std::vector<double> angles;
  for (double radius : { 0.5, 0.8, 1.1, 1.4 })
  {
    for (int q = 0; q < 36; ++q)
    {
      const double a = q * Pi / 18.0;
      values.push_back(sample(p + radius * (std::cos(a) * u + std::sin(a) * v)));
      angles.push_back(a);
      mean += values.back();
    }
  }
  mean /= values.size();
  for (size_t i = 0; i < values.size(); ++i)
  {
    h += (values[i] - mean) * glm::dvec2(std::cos(angles[i]), std::sin(angles[i]));
  }
  return h / static_cast<double>(values.size());
}
} // namespace

namespace
{
// The head's centre: the centroid of the voxels above AirHU (every 2nd voxel).
glm::dvec3 HeadCentre(const ImageFrame& f, const std::vector<float>& v)
{
  glm::dvec3 sum(0.0);
  double n = 0.0;
  for (int k = f.Extent[4]; k <= f.Extent[5]; k += 2)
  {
    for (int j = f.Extent[2]; j <= f.Extent[3]; j += 2)
    {
      for (int i = f.Extent[0]; i <= f.Extent[1]; i += 2)
      {
        if (v[f.Offset(i, j, k)] > dbs::tissue::AirHU)
        {
          sum += f.World(i, j, k);
          n += 1.0;
        }
      }
    }
  }
  return n > 0.0 ? sum / n : f.World(0.5 * (f.Extent[0] + f.Extent[1]),
                                0.5 * (f.Extent[2] + f.Extent[3]), 0.5 * (f.Extent[4] + f.Extent[5]));
}

std::string Point(const glm::dvec3& p)
{
  return "(" + Format(p.x) + ", " + Format(p.y) + ", " + Format(p.z) + ")";
}

// One metal component to a lead, or the reason it is none.
bool ReconstructLead(const Params& P, const ImageFrame& f, const std::vector<float>& v,
  const ImageSampler& sample, double t, const Component& comp, const glm::dvec3& head,
  const std::vector<vtkSmartPointer<vtkDBSElectrodeModel>>& models, Result& out, std::string& note)
{
  const Candidate cand = Analyse(f, v, t, comp, head);
  const double length = cand.Hi - cand.Lo;
  const glm::dvec3 deep = cand.Centre + cand.Lo * cand.Axis;
  const std::string where = "metal component of " + std::to_string(comp.Voxels.size()) +
    " voxels at " + Point(cand.Centre) + ", " + Format(length) + " mm long, equivalent radius " +
    Format(cand.Radius, 2) + " mm";
  if (!(length >= P.MinimumLength))
  {
    note = where + ": shorter than MinimumLength " + Format(P.MinimumLength) + " mm";
    return false;
  }
  if (cand.Radius > P.MaximumRadius)
  {
    note = where + ": thicker than MaximumRadius " + Format(P.MaximumRadius) +
      " mm (bone, frame or two leads touching)";
    return false;
  }
  if (cand.DeepCut)
  {
    note = where + ": its deep end " + Point(deep) +
      " reaches the image border, so the tip is outside the image";
    return false;
  }
  Curve curve;
  bool pastSkull = false;
  if (!FitTrajectory(P, f, v, sample, t, comp, cand, curve, pastSkull))
  {
    note = where + ": too few cross-sections with metal to fit a trajectory";
    return false;
  }
  // Profile along the curve, from 8 mm beyond the deep end.
  std::vector<double> ps, profile;
  const double last = std::min(curve.Length(), 40.0);
  for (double s = -8.0; s <= last; s += ProfileStep)
  {
    ps.push_back(s);
    profile.push_back(dbs::DiskMean(sample, curve, s, ProfileRadius));
  }
  double end = 0.0;
  if (!ArtefactEnd(ps, profile, end))
  {
    note = where + ": the intensity profile has no distal edge";
    return false;
  }
  // Model and tip from the contact pattern.
  dbs::ContactPatternFit best;
  vtkDBSElectrodeModel* bestModel = nullptr;
  std::string ranking;
  std::vector<std::pair<double, std::string>> fits;
  for (const auto& model : models)
  {
    double firstStart = 1e300, lastEnd = 0.0;
    for (int k = 0; k < model->GetNumberOfContacts(); ++k)
    {
      firstStart = std::min(firstStart, model->GetContactStart(k));
      lastEnd = std::max(lastEnd, model->GetContactEnd(k));
    }
    const double m0 = lastEnd + P.MarkerGap;
    const dbs::ContactPattern pattern =
      dbs::ContactPattern::Of(model, m0, m0 + P.MarkerLength, P.MarkerArc / 360.0);
    std::vector<double> ws, wp;
    const double guess = end - firstStart;
    for (size_t i = 0; i < ps.size(); ++i)
    {
      if (ps[i] >= guess - 4.0 && ps[i] <= guess + lastEnd + 6.0)
      {
        ws.push_back(ps[i]);
        wp.push_back(profile[i]);
      }
    }
    const dbs::ContactPatternFit fit =
      dbs::FitContactPattern(pattern, ws, wp, guess, TipSearch, TipSearchStep);
    fits.emplace_back(fit.Residual, model->GetName());
    if (!bestModel || fit.Residual < best.Residual)
    {
      best = fit;
      bestModel = model;
    }
  }
  if (!bestModel || !(best.Residual < 1.0))
  {
    note = where + ": no catalogue model's contact pattern fits its intensity profile";
    return false;
  }
  std::sort(fits.begin(), fits.end());
  // Re-origin the curve at the tip.
  const double tip = best.Tip;
  const glm::dvec3 tipPoint = curve.Point(tip);
  out.Model = bestModel->GetName();
  out.Residual = best.Residual;
  out.ArtefactEnd = end - tip;
  for (int a = 0; a < 3; ++a)
  {
    out.Tip[a] = tipPoint[a];
  }
  double lastEnd = 0.0;
  out.Contacts.clear();
  for (int k = 0; k < bestModel->GetNumberOfContacts(); ++k)
  {
    const glm::dvec3 c =
      curve.Point(tip + 0.5 * (bestModel->GetContactStart(k) + bestModel->GetContactEnd(k)));
    out.Contacts.insert(out.Contacts.end(), { c.x, c.y, c.z });
    lastEnd = std::max(lastEnd, bestModel->GetContactEnd(k));
  }
  const glm::dvec3 axis = glm::normalize(curve.Point(tip + std::max(lastEnd, 5.0)) - tipPoint);
  out.Length = curve.Length() - tip;
  const glm::dvec3 endPoint = curve.Point(curve.Length());
  for (int a = 0; a < 3; ++a)
  {
    out.Axis[a] = axis[a];
    out.End[a] = endPoint[a];
  }
  out.Trajectory.clear();
  for (double s = 0.0; s <= out.Length + 1e-9; s += 1.0)
  {
    const glm::dvec3 p = curve.Point(tip + s);
    out.Trajectory.insert(out.Trajectory.end(), { p.x, p.y, p.z });
  }
  out.LeavesImage = cand.FarCut;
  std::ostringstream n;
  n << "model " << out.Model << " (relative residual " << Format(best.Residual, 3);
  if (fits.size() > 1)
  {
    n << "; next " << fits[1].second << " " << Format(fits[1].first, 3);
  }
  n << ")";
  if (fits.size() > 1 && fits[1].first < AmbiguousRatio * fits[0].first)
  {
    n << "; the model is ambiguous (" << fits[1].second
      << " fits the profile almost as well): give the model if it is known";
  }
  if (cand.FarCut)
  {
    n << "; the lead leaves the image: the trajectory ends at the border";
  }
  else if (!pastSkull)
  {
    n << "; no skull crossing found along the lead: the whole artefact was fitted";
  }
  // Orientation of a directional lead.
  out.Resolved = false;
  out.Rotation = 0.0;
  if (bestModel->GetSegmentsPerRing() > 1)
  {
    vtkNew<vtkDBSLead> frame;
    frame->SetTarget(out.Tip);
    frame->SetEntry(tipPoint.x + axis.x, tipPoint.y + axis.y, tipPoint.z + axis.z);
    double e1[3], e2[3];
    frame->GetReferenceDirection(e1);
    frame->GetSecondDirection(e2);
    const glm::dvec3 g1(e1[0], e1[1], e1[2]), g2(e2[0], e2[1], e2[2]);
    const double sm = tip + lastEnd + P.MarkerGap + 0.5 * P.MarkerLength;
    const glm::dvec2 hm = Harmonic(sample, curve, sm, g1);
    std::vector<glm::dvec2> refs;
    glm::dvec2 mean(0.0);
    for (double d : { 2.5, 3.5, 4.5, 5.5, 6.5 })
    {
      refs.push_back(Harmonic(sample, curve, sm + P.MarkerLength + d, g1));
      mean += refs.back();
    }
    mean /= static_cast<double>(refs.size());
    double spread = 0.0;
    for (const glm::dvec2& r : refs)
    {
      spread += glm::dot(r - mean, r - mean);
    }
    spread = std::sqrt(spread / refs.size());
    const glm::dvec2 m = hm - mean;
    // Harmonic() measures angles from e1 projected normal to the local
    // tangent; at the marker that is the lead frame's angle.
    out.Rotation = std::atan2(m.y, m.x) * 180.0 / Pi;
    (void)g2;
    const double inPlane = std::max(f.Spacing[0], f.Spacing[1]);
    if (inPlane > P.MaximumOrientationSpacing)
    {
      n << "; orientation not resolved: in-plane spacing " << Format(inPlane, 2)
        << " mm > MaximumOrientationSpacing " << Format(P.MaximumOrientationSpacing, 2) << " mm";
    }
    else if (!(glm::length(m) > OrientationSpreadFactor * spread))
    {
      n << "; orientation not resolved: the marker's asymmetry (" << Format(glm::length(m), 0)
        << " HU) is below " << OrientationSpreadFactor << " times the shaft's ("
        << Format(spread, 0) << " HU)";
    }
    else
    {
      out.Resolved = true;
      n << "; orientation from the marker: " << Format(out.Rotation) << " deg";
    }
  }
  out.Note = n.str();
  return true;
}
} // namespace

//------------------------------------------------------------------------------
int vtkDBSLeadReconstruction::LoadAndCheckUnits(
  vtkImageData* input, vtkDataArray* scalars, std::vector<float>& values)
{
  const vtkIdType n = scalars->GetNumberOfTuples();
  values.resize(static_cast<size_t>(n));
  dbs::tissue::InputScan scan;
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro({
      const VTK_TT* data = static_cast<const VTK_TT*>(scalars->GetVoidPointer(0));
      dbs::tissue::ScanInput(data, n, 0, scan);
      vtkSMPTools::For(0, n, [&](vtkIdType b, vtkIdType e) {
        for (vtkIdType i = b; i < e; ++i)
        {
          const double x = static_cast<double>(data[i]);
          values[i] = std::isfinite(x) ? static_cast<float>(x) : -1024.0f;
        }
      });
    });
    default:
      vtkErrorMacro("Unsupported CT scalar type " << scalars->GetDataTypeAsString() << ".");
      return 0;
  }
  (void)input;
  if (!dbs::tissue::LooksLikeHounsfieldCT(scan))
  {
    const double percent = scan.Finite ? 100.0 * scan.BelowAirHU / scan.Finite : 0.0;
    vtkErrorMacro("Only " << Format(percent) << " % of the voxels are below "
                          << dbs::tissue::AirHU << " (range " << scan.Min << " .. " << scan.Max
                          << "; a head CT in Hounsfield units has more than "
                          << 100.0 * dbs::tissue::HounsfieldAirFraction
                          << " % air near -1000): this is not a CT in HU (stored with an offset, "
                             "or another image); rescale it to HU first.");
    return 0;
  }
  this->ImageMaximum = scan.Max;
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSLeadReconstruction::ChooseThreshold(const std::vector<float>& values)
{
  std::vector<float> bone;
  for (float x : values)
  {
    if (x > BoneHU)
    {
      bone.push_back(x);
    }
  }
  this->MetalThresholdUsed = 0.0;
  if (bone.empty())
  {
    this->BoneLevel = BoneHU;
    this->StatusMessage = "no lead found: no voxel above " + Format(BoneHU, 0) + " HU (no bone, no metal)";
    return 1;
  }
  const size_t q = static_cast<size_t>(BonePercentile * (bone.size() - 1));
  std::nth_element(bone.begin(), bone.begin() + q, bone.end());
  this->BoneLevel = bone[q];
  if (this->MetalThreshold > 0.0)
  {
    this->MetalThresholdUsed = this->MetalThreshold;
    return 1;
  }
  const double contrast = this->ImageMaximum - this->BoneLevel;
  if (contrast < this->MinimumMetalContrast)
  {
    this->StatusMessage = "no lead found: the brightest voxel (" + Format(this->ImageMaximum, 0) +
      " HU) is only " + Format(contrast, 0) + " HU above bone (" + Format(this->BoneLevel, 0) +
      " HU, 99th percentile above " + Format(BoneHU, 0) + " HU); metal needs " +
      Format(this->MinimumMetalContrast, 0) + " HU (MinimumMetalContrast)";
    return 1;
  }
  this->MetalThresholdUsed = this->BoneLevel + this->MetalFraction * contrast;
  // A scanner that clamps (12-bit: 3071 HU) flattens the contacts' bands.
  long long metal = 0, clamped = 0;
  for (float x : values)
  {
    if (x >= this->MetalThresholdUsed)
    {
      ++metal;
      clamped += (x >= this->ImageMaximum - 0.5);
    }
  }
  this->SaturatedFraction = metal ? static_cast<double>(clamped) / metal : 0.0;
  return 1;
}

//------------------------------------------------------------------------------
std::vector<vtkSmartPointer<vtkDBSElectrodeModel>> vtkDBSLeadReconstruction::CandidateModels() const
{
  std::vector<vtkSmartPointer<vtkDBSElectrodeModel>> models;
  vtkNew<vtkStringArray> names;
  if (this->ModelName.empty())
  {
    vtkDBSElectrodeModel::GetKnownModelNames(names);
  }
  else
  {
    names->InsertNextValue(this->ModelName);
  }
  for (vtkIdType i = 0; i < names->GetNumberOfValues(); ++i)
  {
    auto model = vtkSmartPointer<vtkDBSElectrodeModel>::New();
    if (model->Load(names->GetValue(i)))
    {
      models.push_back(model);
    }
  }
  return models;
}

//------------------------------------------------------------------------------
void vtkDBSLeadReconstruction::BuildOutput(vtkPolyData* output) const
{
  vtkNew<vtkPoints> points;
  vtkNew<vtkCellArray> lines;
  vtkNew<vtkDoubleArray> arc;
  arc->SetName("ArcLength");
  vtkNew<vtkIntArray> index;
  index->SetName("Lead");
  for (size_t l = 0; l < this->Leads.size(); ++l)
  {
    const std::vector<double>& t = this->Leads[l].Trajectory;
    const vtkIdType n = static_cast<vtkIdType>(t.size() / 3);
    lines->InsertNextCell(n);
    for (vtkIdType i = 0; i < n; ++i)
    {
      lines->InsertCellPoint(points->InsertNextPoint(&t[3 * i]));
      arc->InsertNextValue(static_cast<double>(i));
    }
    index->InsertNextValue(static_cast<int>(l));
  }
  output->SetPoints(points);
  output->SetLines(lines);
  output->GetPointData()->AddArray(arc);
  output->GetCellData()->AddArray(index);
}

//------------------------------------------------------------------------------
int vtkDBSLeadReconstruction::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  this->Leads.clear();
  this->Rejected.clear();
  this->StatusMessage.clear();
  this->SaturatedFraction = 0.0;
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkPolyData* output = vtkPolyData::GetData(outputVector);
  vtkDataArray* scalars = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!scalars || scalars->GetNumberOfComponents() != 1 || input->GetDataDimension() != 3)
  {
    vtkErrorMacro("The input must be a 3-D CT image with one scalar component (HU).");
    return 0;
  }
  double spacing[3];
  input->GetSpacing(spacing);
  for (double h : spacing)
  {
    if (!(h > 0.0) || !std::isfinite(h))
    {
      vtkErrorMacro("The CT spacing must be positive and finite.");
      return 0;
    }
  }
  const ImageFrame f(input);
  std::vector<float> values;
  if (!this->LoadAndCheckUnits(input, scalars, values) || !this->ChooseThreshold(values))
  {
    return 0;
  }
  if (this->MetalThresholdUsed <= 0.0)
  {
    return 1; // no metal: StatusMessage says so
  }
  const ImageSampler sample{ f, values, -1024.0 };
  const std::vector<Component> components =
    dbs::LabelMetalComponents(f, values, this->MetalThresholdUsed, this->MergeDistance);
  const glm::dvec3 head = HeadCentre(f, values);
  std::vector<vtkSmartPointer<vtkDBSElectrodeModel>> models = this->CandidateModels();
  if (models.empty())
  {
    vtkErrorMacro("The electrode catalogue holds no model.");
    return 0;
  }
  const Params P{ this->MinimumLength, this->MaximumRadius, this->SampleStep,
    this->CrossSectionRadius, this->MarkerGap, this->MarkerLength, this->MarkerArc,
    this->MaximumOrientationSpacing, this->PolynomialDegree, this->Iterations };
  for (size_t c = 0; c < components.size(); ++c)
  {
    Result lead;
    std::string note;
    if (ReconstructLead(P, f, values, sample, this->MetalThresholdUsed, components[c], head, models,
          lead, note))
    {
      this->Leads.push_back(lead);
    }
    else
    {
      this->Rejected.push_back(note);
    }
    this->UpdateProgress((c + 1.0) / components.size());
    if (this->AbortExecute)
    {
      vtkErrorMacro("Lead reconstruction aborted after " << (c + 1) << " of " << components.size()
                                                         << " metal components.");
      this->Leads.clear();
      return 0;
    }
  }
  if (this->SaturatedFraction > SaturatedWarning)
  {
    for (Result& lead : this->Leads)
    {
      lead.Note += "; the CT is clamped at " + Format(this->ImageMaximum, 0) + " HU (" +
        Format(100.0 * this->SaturatedFraction, 0) +
        " % of the metal voxels): the contact bands are flattened, so the tip and contacts "
        "may be off by up to a voxel";
    }
  }
  this->BuildOutput(output);
  std::ostringstream status;
  status << this->Leads.size() << (this->Leads.size() == 1 ? " lead" : " leads")
         << " found (metal threshold " << Format(this->MetalThresholdUsed, 0) << " HU, bone "
         << Format(this->BoneLevel, 0) << " HU, " << this->Rejected.size()
         << " other metal components)";
  if (this->Leads.empty())
  {
    status.str("");
    status << "no lead found: " << components.size() << " metal components above "
           << Format(this->MetalThresholdUsed, 0) << " HU, none lead-shaped";
  }
  this->StatusMessage = status.str();
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSLeadReconstruction::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "ModelName: " << (this->ModelName.empty() ? "(best fit)" : this->ModelName) << "\n";
  os << indent << "MetalThreshold: " << this->MetalThreshold << "\n";
  os << indent << "MetalFraction: " << this->MetalFraction << "\n";
  os << indent << "MinimumMetalContrast: " << this->MinimumMetalContrast << "\n";
  os << indent << "MinimumLength: " << this->MinimumLength << "\n";
  os << indent << "MaximumRadius: " << this->MaximumRadius << "\n";
  os << indent << "MergeDistance: " << this->MergeDistance << "\n";
  os << indent << "PolynomialDegree: " << this->PolynomialDegree << "\n";
  os << indent << "Iterations: " << this->Iterations << "\n";
  os << indent << "SampleStep: " << this->SampleStep << "\n";
  os << indent << "CrossSectionRadius: " << this->CrossSectionRadius << "\n";
  os << indent << "MarkerGap: " << this->MarkerGap << "\n";
  os << indent << "MarkerLength: " << this->MarkerLength << "\n";
  os << indent << "MarkerArc: " << this->MarkerArc << "\n";
  os << indent << "MaximumOrientationSpacing: " << this->MaximumOrientationSpacing << "\n";
  os << indent << "MetalThresholdUsed: " << this->MetalThresholdUsed << "\n";
  os << indent << "BoneLevel: " << this->BoneLevel << "\n";
  os << indent << "Leads: " << this->Leads.size() << "\n";
  os << indent << "StatusMessage: " << this->StatusMessage << "\n";
}
