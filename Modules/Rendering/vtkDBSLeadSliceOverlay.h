// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadSliceOverlay
 * @brief   Where a lead crosses a slice view: the lead clipped to a thin slab
 *          around the slice plane, plus its exact cross-section outline.
 *
 * For a slice shown by vtkImageSlice + vtkImageResliceMapper (axial,
 * sagittal, coronal or oblique), give the mapper's slice plane
 * (vtkImageResliceMapper::GetSlicePlane()) to SetSlicePlane(). The overlay
 * then draws
 *  - the slab: the lead mesh (same part colours as the lead's
 *    vtkDBSLeadActor) through a mapper with two vtkPlane clipping planes,
 *    at origin +- (SlabThickness / 2) n with normals -n and +n, so only the
 *    part within SlabThickness / 2 of the slice remains (the reference
 *    application used two OpenGL clip planes the same way);
 *  - the outline: vtkCutter of the lead mesh with the slice plane itself,
 *    the exact polygon where the slice cuts the lead surface.
 * An observer on the slice plane moves the clipping planes whenever the
 * plane's origin or normal changes, and the cutter uses the plane directly,
 * so both follow the slice when it moves (linked as the reference linked its
 * slice viewer and geometry).
 *
 * @warning When the reslice mapper places its plane from the camera
 * (SliceFacesCamera / SliceAtFocalPoint), the plane is updated while the
 * image renders; render the image slice's renderer layer first (or set the
 * plane explicitly) so the slab matches in the same frame.
 */

#ifndef vtkDBSLeadSliceOverlay_h
#define vtkDBSLeadSliceOverlay_h

#include "vtkDBSRenderingModule.h" // For export macro
#include "vtkNew.h"                // For members
#include "vtkObject.h"

class vtkActor;
class vtkCallbackCommand;
class vtkCutter;
class vtkDBSLeadActor;
class vtkPlane;
class vtkPolyDataMapper;
class vtkRenderer;

class VTKDBSRENDERING_EXPORT vtkDBSLeadSliceOverlay : public vtkObject
{
public:
  static vtkDBSLeadSliceOverlay* New();
  vtkTypeMacro(vtkDBSLeadSliceOverlay, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The lead (its mesh and colours are shared with the 3D actor).
  void SetLeadActor(vtkDBSLeadActor* lead);
  vtkGetObjectMacro(LeadActor, vtkDBSLeadActor);
  ///@}

  ///@{
  /// The slice plane followed (normally the reslice mapper's).
  void SetSlicePlane(vtkPlane* plane);
  vtkGetObjectMacro(SlicePlane, vtkPlane);
  ///@}

  ///@{
  /// Slab thickness in mm (the lead is drawn within half of it on each side).
  void SetSlabThickness(double thickness);
  vtkGetMacro(SlabThickness, double);
  ///@}

  ///@{
  /// Outline colour (RGB) and line width (pixels).
  void SetOutlineColor(double r, double g, double b);
  void SetOutlineWidth(double width);
  ///@}

  /// The clipped lead and the cross-section outline.
  vtkActor* GetSlabActor() { return this->Slab; }
  vtkActor* GetOutlineActor() { return this->Outline; }

  ///@{
  /// The two clipping planes (for tests and for other mappers).
  vtkPlane* GetNearPlane() { return this->Near; }
  vtkPlane* GetFarPlane() { return this->Far; }
  ///@}

  /// The cutter making the outline.
  vtkCutter* GetCutter() { return this->Cutter; }

  /// Adds both actors to a renderer.
  void AddToRenderer(vtkRenderer* renderer);

  /// Recomputes the clipping planes from the slice plane (done on every
  /// change of the plane by an observer).
  void UpdateSlab();

  /// Shows or hides both actors. The overlay also follows the lead actor's
  /// visibility: hiding the lead (vtkProp::SetVisibility) hides its slices.
  void SetVisibility(bool visible);

protected:
  vtkDBSLeadSliceOverlay();
  ~vtkDBSLeadSliceOverlay() override;

private:
  vtkDBSLeadSliceOverlay(const vtkDBSLeadSliceOverlay&) = delete;
  void operator=(const vtkDBSLeadSliceOverlay&) = delete;

  static void OnPlaneModified(vtkObject*, unsigned long, void* self, void*);
  static void OnLeadModified(vtkObject*, unsigned long, void* self, void*);

  vtkDBSLeadActor* LeadActor = nullptr;
  vtkPlane* SlicePlane = nullptr;
  double SlabThickness = 2.0;
  vtkNew<vtkPlane> Near;
  vtkNew<vtkPlane> Far;
  vtkNew<vtkPolyDataMapper> SlabMapper;
  vtkNew<vtkActor> Slab;
  vtkNew<vtkCutter> Cutter;
  vtkNew<vtkPolyDataMapper> OutlineMapper;
  vtkNew<vtkActor> Outline;
  vtkNew<vtkCallbackCommand> PlaneObserver;
  unsigned long ObserverTag = 0;
  vtkNew<vtkCallbackCommand> LeadObserver;
  unsigned long LeadObserverTag = 0;
};

#endif
