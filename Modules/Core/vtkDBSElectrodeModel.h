// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSElectrodeModel
 * @brief   One entry of the electrode catalogue: a lead model's geometry in mm.
 *
 * The catalogue is a folder of JSON files, one per model (schema in
 * Resources/Electrodes/README.md). Load(name) finds the file whose "name" is
 * `name`; when none matches, the error lists the known names. The folder is
 * SetCatalogueDirectory(), else the Electrodes folder of the resources that
 * vtkDBSResources finds ($DBSPLAN_RESOURCE_DIR, else the Resources installed
 * beside the library).
 *
 * Geometry is one-dimensional along the lead axis, measured from the distal
 * end of the tip (s = 0) towards the entry: contact k covers
 * [GetContactStart(k), GetContactEnd(k)]. A segment additionally covers the
 * arc [GetContactAngleStart(k), + GetContactAngleExtent(k)] degrees about the
 * axis (see vtkDBSLead for the reference direction); a ring covers 360
 * degrees. A contact starting at 0 is an active tip and covers the
 * hemispherical cap as well.
 *
 * Loading checks the catalogue rules (the same rules as dbsplan.catalogue):
 * positive diameter, a hemispherical tip, contacts that do not overlap along
 * the axis or in angle, ring contacts off the cap (start 0 or >= radius), and
 * exactly SegmentsPerRing segments on every segmented interval.
 *
 * @warning Only hemispherical tips are modelled; the catalogue's figures are
 * nominal manufacturer dimensions (no tolerances).
 */

#ifndef vtkDBSElectrodeModel_h
#define vtkDBSElectrodeModel_h

#include "vtkDBSCoreModule.h" // For export macro
#include "vtkObject.h"

#include <string> // For std::string
#include <vector> // For std::vector

class vtkStringArray;

class VTKDBSCORE_EXPORT vtkDBSElectrodeModel : public vtkObject
{
public:
  static vtkDBSElectrodeModel* New();
  vtkTypeMacro(vtkDBSElectrodeModel, vtkObject);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The catalogue folder searched by Load(). An empty string restores the
  /// default (vtkDBSResources::GetPath("Electrodes")).
  static void SetCatalogueDirectory(const std::string& directory);
  static std::string GetCatalogueDirectory();
  ///@}

  /// Fills `names` with the model names of every catalogue file (sorted).
  static void GetKnownModelNames(vtkStringArray* names);

  /// Loads the model called `name` from the catalogue. On failure (unknown
  /// name, unreadable or invalid file) reports an error and returns false;
  /// the error for an unknown name lists the known names.
  bool Load(const std::string& name);

  /// Loads one catalogue file.
  bool LoadFile(const std::string& path);

  /// Loads a model from JSON text; `origin` names it in error messages.
  bool LoadFromString(const std::string& text, const std::string& origin);

  /// The message of the last failed load ("" after a successful one).
  const char* GetErrorMessage() const { return this->ErrorMessage.c_str(); }

  /// Whether a model has been loaded successfully.
  bool IsLoaded() const { return this->Loaded; }

  ///@{
  /// Model identity and the cited source of its figures.
  const char* GetName() const { return this->Name.c_str(); }
  const char* GetManufacturer() const { return this->Manufacturer.c_str(); }
  const char* GetSource() const { return this->Source.c_str(); }
  ///@}

  ///@{
  /// Lead diameter and radius (mm), tip shape and tip length (mm).
  double GetDiameter() const { return this->Diameter; }
  double GetRadius() const { return 0.5 * this->Diameter; }
  const char* GetTipShape() const { return this->TipShape.c_str(); }
  double GetTipLength() const { return this->TipLength; }
  ///@}

  /// 1 for ring-only leads, 3 for the directional leads of the catalogue.
  int GetSegmentsPerRing() const { return this->SegmentsPerRing; }

  /// Number of contacts (valid indices 0 .. n-1).
  int GetNumberOfContacts() const { return static_cast<int>(this->Contacts.size()); }

  ///@{
  /// Contact k: catalogue name, axial interval (mm from the tip end), arc
  /// (degrees; a ring returns 0 and 360). Out-of-range k reports an error and
  /// returns "" / NaN.
  const char* GetContactName(int k);
  double GetContactStart(int k);
  double GetContactEnd(int k);
  double GetContactLength(int k);
  double GetContactAngleStart(int k);
  double GetContactAngleExtent(int k);
  bool IsContactSegment(int k);
  ///@}

  /// Distance from the tip end to the proximal edge of the last contact (mm).
  double GetActiveLength() const;

  /// The contact at axial position s (mm) and angle (degrees) on the lead
  /// surface, or -1 for insulation. Intervals are closed.
  int FindContact(double s, double angleDegrees) const;

  /// Whether contact k's arc holds `angleDegrees` (any value, taken mod 360).
  bool ContactHoldsAngle(int k, double angleDegrees) const;

#ifndef __VTK_WRAP__
  /// Every contact boundary along the axis, sorted, without duplicates.
  std::vector<double> GetAxialBreaks() const;
  /// Every segment edge angle in [0, 360), sorted, without duplicates.
  std::vector<double> GetAngularBreaks() const;
#endif

protected:
  vtkDBSElectrodeModel();
  ~vtkDBSElectrodeModel() override;

private:
  vtkDBSElectrodeModel(const vtkDBSElectrodeModel&) = delete;
  void operator=(const vtkDBSElectrodeModel&) = delete;

  struct Contact
  {
    std::string Name;
    double Start = 0.0;
    double Length = 0.0;
    bool Segment = false;
    double AngleStart = 0.0;
    double AngleExtent = 360.0;
  };
  bool CheckIndex(int k, const char* what);
  bool CheckRules(const std::string& origin);
  bool ReportError(const std::string& message);

  bool Loaded = false;
  std::string ErrorMessage;
  std::string Name;
  std::string Manufacturer;
  std::string Source;
  std::string TipShape;
  double Diameter = 0.0;
  double TipLength = 0.0;
  int SegmentsPerRing = 1;
  std::vector<Contact> Contacts;
};

#endif
