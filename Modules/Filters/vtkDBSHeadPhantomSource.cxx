// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSHeadPhantomSource.h"

#include "dbsCounterRandom.h"

#include "vtkDataArray.h"
#include "vtkDemandDrivenPipeline.h"
#include "vtkExecutive.h"
#include "vtkFieldData.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"
#include "vtkTransform.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

vtkStandardNewMacro(vtkDBSHeadPhantomSource);

namespace
{
using vtkDBS = vtkDBSHeadPhantomSource;

// Tissue properties per label: T1-weighted signal (arbitrary units, white
// matter 780) and CT attenuation in HU. Typical 1.5 T MPRAGE ratios and
// typical head CT values.
constexpr double T1Signal[vtkDBS::NumberOfLabels] = { 0, 650, 120, 220, 520, 780, 200, 430, 430, 180 };
constexpr double CTValue[vtkDBS::NumberOfLabels] = { -1000, 30, 1100, 8, 38, 26, 8, 42, 42, 12 };
constexpr double WhiteMatterSignal = 780.0;
constexpr double FramePostHU = 1500.0;

const char* const LabelNames[vtkDBS::NumberOfLabels] = { "background", "scalp", "skull", "csf",
  "grey matter", "white matter", "ventricles", "left stn", "right stn", "eyes" };

// (p - c) / a, squared length: < 1 inside the ellipsoid with centre c and semi-axes a.
inline double EllipsoidRadius2(const glm::dvec3& p, const glm::dvec3& c, const glm::dvec3& a)
{
  const glm::dvec3 q = (p - c) / a;
  return glm::dot(q, q);
}

// The head, in world mm (RAS, origin at the mid-commissural point). Layers are
// ellipsoids shrunk by a depth in mm, which keeps each layer's thickness close
// to constant around the head.
struct HeadAnatomy
{
  glm::dvec3 Centre{ 0.0, -12.0, 8.0 };
  glm::dvec3 Scalp{ 74.0, 94.0, 84.0 };
  double SkullDepth = 5.0;  // scalp thickness
  double CSFDepth = 12.0;   // + skull thickness 7 mm
  double BrainDepth = 14.5; // + CSF 2.5 mm
  double WhiteDepth = 19.5; // mean cortical thickness 5 mm
  double GyralAmplitude = 0.035;
  glm::dvec3 VentricleCentre{ 8.0, -5.0, 16.0 };
  glm::dvec3 VentricleAxes{ 4.5, 20.0, 6.5 };
  glm::dvec3 STNCentre{ 12.0, -3.0, -4.0 };
  glm::dvec3 STNAxes{ 3.0, 4.5, 2.5 };
  glm::dvec3 EyeCentre{ 30.0, 62.0, -20.0 };
  double EyeRadius = 11.0;

  int Classify(const glm::dvec3& p) const
  {
    if (EllipsoidRadius2(p, this->Centre, this->Scalp) >= 1.0)
    {
      return vtkDBS::Background;
    }
    const glm::dvec3 mirrored(std::abs(p.x), p.y, p.z);
    const glm::dvec3 eye = mirrored - this->EyeCentre;
    const bool inEye = glm::dot(eye, eye) < this->EyeRadius * this->EyeRadius;
    if (EllipsoidRadius2(p, this->Centre, this->Scalp - this->SkullDepth) >= 1.0)
    {
      return inEye ? vtkDBS::Eyes : vtkDBS::Scalp;
    }
    if (EllipsoidRadius2(p, this->Centre, this->Scalp - this->CSFDepth) >= 1.0)
    {
      return inEye ? vtkDBS::Eyes : vtkDBS::Skull;
    }
    if (EllipsoidRadius2(p, this->Centre, this->Scalp - this->BrainDepth) >= 1.0)
    {
      return inEye ? vtkDBS::Eyes : vtkDBS::CSF;
    }
    if (EllipsoidRadius2(mirrored, this->STNCentre, this->STNAxes) < 1.0)
    {
      return p.x < 0.0 ? vtkDBS::LeftSTN : vtkDBS::RightSTN;
    }
    if (EllipsoidRadius2(mirrored, this->VentricleCentre, this->VentricleAxes) < 1.0)
    {
      return vtkDBS::Ventricles;
    }
    // Gyri: a smooth undulation of the grey/white boundary, a few mm deep.
    const glm::dvec3 q = p - this->Centre;
    const double undulation = this->GyralAmplitude * std::sin(0.21 * q.x) * std::sin(0.19 * q.y) *
      std::sin(0.23 * q.z + 0.7);
    const double r2 = EllipsoidRadius2(p, this->Centre, this->Scalp - this->WhiteDepth);
    return r2 < (1.0 + undulation) * (1.0 + undulation) ? vtkDBS::WhiteMatter : vtkDBS::GreyMatter;
  }
};

// Stereotactic frame posts, in CT coordinates: vertical rods beside the head.
inline bool InFramePost(const glm::dvec3& p)
{
  constexpr double postX = 88.0, postY = 104.0, radius = 4.0, zLow = -60.0, zHigh = 80.0;
  if (p.z < zLow || p.z > zHigh)
  {
    return false;
  }
  const double dx = std::abs(p.x) - postX;
  const double dy = std::abs(p.y + 12.0) - postY;
  return dx * dx + dy * dy < radius * radius;
}

// Counter-based noise: dbsCounterRandom.h (shared with vtkDBSPostOpCTSource).
using dbs::random::Normals;

// The sampling geometry shared by the three outputs.
struct Grid
{
  double Origin[3];
  double Spacing[3];
  int Dimensions[3];
  int SuperSampling;

