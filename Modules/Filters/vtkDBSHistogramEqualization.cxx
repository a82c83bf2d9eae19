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

// What the equalization decides for a voxel, before it is stored in the
// output type: a level 0 .. G-1, or PassThrough (the voxel keeps its input
// value: constant or empty groups, NaN). Working in codes keeps the heavy
// kernels templated on the input type only; the typed store is one loop.
using Code = std::uint16_t;
constexpr Code PassThrough = 0xFFFF; // hence G <= 65535

// Where EqualizeGroup puts its decisions: codes (any output type, stored
// afterwards by StoreCodes), or straight into an output of the input's type
// (the common 8/16-bit case, which then needs no second pass).
struct CodeSink
{
  using Value = Code;
  Code* Target;
  template <class In>
  void Pass(vtkIdType v, In) const { this->Target[v] = PassThrough; }
  Value Level(double level) const { return static_cast<Code>(level); }
  void Put(vtkIdType v, Value value) const { this->Target[v] = value; }
};

template <class In>
struct DirectSink
{
  using Value = In;
  In* Target;
  void Pass(vtkIdType v, In x) const { this->Target[v] = x; }
  Value Level(double level) const { return Store<In>(level); }
  void Put(vtkIdType v, Value value) const { this->Target[v] = value; }
};

template <class Value>
struct Scratch
{
  std::vector<std::int64_t> Histogram;
  std::vector<Value> Table;
};

// Histogram, cumulative transform and result for one group.
template <class In, class Sink>
void EqualizeGroup(const In* in, const Sink& sink, const Groups& groups, int group,
  const Settings& s, Scratch<typename Sink::Value>& scratch)
{
  std::vector<std::int64_t>& histogram = scratch.Histogram;
  histogram.assign(s.Bin.Bins, 0);
  std::int64_t counted = 0;
  // Integer data with one bin per value and every voxel counted (the common
  // 8/16-bit case): index the histogram and, below, the table by the value.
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
    groups.ForEach(group, [&](vtkIdType v) { sink.Pass(v, in[v]); });
    return;
  }
  auto& table = scratch.Table;
  table.resize(histogram.size());
  std::int64_t cumulative = 0;
  const double factor = (s.Levels - 1.0) / static_cast<double>(counted);
  for (std::size_t p = 0; p < histogram.size(); ++p)
  {
    cumulative += histogram[p];
    table[p] = sink.Level(std::round(factor * static_cast<double>(cumulative)));
  }
  if (direct)
  {
    groups.ForEach(group, [&](vtkIdType v) { sink.Put(v, table[static_cast<long long>(in[v]) - low]); });
    return;
  }
  groups.ForEach(group, [&](vtkIdType v) {
    const In x = in[v];
    if (!integerInput && std::isnan(static_cast<double>(x)))
    {
      sink.Pass(v, x);
    }
    else
    {
      sink.Put(v, table[s.Bin(x)]);
    }
  });
}

template <class In, class Sink>
void Equalize(const In* in, const Sink& sink, const Groups& groups, const Settings& s)
{
  using LocalScratch = Scratch<typename Sink::Value>;
  if (groups.Axis < 0)
  {
    LocalScratch scratch;
    EqualizeGroup(in, sink, groups, 0, s, scratch);
    return;
  }
  vtkSMPThreadLocal<LocalScratch> scratch;
  vtkSMPTools::For(0, groups.Count(), [&](vtkIdType begin, vtkIdType end) {
    LocalScratch& local = scratch.Local();
    for (vtkIdType g = begin; g < end; ++g)
    {
      EqualizeGroup(in, sink, groups, static_cast<int>(g), s, local);
    }
  });
}

// CLAHE through OpenCV, slice by slice.
template <class In>
void EqualizeCLAHE(const In* in, Code* code, const Groups& groups, double low, double high,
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
      code[v] = static_cast<Code>(std::round(level / maximum * (levels - 1.0)));
    });
  }
}

// The output: levels, or the input value where the code says so.
template <class In, class Out>
void StoreCodes(const In* in, const Code* code, Out* out, vtkIdType n)
{
  vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
    for (vtkIdType v = begin; v < end; ++v)
    {
      out[v] = code[v] == PassThrough ? Store<Out>(static_cast<double>(in[v]))
                                      : Store<Out>(static_cast<double>(code[v]));
    }
  });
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
  if (outType != inScalars->GetDataType() && outType != VTK_UNSIGNED_CHAR &&
    outType != VTK_UNSIGNED_SHORT && outType != VTK_UNSIGNED_INT && outType != VTK_FLOAT &&
    outType != VTK_DOUBLE)
  {
    vtkErrorMacro("OutputScalarType " << this->OutputScalarType
                                      << " is not supported: use the input's type, VTK_UNSIGNED_CHAR, "
                                         "VTK_UNSIGNED_SHORT, VTK_UNSIGNED_INT, VTK_FLOAT or VTK_DOUBLE.");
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

  // Output types are limited to the input's own and a few level types.
  // Equalizing into the input's type writes the output directly; every
  // other case goes through codes and one typed store.
  std::vector<Code> codes;
  auto run = [&](const auto* in) {
    using In = std::remove_const_t<std::remove_pointer_t<decltype(in)>>;
    void* target = outScalars->GetVoidPointer(0);
    if (mode != CLAHE && outType == inScalars->GetDataType())
    {
      Equalize(in, DirectSink<In>{ static_cast<In*>(target) }, groups, settings);
      return;
    }
    codes.resize(static_cast<std::size_t>(n));
    if (mode == CLAHE)
    {
      EqualizeCLAHE(in, codes.data(), groups, low, high, eightBit, levels, clip, tiles);
    }
    else
    {
      Equalize(in, CodeSink{ codes.data() }, groups, settings);
    }
    switch (outType)
    {
      case VTK_UNSIGNED_CHAR: StoreCodes(in, codes.data(), static_cast<unsigned char*>(target), n); break;
      case VTK_UNSIGNED_SHORT: StoreCodes(in, codes.data(), static_cast<unsigned short*>(target), n); break;
      case VTK_UNSIGNED_INT: StoreCodes(in, codes.data(), static_cast<unsigned int*>(target), n); break;
      case VTK_FLOAT: StoreCodes(in, codes.data(), static_cast<float*>(target), n); break;
      case VTK_DOUBLE: StoreCodes(in, codes.data(), static_cast<double*>(target), n); break;
      default: StoreCodes(in, codes.data(), static_cast<In*>(target), n); break; // the input's type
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
