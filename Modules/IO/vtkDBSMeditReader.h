// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSMeditReader
 * @brief   Reads a Medit ASCII .mesh file (Vertices, Triangles, Tetrahedra
 *          with references) into the mesher's two outputs.
 *
 * Output port 0: vtkUnstructuredGrid of the tetrahedra (VTK_TETRA, double
 * points) with cell array "label" = the tetrahedron reference. Port 1:
 * vtkPolyData of the triangles on the same points with the 2-component cell
 * array "labels": (ref / 256, ref % 256) for a file written by
 * vtkDBSMeditWriter (its header comment says so), else (ref, 0). Comment lines
 * "# label <value> <name>" become the field array "LabelNames" of both.
 * What vtkDBSMeditWriter writes reads back exactly (same doubles, ids,
 * labels and table).
 *
 * Other sections with a fixed number of numbers per entry (Edges, Corners,
 * Ridges, RequiredVertices, Quadrilaterals, Hexahedra, Normals, Tangents...)
 * are skipped. Errors name the line: an unknown keyword, a missing count, a
 * bad number, a vertex index out of range, a file that ends early.
 *
 * A broken file never crashes or hangs the reader: every count is checked
 * against the words that follow before anything is allocated, coordinates
 * must be finite, vertex indices within [1, Vertices], references within 32
 * bits, no tetrahedron degenerate, at least one tetrahedron, nothing after
 * End, label table values within [0, 65535] (Documentation/Reliability.md).
 *
 * @warning ASCII only (no .meshb), dimension 3 only.
 */

#ifndef vtkDBSMeditReader_h
#define vtkDBSMeditReader_h

#include "vtkDBSIOModule.h" // For export macro
#include "vtkUnstructuredGridAlgorithm.h"

#include <string> // For the file name

class vtkPolyData;

class VTKDBSIO_EXPORT vtkDBSMeditReader : public vtkUnstructuredGridAlgorithm
{
public:
  static vtkDBSMeditReader* New();
  vtkTypeMacro(vtkDBSMeditReader, vtkUnstructuredGridAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// Input file name (.mesh).
  vtkSetStdStringFromCharMacro(FileName);
  vtkGetCharFromStdStringMacro(FileName);
  ///@}

  /// The triangles (port 1).
  vtkPolyData* GetBoundaryOutput();

protected:
  vtkDBSMeditReader();
  ~vtkDBSMeditReader() override = default;

  int FillOutputPortInformation(int port, vtkInformation* info) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  int ReadMesh(vtkInformation*, vtkInformationVector**, vtkInformationVector*);
  vtkDBSMeditReader(const vtkDBSMeditReader&) = delete;
  void operator=(const vtkDBSMeditReader&) = delete;

  std::string FileName;
};

#endif
