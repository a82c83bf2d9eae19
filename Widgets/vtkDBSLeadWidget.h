// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadWidget
 * @brief   Drag a lead's target and entry handles, in 3D or within a slice.
 *
 * A vtkLineWidget2 with a vtkDBSLeadRepresentation: press the left button on
 * the target or entry handle and drag to move it (on the line: move the whole
 * lead). Every interaction step writes the handles into the vtkDBSLead
 * (vtkDBSLeadRepresentation::ApplyToLead), so the lead mesh, its actors, the
 * slice slabs and any voxelization re-execute through the pipeline. For a
 * slice view give the slice plane to SetConstraintPlane(): the handles then
 * stay on it.
 */

#ifndef vtkDBSLeadWidget_h
#define vtkDBSLeadWidget_h

#include "vtkDBSWidgetsModule.h" // For export macro
#include "vtkLineWidget2.h"

class vtkCallbackCommand;
class vtkDBSLead;
class vtkDBSLeadRepresentation;
class vtkPlane;

class VTKDBSWIDGETS_EXPORT vtkDBSLeadWidget : public vtkLineWidget2
{
public:
  static vtkDBSLeadWidget* New();
  vtkTypeMacro(vtkDBSLeadWidget, vtkLineWidget2);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Creates a vtkDBSLeadRepresentation when none is set.
  void CreateDefaultRepresentation() override;

  /// The representation as a vtkDBSLeadRepresentation.
  vtkDBSLeadRepresentation* GetLeadRepresentation();

  ///@{
  /// Conveniences forwarded to the representation.
  void SetLead(vtkDBSLead* lead);
  void SetConstraintPlane(vtkPlane* plane);
  ///@}

protected:
  vtkDBSLeadWidget();
  ~vtkDBSLeadWidget() override;

private:
  vtkDBSLeadWidget(const vtkDBSLeadWidget&) = delete;
  void operator=(const vtkDBSLeadWidget&) = delete;

  static void OnInteraction(vtkObject*, unsigned long, void* self, void*);
  vtkCallbackCommand* InteractionCallback;
};

#endif
