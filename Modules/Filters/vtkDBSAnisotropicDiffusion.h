// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSAnisotropicDiffusion
 * @brief   Perona–Malik edge-preserving diffusion, explicit or AOS, in millimetres.
 *
 * Solves du/dt = div(c(|grad u|) grad u) with u(0) = input (Perona & Malik,
 * IEEE PAMI 12(7) 1990, eq. 3; Gerig, Kübler, Kikinis & Jolesz, IEEE TMI 11(2)
 * 1992 for MR volumes), with the conductance
 *
 *   - exponential: c(s) = exp(-(s/K)^2)       (Perona–Malik eq. 12)
 *   - rational:    c(s) = 1 / (1 + (s/K)^2)   (Perona–Malik eq. 13)
 *
 * where s is the intensity difference along a stencil edge divided by the
 * edge length in mm, so K (Conductance) is in intensity units per mm. Time is
 * diffusion time with unit diffusivity: in the linear limit (K very large) the
 * filter is the heat equation, a Gaussian blur of sigma = sqrt(2 t) mm after
 * time t = NumberOfIterations * TimeStep.
 *
 * Discretisation (see Documentation/Preprocessing.md for the derivation).
 * Every stencil edge i-j carries the flux w_ij c_ij (u_j - u_i) with a
 * symmetric c_ij, so the scheme conserves the total intensity (zero-flux
 * boundaries: edges leaving the image are dropped). The weights w (1/mm^2)
 * make sum_j w_ij (u_j - u_i) a second-order Laplacian for any spacing:
 *   - 4 (slice by slice) and 6 (3D): w = 1/h_a^2 on the axis neighbours;
 *   - 8: diagonal weight 1/(6 H^2), H the larger in-plane spacing, and axis
 *        weights 1/h_a^2 - 2/(6 H^2) (the isotropic 9-point stencil for equal
 *        spacing);
 *   - 26: face diagonals 1/(10 H_p^2), body diagonals 1/(30 H^2), axis
 *        weights completing the Laplacian (the isotropic 27-point stencil of
 *        Patra & Karttunen 2006 for equal spacing).
 * All weights are positive for any spacing.
 *
 * Schemes:
 *   - Explicit (forward Euler): u' = u + tau sum_j w_ij c_ij (u_j - u_i).
 *     Since 0 < c <= 1 the update is a convex combination, hence bounded by
 *     the neighbourhood's min and max (discrete maximum principle), when
 *     tau <= tau_max = 1 / sum_j w_ij (GetMaximumStableTimeStep(); e.g. 1/4,
 *     0.3, 1/6 and 30/128 mm^2 for 4, 8, 6 and 26 neighbours at 1 mm).
 *     Error O(tau) in time, O(h^2) in space.
 *   - AOS, additive operator splitting (Weickert, ter Haar Romeny & Viergever,
 *     IEEE TIP 7(3) 1998, eq. 32): u' = (1/m) sum_l (I - m tau A_l(u))^-1 u,
 *     one tridiagonal solve per line along each of the m stencil directions.
 *     Each inverse is non-negative with unit row sums, so the maximum
 *     principle holds for every tau: no step limit. Error O(tau) in time
 *     (semi-implicit + splitting), O(h^2) in space.
 *
 * StabilityPolicy (explicit scheme only): SplitSteps (default) runs each
 * iteration as ceil(TimeStep / tau_max) equal stable sub-steps, so the
 * requested diffusion time is honoured; Error refuses an unstable TimeStep.
 *
 * Input: one component, any scalar type; NaN or infinite voxels are an error
 * that names the first one. Output: float (double for double input), same
 * geometry. Memory: two volumes of the output type besides the input.
 * Neighbourhoods 4 and 8 work within each slice of constant k.
 *
 * Abort: AbortExecute (set by a progress observer) is checked after every
 * sub-step; RequestData then fails with an error that says "aborted" and
 * returns no image.
 */

