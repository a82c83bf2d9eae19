// DBSPlan — BSD 3-Clause licence, see LICENSE.
// A lead model's expected CT intensity along its axis (contacts, shaft,
// insulated tip, directional marker) and its fit to a measured profile: how
// vtkDBSLeadReconstruction finds the tip and tells the models apart.
// Private to DBS::Filters.
#ifndef dbsContactPattern_h
#define dbsContactPattern_h

#include <vector>

class vtkDBSElectrodeModel;

namespace dbs
{
/// Piecewise-constant regressors of a model along s (mm from the tip):
/// contact coverage, shaft (wires) and insulated tip, each times the solid's
/// cross-section fraction (the hemispherical cap in four pieces).
struct ContactPattern
{
  struct Piece
  {
    double A, B, Contact, Shaft, Tip;
  };
  std::vector<Piece> Pieces;
  double FirstStart = 0.0, LastEnd = 0.0; ///< mm from the tip: the contacts' span

  /// The pattern of `model`; a directional model's orientation marker
  /// ([markerStart, markerEnd] mm, covering `markerFraction` of the
  /// circumference) counts as dense as a contact.
  static ContactPattern Of(
    vtkDBSElectrodeModel* model, double markerStart, double markerEnd, double markerFraction);
};

/// The best fit of a pattern to a profile.
struct ContactPatternFit
{
  double Residual = 1.0; ///< residual sum of squares over the total (1: no fit)
  double Tip = 0.0;      ///< the tip's position along s, mm
  double Sigma = 0.0;    ///< the blur (Gaussian standard deviation) of the CT, mm
};

/// Best (tip, blur) of one pattern for a profile sampled at s_i: a grid
/// search over the tip within `tipSearch` mm of `tipGuess` (step `tipStep`)
/// and seven blurs 0.3-1.2 mm; at each, the four intensities (background,
/// contact, shaft, tip) by linear least squares. Fits where the contacts are
/// not brighter than the shaft are refused.
ContactPatternFit FitContactPattern(const ContactPattern& pattern, const std::vector<double>& s,
  const std::vector<double>& profile, double tipGuess, double tipSearch, double tipStep);
}

#endif
