// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSSkullStrip
 * @brief   Brain mask of a T1-weighted MRI by mathematical morphology (after Géraud et al.).
 *
 * The method follows the brain segmentation of T. Géraud, I. Bloch and
 * H. Maître, "3D segmentation of brain structures from MR images using
 * morphological approaches" (the steps as the DBSPlan design thesis uses
 * them; the equation numbers are those of this header and of
 * Documentation/SkullStrip.md). With I the input, η and σ the mean and standard deviation of the
 * ventricles (v) and of the white matter (w), and B(s) the cube of edge s mm:
 *
 *  1. T  = { low <= I <= high },  low = η_v - LowSigmas·σ_v,  high = η_w + HighSigmas·σ_w   (1)
 *  2. E1 = T ⊖ B(BridgeErosionSize)          cut narrow brain-skin bridges                (2)
 *  3. F  = E1 with slice holes up to MaximumSliceHoleArea filled (slices normal to the
 *          axis of largest spacing; larger holes, such as the skull inside the scalp's
 *          ring, stay open)                                                            (3)
 *  4. E2 = F ⊖ B(ConnectionErosionSize)      cut the large connections (eyes, ears)        (4)
 *  5. M  = largest face-connected component of E2 (the marker)                             (5)
 *  6. R  = largest component of (M ⊕ B(s_r)) ∧ T,  s_r = bridge + connection + margin     (6)
 *     (a conditional dilation: the cube is larger than the erosions, so it gives back
 *     what they took, and the minimum with T keeps the dark skull out)
 *  7. R' = slice-wise hole filling of R along all three axes (ventricles, sulci)           (7)
 *  8. output 0: R' as 0/1 unsigned char; output 1: I inside R', 0 outside                 (8)
 *
 * Structuring elements are given in millimetres and converted per axis with
 * the real spacing: a cube of edge s has half-width r = floor(s / (2 h)) voxels
 * on an axis of spacing h (the odd voxel count nearest s/h, ties up), so a
 * 2 mm cube is 1 voxel along a 2 mm axis and 3 along a 0.66 mm one. Erosion
 * and dilation are exact and separable (three 1-D passes, each O(1) per
 * voxel with a sliding count; no stability limit or discretisation error
 * beyond the voxel rounding of the cube size); hole filling uses OpenCV's floodFill per slice; components
 * come from vtkImageConnectivityFilter.
 *
 * Tissue statistics. With AutomaticStatistics on (the default) η and σ are
 * estimated from the image's own histogram, so no scanner-specific numbers
 * are needed: the head is the part of the image above the Otsu threshold of
 * the whole histogram; its robust bounding box (1st to 99th percentile of the
 * head voxels' coordinates per axis) gives a central ellipsoid with half the
 * box's half-extents, which lies inside the brain for a head that fills the
 * field of view; two-threshold Otsu then EM for a three-Gaussian mixture on
 * the 256-bin histogram of the ellipsoid's voxels gives fluid (darkest
 * class: ventricles and CSF) and grey matter; white matter is the smoothed
 * histogram's peak nearest the brightest class, its sigma the half width at
 * half maximum of the peak's upper flank over sqrt(2 ln 2). Set AutomaticStatistics off
 * and VentricleMean/Sigma, WhiteMatterMean/Sigma to give them instead. After
 * an update, GetLowThreshold/GetHighThreshold and the Estimated* getters hold
 * what was used.
 *
 * Inputs: one 3-D single-component scalar image (any scalar type), a
 * T1-weighted MRI. Outputs (same grid, origin, spacing and direction):
 * port 0 the mask (unsigned char, 1 brain, 0 outside, array "BrainMask"),
 * port 1 the masked MRI (input scalar type). With KeepSteps on, the binary
 * image after each of steps 1-7 is kept and available from GetStepOutput().
 *
 * Failures (vtkErrorMacro, RequestData returns 0, outputs empty): a 2-D
 * image, more than one component, non-positive or non-finite spacing, a
 * constant image, a label image (an integer image with at most
 * MaximumLabelValues distinct values), a CT (more than 5 % of voxels below
 * -200, i.e. air in Hounsfield units; or, stored with an offset, estimated
 * fluid and white matter within 10 % of their distance from the image
 * minimum, where T1 heads give 60-75 %), and a step that leaves no voxel or a
 * brain smaller than MinimumBrainVolume or larger than MaximumBrainVolume.
 * Each message names the step, the thresholds and the statistics it used,
 * and what to try.
 *
 * Abort: a progress observer that sets AbortExecute stops the filter after
 * the step in progress; RequestData then fails with an error that says
 * "aborted" and no mask is returned.
 *
 * @warning The method relies on T1 contrast (dark skull and CSF around a
 * brighter brain) and on a dark skull separating brain from scalp somewhere
 * along every bridge the erosions must cut. It does not correct bias fields
 * (a strong one shifts the thresholds), does not separate cerebellum or
 * brainstem, and keeps CSF brighter than the low threshold (in real T1 the
 * thin outer CSF rim, in the phantom part of its 2.5 mm CSF layer). A head
 * that does not fill the field of view, or that shows neck and shoulders,
 * can move the central ellipsoid off the brain: then give the statistics.
 */

