// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSQuadView
 * @brief   The planning quad view: axial, sagittal and coronal slices and the
 *          3D scene with the leads, annotated for a clinician, embeddable in a
 *          host's window.
 *
 * Layout (3D Slicer's "four-up"): upper left the axial slice, upper right
 * the 3D scene, lower left the sagittal slice, lower right the coronal
 * slice. The slices are vtkImageSlice + vtkImageResliceMapper through the
 * focus; each lead is drawn clipped to a slab around each slice plus its
 * outline (vtkDBSLeadSliceOverlay). The 3D scene shows the MRI
 * volume-rendered (vtkGPUVolumeRayCastMapper; or SetSceneVolume()'s volume,
 * e.g. the fused vtkDBSMultiVolumeMapper volume) cut open by a coronal plane
 * through the focus (the posterior half stays), every lead
 * (vtkDBSLeadActor) and the axial slice placed in 3D.
 *
 * What a clinician reads on it:
 *  - the whole head in every slice view at SliceZoom 1; SliceZoom > 1 zooms
 *    about the focus (the focus keeps its place on screen);
 *  - grey window and level from robust percentiles of the tissue: the
 *    WindowPercentiles (default 1st and 99th) of the voxels above the
 *    background, the background being the voxels below min + f (P99.5 - min)
 *    with f = BackgroundFraction (default 0.1), P99.5 the 99.5th percentile
 *    of the whole image (dbs::TissueWindow); or SetSliceWindow() for a
 *    fixed window;
 *  - orientation letters (R/L, A/P, S/I) on every edge of every slice view,
 *    read from the camera at each render, a scale bar in mm in each slice
 *    view, and R/A/S axes in a corner of the 3D scene that turn with it;
 *  - a legend in the 3D scene: each lead's name, model and target (mm) and
 *    its active contacts with state and amplitude, in the contact colours;
 *  - the display convention (DisplayConvention): Radiological (3D Slicer's
 *    default: patient right on screen left in axial and coronal views, the
 *    viewer facing the patient) or Neurological (patient right on screen
 *    right, seen from above / behind); written in the axial and coronal
 *    views. The sagittal view shows anterior on the left either way, as
 *    Slicer does.
 *
 * Linking: the three slice planes are shared by the slice views, the slice
 * shown in 3D and the leads' slab clipping, so SetFocus() (or moving a
 * plane) moves all of them.
 *
 * Embedding: SetRenderWindow() gives the host's window; the view then adds
 * its four renderers to it, laid out in SetViewportRectangle() (window
 * fractions; the whole window by default), and never changes the window's
 * size, multisampling or offscreen flag. SetRenderer() gives a host renderer
 * for one viewport instead: it keeps its own viewport (the host's layout)
 * and is added to the window if it is not in it. Without a host window the
 * view makes its own (800 x 800, multisampling off, offscreen when OffScreen
 * is on, the default). WritePNG() renders and writes the window atomically.
 *
 * SetInteractor() makes the view interactive (the interactor is pointed at
 * the view's window if it is not already): every lead gets a
 * vtkDBSLeadWidget in each slice view (handles kept on that slice plane) and
 * one in the 3D scene (free), all moving the same vtkDBSLead, and the 3D
 * scene gets a vtkDBSLeadToggleButtons column. EnableInteraction() turns
 * them on; it builds the scene and places the cameras first, so it may come
 * before the first Render().
 *
 * Interactive clipping (ClipPlaneWidgetOn before EnableInteraction): a
 * vtkImplicitPlaneWidget2 in the 3D scene, starting at the coronal cut; while
 * it is on the scene volume's mapper clips with GetClipPlane() instead of the
 * fixed cut. ClipPlaneWidgetOff puts the coronal cut back.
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

#include <memory> // For std::unique_ptr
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
class vtkProp;
class vtkTextActor;
class vtkRenderWindow;
class vtkRenderer;
class vtkVolume;
class vtkVolumeProperty;

namespace dbs
{
class SliceAnnotation;
}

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
    Coronal = 2,
    Scene3D = 3
  };

  /// Which side of the screen patient right is on (see the class description).
  enum Convention
  {
    Radiological = 0,
    Neurological = 1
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

  /// The slab / outline overlay of lead `lead` in viewport Axial, Sagittal or Coronal.
  vtkDBSLeadSliceOverlay* GetSliceOverlay(int lead, int viewport);

  ///@{
  /// The point (world mm) the slices pass through and the 3D views look at.
  void SetFocus(double x, double y, double z);
  void SetFocus(const double p[3]) { this->SetFocus(p[0], p[1], p[2]); }
  vtkGetVector3Macro(Focus, double);
  ///@}

  ///@{
  /// Zoom of the slice views about the focus: 1 shows the whole head.
  void SetSliceZoom(double zoom);
  vtkGetMacro(SliceZoom, double);
  ///@}

  ///@{
  /// Display convention (Radiological, the default, or Neurological).
  void SetDisplayConvention(int convention);
  vtkGetMacro(DisplayConvention, int);
  void SetDisplayConventionToRadiological() { this->SetDisplayConvention(Radiological); }
  void SetDisplayConventionToNeurological() { this->SetDisplayConvention(Neurological); }
  ///@}

  ///@{
  /// Slab thickness (mm) of the leads drawn in the slice views.
  vtkSetClampMacro(SlabThickness, double, 0.01, 100.0);
  vtkGetMacro(SlabThickness, double);
  ///@}

  ///@{
  /// Automatic grey window: percentiles (0-100) of the tissue voxels, and
  /// the background threshold f: min + f (P99.5 - min).
  void SetWindowPercentiles(double low, double high);
  vtkGetVector2Macro(WindowPercentiles, double);
  void SetBackgroundFraction(double fraction);
  vtkGetMacro(BackgroundFraction, double);
  ///@}

  ///@{
  /// Fixed grey window of the slices (image values); high <= low: automatic.
  void SetSliceWindow(double low, double high);
  /// The window in use (after a Render): low, high.
  void GetSliceWindow(double window[2]);
  ///@}

  /// Transfer functions of the 3D scene (a ramp over the scalar range if none).
  void SetVolumeProperty(vtkVolumeProperty* property);

  ///@{
  /// The volume of the 3D scene viewport, in place of the MRI through
  /// vtkGPUVolumeRayCastMapper: e.g. a vtkDBSMultiVolumeMapper volume fusing
  /// MRI, CT and fields (its rays stop at the leads). nullptr: the MRI.
  void SetSceneVolume(vtkVolume* volume);
  vtkVolume* GetSceneVolume();
  ///@}

  ///@{
  /// The host's render window (nullptr: the view's own, made on demand).
  void SetRenderWindow(vtkRenderWindow* window);
  vtkRenderWindow* GetRenderWindow();
  /// The part of the window the four viewports share (window fractions).
  void SetViewportRectangle(double xmin, double ymin, double xmax, double ymax);
  vtkGetVector4Macro(ViewportRectangle, double);
  /// A host renderer for `viewport` (its own viewport is kept); nullptr
  /// gives the view's own back.
  void SetRenderer(int viewport, vtkRenderer* renderer);
  vtkRenderer* GetRenderer(int viewport);
  ///@}

  ///@{
  /// Size in pixels and offscreen rendering of the view's own window (a
  /// host's window is left as the host made it).
  void SetSize(int width, int height);
  vtkSetMacro(OffScreen, bool);
  vtkGetMacro(OffScreen, bool);
  ///@}

  ///@{
  /// The slice planes and the 3D camera.
  vtkPlane* GetAxialPlane();
  vtkPlane* GetSagittalPlane();
  vtkPlane* GetCoronalPlane();
  vtkCamera* GetSceneCamera();
  ///@}

  ///@{
  /// What the annotations show now (after a Render): the letters on an edge
  /// (0 left, 1 right, 2 top, 3 bottom) of a slice viewport, its scale bar
  /// length (mm), the legend text.
  std::string GetOrientationLetters(int viewport, int edge);
  double GetScaleBarLength(int viewport);
  std::string GetLegendText();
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

  bool Build();
  void ClearProps();
  void AddProp(int viewport, vtkProp* prop);
  void LayoutViewports();
  void PlaceCameras();
  void ComputeSliceWindow();
  void UpdateLegend();
  void UpdateMarker();
  vtkSmartPointer<vtkImageSlice> MakeSlice(vtkPlane* plane);
  vtkSmartPointer<vtkVolume> MakeVolume();
  void UpdateSceneClipping();
  static void ClipWidgetMoved(vtkObject* caller, unsigned long event, void* self, void* data);
  static void SceneStarted(vtkObject* caller, unsigned long event, void* self, void* data);

  vtkSmartPointer<vtkImageData> Image;
  vtkSmartPointer<vtkImageData> Plain; // axis-aligned copy for the mappers
  double Focus[3] = { 0.0, 0.0, 0.0 };
  double SliceZoom = 1.0;
  int DisplayConvention = Radiological;
  double SlabThickness = 2.0;
  double WindowPercentiles[2] = { 1.0, 99.0 };
  double BackgroundFraction = 0.1;
  double SliceLow = 0.0;
  double SliceHigh = -1.0; // high < low: automatic
  double GreyWindow[2] = { 0.0, 1.0 }; // in use
  bool OffScreen = true;
  bool Built = false;
  double ViewportRectangle[4] = { 0.0, 0.0, 1.0, 1.0 };
  vtkSmartPointer<vtkVolumeProperty> VolumeProperty;
  vtkSmartPointer<vtkVolume> SceneVolume;
  vtkSmartPointer<vtkVolume> SceneProp; // the volume drawn in the 3D scene viewport
  vtkNew<vtkPlane> ClipPlane;           // moved by the clip widget
  bool ClipPlaneWidgetEnabled = false;
  vtkSmartPointer<vtkImplicitPlaneWidget2> ClipWidget;
  vtkSmartPointer<vtkRenderWindow> Window;
  bool HostWindow = false;
  vtkSmartPointer<vtkRenderer> Renderers[4];
  bool HostRenderer[4] = { false, false, false, false };
  vtkNew<vtkRenderer> Marker; // R/A/S axes in a corner of the 3D scene
  vtkSmartPointer<vtkTextActor> Legend;
  unsigned long SceneTag = 0;
  vtkNew<vtkPlane> AxialPlane;
  vtkNew<vtkPlane> SagittalPlane;
  vtkNew<vtkPlane> CoronalPlane;
  vtkNew<vtkPlane> CutPlane;
  std::vector<vtkSmartPointer<vtkDBSLead>> Leads;
  std::vector<vtkSmartPointer<vtkDBSLeadActor>> LeadActors;
  std::vector<vtkSmartPointer<vtkDBSLeadSliceOverlay>> Overlays; // 3 per lead
  std::vector<vtkSmartPointer<vtkProp>> Props[4]; // what Build added to each renderer
  vtkSmartPointer<vtkRenderWindowInteractor> Interactor;
  std::vector<vtkSmartPointer<vtkDBSLeadWidget>> Widgets; // 4 per lead: axial, sagittal, coronal, scene
  vtkSmartPointer<vtkDBSLeadToggleButtons> Buttons;
  std::unique_ptr<dbs::SliceAnnotation> Annotations[3]; // after the renderers: detached first
};

#endif
