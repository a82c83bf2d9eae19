// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsITKImageBridge.h
 * @brief   Private: VTK images with our RAS world geometry <-> ITK images in LPS.
 *
 * A vtkImageData maps voxel (i, j, k) to world RAS millimetres by
 * world = Origin + D (Spacing ∘ ijk) (its DirectionMatrix D). ITK uses the
 * same formula in LPS, the DICOM patient frame: x_LPS = F x_RAS with
 * F = diag(-1, -1, 1). So an ITK image of the same voxels has origin
 * F·(world of the first voxel) and direction F·D; the voxel buffer is shared
 * in layout (x fastest). A rigid map T_LPS between LPS points is the RAS
 * map F T_LPS F. Not installed; never included from a public header.
 */
#ifndef dbsITKImageBridge_h
#define dbsITKImageBridge_h

#include "itkImage.h"
#include "itkMatrix.h"

class vtkImageData;
class vtkMatrix4x4;

namespace dbs
{
namespace itkbridge
{
using FloatImage = itk::Image<float, 3>;
using MaskImage = itk::Image<unsigned char, 3>;

/// The scalars (component 0) of `image` as an ITK float image in LPS with the
/// same voxels. Returns nullptr when the image holds no scalars.
FloatImage::Pointer ToITK(vtkImageData* image);

/// An ITK image (LPS) back into `out` as a float vtkImageData with RAS
/// geometry (origin, spacing, direction), extent starting at 0.
void ToVTK(const FloatImage* image, vtkImageData* out);

/// RAS 4x4 of the affine LPS map x -> A x + t (the same map in RAS).
void LPSAffineToRAS(const itk::Matrix<double, 3, 3>& a, const double t[3], vtkMatrix4x4* ras);
}
}

#endif
