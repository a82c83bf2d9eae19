// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSRigidRegistration.h"

#include "dbsITKImageBridge.h"

#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMatrix4x4.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include "itkBinaryBallStructuringElement.h"
#include "itkBinaryDilateImageFilter.h"
#include "itkBinaryThresholdImageFilter.h"
#include "itkCenteredTransformInitializer.h"
#include "itkCommand.h"
#include "itkConnectedComponentImageFilter.h"
#include "itkImageMaskSpatialObject.h"
#include "itkImageRegionConstIteratorWithIndex.h"
#include "itkImageRegistrationMethodv4.h"
#include "itkLinearInterpolateImageFunction.h"
#include "itkMattesMutualInformationImageToImageMetricv4.h"
#include "itkOtsuThresholdImageFilter.h"
#include "itkRegionOfInterestImageFilter.h"
#include "itkRegistrationParameterScalesFromPhysicalShift.h"
#include "itkRegularStepGradientDescentOptimizerv4.h"
#include "itkRelabelComponentImageFilter.h"
#include "itkResampleImageFilter.h"
#include "itkVersorRigid3DTransform.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

vtkStandardNewMacro(vtkDBSRigidRegistration);

namespace
{
using dbs::itkbridge::FloatImage;
using dbs::itkbridge::MaskImage;
using LabelImage = itk::Image<unsigned int, 3>;
using TransformType = itk::VersorRigid3DTransform<double>;
using OptimizerType = itk::RegularStepGradientDescentOptimizerv4<double>;
using MetricType = itk::MattesMutualInformationImageToImageMetricv4<FloatImage, FloatImage>;
using RegistrationType = itk::ImageRegistrationMethodv4<FloatImage, FloatImage, TransformType>;
using ScalesType = itk::RegistrationParameterScalesFromPhysicalShift<MetricType>;
using MaskObjectType = itk::ImageMaskSpatialObject<3>;

// One line for an image problem, or empty when the image is usable.
std::string CheckImage(vtkImageData* image, const char* name)
{
  std::ostringstream msg;
  if (!image || image->GetNumberOfPoints() == 0 || !image->GetPointData()->GetScalars())
  {
    msg << name << " image is empty (no voxels or no scalars)";
    return msg.str();
  }
  int dims[3];
  image->GetDimensions(dims);
  if (dims[0] < 4 || dims[1] < 4 || dims[2] < 4)
  {
    msg << name << " image has " << dims[0] << " x " << dims[1] << " x " << dims[2]
        << " voxels; registration needs a 3-D image of at least 4 voxels per axis";
    return msg.str();
  }
  if (image->GetPointData()->GetScalars()->GetNumberOfComponents() != 1)
  {
    msg << name << " image has " << image->GetPointData()->GetScalars()->GetNumberOfComponents()
        << " components; a single scalar component is required";
    return msg.str();
  }
  const double* s = image->GetSpacing();
  for (int a = 0; a < 3; ++a)
  {
    if (!std::isfinite(s[a]) || s[a] < 0.05 || s[a] > 20.0)
    {
      msg << name << " image spacing " << s[0] << " x " << s[1] << " x " << s[2]
          << " is outside [0.05, 20] mm (not in millimetres?)";
      return msg.str();
    }
  }
  return std::string();
}

// The largest connected component of `binary` (face and edge connected).
LabelImage::Pointer SortedComponents(MaskImage* binary)
{
  auto components = itk::ConnectedComponentImageFilter<MaskImage, LabelImage>::New();
  components->SetInput(binary);
  auto relabel = itk::RelabelComponentImageFilter<LabelImage, LabelImage>::New();
  relabel->SetInput(components->GetOutput());
  relabel->Update();
  return relabel->GetOutput();
}

MaskImage::Pointer Threshold(FloatImage* image, double lower)
{
  auto threshold = itk::BinaryThresholdImageFilter<FloatImage, MaskImage>::New();
  threshold->SetInput(image);
  threshold->SetLowerThreshold(static_cast<float>(lower));
  threshold->SetUpperThreshold(itk::NumericTraits<float>::max());
  threshold->SetInsideValue(1);
  threshold->SetOutsideValue(0);
  threshold->Update();
  return threshold->GetOutput();
}

// Stops the optimiser when the VTK filter is aborted and reports progress.
class IterationObserver : public itk::Command
{
public:
  using Self = IterationObserver;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self);
  vtkDBSRigidRegistration* Filter = nullptr;
  OptimizerType* Optimizer = nullptr;
  RegistrationType* Registration = nullptr;
  int Levels = 1;
  int MaximumIterations = 1;
  int Iterations = 0;
  bool Aborted = false;