  glm::dvec3 Point(int i, int j, int k) const
  {
    return glm::dvec3(this->Origin[0] + i * this->Spacing[0], this->Origin[1] + j * this->Spacing[1],
      this->Origin[2] + k * this->Spacing[2]);
  }
  // Offset of sub-sample s (0..n-1) along an axis, in voxel units, centred on 0.
  double SubOffset(int s) const { return (s + 0.5) / this->SuperSampling - 0.5; }
  vtkIdType Index(int i, int j, int k) const
  {
    return i + static_cast<vtkIdType>(this->Dimensions[0]) * (j + static_cast<vtkIdType>(this->Dimensions[1]) * k);
  }
};

// Calls fn(i, j, k, outIndex) for every voxel of an extent, rows in parallel.
template <class Fn>
void ForEachVoxel(const int extent[6], Fn&& fn)
{
  const int nx = extent[1] - extent[0] + 1;
  const int ny = extent[3] - extent[2] + 1;
  const int nz = extent[5] - extent[4] + 1;
  if (nx <= 0 || ny <= 0 || nz <= 0)
  {
    return;
  }
  vtkSMPTools::For(0, static_cast<vtkIdType>(ny) * nz, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType row = begin; row < end; ++row)
    {
      const int j = extent[2] + static_cast<int>(row % ny);
      const int k = extent[4] + static_cast<int>(row / ny);
      vtkIdType out = row * nx;
      for (int i = extent[0]; i <= extent[1]; ++i, ++out)
      {
        fn(i, j, k, out);
      }
    }
  });
}

