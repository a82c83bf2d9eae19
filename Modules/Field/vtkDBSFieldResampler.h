// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @class   vtkDBSFieldResampler
 * @brief   Samples a solved field mesh (vtkDBSFieldSolver's output) on an
 *          image grid: potential V, |E| and the volume of tissue activated.
 *
 * Input 0: the image whose grid (extent, origin, spacing, direction matrix)
 * the outputs take; input 1 (SetSourceConnection): the solver's mesh
 * (VTK_TETRA or VTK_QUADRATIC_TETRA with point array "potential" and cell
 * arrays "|E|" and "conductivity").
 *
 * Point location is by rasterisation, not by search: each conducting
 * tetrahedron visits only the voxels of its bounding box in continuous index
 * space and keeps those whose barycentric coordinates
 * l = grad l . (x - x0) are all >= -1e-9 (a voxel on a shared face goes to
 * the first cell). Total cost O(cells + voxels covered).
 * V is interpolated with the element's own basis (linear, or quadratic from
 * the 10 nodes); |E| is the cell's value (piecewise constant, the centre
 * value of P2).
 *
 * Outputs (float): port 0 V (volts; OutsidePotential outside the conducting
 * mesh), port 1 |E| (V/mm; 0 outside), port 2 the VTA mask (unsigned char,
 * 1 where |E| >= VTAThreshold). GetActivatedVolume() = mask voxels x voxel
 * volume (mm^3).
 *
 * @warning The image VTA converges only to the voxel size; the solver's
 * GetActivatedVolume (cell volumes) is the accurate figure.
 */
#ifndef vtkDBSFieldResampler_h
#define vtkDBSFieldResampler_h

#include "vtkDBSFieldModule.h" // For export macro
#include "vtkImageAlgorithm.h"

class VTKDBSFIELD_EXPORT vtkDBSFieldResampler : public vtkImageAlgorithm
{
public:
  static vtkDBSFieldResampler* New();
  vtkTypeMacro(vtkDBSFieldResampler, vtkImageAlgorithm);
  void PrintSelf(ostream& os, vtkIndent indent) override;

  enum OutputPort
  {
    PotentialPort = 0,
    FieldMagnitudePort = 1,
    VTAPort = 2
  };

  /// The solved mesh (input port 1).
  void SetSourceConnection(vtkAlgorithmOutput* output) { this->SetInputConnection(1, output); }
  void SetSourceData(vtkDataObject* mesh) { this->SetInputData(1, mesh); }

  ///@{
  /// |E| threshold of the VTA mask, V/mm (default 0.2).
  vtkSetClampMacro(VTAThreshold, double, 0.0, 1e12);
  vtkGetMacro(VTAThreshold, double);
  ///@}

  ///@{
  /// Potential written outside the conducting mesh (default 0 V).
  vtkSetClampMacro(OutsidePotential, double, -1e6, 1e6);
  vtkGetMacro(OutsidePotential, double);
  ///@}

  /// VTA volume of the last Update, mm^3.
  double GetActivatedVolume() const { return this->ActivatedVolume; }
  /// Voxels inside the conducting mesh at the last Update.
  vtkIdType GetNumberOfCoveredVoxels() const { return this->CoveredVoxels; }

  vtkImageData* GetPotentialOutput() { return this->GetOutput(PotentialPort); }
  vtkImageData* GetFieldMagnitudeOutput() { return this->GetOutput(FieldMagnitudePort); }
  vtkImageData* GetVTAOutput() { return this->GetOutput(VTAPort); }

protected:
  vtkDBSFieldResampler();
  ~vtkDBSFieldResampler() override = default;

  int FillInputPortInformation(int port, vtkInformation* info) override;
  int RequestInformation(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestUpdateExtent(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;
  int RequestData(vtkInformation*, vtkInformationVector**, vtkInformationVector*) override;

private:
  vtkDBSFieldResampler(const vtkDBSFieldResampler&) = delete;
  void operator=(const vtkDBSFieldResampler&) = delete;

  double VTAThreshold = 0.2;
  double OutsidePotential = 0.0;
  double ActivatedVolume = 0.0;
  vtkIdType CoveredVoxels = 0;
};

#endif