  void Execute(itk::Object* caller, const itk::EventObject& event) override
  {
    this->Execute(const_cast<const itk::Object*>(caller), event);
  }
  void Execute(const itk::Object*, const itk::EventObject& event) override
  {
    if (!itk::IterationEvent().CheckEvent(&event))
    {
      return;
    }
    ++this->Iterations;
    const double level = static_cast<double>(this->Registration->GetCurrentLevel());
    const double within =
      std::min(1.0, this->Optimizer->GetCurrentIteration() / double(this->MaximumIterations));
    this->Filter->UpdateProgress((level + within) / this->Levels);
    if (this->Filter->GetAbortExecute())
    {
      this->Aborted = true;
      this->Optimizer->StopOptimization();
    }
  }
};

// Skips the remaining levels once aborted (the optimiser restarts per level).
class LevelObserver : public itk::Command
{
public:
  using Self = LevelObserver;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self);
  IterationObserver* Iterations = nullptr;
  OptimizerType* Optimizer = nullptr;
  void Execute(itk::Object* caller, const itk::EventObject& event) override
  {
    this->Execute(const_cast<const itk::Object*>(caller), event);
  }
  void Execute(const itk::Object*, const itk::EventObject&) override
  {
    if (this->Iterations->Aborted)
    {
      this->Optimizer->SetNumberOfIterations(0);
    }
  }
};
}

// The private steps of RequestData, in the order of the class documentation.
class vtkDBSRigidRegistrationSteps
{
public:
  vtkDBSRigidRegistration* Self;
  FloatImage::Pointer Fixed, Moving, MetricMoving;
  MaskImage::Pointer FixedMask, MovingMask;
  MaskImage::Pointer FixedHead, MovingHead; // for the overlap check
  TransformType::Pointer Transform = TransformType::New();
  std::string Error;

  // Step 2 for the CT: every voxel except the bright components other than the
  // largest (the head): the frame posts and rods are left out, air is kept.
  // MetricMoving is the CT with those components painted `background`: what
  // the metric sees, without a mask test per sample (10-20 % of the time).
  void MovingHeadMask(double threshold, double background)
  {
    this->MovingHead = Threshold(this->Moving, threshold);
    LabelImage::Pointer labels = SortedComponents(this->MovingHead);
    this->MovingMask = MaskImage::New();
    this->MovingMask->CopyInformation(this->Moving);
    this->MovingMask->SetRegions(this->Moving->GetLargestPossibleRegion());
    this->MovingMask->Allocate();
    const unsigned int* l = labels->GetBufferPointer();
    unsigned char* m = this->MovingMask->GetBufferPointer();
    unsigned char* h = this->MovingHead->GetBufferPointer();
    const size_t n = this->Moving->GetLargestPossibleRegion().GetNumberOfPixels();
    this->MetricMoving = FloatImage::New();
    this->MetricMoving->CopyInformation(this->Moving);
    this->MetricMoving->SetRegions(this->Moving->GetLargestPossibleRegion());
    this->MetricMoving->Allocate();
    const float* v = this->Moving->GetBufferPointer();
    float* painted = this->MetricMoving->GetBufferPointer();
    for (size_t i = 0; i < n; ++i)
    {
      m[i] = (l[i] <= 1) ? 1 : 0; // background or the head
      h[i] = (l[i] == 1) ? 1 : 0;
      painted[i] = m[i] ? v[i] : static_cast<float>(background);
    }
  }

