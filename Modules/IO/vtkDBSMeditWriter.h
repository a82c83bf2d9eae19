// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSMeditWriter
 * @brief   Writes a tetrahedral mesh (and its boundary triangles) as a Medit
 *          ASCII .mesh file, the format FEniCS (meshio), Gmsh and COMSOL read.
 *
 * Input port 0: vtkUnstructuredGrid of VTK_TETRA cells with the integer cell
 * array "label" (vtkDBSTetraMesher's port 0). Optional input port 1:
 * vtkPolyData of triangles on the same point ids with the 2-component cell
 * array "labels" (the mesher's port 1).
 *
 * File: "MeshVersionFormatted 2" (double precision), "Dimension 3",
 * Vertices (x y z 0, world mm, %.17g so that reading gives the same
 * doubles), Triangles (1-based ids, reference 256 * first label + second
 * label), Tetrahedra (1-based ids, reference = label), End. The label table
 * ("LabelNames" in the field data) goes into comment lines
 * "# label <value> <name>", which vtkDBSMeditReader reads back and other
 * readers skip. Written to a temporary file next to FileName and renamed
 * when complete: a failed write leaves no partial file.
 *
 * @warning Only tetrahedra and triangles; labels must be in [0, 255] for the
 * triangle reference to be decodable.
 */

#ifndef vtkDBSMeditWriter_h
#define vtkDBSMeditWriter_h

#include "vtkDBSIOModule.h" // For export macro
#include "vtkWriter.h"

#include <string> // For the file name

class VTKDBSIO_EXPORT vtkDBSMeditWriter : public vtkWriter
{
public:
  static vtkDBSMeditWriter* New();
  vtkTypeMacro(vtkDBSMeditWriter, vtkWriter);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Output file name (.mesh).
  vtkSetStdStringFromCharMacro(FileName);
  vtkGetCharFromStdStringMacro(FileName);
  ///@}

  /// The boundary triangles (optional input port 1).
  void SetBoundaryData(vtkDataObject* boundary) { this->SetInputData(1, boundary); }

protected:
  vtkDBSMeditWriter();
  ~vtkDBSMeditWriter() override = default;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  void WriteData() override;

private:
  vtkDBSMeditWriter(const vtkDBSMeditWriter&) = delete;
  void operator=(const vtkDBSMeditWriter&) = delete;

  std::string FileName;
};

#endif
