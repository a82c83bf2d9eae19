// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSRigidRegistration
 * @brief   Rigid CT-to-MRI registration by Mattes mutual information (ITK behind a VTK filter).
 *
 * Finds the rigid map of moving-image world millimetres to fixed-image world
 * millimetres (both RAS, each image with its own origin, spacing and
 * direction matrix) that maximises the mutual information of the two images
 * (Mattes et al., "PET-CT image registration in the chest using free-form
 * deformations", IEEE TMI 22(1), 2003: the Parzen-window joint histogram with
 * cubic B-spline kernels, their eq. 3-5; ITK's
 * MattesMutualInformationImageToImageMetricv4). In DBSPlan the fixed image
 * is the T1 MRI and the moving image the CT, so the result is the case's
 * `ct_to_mri`.
 *
 * Steps (RequestData, each a named private step):
 *  1. ToITK: both images into ITK in LPS (world RAS = diag(-1,-1,1) LPS).
 *  2. Masks: unless given on ports 2 and 3, the head of each image: the CT
 *     voxels at or above MovingMaskThreshold HU, its largest connected
 *     component being the head. The other bright components (the
 *     frame's posts and localiser rods, separate from the head in the CT)
 *     are painted MovingBackground in the copy the metric reads (a given CT
 *     mask is used as a mask instead). For the MRI, every component above Otsu with
 *     at least 5 % of the largest one's voxels (the dark skull parts scalp
 *     from brain); the fixed image is cropped to their bounding box + 10 mm,
 *     and the metric samples that head grown by FixedMaskMargin mm.
 *  3. Initialise: the centres of mass of the two masks (itk::
 *     CenteredTransformInitializer with moments), no rotation. Refused when,
 *     after it, less than MinimumOverlap of the MRI mask's voxels fall inside
 *     the CT's head mask ("do not overlap").
 *  4. Register: itk::ImageRegistrationMethodv4 with a VersorRigid3DTransform,
 *     RegularStepGradientDescentOptimizerv4 (the step shrinks by
 *     RelaxationFactor at each gradient reversal) with physical-shift
 *     parameter scales probed at 2000 MRI head voxels (one unit of each
 *     parameter moves the head by about 1 mm),
 *     NumberOfLevels levels with shrink factors 2^(levels-1-l) and Gaussian
 *     smoothing of sigma shrink/2 voxels (0.5 voxel at full resolution: it
 *     damps the interpolation artefacts of mutual information between
 *     similar grids and the CT's noise), random
 *     sampling of SamplingFraction of the fixed mask's voxels (reproducible
 *     with Seed).
 *  5. Resample: the moving image onto the fixed grid through the result
 *     (trilinear, MovingBackground outside it): output port 0, float.
 *
 * Inputs: port 0 fixed image (MRI), port 1 moving image (CT in HU), optional
 * port 2 fixed mask, port 3 moving mask (non-zero = use; on the grid of their
 * image). Output: the moving image resampled on the fixed grid.
 * After an update: GetMovingToFixedMatrix, GetFinalMetricValue (negative
 * mutual information, lower is better), GetNumberOfIterations (all levels),
 * GetElapsedSeconds, GetStopCondition.
 *
 * Progress: UpdateProgress after every optimiser iteration (levels weighted
 * equally). Abort: AbortExecute set from a progress observer, or from
 * another thread, stops the optimiser at its next iteration; RequestData
 * then fails with an error that says "aborted".
 *
 * Failures (vtkErrorMacro, RequestData returns 0): a missing, empty,
 * multi-component or 2-D image; spacing outside [0.05, 20] mm (an image in
 * metres or centimetres); with MovingIsCT, a moving image without air
 * (fewer than 1 % of voxels below -500: not in Hounsfield units); an empty
 * mask; the images not overlapping after initialisation; an ITK exception.
 *
 * @warning Rigid only: no scaling or shear (a CT with wrong slice spacing
 * will not fit). The head masks assume that the frame is not connected to the
 * head in the thresholded CT; pins that touch the skull join it, and the
 * frame then takes part in the metric (give a moving mask). The
 * centre-of-mass start needs the two heads' masks to be comparable: a CT
 * field of view that cuts the head at the eyes while the MRI shows the neck
 * shifts the start by centimetres; the capture range is measured in
 * Documentation/Benchmarks/registration.md.
 */

#ifndef vtkDBSRigidRegistration_h
#define vtkDBSRigidRegistration_h

#include "vtkDBSRegistrationModule.h" // For export macro
#include "vtkImageAlgorithm.h"

#include <string> // For the stop condition

class vtkMatrix4x4;

class VTKDBSREGISTRATION_EXPORT vtkDBSRigidRegistration : public vtkImageAlgorithm
{
public:
  static vtkDBSRigidRegistration* New();
  vtkTypeMacro(vtkDBSRigidRegistration, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Input port numbers.
  enum InputPort
  {
    FixedPort = 0,
    MovingPort = 1,
    FixedMaskPort = 2,
    MovingMaskPort = 3
  };

  ///@{
  /// The images: fixed (MRI) and moving (CT).
  void SetFixedData(vtkDataObject* image) { this->SetInputData(FixedPort, image); }
  void SetMovingData(vtkDataObject* image) { this->SetInputData(MovingPort, image); }
  void SetFixedConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(FixedPort, port); }
  void SetMovingConnection(vtkAlgorithmOutput* port) { this->SetInputConnection(MovingPort, port); }
  ///@}