  // Step 2 for the MRI: the components above the Otsu threshold with at least
  // 5 % of the largest one's voxels (a T1's dark skull parts the bright scalp
  // from the brain: both are the head); the fixed image is cropped to their
  // bounding box grown by `margin` mm. Small specks of noise drop out.
  void FixedHeadBox(double margin)
  {
    auto otsu = itk::OtsuThresholdImageFilter<FloatImage, MaskImage>::New();
    otsu->SetInput(this->Fixed);
    otsu->SetNumberOfHistogramBins(128);
    otsu->Update();
    this->FixedHead = Threshold(this->Fixed, otsu->GetThreshold());
    auto components = itk::ConnectedComponentImageFilter<MaskImage, LabelImage>::New();
    components->SetInput(this->FixedHead);
    auto relabel = itk::RelabelComponentImageFilter<LabelImage, LabelImage>::New();
    relabel->SetInput(components->GetOutput());
    relabel->Update();
    const auto& sizes = relabel->GetSizeOfObjectsInPixels();
    unsigned int keep = 0;
    while (keep < sizes.size() && sizes[keep] * 20 >= sizes.front())
    {
      ++keep;
    }
    LabelImage::Pointer labels = relabel->GetOutput();
    unsigned char* h = this->FixedHead->GetBufferPointer();
    const auto region = this->Fixed->GetLargestPossibleRegion();
    itk::Index<3> lo = region.GetUpperIndex(), hi = region.GetIndex();
    itk::ImageRegionConstIteratorWithIndex<LabelImage> it(labels, region);
    for (size_t i = 0; !it.IsAtEnd(); ++it, ++i)
    {
      h[i] = (it.Get() >= 1 && it.Get() <= keep) ? 1 : 0;
      if (h[i])
      {
        const auto idx = it.GetIndex();
        for (int a = 0; a < 3; ++a)
        {
          lo[a] = std::min(lo[a], idx[a]);
          hi[a] = std::max(hi[a], idx[a]);
        }
      }
    }
    if (hi[0] < lo[0])
    {
      return;
    }
    FloatImage::RegionType box;
    for (int a = 0; a < 3; ++a)
    {
      const auto grow = static_cast<itk::IndexValueType>(std::ceil(margin / this->Fixed->GetSpacing()[a]));
      lo[a] = std::max(region.GetIndex()[a], lo[a] - grow);
      hi[a] = std::min(region.GetUpperIndex()[a], hi[a] + grow);
    }
    box.SetIndex(lo);
    box.SetUpperIndex(hi);
    auto crop = itk::RegionOfInterestImageFilter<FloatImage, FloatImage>::New();
    crop->SetInput(this->Fixed);
    crop->SetRegionOfInterest(box);
    crop->Update();
    this->Fixed = crop->GetOutput();
  }

  // Step 2 for the MRI samples: the head grown by `margin` mm (a ball), so that
  // the metric samples the head and the skin/air edge, not the air of the box.
  MaskImage::Pointer FixedSampleMask(double margin)
  {
    using Ball = itk::BinaryBallStructuringElement<unsigned char, 3>;
    Ball ball;
    Ball::SizeType radius;
    for (int a = 0; a < 3; ++a)
    {
      radius[a] = static_cast<itk::SizeValueType>(std::ceil(margin / this->FixedHead->GetSpacing()[a]));
    }
    ball.SetRadius(radius);
    ball.CreateStructuringElement();
    auto dilate = itk::BinaryDilateImageFilter<MaskImage, MaskImage, Ball>::New();
    dilate->SetInput(this->FixedHead);
    dilate->SetKernel(ball);
    dilate->SetForegroundValue(1);
    dilate->Update();
    return dilate->GetOutput();
  }

  // Step 4's parameter scales: about `count` MRI head voxel centres, evenly
  // spread, where the physical-shift estimator probes the transform (instead
  // of the corners of the cropped box, which lie outside the head and give
  // rotations too large a scale against translations).
  ScalesType::VirtualPointSetType::Pointer HeadPoints(size_t count) const
  {
    using PointSetType = ScalesType::VirtualPointSetType;
    const size_t n = this->FixedHead->GetLargestPossibleRegion().GetNumberOfPixels();
    const unsigned char* h = this->FixedHead->GetBufferPointer();
    const size_t total = static_cast<size_t>(std::count(h, h + n, static_cast<unsigned char>(1)));
    const size_t stride = std::max<size_t>(1, total / std::max<size_t>(1, count));
    auto container = PointSetType::PointsContainer::New();
    itk::ImageRegionConstIteratorWithIndex<MaskImage> it(
      this->FixedHead, this->FixedHead->GetLargestPossibleRegion());
    size_t seen = 0, id = 0;
    for (; !it.IsAtEnd(); ++it)
    {
      if (it.Get() && seen++ % stride == 0)
      {
        FloatImage::PointType p;
        this->FixedHead->TransformIndexToPhysicalPoint(it.GetIndex(), p);
        container->InsertElement(id++, p);
      }
    }
    auto points = PointSetType::New();
    points->SetPoints(container);
    return points;
  }

