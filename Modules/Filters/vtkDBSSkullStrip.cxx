// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSSkullStrip.h"

#include "dbsBinaryMorphology.h"
#include "dbsTissueStatistics.h"

#include "vtkDataArray.h"
#include "vtkImageConnectivityFilter.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIdTypeArray.h"
#include "vtkMatrix3x3.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkUnsignedCharArray.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <vector>

vtkStandardNewMacro(vtkDBSSkullStrip);

namespace
{
namespace morph = dbs::morphology;
namespace tissue = dbs::tissue;

const char* const StepNames[vtkDBSSkullStrip::NumberOfSteps + 1] = { "", "threshold",
  "bridge erosion", "slice hole filling", "connection erosion", "largest component (marker)",
  "conditional dilation", "hole filling in all directions" };

// The input scan and the CT-in-HU test are shared with vtkDBSLeadReconstruction
// (dbsTissueStatistics.h).
using tissue::InputScan;
using tissue::ScanInput;

template <class T>
void ThresholdImage(const T* data, vtkIdType n, double lo, double hi, morph::Mask& out)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      const double v = static_cast<double>(data[i]);
      out[i] = (v >= lo && v <= hi); // NaN compares false: never brain
    }
  });
}

template <class T>
void ApplyMask(const T* data, const std::uint8_t* mask, vtkIdType n, T* out)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      out[i] = mask[i] ? data[i] : static_cast<T>(0);
    }
  });
}

// Keeps the largest face-connected component (vtkImageConnectivityFilter);
// returns its voxel count.
long long KeepLargestComponent(morph::Mask& mask, const int dims[3])
{
  vtkNew<vtkImageData> image;
  image->SetDimensions(dims[0], dims[1], dims[2]);
  vtkNew<vtkUnsignedCharArray> array;
  // Shares the buffer: the filter only reads it.
  array->SetArray(mask.data(), static_cast<vtkIdType>(mask.size()), 1);
  image->GetPointData()->SetScalars(array);
  vtkNew<vtkImageConnectivityFilter> connectivity;
  connectivity->SetInputData(image);
  connectivity->SetScalarRange(1, 1);
  connectivity->SetExtractionModeToLargestRegion();
  connectivity->SetLabelModeToConstantValue();
  connectivity->SetLabelConstantValue(1);
  connectivity->SetLabelScalarTypeToUnsignedChar();
  connectivity->Update();
  if (connectivity->GetNumberOfExtractedRegions() == 0)
  {
    std::fill(mask.begin(), mask.end(), 0);
    return 0;
  }
  const auto* labels = static_cast<const std::uint8_t*>(
    connectivity->GetOutput()->GetPointData()->GetScalars()->GetVoidPointer(0));
  std::copy(labels, labels + mask.size(), mask.begin());
  return connectivity->GetExtractedRegionSizes()->GetValue(0);
}
} // namespace

struct vtkDBSSkullStrip::Internals
{
  vtkSmartPointer<vtkImageData> Steps[vtkDBSSkullStrip::NumberOfSteps + 1];
  double Seconds[vtkDBSSkullStrip::NumberOfSteps + 2] = {};
};

//------------------------------------------------------------------------------
vtkDBSSkullStrip::vtkDBSSkullStrip()
  : BridgeErosionSize(2.0)
  , ConnectionErosionSize(6.0)
  , ReconstructionMargin(1.0)
  , MinimumErosionRadius(1)
  , MaximumSliceHoleArea(1000.0)
  , AutomaticStatistics(true)
  , VentricleMean(0.0)
  , VentricleSigma(0.0)
  , WhiteMatterMean(0.0)
  , WhiteMatterSigma(0.0)
  , LowSigmas(0.0)
  , HighSigmas(3.0)
  , MinimumBrainVolume(100.0)
  , MaximumBrainVolume(2500.0)
  , MaximumLabelValues(64)
  , KeepSteps(false)
  , LowThreshold(0.0)
  , HighThreshold(0.0)
  , EstimatedVentricleMean(0.0)
  , EstimatedVentricleSigma(0.0)
  , EstimatedGreyMatterMean(0.0)
  , EstimatedWhiteMatterMean(0.0)
  , EstimatedWhiteMatterSigma(0.0)
  , BrainVolume(0.0)
  , Internal(new Internals)
{
  this->SetNumberOfInputPorts(1);
  this->SetNumberOfOutputPorts(2);
}

