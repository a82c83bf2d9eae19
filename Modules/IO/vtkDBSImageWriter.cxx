// DBSPlan — BSD 3-Clause licence, see LICENSE.
#include "vtkDBSImageWriter.h"

#include "dbsAtomicFile.h"

#include "vtkDBSImageReader.h"
#include "vtkImageData.h"
#include "vtkInformation.h"
#include "vtkMatrix3x3.h"
#include "vtkMatrix4x4.h"
#include "vtkNIFTIImageWriter.h"
#include "vtkNew.h"
#include "vtkObjectFactory.h"
#include "vtkPointData.h"
#include "vtkXMLImageDataWriter.h"

vtkStandardNewMacro(vtkDBSImageWriter);

//------------------------------------------------------------------------------
vtkDBSImageWriter::vtkDBSImageWriter()
  : FileName(nullptr)
  , Succeeded(false)
{
}

//------------------------------------------------------------------------------
vtkDBSImageWriter::~vtkDBSImageWriter()
{
  this->SetFileName(nullptr);
}

//------------------------------------------------------------------------------
int vtkDBSImageWriter::FillInputPortInformation(int, vtkInformation* info)
{
  info->Set(vtkAlgorithm::INPUT_REQUIRED_DATA_TYPE(), "vtkImageData");
  return 1;
}

//------------------------------------------------------------------------------
bool vtkDBSImageWriter::IsSupportedFileName(const char* fileName)
{
  const int format = vtkDBSImageReader::GetFormatFromFileName(fileName);
  return format == vtkDBSImageReader::NIfTIFormat || format == vtkDBSImageReader::VTIFormat;
}

//------------------------------------------------------------------------------
int vtkDBSImageWriter::Write()
{
  this->Succeeded = false;
  this->Superclass::Write();
  return this->Succeeded ? 1 : 0;
}

//------------------------------------------------------------------------------
void vtkDBSImageWriter::WriteData()
{
  vtkImageData* input = vtkImageData::SafeDownCast(this->GetInputDataObject(0, 0));
  const std::string target = this->FileName ? this->FileName : "";
  if (target.empty())
  {
    vtkErrorMacro("No FileName was set.");
    return;
  }
  if (!IsSupportedFileName(target.c_str()))
  {
    vtkErrorMacro("Cannot write '" << target << "': unknown format; use .nii, .nii.gz or .vti.");
    return;
  }
  if (!input || !input->GetPointData()->GetScalars())
  {
    vtkErrorMacro("Cannot write '" << target << "': the input is not an image with scalars.");
    return;
  }
  dbs::AtomicFile file(target);
  if (!file.FolderExists())
  {
    vtkErrorMacro("Cannot write '" << target << "': folder '" << file.GetFolder() << "' does not exist.");
    return;
  }
  if (!this->WriteFile(input, file.GetTemporaryPath().c_str()))
  {
    vtkErrorMacro("Writing '" << target << "' failed (disk full or no permission?); nothing was written.");
    return;
  }
  if (!file.Commit())
  {
    vtkErrorMacro("Cannot move the written image onto '" << target << "'.");
    return;
  }
  this->Succeeded = true;
}

//------------------------------------------------------------------------------
bool vtkDBSImageWriter::WriteFile(vtkImageData* image, const char* path)
{
  if (vtkDBSImageReader::GetFormatFromFileName(path) == vtkDBSImageReader::VTIFormat)
  {
    vtkNew<vtkXMLImageDataWriter> writer;
    writer->SetInputData(image);
    writer->SetFileName(path);
    writer->SetCompressorTypeToZLib();
    return writer->Write() == 1;
  }

  // NIfTI: hand VTK's writer the voxels on a plain grid (no origin, no
  // direction) and the whole voxel-to-world map as the header matrices.
  vtkNew<vtkImageData> plain;
  plain->ShallowCopy(image);
  plain->SetOrigin(0.0, 0.0, 0.0);
  plain->SetDirectionMatrix(1, 0, 0, 0, 1, 0, 0, 0, 1);
  int extent[6];
  image->GetExtent(extent);
  double firstVoxel[3];
  image->TransformIndexToPhysicalPoint(extent[0], extent[2], extent[4], firstVoxel);
  plain->SetExtent(0, extent[1] - extent[0], 0, extent[3] - extent[2], 0, extent[5] - extent[4]);

  vtkNew<vtkMatrix4x4> matrix;
  vtkMatrix3x3* direction = image->GetDirectionMatrix();
  for (int r = 0; r < 3; ++r)
  {
    for (int c = 0; c < 3; ++c)
    {
      matrix->SetElement(r, c, direction->GetElement(r, c));
    }
    matrix->SetElement(r, 3, firstVoxel[r]);
  }
  vtkNew<vtkNIFTIImageWriter> writer;
  writer->SetInputData(plain);
  writer->SetFileName(path);
  writer->SetDescription("DBSPlan");
  writer->SetSFormMatrix(matrix);
  if (direction->Determinant() > 0.0)
  {
    writer->SetQFormMatrix(matrix);
  }
  writer->Write();
  return writer->GetErrorCode() == 0;
}

//------------------------------------------------------------------------------
void vtkDBSImageWriter::PrintSelf(ostream& os, vtkIndent indent)
{
  this->Superclass::PrintSelf(os, indent);
  os << indent << "FileName: " << (this->FileName ? this->FileName : "(none)") << "\n";
}
