// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSLead
 * @brief   One implanted lead: electrode model, target and entry in world mm,
 *          rotation about its axis and the state of every contact.
 *
 * The lead lies on the segment from Target (the distal end of the tip) to
 * Entry. Its frame, used by vtkDBSLeadSource and vtkDBSLeadVoxelizer:
 *  - axis a = (Entry - Target) / |Entry - Target|; the axial coordinate of a
 *    point p is s = (p - Target) . a (mm from the tip end, as in the catalogue);
 *  - reference direction e1: the world anterior direction (+y) projected onto
 *    the plane normal to a (for a lead within 0.06 degrees of the y axis, +z
 *    projected instead), then turned by Rotation degrees about a;
 *  - e2 = a x e1, and the angle of p about the axis is
 *    atan2((p - Target) . e2, (p - Target) . e1) in degrees, counter-clockwise
 *    seen from the entry. Catalogue segment arcs are measured in this angle.
 *
 * Each contact is Off, Cathode or Anode with an amplitude in V or mA (the
 * limits of the case-file schema: |V| <= 25, |mA| <= 25.5; an Off contact has
 * amplitude 0). Validate() reports, naming the lead and the value: no or
 * unloaded model, NaN or infinite coordinates, Entry equal to Target, and a
 * lead shorter than the model's active length. SetContact() reports a contact
 * index out of range.
 *
 * Any setter calls Modified(), so every algorithm that reads the lead
 * (vtkDBSLeadSource, vtkDBSLeadVoxelizer) re-executes on the next update.
 *
 * @warning The reference direction jumps where the axis crosses the y axis;
 * a lead implanted along the anterior-posterior axis uses +z instead.
 */

#ifndef vtkDBSLead_h
#define vtkDBSLead_h

#include "vtkDBSCoreModule.h" // For export macro
#include "vtkObject.h"
#include "vtkSmartPointer.h" // For the model

#include <string> // For std::string
#include <vector> // For std::vector

#include "vtkDBSElectrodeModel.h" // For the model member

class VTKDBSCORE_EXPORT vtkDBSLead : public vtkObject
{
public:
  static vtkDBSLead* New();
  vtkTypeMacro(vtkDBSLead, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Contact states.
  enum ContactState
  {
    Off = 0,
    Cathode = 1,
    Anode = 2
  };

  /// Amplitude units.
  enum AmplitudeUnit
  {
    Volt = 0,
    MilliAmpere = 1
  };

  ///@{
  /// The lead's name (used in every message about it; nullptr is stored as "").
  void SetName(const char* name);
  const char* GetName() const { return this->Name.c_str(); }
  ///@}

  ///@{
  /// The electrode model. Setting one resets every contact to Off.
  void SetModel(vtkDBSElectrodeModel* model);
  vtkDBSElectrodeModel* GetModel() { return this->Model; }
  ///@}

  /// Loads `name` from the catalogue and makes it the model (false and an
  /// error listing the known models when the name is unknown).
  bool SetModelName(const std::string& name);

  ///@{
  /// Target (distal end of the tip) and entry point, world mm.
  vtkSetVector3Macro(Target, double);
  vtkGetVector3Macro(Target, double);
  vtkSetVector3Macro(Entry, double);
  vtkGetVector3Macro(Entry, double);
  ///@}

  ///@{
  /// Rotation of the lead about its axis, degrees (turns the segments).
  vtkSetClampMacro(Rotation, double, -360.0, 360.0);
  vtkGetMacro(Rotation, double);
  ///@}

  /// Sets contact k's state and amplitude (ignored and forced to 0 for Off).
  /// Reports an error naming the lead and returns false for an index out of
  /// range, an unknown state or unit, or an amplitude beyond the unit's limit.
  bool SetContact(int k, int state, double amplitude, int unit);

  ///@{
  /// Contact k's state, amplitude and unit (Off / 0 / Volt when out of range).
  int GetContactState(int k) const;
  double GetContactAmplitude(int k) const;
  int GetContactUnit(int k) const;
  ///@}

  /// Number of contacts of the model (0 without a model).
  int GetNumberOfContacts() const;

  /// Checks the lead (see the class description); reports the first problem
  /// as an error naming the lead and the value and returns false.
  bool Validate();

  /// The message of the last failed Validate() ("" after a successful one).
  const char* GetValidationMessage() const { return this->ValidationMessage.c_str(); }

  ///@{
  /// The lead frame (valid when Validate() succeeds): unit axis from target to
  /// entry, length |Entry - Target| (mm), and the unit directions e1, e2.
  void GetAxis(double axis[3]) const;
  double GetLength() const;
  void GetReferenceDirection(double e1[3]) const;
  void GetSecondDirection(double e2[3]) const;
  ///@}

  /// World point -> (s, radial distance, angle in degrees) in the lead frame.
  void WorldToLead(const double point[3], double lead[3]) const;

  /// (s, radial distance, angle in degrees) -> world point.
  void LeadToWorld(const double lead[3], double point[3]) const;

protected:
  vtkDBSLead();
  ~vtkDBSLead() override;

private:
  vtkDBSLead(const vtkDBSLead&) = delete;
  void operator=(const vtkDBSLead&) = delete;

  struct ContactSetting
  {
    int State = Off;
    double Amplitude = 0.0;
    int Unit = Volt;
  };

  std::string Name = "lead";
  vtkSmartPointer<vtkDBSElectrodeModel> Model;
  double Target[3] = { 0.0, 0.0, 0.0 };
  double Entry[3] = { 0.0, 0.0, 1.0 };
  double Rotation = 0.0;
  std::vector<ContactSetting> Contacts;
  std::string ValidationMessage;
};

#endif