  // Step 3: centres of mass of the two heads, then the overlap check.
  bool Initialise(double minimumOverlap)
  {
    auto toFloat = [](MaskImage* mask) {
      FloatImage::Pointer f = FloatImage::New();
      f->CopyInformation(mask);
      f->SetRegions(mask->GetLargestPossibleRegion());
      f->Allocate();
      std::transform(mask->GetBufferPointer(),
        mask->GetBufferPointer() + mask->GetLargestPossibleRegion().GetNumberOfPixels(),
        f->GetBufferPointer(), [](unsigned char v) { return static_cast<float>(v); });
      return f;
    };
    FloatImage::Pointer fixedHead = toFloat(this->FixedHead);
    FloatImage::Pointer movingHead = toFloat(this->MovingHead);
    using Initializer = itk::CenteredTransformInitializer<TransformType, FloatImage, FloatImage>;
    auto initializer = Initializer::New();
    initializer->SetTransform(this->Transform);
    initializer->SetFixedImage(fixedHead);
    initializer->SetMovingImage(movingHead);
    initializer->MomentsOn();
    initializer->InitializeTransform();

    // Fraction of the MRI head (every second voxel per axis) that lands in the CT head.
    const auto region = this->FixedHead->GetLargestPossibleRegion();
    long long inside = 0, total = 0;
    itk::ImageRegionConstIteratorWithIndex<MaskImage> it(this->FixedHead, region);
    for (; !it.IsAtEnd(); ++it)
    {
      const auto idx = it.GetIndex();
      if (!it.Get() || (idx[0] | idx[1] | idx[2]) & 1)
      {
        continue;
      }
      ++total;
      FloatImage::PointType p;
      this->FixedHead->TransformIndexToPhysicalPoint(idx, p);
      const auto q = this->Transform->TransformPoint(p);
      itk::Index<3> m;
      if (this->MovingHead->TransformPhysicalPointToIndex(q, m) && this->MovingHead->GetPixel(m))
      {
        ++inside;
      }
    }
    const double overlap = total ? double(inside) / double(total) : 0.0;
    if (overlap < minimumOverlap)
    {
      std::ostringstream msg;
      msg << "CT and MRI do not overlap after the centre-of-mass alignment: " << 100.0 * overlap
          << " % of the MRI head lies in the CT head (at least " << 100.0 * minimumOverlap
          << " % needed); check that both images show the same head";
      this->Error = msg.str();
      return false;
    }
    return true;
  }
};

//------------------------------------------------------------------------------
vtkDBSRigidRegistration::vtkDBSRigidRegistration()
  : NumberOfLevels(3)
  , NumberOfHistogramBins(32)
  , SamplingFraction(0.1)
  , MaximumIterations(500)
  , InitialStepLength(2.0)
  , MinimumStepLength(0.001)
  , RelaxationFactor(0.7)
  , FixedMaskMargin(5.0)
  , MovingMaskThreshold(-300.0)
  , MinimumOverlap(0.1)
  , MovingBackground(-1000.0)
  , MovingIsCT(true)
  , GradientImages(false)
  , Seed(1)
  , FinalMetricValue(0.0)
  , NumberOfIterations(0)
  , ElapsedSeconds(0.0)
{
  this->SetNumberOfInputPorts(4);
  this->SetNumberOfOutputPorts(1);
  vtkMatrix4x4::Identity(this->Result);
  vtkMatrix4x4::Identity(this->Initial);
}

vtkDBSRigidRegistration::~vtkDBSRigidRegistration() = default;

