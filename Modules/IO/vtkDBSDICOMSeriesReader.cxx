// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSDICOMSeriesReader.h"

#include "dbsDICOMGeometry.h"
#include "dbsReaderErrors.h"
#include "dbsResourceGuard.h"

#include "vtkCallbackCommand.h"
#include "vtkDICOMDictHash.h"
#include "vtkDICOMDirectory.h"
#include "vtkDICOMItem.h"
#include "vtkDICOMMetaData.h"
#include "vtkDICOMParser.h"
#include "vtkDICOMSliceSorter.h"
#include "vtkDICOMReader.h"
#include "vtkDataObject.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkInformationVector.h"
#include "vtkIntArray.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkStreamingDemandDrivenPipeline.h"
#include "vtkStringArray.h"

#include <vtksys/Directory.hxx>
#include <vtksys/SystemTools.hxx>

#include <sys/stat.h>

#ifdef DBS_WITH_GDCM_TRACE
#include <gdcmTrace.h>
#endif

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <sstream>
#include <vector>

vtkStandardNewMacro(vtkDBSDICOMSeriesReader);

namespace
{
struct SeriesEntry
{
  std::string UID;
  int Number = -1;
  std::string Description;
  std::string Modality;
  std::vector<std::string> Files;
};

std::string Lower(std::string text)
{
  std::transform(text.begin(), text.end(), text.begin(),
    [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string Trim(const std::string& text)
{
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos)
  {
    return "";
  }
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

bool IsUncompressed(const std::string& syntax)
{
  return syntax.empty() || syntax == "1.2.840.10008.1.2" || syntax == "1.2.840.10008.1.2.1" ||
    syntax == "1.2.840.10008.1.2.2";
}

// Values of a multi-valued attribute; false when absent or too short.
bool GetValues(const vtkDICOMValue& value, double* out, int n)
{
  if (!value.IsValid() || value.GetNumberOfValues() < static_cast<std::size_t>(n))
  {
    return false;
  }
  value.GetValues(out, n);
  return true;
}
// A VTK message relayed through vtkDICOMReader keeps its "ERROR: In file,
// line N" and "Class (0x...): " prefixes: only the sentence is kept.
std::string Sentence(std::string text)
{
  for (;;)
  {
    const auto mark = text.find("(0x");
    if (mark == std::string::npos)
    {
      break;
    }
    const auto end = text.find("): ", mark);
    if (end == std::string::npos)
    {
      break;
    }
    text = text.substr(end + 3);
  }
  for (char& c : text)
  {
    c = (c == '\n' || c == '\r') ? ' ' : c;
  }
  const auto last = text.find_last_not_of(" .");
  return last == std::string::npos ? "" : text.substr(0, last + 1);
}

/// GDCM (which decodes the compressed transfer syntaxes) writes warnings and
/// errors to std::cerr; while one lives, they go into Text instead.
class GDCMMessages
{
public:
  GDCMMessages()
  {
#ifdef DBS_WITH_GDCM_TRACE
    gdcm::Trace::SetWarningStream(this->Stream);
    gdcm::Trace::SetErrorStream(this->Stream);
#endif
  }
  ~GDCMMessages()
  {
#ifdef DBS_WITH_GDCM_TRACE
    gdcm::Trace::SetWarningStream(std::cerr);
    gdcm::Trace::SetErrorStream(std::cerr);
#endif
  }
  /// The last non-empty line GDCM wrote ("" when none).
  std::string LastLine() const
  {
    std::istringstream lines(this->Stream.str());
    std::string line, last;
    while (std::getline(lines, line))
    {
      if (!Trim(line).empty())
      {
        last = Trim(line);
      }
    }
    return last;
  }

private:
  std::ostringstream Stream;
};
} // namespace

struct vtkDBSDICOMSeriesReader::Internals
{
  std::vector<std::string> Files;
  std::vector<std::string> Skipped;
  /// Skipped plain files whose header, read as far as it goes, names a
  /// SeriesInstanceUID: file -> UID (a broken file of that series).
  std::vector<std::pair<std::string, std::string>> BrokenMembers;
  std::vector<SeriesEntry> SeriesList;
  std::string ScannedDirectory;
  int ScannedDepth = -1;
  bool Scanned = false;

  vtkSmartPointer<vtkDICOMReader> Reader;
  dbs::DICOMGeometry Geometry;
  int Extent[6] = { 0, -1, 0, -1, 0, -1 };
  int ScalarType = 0;
  int Components = 1;
  bool InformationValid = false;

  std::string Name(const std::string& path, const std::string& root) const
  {
    std::string relative = vtksys::SystemTools::RelativePath(root, path);
    return relative.empty() ? path : relative;
  }
};

//------------------------------------------------------------------------------
vtkDBSDICOMSeriesReader::vtkDBSDICOMSeriesReader()
  : DirectoryName(nullptr)
  , Series(nullptr)
  , ScanDepth(8)
  , SelectedSeries(-1)
  , RescaleSlope(1.0)
  , RescaleIntercept(0.0)
  , RescaleVaries(false)
  , NumberOfFrames(0)
  , MaximumStepDeviation(0.0)
  , Internal(new Internals)
{
  this->SetNumberOfInputPorts(0);
  this->SetNumberOfOutputPorts(1);
  dbs::QuietExecutive(this);
}

//------------------------------------------------------------------------------
vtkDBSDICOMSeriesReader::~vtkDBSDICOMSeriesReader()
{
  this->SetDirectoryName(nullptr);
  this->SetSeries(nullptr);
  delete this->Internal;
}

//------------------------------------------------------------------------------
void vtkDBSDICOMSeriesReader::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "DirectoryName: " << (this->DirectoryName ? this->DirectoryName : "(none)")
     << "\n";
  os << indent << "Series: " << (this->Series ? this->Series : "(the only one)") << "\n";
  os << indent << "ScanDepth: " << this->ScanDepth << "\n";
  os << indent << "NumberOfSeries: " << this->GetNumberOfSeries() << "\n";
  os << indent << "SelectedSeries: " << this->SelectedSeries << "\n";
  os << indent << "RescaleSlope: " << this->RescaleSlope << "\n";
  os << indent << "RescaleIntercept: " << this->RescaleIntercept << "\n";
  os << indent << "RescaleVaries: " << this->RescaleVaries << "\n";
  os << indent << "TransferSyntax: " << this->TransferSyntax << "\n";
  os << indent << "NumberOfFrames: " << this->NumberOfFrames << "\n";
  os << indent << "MaximumStepDeviation: " << this->MaximumStepDeviation << " mm\n";
}

//------------------------------------------------------------------------------
void vtkDBSDICOMSeriesReader::SetScanDepth(int depth)
{
  if (depth < 0 || depth > 64)
  {
    vtkErrorMacro("ScanDepth " << depth << " is outside [0, 64]; kept " << this->ScanDepth << ".");
    return;
  }
  if (depth != this->ScanDepth)
  {
    this->ScanDepth = depth;
    this->Modified();
  }
}

//------------------------------------------------------------------------------
int vtkDBSDICOMSeriesReader::GetNumberOfSeries() const
{
  return static_cast<int>(this->Internal->SeriesList.size());
}

std::string vtkDBSDICOMSeriesReader::GetSeriesUID(int i) const
{
  return i >= 0 && i < this->GetNumberOfSeries() ? this->Internal->SeriesList[i].UID : "";
}

int vtkDBSDICOMSeriesReader::GetSeriesNumber(int i) const
{
  return i >= 0 && i < this->GetNumberOfSeries() ? this->Internal->SeriesList[i].Number : -1;
}

std::string vtkDBSDICOMSeriesReader::GetSeriesDescription(int i) const
{
  return i >= 0 && i < this->GetNumberOfSeries() ? this->Internal->SeriesList[i].Description : "";
}

std::string vtkDBSDICOMSeriesReader::GetSeriesModality(int i) const
{
  return i >= 0 && i < this->GetNumberOfSeries() ? this->Internal->SeriesList[i].Modality : "";
}

int vtkDBSDICOMSeriesReader::GetSeriesNumberOfFiles(int i) const
{
  return i >= 0 && i < this->GetNumberOfSeries()
    ? static_cast<int>(this->Internal->SeriesList[i].Files.size())
    : 0;
}

std::string vtkDBSDICOMSeriesReader::GetSeriesFileName(int i, int file) const
{
  if (i < 0 || i >= this->GetNumberOfSeries() || file < 0 ||
    file >= this->GetSeriesNumberOfFiles(i))
  {
    return "";
  }
  return this->Internal->SeriesList[i].Files[file];
}

int vtkDBSDICOMSeriesReader::GetNumberOfSkippedFiles() const
{
  return static_cast<int>(this->Internal->Skipped.size());
}

std::string vtkDBSDICOMSeriesReader::GetSkippedFileName(int i) const
{
  return i >= 0 && i < this->GetNumberOfSkippedFiles() ? this->Internal->Skipped[i] : "";
}

//------------------------------------------------------------------------------
std::string vtkDBSDICOMSeriesReader::Describe() const
{
  std::ostringstream out;
  out << "'" << (this->DirectoryName ? this->DirectoryName : "") << "'";
  if (this->SelectedSeries >= 0)
  {
    const SeriesEntry& s = this->Internal->SeriesList[this->SelectedSeries];
    if (s.Number >= 0)
    {
      out << " series " << s.Number;
    }
    else
    {
      out << " series " << s.UID;
    }
    if (!s.Description.empty())
    {
      out << " '" << s.Description << "'";
    }
  }
  return out.str();
}

//------------------------------------------------------------------------------
int vtkDBSDICOMSeriesReader::Scan()
{
  Internals& in = *this->Internal;
  in.Scanned = false;
  in.Files.clear();
  in.Skipped.clear();
  in.BrokenMembers.clear();
  in.SeriesList.clear();
  std::string error;
  if (!this->ListFiles(error) || !this->GroupSeries(error))
  {
    vtkErrorMacro(<< error << ".");
    return -1;
  }
  in.ScannedDirectory = this->DirectoryName;
  in.ScannedDepth = this->ScanDepth;
  in.Scanned = true;
  return this->GetNumberOfSeries();
}

//------------------------------------------------------------------------------
// Step 1 of a scan: the plain files of the folder tree, in name order. Hidden
// entries are skipped; folders reached through a symbolic link are not
// entered (no loops); FIFOs, sockets and devices are never opened.
bool vtkDBSDICOMSeriesReader::ListFiles(std::string& error)
{
  if (!this->DirectoryName || !*this->DirectoryName)
  {
    error = "No DirectoryName was set";
    return false;
  }
  const std::string root = this->DirectoryName;
  if (!vtksys::SystemTools::FileIsDirectory(root))
  {
    error = "'" + root + "' is not a folder";
    return false;
  }
  Internals& in = *this->Internal;
  std::vector<std::pair<std::string, int>> folders = { { root, 0 } };
  while (!folders.empty())
  {
    const auto folder = folders.back();
    folders.pop_back();
    vtksys::Directory listing;
    if (!listing.Load(folder.first))
    {
      error = "cannot list the folder '" + folder.first + "'";
      return false;
    }
    std::vector<std::string> names;
    for (unsigned long i = 0; i < listing.GetNumberOfFiles(); ++i)
    {
      const std::string name = listing.GetFile(i);
      if (!name.empty() && name[0] != '.')
      {
        names.push_back(name);
      }
    }
    std::sort(names.begin(), names.end());
    for (const std::string& name : names)
    {
      const std::string path = folder.first + "/" + name;
      struct stat link, target;
      if (lstat(path.c_str(), &link) != 0)
      {
        continue;
      }
      if (S_ISDIR(link.st_mode))
      {
        if (folder.second < this->ScanDepth)
        {
          folders.emplace_back(path, folder.second + 1);
        }
        continue;
      }
      if (stat(path.c_str(), &target) == 0 && S_ISREG(target.st_mode))
      {
        in.Files.push_back(path);
      }
      else if (!(S_ISLNK(link.st_mode) && stat(path.c_str(), &target) == 0 &&
                 S_ISDIR(target.st_mode)))
      {
        in.Skipped.push_back(path);
      }
    }
  }
  std::sort(in.Files.begin(), in.Files.end());
  return true;
}

//------------------------------------------------------------------------------
// Step 2 of a scan: vtkDICOMDirectory groups the DICOM image files by series.
bool vtkDBSDICOMSeriesReader::GroupSeries(std::string& error)
{
  Internals& in = *this->Internal;
  if (in.Files.empty())
  {
    return true;
  }
  vtkNew<vtkStringArray> names;
  for (const std::string& file : in.Files)
  {
    names->InsertNextValue(file);
  }
  vtkNew<vtkDICOMDirectory> directory;
  vtkNew<dbs::ErrorCollector> errors;
  errors->Watch(directory);
  directory->SetInputFileNames(names);
  directory->IgnoreDicomdirOn();
  directory->RequirePixelDataOn();
  directory->SetScanDepth(0);
  directory->Update();
  std::set<std::string> used;
  for (int i = 0; i < directory->GetNumberOfSeries(); ++i)
  {
    const vtkDICOMItem& record = directory->GetSeriesRecord(i);
    SeriesEntry entry;
    entry.UID = Trim(record.Get(DC::SeriesInstanceUID).AsString());
    entry.Description = Trim(record.Get(DC::SeriesDescription).AsString());
    entry.Modality = Trim(record.Get(DC::Modality).AsString());
    const vtkDICOMValue& number = record.Get(DC::SeriesNumber);
    entry.Number = number.IsValid() && number.GetNumberOfValues() > 0 ? number.AsInt() : -1;
    vtkStringArray* files = directory->GetFileNamesForSeries(i);
    for (vtkIdType f = 0; files && f < files->GetNumberOfValues(); ++f)
    {
      entry.Files.push_back(files->GetValue(f));
      used.insert(files->GetValue(f));
    }
    std::sort(entry.Files.begin(), entry.Files.end());
    if (!entry.Files.empty())
    {
      in.SeriesList.push_back(entry);
    }
  }
  std::stable_sort(in.SeriesList.begin(), in.SeriesList.end(),
    [](const SeriesEntry& a, const SeriesEntry& b) {
      return a.Number != b.Number ? a.Number < b.Number : a.UID < b.UID;
    });
  for (const std::string& file : in.Files)
  {
    if (!used.count(file))
    {
      in.Skipped.push_back(file);
      // A DICOM file of some series that vtkDICOMDirectory left out (no
      // pixel data, truncated): remember which series it names.
      vtkNew<vtkDICOMParser> parser;
      vtkNew<vtkDICOMMetaData> meta;
      vtkNew<dbs::ErrorCollector> quiet;
      quiet->Watch(parser);
      parser->SetMetaData(meta);
      parser->SetFileName(file.c_str());
      parser->Update();
      const std::string uid = Trim(meta->Get(DC::SeriesInstanceUID).AsString());
      if (!uid.empty())
      {
        in.BrokenMembers.emplace_back(file, uid);
      }
    }
  }
  std::sort(in.Skipped.begin(), in.Skipped.end());
  (void)error;
  return true;
}

//------------------------------------------------------------------------------
// The series Series names: UID, then number, then description.
bool vtkDBSDICOMSeriesReader::SelectSeries(std::string& error)
{
  Internals& in = *this->Internal;
  const std::string folder = "'" + std::string(this->DirectoryName) + "'";
  std::ostringstream listing;
  for (std::size_t i = 0; i < in.SeriesList.size(); ++i)
  {
    listing << (i ? ", " : "") << in.SeriesList[i].Number;
    if (!in.SeriesList[i].Description.empty())
    {
      listing << " '" << in.SeriesList[i].Description << "'";
    }
  }
  if (in.SeriesList.empty())
  {
    std::ostringstream out;
    out << folder << " holds no DICOM image series (" << in.Files.size() << " file(s) looked at"
        << (this->ScanDepth > 0 ? ", sub-folders included" : "") << ")";
    error = out.str();
    return false;
  }
  const std::string wanted = Trim(this->Series ? this->Series : "");
  if (wanted.empty())
  {
    if (in.SeriesList.size() > 1)
    {
      std::ostringstream out;
      out << folder << " holds " << in.SeriesList.size() << " series (" << listing.str()
          << "); choose one by number, UID or description";
      error = out.str();
      return false;
    }
    this->SelectedSeries = 0;
    return true;
  }
  std::vector<int> matches;
  for (std::size_t i = 0; i < in.SeriesList.size(); ++i)
  {
    if (in.SeriesList[i].UID == wanted)
    {
      matches.push_back(static_cast<int>(i));
    }
  }
  char* end = nullptr;
  const long number = std::strtol(wanted.c_str(), &end, 10);
  if (matches.empty() && end && *end == '\0')
  {
    for (std::size_t i = 0; i < in.SeriesList.size(); ++i)
    {
      if (in.SeriesList[i].Number == number)
      {
        matches.push_back(static_cast<int>(i));
      }
    }
  }
  if (matches.empty())
  {
    for (std::size_t i = 0; i < in.SeriesList.size(); ++i)
    {
      if (Lower(in.SeriesList[i].Description) == Lower(wanted))
      {
        matches.push_back(static_cast<int>(i));
      }
    }
  }
  if (matches.size() != 1)
  {
    std::ostringstream out;
    out << folder << ": " << (matches.empty() ? "no" : std::to_string(matches.size()))
        << " series match '" << wanted << "' (series: " << listing.str() << ")";
    if (!matches.empty())
    {
      out << "; choose by UID:";
      for (int m : matches)
      {
        out << " " << in.SeriesList[m].UID;
      }
    }
    error = out.str();
    return false;
  }
  this->SelectedSeries = matches.front();
  return true;
}

//------------------------------------------------------------------------------
// vtkDICOMReader reads every header of the series and sorts the slices.
bool vtkDBSDICOMSeriesReader::ReadHeaders(std::string& error)
{
  Internals& in = *this->Internal;
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  vtkNew<vtkStringArray> names;
  for (const std::string& file : series.Files)
  {
    names->InsertNextValue(file);
  }
  for (const auto& broken : in.BrokenMembers)
  {
    if (broken.second == series.UID)
    {
      error = this->Describe() + ": '" + in.Name(broken.first, this->DirectoryName) +
        "' belongs to the series but holds no readable image (no pixel data, or truncated)";
      return false;
    }
  }
  in.Reader = vtkSmartPointer<vtkDICOMReader>::New();
  vtkNew<dbs::ErrorCollector> errors;
  errors->Watch(in.Reader);
  errors->Watch(in.Reader->GetSorter());
  in.Reader->SetFileNames(names);
  in.Reader->SetMemoryRowOrderToFileNative();
  in.Reader->AutoRescaleOn();
  in.Reader->TimeAsVectorOff();
  in.Reader->SortingOn();
  {
    GDCMMessages quiet; // header reads do not decode, but keep GDCM off stderr
    in.Reader->UpdateInformation();
  }
  if (!errors->Errors.empty())
  {
    // Our own diagnosis names the file and the attribute; else the reader's.
    if (this->CheckPixelFormat(error) && this->FindUnreadableFile(error))
    {
      error = this->Describe() + ": " + Sentence(errors->Errors.back());
    }
    return false;
  }
  if (!this->CheckPixelFormat(error) || !this->CheckOrientations(error))
  {
    return false;
  }
  if (in.Reader->GetTimeDimension() > 1 ||
    (in.Reader->GetFileIndexArray() && in.Reader->GetFileIndexArray()->GetNumberOfComponents() > 1))
  {
    std::ostringstream out;
    out << this->Describe() << " holds several volumes at each slice position ("
        << std::max(in.Reader->GetTimeDimension(),
             in.Reader->GetFileIndexArray()->GetNumberOfComponents())
        << " time points, echoes, or frames without their own positions); DBSPlan reads "
        << "single volumes";
    error = out.str();
    return false;
  }
  if (in.Reader->GetStackIDs() && in.Reader->GetStackIDs()->GetNumberOfValues() > 1)
  {
    std::ostringstream out;
    out << this->Describe() << " holds " << in.Reader->GetStackIDs()->GetNumberOfValues()
        << " stacks; DBSPlan reads series of one stack";
    error = out.str();
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
// One image size and pixel format for every file; greyscale only.
bool vtkDBSDICOMSeriesReader::CheckPixelFormat(std::string& error)
{
  Internals& in = *this->Internal;
  vtkDICOMMetaData* meta = in.Reader->GetMetaData();
  const DC::EnumType tags[] = { DC::Rows, DC::Columns, DC::BitsAllocated, DC::SamplesPerPixel,
    DC::PixelRepresentation };
  const char* names[] = { "Rows", "Columns", "BitsAllocated", "SamplesPerPixel",
    "PixelRepresentation" };
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  const int instances = meta ? std::min(meta->GetNumberOfInstances(),
                                 static_cast<int>(series.Files.size()))
                             : 0;
  for (int t = 0; t < 5 && instances > 0; ++t)
  {
    const int first = meta->Get(0, tags[t]).AsInt();
    for (int f = 1; f < instances; ++f)
    {
      const int value = meta->Get(f, tags[t]).AsInt();
      if (value != first)
      {
        std::ostringstream out;
        out << this->Describe() << " mixes images of different " << names[t] << ": '"
            << in.Name(series.Files[f], this->DirectoryName) << "' has " << value << ", '"
            << in.Name(series.Files[0], this->DirectoryName) << "' has " << first;
        error = out.str();
        return false;
      }
    }
  }
  const int samples = instances > 0 ? meta->Get(0, DC::SamplesPerPixel).AsInt() : 1;
  if (samples > 1)
  {
    std::ostringstream out;
    out << this->Describe() << " holds colour images (SamplesPerPixel " << samples
        << "); DBSPlan reads greyscale series";
    error = out.str();
    return false;
  }
  return true;
}

//------------------------------------------------------------------------------
// One ImageOrientationPatient for every frame of every file (before the
// reader's stacks: differently oriented slices would read as several stacks).
bool vtkDBSDICOMSeriesReader::CheckOrientations(std::string& error)
{
  Internals& in = *this->Internal;
  vtkDICOMMetaData* meta = in.Reader->GetMetaData();
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  double first[6] = { 0, 0, 0, 0, 0, 0 };
  std::string firstWhere;
  const int instances = std::min(meta->GetNumberOfInstances(), static_cast<int>(series.Files.size()));
  for (int f = 0; f < instances; ++f)
  {
    const vtkDICOMValue& framesValue = meta->Get(f, DC::NumberOfFrames);
    // A header may claim any number of frames: look at no more than the
    // file can hold (its length is checked later, before any voxel is read).
    const int frames = framesValue.IsValid() ? std::min(std::max(1, framesValue.AsInt()), 65536) : 1;
    for (int frame = 0; frame < frames; ++frame)
    {
      double o[6];
      if (!GetValues(meta->Get(f, frame, DC::ImageOrientationPatient), o, 6))
      {
        continue; // reported by the geometry step, which names the slice
      }
      const std::string name = "'" + in.Name(series.Files[f], this->DirectoryName) + "'";
      const std::string where =
        frames > 1 ? "frame " + std::to_string(frame + 1) + " of " + name : name;
      if (firstWhere.empty())
      {
        std::copy(o, o + 6, first);
        firstWhere = where;
        continue;
      }
      for (int i = 0; i < 6; ++i)
      {
        if (!(std::abs(o[i] - first[i]) <= 1e-4))
        {
          std::ostringstream out;
          out << this->Describe() << ": mixed orientations in one series: " << where
              << " has ImageOrientationPatient (" << o[0] << ", " << o[1] << ", " << o[2] << ", "
              << o[3] << ", " << o[4] << ", " << o[5] << "), " << firstWhere << " has ("
              << first[0] << ", " << first[1] << ", " << first[2] << ", " << first[3] << ", "
              << first[4] << ", " << first[5] << ")";
          error = out.str();
          return false;
        }
      }
    }
  }
  return true;
}

//------------------------------------------------------------------------------
// After a failed header read: the first file that vtkDICOMParser cannot
// read alone, with its message. True when every file parses.
bool vtkDBSDICOMSeriesReader::FindUnreadableFile(std::string& error)
{
  Internals& in = *this->Internal;
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  for (const std::string& file : series.Files)
  {
    vtkNew<vtkDICOMParser> parser;
    vtkNew<vtkDICOMMetaData> meta;
    vtkNew<dbs::ErrorCollector> errors;
    errors->Watch(parser);
    parser->SetMetaData(meta);
    parser->SetFileName(file.c_str());
    parser->Update();
    if (!errors->Errors.empty() || parser->GetErrorCode() != 0)
    {
      error = this->Describe() + ": '" + in.Name(file, this->DirectoryName) + "': " +
        (errors->Errors.empty() ? std::string("cannot be parsed")
                                : Sentence(errors->Errors.back()));
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
// Uncompressed pixel data must fit in each file before anything is read.
bool vtkDBSDICOMSeriesReader::CheckFileLengths(std::string& error)
{
  Internals& in = *this->Internal;
  vtkDICOMMetaData* meta = in.Reader->GetMetaData();
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  this->TransferSyntax = Trim(meta->Get(0, DC::TransferSyntaxUID).AsString());
  for (int f = 0; f < meta->GetNumberOfInstances() && f < static_cast<int>(series.Files.size());
       ++f)
  {
    const std::string syntax = Trim(meta->Get(f, DC::TransferSyntaxUID).AsString());
    if (!IsUncompressed(syntax))
    {
      continue;
    }
    const vtkDICOMValue& framesValue = meta->Get(f, DC::NumberOfFrames);
    const int frames = framesValue.IsValid() ? std::max(1, framesValue.AsInt()) : 1;
    const std::uint64_t factors[5] = { static_cast<std::uint64_t>(
                                         std::max(0, meta->Get(f, DC::Rows).AsInt())),
      static_cast<std::uint64_t>(std::max(0, meta->Get(f, DC::Columns).AsInt())),
      static_cast<std::uint64_t>(frames),
      static_cast<std::uint64_t>(std::max(1, meta->Get(f, DC::SamplesPerPixel).AsInt())),
      static_cast<std::uint64_t>(std::max(1, meta->Get(f, DC::BitsAllocated).AsInt())) };
    std::uint64_t bits = 0, length = 0;
    if (!dbs::CheckedProduct(factors, 5, bits))
    {
      error = this->Describe() + ": '" + in.Name(series.Files[f], this->DirectoryName) +
        "' declares an image size that overflows 64 bits";
      return false;
    }
    const std::string& file = series.Files[f];
    if (dbs::FileLength(file, length) && length < bits / 8)
    {
      std::ostringstream out;
      out << this->Describe() << ": '" << in.Name(file, this->DirectoryName) << "' is truncated: "
          << length << " bytes, its uncompressed pixel data alone need " << bits / 8;
      error = out.str();
      return false;
    }
  }
  return true;
}

//------------------------------------------------------------------------------
// Positions, orientations and spacings of the slices in the reader's order
// give the geometry (dbsDICOMGeometry.h), and the per-slice rescale.
bool vtkDBSDICOMSeriesReader::ComputeGeometry(std::string& error)
{
  Internals& in = *this->Internal;
  vtkDICOMMetaData* meta = in.Reader->GetMetaData();
  vtkIntArray* fileIndex = in.Reader->GetFileIndexArray();
  vtkIntArray* frameIndex = in.Reader->GetFrameIndexArray();
  const SeriesEntry& series = in.SeriesList[this->SelectedSeries];
  const vtkIdType count = fileIndex ? fileIndex->GetNumberOfTuples() : 0;
  std::vector<dbs::DICOMSlice> slices(count);
  this->RescaleVaries = false;
  for (vtkIdType k = 0; k < count; ++k)
  {
    const int f = static_cast<int>(fileIndex->GetComponent(k, 0));
    const int frame = frameIndex ? static_cast<int>(frameIndex->GetComponent(k, 0)) : 0;
    dbs::DICOMSlice& s = slices[k];
    const std::string name =
      f >= 0 && f < static_cast<int>(series.Files.size())
      ? in.Name(series.Files[f], this->DirectoryName)
      : std::to_string(f);
    const vtkDICOMValue& framesValue = meta->Get(f, DC::NumberOfFrames);
    const bool multiFrame = framesValue.IsValid() && framesValue.AsInt() > 1;
    s.Where = multiFrame ? "frame " + std::to_string(frame + 1) + " of '" + name + "'"
                         : "'" + name + "'";
    s.HasPosition = GetValues(meta->Get(f, frame, DC::ImagePositionPatient), s.Position.data(), 3);
    s.HasOrientation =
      GetValues(meta->Get(f, frame, DC::ImageOrientationPatient), s.Orientation.data(), 6);
    s.HasPixelSpacing = GetValues(meta->Get(f, frame, DC::PixelSpacing), s.PixelSpacing.data(), 2);
    const vtkDICOMValue& slope = meta->Get(f, frame, DC::RescaleSlope);
    const vtkDICOMValue& intercept = meta->Get(f, frame, DC::RescaleIntercept);
    const double m = slope.IsValid() ? slope.AsDouble() : 1.0;
    const double b = intercept.IsValid() ? intercept.AsDouble() : 0.0;
    if (k == 0)
    {
      this->RescaleSlope = m;
      this->RescaleIntercept = b;
    }
    else if (m != this->RescaleSlope || b != this->RescaleIntercept)
    {
      this->RescaleVaries = true;
    }
  }
  double thickness = 1.0;
  if (count == 1)
  {
    const int f = static_cast<int>(fileIndex->GetComponent(0, 0));
    const vtkDICOMValue& between = meta->Get(f, DC::SpacingBetweenSlices);
    const vtkDICOMValue& slice = meta->Get(f, DC::SliceThickness);
    thickness = between.IsValid() && between.AsDouble() > 0 ? between.AsDouble()
      : slice.IsValid() && slice.AsDouble() > 0             ? slice.AsDouble()
                                                            : 1.0;
  }
  std::string reason;
  if (!dbs::ComputeDICOMGeometry(slices, thickness, in.Geometry, reason))
  {
    error = this->Describe() + ": " + reason;
    return false;
  }
  this->NumberOfFrames = static_cast<int>(count);
  this->MaximumStepDeviation = in.Geometry.MaximumStepDeviation;
  return true;
}

//------------------------------------------------------------------------------
int vtkDBSDICOMSeriesReader::RequestInformation(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  in.InformationValid = false;
  this->SelectedSeries = -1;
  if (!this->DirectoryName || !*this->DirectoryName)
  {
    vtkErrorMacro("No DirectoryName was set.");
    return 0;
  }
  if (!in.Scanned || in.ScannedDirectory != this->DirectoryName ||
    in.ScannedDepth != this->ScanDepth)
  {
    if (this->Scan() < 0)
    {
      return 0;
    }
  }
  std::string error;
  if (!this->SelectSeries(error) || !this->ReadHeaders(error) || !this->CheckFileLengths(error) ||
    !this->ComputeGeometry(error))
  {
    vtkErrorMacro(<< error << ".");
    return 0;
  }
  vtkInformation* readerInfo = in.Reader->GetOutputInformation(0);
  readerInfo->Get(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), in.Extent);
  vtkInformation* scalars = vtkDataObject::GetActiveFieldInformation(
    readerInfo, vtkDataObject::FIELD_ASSOCIATION_POINTS, vtkDataSetAttributes::SCALARS);
  in.ScalarType = scalars && scalars->Has(vtkDataObject::FIELD_ARRAY_TYPE())
    ? scalars->Get(vtkDataObject::FIELD_ARRAY_TYPE())
    : VTK_SHORT;
  in.Components = scalars && scalars->Has(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
    ? scalars->Get(vtkDataObject::FIELD_NUMBER_OF_COMPONENTS())
    : 1;
  if (in.Extent[5] - in.Extent[4] + 1 != this->NumberOfFrames)
  {
    vtkErrorMacro(<< this->Describe() << ": vtkDICOMReader gives " << in.Extent[5] - in.Extent[4] + 1
                  << " slices for " << this->NumberOfFrames << " positions.");
    return 0;
  }
  vtkInformation* outInfo = outputVector->GetInformationObject(0);
  outInfo->Set(vtkStreamingDemandDrivenPipeline::WHOLE_EXTENT(), in.Extent, 6);
  outInfo->Set(vtkDataObject::SPACING(), in.Geometry.Spacing.data(), 3);
  outInfo->Set(vtkDataObject::ORIGIN(), in.Geometry.Origin.data(), 3);
  outInfo->Set(vtkDataObject::DIRECTION(), in.Geometry.Direction.data(), 9);
  vtkDataObject::SetPointDataActiveScalarInfo(outInfo, in.ScalarType, in.Components);
  in.InformationValid = true;
  return 1;
}

//------------------------------------------------------------------------------
int vtkDBSDICOMSeriesReader::RequestData(
  vtkInformation*, vtkInformationVector**, vtkInformationVector* outputVector)
{
  Internals& in = *this->Internal;
  if (!in.InformationValid || !in.Reader)
  {
    vtkErrorMacro("RequestData called without a successful RequestInformation.");
    return 0;
  }
  vtkImageData* output = vtkImageData::GetData(outputVector);
  // The voxels are allocated by vtkDICOMReader: check their size first.
  std::uint64_t bytes = 0;
  const std::uint64_t factors[5] = { static_cast<std::uint64_t>(in.Extent[1] - in.Extent[0] + 1),
    static_cast<std::uint64_t>(in.Extent[3] - in.Extent[2] + 1),
    static_cast<std::uint64_t>(in.Extent[5] - in.Extent[4] + 1),
    static_cast<std::uint64_t>(in.Components),
    static_cast<std::uint64_t>(vtkDataArray::GetDataTypeSize(in.ScalarType)) };
  std::string error;
  if (!dbs::CheckedProduct(factors, 5, bytes))
  {
    vtkErrorMacro(<< this->Describe() << ": the image size overflows 64 bits.");
    return 0;
  }
  if (!dbs::CheckAllocation(bytes, "the voxels of " + this->Describe(), error))
  {
    vtkErrorMacro(<< error << ".");
    return 0;
  }
  vtkNew<dbs::ErrorCollector> errors;
  errors->Watch(in.Reader);
  // The inner reader's progress is ours; an abort request is passed on.
  vtkNew<vtkCallbackCommand> progress;
  progress->SetClientData(this);
  progress->SetCallback([](vtkObject* caller, unsigned long, void* self, void*) {
    auto* outer = static_cast<vtkDBSDICOMSeriesReader*>(self);
    auto* inner = static_cast<vtkAlgorithm*>(caller);
    outer->UpdateProgress(inner->GetProgress());
    if (outer->GetAbortExecute())
    {
      inner->SetAbortExecute(1);
    }
  });
  const unsigned long tag = in.Reader->AddObserver(vtkCommand::ProgressEvent, progress);
  std::string decoder;
  {
    GDCMMessages gdcmMessages;
    in.Reader->Update();
    decoder = gdcmMessages.LastLine();
  }
  in.Reader->RemoveObserver(tag);
  if (!decoder.empty())
  {
    vtkWarningMacro(<< this->Describe() << ": the GDCM decoder says: " << decoder << ".");
  }
  vtkImageData* image = in.Reader->GetOutput();
  if (!errors->Errors.empty() || !image || !image->GetPointData()->GetScalars())
  {
    vtkErrorMacro(<< this->Describe() << ": "
                  << (errors->Errors.empty() ? std::string("no voxels were read")
                                             : Sentence(errors->Errors.back()))
                  << ".");
    return 0;
  }
  if (this->GetAbortExecute())
  {
    return 0;
  }
  output->ShallowCopy(image);
  output->SetOrigin(in.Geometry.Origin.data());
  output->SetSpacing(in.Geometry.Spacing.data());
  output->SetDirectionMatrix(in.Geometry.Direction.data());
  output->GetPointData()->GetScalars()->SetName("DICOM");
  return 1;
}
