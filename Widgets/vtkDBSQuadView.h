// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSQuadView
 * @brief   One render window, four viewports: axial slice, sagittal slice,
 *          the MRI in 3D, and the fused 3D scene with the leads.
 *
 * Layout (window fractions): upper left the axial slice, upper right the
 * sagittal slice (both vtkImageSlice + vtkImageResliceMapper, each lead
 * drawn clipped to a slab around the slice plus its outline through
 * vtkDBSLeadSliceOverlay); lower left the MRI volume-rendered and cut open by
 * a coronal plane through the focus (the posterior half stays); lower right
 * the same cut volume with every lead (vtkDBSLeadActor) and the axial and
 * sagittal slices placed in 3D.
 *
 * Linking: the two slice planes are shared by the slice views, the slices
 * shown in the fused 3D view and the leads' slab clipping, so SetFocus()
 * (or moving a plane) moves all of them; the two 3D viewports share one
 * camera. The MRI volume viewport uses VTK's vtkGPUVolumeRayCastMapper; the
 * 3D scene viewport shows SetSceneVolume()'s volume when one is given (the
 * fused vtkDBSMultiVolumeMapper volume, cut open by the same coronal plane),
 * else the MRI the same way.
 *
 * The window renders offscreen when OffScreen is on (the default);
 * WritePNG() renders and writes the window atomically (temporary file in
 * the same folder, then rename) and reports errors naming the file.
 *
 * SetInteractor() makes the view interactive: every lead gets a
 * vtkDBSLeadWidget in each slice view (handles kept on that slice plane) and
 * one in the 3D scene (free), all moving the same vtkDBSLead, and the 3D
 * scene gets a vtkDBSLeadToggleButtons column that hides and shows each lead
 * in every view. Widgets are enabled by EnableInteraction() (after a first
 * Render(), so the viewports have their sizes).
 *
 * Interactive clipping (ClipPlaneWidgetOn before EnableInteraction): a
 * vtkImplicitPlaneWidget2 (vtkImplicitPlaneRepresentation, placed around the
 * scene volume's bounds, starting at the coronal cut) in the 3D scene
 * viewport. While it is on, the scene volume's mapper clips with
 * GetClipPlane() instead of the fixed coronal cut (for a
 * vtkDBSMultiVolumeMapper that is its arbitrary-plane clipping); every
 * interaction copies the widget's plane into it and the window renders
 * again. ClipPlaneWidgetOff puts the coronal cut back.
 *
 * @warning The volume property defaults to a ramp over the image's scalar
 * range; give a preset-based one (SetVolumeProperty) for a readable picture.
 */

#ifndef vtkDBSQuadView_h
#define vtkDBSQuadView_h

#include "vtkDBSWidgetsModule.h" // For export macro
#include "vtkNew.h"              // For members
#include "vtkObject.h"
#include "vtkSmartPointer.h" // For members
#include "vtkPlane.h"        // For vtkNew members
#include "vtkRenderWindow.h" // For vtkNew members
#include "vtkRenderer.h"     // For vtkNew members

#include <string> // For std::string
#include <vector> // For std::vector

class vtkCamera;
class vtkImplicitPlaneWidget2;
class vtkDBSLeadToggleButtons;
class vtkDBSLeadWidget;
class vtkRenderWindowInteractor;
class vtkDBSLead;
class vtkDBSLeadActor;
class vtkDBSLeadSliceOverlay;
class vtkImageData;
class vtkImageResliceMapper;
class vtkImageSlice;
class vtkPlane;
class vtkRenderWindow;
class vtkRenderer;
class vtkVolume;
class vtkVolumeProperty;

class VTKDBSWIDGETS_EXPORT vtkDBSQuadView : public vtkObject
{
public:
  static vtkDBSQuadView* New();
  vtkTypeMacro(vtkDBSQuadView, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Viewports, in GetRenderer() order.
  enum Viewport
  {
    Axial = 0,
    Sagittal = 1,
    Volume3D = 2,
    Scene3D = 3
  };

  ///@{
  /// The MRI (any orientation; its direction matrix is honoured).
  void SetImage(vtkImageData* image);
  vtkImageData* GetImage();
  ///@}

  /// Adds a lead to every viewport; returns its index.
  int AddLead(vtkDBSLead* lead);
  int GetNumberOfLeads() const { return static_cast<int>(this->LeadActors.size()); }
  vtkDBSLeadActor* GetLeadActor(int index);

  /// The slab / outline overlay of lead `lead` in viewport Axial or Sagittal.
  vtkDBSLeadSliceOverlay* GetSliceOverlay(int lead, int viewport);

  ///@{
  /// The point (world mm) the slices pass through and the 3D views look at.
  void SetFocus(double x, double y, double z);
  void SetFocus(const double p[3]) { this->SetFocus(p[0], p[1], p[2]); }
  vtkGetVector3Macro(Focus, double);
  ///@}

  ///@{
  /// Width of the slice views' field of view (mm).
  vtkSetClampMacro(SliceFieldOfView, double, 1.0, 1000.0);
  vtkGetMacro(SliceFieldOfView, double);
  ///@}

  ///@{
  /// Slab thickness (mm) of the leads drawn in the slice views.
  vtkSetClampMacro(SlabThickness, double, 0.01, 100.0);
  vtkGetMacro(SlabThickness, double);
  ///@}

  /// Grey window of the slices (image values).
  void SetSliceWindow(double low, double high);

  /// Transfer functions of the 3D views (a ramp over the scalar range if none).
  void SetVolumeProperty(vtkVolumeProperty* property);

  ///@{
  /// The volume of the 3D scene viewport, in place of the MRI through
  /// vtkGPUVolumeRayCastMapper: e.g. a vtkDBSMultiVolumeMapper volume fusing
  /// MRI, CT and fields (its rays stop at the leads). nullptr: the MRI.
  void SetSceneVolume(vtkVolume* volume);
  vtkVolume* GetSceneVolume();
  ///@}

  ///@{
  /// Window size in pixels, and offscreen rendering.
  void SetSize(int width, int height);
  vtkSetMacro(OffScreen, bool);
  vtkGetMacro(OffScreen, bool);
  ///@}

  ///@{
  /// The window, a viewport's renderer, the slice planes, the 3D camera.
  vtkRenderWindow* GetRenderWindow();
  vtkRenderer* GetRenderer(int viewport);
  vtkPlane* GetAxialPlane();
  vtkPlane* GetSagittalPlane();
  vtkCamera* GetSceneCamera();
  ///@}

  ///@{
  /// Interaction: lead widgets in the slice views and the 3D scene, and the
  /// toggle buttons (see the class description).
  void SetInteractor(vtkRenderWindowInteractor* interactor);
  void EnableInteraction();
  vtkDBSLeadWidget* GetLeadWidget(int lead, int viewport);
  vtkDBSLeadToggleButtons* GetToggleButtons();
  ///@}

  ///@{
  /// Interactive clipping of the 3D scene volume (see the class description).
  void SetClipPlaneWidget(bool on);
  bool GetClipPlaneWidget() const { return this->ClipPlaneWidgetEnabled; }
  void ClipPlaneWidgetOn() { this->SetClipPlaneWidget(true); }
  void ClipPlaneWidgetOff() { this->SetClipPlaneWidget(false); }
  /// The plane the widget moves (the side its normal points to stays).
  vtkPlane* GetClipPlane();
  /// The widget (nullptr before SetInteractor).
  vtkImplicitPlaneWidget2* GetClipWidget();
  ///@}

  /// Builds the scene if needed and renders.
  void Render();

  /// Renders and writes the window as PNG (false and an error on failure).
  bool WritePNG(const std::string& path);

protected:
  vtkDBSQuadView();
  ~vtkDBSQuadView() override;

private:
  vtkDBSQuadView(const vtkDBSQuadView&) = delete;
  void operator=(const vtkDBSQuadView&) = delete;

  void Build();
  void PlaceCameras();
  vtkSmartPointer<vtkImageSlice> MakeSlice(vtkPlane* plane);
  vtkSmartPointer<vtkVolume> MakeVolume();
  void UpdateSceneClipping();
  static void ClipWidgetMoved(vtkObject* caller, unsigned long event, void* self, void* data);

  vtkSmartPointer<vtkImageData> Image;
  vtkSmartPointer<vtkImageData> Plain; // axis-aligned copy for the mappers
  double Focus[3] = { 0.0, 0.0, 0.0 };
  double SliceFieldOfView = 80.0;
  double SlabThickness = 2.0;
  double SliceLow = 0.0;
  double SliceHigh = -1.0; // high < low: from the scalar range
  bool OffScreen = true;
  bool Built = false;
  vtkSmartPointer<vtkVolumeProperty> VolumeProperty;
  vtkSmartPointer<vtkVolume> SceneVolume;
  vtkSmartPointer<vtkVolume> SceneProp; // the volume drawn in the 3D scene viewport
  vtkNew<vtkPlane> ClipPlane;           // moved by the clip widget
  bool ClipPlaneWidgetEnabled = false;
  vtkSmartPointer<vtkImplicitPlaneWidget2> ClipWidget;
  vtkNew<vtkRenderWindow> Window;
  vtkNew<vtkRenderer> Renderers[4];
  vtkNew<vtkPlane> AxialPlane;
  vtkNew<vtkPlane> SagittalPlane;
  vtkNew<vtkPlane> CutPlane;
  std::vector<vtkSmartPointer<vtkDBSLead>> Leads;
  std::vector<vtkSmartPointer<vtkDBSLeadActor>> LeadActors;
  std::vector<vtkSmartPointer<vtkDBSLeadSliceOverlay>> Overlays;
  std::vector<vtkSmartPointer<vtkImageSlice>> Slices;
  vtkSmartPointer<vtkRenderWindowInteractor> Interactor;
  std::vector<vtkSmartPointer<vtkDBSLeadWidget>> Widgets; // 3 per lead: axial, sagittal, scene
  vtkSmartPointer<vtkDBSLeadToggleButtons> Buttons;
};

#endif
