// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSHistogramEqualization.h"

#include "vtkDataArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPThreadLocal.h"
#include "vtkSMPTools.h"
#include "vtkStreamingDemandDrivenPipeline.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

vtkStandardNewMacro(vtkDBSHistogramEqualization);

namespace
{
// Value -> bin over the data range [Low, High].
struct Binning
{
  double Low = 0.0;
  double Scale = 0.0; // bins per intensity unit
  int Bins = 1;
  bool PerValue = false; // integer data, one bin per value: bin = x - Low exactly

  template <class T>
  int operator()(T x) const
  {
    if (this->PerValue)
    {
      return static_cast<int>(static_cast<long long>(x) - static_cast<long long>(this->Low));
    }
    const double b = std::floor((static_cast<double>(x) - this->Low) * this->Scale);
    return b < 0.0 ? 0 : (b >= this->Bins ? this->Bins - 1 : static_cast<int>(b));
  }
};

template <class Out>
inline Out Store(double y)
{
  if constexpr (std::is_floating_point<Out>::value)
  {
    return static_cast<Out>(y);
  }
  else
  {
    const double lo = static_cast<double>(std::numeric_limits<Out>::lowest());
    const double hi = static_cast<double>(std::numeric_limits<Out>::max());
    return static_cast<Out>(std::min(hi, std::max(lo, std::round(y))));
  }
}

// The voxels of one group (a slice orthogonal to `axis`, or everything when
// axis < 0), visited in memory order.
struct Groups
{
  int N[3];
  int Axis; // -1: one group, the volume

  int Count() const { return this->Axis < 0 ? 1 : this->N[this->Axis]; }

