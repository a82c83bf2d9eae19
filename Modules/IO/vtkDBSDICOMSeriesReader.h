// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSDICOMSeriesReader
 * @brief   Reads one DICOM series from a folder tree into world millimetres (RAS).
 *
 * Scan() walks DirectoryName (sub-folders down to ScanDepth levels; plain
 * files only, so a FIFO or a device never blocks it) and groups the DICOM
 * image files by SeriesInstanceUID (vtkDICOMDirectory). The series table
 * (number, UID, description, modality, files) is then available by index;
 * files that are not DICOM images (a stray text file, a DICOMDIR, a file
 * without pixel data) are listed as skipped.
 *
 * The reader's output is the series chosen by Series: its SeriesInstanceUID,
 * its SeriesNumber, or its SeriesDescription (case-insensitive); empty means
 * the folder's only series. vtkDICOMReader (GDCM for compressed transfer
 * syntaxes: JPEG, JPEG-LS, JPEG 2000, RLE) reads the pixels, sorts the
 * slices by position along the slice normal (never by file name), unpacks
 * enhanced multi-frame objects frame by frame and applies the modality
 * rescale (RescaleSlope, RescaleIntercept: Hounsfield units for CT; float
 * output when they are not integers). Rows keep the file order in memory, so
 * that for voxel (i, j, k)
 *
 *     world = Origin + DirectionMatrix * (Spacing .* (i, j, k))
 *
 * with i along the rows (ImageOrientationPatient's first vector), j along the
 * columns, k along the slice normal, and the patient LPS coordinates of DICOM
 * turned into RAS (x and y negated) — the convention of vtkDBSImageReader.
 *
 * Refused with one error line naming the folder, the series and the cause,
 * in this order: no DICOM series, several series and no choice, a choice
 * that matches none or several; a file of the series that holds no readable
 * image (its header names the series' UID but it has no pixel data or is
 * truncated); a header vtkDICOMReader cannot parse (the file is named);
 * mixed image sizes or pixel formats, colour images, mixed orientations,
 * several volumes at one position (time points, echoes), several stacks; a
 * file shorter than its uncompressed pixel data; non-uniform slice spacing,
 * missing slices, a sheared (gantry-tilted) stack (dbsDICOMGeometry.h gives
 * the tolerances); at read time a size over the process's memory limit
 * (checked before vtkDICOMReader allocates) and any decoding error. GDCM's
 * own messages (it writes them to std::cerr) become one warning of ours.
 *
 * @warning No resampling: a stack that one affine cannot describe is refused,
 * not corrected. Only one volume per series is read.
 */

#ifndef vtkDBSDICOMSeriesReader_h
#define vtkDBSDICOMSeriesReader_h

#include "vtkDBSIOModule.h" // For export macro
#include "vtkImageAlgorithm.h"

#include <string> // For std::string

class VTKDBSIO_EXPORT vtkDBSDICOMSeriesReader : public vtkImageAlgorithm
{
public:
  static vtkDBSDICOMSeriesReader* New();
  vtkTypeMacro(vtkDBSDICOMSeriesReader, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The folder to scan (with its sub-folders).
  vtkSetFilePathMacro(DirectoryName);
  vtkGetFilePathMacro(DirectoryName);
  ///@}

  ///@{
  /// Which series to read: its SeriesInstanceUID, SeriesNumber or
  /// SeriesDescription; "" (default) for the folder's only series.
  vtkSetStringMacro(Series);
  vtkGetStringMacro(Series);
  ///@}

  ///@{
  /// How many levels of sub-folders Scan() enters, 0 to 64 (default 8);
  /// a value outside is refused with an error.
  void SetScanDepth(int depth);
  vtkGetMacro(ScanDepth, int);
  ///@}

  /// Scans DirectoryName now; returns the number of series, -1 on error.
  /// RequestInformation scans when the folder or depth changed since.
  int Scan();

  ///@{
  /// The series found by the last Scan(), by index 0 .. GetNumberOfSeries()-1.
  int GetNumberOfSeries() const;
  std::string GetSeriesUID(int index) const;
  int GetSeriesNumber(int index) const; ///< -1 when the files give none
  std::string GetSeriesDescription(int index) const;
  std::string GetSeriesModality(int index) const;
  int GetSeriesNumberOfFiles(int index) const;
  std::string GetSeriesFileName(int index, int file) const;
  ///@}

  ///@{
  /// Files of the last Scan() that are not part of any series.
  int GetNumberOfSkippedFiles() const;
  std::string GetSkippedFileName(int index) const;
  ///@}

  ///@{
  /// About the series of the last successful RequestInformation.
  int GetSelectedSeries() const { return this->SelectedSeries; } ///< index, -1 before
  double GetRescaleSlope() const { return this->RescaleSlope; }
  double GetRescaleIntercept() const { return this->RescaleIntercept; }
  bool GetRescaleVaries() const { return this->RescaleVaries; } ///< per-slice values differ
  const char* GetTransferSyntax() const { return this->TransferSyntax.c_str(); }
  int GetNumberOfFrames() const { return this->NumberOfFrames; } ///< slices read
  double GetMaximumStepDeviation() const { return this->MaximumStepDeviation; } ///< mm
  ///@}

protected:
  vtkDBSDICOMSeriesReader();
  ~vtkDBSDICOMSeriesReader() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  char* DirectoryName;
  char* Series;
  int ScanDepth;
  int SelectedSeries;
  double RescaleSlope;
  double RescaleIntercept;
  bool RescaleVaries;
  std::string TransferSyntax;
  int NumberOfFrames;
  double MaximumStepDeviation;

private:
  vtkDBSDICOMSeriesReader(const vtkDBSDICOMSeriesReader&) = delete;
  void operator=(const vtkDBSDICOMSeriesReader&) = delete;

  struct Internals;
  Internals* Internal;

  bool ListFiles(std::string& error);
  bool GroupSeries(std::string& error);
  bool SelectSeries(std::string& error);
  bool ReadHeaders(std::string& error);
  bool CheckPixelFormat(std::string& error);
  bool CheckOrientations(std::string& error);
  bool FindUnreadableFile(std::string& error);
  bool ComputeGeometry(std::string& error);
  bool CheckFileLengths(std::string& error);
  std::string Describe() const;
};

#endif
