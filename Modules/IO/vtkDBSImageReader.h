// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSImageReader
 * @brief   Reads NIfTI, NRRD or VTK XML image data into world millimetres.
 *
 * The format follows from the file name: `.nii`, `.nii.gz`, `.nrrd`, `.nhdr`,
 * `.vti`. The output vtkImageData carries the full voxel-to-world geometry in
 * its Origin, Spacing and DirectionMatrix, so that for voxel (i, j, k)
 *
 *     world = Origin + DirectionMatrix * (Spacing .* (i, j, k))
 *
 * in the RAS convention (+x right, +y anterior, +z superior) of NIfTI and of
 * 3D Slicer.
 *
 * - NIfTI: the sform is used when its code is non-zero, else the qform when its
 *   code is non-zero, else pixdim alone (NIfTI "method 1"); PreferQForm swaps
 *   the first two. Scaling inside the sform columns moves into Spacing. The
 *   slice reversal that VTK applies for qfac = -1 is accounted for.
 * - NRRD: "space directions" and "space origin" are honoured; LPS spaces
 *   (left-posterior-superior, the DICOM and ITK default) are converted to RAS.
 * - VTK XML: Origin, Spacing and Direction as stored.
 *
 * GetOrientationSource() names which of these gave the geometry, for reports.
 *
 * No file, however broken, crashes or hangs the reader: headers are checked
 * (sizes against the file's length and the process's memory limit before any
 * allocation, voxel sizes within [1e-6, 1e6] mm, finite geometry, a NRRD data
 * file inside the header's folder) and a failed read reports one error line
 * naming the file, the field and its value (Documentation/Reliability.md).
 *
 * @warning Only the first volume of a 4D file is read, with a warning.
 */

#ifndef vtkDBSImageReader_h
#define vtkDBSImageReader_h

#include "vtkDBSIOModule.h" // For export macro
#include "vtkImageAlgorithm.h"

#include <string> // For std::string

class VTKDBSIO_EXPORT vtkDBSImageReader : public vtkImageAlgorithm
{
public:
  static vtkDBSImageReader* New();
  vtkTypeMacro(vtkDBSImageReader, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// File formats, chosen from the file name.
  enum Format
  {
    UnknownFormat = 0,
    NIfTIFormat,
    NRRDFormat,
    VTIFormat
  };

  /// The format a file name implies (UnknownFormat for anything else).
  static int GetFormatFromFileName(const char* fileName);

  ///@{
  /// The file to read.
  vtkSetFilePathMacro(FileName);
  vtkGetFilePathMacro(FileName);
  ///@}

  ///@{
  /// For NIfTI files with both a qform and an sform: use the qform. Default off.
  vtkSetMacro(PreferQForm, bool);
  vtkGetMacro(PreferQForm, bool);
  vtkBooleanMacro(PreferQForm, bool);
  ///@}

  /// Which header fields gave the geometry of the last read: "sform", "qform",
  /// "pixdim", "nrrd space directions", "nrrd spacings", "vti"; "" before a read.
  const char* GetOrientationSource() const { return this->OrientationSource.c_str(); }

protected:
  vtkDBSImageReader();
  ~vtkDBSImageReader() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  char* FileName;
  bool PreferQForm;
  std::string OrientationSource;

private:
  vtkDBSImageReader(const vtkDBSImageReader&) = delete;
  void operator=(const vtkDBSImageReader&) = delete;

  struct Internals;
  Internals* Internal;

  bool ReadGeometry();
  bool CheckXMLImageSize(vtkAlgorithm* reader, std::string& error);
  int ReadInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  int ReadVoxels(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
};

#endif
