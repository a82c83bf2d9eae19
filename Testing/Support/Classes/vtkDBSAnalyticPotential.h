// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSAnalyticPotential
 * @brief   Closed-form potentials of div(sigma grad V) = 0 for verifying the
 *          field solver: concentric spheres, coaxial cylinders and a
 *          two-layer sphere with a conductivity jump.
 *
 * An implicit function (EvaluateFunction = V in volts, EvaluateGradient =
 * grad V in V/mm, coordinates in mm), so it can serve as the solver's
 * Dirichlet data on the outer boundary (vtkDBSFieldSolver::
 * SetBoundaryPotentialFunction) and as the exact solution in its error norms
 * (vtkDBSFieldSolver::ComputeErrorNorms).
 *
 * - ConcentricSpheres (inner radius a at V0, outer R at 0, homogeneous):
 *   V(r) = V0 (1/r - 1/R) / (1/a - 1/R), r = |x - Centre|.
 * - CoaxialCylinders (axis through Centre along Axis):
 *   V(rho) = V0 ln(R/rho) / ln(R/a), rho = distance to the axis.
 * - TwoLayerSphere (sigma1 on a < r < b, sigma2 on b < r < R): on each layer
 *   V = A_k + B_k / r; continuity of V and of the normal current
 *   sigma1 B1 = sigma2 B2 at r = b, V(a) = V0, V(R) = 0 give
 *   B1 = V0 / ((1/a - 1/b) + (sigma1/sigma2)(1/b - 1/R)).
 * These are harmonic everywhere except at the centre (axis), so on any
 * domain that avoids it they are exact solutions with Dirichlet data
 * V|boundary (method of exact solutions).
 *
 * GetTotalCurrent() is the current through any sphere (per mm of length for
 * the cylinders) in amperes for conductivities in S/m and lengths in mm:
 * I = 4 pi sigma1 B1 1e-3 (spheres), I/L = 2 pi sigma V0 / ln(R/a) 1e-3 (cylinders).
 *
 * @warning EvaluateFunction is singular at the centre (axis); it returns the
 * value at distance 1e-12 mm there.
 */
#ifndef vtkDBSAnalyticPotential_h
#define vtkDBSAnalyticPotential_h

#include "vtkDBSTestingSupportModule.h" // For export macro
#include "vtkImplicitFunction.h"

class VTKDBSTESTINGSUPPORT_EXPORT vtkDBSAnalyticPotential : public vtkImplicitFunction
{
public:
  static vtkDBSAnalyticPotential* New();
  vtkTypeMacro(vtkDBSAnalyticPotential, vtkImplicitFunction);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum Kind
  {
    ConcentricSpheres = 0,
    CoaxialCylinders = 1,
    TwoLayerSphere = 2
  };

  ///@{
  /// Which closed form.
  vtkSetClampMacro(Kind, int, ConcentricSpheres, TwoLayerSphere);
  vtkGetMacro(Kind, int);
  ///@}

  ///@{
  /// Centre (a point of the axis for the cylinders), mm.
  vtkSetVector3Macro(Centre, double);
  vtkGetVector3Macro(Centre, double);
  ///@}

  ///@{
  /// Axis direction of the cylinders (normalised on use).
  vtkSetVector3Macro(Axis, double);
  vtkGetVector3Macro(Axis, double);
  ///@}

  ///@{
  /// Inner radius a, interface radius b (two-layer only), outer radius R, mm.
  vtkSetClampMacro(InnerRadius, double, 1e-9, 1e9);
  vtkGetMacro(InnerRadius, double);
  vtkSetClampMacro(InterfaceRadius, double, 1e-9, 1e9);
  vtkGetMacro(InterfaceRadius, double);
  vtkSetClampMacro(OuterRadius, double, 1e-9, 1e9);
  vtkGetMacro(OuterRadius, double);
  ///@}

  ///@{
  /// Potential of the inner electrode V0 (volts); the outer one is at 0.
  vtkSetClampMacro(InnerPotential, double, -1e9, 1e9);
  vtkGetMacro(InnerPotential, double);
  ///@}

  ///@{
  /// Conductivities (S/m) of the inner and outer layer; the homogeneous
  /// kinds use InnerConductivity for GetTotalCurrent.
  vtkSetClampMacro(InnerConductivity, double, 1e-300, 1e300);
  vtkGetMacro(InnerConductivity, double);
  vtkSetClampMacro(OuterConductivity, double, 1e-300, 1e300);
  vtkGetMacro(OuterConductivity, double);
  ///@}

  /// Conductivity (S/m) at point x (the layer holding it).
  double GetConductivityAt(const double x[3]);

  /// Current (A) leaving the inner electrode; per mm of length for cylinders.
  double GetTotalCurrent();

  using vtkImplicitFunction::EvaluateFunction;
  double EvaluateFunction(double x[3]) override;
  void EvaluateGradient(double x[3], double g[3]) override;

protected:
  vtkDBSAnalyticPotential() = default;
  ~vtkDBSAnalyticPotential() override = default;

private:
  vtkDBSAnalyticPotential(const vtkDBSAnalyticPotential&) = delete;
  void operator=(const vtkDBSAnalyticPotential&) = delete;

  /// Coefficients of V = A + B f(r) on the layer holding radius r.
  void Coefficients(double r, double& a, double& b) const;
  /// Distance to the centre (axis) and the unit direction away from it.
  double Distance(const double x[3], double direction[3]) const;

  int Kind = ConcentricSpheres;
  double Centre[3] = { 0.0, 0.0, 0.0 };
  double Axis[3] = { 0.0, 0.0, 1.0 };
  double InnerRadius = 1.0;
  double InterfaceRadius = 2.0;
  double OuterRadius = 4.0;
  double InnerPotential = 1.0;
  double InnerConductivity = 0.2;
  double OuterConductivity = 0.2;
};

#endif