vtkDBSSkullStrip::~vtkDBSSkullStrip()
{
  delete this->Internal;
}

const char* vtkDBSSkullStrip::GetStepName(int step)
{
  return (step >= 1 && step <= NumberOfSteps) ? StepNames[step] : "";
}

vtkImageData* vtkDBSSkullStrip::GetStepOutput(int step)
{
  return (step >= 1 && step <= NumberOfSteps) ? this->Internal->Steps[step].Get() : nullptr;
}

double vtkDBSSkullStrip::GetStepSeconds(int step) const
{
  return (step >= 0 && step <= NumberOfSteps + 1) ? this->Internal->Seconds[step] : 0.0;
}

int vtkDBSSkullStrip::FillInputPortInformation(int port, vtkInformation* info)
{
  if (port == 0)
  {
    info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
    return 1;
  }
  return 0;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int extent[6];
  double spacing[3], origin[3];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  inInfo->Get(vtkDataObject::SPACING(), spacing);
  inInfo->Get(vtkDataObject::ORIGIN(), origin);
  int inputType = VTK_DOUBLE;
  if (vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
        inInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS))
  {
    inputType = scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE());
  }
  for (int port = 0; port < 2; ++port)
  {
    vtkInformation* outInfo = outputVector->GetInformationObject(port);
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
    outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
    if (inInfo->Has(vtkDataObject::DIRECTION()))
    {
      outInfo->Set(vtkDataObject::DIRECTION(), inInfo->Get(vtkDataObject::DIRECTION()), 9);
    }
    vtkDataObject::SetPointDataActiveScalarInfo(
      outInfo, port == MaskPort ? VTK_UNSIGNED_CHAR : inputType, 1);
  }
  return 1;
}

int vtkDBSSkullStrip::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Morphology and components need the whole image, whatever was asked for.
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  int whole[6];
  inInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
  inInfo->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
  return 1;
}

//------------------------------------------------------------------------------
/// The state of one update, handed from step to step.
struct vtkDBSSkullStrip::Context
{
  using Clock = std::chrono::steady_clock;

  vtkImageData* Input = nullptr;
  vtkDataArray* Scalars = nullptr;
  int Dims[3] = { 0, 0, 0 };
  double Spacing[3] = { 0.0, 0.0, 0.0 };
  vtkIdType N = 0;         // voxels
  void* InPtr = nullptr;   // the input scalars
  InputScan Scan;
  tissue::Statistics Tissue;
  // Every error after the thresholds says which thresholds and statistics
  // it used, and what to try.
  std::string Used;
  std::string Hint;
  // Half-widths in voxels of the cubes of steps 2, 4 and 6.
  int Bridge[3] = { 0, 0, 0 };
  int Connection[3] = { 0, 0, 0 };
  int Reconstruction[3] = { 0, 0, 0 };
  double VoxelML = 0.0;
  morph::Mask Threshold; // step 1's T
  morph::Mask Work;      // the mask of steps 2-7
  Clock::time_point Started;

  /// Seconds since the last lap (or the start) into `seconds`.
  void Lap(double& seconds)
  {
    const auto now = Clock::now();
    seconds = std::chrono::duration<double>(now - this->Started).count();
    this->Started = now;
  }
  /// The binary result of `step`.
  const morph::Mask& MaskOf(int step) const
  {
    return step == vtkDBSSkullStrip::ThresholdStep ? this->Threshold : this->Work;
  }
};

