// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSImageReader.h"

#include "dbsNiftiHeader.h"
#include "dbsNrrdFile.h"
#include "dbsReaderErrors.h"
#include "dbsResourceGuard.h"

#include "vtkDataArray.h"
#include "vtkFloatArray.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkMath.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkNIFTIImageHeader.h"
#include "vtkNIFTIImageReader.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSMPTools.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkXMLImageDataReader.h"

#include <vtksys/SystemTools.hxx>

#include <algorithm>
#include <array>
#include <atomic>
#include <cfloat>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkDBSImageReader);

struct vtkDBSImageReader::Internals
{
  vtkSmartPointer<vtkAlgorithm> Reader;
  int Format = UnknownFormat;
  std::array<double, 3> Origin{ { 0, 0, 0 } };
  std::array<double, 3> Spacing{ { 1, 1, 1 } };
  std::array<double, 9> Direction{ { 1, 0, 0, 0, 1, 0, 0, 0, 1 } };
  // NIfTI scl_slope / scl_inter, applied when they are not the identity.
  double Slope = 1.0;
  double Intercept = 0.0;
  bool Rescale = false;
  // NRRD files are read here, not through a VTK reader (see dbsNrrdFile.h).
  dbs::NrrdFile Nrrd;
  // The messages of the VTK reader inside.
  vtkSmartPointer<dbs::ErrorCollector> Errors;
};

