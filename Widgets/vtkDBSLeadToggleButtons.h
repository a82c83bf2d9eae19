// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadToggleButtons
 * @brief   A column of vtkButtonWidget toggles, one per lead, that show and
 *          hide the leads (as the reference application's ButtonOverlay did).
 *
 * Each button is a vtkTexturedButtonRepresentation2D with two states:
 * 0 = lead shown (a square in the lead's cathode colour with a light rim),
 * 1 = lead hidden (a dark square). Pressing a button flips its state and sets
 * the lead actor's visibility; slice overlays follow the actor
 * (vtkDBSLeadSliceOverlay), so the lead disappears from every view.
 * Buttons are ButtonSize pixels wide, stacked from the lower left corner of
 * the renderer's viewport, 6 pixels apart.
 */

#ifndef vtkDBSLeadToggleButtons_h
#define vtkDBSLeadToggleButtons_h

#include "vtkDBSWidgetsModule.h" // For export macro
#include "vtkObject.h"
#include "vtkSmartPointer.h" // For members

#include <vector> // For the buttons

class vtkButtonWidget;
class vtkCallbackCommand;
class vtkDBSLeadActor;
class vtkRenderWindowInteractor;
class vtkRenderer;

class VTKDBSWIDGETS_EXPORT vtkDBSLeadToggleButtons : public vtkObject
{
public:
  static vtkDBSLeadToggleButtons* New();
  vtkTypeMacro(vtkDBSLeadToggleButtons, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The interactor the buttons listen to and the renderer they sit in.
  void SetInteractor(vtkRenderWindowInteractor* interactor);
  void SetRenderer(vtkRenderer* renderer);
  ///@}

  ///@{
  /// Button size in pixels.
  vtkSetClampMacro(ButtonSize, int, 8, 256);
  vtkGetMacro(ButtonSize, int);
  ///@}

  /// Adds a button for `lead`; returns its index.
  int AddLead(vtkDBSLeadActor* lead);
  int GetNumberOfButtons() const { return static_cast<int>(this->Buttons.size()); }
  vtkButtonWidget* GetButton(int index);

  /// Places the buttons (after the window has its size) and enables them.
  void On();
  void Off();

  /// Display coordinates (pixels) of button `index`'s centre.
  void GetButtonCenter(int index, double center[2]);

  /// Shows or hides lead `index`, keeping its button's state in step.
  void SetLeadVisible(int index, bool visible);

protected:
  vtkDBSLeadToggleButtons();
  ~vtkDBSLeadToggleButtons() override;

private:
  vtkDBSLeadToggleButtons(const vtkDBSLeadToggleButtons&) = delete;
  void operator=(const vtkDBSLeadToggleButtons&) = delete;

  static void OnStateChanged(vtkObject* caller, unsigned long, void* self, void*);
  void Place();

  vtkSmartPointer<vtkRenderWindowInteractor> Interactor;
  vtkSmartPointer<vtkRenderer> Renderer;
  int ButtonSize = 24;
  std::vector<vtkSmartPointer<vtkButtonWidget>> Buttons;
  std::vector<vtkSmartPointer<vtkDBSLeadActor>> Leads;
  vtkSmartPointer<vtkCallbackCommand> Callback;
};

#endif