//------------------------------------------------------------------------------
// RequestData: validate, thresholds from the tissue statistics, then the
// eight steps of the method (class documentation, equations (1)-(8)).
int vtkDBSSkullStrip::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* maskOut = vtkImageData::GetData(outputVector, MaskPort);
  vtkImageData* brainOut = vtkImageData::GetData(outputVector, BrainPort);
  for (auto& s : this->Internal->Steps)
  {
    s = nullptr;
  }
  std::fill(std::begin(this->Internal->Seconds), std::end(this->Internal->Seconds), 0.0);
  this->LowThreshold = this->HighThreshold = this->BrainVolume = 0.0;
  if (!input || !maskOut || !brainOut)
  {
    vtkErrorMacro("Input or outputs are not vtkImageData.");
    return 0;
  }
  Context c;
  c.Input = input;
  if (!this->ValidateInput(c) || !this->ComputeThresholds(c))
  {
    return 0;
  }
  this->ComputeStructuringElements(c);
  if (!this->ThresholdIntensities(c) || !this->ErodeBridges(c) || // (1), (2)
    !this->FillSmallSliceHoles(c))                                  // (3)
  {
    return 0;
  }
  if (!this->ErodeConnections(c) || !this->ExtractMarker(c) || // (4), (5)
    !this->ReconstructBrain(c) || !this->FillAllHoles(c) ||   // (6), (7)
    !this->WriteOutputs(c, maskOut, brainOut))                 // (8)
  {
    return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::ValidateInput(Context& c)
{
  vtkImageData* input = c.Input;
  vtkDataArray* scalars = input->GetPointData()->GetScalars();
  int* dims = c.Dims;
  input->GetDimensions(dims);
  double* spacing = c.Spacing;
  input->GetSpacing(spacing);
  if (!scalars)
  {
    vtkErrorMacro("The input has no point scalars; expected a T1 MRI.");
    return 0;
  }
  if (scalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("The input has " << scalars->GetNumberOfComponents()
                                   << " components per voxel; a T1 MRI has exactly 1.");
    return 0;
  }
  if (dims[0] < 2 || dims[1] < 2 || dims[2] < 2)
  {
    vtkErrorMacro("The input is " << dims[0] << " x " << dims[1] << " x " << dims[2]
                                  << " voxels: skull stripping needs a 3-D image "
                                     "(at least 2 voxels along every axis).");
    return 0;
  }
  for (int a = 0; a < 3; ++a)
  {
    if (!(spacing[a] > 0.0) || !std::isfinite(spacing[a]))
    {
      vtkErrorMacro("Spacing along axis " << a << " is " << spacing[a]
                                          << " mm; every spacing must be finite and > 0.");
      return 0;
    }
  }
  c.Scalars = scalars;
  c.N = static_cast<vtkIdType>(dims[0]) * dims[1] * dims[2];
  c.InPtr = scalars->GetVoidPointer(0);
  c.Started = Context::Clock::now();

  InputScan& scan = c.Scan;
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(
      ScanInput(static_cast<const VTK_TT*>(c.InPtr), c.N, this->MaximumLabelValues, scan));
    default:
      vtkErrorMacro("Unsupported scalar type " << scalars->GetDataTypeAsString() << ".");
      return 0;
  }
  if (scan.Finite == 0 || !(scan.Max > scan.Min))
  {
    vtkErrorMacro("The input is constant (" << (scan.Finite ? scan.Min : 0.0)
                                            << (scan.Finite ? "" : ", no finite voxel")
                                            << "): there is no tissue contrast to threshold.");
    return 0;
  }
  if (scan.IntegerType && this->MaximumLabelValues > 0 &&
    scan.DistinctValues <= this->MaximumLabelValues)
  {
    vtkErrorMacro("The input has only " << scan.DistinctValues << " distinct values ("
                                        << scan.Min << " .. " << scan.Max
                                        << "): it looks like a label image, not a T1 MRI "
                                           "(raise MaximumLabelValues if it really is one).");
    return 0;
  }
  if (tissue::LooksLikeHounsfieldCT(scan))
  {
    const double percent = std::round(1000.0 * scan.BelowAirHU / scan.Finite) / 10.0;
    vtkErrorMacro("" << percent << " % of the voxels are below " << tissue::AirHU << " (minimum " << scan.Min
                     << "): this looks like a CT in Hounsfield units, not a T1 MRI; "
                        "pass the MRI of the case.");
    return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::ComputeThresholds(Context& c)
{
  // Tissue statistics (estimated or given), then the thresholds of (1).
  tissue::Statistics& st = c.Tissue;
  const InputScan& scan = c.Scan;
  if (this->AutomaticStatistics)
  {
    bool ok = false;
    switch (c.Scalars->GetDataType())
    {
      vtkTemplateMacro(ok = tissue::EstimateStatistics(
                         static_cast<const VTK_TT*>(c.InPtr), c.Dims, scan.Min, scan.Max, st));
    }
    if (!ok)
    {
      vtkErrorMacro("Step 1 (threshold): the tissue statistics could not be estimated (head "
                    "threshold "
        << st.HeadThreshold << ", " << st.CentralVoxels
        << " voxels in the central region); turn AutomaticStatistics off and give "
           "VentricleMean/Sigma and WhiteMatterMean/Sigma.");
      return 0;
    }
    // T1 contrast: white matter is several times brighter than fluid above
    // the air level (ratio 0.6-0.75 on the phantom and real heads). A CT
    // stored with an offset (air 0, soft tissue ~1040) has all brain tissue
    // within a few per cent of that distance.
    const double contrast = (st.White - st.Ventricle) / std::max(st.White - scan.Min, 1e-300);
    if (!(contrast >= 0.1))
    {
      vtkErrorMacro("Step 1 (threshold): the brain's classes (fluid "
        << st.Ventricle << ", white matter " << st.White << ") differ by only "
        << std::round(1000.0 * contrast) / 10.0 << " % of their distance from the background ("
        << scan.Min << "): no T1 contrast; this looks like a CT (Hounsfield units with an "
                       "offset) or a non-T1 image; pass the T1 MRI of the case, or give the "
                       "statistics (AutomaticStatistics off).");
      return 0;
    }
  }
  else
  {
    st.Ventricle = this->VentricleMean;
    st.VentricleSigma = this->VentricleSigma;
    st.White = this->WhiteMatterMean;
    st.WhiteSigma = this->WhiteMatterSigma;
    st.Grey = 0.5 * (st.Ventricle + st.White);
  }
  this->EstimatedVentricleMean = st.Ventricle;
  this->EstimatedVentricleSigma = st.VentricleSigma;
  this->EstimatedGreyMatterMean = st.Grey;
  this->EstimatedWhiteMatterMean = st.White;
  this->EstimatedWhiteMatterSigma = st.WhiteSigma;
  this->LowThreshold = st.Ventricle - this->LowSigmas * st.VentricleSigma;
  this->HighThreshold = st.White + this->HighSigmas * st.WhiteSigma;
  c.Lap(this->Internal->Seconds[0]);

  std::ostringstream used;
  used << "thresholds [" << this->LowThreshold << ", " << this->HighThreshold << "] from ventricles "
       << st.Ventricle << " +- " << st.VentricleSigma << " and white matter " << st.White << " +- "
       << st.WhiteSigma << (this->AutomaticStatistics ? " (estimated from the histogram)" : " (given)");
  c.Used = used.str();
  c.Hint = this->AutomaticStatistics
    ? "; check that the input is a T1 MRI of a head, or give the statistics "
      "(AutomaticStatistics off)"
    : "; check the given statistics against the image's grey values";
  if (!(this->HighThreshold > this->LowThreshold))
  {
    vtkErrorMacro("Step 1 (threshold): empty intensity range, " << c.Used << c.Hint << ".");
    return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSSkullStrip::ComputeStructuringElements(Context& c)
{
  for (int a = 0; a < 3; ++a)
  {
    // A bridge is at least one voxel thick, so an erosion meant to cut one
    // must take at least MinimumErosionRadius voxels whatever the spacing.
    const int least = this->MinimumErosionRadius;
    c.Bridge[a] = this->BridgeErosionSize > 0
      ? std::max(least, morph::CubeRadius(this->BridgeErosionSize, c.Spacing[a]))
      : 0;
    c.Connection[a] = this->ConnectionErosionSize > 0
      ? std::max(least, morph::CubeRadius(this->ConnectionErosionSize, c.Spacing[a]))
      : 0;
    const int margin =
      std::max(1, morph::CubeRadius(2.0 * this->ReconstructionMargin, c.Spacing[a]));
    c.Reconstruction[a] = c.Bridge[a] + c.Connection[a] + margin;
  }
  c.VoxelML = c.Spacing[0] * c.Spacing[1] * c.Spacing[2] / 1000.0;
}

//------------------------------------------------------------------------------
int vtkDBSSkullStrip::FinishStep(Context& c, int step, double progress)
{
  if (this->KeepSteps)
  {
    const morph::Mask& m = c.MaskOf(step);
    vtkNew<vtkImageData> image;
    image->CopyStructure(c.Input);
    image->SetDirectionMatrix(c.Input->GetDirectionMatrix());
    vtkNew<vtkUnsignedCharArray> array;
    array->SetName(StepNames[step]);
    array->SetNumberOfValues(c.N);
    std::copy(m.begin(), m.end(), array->GetPointer(0));
    image->GetPointData()->SetScalars(array);
    this->Internal->Steps[step] = image;
  }
  c.Lap(this->Internal->Seconds[step]);
  this->UpdateProgress(progress);
  // A progress observer may have asked to stop (a stale interactive run).
  if (this->AbortExecute)
  {
    vtkErrorMacro("aborted (AbortExecute) after step " << step << " (" << StepNames[step]
                                                       << "); no mask is returned.");
    return 0;
  }
  return 1;
}

int vtkDBSSkullStrip::CheckNotEmpty(const Context& c, int step, const char* why)
{
  if (morph::Count(c.MaskOf(step)) > 0)
  {
    return 1;
  }
  vtkErrorMacro("Step " << step << " (" << StepNames[step] << ") left no voxel: " << why << "; "
                        << c.Used << c.Hint << ".");
  return 0;
}

//------------------------------------------------------------------------------
// (1) T = { low <= I <= high }
int vtkDBSSkullStrip::ThresholdIntensities(Context& c)
{
  c.Threshold.assign(c.N, 0);
  switch (c.Scalars->GetDataType())
  {
    vtkTemplateMacro(ThresholdImage(static_cast<const VTK_TT*>(c.InPtr), c.N, this->LowThreshold,
      this->HighThreshold, c.Threshold));
  }
  return this->FinishStep(c, ThresholdStep, 0.1) && this->CheckNotEmpty(c, ThresholdStep, "no voxel lies between the thresholds");
}

// (2) E1 = T eroded by the bridge cube
int vtkDBSSkullStrip::ErodeBridges(Context& c)
{
  c.Work = c.Threshold;
  morph::Box(c.Work, c.Dims, c.Bridge, false);
  return this->FinishStep(c, BridgeErosionStep, 0.2) && this->CheckNotEmpty(
    c, BridgeErosionStep, "the erosion removed the whole thresholded image");
}

// (3) F = E1 with the small holes of the acquisition's slices filled
int vtkDBSSkullStrip::FillSmallSliceHoles(Context& c)
{
  // Slices normal to the axis of largest spacing: the acquisition's slices.
  const double* spacing = c.Spacing;
  int sliceAxis = 2;
  for (int a = 1; a >= 0; --a)
  {
    if (spacing[a] > spacing[sliceAxis] * (1.0 + 1e-6))
    {
      sliceAxis = a;
    }
  }
  const double pixelArea = spacing[0] * spacing[1] * spacing[2] / spacing[sliceAxis];
  const long long maxHole = this->MaximumSliceHoleArea > 0
    ? std::max<long long>(1, static_cast<long long>(this->MaximumSliceHoleArea / pixelArea))
    : 0;
  morph::FillSliceHoles(c.Work, c.Dims, sliceAxis, maxHole);
  return this->FinishStep(c, SliceFillStep, 0.3);
}

// (4) E2 = F eroded by the connection cube
int vtkDBSSkullStrip::ErodeConnections(Context& c)
{
  morph::Box(c.Work, c.Dims, c.Connection, false);
  return this->FinishStep(c, ConnectionErosionStep, 0.4) && this->CheckNotEmpty(c, ConnectionErosionStep,
    "the brain region is thinner than the erosion cubes (or the thresholds miss it)");
}

// (5) M = the largest component of E2
int vtkDBSSkullStrip::ExtractMarker(Context& c)
{
  KeepLargestComponent(c.Work, c.Dims);
  return this->FinishStep(c, MarkerStep, 0.55) && this->CheckNotEmpty(c, MarkerStep, "no connected component");
}

// (6) R = the largest component of (M dilated by the reconstruction cube) and T
int vtkDBSSkullStrip::ReconstructBrain(Context& c)
{
  morph::Mask& work = c.Work;
  const morph::Mask& threshold = c.Threshold;
  morph::Box(work, c.Dims, c.Reconstruction, true);
  vtkSMPTools::For(0, c.N, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType i = begin; i < end; ++i)
    {
      work[i] = work[i] & threshold[i];
    }
  });
  KeepLargestComponent(work, c.Dims);
  return this->FinishStep(c, ReconstructionStep, 0.75) &&
    this->CheckNotEmpty(c, ReconstructionStep, "the dilated marker does not meet the threshold image");
}

// (7) R' = R with the holes of every slice along all three axes filled;
// the brain volume must be plausible
int vtkDBSSkullStrip::FillAllHoles(Context& c)
{
  for (int axis = 0; axis < 3; ++axis)
  {
    morph::FillSliceHoles(c.Work, c.Dims, axis);
  }
  if (!this->FinishStep(c, FinalFillStep, 0.9))
  {
    return 0;
  }

  this->BrainVolume = morph::Count(c.Work) * c.VoxelML;
  if (this->BrainVolume < this->MinimumBrainVolume)
  {
    vtkErrorMacro("Step 7 (" << StepNames[FinalFillStep] << "): the brain found is only "
                             << this->BrainVolume << " ml, less than MinimumBrainVolume "
                             << this->MinimumBrainVolume << " ml; " << c.Used << c.Hint << ".");
    return 0;
  }
  if (this->BrainVolume > this->MaximumBrainVolume)
  {
    vtkErrorMacro("Step 7 (" << StepNames[FinalFillStep] << "): the region found is "
                             << this->BrainVolume << " ml, more than MaximumBrainVolume "
                             << this->MaximumBrainVolume
                             << " ml: the erosions did not separate brain from scalp; "
                             << c.Used << "; try larger erosion sizes, or check the input"
                             << ".");
    return 0;
  }
  return 1;
}

// (8) the mask R' and the input inside it
int vtkDBSSkullStrip::WriteOutputs(Context& c, vtkImageData* maskOut, vtkImageData* brainOut)
{
  // The whole input grid, whatever extent downstream asked for: the mask is
  // only meaningful as a whole.
  vtkImageData* input = c.Input;
  vtkDataArray* scalars = c.Scalars;
  const vtkIdType n = c.N;
  for (vtkImageData* out : { maskOut, brainOut })
  {
    out->SetExtent(input->GetExtent());
    out->SetSpacing(input->GetSpacing());
    out->SetOrigin(input->GetOrigin());
    out->SetDirectionMatrix(input->GetDirectionMatrix());
  }
  maskOut->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  brainOut->AllocateScalars(scalars->GetDataType(), 1);
  if (maskOut->GetNumberOfPoints() != n || brainOut->GetNumberOfPoints() != n ||
    brainOut->GetScalarType() != scalars->GetDataType())
  {
    vtkErrorMacro("Could not allocate the outputs (" << n << " voxels).");
    return 0;
  }
  maskOut->GetPointData()->GetScalars()->SetName("BrainMask");
  brainOut->GetPointData()->GetScalars()->SetName(
    scalars->GetName() ? scalars->GetName() : "Brain");
  std::copy(c.Work.begin(), c.Work.end(), static_cast<std::uint8_t*>(maskOut->GetScalarPointer()));
  switch (scalars->GetDataType())
  {
    vtkTemplateMacro(ApplyMask(static_cast<const VTK_TT*>(c.InPtr), c.Work.data(), n,
      static_cast<VTK_TT*>(brainOut->GetScalarPointer())));
  }
  c.Lap(this->Internal->Seconds[8]);
  this->UpdateProgress(1.0);
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSSkullStrip::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "BridgeErosionSize: " << this->BridgeErosionSize << " mm\n";
  os << indent << "ConnectionErosionSize: " << this->ConnectionErosionSize << " mm\n";
  os << indent << "MaximumSliceHoleArea: " << this->MaximumSliceHoleArea << " mm2\n";
  os << indent << "MinimumErosionRadius: " << this->MinimumErosionRadius << " voxels\n";
  os << indent << "ReconstructionMargin: " << this->ReconstructionMargin << " mm\n";
  os << indent << "AutomaticStatistics: " << (this->AutomaticStatistics ? "On" : "Off") << "\n";
  os << indent << "VentricleMean: " << this->VentricleMean << "\n";
  os << indent << "VentricleSigma: " << this->VentricleSigma << "\n";
  os << indent << "WhiteMatterMean: " << this->WhiteMatterMean << "\n";
  os << indent << "WhiteMatterSigma: " << this->WhiteMatterSigma << "\n";
  os << indent << "LowSigmas: " << this->LowSigmas << "\n";
  os << indent << "HighSigmas: " << this->HighSigmas << "\n";
  os << indent << "MinimumBrainVolume: " << this->MinimumBrainVolume << " ml\n";
  os << indent << "MaximumBrainVolume: " << this->MaximumBrainVolume << " ml\n";
  os << indent << "MaximumLabelValues: " << this->MaximumLabelValues << "\n";
  os << indent << "KeepSteps: " << (this->KeepSteps ? "On" : "Off") << "\n";
  os << indent << "LowThreshold: " << this->LowThreshold << "\n";
  os << indent << "HighThreshold: " << this->HighThreshold << "\n";
  os << indent << "BrainVolume: " << this->BrainVolume << " ml\n";
}
