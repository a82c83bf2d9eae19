// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSPowerLawContrast
 * @brief   Power-law (gamma) intensity transform s = c * r^alpha over a window.
 *
 * For each voxel value x (Gonzalez & Woods, Digital Image Processing, 3rd
 * ed., eq. 3.2-3):
 *
 *     r = (x - w_min) / (w_max - w_min)     normalised by the window
 *     s = c * r^alpha                       alpha > 0, c > 0
 *     y = o_min + s * (o_max - o_min)       mapped to the output range
 *
 * The window is the input's scalar range unless UseExplicitWindow is on
 * (WindowMinimum, WindowMaximum). The output range is the window unless
 * UseExplicitOutputRange is on (OutputMinimum, OutputMaximum). alpha < 1
 * brightens dark values (spreads the squeezed low end of an MRI histogram),
 * alpha > 1 darkens.
 *
 * Clamping is explicit: with ClampToWindow on (default) r is clamped to
 * [0, 1], so values outside the window saturate; off, r outside [0, 1] keeps
 * its sign (s = c * sign(r) |r|^alpha), so the transform stays monotone and
 * defined everywhere. A constant image or a zero-width window gives r = 0
 * (no division by zero): the output is o_min everywhere.
 *
 * Output type: OutputScalarType, default the input's type. Integer outputs
 * are rounded to nearest (not truncated) and clamped to the type's range;
 * NaN input stays NaN for floating outputs and becomes o_min for integers.
 */

#ifndef vtkDBSPowerLawContrast_h
#define vtkDBSPowerLawContrast_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class VTKDBSFILTERS_EXPORT vtkDBSPowerLawContrast : public vtkImageAlgorithm
{
public:
  static vtkDBSPowerLawContrast* New();
  vtkTypeMacro(vtkDBSPowerLawContrast, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  ///@{
  /// The exponent alpha, (0, 100]; values <= 0 are clamped to 1e-6. Default 0.5.
  vtkSetClampMacro(Gamma, double, 1e-6, 100.0);
  vtkGetMacro(Gamma, double);
  ///@}

  ///@{
  /// The factor c, (0, 1e6]. Default 1.
  vtkSetClampMacro(Scale, double, 1e-12, 1e6);
  vtkGetMacro(Scale, double);
  ///@}

  ///@{
  /// Normalise by [WindowMinimum, WindowMaximum] instead of the input range.
  vtkSetMacro(UseExplicitWindow, bool);
  vtkGetMacro(UseExplicitWindow, bool);
  vtkBooleanMacro(UseExplicitWindow, bool);
  vtkSetMacro(WindowMinimum, double);
  vtkGetMacro(WindowMinimum, double);
  vtkSetMacro(WindowMaximum, double);
  vtkGetMacro(WindowMaximum, double);
  ///@}

  ///@{
  /// Map s in [0, 1] to [OutputMinimum, OutputMaximum] instead of the window.
  vtkSetMacro(UseExplicitOutputRange, bool);
  vtkGetMacro(UseExplicitOutputRange, bool);
  vtkBooleanMacro(UseExplicitOutputRange, bool);
  vtkSetMacro(OutputMinimum, double);
  vtkGetMacro(OutputMinimum, double);
  vtkSetMacro(OutputMaximum, double);
  vtkGetMacro(OutputMaximum, double);
  ///@}

  ///@{
  /// Clamp r to [0, 1] (saturate outside the window). Default on.
  vtkSetMacro(ClampToWindow, bool);
  vtkGetMacro(ClampToWindow, bool);
  vtkBooleanMacro(ClampToWindow, bool);
  ///@}

  ///@{
  /// Output scalar type (VTK_FLOAT, VTK_UNSIGNED_CHAR, ...); -1 (default): the input's.
  vtkSetMacro(OutputScalarType, int);
  vtkGetMacro(OutputScalarType, int);
  ///@}

protected:
  vtkDBSPowerLawContrast();
  ~vtkDBSPowerLawContrast() override = default;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  double Gamma;
  double Scale;
  bool UseExplicitWindow;
  double WindowMinimum;
  double WindowMaximum;
  bool UseExplicitOutputRange;
  double OutputMinimum;
  double OutputMaximum;
  bool ClampToWindow;
  int OutputScalarType;

private:
  vtkDBSPowerLawContrast(const vtkDBSPowerLawContrast&) = delete;
  void operator=(const vtkDBSPowerLawContrast&) = delete;
};

#endif