#ifndef vtkDBSAnisotropicDiffusion_h
#define vtkDBSAnisotropicDiffusion_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class VTKDBSFILTERS_EXPORT vtkDBSAnisotropicDiffusion : public vtkImageAlgorithm
{
public:
  static vtkDBSAnisotropicDiffusion* New();
  vtkTypeMacro(vtkDBSAnisotropicDiffusion, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum ConductanceFunctionType
  {
    Exponential = 0,
    Rational = 1
  };
  enum SchemeType
  {
    Explicit = 0,
    AOS = 1
  };
  enum StabilityPolicyType
  {
    SplitSteps = 0,
    Error = 1
  };

  ///@{
  /// Number of time steps, [0, 100000]. Default 5. A value outside is an
  /// error (the value is kept), never clamped.
  virtual void SetNumberOfIterations(int iterations);
  vtkGetMacro(NumberOfIterations, int);
  ///@}

  ///@{
  /// Time step in s of unit-diffusivity time (mm^2), [1e-9, 1e6]. Default
  /// 0.0625. Out of range or NaN: an error, the value is kept.
  virtual void SetTimeStep(double tau);
  vtkGetMacro(TimeStep, double);
  ///@}

  ///@{
  /// K, the edge threshold, in intensity units per mm, [1e-30, 1e30].
  /// Default 10. Out of range or NaN: an error, the value is kept.
  virtual void SetConductance(double k);
  vtkGetMacro(Conductance, double);
  ///@}

  ///@{
  /// The conductance function (Exponential or Rational). Default Exponential.
  virtual void SetConductanceFunction(int function);
  vtkGetMacro(ConductanceFunction, int);
  void SetConductanceFunctionToExponential() { this->SetConductanceFunction(Exponential); }
  void SetConductanceFunctionToRational() { this->SetConductanceFunction(Rational); }
  ///@}

  ///@{
  /// Stencil: 4 or 8 (within each slice), 6 or 26 (3D). Other values are
  /// rejected at execution. Default 6.
  vtkSetMacro(Neighbourhood, int);
  vtkGetMacro(Neighbourhood, int);
  ///@}

  ///@{
  /// Explicit (default) or AOS.
  virtual void SetScheme(int scheme);
  vtkGetMacro(Scheme, int);
  void SetSchemeToExplicit() { this->SetScheme(Explicit); }
  void SetSchemeToAOS() { this->SetScheme(AOS); }
  ///@}

  ///@{
  /// What the explicit scheme does with TimeStep > tau_max. Default SplitSteps.
  virtual void SetStabilityPolicy(int policy);
  vtkGetMacro(StabilityPolicy, int);
  void SetStabilityPolicyToSplitSteps() { this->SetStabilityPolicy(SplitSteps); }
  void SetStabilityPolicyToError() { this->SetStabilityPolicy(Error); }
  ///@}

  ///@{
  /// The most time steps one execution may run, [1, 1e9]. Default 100000.
  /// With SplitSteps, NumberOfIterations x ceil(TimeStep / tau_max) is
  /// computed before any work; above this limit RequestData fails with an
  /// error naming both numbers (e.g. TimeStep 1e6 at 1 mm spacing: 6e6
  /// sub-steps per iteration, hours of work) instead of running.
  virtual void SetMaximumNumberOfSteps(double steps);
  vtkGetMacro(MaximumNumberOfSteps, double);
  ///@}

  /// Time steps that NumberOfIterations, TimeStep, Scheme and StabilityPolicy
  /// ask for at `spacing` (explicit with SplitSteps: iterations x sub-steps),
  /// in double (it may exceed any int). Neighbourhood must be valid.
  double ComputeNumberOfSteps(const double spacing[3]) const;

  /// tau_max of the explicit scheme for the current input spacing and
  /// Neighbourhood (after UpdateInformation() or Update(); 0 before).
  vtkGetMacro(MaximumStableTimeStep, double);

  /// tau_max for a stencil and a spacing (0 for an unknown neighbourhood).
  static double ComputeMaximumStableTimeStep(int neighbourhood, const double spacing[3]);

  /// Time steps the last execution ran (explicit: iterations x sub-steps).
  vtkGetMacro(NumberOfExecutedSteps, int);

protected:
  vtkDBSAnisotropicDiffusion();
  ~vtkDBSAnisotropicDiffusion() override = default;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  int NumberOfIterations;
  double TimeStep;
  double Conductance;
  int ConductanceFunction;
  int Neighbourhood;
  int Scheme;
  int StabilityPolicy;
  double MaximumNumberOfSteps = 100000.0;
  double MaximumStableTimeStep;
  int NumberOfExecutedSteps;

private:
  vtkDBSAnisotropicDiffusion(const vtkDBSAnisotropicDiffusion&) = delete;
  void operator=(const vtkDBSAnisotropicDiffusion&) = delete;
};

#endif
