// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSTrajectoryView
 * @brief   The views a surgeon checks a trajectory in: the probe's-eye view
 *          and two in-line views of one lead, embeddable in a host's window.
 *
 * Three slice views of the MRI side by side (left to right):
 *  - the probe's-eye view: the slice perpendicular to the selected lead at
 *    Depth mm from its target towards its entry (0: the tip's end; negative:
 *    beyond the target), seen down the lead from the entry, anterior up
 *    (superior when the lead runs along A-P); FieldOfView mm wide;
 *  - in-line 1: the plane through the lead axis that holds the A-P
 *    direction (a sagittal-like plane), seen from the patient's left (as
 *    Slicer's sagittal view), entry up;
 *  - in-line 2: the plane through the lead axis perpendicular to in-line 1
 *    (a coronal-like plane), seen from the front in the Radiological
 *    convention (patient right on screen left) or from behind in the
 *    Neurological one, entry up.
 * The in-line views hold the whole trajectory, from 10 mm beyond the target
 * to 10 mm beyond the entry. Each is a vtkImageSlice with a
 * vtkImageResliceMapper whose slice plane (a vtkPlane) passes through the
 * lead; every lead is drawn clipped to a slab around each plane and
 * outlined (vtkDBSLeadSliceOverlay), and a cyan tick across the in-line
 * views marks the probe's-eye depth. Every view carries orientation letters
 * (two letters on an oblique edge), a scale bar in mm and a caption; the
 * grey window is the tissue's percentiles as in vtkDBSQuadView
 * (dbs::TissueWindow), or SetSliceWindow().
 *
 * Embedding as vtkDBSQuadView: SetRenderWindow() (else an own window, 900
 * x 300, multisampling off, offscreen when OffScreen is on) and
 * SetViewportRectangle(); the views follow the lead when it moves (they are
 * placed again at every Render()).
 */
#ifndef vtkDBSTrajectoryView_h
#define vtkDBSTrajectoryView_h

#include "vtkDBSWidgetsModule.h" // For export macro
#include "vtkNew.h"              // For members
#include "vtkObject.h"
#include "vtkSmartPointer.h" // For members

#include <memory> // For std::unique_ptr
#include <string> // For std::string
#include <vector> // For std::vector

class vtkActor;
class vtkDBSLead;
class vtkDBSLeadActor;
class vtkDBSLeadSliceOverlay;
class vtkImageData;
class vtkImageSlice;
class vtkPlane;
class vtkPoints;
class vtkRenderWindow;
class vtkRenderer;
namespace dbs
{
class SliceAnnotation;
}

class VTKDBSWIDGETS_EXPORT vtkDBSTrajectoryView : public vtkObject
{
public:
  static vtkDBSTrajectoryView* New();
  vtkTypeMacro(vtkDBSTrajectoryView, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Viewports, in GetRenderer() order.
  enum Viewport
  {
    ProbesEye = 0,
    InLine1 = 1,
    InLine2 = 2
  };

  ///@{
  /// The MRI (any orientation; its direction matrix is honoured).
  void SetImage(vtkImageData* image);
  vtkImageData* GetImage();
  ///@}

  /// Adds a lead (drawn in every view); returns its index.
  int AddLead(vtkDBSLead* lead);
  int GetNumberOfLeads() const { return static_cast<int>(this->Leads.size()); }

  ///@{
  /// The lead the views follow (index from AddLead; default 0).
  vtkSetMacro(SelectedLead, int);
  vtkGetMacro(SelectedLead, int);
  ///@}

  ///@{
  /// Depth of the probe's-eye slice: mm from the target towards the entry.
  vtkSetMacro(Depth, double);
  vtkGetMacro(Depth, double);
  ///@}

  ///@{
  /// Width of the probe's-eye view (mm).
  vtkSetClampMacro(FieldOfView, double, 1.0, 500.0);
  vtkGetMacro(FieldOfView, double);
  ///@}

  ///@{
  /// Slab thickness (mm) of the leads drawn in the views.
  vtkSetClampMacro(SlabThickness, double, 0.01, 100.0);
  vtkGetMacro(SlabThickness, double);
  ///@}

  ///@{
  /// Display convention of in-line 2 (vtkDBSQuadView::Radiological = 0,
  /// the default, or Neurological = 1).
  void SetDisplayConvention(int convention);
  vtkGetMacro(DisplayConvention, int);
  ///@}

  ///@{
  /// Fixed grey window (image values); high <= low: the tissue percentiles.
  void SetSliceWindow(double low, double high);
  void GetSliceWindow(double window[2]);
  ///@}

  ///@{
  /// The host's render window (nullptr: the view's own, made on demand) and
  /// the part of it the three views share (window fractions).
  void SetRenderWindow(vtkRenderWindow* window);
  vtkRenderWindow* GetRenderWindow();
  void SetViewportRectangle(double xmin, double ymin, double xmax, double ymax);
  vtkGetVector4Macro(ViewportRectangle, double);
  vtkRenderer* GetRenderer(int viewport);
  ///@}

  ///@{
  /// Size in pixels and offscreen rendering of the view's own window.
  void SetSize(int width, int height);
  vtkSetMacro(OffScreen, bool);
  vtkGetMacro(OffScreen, bool);
  ///@}

  /// The slice plane of a viewport (placed at the last Render()).
  vtkPlane* GetSlicePlane(int viewport);

  /// The letters on an edge (0 left, 1 right, 2 top, 3 bottom) of a viewport.
  std::string GetOrientationLetters(int viewport, int edge);

  /// Places the views on the selected lead and renders.
  void Render();

  /// Places the views on the selected lead (slice planes, cameras, depth
  /// ticks, caption) without rendering: for a host that renders its shared
  /// window itself, once, after a lead moved. Builds the views first when
  /// needed; false (and an error) without an image or a lead to follow.
  bool PlaceViews();

  /// Renders and writes the window as PNG, atomically (false and an error on failure).
  bool WritePNG(const std::string& path);

protected:
  vtkDBSTrajectoryView();
  ~vtkDBSTrajectoryView() override;

private:
  vtkDBSTrajectoryView(const vtkDBSTrajectoryView&) = delete;
  void operator=(const vtkDBSTrajectoryView&) = delete;

  bool Build();
  bool Place();
  void LayoutViewports();

  vtkSmartPointer<vtkImageData> Image;
  vtkSmartPointer<vtkImageData> Plain;
  int SelectedLead = 0;
  double Depth = 0.0;
  double FieldOfView = 40.0;
  double SlabThickness = 2.0;
  int DisplayConvention = 0;
  double SliceLow = 0.0;
  double SliceHigh = -1.0;
  double GreyWindow[2] = { 0.0, 1.0 };
  bool OffScreen = true;
  bool Built = false;
  bool HostWindow = false;
  double ViewportRectangle[4] = { 0.0, 0.0, 1.0, 1.0 };
  vtkSmartPointer<vtkRenderWindow> Window;
  vtkSmartPointer<vtkRenderer> Renderers[3];
  vtkSmartPointer<vtkPlane> Planes[3];
  vtkSmartPointer<vtkImageSlice> Slices[3];
  vtkSmartPointer<vtkActor> DepthTicks[2];
  vtkSmartPointer<vtkPoints> TickPoints[2];
  std::vector<vtkSmartPointer<vtkDBSLead>> Leads;
  std::vector<vtkSmartPointer<vtkDBSLeadActor>> LeadActors;
  std::vector<vtkSmartPointer<vtkDBSLeadSliceOverlay>> Overlays; // 3 per lead
  std::unique_ptr<dbs::SliceAnnotation> Annotations[3];
};

#endif
