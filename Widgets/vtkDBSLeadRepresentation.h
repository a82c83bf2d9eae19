// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLeadRepresentation
 * @brief   Representation of vtkDBSLeadWidget: a target handle, an entry
 *          handle and the line between them, tied to a vtkDBSLead.
 *
 * A vtkLineRepresentation whose Point1 is the lead's Target and Point2 its
 * Entry. ApplyToLead() (called by the widget on every interaction step)
 * writes the handle positions into the lead, so everything reading the lead
 * through the pipeline (vtkDBSLeadSource, vtkDBSLeadActor,
 * vtkDBSLeadSliceOverlay, vtkDBSLeadVoxelizer) updates on the next render.
 *
 * In a slice view, SetConstraintPlane() keeps both handles on the slice
 * plane: a moved handle is projected onto it (orthogonally) before it is
 * written into the lead (ConstraintMode KeepOnPlane, the default). With
 * ConstraintMode MoveParallel only the motion is constrained: a dragged
 * handle moves parallel to the plane (its displacement projected), the other
 * handle stays where it is, so an oblique lead keeps its depth when it is
 * dragged in an axial slice (the planner's mode). A move that would bring the entry closer to the
 * target than the model's active length is refused: the handles go back to
 * the lead's current points and a warning names the lead.
 *
 * The representation observes its lead: when anything else moves the lead
 * (another view's widget, a script), the handles follow.
 */

#ifndef vtkDBSLeadRepresentation_h
#define vtkDBSLeadRepresentation_h

#include "vtkDBSWidgetsModule.h" // For export macro
#include "vtkLineRepresentation.h"

class vtkCallbackCommand;
class vtkDBSLead;
class vtkPlane;

class VTKDBSWIDGETS_EXPORT vtkDBSLeadRepresentation : public vtkLineRepresentation
{
public:
  static vtkDBSLeadRepresentation* New();
  vtkTypeMacro(vtkDBSLeadRepresentation, vtkLineRepresentation);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The lead moved by the handles (the handles are placed on it).
  void SetLead(vtkDBSLead* lead);
  vtkGetObjectMacro(Lead, vtkDBSLead);
  ///@}

  ///@{
  /// Plane the handles stay on (none: free 3D movement).
  void SetConstraintPlane(vtkPlane* plane);
  vtkGetObjectMacro(ConstraintPlane, vtkPlane);
  ///@}

  /// How the constraint plane acts (see the class description).
  enum ConstraintModes
  {
    KeepOnPlane = 0,
    MoveParallel = 1
  };

  ///@{
  /// KeepOnPlane (default) or MoveParallel; other values are an error and
  /// are not stored.
  void SetConstraintMode(int mode);
  vtkGetMacro(ConstraintMode, int);
  void SetConstraintModeToKeepOnPlane() { this->SetConstraintMode(KeepOnPlane); }
  void SetConstraintModeToMoveParallel() { this->SetConstraintMode(MoveParallel); }
  ///@}

  /// Puts the handles on the lead's target and entry.
  void PlaceOnLead();

  /// Writes the handles into the lead (projected onto the constraint plane).
  void ApplyToLead();

protected:
  vtkDBSLeadRepresentation();
  ~vtkDBSLeadRepresentation() override;

private:
  vtkDBSLeadRepresentation(const vtkDBSLeadRepresentation&) = delete;
  void operator=(const vtkDBSLeadRepresentation&) = delete;

  static void OnLeadModified(vtkObject*, unsigned long, void* self, void*);

  vtkDBSLead* Lead = nullptr;
  vtkPlane* ConstraintPlane = nullptr;
  int ConstraintMode = KeepOnPlane;
  vtkCallbackCommand* LeadObserver = nullptr;
  unsigned long LeadObserverTag = 0;
  bool Applying = false;
};

#endif
