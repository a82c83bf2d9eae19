// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadActor
 * @brief   A lead in a 3D scene: its mesh coloured by part, each contact by
 *          its state (cathode, anode, off), shown or hidden per lead.
 *
 * An assembly holding one actor that draws vtkDBSLeadSource's mesh with the
 * cell array "Part" mapped through a lookup table: entry 0 the insulation
 * colour, entry k + 1 the colour of contact k's state. The table is rebuilt
 * whenever the lead (contact states) or a colour changed, checked at each
 * render, so a state change shows on the next render without further calls.
 * Visibility (vtkProp::SetVisibility) hides or shows the whole lead.
 *
 * GetMeshPort() gives the mesh to other views (vtkDBSLeadSliceOverlay) and
 * GetLookupTable() the same colours.
 */

#ifndef vtkDBSLeadActor_h
#define vtkDBSLeadActor_h

#include "vtkAssembly.h"
#include "vtkDBSRenderingModule.h" // For export macro
#include "vtkNew.h"                // For members

class vtkActor;
class vtkAlgorithmOutput;
class vtkDBSLead;
class vtkDBSLeadSource;
class vtkLookupTable;
class vtkPolyDataMapper;

class VTKDBSRENDERING_EXPORT vtkDBSLeadActor : public vtkAssembly
{
public:
  static vtkDBSLeadActor* New();
  vtkTypeMacro(vtkDBSLeadActor, vtkAssembly);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The lead shown.
  void SetLead(vtkDBSLead* lead);
  vtkDBSLead* GetLead();
  ///@}

  ///@{
  /// Mesh resolution (vtkDBSLeadSource::Resolution).
  void SetResolution(int resolution);
  int GetResolution();
  ///@}

  ///@{
  /// Colours (RGB in [0, 1]) of the insulation and of contacts by state.
  vtkSetVector3Macro(InsulationColor, double);
  vtkGetVector3Macro(InsulationColor, double);
  vtkSetVector3Macro(CathodeColor, double);
  vtkGetVector3Macro(CathodeColor, double);
  vtkSetVector3Macro(AnodeColor, double);
  vtkGetVector3Macro(AnodeColor, double);
  vtkSetVector3Macro(OffColor, double);
  vtkGetVector3Macro(OffColor, double);
  ///@}

  /// Rebuilds the lookup table from the lead's contact states (done
  /// automatically before rendering when something changed).
  void UpdateColors();

  /// The colour of part p (0 insulation, k + 1 contact k) as the table has it.
  void GetPartColor(int part, double rgb[3]);

  /// The lead mesh (output port of the internal vtkDBSLeadSource).
  vtkAlgorithmOutput* GetMeshPort();

  /// The lookup table that maps "Part" to colours.
  vtkLookupTable* GetLookupTable();

  /// The actor drawing the mesh (for its vtkProperty).
  vtkActor* GetMeshActor();

  /// The lead's bounds; nullptr while no lead is set (nothing to draw).
  double* GetBounds() override;
  using vtkAssembly::GetBounds;

  ///@{
  /// Keeps the colours current, then renders the parts.
  int RenderOpaqueGeometry(vtkViewport* viewport) override;
  int RenderTranslucentPolygonalGeometry(vtkViewport* viewport) override;
  ///@}

protected:
  vtkDBSLeadActor();
  ~vtkDBSLeadActor() override;

private:
  vtkDBSLeadActor(const vtkDBSLeadActor&) = delete;
  void operator=(const vtkDBSLeadActor&) = delete;

  void UpdateColorsIfNeeded();

  vtkNew<vtkDBSLeadSource> Source;
  vtkNew<vtkPolyDataMapper> Mapper;
  vtkNew<vtkLookupTable> Table;
  vtkNew<vtkActor> Mesh;
  vtkMTimeType ColorsTime = 0;
  double InsulationColor[3] = { 0.32, 0.33, 0.38 };
  double CathodeColor[3] = { 1.0, 0.55, 0.1 };
  double AnodeColor[3] = { 0.2, 0.5, 1.0 };
  double OffColor[3] = { 0.78, 0.78, 0.8 };
};

#endif
