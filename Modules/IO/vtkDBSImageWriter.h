// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSImageWriter
 * @brief   Writes an image in world millimetres to NIfTI or VTK XML, atomically.
 *
 * The format follows from the file name: `.nii`, `.nii.gz` or `.vti`. The
 * input's Origin, Spacing and DirectionMatrix are written so that
 * vtkDBSImageReader gives back the same geometry: as the NIfTI sform and
 * qform (code 1, scanner coordinates; a direction with negative determinant
 * is stored in the sform only, since a qform cannot hold a reflection), or as
 * the VTK XML Origin/Spacing/Direction attributes.
 *
 * The data go first to a hidden temporary file in the destination folder,
 * which is renamed onto FileName only when writing succeeded; a failed write
 * leaves no file behind and an existing file untouched. Write() returns 1 on
 * success and 0 on failure (with a vtkErrorMacro naming the file).
 */

#ifndef vtkDBSImageWriter_h
#define vtkDBSImageWriter_h

#include "vtkDBSIOModule.h" // For export macro
#include "vtkWriter.h"

class vtkImageData;

class VTKDBSIO_EXPORT vtkDBSImageWriter : public vtkWriter
{
public:
  static vtkDBSImageWriter* New();
  vtkTypeMacro(vtkDBSImageWriter, vtkWriter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The file to write (.nii, .nii.gz or .vti).
  vtkSetFilePathMacro(FileName);
  vtkGetFilePathMacro(FileName);
  ///@}

  /// Whether a file name has a format this writer knows.
  static bool IsSupportedFileName(const char* fileName);

  /// Write the input; 1 on success, 0 on failure.
  int Write() override;

protected:
  vtkDBSImageWriter();
  ~vtkDBSImageWriter() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  void WriteData() override;

  char* FileName;

private:
  vtkDBSImageWriter(const vtkDBSImageWriter&) = delete;
  void operator=(const vtkDBSImageWriter&) = delete;

  bool WriteFile(vtkImageData* image, const char* path);
  bool Succeeded;
};

#endif