// Mean of a per-label table over the sub-samples of a voxel centred at p;
// `toAnatomy` maps a sample point to the anatomy's (MRI) frame.
template <class ToAnatomy>
double PartialVolumeMean(const HeadAnatomy& head, const Grid& grid, const glm::dvec3& p,
  const double* table, ToAnatomy&& toAnatomy)
{
  const int n = grid.SuperSampling;
  double sum = 0.0;
  for (int c = 0; c < n; ++c)
  {
    for (int b = 0; b < n; ++b)
    {
      for (int a = 0; a < n; ++a)
      {
        const glm::dvec3 q = p +
          glm::dvec3(grid.SubOffset(a) * grid.Spacing[0], grid.SubOffset(b) * grid.Spacing[1],
            grid.SubOffset(c) * grid.Spacing[2]);
        sum += table[head.Classify(toAnatomy(q))];
      }
    }
  }
  return sum / (n * n * n);
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSHeadPhantomSource::vtkDBSHeadPhantomSource()
  : Dimensions{ 96, 96, 96 }
  , Spacing{ 2.25, 2.25, 2.25 }
  , NoiseLevel(0.03)
  , CTNoise(8.0)
  , Seed(1)
  , SuperSampling(2)
  , CTRotation{ 4.0, -3.0, 6.0 }
  , CTTranslation{ 3.0, -5.0, 8.0 }
  , Frame(true)
{
  this->SetNumberOfInputPorts(0);
  this->SetNumberOfOutputPorts(3);
}

//------------------------------------------------------------------------------
const char* vtkDBSHeadPhantomSource::GetLabelName(int label)
{
  return (label >= 0 && label < NumberOfLabels) ? LabelNames[label] : "";
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::SetDimensions(int nx, int ny, int nz)
{
  const int d[3] = { std::clamp(nx, 1, 1024), std::clamp(ny, 1, 1024), std::clamp(nz, 1, 1024) };
  if (!std::equal(d, d + 3, this->Dimensions))
  {
    std::copy(d, d + 3, this->Dimensions);
    this->Modified();
  }
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::SetSpacing(double sx, double sy, double sz)
{
  // NaN compares false everywhere; map it to the lower bound rather than keep it.
  auto clampSpacing = [](double s) { return std::isnan(s) ? 0.05 : std::clamp(s, 0.05, 50.0); };
  const double s[3] = { clampSpacing(sx), clampSpacing(sy), clampSpacing(sz) };
  if (!std::equal(s, s + 3, this->Spacing))
  {
    std::copy(s, s + 3, this->Spacing);
    this->Modified();
  }
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::SetCTRotation(double rx, double ry, double rz)
{
  auto clampAngle = [](double a) { return std::isnan(a) ? 0.0 : std::clamp(a, -90.0, 90.0); };
  const double r[3] = { clampAngle(rx), clampAngle(ry), clampAngle(rz) };
  if (!std::equal(r, r + 3, this->CTRotation))
  {
    std::copy(r, r + 3, this->CTRotation);
    this->Modified();
  }
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::SetCTTranslation(double tx, double ty, double tz)
{
  auto clampShift = [](double t) { return std::isnan(t) ? 0.0 : std::clamp(t, -100.0, 100.0); };
  const double t[3] = { clampShift(tx), clampShift(ty), clampShift(tz) };
  if (!std::equal(t, t + 3, this->CTTranslation))
  {
    std::copy(t, t + 3, this->CTTranslation);
    this->Modified();
  }
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::GetCTToMRIMatrix(vtkMatrix4x4* matrix) const
{
  // x' = T * Rz * Ry * Rx * x: rotate about x first, then y, then z, then shift.
  vtkNew<vtkTransform> transform;
  transform->PostMultiply();
  transform->RotateX(this->CTRotation[0]);
  transform->RotateY(this->CTRotation[1]);
  transform->RotateZ(this->CTRotation[2]);
  transform->Translate(this->CTTranslation);
  transform->GetMatrix(matrix);
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::GridOrigin(double origin[3]) const
{
  for (int a = 0; a < 3; ++a)
  {
    origin[a] = -0.5 * (this->Dimensions[a] - 1) * this->Spacing[a];
  }
}

//------------------------------------------------------------------------------
vtkTypeBool vtkDBSHeadPhantomSource::ProcessRequest(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // The executive asks, before RequestData, which outputs will stay as they
  // are: all but the port that was asked for (all are made for port -1).
  if (request->Has(vtkDemandDrivenPipeline::REQUEST_DATA_NOT_GENERATED()))
  {
    const int asked = request->Has(vtkExecutive::FROM_OUTPUT_PORT())
      ? request->Get(vtkExecutive::FROM_OUTPUT_PORT())
      : -1;
    for (int port = 0; port < this->GetNumberOfOutputPorts(); ++port)
    {
      if (asked >= 0 && port != asked)
      {
        outputVector->GetInformationObject(port)->Set(vtkDemandDrivenPipeline::DATA_NOT_GENERATED(), 1);
      }
    }
    return 1;
  }
  return this->Superclass::ProcessRequest(request, inputVector, outputVector);
}

//------------------------------------------------------------------------------
int vtkDBSHeadPhantomSource::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  const int extent[6] = { 0, this->Dimensions[0] - 1, 0, this->Dimensions[1] - 1, 0,
    this->Dimensions[2] - 1 };
  double origin[3];
  this->GridOrigin(origin);
  const int scalarTypes[3] = { VTK_UNSIGNED_SHORT, VTK_SHORT, VTK_UNSIGNED_CHAR };
  for (int port = 0; port < 3; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    outInfo->Set(vtkDataObject::SPACING(), this->Spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
    vtkDataObject::SetPointDataActiveScalarInfo(outInfo, scalarTypes[port], 1);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSHeadPhantomSource::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Grid grid;
  this->GridOrigin(grid.Origin);
  std::copy(this->Spacing, this->Spacing + 3, grid.Spacing);
  std::copy(this->Dimensions, this->Dimensions + 3, grid.Dimensions);
  grid.SuperSampling = this->SuperSampling;
  const HeadAnatomy head;

  vtkNew<vtkMatrix4x4> ctToMRI;
  this->GetCTToMRIMatrix(ctToMRI);
  glm::dmat4 ctToAnatomy(1.0);
  for (int r = 0; r < 4; ++r)
  {
    for (int c = 0; c < 4; ++c)
    {
      ctToAnatomy[c][r] = ctToMRI->GetElement(r, c); // glm is column-major
    }
  }

  const double sigmaMRI = this->NoiseLevel * WhiteMatterSignal;
  const double sigmaCT = this->CTNoise;
  const unsigned int seed = this->Seed;
  const bool frame = this->Frame;

  for (int port = 0; port < 3; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    if (outInfo->Get(vtkDemandDrivenPipeline::DATA_NOT_GENERATED()))
    {
      continue;
    }
    vtkImageData* output = vtkImageData::SafeDownCast(outInfo->Get(vtkDataObject::DATA_OBJECT()));
    if (!output)
    {
      vtkErrorMacro("Output port " << port << " holds no vtkImageData.");
      return 0;
    }
    this->AllocateOutputData(output, outInfo);
    int extent[6];
    output->GetExtent(extent);
    void* scalars = output->GetScalarPointer();
    if (!scalars && output->GetNumberOfPoints() > 0)
    {
      vtkErrorMacro("Could not allocate output port " << port << ".");
      return 0;
    }
    output->GetPointData()->GetScalars()->SetName(port == MRIPort ? "T1" : (port == CTPort ? "HU" : "Labels"));

    if (port == MRIPort)
    {
      auto* out = static_cast<unsigned short*>(scalars);
      ForEachVoxel(extent, [&](int i, int j, int k, vtkIdType o) {
        const double s = PartialVolumeMean(head, grid, grid.Point(i, j, k), T1Signal,
          [](const glm::dvec3& q) { return q; });
        double n1, n2;
        Normals(seed, MRIPort, grid.Index(i, j, k), n1, n2);
        // Rician: magnitude of a complex signal with Gaussian noise on both channels.
        const double m = std::hypot(s + sigmaMRI * n1, sigmaMRI * n2);
        out[o] = static_cast<unsigned short>(std::min(std::lround(m), 65535L));
      });
    }
    else if (port == CTPort)
    {
      auto* out = static_cast<short*>(scalars);
      ForEachVoxel(extent, [&](int i, int j, int k, vtkIdType o) {
        const glm::dvec3 p = grid.Point(i, j, k);
        double hu = PartialVolumeMean(head, grid, p, CTValue,
          [&](const glm::dvec3& q) { return glm::dvec3(ctToAnatomy * glm::dvec4(q, 1.0)); });
        if (frame && InFramePost(p))
        {
          hu = FramePostHU;
        }
        double n1, n2;
        Normals(seed, CTPort, grid.Index(i, j, k), n1, n2);
        out[o] = static_cast<short>(std::clamp(std::lround(hu + sigmaCT * n1), -1024L, 3071L));
      });
    }
    else
    {
      auto* out = static_cast<unsigned char*>(scalars);
      ForEachVoxel(extent, [&](int i, int j, int k, vtkIdType o) {
        out[o] = static_cast<unsigned char>(head.Classify(grid.Point(i, j, k)));
      });
      vtkNew<vtkStringArray> names;
      names->SetName("LabelNames");
      for (int l = 0; l < NumberOfLabels; ++l)
      {
        names->InsertNextValue(LabelNames[l]);
      }
      output->GetFieldData()->AddArray(names);
    }
    this->UpdateProgress((port + 1) / 3.0);
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSHeadPhantomSource::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "Dimensions: " << this->Dimensions[0] << " " << this->Dimensions[1] << " "
     << this->Dimensions[2] << "\n";
  os << indent << "Spacing (mm): " << this->Spacing[0] << " " << this->Spacing[1] << " "
     << this->Spacing[2] << "\n";
  os << indent << "NoiseLevel: " << this->NoiseLevel << "\n";
  os << indent << "CTNoise (HU): " << this->CTNoise << "\n";
  os << indent << "Seed: " << this->Seed << "\n";
  os << indent << "SuperSampling: " << this->SuperSampling << "\n";
  os << indent << "CTRotation (deg): " << this->CTRotation[0] << " " << this->CTRotation[1] << " "
     << this->CTRotation[2] << "\n";
  os << indent << "CTTranslation (mm): " << this->CTTranslation[0] << " " << this->CTTranslation[1]
     << " " << this->CTTranslation[2] << "\n";
  os << indent << "Frame: " << (this->Frame ? "On" : "Off") << "\n";
}
