// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSHeadPhantomSource
 * @brief   Deterministic synthetic head: T1-like MRI, CT in Hounsfield units, labels.
 *
 * The phantom is a layered ellipsoidal head defined in world millimetres (RAS:
 * +x right, +y anterior, +z superior; the origin is the mid-commissural point):
 * scalp, skull, CSF, cortical grey matter with a gyral undulation, white
 * matter, two lateral ventricles, two eyes, and two small ellipsoids standing
 * in for the left and right subthalamic nuclei (STN). The anatomy is fixed in
 * millimetres; Dimensions and Spacing only choose the sampling grid, which is
 * centred on the origin. A field of view smaller than about 200 mm crops it.
 *
 * Output ports (all on the same grid):
 *  - 0: MRI, unsigned short, T1-like contrast (WM > GM > CSF, fat-bright scalp,
 *       dark bone) with Rician noise of standard deviation NoiseLevel times the
 *       white-matter signal.
 *  - 1: CT, signed short in HU (air -1000, bone about 1100), Gaussian noise of
 *       CTNoise HU, and optional stereotactic frame posts. The CT is sampled in
 *       its own (frame) coordinates: the CT voxel at point p shows the anatomy
 *       at CTToMRI * p, where CTToMRI is the rigid matrix built from CTRotation
 *       (degrees, applied about x, then y, then z) and CTTranslation (mm).
 *  - 2: labels, unsigned char (see the Label enum; names in the field-data
 *       string array "LabelNames", indexed by label value), from the voxel
 *       centre. The brain mask used to score skull stripping is labels 4..8.
 *
 * Each output is computed only when it is requested: Update(port), or a
 * downstream filter connected to that port. Update() alone makes the MRI only;
 * the other outputs stay empty until asked for, and asking for one does not
 * recompute the others.
 *
 * MRI and CT values are averaged over SuperSampling^3 sub-voxel positions, so
 * boundaries have partial-volume values like a real scan. Noise comes from a
 * counter-based generator keyed by (Seed, port, voxel index): the output is
 * bit-identical whatever the number of threads or the requested extent.
 *
 * @warning The phantom is a test object, not an atlas: the STN position
 * (+-12, -3, -4) mm and sizes are typical values, not a patient's.
 */

#ifndef vtkDBSHeadPhantomSource_h
#define vtkDBSHeadPhantomSource_h

#include "vtkDBSFiltersModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class vtkMatrix4x4;

class VTKDBSFILTERS_EXPORT vtkDBSHeadPhantomSource : public vtkImageAlgorithm
{
public:
  static vtkDBSHeadPhantomSource* New();
  vtkTypeMacro(vtkDBSHeadPhantomSource, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  /// Output port numbers.
  enum OutputPort
  {
    MRIPort = 0,
    CTPort = 1,
    LabelPort = 2
  };

  /// Label values of output port 2.
  enum Label
  {
    Background = 0,
    Scalp = 1,
    Skull = 2,
    CSF = 3,
    GreyMatter = 4,
    WhiteMatter = 5,
    Ventricles = 6,
    LeftSTN = 7,
    RightSTN = 8,
    Eyes = 9,
    NumberOfLabels = 10
  };

  /// Name of a label value ("" when out of range).
  static const char* GetLabelName(int label);

  ///@{
  /// Grid size in voxels, each clamped to [1, 1024]. Default 96^3.
  void SetDimensions(int nx, int ny, int nz);
  void SetDimensions(const int d[3]) { this->SetDimensions(d[0], d[1], d[2]); }
  vtkGetVector3Macro(Dimensions, int);
  ///@}

  ///@{
  /// Voxel spacing in mm, each clamped to [0.05, 50]. Default 2.25 mm.
  void SetSpacing(double sx, double sy, double sz);
  void SetSpacing(const double s[3]) { this->SetSpacing(s[0], s[1], s[2]); }
  vtkGetVector3Macro(Spacing, double);
  ///@}

  ///@{
  /// Rician noise of the MRI as a fraction of the white-matter signal, [0, 1]. Default 0.03.
  vtkSetClampMacro(NoiseLevel, double, 0.0, 1.0);
  vtkGetMacro(NoiseLevel, double);
  ///@}

  ///@{
  /// Gaussian noise of the CT in HU, [0, 500]. Default 8 HU.
  vtkSetClampMacro(CTNoise, double, 0.0, 500.0);
  vtkGetMacro(CTNoise, double);
  ///@}

  ///@{
  /// Seed of the noise. Equal seeds give bit-identical images.
  vtkSetMacro(Seed, unsigned int);
  vtkGetMacro(Seed, unsigned int);
  ///@}

  ///@{
  /// Sub-samples per axis for partial-volume averaging, [1, 4]. Default 2.
  vtkSetClampMacro(SuperSampling, int, 1, 4);
  vtkGetMacro(SuperSampling, int);
  ///@}

  ///@{
  /// Rotation of the CT frame in degrees about x, y, z (applied in that order),
  /// each clamped to [-90, 90]. Default (4, -3, 6).
  void SetCTRotation(double rx, double ry, double rz);
  void SetCTRotation(const double r[3]) { this->SetCTRotation(r[0], r[1], r[2]); }
  vtkGetVector3Macro(CTRotation, double);
  ///@}

  ///@{
  /// Translation of the CT frame in mm, each clamped to [-100, 100]. Default (3, -5, 8).
  void SetCTTranslation(double tx, double ty, double tz);
  void SetCTTranslation(const double t[3]) { this->SetCTTranslation(t[0], t[1], t[2]); }
  vtkGetVector3Macro(CTTranslation, double);
  ///@}

  ///@{
  /// Draw four stereotactic frame posts (bright rods outside the head) in the CT. Default on.
  vtkSetMacro(Frame, bool);
  vtkGetMacro(Frame, bool);
  vtkBooleanMacro(Frame, bool);
  ///@}

  /// The rigid CT->MRI matrix (CT world mm to MRI world mm) implied by
  /// CTRotation and CTTranslation.
  void GetCTToMRIMatrix(vtkMatrix4x4* matrix) const;

  ///@{
  /// Convenience access to the three outputs.
  vtkImageData* GetMRIOutput() { return this->GetOutput(MRIPort); }
  vtkImageData* GetCTOutput() { return this->GetOutput(CTPort); }
  vtkImageData* GetLabelOutput() { return this->GetOutput(LabelPort); }
  ///@}

protected:
  vtkDBSHeadPhantomSource();
  ~vtkDBSHeadPhantomSource() override = default;

  vtkTypeBool ProcessRequest(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

  int Dimensions[3];
  double Spacing[3];
  double NoiseLevel;
  double CTNoise;
  unsigned int Seed;
  int SuperSampling;
  double CTRotation[3];
  double CTTranslation[3];
  bool Frame;

private:
  vtkDBSHeadPhantomSource(const vtkDBSHeadPhantomSource&) = delete;
  void operator=(const vtkDBSHeadPhantomSource&) = delete;

  void GridOrigin(double origin[3]) const;
};

#endif