namespace
{
std::string Lower(std::string s)
{
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

bool EndsWith(const std::string& s, const std::string& suffix)
{
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

} // namespace

//------------------------------------------------------------------------------
vtkDBSImageReader::vtkDBSImageReader()
  : FileName(nullptr)
  , PreferQForm(false)
  , Internal(new Internals)
{
  this->SetNumberOfInputPorts(0);
  this->SetNumberOfOutputPorts(1);
  // A failed read says why in one line; the executive's request dump is dropped.
  dbs::QuietExecutive(this);
}

//------------------------------------------------------------------------------
vtkDBSImageReader::~vtkDBSImageReader()
{
  this->SetFileName(nullptr);
  delete this->Internal;
}

//------------------------------------------------------------------------------
int vtkDBSImageReader::GetFormatFromFileName(const char* fileName)
{
  if (!fileName)
  {
    return UnknownFormat;
  }
  const std::string name = Lower(fileName);
  if (EndsWith(name, ".nii") || EndsWith(name, ".nii.gz"))
  {
    return NIfTIFormat;
  }
  if (EndsWith(name, ".nrrd") || EndsWith(name, ".nhdr"))
  {
    return NRRDFormat;
  }
  if (EndsWith(name, ".vti"))
  {
    return VTIFormat;
  }
  return UnknownFormat;
}

//------------------------------------------------------------------------------
bool vtkDBSImageReader::ReadGeometry()
{
  Internals& in = *this->Internal;
  in = Internals();
  this->OrientationSource.clear();
  const std::string fileName = this->FileName ? this->FileName : "";
  if (fileName.empty())
  {
    vtkErrorMacro("No FileName was set.");
    return false;
  }
  std::string what;
  if (!dbs::IsRegularFile(fileName, what))
  {
    vtkErrorMacro("Image file '" << fileName << "' " << what << ".");
    return false;
  }
  in.Format = GetFormatFromFileName(fileName.c_str());
  in.Errors = vtkSmartPointer<dbs::ErrorCollector>::Take(dbs::ErrorCollector::New());

  if (in.Format == NIfTIFormat)
  {
    // VTK's reader crashes or aborts on some headers: check them first.
    dbs::NiftiHeader checked;
    std::string error;
    if (!checked.Read(fileName, error))
    {
      vtkErrorMacro("'" << fileName << "' is not a readable NIfTI-1/2 file: " << error << ".");
      return false;
    }
    vtkNew<vtkNIFTIImageReader> reader;
    in.Errors->Watch(reader);
    if (!reader->CanReadFile(fileName.c_str()))
    {
      vtkErrorMacro("'" << fileName << "' is not a readable NIfTI-1/2 file.");
      return false;
    }
    reader->SetFileName(fileName.c_str());
    reader->UpdateInformation();
    if (!in.Errors->Errors.empty())
    {
      vtkErrorMacro("'" << fileName << "' is not a readable NIfTI-1/2 file: " << in.Errors->LastError() << ".");
      return false;
    }
    vtkNIFTIImageHeader* header = reader->GetNIFTIHeader();
    if (header->GetDim(0) > 3 && header->GetDim(4) > 1)
    {
      vtkWarningMacro("'" << fileName << "' holds " << header->GetDim(4)
                          << " volumes; only the first is read.");
    }
    // VTK's NIfTI reader reports the geometry as a matrix that acts on its own
    // data coordinates (origin + spacing * ijk); compose it into one affine.
    vtkInformation* info = reader->GetOutputInformation(0);
    double readerOrigin[3], readerSpacing[3];
    info->Get(vtkDataObject::ORIGIN(), readerOrigin);
    info->Get(vtkDataObject::SPACING(), readerSpacing);
    vtkMatrix4x4* matrix = nullptr;
    const bool haveS = header->GetSFormCode() > 0 && reader->GetSFormMatrix();
    const bool haveQ = header->GetQFormCode() > 0 && reader->GetQFormMatrix();
    if (haveQ && (this->PreferQForm || !haveS))
    {
      matrix = reader->GetQFormMatrix();
      this->OrientationSource = "qform";
    }
    else if (haveS)
    {
      matrix = reader->GetSFormMatrix();
      this->OrientationSource = "sform";
    }
    else
    {
      this->OrientationSource = "pixdim";
    }
    for (int a = 0; a < 3; ++a)
    {
      in.Spacing[a] = std::abs(readerSpacing[a]);
      in.Origin[a] = readerOrigin[a];
    }
    if (matrix)
    {
      for (int r = 0; r < 3; ++r)
      {
        in.Origin[r] = matrix->GetElement(r, 3);
        for (int c = 0; c < 3; ++c)
        {
          in.Origin[r] += matrix->GetElement(r, c) * readerOrigin[c];
        }
      }
      for (int c = 0; c < 3; ++c)
      {
        const double column[3] = { matrix->GetElement(0, c), matrix->GetElement(1, c),
          matrix->GetElement(2, c) };
        const double norm = vtkMath::Norm(column);
        if (!(norm > 0.0) || !std::isfinite(norm))
        {
          vtkErrorMacro("'" << fileName << "': the " << this->OrientationSource << " matrix column "
                            << c << " is degenerate (norm " << norm << ").");
          return false;
        }
        in.Spacing[c] *= norm;
        for (int r = 0; r < 3; ++r)
        {
          in.Direction[3 * r + c] = column[r] / norm;
        }
      }
    }
    in.Rescale = checked.Rescale;
    in.Slope = checked.Slope;
    in.Intercept = checked.Intercept;
    in.Reader = reader;
  }
  else if (in.Format == NRRDFormat)
  {
    std::string error;
    if (!in.Nrrd.ReadHeader(fileName, error))
    {
      vtkErrorMacro("'" << fileName << "' is not a readable NRRD file: " << error << ".");
      return false;
    }
    std::copy(in.Nrrd.Spacing.begin(), in.Nrrd.Spacing.end(), in.Spacing.begin());
    std::copy(in.Nrrd.Origin.begin(), in.Nrrd.Origin.end(), in.Origin.begin());
    std::copy(in.Nrrd.Direction.begin(), in.Nrrd.Direction.end(), in.Direction.begin());
    this->OrientationSource = in.Nrrd.HasSpaceDirections ? "nrrd space directions" : "nrrd spacings";
  }
  else if (in.Format == VTIFormat)
  {
    vtkNew<vtkXMLImageDataReader> reader;
    in.Errors->Watch(reader);
    reader->SetReaderErrorObserver(in.Errors);
    reader->SetParserErrorObserver(in.Errors);
    if (!reader->CanReadFile(fileName.c_str()))
    {
      vtkErrorMacro("'" << fileName << "' is not a readable VTK XML image file.");
      return false;
    }
    reader->SetFileName(fileName.c_str());
    reader->UpdateInformation();
    vtkInformation* info = reader->GetOutputInformation(0);
    if (!in.Errors->Errors.empty() || !info->Has(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT()))
    {
      const std::string reason = in.Errors->LastError();
      vtkErrorMacro("'" << fileName << "' is not a readable VTK XML image file"
                        << (reason.empty() ? "" : ": ") << reason << ".");
      return false;
    }
    std::string error;
    if (!this->CheckXMLImageSize(reader, error))
    {
      vtkErrorMacro("'" << fileName << "': " << error << ".");
      return false;
    }
    info->Get(vtkDataObject::ORIGIN(), in.Origin.data());
    info->Get(vtkDataObject::SPACING(), in.Spacing.data());
    if (info->Has(vtkDataObject::DIRECTION()))
    {
      info->Get(vtkDataObject::DIRECTION(), in.Direction.data());
    }
    this->OrientationSource = "vti";
    in.Reader = reader;
  }
  else
  {
    vtkErrorMacro("'" << fileName
                      << "' has an unknown image format; expected .nii, .nii.gz, .nrrd, .nhdr or .vti.");
    return false;
  }

  for (int a = 0; a < 3; ++a)
  {
    if (!(in.Spacing[a] >= dbs::MinimumSpacing && in.Spacing[a] <= dbs::MaximumSpacing))
    {
      vtkErrorMacro("'" << fileName << "': spacing along axis " << a << " is " << in.Spacing[a]
                        << " mm; it must be within [" << dbs::MinimumSpacing << ", "
                        << dbs::MaximumSpacing << "] mm.");
      return false;
    }
    if (!(std::abs(in.Origin[a]) <= 1e9))
    {
      vtkErrorMacro("'" << fileName << "': origin coordinate " << a << " is " << in.Origin[a]
                        << " mm; it must be finite and within 1e9 mm.");
      return false;
    }
  }
  for (int i = 0; i < 9; ++i)
  {
    if (!std::isfinite(in.Direction[i]))
    {
      vtkErrorMacro("'" << fileName << "': direction matrix element " << i << " is " << in.Direction[i]
                        << "; it must be finite.");
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
bool vtkDBSImageReader::CheckXMLImageSize(vtkAlgorithm* reader, std::string& error)
{
  vtkInformation* info = reader->GetOutputInformation(0);
  int extent[6];
  info->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  std::uint64_t factors[3];
  std::ostringstream claim;
  claim << "WholeExtent " << extent[0] << " " << extent[1] << " " << extent[2] << " " << extent[3] << " "
        << extent[4] << " " << extent[5];
  for (int a = 0; a < 3; ++a)
  {
    const std::int64_t n = static_cast<std::int64_t>(extent[2 * a + 1]) - extent[2 * a] + 1;
    if (n < 1)
    {
      error = claim.str() + " is empty along axis " + std::to_string(a);
      return false;
    }
    factors[a] = static_cast<std::uint64_t>(n);
  }
  std::uint64_t points = 0;
  dbs::CheckedProduct(factors, 3, points); // three 32-bit spans cannot overflow 64 bits
  std::uint64_t bytesPerPoint = 1;
  vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
    info, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
  if (scalarInfo)
  {
    const int components = scalarInfo->Has(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
      ? scalarInfo->Get(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
      : 1;
    bytesPerPoint = static_cast<std::uint64_t>(std::max(1, components)) *
      static_cast<std::uint64_t>(
        std::max(1, vtkDataArray::GetDataTypeSize(scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE()))));
  }
  std::uint64_t bytes = 0;
  if (!dbs::CheckedMultiply(points, bytesPerPoint, bytes))
  {
    error = claim.str() + " overflows a 64-bit byte count";
    return false;
  }
  // What the file can hold: raw or base64 data at least 3/4 byte per byte, an
  // ASCII value at least 2 characters for at most 8 bytes (4:1); compressed
  // data (zlib 1032:1, lz4, lzma) bounded by 10000:1.
  std::uint64_t length = 0;
  dbs::FileLength(this->FileName, length);
  bool compressed = false;
  {
    std::ifstream file(this->FileName, std::ios::binary);
    std::string head(65536, '\0');
    file.read(&head[0], static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(file.gcount()));
    compressed = head.find("compressor=") != std::string::npos;
  }
  const std::uint64_t ratio = compressed ? 10000 : 4;
  std::uint64_t bound = 0;
  if (dbs::CheckedMultiply(length, ratio, bound) && bytes > bound)
  {
    error = claim.str() + " of " + std::to_string(bytesPerPoint) + "-byte points needs " +
      std::to_string(bytes) + " bytes; a " + (compressed ? "compressed " : "") + "file of " +
      std::to_string(length) + " bytes holds at most " + std::to_string(bound);
    return false;
  }
  if (!dbs::CheckAllocation(bytes, claim.str(), error))
  {
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
int vtkDBSImageReader::RequestInformation(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  try
  {
    return this->ReadInformation(request, inputVector, outputVector);
  }
  catch (const std::exception& e) // the last line of defence: never an abort
  {
    vtkErrorMacro("Reading '" << (this->FileName ? this->FileName : "") << "' failed: " << e.what() << ".");
    return 0;
  }
}

//------------------------------------------------------------------------------
int vtkDBSImageReader::ReadInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  if (!this->ReadGeometry())
  {
    return 0;
  }
  Internals& in = *this->Internal;
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  outInfo->Set(vtkDataObject::ORIGIN(), in.Origin.data(), 3);
  outInfo->Set(vtkDataObject::SPACING(), in.Spacing.data(), 3);
  outInfo->Set(vtkDataObject::DIRECTION(), in.Direction.data(), 9);
  if (in.Format == NRRDFormat)
  {
    const int extent[6] = { 0, in.Nrrd.Size[0] - 1, 0, in.Nrrd.Size[1] - 1, 0, in.Nrrd.Size[2] - 1 };
    outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
    vtkDataObject::SetPointDataActiveScalarInfo(outInfo, in.Nrrd.ScalarType, in.Nrrd.Components);
    return 1;
  }
  vtkInformation* readerInfo = in.Reader->GetOutputInformation(0);
  int extent[6];
  readerInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent);
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), extent, 6);
  vtkInformation* scalarInfo = vtkDataObject::GetActiveFieldInformation(
    readerInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
  if (scalarInfo)
  {
    const int type = in.Rescale ? VTK_FLOAT : scalarInfo->Get(vtkDataObject::FIELD_ARRAY_TYPE());
    const int components = scalarInfo->Has(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
      ? scalarInfo->Get(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
      : 1;
    vtkDataObject::SetPointDataActiveScalarInfo(outInfo, type, components);
  }
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSImageReader::RequestData(
  vtkInformation* request, vtkInformationVector** inputVector, vtkInformationVector* outputVector)
{
  try
  {
    return this->ReadVoxels(request, inputVector, outputVector);
  }
  catch (const std::exception& e) // the last line of defence: never an abort
  {
    vtkErrorMacro("Reading '" << (this->FileName ? this->FileName : "") << "' failed: " << e.what() << ".");
    return 0;
  }
}

//------------------------------------------------------------------------------
int vtkDBSImageReader::ReadVoxels(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  vtkImageData* output = vtkImageData::GetData(outputVector, 0);
  if (!output || (in.Format != NRRDFormat && !in.Reader))
  {
    vtkErrorMacro("RequestData called without a successful RequestInformation.");
    return 0;
  }
  if (in.Format == NRRDFormat)
  {
    // Sizes and the file's length were checked by ReadHeader.
    vtkSmartPointer<vtkDataArray> values =
      vtkSmartPointer<vtkDataArray>::Take(vtkDataArray::CreateDataArray(in.Nrrd.ScalarType));
    values->SetName("scalars");
    values->SetNumberOfComponents(in.Nrrd.Components);
    values->SetNumberOfTuples(static_cast<vtkIdType>(in.Nrrd.Size[0]) * in.Nrrd.Size[1] * in.Nrrd.Size[2]);
    std::string error;
    if (!in.Nrrd.ReadData(static_cast<unsigned char*>(values->GetVoidPointer(0)), error))
    {
      vtkErrorMacro("Reading '" << this->FileName << "' failed: " << error << ".");
      return 0;
    }
    output->SetExtent(0, in.Nrrd.Size[0] - 1, 0, in.Nrrd.Size[1] - 1, 0, in.Nrrd.Size[2] - 1);
    output->SetOrigin(in.Origin.data());
    output->SetSpacing(in.Spacing.data());
    output->SetDirectionMatrix(in.Direction.data());
    output->GetPointData()->SetScalars(values);
    return 1;
  }
  in.Reader->Update();
  vtkImageData* read = vtkImageData::SafeDownCast(in.Reader->GetOutputDataObject(0));
  if (in.Reader->GetErrorCode() != 0 || !read || !read->GetPointData()->GetScalars() ||
    !in.Errors->Errors.empty())
  {
    const std::string reason = in.Errors->LastError();
    vtkErrorMacro("Reading '" << this->FileName << "' failed: "
                              << (reason.empty() ? "truncated or corrupt file" : reason) << ".");
    return 0;
  }
  output->ShallowCopy(read);
  output->SetOrigin(in.Origin.data());
  output->SetSpacing(in.Spacing.data());
  output->SetDirectionMatrix(in.Direction.data());

  if (in.Rescale)
  {
    // Calibrated values: stored * slope + intercept, in float.
    vtkDataArray* stored = read->GetPointData()->GetScalars();
    vtkNew<vtkFloatArray> values;
    values->SetName(stored->GetName() ? stored->GetName() : "scalars");
    values->SetNumberOfComponents(stored->GetNumberOfComponents());
    values->SetNumberOfTuples(stored->GetNumberOfTuples());
    const double slope = in.Slope, intercept = in.Intercept;
    const vtkIdType n = stored->GetNumberOfValues();
    const int components = stored->GetNumberOfComponents();
    std::atomic<bool> beyond(false);
    std::atomic<double> example(0.0);
    vtkSMPTools::For(0, n, [&](vtkIdType begin, vtkIdType end) {
      for (vtkIdType v = begin; v < end; ++v)
      {
        const double stored_v = stored->GetComponent(v / components, static_cast<int>(v % components));
        const double calibrated = stored_v * slope + intercept;
        if (std::abs(calibrated) > FLT_MAX)
        {
          beyond = true;
          example = stored_v;
        }
        values->SetValue(v, static_cast<float>(calibrated));
      }
    });
    if (beyond)
    {
      vtkErrorMacro("'" << this->FileName << "': scl_slope " << slope << " and scl_inter " << intercept
                        << " take the stored value " << example.load()
                        << " beyond the float range (" << FLT_MAX << ").");
      output->Initialize();
      return 0;
    }
    output->GetPointData()->SetScalars(values);
  }
  return 1;
}

//------------------------------------------------------------------------------
void vtkDBSImageReader::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
  os << indent << "PreferQForm: " << (this->PreferQForm ? "On" : "Off") << "\n";
  os << indent << "OrientationSource: " << this->OrientationSource << "\n";
}
