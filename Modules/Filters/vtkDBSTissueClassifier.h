// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSTissueClassifier
 * @brief   CSF / grey matter / white matter classification of a skull-stripped
 *          T1 MRI: a three-class Gaussian mixture with a mean-field Potts prior,
 *          and partial-volume fractions at the class borders.
 *
 * Inputs: port 0 the T1 image (one component, any scalar type, world mm with
 * its direction matrix); port 1 the brain mask on the same grid (non-zero:
 * brain), e.g. vtkDBSSkullStrip's mask output. Non-finite voxels count as
 * outside the mask.
 *
 * Method (Documentation/Tissues.md):
 * 1. Start: the three classes of the masked voxels' 256-bin histogram (0.5th
 *    to 99.5th percentile) by the skull strip's own tissue statistics
 *    (dbs::tissue::ThreeClasses: two-threshold Otsu refined by EM), ordered
 *    by mean: CSF < grey < white (a T1 contrast). Or, with
 *    UseInitialMeans, the means given (e.g. vtkDBSSkullStrip's
 *    EstimatedVentricleMean / EstimatedGreyMatterMean /
 *    EstimatedWhiteMatterMean) with equal weights and sigmas of a sixth of
 *    the white-to-CSF distance.
 * 2. EM of the mixture (Dempster, Laird, Rubin 1977) to its parameters
 *    w_k, mu_k, sigma_k, then the hidden-Markov-random-field posteriors by
 *    the mean-field approximation at those parameters (Zhang, Brady, Smith,
 *    IEEE TMI 20(1):45-57, 2001, eqs. 10-12; mean field: J. Zhang, IEEE TSP
 *    40(10):2570-2583, 1992, eq. 14): each sweep updates every masked voxel's
 *    class probabilities at once (Jacobi sweep, vtkSMPTools)
 *      q_i(k) ∝ w_k N(y_i; mu_k, sigma_k) exp(Beta sum_j a_ij q_j(k)),
 *    the sum over the 6 face neighbours inside the mask with a_ij = (smallest
 *    spacing / spacing along the axis) (anisotropic voxels). The parameters
 *    are not re-estimated with the prior (HMRF-EM's M-step): on thin classes
 *    (a CSF layer one voxel thick) that shifted the means (measured). Each
 *    phase stops after MaximumIterations or when no probability moved by
 *    more than ConvergenceTolerance.
 * 3. Labels: the most probable class. Partial volume (a linear two-tissue
 *    mixing model, e.g. Shattuck et al., NeuroImage 13:856-876, 2001, eq. 4):
 *    a voxel whose 6-neighbourhood holds a label b next in intensity order to
 *    its own label a, and whose intensity lies between mu_a and mu_b, is a
 *    mixture with fraction f_b = (y - mu_a) / (mu_b - mu_a), f_a = 1 - f_b;
 *    every other masked voxel is pure (fraction 1 of its label).
 *
 * Outputs: port 0 labels (unsigned char: 0 outside the mask, 1 CSF, 2 grey
 * matter, 3 white matter; names in the field-data string array "LabelNames");
 * port 1 float, 3 components per voxel (CSF, grey, white): the scalars
 * "fractions" (partial-volume fractions, summing to 1 inside the mask, 0
 * outside) and the array "probabilities" (the posteriors q).
 *
 * @warning A T1 contrast is assumed (CSF darkest, white matter brightest); no
 * bias-field correction (a strong intensity inhomogeneity shifts the classes);
 * deep grey nuclei darker than cortex fall into grey matter or CSF by intensity
 * alone. Errors (vtkErrorMacro, no output): no mask, grids that differ, a
 * multi-component image, fewer than 27 masked voxels, constant intensities in
 * the mask, classes that collapse (a weight below 0.5 %), neighbouring classes
 * of the fitted mixture less than 1.5 mean sigmas apart (one tissue missing
 * from the mask, e.g. a brain mask without CSF: the mixture would split
 * another tissue in two).
 */
#ifndef vtkDBSTissueClassifier_h
#define vtkDBSTissueClassifier_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class vtkImageData;

class VTKDBSFILTERS_EXPORT vtkDBSTissueClassifier : public vtkImageAlgorithm
{
public:
  static vtkDBSTissueClassifier* New();
  vtkTypeMacro(vtkDBSTissueClassifier, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Output ports.
  enum Port
  {
    LabelPort = 0,
    FractionPort = 1
  };
  /// Tissue labels of output port 0.
  enum Tissue
  {
    Outside = 0,
    CSF = 1,
    GreyMatter = 2,
    WhiteMatter = 3,
    NumberOfLabels = 4
  };
  /// Name of a label value ("" when out of range).
  static const char* GetLabelName(int label);

  ///@{
  /// The brain mask (input port 1).
  void SetMaskData(vtkImageData* mask);
  void SetMaskConnection(vtkAlgorithmOutput* output);
  ///@}

  ///@{
  /// Strength of the Potts prior per face neighbour (dimensionless, in
  /// [0, 10]; 0: independent voxels). Default 0.3.
  void SetBeta(double beta);
  vtkGetMacro(Beta, double);
  ///@}

  ///@{
  /// Iterations at most per phase (EM, then mean field), in [1, 500]. Default 20.
  void SetMaximumIterations(int iterations);
  vtkGetMacro(MaximumIterations, int);
  ///@}

  ///@{
  /// Stop when no probability changed by more than this, in [0, 1]
  /// (0: always MaximumIterations). Default 1e-3.
  void SetConvergenceTolerance(double tolerance);
  vtkGetMacro(ConvergenceTolerance, double);
  ///@}

  ///@{
  /// Start from these class means (image units: CSF, grey, white, strictly
  /// increasing) instead of the histogram's three classes. Default off.
  void SetInitialMeans(double csf, double grey, double white);
  vtkGetVector3Macro(InitialMeans, double);
  vtkSetMacro(UseInitialMeans, bool);
  vtkGetMacro(UseInitialMeans, bool);
  vtkBooleanMacro(UseInitialMeans, bool);
  ///@}

  ///@{
  /// Partial-volume fractions at class borders (else the fractions are the
  /// labels' indicator). Default on.
  vtkSetMacro(PartialVolume, bool);
  vtkGetMacro(PartialVolume, bool);
  vtkBooleanMacro(PartialVolume, bool);
  ///@}

  ///@{
  /// Results of the last update: per class k = 0 (CSF), 1 (grey), 2 (white)
  /// its weight, mean and sigma (image units); iterations run; the largest
  /// probability change of the last iteration; masked voxels.
  double GetClassWeight(int k) const;
  double GetClassMean(int k) const;
  double GetClassSigma(int k) const;
  vtkGetMacro(IterationsRun, int);
  vtkGetMacro(LastChange, double);
  vtkGetMacro(MaskedVoxels, vtkIdType);
  ///@}

  vtkImageData* GetLabelOutput() { return this->GetOutput(LabelPort); }
  vtkImageData* GetFractionOutput() { return this->GetOutput(FractionPort); }

protected:
  vtkDBSTissueClassifier();
  ~vtkDBSTissueClassifier() override = default;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSTissueClassifier(const vtkDBSTissueClassifier&) = delete;
  void operator=(const vtkDBSTissueClassifier&) = delete;

  struct Work; // the state of one update

  ///@{
  /// The steps of RequestData; those returning int give 0 after a vtkErrorMacro.
  int ValidateInput(vtkImageData* image, vtkImageData* mask, Work& w);
  /// Masked intensities and the 6-neighbourhoods inside the mask.
  int GatherVoxels(vtkImageData* image, vtkImageData* mask, Work& w);
  /// Step 1: the starting mixture.
  int InitialiseClasses(Work& w);
  /// Step 2: EM of the mixture, then mean-field sweeps with the prior.
  int RunMeanFieldEM(Work& w);
  /// One E-step with prior strength beta; returns the largest change of q.
  double EStep(Work& w, double beta);
  /// One M-step; 0 (after an error) when a class collapses or the order breaks.
  int MStep(Work& w, int iteration);
  /// 0 (after an error) when neighbouring classes overlap (1.5 mean sigmas).
  int CheckSeparation(const Work& w);
  /// Step 3: labels and partial-volume fractions into the outputs.
  void WriteOutputs(const Work& w, vtkImageData* labels, vtkImageData* fractions);
  ///@}

  double Beta = 0.3;
  int MaximumIterations = 20;
  double ConvergenceTolerance = 1e-3;
  double InitialMeans[3] = { 0.0, 0.0, 0.0 };
  bool UseInitialMeans = false;
  bool PartialVolume = true;

  double Weights[3] = { 0, 0, 0 };
  double Means[3] = { 0, 0, 0 };
  double Sigmas[3] = { 0, 0, 0 };
  int IterationsRun = 0;
  double LastChange = 0.0;
  vtkIdType MaskedVoxels = 0;
};

#endif
