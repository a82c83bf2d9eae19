// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSHistogramEqualization
 * @brief   Histogram equalization per slice or per volume, and CLAHE.
 *
 * The cumulative-histogram transform (Gonzalez & Woods, Digital Image
 * Processing, 3rd ed., eq. 3.3-8, as the design thesis writes it):
 *
 *     T(p) = round((G - 1) / N * Hc[p])
 *
 * with Hc the cumulative histogram of the counted voxels, N their number and
 * G the number of output levels (NumberOfLevels); the output holds levels
 * 0 .. G-1. Modes:
 *   - PerSlice (default): one histogram per slice orthogonal to SliceAxis,
 *     as the reference method did;
 *   - Volume: one histogram for the whole image;
 *   - CLAHE: contrast-limited adaptive equalization per slice (Zuiderveld,
 *     Graphics Gems IV, 1994) through OpenCV's cv::CLAHE, with ClipLimit and
 *     TileGridSize as OpenCV names them; slices go to OpenCV as 8-bit when
 *     the input is 8-bit, else as 16-bit after scaling the data range.
 *
 * Bins: NumberOfBins = 0 (default) gives one bin per integer value over the
 * data range for integer input (so 8-bit, 16-bit and signed HU images are
 * equalized exactly; at most 65536 bins, coarser beyond) and 4096 bins for
 * floating input; any other value fixes the count, spread over the data range.
 *
 * Air, usually most voxels, can be kept out of the histogram so that it does
 * not eat the output range: a mask on input port 1 (voxels where the mask is
 * non-zero are counted) and/or UseBackgroundThreshold (voxels <= the threshold
 * are not counted). Every voxel is transformed; uncounted ones below all
 * counted values map to 0. CLAHE ignores both (OpenCV's CLAHE has no mask)
 * and warns.
 *
 * Properties of the result (tested): T is monotone; a slice (or volume) whose
 * counted voxels are constant, or that has none, maps to itself (its values
 * are passed through); with automatic integer bins and no threshold,
 * equalizing twice changes nothing more.
 *
 * Output type: OutputScalarType, or by default the input type when it holds
 * 0 .. G-1 (else unsigned short / unsigned int); float stays float.
 */

#ifndef vtkDBSHistogramEqualization_h
#define vtkDBSHistogramEqualization_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class VTKDBSFILTERS_EXPORT vtkDBSHistogramEqualization : public vtkImageAlgorithm
{
public:
  static vtkDBSHistogramEqualization* New();
  vtkTypeMacro(vtkDBSHistogramEqualization, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum ModeType
  {
    PerSlice = 0,
    Volume = 1,
    CLAHE = 2
  };

  ///@{
  /// PerSlice (default), Volume or CLAHE.
  vtkSetClampMacro(Mode, int, PerSlice, CLAHE);
  vtkGetMacro(Mode, int);
  void SetModeToPerSlice() { this->SetMode(PerSlice); }
  void SetModeToVolume() { this->SetMode(Volume); }
  void SetModeToCLAHE() { this->SetMode(CLAHE); }
  ///@}

  ///@{
  /// Index axis the slices are orthogonal to, [0, 2]. Default 2 (k).
  vtkSetClampMacro(SliceAxis, int, 0, 2);
  vtkGetMacro(SliceAxis, int);
  ///@}

  ///@{
  /// G, the number of output levels, [2, 65535]. Default 256.
  vtkSetClampMacro(NumberOfLevels, int, 2, 65535);
  vtkGetMacro(NumberOfLevels, int);
  ///@}

  ///@{
  /// Histogram bins: 0 automatic (see class doc), else [2, 1048576]. Default 0.
  vtkSetClampMacro(NumberOfBins, int, 0, 1048576);
  vtkGetMacro(NumberOfBins, int);
  ///@}

  ///@{
  /// Leave voxels <= BackgroundThreshold out of the histogram. Default off.
  vtkSetMacro(UseBackgroundThreshold, bool);
  vtkGetMacro(UseBackgroundThreshold, bool);
  vtkBooleanMacro(UseBackgroundThreshold, bool);
  vtkSetMacro(BackgroundThreshold, double);
  vtkGetMacro(BackgroundThreshold, double);
  ///@}

  ///@{
  /// CLAHE contrast limit (OpenCV clipLimit), [0.01, 1000]. Default 2.
  vtkSetClampMacro(ClipLimit, double, 0.01, 1000.0);
  vtkGetMacro(ClipLimit, double);
  ///@}

  ///@{
  /// CLAHE tiles per slice side (OpenCV tileGridSize), [1, 64]. Default 8.
  vtkSetClampMacro(TileGridSize, int, 1, 64);
  vtkGetMacro(TileGridSize, int);
  ///@}

  ///@{
  /// Output scalar type: -1 (default) chooses as the class doc says; else the
  /// input's type, VTK_UNSIGNED_CHAR, _SHORT, _INT, VTK_FLOAT or VTK_DOUBLE.
  vtkSetMacro(OutputScalarType, int);
  vtkGetMacro(OutputScalarType, int);
  ///@}

  /// The optional mask (port 1): non-zero voxels are counted; same extent as the image.
  void SetMaskConnection(vtkAlgorithmOutput* mask) { this->SetInputConnection(1, mask); }
  void SetMaskData(vtkDataObject* mask) { this->SetInputData(1, mask); }

protected:
  vtkDBSHistogramEqualization();
  ~vtkDBSHistogramEqualization() override = default;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  int Mode;
  int SliceAxis;
  int NumberOfLevels;
  int NumberOfBins;
  bool UseBackgroundThreshold;
  double BackgroundThreshold;
  double ClipLimit;
  int TileGridSize;
  int OutputScalarType;

private:
  vtkDBSHistogramEqualization(const vtkDBSHistogramEqualization&) = delete;
  void operator=(const vtkDBSHistogramEqualization&) = delete;

  int ChooseOutputType(int inputType) const;
};

#endif