//------------------------------------------------------------------------------
#define DBS_RANGE_SETTER(Name, Type, Low, High, LowOpen, Text)                                     \
  void vtkDBSRigidRegistration::Set##Name(Type value)                                              \
  {                                                                                                \
    if (!(value >= (Low) && value <= (High)) || ((LowOpen) && value == (Low)))                     \
    {                                                                                              \
      vtkErrorMacro(#Name " " << value << " is outside " Text "; unchanged");                     \
      return;                                                                                      \
    }                                                                                              \
    if (this->Name != value)                                                                       \
    {                                                                                              \
      this->Name = value;                                                                          \
      this->Modified();                                                                            \
    }                                                                                              \
  }

DBS_RANGE_SETTER(NumberOfLevels, int, 1, 6, false, "[1, 6]")
DBS_RANGE_SETTER(NumberOfHistogramBins, int, 8, 256, false, "[8, 256]")
DBS_RANGE_SETTER(SamplingFraction, double, 0.0, 1.0, true, "(0, 1]")
DBS_RANGE_SETTER(MaximumIterations, int, 1, 100000, false, "[1, 100000]")
DBS_RANGE_SETTER(InitialStepLength, double, 0.0, 100.0, true, "(0, 100]")
DBS_RANGE_SETTER(RelaxationFactor, double, 0.0, 0.95, true, "(0, 0.95]")
DBS_RANGE_SETTER(FixedMaskMargin, double, 0.0, 50.0, false, "[0, 50] mm")
DBS_RANGE_SETTER(MovingMaskThreshold, double, -1000.0, 1000.0, false, "[-1000, 1000] HU")
DBS_RANGE_SETTER(MinimumOverlap, double, 0.0, 1.0, false, "[0, 1]")
DBS_RANGE_SETTER(Seed, int, 0, 2147483647, false, "[0, 2^31 - 1]")
#undef DBS_RANGE_SETTER

void vtkDBSRigidRegistration::SetMinimumStepLength(double length)
{
  if (!(length > 0.0 && length < this->InitialStepLength))
  {
    vtkErrorMacro("MinimumStepLength " << length << " is outside (0, InitialStepLength = "
                                       << this->InitialStepLength << "); unchanged");
    return;
  }
  if (this->MinimumStepLength != length)
  {
    this->MinimumStepLength = length;
    this->Modified();
  }
}

void vtkDBSRigidRegistration::GetMovingToFixedMatrix(vtkMatrix4x4* matrix) const
{
  matrix->DeepCopy(this->Result);
}

void vtkDBSRigidRegistration::GetInitialMovingToFixedMatrix(vtkMatrix4x4* matrix) const
{
  matrix->DeepCopy(this->Initial);
}

//------------------------------------------------------------------------------
int vtkDBSRigidRegistration::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  if (port == FixedMaskPort || port == MovingMaskPort)
  {
    info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  }
  return 1;
}

int vtkDBSRigidRegistration::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  // The output is the moving image on the fixed grid, in float.
  vtkInformation* fixedInfo = inputVector[FixedPort]->GetInformationObject(0);
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  int extent[6];
  double spacing[3], origin[3];
  fixedInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  fixedInfo->Get(vtkDataObject::SPACING(), spacing);
  fixedInfo->Get(vtkDataObject::ORIGIN(), origin);
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  outInfo->Set(vtkDataObject::SPACING(), spacing, 3);
  outInfo->Set(vtkDataObject::ORIGIN(), origin, 3);
  if (fixedInfo->Has(vtkDataObject::DIRECTION()))
  {
    outInfo->Set(vtkDataObject::DIRECTION(), fixedInfo->Get(vtkDataObject::DIRECTION()), 9);
  }
  vtkDataObject::SetPointDataActiveScalarInfo(outInfo, VTK_FLOAT, 1);
  return 1;
}