#ifndef vtkDBSSkullStrip_h
#define vtkDBSSkullStrip_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"
#include "vtkSmartPointer.h" // For the kept step images

class vtkImageData;

class VTKDBSFILTERS_EXPORT vtkDBSSkullStrip : public vtkImageAlgorithm
{
public:
  static vtkDBSSkullStrip* New();
  vtkTypeMacro(vtkDBSSkullStrip, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Output port numbers.
  enum OutputPort
  {
    MaskPort = 0,
    BrainPort = 1
  };

  /// Steps whose binary result can be kept (KeepSteps), numbered as in the method.
  enum Step
  {
    ThresholdStep = 1,
    BridgeErosionStep = 2,
    SliceFillStep = 3,
    ConnectionErosionStep = 4,
    MarkerStep = 5,
    ReconstructionStep = 6,
    FinalFillStep = 7,
    NumberOfSteps = 7
  };

  /// Short name of a step (1..7), "" otherwise.
  static const char* GetStepName(int step);

  ///@{
  /// Edge of the cube of step 2, in mm, [0, 50]. Default 2 mm (the paper's).
  /// With MinimumErosionRadius 1 it still erodes one voxel on 2 mm voxels.
  vtkSetClampMacro(BridgeErosionSize, double, 0.0, 50.0);
  vtkGetMacro(BridgeErosionSize, double);
  ///@}

  ///@{
  /// Edge of the cube of step 4, in mm, [0, 50]. Default 6 mm (paper: 5 mm;
  /// measured in Documentation/SkullStrip.md).
  vtkSetClampMacro(ConnectionErosionSize, double, 0.0, 50.0);
  vtkGetMacro(ConnectionErosionSize, double);
  ///@}

  ///@{
  /// Least half-width in voxels of the erosion cubes of steps 2 and 4 along
  /// every axis, [0, 10] (a cube of size 0 stays off). Default 1: on coarse
  /// voxels (2 x 2 x 3 mm) the millimetre sizes round to no erosion at all and
  /// brain and scalp stay joined; 0 gives the plain millimetre rule.
  vtkSetClampMacro(MinimumErosionRadius, int, 0, 10);
  vtkGetMacro(MinimumErosionRadius, int);
  ///@}

  ///@{
  /// Largest hole (mm², in the slice) that step 3 fills, [0, 1e6]; 0 fills
  /// every hole. The scalp is a closed ring around the dark skull in most
  /// slices, so filling every hole there would fill the skull and join brain
  /// and scalp; ventricles and sulci are far smaller in a slice than the
  /// skull's ring. Default 1000 mm². Step 7 fills every hole.
  vtkSetClampMacro(MaximumSliceHoleArea, double, 0.0, 1e6);
  vtkGetMacro(MaximumSliceHoleArea, double);
  ///@}

  ///@{
  /// How much larger (mm, added to the edge) the cube of step 6 is than the
  /// two erosions together, [0, 50]. At least one voxel per axis is added
  /// whatever the value. Default 1 mm.
  vtkSetClampMacro(ReconstructionMargin, double, 0.0, 50.0);
  vtkGetMacro(ReconstructionMargin, double);
  ///@}

  ///@{
  /// Estimate the tissue statistics from the histogram (default on); off
  /// uses VentricleMean/Sigma and WhiteMatterMean/Sigma.
  vtkSetMacro(AutomaticStatistics, bool);
  vtkGetMacro(AutomaticStatistics, bool);
  vtkBooleanMacro(AutomaticStatistics, bool);
  ///@}

  ///@{
  /// Given tissue statistics in image units (used when AutomaticStatistics is
  /// off). Means in [-1e30, 1e30], sigmas in [0, 1e30]. Defaults 0.
  vtkSetClampMacro(VentricleMean, double, -1e30, 1e30);
  vtkGetMacro(VentricleMean, double);
  vtkSetClampMacro(VentricleSigma, double, 0.0, 1e30);
  vtkGetMacro(VentricleSigma, double);
  vtkSetClampMacro(WhiteMatterMean, double, -1e30, 1e30);
  vtkGetMacro(WhiteMatterMean, double);
  vtkSetClampMacro(WhiteMatterSigma, double, 0.0, 1e30);
  vtkGetMacro(WhiteMatterSigma, double);
  ///@}

  ///@{
  /// The multiples of σ in equation (1), each [0, 10]. Defaults 0 (low) and 3
  /// (high); the paper's 1 and 2 are measured in Documentation/SkullStrip.md.
  vtkSetClampMacro(LowSigmas, double, 0.0, 10.0);
  vtkGetMacro(LowSigmas, double);
  vtkSetClampMacro(HighSigmas, double, 0.0, 10.0);
  vtkGetMacro(HighSigmas, double);
  ///@}

  ///@{
  /// A result smaller than MinimumBrainVolume or larger than
  /// MaximumBrainVolume (ml, each [0, 1e6]) is an error, not a brain: too
  /// little survived, or the skull did not separate brain and scalp.
  /// Defaults 100 ml and 2500 ml (adult brains are about 1000-1800 ml).
  vtkSetClampMacro(MinimumBrainVolume, double, 0.0, 1e6);
  vtkGetMacro(MinimumBrainVolume, double);
  vtkSetClampMacro(MaximumBrainVolume, double, 0.0, 1e6);
  vtkGetMacro(MaximumBrainVolume, double);
  ///@}

  ///@{
  /// An integer image with at most this many distinct values is taken for a
  /// label image and refused, [0, 1000] (0 disables the check). Default 64.
  vtkSetClampMacro(MaximumLabelValues, int, 0, 1000);
  vtkGetMacro(MaximumLabelValues, int);
  ///@}

  ///@{
  /// Keep the binary image of each step 1..7 (GetStepOutput). Default off.
  vtkSetMacro(KeepSteps, bool);
  vtkGetMacro(KeepSteps, bool);
  vtkBooleanMacro(KeepSteps, bool);
  ///@}

  /// The binary image (unsigned char 0/1, the input's geometry) after `step`
  /// of the last update, or nullptr when KeepSteps was off or step is not 1..7.
  vtkImageData* GetStepOutput(int step);

  /// Seconds the last update spent in `step` (0: statistics, 1..7 the steps,
  /// 8 the outputs); 0 for other values.
  double GetStepSeconds(int step) const;

  ///@{
  /// What the last update used: thresholds of equation (1), and the tissue
  /// statistics (estimated, or the given ones).
  vtkGetMacro(LowThreshold, double);
  vtkGetMacro(HighThreshold, double);
  vtkGetMacro(EstimatedVentricleMean, double);
  vtkGetMacro(EstimatedVentricleSigma, double);
  vtkGetMacro(EstimatedGreyMatterMean, double);
  vtkGetMacro(EstimatedWhiteMatterMean, double);
  vtkGetMacro(EstimatedWhiteMatterSigma, double);
  ///@}

  /// Brain volume of the last update in ml.
  vtkGetMacro(BrainVolume, double);

  ///@{
  /// Convenience access to the two outputs.
  vtkImageData* GetMaskOutput() { return this->GetOutput(MaskPort); }
  vtkImageData* GetBrainOutput() { return this->GetOutput(BrainPort); }
  ///@}

protected:
  vtkDBSSkullStrip();
  ~vtkDBSSkullStrip() override;

  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int FillInputPortInformation(int port, vtkInformation* info) override;

  double BridgeErosionSize;
  double ConnectionErosionSize;
  double ReconstructionMargin;
  double MaximumSliceHoleArea;
  int MinimumErosionRadius;
  bool AutomaticStatistics;
  double VentricleMean;
  double VentricleSigma;
  double WhiteMatterMean;
  double WhiteMatterSigma;
  double LowSigmas;
  double HighSigmas;
  double MinimumBrainVolume;
  double MaximumBrainVolume;
  int MaximumLabelValues;
  bool KeepSteps;

  double LowThreshold;
  double HighThreshold;
  double EstimatedVentricleMean;
  double EstimatedVentricleSigma;
  double EstimatedGreyMatterMean;
  double EstimatedWhiteMatterMean;
  double EstimatedWhiteMatterSigma;
  double BrainVolume;

private:
  vtkDBSSkullStrip(const vtkDBSSkullStrip&) = delete;
  void operator=(const vtkDBSSkullStrip&) = delete;

  struct Internals;
  Internals* Internal;

  struct Context; // the state of one update, passed from step to step

  ///@{
  /// The steps of RequestData in the order of the method; those returning
  /// int give 0 after a vtkErrorMacro.
  /// Scalars, dimensions, spacing; a constant, label or CT image is refused.
  int ValidateInput(Context& c);
  /// Tissue statistics (estimated or given) and the thresholds of (1).
  int ComputeThresholds(Context& c);
  /// The cube half-widths of steps 2, 4 and 6 in voxels, from mm and the spacing.
  void ComputeStructuringElements(Context& c);
  int ThresholdIntensities(Context& c);  ///< (1)
  int ErodeBridges(Context& c);          ///< (2)
  int FillSmallSliceHoles(Context& c);   ///< (3)
  int ErodeConnections(Context& c);      ///< (4)
  int ExtractMarker(Context& c);         ///< (5)
  int ReconstructBrain(Context& c);      ///< (6), the conditional dilation
  int FillAllHoles(Context& c);          ///< (7), and the brain volume's bounds
  int WriteOutputs(Context& c, vtkImageData* maskOut, vtkImageData* brainOut); ///< (8)
  ///@}

  /// After a step: keeps its mask (KeepSteps), its time and the progress.
  /// Keeps the step's mask, times it, reports progress; 0 (with an error
  /// that says "aborted") when an observer set AbortExecute.
  int FinishStep(Context& c, int step, double progress);
  /// 1 when the step's mask has a voxel; else an error naming the step and `why`.
  int CheckNotEmpty(const Context& c, int step, const char* why);
};

#endif