  ///@{
  /// Optional masks (non-zero voxels are used), on the grid of their image;
  /// nullptr (the default) makes the automatic head masks.
  void SetFixedMaskData(vtkDataObject* mask) { this->SetInputData(FixedMaskPort, mask); }
  void SetMovingMaskData(vtkDataObject* mask) { this->SetInputData(MovingMaskPort, mask); }
  ///@}

  ///@{
  /// Resolution levels, [1, 6]. Default 3 (shrink 4, 2, 1).
  void SetNumberOfLevels(int levels);
  vtkGetMacro(NumberOfLevels, int);
  ///@}

  ///@{
  /// Histogram bins of the Mattes metric, [8, 256]. Default 32.
  void SetNumberOfHistogramBins(int bins);
  vtkGetMacro(NumberOfHistogramBins, int);
  ///@}

  ///@{
  /// Fraction of the fixed mask's voxels sampled per level, (0, 1]. Default 0.1.
  void SetSamplingFraction(double fraction);
  vtkGetMacro(SamplingFraction, double);
  ///@}

  ///@{
  /// Optimiser iterations per level, [1, 100000]. Default 500 (rotations of 20 deg need hundreds at the coarse levels, which are cheap).
  void SetMaximumIterations(int iterations);
  vtkGetMacro(MaximumIterations, int);
  ///@}

  ///@{
  /// First step length of the optimiser (about mm at the image's extent), (0, 100]. Default 2.
  void SetInitialStepLength(double length);
  vtkGetMacro(InitialStepLength, double);
  ///@}

  ///@{
  /// Step length at which a level stops (same unit), (0, InitialStepLength). Default 0.001.
  void SetMinimumStepLength(double length);
  vtkGetMacro(MinimumStepLength, double);
  ///@}

  ///@{
  /// Factor by which the optimiser's step shrinks when the gradient reverses,
  /// (0, 0.95]. Default 0.7: 0.5 (ITK's usual) ends a level after about a
  /// dozen reversals, while the weakly determined rotation is still moving
  /// (Documentation/Registration.md, "Convergence").
  void SetRelaxationFactor(double factor);
  vtkGetMacro(RelaxationFactor, double);
  ///@}

  ///@{
  /// The automatic MRI sample mask: the head (above Otsu) grown by this many
  /// mm, [0, 50]. Default 5 (the skin/air edge is sampled, the box's air is
  /// not). Not used when a fixed mask is given.
  void SetFixedMaskMargin(double mm);
  vtkGetMacro(FixedMaskMargin, double);
  ///@}

  ///@{
  /// CT head mask threshold in HU, [-1000, 1000]. Default -300 (soft tissue, not air).
  void SetMovingMaskThreshold(double hu);
  vtkGetMacro(MovingMaskThreshold, double);
  ///@}

  ///@{
  /// Minimum fraction of the MRI mask inside the CT mask after initialisation, [0, 1]. Default 0.1.
  void SetMinimumOverlap(double fraction);
  vtkGetMacro(MinimumOverlap, double);
  ///@}

  ///@{
  /// Value of the output outside the moving image. Default -1000 (air in HU).
  vtkSetMacro(MovingBackground, double);
  vtkGetMacro(MovingBackground, double);
  ///@}

  ///@{
  /// The moving image is a CT in Hounsfield units (checked: it must show air). Default on.
  vtkSetMacro(MovingIsCT, bool);
  vtkGetMacro(MovingIsCT, bool);
  vtkBooleanMacro(MovingIsCT, bool);
  ///@}

  ///@{
  /// Metric gradients from Gaussian-smoothed gradient images (on) or central
  /// differences at the samples (off, the default: as accurate on the
  /// benchmark's phantom, 30-40 % faster).
  vtkSetMacro(GradientImages, bool);
  vtkGetMacro(GradientImages, bool);
  vtkBooleanMacro(GradientImages, bool);
  ///@}

  ///@{
  /// Seed of the random metric sampling, [0, 2^31 - 1]. Default 1.
  void SetSeed(int seed);
  vtkGetMacro(Seed, int);
  ///@}

  /// The result: moving world mm (RAS) -> fixed world mm (RAS), rigid.
  void GetMovingToFixedMatrix(vtkMatrix4x4* matrix) const;
  /// The start the optimiser had (centres of mass aligned).
  void GetInitialMovingToFixedMatrix(vtkMatrix4x4* matrix) const;

  ///@{
  /// Results of the last update.
  vtkGetMacro(FinalMetricValue, double);
  vtkGetMacro(NumberOfIterations, int);
  vtkGetMacro(ElapsedSeconds, double);
  const char* GetStopCondition() const { return this->StopCondition.c_str(); }
  ///@}

protected:
  vtkDBSRigidRegistration();
  ~vtkDBSRigidRegistration() override;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  int NumberOfLevels;
  int NumberOfHistogramBins;
  double SamplingFraction;
  int MaximumIterations;
  double InitialStepLength;
  double MinimumStepLength;
  double RelaxationFactor;
  double FixedMaskMargin;
  double MovingMaskThreshold;
  double MinimumOverlap;
  double MovingBackground;
  bool MovingIsCT;
  bool GradientImages;
  int Seed;

  double Result[16];
  double Initial[16];
  double FinalMetricValue;
  int NumberOfIterations;
  double ElapsedSeconds;
  std::string StopCondition;

private:
  vtkDBSRigidRegistration(const vtkDBSRigidRegistration&) = delete;
  void operator=(const vtkDBSRigidRegistration&) = delete;

  friend class vtkDBSRigidRegistrationSteps;
};

#endif