int vtkDBSRigidRegistration::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Registration needs every input whole.
  for (int port = 0; port < 4; ++port)
  {
    if (vtkInformation* info = inputVector[port]->GetInformationObject(0))
    {
      int whole[6];
      info->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
      info->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
    }
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSRigidRegistration::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  const auto start = std::chrono::steady_clock::now();
  this->NumberOfIterations = 0;
  this->FinalMetricValue = 0.0;
  this->StopCondition.clear();
  vtkMatrix4x4::Identity(this->Result);
  vtkMatrix4x4::Identity(this->Initial);
  vtkImageData* fixed = vtkImageData::GetData(inputVector[FixedPort]);
  vtkImageData* moving = vtkImageData::GetData(inputVector[MovingPort]);
  vtkImageData* fixedMask = vtkImageData::GetData(inputVector[FixedMaskPort]);
  vtkImageData* movingMask = vtkImageData::GetData(inputVector[MovingMaskPort]);
  vtkImageData* output = vtkImageData::GetData(outputVector);

  // Validation before work.
  for (auto check : { CheckImage(fixed, "fixed (MRI)"), CheckImage(moving, "moving (CT)") })
  {
    if (!check.empty())
    {
      vtkErrorMacro(<< check);
      return 0;
    }
  }
  if (this->MovingIsCT)
  {
    vtkDataArray* hu = moving->GetPointData()->GetScalars();
    const vtkIdType n = hu->GetNumberOfTuples();
    const vtkIdType stride = std::max<vtkIdType>(1, n / 200000);
    vtkIdType air = 0, seen = 0;
    for (vtkIdType i = 0; i < n; i += stride, ++seen)
    {
      air += hu->GetComponent(i, 0) < -500.0 ? 1 : 0;
    }
    if (air < 0.01 * seen)
    {
      double range[2];
      hu->GetRange(range, 0);
      vtkErrorMacro("moving (CT) image is not in Hounsfield units: " << 100.0 * air / seen
        << " % of voxels below -500 (air), values " << range[0] << " to " << range[1]
        << "; a CT shows air at about -1000 HU (MovingIsCT off for another modality)");
      return 0;
    }
  }

  vtkDBSRigidRegistrationSteps steps{ this };
  try
  {
    // Step 1: into ITK (LPS).
    steps.Fixed = dbs::itkbridge::ToITK(fixed);
    steps.Moving = dbs::itkbridge::ToITK(moving);

    // Step 2: masks.
    steps.FixedHeadBox(10.0);
    steps.MovingHeadMask(this->MovingMaskThreshold, this->MovingBackground);
    auto userMask = [&](vtkImageData* mask, FloatImage* grid, const char* name) -> MaskImage::Pointer {
      if (!mask)
      {
        return nullptr;
      }
      FloatImage::Pointer f = dbs::itkbridge::ToITK(mask);
      if (!f)
      {
        this->StopCondition = std::string(name) + " mask holds no scalars";
        return nullptr;
      }
      MaskImage::Pointer m = MaskImage::New();
      m->CopyInformation(f);
      m->SetRegions(f->GetLargestPossibleRegion());
      m->Allocate();
      size_t count = 0;
      const size_t n = f->GetLargestPossibleRegion().GetNumberOfPixels();
      for (size_t i = 0; i < n; ++i)
      {
        m->GetBufferPointer()[i] = f->GetBufferPointer()[i] != 0.0f ? 1 : 0;
        count += m->GetBufferPointer()[i];
      }
      (void)grid;
      if (count == 0)
      {
        this->StopCondition = std::string(name) + " mask is empty";
        return nullptr;
      }
      return m;
    };
    MaskImage::Pointer givenFixed = userMask(fixedMask, steps.Fixed, "fixed");
    MaskImage::Pointer givenMoving = userMask(movingMask, steps.Moving, "moving");
    if (!this->StopCondition.empty())
    {
      vtkErrorMacro(<< this->StopCondition);
      return 0;
    }
    if (givenMoving)
    {
      steps.MovingMask = givenMoving;
      steps.MetricMoving = steps.Moving;
    }
    {
      size_t head = 0;
      const size_t n = steps.FixedHead->GetLargestPossibleRegion().GetNumberOfPixels();
      for (size_t i = 0; i < n; ++i)
      {
        head += steps.FixedHead->GetBufferPointer()[i];
      }
      size_t ct = 0;
      const size_t m = steps.MovingHead->GetLargestPossibleRegion().GetNumberOfPixels();
      for (size_t i = 0; i < m; ++i)
      {
        ct += steps.MovingHead->GetBufferPointer()[i];
      }
      if (head == 0 || ct == 0)
      {
        vtkErrorMacro(<< (head == 0 ? "fixed (MRI) image has no head above its Otsu threshold"
                                    : "moving (CT) image has no voxel at or above MovingMaskThreshold")
                      << "; nothing to register");
        return 0;
      }
    }

    // Step 3: initialise.
    if (!steps.Initialise(this->MinimumOverlap))
    {
      vtkErrorMacro(<< steps.Error);
      return 0;
    }
    {
      vtkNew<vtkMatrix4x4> lpsFixedToMoving;
      double t[3] = { steps.Transform->GetOffset()[0], steps.Transform->GetOffset()[1],
        steps.Transform->GetOffset()[2] };
      vtkNew<vtkMatrix4x4> ras;
      dbs::itkbridge::LPSAffineToRAS(steps.Transform->GetMatrix(), t, ras);
      ras->Invert();
      vtkMatrix4x4::DeepCopy(this->Initial, ras);
    }

    // Step 4: register.
    auto metric = MetricType::New();
    metric->SetNumberOfHistogramBins(this->NumberOfHistogramBins);
    // Gradient images (recursive Gaussian) or central differences at the samples.
    metric->SetUseMovingImageGradientFilter(this->GradientImages);
    metric->SetUseFixedImageGradientFilter(this->GradientImages);
    MaskObjectType::Pointer movingMaskObject;
    if (givenMoving)
    {
      movingMaskObject = MaskObjectType::New();
      movingMaskObject->SetImage(steps.MovingMask);
      movingMaskObject->Update();
      metric->SetMovingImageMask(movingMaskObject);
    }
    MaskObjectType::Pointer fixedMaskObject = MaskObjectType::New();
    fixedMaskObject->SetImage(givenFixed ? givenFixed : steps.FixedSampleMask(this->FixedMaskMargin));
    fixedMaskObject->Update();
    metric->SetFixedImageMask(fixedMaskObject);

    auto optimizer = OptimizerType::New();
    optimizer->SetLearningRate(this->InitialStepLength);
    optimizer->SetMinimumStepLength(this->MinimumStepLength);
    optimizer->SetRelaxationFactor(this->RelaxationFactor);
    optimizer->SetNumberOfIterations(this->MaximumIterations);
    optimizer->SetGradientMagnitudeTolerance(1e-8);
    optimizer->SetReturnBestParametersAndValue(true);
    auto scales = ScalesType::New();
    scales->SetMetric(metric);
    scales->SetSmallParameterVariation(1e-3); // 1 µm-scale probe shifts
    scales->SetVirtualDomainPointSet(steps.HeadPoints(2000));
    optimizer->SetScalesEstimator(scales);
    optimizer->SetDoEstimateLearningRateOnce(false);
    optimizer->SetDoEstimateLearningRateAtEachIteration(false);

    auto registration = RegistrationType::New();
    registration->SetFixedImage(steps.Fixed);
    registration->SetMovingImage(steps.MetricMoving);
    registration->SetMetric(metric);
    registration->SetOptimizer(optimizer);
    registration->SetInitialTransform(steps.Transform);
    registration->InPlaceOn();
    RegistrationType::ShrinkFactorsArrayType shrink(this->NumberOfLevels);
    RegistrationType::SmoothingSigmasArrayType sigmas(this->NumberOfLevels);
    for (int l = 0; l < this->NumberOfLevels; ++l)
    {
      shrink[l] = 1u << (this->NumberOfLevels - 1 - l);
      sigmas[l] = 0.5 * shrink[l]; // half a coarse voxel; 0.5 at full resolution damps
                                   // the interpolation artefacts of MI on similar grids
    }
    registration->SetNumberOfLevels(this->NumberOfLevels);
    registration->SetShrinkFactorsPerLevel(shrink);
    registration->SetSmoothingSigmasPerLevel(sigmas);
    registration->SmoothingSigmasAreSpecifiedInPhysicalUnitsOff();
    registration->SetMetricSamplingStrategy(RegistrationType::MetricSamplingStrategyEnum::RANDOM);
    registration->SetMetricSamplingPercentage(this->SamplingFraction);
    registration->MetricSamplingReinitializeSeed(this->Seed);

    auto observer = IterationObserver::New();
    observer->Filter = this;
    observer->Optimizer = optimizer;
    observer->Registration = registration;
    observer->Levels = this->NumberOfLevels;
    observer->MaximumIterations = this->MaximumIterations;
    optimizer->AddObserver(itk::IterationEvent(), observer);
    auto levelObserver = LevelObserver::New();
    levelObserver->Iterations = observer;
    levelObserver->Optimizer = optimizer;
    registration->AddObserver(itk::MultiResolutionIterationEvent(), levelObserver);

    this->UpdateProgress(0.0);
    registration->Update();
    this->NumberOfIterations = observer->Iterations;
    if (observer->Aborted)
    {
      vtkErrorMacro("aborted (AbortExecute) after " << observer->Iterations << " iterations");
      return 0;
    }
    this->FinalMetricValue = optimizer->GetValue();
    this->StopCondition = optimizer->GetStopConditionDescription();

    const TransformType* final = registration->GetTransform();
    double t[3] = { final->GetOffset()[0], final->GetOffset()[1], final->GetOffset()[2] };
    vtkNew<vtkMatrix4x4> ras;
    dbs::itkbridge::LPSAffineToRAS(final->GetMatrix(), t, ras); // fixed -> moving
    ras->Invert();                                                // moving -> fixed
    vtkMatrix4x4::DeepCopy(this->Result, ras);

    // Step 5: the moving image on the (whole) fixed grid.
    FloatImage::Pointer fullFixed = dbs::itkbridge::ToITK(fixed);
    auto resample = itk::ResampleImageFilter<FloatImage, FloatImage>::New();
    resample->SetInput(steps.Moving);
    resample->SetTransform(final);
    resample->SetUseReferenceImage(true);
    resample->SetReferenceImage(fullFixed);
    resample->SetDefaultPixelValue(static_cast<float>(this->MovingBackground));
    resample->Update();
    vtkNew<vtkImageData> result;
    dbs::itkbridge::ToVTK(resample->GetOutput(), result);
    output->SetExtent(fixed->GetExtent());
    output->SetOrigin(fixed->GetOrigin());
    output->SetSpacing(fixed->GetSpacing());
    output->SetDirectionMatrix(fixed->GetDirectionMatrix());
    output->GetPointData()->SetScalars(result->GetPointData()->GetScalars());
    output->GetPointData()->GetScalars()->SetName("registered");
  }
  catch (const itk::ExceptionObject& e)
  {
    std::string what = e.GetDescription();
    what.erase(std::remove(what.begin(), what.end(), '\n'), what.end());
    vtkErrorMacro("ITK registration failed: " << what);
    return 0;
  }
  this->ElapsedSeconds =
    std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  this->UpdateProgress(1.0);
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSRigidRegistration::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "NumberOfLevels: " << this->NumberOfLevels << "\n";
  os << indent << "NumberOfHistogramBins: " << this->NumberOfHistogramBins << "\n";
  os << indent << "SamplingFraction: " << this->SamplingFraction << "\n";
  os << indent << "MaximumIterations: " << this->MaximumIterations << "\n";
  os << indent << "InitialStepLength: " << this->InitialStepLength << "\n";
  os << indent << "MinimumStepLength: " << this->MinimumStepLength << "\n";
  os << indent << "RelaxationFactor: " << this->RelaxationFactor << "\n";
  os << indent << "FixedMaskMargin: " << this->FixedMaskMargin << " mm\n";
  os << indent << "MovingMaskThreshold: " << this->MovingMaskThreshold << " HU\n";
  os << indent << "MinimumOverlap: " << this->MinimumOverlap << "\n";
  os << indent << "MovingBackground: " << this->MovingBackground << "\n";
  os << indent << "MovingIsCT: " << (this->MovingIsCT ? "On" : "Off") << "\n";
  os << indent << "Seed: " << this->Seed << "\n";
  os << indent << "GradientImages: " << (this->GradientImages ? "On" : "Off") << "\n";
  os << indent << "FinalMetricValue: " << this->FinalMetricValue << "\n";
  os << indent << "NumberOfIterations: " << this->NumberOfIterations << "\n";
  os << indent << "ElapsedSeconds: " << this->ElapsedSeconds << "\n";
  os << indent << "StopCondition: " << this->StopCondition << "\n";
}
