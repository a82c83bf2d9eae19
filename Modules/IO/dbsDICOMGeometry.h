// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsDICOMGeometry.h
 * @brief   The voxel-to-world geometry of a stack of DICOM slices, with the
 *          checks that refuse a stack whose geometry a single affine cannot
 *          describe. Private to DBS::IO; needs no DICOM file (testable alone).
 *
 * Input: the slices in the order they will lie in memory, each with its
 * ImagePositionPatient (the centre of its first transmitted pixel),
 * ImageOrientationPatient (row and column direction cosines) and
 * PixelSpacing, all in the DICOM patient system LPS (+x left, +y posterior,
 * +z superior), millimetres.
 *
 * The checks, in this order (the first failure is the message):
 *  1. every position, orientation and spacing is present and finite;
 *  2. the row and column directions are unit vectors and orthogonal (1e-3);
 *  3. all slices have the same orientation (1e-4 per direction cosine) and
 *     the same pixel spacing (1e-4 relative): else "mixed orientations";
 *  4. along the slice normal n = row x column the positions step in one
 *     direction (no two slices at one position: several volumes);
 *  5. the steps are uniform: a step of m times the median (m >= 2, within
 *     the tolerance) is "m-1 missing slice(s)", any other deviation is
 *     "non-uniform slice spacing"; tolerance max(0.01 mm, 1e-3 x median);
 *  6. the positions lie on the line through the first along n: an in-plane
 *     offset that grows along the stack is a sheared (gantry-tilted) stack.
 *
 * Output: world = Origin + Direction (Spacing .* ijk) in RAS
 * (x_RAS = -x_LPS, y_RAS = -y_LPS), with Direction = F [row, column, ±n]
 * (F = diag(-1, -1, 1), the sign following the memory order of the slices),
 * Origin = F p_0, Spacing = (PixelSpacing[1], PixelSpacing[0], |step|).
 */
#ifndef dbsDICOMGeometry_h
#define dbsDICOMGeometry_h

#include <array>
#include <string>
#include <vector>

namespace dbs
{
struct DICOMSlice
{
  std::array<double, 3> Position{ { 0, 0, 0 } };       // ImagePositionPatient, LPS mm
  std::array<double, 6> Orientation{ { 1, 0, 0, 0, 1, 0 } }; // ImageOrientationPatient
  std::array<double, 2> PixelSpacing{ { 1, 1 } };      // (between rows, between columns) mm
  bool HasPosition = false;
  bool HasOrientation = false;
  bool HasPixelSpacing = false;
  std::string Where;                                   // "file 'a.dcm'" or "frame 3 of 'b.dcm'"
};

struct DICOMGeometry
{
  std::array<double, 3> Origin{ { 0, 0, 0 } };              // RAS mm
  std::array<double, 3> Spacing{ { 1, 1, 1 } };             // mm
  std::array<double, 9> Direction{ { 1, 0, 0, 0, 1, 0, 0, 0, 1 } }; // RAS, row-major
  double MaximumStepDeviation = 0.0; // mm, largest |step - median| along the normal
};

/// Geometry of `slices` (memory order). `singleSliceThickness` is the slice
/// spacing used when there is one slice (SpacingBetweenSlices, else
/// SliceThickness, else 1). False with a one-line reason in `error`.
bool ComputeDICOMGeometry(const std::vector<DICOMSlice>& slices, double singleSliceThickness,
  DICOMGeometry& geometry, std::string& error);
} // namespace dbs

#endif