  template <class Fn>
  void ForEach(int group, Fn&& fn) const
  {
    const vtkIdType nx = this->N[0], ny = this->N[1], nz = this->N[2];
    if (this->Axis < 0)
    {
      for (vtkIdType v = 0; v < nx * ny * nz; ++v)
      {
        fn(v);
      }
    }
    else if (this->Axis == 2)
    {
      for (vtkIdType v = group * nx * ny; v < (group + 1) * nx * ny; ++v)
      {
        fn(v);
      }
    }
    else if (this->Axis == 1)
    {
      for (vtkIdType k = 0; k < nz; ++k)
        for (vtkIdType i = 0; i < nx; ++i)
          fn(i + nx * (group + ny * k));
    }
    else
    {
      for (vtkIdType k = 0; k < nz; ++k)
        for (vtkIdType j = 0; j < ny; ++j)
          fn(group + nx * (j + ny * k));
    }
  }
};

struct Settings
{
  Binning Bin;
  double Levels;
  const unsigned char* Mask; // null: every voxel may count
  bool UseThreshold;
  double Threshold;
};

struct Scratch
{
  std::vector<std::int64_t> Histogram;
};

// Histogram, cumulative transform and application for one group.
template <class In, class Out>
void EqualizeGroup(const In* in, Out* out, const Groups& groups, int group, const Settings& s,
  Scratch& scratch, std::vector<Out>& table)
{
  std::vector<std::int64_t>& histogram = scratch.Histogram;
  histogram.assign(s.Bin.Bins, 0);
  std::int64_t counted = 0;
  // Integer data with one bin per value and every voxel counted (the common
  // 8/16-bit case): index the histogram and, below, the output table by the
  // value itself.
  constexpr bool integerInput = std::is_integral<In>::value;
  const bool direct = integerInput && s.Bin.PerValue && !s.Mask && !s.UseThreshold;
  const long long low = static_cast<long long>(s.Bin.Low);
  if (direct)
  {
    groups.ForEach(group, [&](vtkIdType v) { ++histogram[static_cast<long long>(in[v]) - low]; });
    for (std::int64_t h : histogram)
    {
      counted += h;
    }
  }
  else
  {
    groups.ForEach(group, [&](vtkIdType v) {
      const In x = in[v];
      if ((s.Mask && !s.Mask[v]) || (s.UseThreshold && static_cast<double>(x) <= s.Threshold) ||
        (!integerInput && !std::isfinite(static_cast<double>(x))))
      {
        return;
      }
      ++histogram[s.Bin(x)];
      ++counted;
    });
  }
  int occupied = 0;
  for (std::int64_t h : histogram)
  {
    occupied += h > 0 ? 1 : 0;
  }
  if (occupied <= 1)
  {
    // Nothing to spread: a constant (or empty) group passes through.
    groups.ForEach(group, [&](vtkIdType v) { out[v] = Store<Out>(static_cast<double>(in[v])); });
    return;
  }
  table.resize(histogram.size());
  std::int64_t cumulative = 0;
  const double factor = (s.Levels - 1.0) / static_cast<double>(counted);
  for (std::size_t p = 0; p < histogram.size(); ++p)
  {
    cumulative += histogram[p];
    table[p] = Store<Out>(std::round(factor * static_cast<double>(cumulative)));
  }
  if (direct)
  {
    groups.ForEach(group, [&](vtkIdType v) { out[v] = table[static_cast<long long>(in[v]) - low]; });
    return;
  }
  groups.ForEach(group, [&](vtkIdType v) {
    const In x = in[v];
    out[v] = (!integerInput && std::isnan(static_cast<double>(x))) ? Store<Out>(static_cast<double>(x))
                                                                   : table[s.Bin(x)];
  });
}

template <class In, class Out>
struct GroupScratch
{
  Scratch Counts;
  std::vector<Out> Table;
};

template <class In, class Out>
void Equalize(const In* in, Out* out, const Groups& groups, const Settings& s)
{
  if (groups.Axis < 0)
  {
    GroupScratch<In, Out> scratch;
    EqualizeGroup(in, out, groups, 0, s, scratch.Counts, scratch.Table);
    return;
  }
  vtkSMPThreadLocal<GroupScratch<In, Out>> scratch;
  vtkSMPTools::For(0, groups.Count(), [&](vtkIdType begin, vtkIdType end) {
    GroupScratch<In, Out>& local = scratch.Local();
    for (vtkIdType g = begin; g < end; ++g)
    {
      EqualizeGroup(in, out, groups, static_cast<int>(g), s, local.Counts, local.Table);
    }
  });
}

// CLAHE through OpenCV, slice by slice.
template <class In, class Out>
void EqualizeCLAHE(const In* in, Out* out, const Groups& groups, double low, double high,
  bool eightBit, double levels, double clipLimit, int tiles)
{
  const int axis = groups.Axis;
  const int cols = groups.N[axis == 0 ? 1 : 0];
  const int rows = groups.N[axis == 2 ? 1 : 2];
  cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(clipLimit, cv::Size(tiles, tiles));
  const double maximum = eightBit ? 255.0 : 65535.0;
  const double scale = high > low ? maximum / (high - low) : 0.0;
  cv::Mat source(rows, cols, eightBit ? CV_8U : CV_16U);
  cv::Mat result;
  for (int g = 0; g < groups.Count(); ++g)
  {
    // ForEach visits a slice row by row, which is the cv::Mat's order too.
    vtkIdType q = 0;
    groups.ForEach(g, [&](vtkIdType v) {
      const double value = std::round((static_cast<double>(in[v]) - low) * scale);
      const double clamped = std::isnan(value) ? 0.0 : std::min(maximum, std::max(0.0, value));
      if (eightBit)
        source.ptr<std::uint8_t>()[q++] = static_cast<std::uint8_t>(clamped);
      else
        source.ptr<std::uint16_t>()[q++] = static_cast<std::uint16_t>(clamped);
    });
    clahe->apply(source, result);
    q = 0;
    groups.ForEach(g, [&](vtkIdType v) {
      const double level = eightBit ? result.ptr<std::uint8_t>()[q] : result.ptr<std::uint16_t>()[q];
      ++q;
      out[v] = Store<Out>(std::round(level / maximum * (levels - 1.0)));
    });
  }
}

template <class Out>
bool Holds(double value)
{
  return value >= static_cast<double>(std::numeric_limits<Out>::lowest()) &&
    value <= static_cast<double>(std::numeric_limits<Out>::max());
}

bool TypeHolds(int type, double value)
{
  switch (type)
  {
    vtkTemplateMacro(return Holds<VTK_TT>(value));
    default:
      return false;
  }
}
} // namespace

