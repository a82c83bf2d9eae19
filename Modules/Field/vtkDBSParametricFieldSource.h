// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSParametricFieldSource
 * @brief   Pre-modelled (parametric) fields around the active contacts of
 *          leads, sampled on a given image grid: quick previews and the
 *          renderer's field overlay, no PDE solved.
 *
 * For every contact whose state is not Off, its centre c (mid-length on the
 * axis for a ring; on the lead surface at mid-arc for a segment) and the
 * lead axis a. Profiles (value at voxel centre x, minimum or sum over the
 * active contacts):
 * - Distance: |x - c| in mm (minimum over contacts): the reference's field.
 * - Ellipsoid: 1 inside t^2/AxialRadius^2 + rho^2/RadialRadius^2 <= 1
 *   (t along a, rho across it), else 0; a sphere when both radii agree.
 * - PointSource: |E| (V/mm) of the superposed point sources: a contact at
 *   voltage U acts as a sphere of radius r0 = lead radius in an infinite
 *   homogeneous medium, V = U r0 / r, E = U r0 (x - c)/r^3; a contact at
 *   current I (mA) as I / (4 pi sigma r^2) with sigma = Conductivity (S/m).
 *   Inside r0 the field is clamped to its value at r0.
 * Input: the reference image (its grid is the output's); output float.
 *
 * @warning PointSource ignores the lead body, the insulation and tissue
 * inhomogeneity: within a few mm of the contact it is a rough estimate
 * (use vtkDBSFieldSolver).
 */
#ifndef vtkDBSParametricFieldSource_h
#define vtkDBSParametricFieldSource_h

#include "vtkDBSFieldModule.h" // For export macro
#include "vtkImageAlgorithm.h"

#include <vector> // For the leads

class vtkDBSLead;

class VTKDBSFIELD_EXPORT vtkDBSParametricFieldSource : public vtkImageAlgorithm
{
public:
  static vtkDBSParametricFieldSource* New();
  vtkTypeMacro(vtkDBSParametricFieldSource, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Profile
  {
    Distance = 0,
    Ellipsoid = 1,
    PointSource = 2
  };

  ///@{
  /// The leads (kept by reference).
  void AddLead(vtkDBSLead* lead);
  void RemoveAllLeads();
  int GetNumberOfLeads() const { return static_cast<int>(this->Leads.size()); }
  ///@}

  ///@{
  vtkSetClampMacro(Profile, int, Distance, PointSource);
  vtkGetMacro(Profile, int);
  ///@}

  ///@{
  /// Ellipsoid semi-axes along and across the lead, mm.
  vtkSetClampMacro(AxialRadius, double, 1e-3, 1e3);
  vtkGetMacro(AxialRadius, double);
  vtkSetClampMacro(RadialRadius, double, 1e-3, 1e3);
  vtkGetMacro(RadialRadius, double);
  ///@}

  ///@{
  /// Tissue conductivity for current-controlled contacts, S/m (default 0.2).
  vtkSetClampMacro(Conductivity, double, 1e-6, 1e6);
  vtkGetMacro(Conductivity, double);
  ///@}

  /// Number of active contacts found at the last Update.
  int GetNumberOfActiveContacts() const { return this->ActiveContacts; }

  vtkMTimeType GetMTime() override;

protected:
  vtkDBSParametricFieldSource();
  ~vtkDBSParametricFieldSource() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSParametricFieldSource(const vtkDBSParametricFieldSource&) = delete;
  void operator=(const vtkDBSParametricFieldSource&) = delete;

  std::vector<vtkDBSLead*> Leads;
  int Profile = Distance;
  double AxialRadius = 3.0;
  double RadialRadius = 2.0;
  double Conductivity = 0.2;
  int ActiveContacts = 0;
};

#endif