//------------------------------------------------------------------------------
vtkDBSHistogramEqualization::vtkDBSHistogramEqualization()
  : Mode(PerSlice)
  , SliceAxis(2)
  , NumberOfLevels(256)
  , NumberOfBins(0)
  , UseBackgroundThreshold(false)
  , BackgroundThreshold(0.0)
  , ClipLimit(2.0)
  , TileGridSize(8)
  , OutputScalarType(-1)
{
  this->SetNumberOfInputPorts(2);
}

//------------------------------------------------------------------------------
int vtkDBSHistogramEqualization::FillInputPortInformation(int port, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  if (port == 1)
  {
    info->Set(vtkAlgorithm::INPUT_IS_OPTIONAL(), 1);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSHistogramEqualization::ChooseOutputType(int inputType) const
{
  if (this->OutputScalarType >= 0)
  {
    return this->OutputScalarType;
  }
  if (inputType == VTK_FLOAT || inputType == VTK_DOUBLE)
  {
    return inputType;
  }
  const double top = this->NumberOfLevels - 1.0;
  if (TypeHolds(inputType, top) && TypeHolds(inputType, 0.0))
  {
    return inputType;
  }
  return top <= 65535.0 ? VTK_UNSIGNED_SHORT : VTK_UNSIGNED_INT;
}

//------------------------------------------------------------------------------
int vtkDBSHistogramEqualization::RequestInformation(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkInformation* inInfo = inputVector[0]->GetInformationObject(0);
  if (vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
        inInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS))
  {
    vtkDataObject::SetPointDataActiveScalarInfo(outputVector->GetInformationObject(0),
      this->ChooseOutputType(scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE())), 1);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSHistogramEqualization::RequestUpdateExtent(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector*)
{
  // Histograms span whole slices (or the volume): ask for everything.
  for (int port = 0; port < 2; ++port)
  {
    if (inputVector[port]->GetNumberOfInformationObjects() > 0)
    {
      vtkInformation* info = inputVector[port]->GetInformationObject(0);
      int whole[6];
      info->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), whole);
      info->Set(vtkStreamingDemandDrivenPipeline::UPDATE_EXTENT(), whole, 6);
    }
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSHistogramEqualization::RequestData(
  vtkInformation*, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  vtkImageData* input = vtkImageData::GetData(inputVector[0]);
  vtkImageData* mask = vtkImageData::GetData(inputVector[1]);
  vtkImageData* output = vtkImageData::GetData(outputVector);
  vtkDataArray* inScalars = input ? input->GetPointData()->GetScalars() : nullptr;
  if (!inScalars)
  {
    vtkErrorMacro("The input has no point scalars.");
    return 0;
  }
  if (inScalars->GetNumberOfComponents() != 1)
  {
    vtkErrorMacro("The input has " << inScalars->GetNumberOfComponents()
                                   << " components; histogram equalization needs exactly 1.");
    return 0;
  }
  const int outType = this->ChooseOutputType(inScalars->GetDataType());
  if (!TypeHolds(outType, 0.0))
  {
    vtkErrorMacro("OutputScalarType " << this->OutputScalarType << " is not a VTK scalar type.");
    return 0;
  }
  int extent[6];
  input->GetExtent(extent);
  Groups groups{ { extent[1] - extent[0] + 1, extent[3] - extent[2] + 1, extent[5] - extent[4] + 1 },
    this->Mode == Volume ? -1 : this->SliceAxis };
  const vtkIdType n = inScalars->GetNumberOfTuples();

  // The mask, as one byte per voxel.
  std::vector<unsigned char> maskBytes;
  if (mask)
  {
    vtkDataArray* maskScalars = mask->GetPointData()->GetScalars();
    int maskExtent[6];
    mask->GetExtent(maskExtent);
    if (!maskScalars || !std::equal(extent, extent + 6, maskExtent))
    {
      vtkErrorMacro("The mask must have scalars and the image's extent ("
        << extent[0] << ".." << extent[1] << ", " << extent[2] << ".." << extent[3] << ", "
        << extent[4] << ".." << extent[5] << ").");
      return 0;
    }
    maskBytes.resize(static_cast<std::size_t>(n));
    vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType v = begin; v < end; ++v)
      {
        maskBytes[v] = maskScalars->GetComponent(v, 0) != 0.0 ? 1 : 0;
      }
    });
  }
  if ((mask || this->UseBackgroundThreshold) && this->Mode == CLAHE)
  {
    vtkWarningMacro("CLAHE counts every voxel: the mask and the background threshold are ignored.");
  }

  // Data range over finite values.
  double range[2];
  inScalars->GetRange(range, 0);
  if (!(range[0] <= range[1]))
  {
    range[0] = range[1] = 0.0;
  }
  const bool integer = inScalars->GetDataType() != VTK_FLOAT && inScalars->GetDataType() != VTK_DOUBLE;
  Settings settings{};
  settings.Levels = this->NumberOfLevels;
  settings.Mask = mask ? maskBytes.data() : nullptr;
  settings.UseThreshold = this->UseBackgroundThreshold;
  settings.Threshold = this->BackgroundThreshold;
  settings.Bin.Low = range[0];
  const double values = integer ? range[1] - range[0] + 1.0 : range[1] - range[0];
  int bins = this->NumberOfBins;
  if (bins == 0)
  {
    bins = integer ? static_cast<int>(std::min(values, 65536.0)) : 4096;
  }
  settings.Bin.Bins = std::max(1, bins);
  settings.Bin.PerValue = integer && values == settings.Bin.Bins;
  settings.Bin.Scale = values > 0.0 ? settings.Bin.Bins / values : 0.0;

  output->SetExtent(extent);
  output->AllocateScalars(outType, 1);
  vtkDataArray* outScalars = output->GetPointData()->GetScalars();
  outScalars->SetName(inScalars->GetName());
  const bool eightBit = inScalars->GetDataType() == VTK_UNSIGNED_CHAR;
  const double low = eightBit ? 0.0 : range[0], high = eightBit ? 255.0 : range[1];
  const int mode = this->Mode;
  const double clip = this->ClipLimit;
  const int tiles = this->TileGridSize;
  const double levels = this->NumberOfLevels;

  auto run = [&](const auto* in) {
    switch (outType)
    {
      vtkTemplateMacro(if (mode == CLAHE) {
        EqualizeCLAHE(in, static_cast<VTK_TT*>(outScalars->GetVoidPointer(0)), groups, low, high,
          eightBit, levels, clip, tiles);
      } else {
        Equalize(in, static_cast<VTK_TT*>(outScalars->GetVoidPointer(0)), groups, settings);
      });
    }
  };
  switch (inScalars->GetDataType())
  {
    vtkTemplateMacro(run(static_cast<const VTK_TT*>(inScalars->GetVoidPointer(0))));
    default:
      vtkErrorMacro("Unsupported input scalar type " << inScalars->GetDataTypeAsString() << ".");
      return 0;
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSHistogramEqualization::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  const char* modes[] = { "PerSlice", "Volume", "CLAHE" };
  os << indent << "Mode: " << modes[this->Mode] << "\n";
  os << indent << "SliceAxis: " << this->SliceAxis << "\n";
  os << indent << "NumberOfLevels: " << this->NumberOfLevels << "\n";
  os << indent << "NumberOfBins: " << this->NumberOfBins << "\n";
  os << indent << "UseBackgroundThreshold: " << this->UseBackgroundThreshold
     << " (threshold " << this->BackgroundThreshold << ")\n";
  os << indent << "ClipLimit: " << this->ClipLimit << "\n";
  os << indent << "TileGridSize: " << this->TileGridSize << "\n";
  os << indent << "OutputScalarType: " << this->OutputScalarType << "\n";
}
