// DBSPlan — BSD 3-Clause licence, see LICENSE.
/**
 * @file    dbsViewAnnotation.h
 * @brief   The on-screen annotation of a slice view (private to DBS::Widgets):
 *          caption, orientation letters on the four edges, a scale bar in mm
 *          and an optional note (lower right), kept up to date at every render.
 *
 * dbs::SliceAnnotation adds its 2D actors to one renderer and observes the
 * renderer's StartEvent: before each render it reads the renderer's camera
 * (parallel projection) and pixel size and
 *  - writes the patient direction of each screen edge (R/L, A/P, S/I; two
 *    letters, dominant first, when the edge is oblique by more than 22.5
 *    degrees to every axis), so the letters are right for any camera and any
 *    display convention;
 *  - sizes the scale bar: the longest of 1, 2, 5, 10, 20, 50, 100 mm that
 *    fits in a quarter of the viewport width, drawn at the lower left with
 *    its length written above it.
 * The quad view and the trajectory view share it, and the tissue window,
 * image placement and window-to-PNG writing below (one place for each
 * concept).
 */
#ifndef dbsViewAnnotation_h
#define dbsViewAnnotation_h

#include "vtkNew.h"
#include "vtkSmartPointer.h"

#include <string>

class vtkActor2D;
class vtkCallbackCommand;
class vtkObject;
class vtkPoints;
class vtkRenderer;
class vtkTextActor;

class vtkImageData;
class vtkMatrix4x4;
class vtkRenderWindow;

namespace dbs
{
/// The grey window of a head image from robust percentiles of its tissue:
/// the voxels above `backgroundFraction` of the way from the minimum to the
/// 99.5th percentile are the tissue; `window` gets their `lowPercentile` and
/// `highPercentile` (0-100). At most about 2 million voxels are sampled
/// (every k-th). A constant image gets [v, v + 1].
void TissueWindow(vtkImageData* image, double lowPercentile, double highPercentile,
  double backgroundFraction, double window[2]);

/// The matrix that places an axis-aligned copy of `image` (origin 0,
/// identity direction) in world mm: its direction and origin.
void ImagePlacement(vtkImageData* image, vtkMatrix4x4* placement);

/// The patient-direction letters of a world direction (RAS): "R", "A", "S",
/// "L", "P", "I", or two of them (dominant first) when the second component
/// exceeds sin(22.5 degrees).
std::string OrientationLetters(const double direction[3]);

/// Writes the window's back buffer (RGB) as a PNG at `path`, atomically
/// (dbs::AtomicFile); false with `error` (one line) on failure. The caller
/// renders first.
bool WriteWindowPNG(vtkRenderWindow* window, const std::string& path, std::string& error);

class SliceAnnotation
{
public:
  SliceAnnotation();
  ~SliceAnnotation();
  SliceAnnotation(const SliceAnnotation&) = delete;
  SliceAnnotation& operator=(const SliceAnnotation&) = delete;

  /// Adds the actors to `renderer` (removing them from the previous one).
  void Attach(vtkRenderer* renderer);
  /// Removes the actors and the observer.
  void Detach();

  void SetCaption(const std::string& text, const double rgb[3]);
  /// A note at the lower right (e.g. the display convention); "" for none.
  void SetNote(const std::string& text);

  /// Recomputes letters and scale bar from the renderer's camera and size.
  void Update();

  /// The letters now shown: 0 left, 1 right, 2 top, 3 bottom.
  std::string GetLetter(int edge) const;
  /// The scale bar's length (mm) now shown.
  double GetScaleBarLength() const { return this->BarLength; }

private:
  static void OnStart(vtkObject*, unsigned long, void* self, void*);

  vtkRenderer* Renderer = nullptr; // not owned: the renderer owns the actors
  vtkNew<vtkCallbackCommand> Observer;
  unsigned long Tag = 0;
  vtkSmartPointer<vtkTextActor> Caption;
  vtkSmartPointer<vtkTextActor> Note;
  vtkSmartPointer<vtkTextActor> Letters[4];
  vtkSmartPointer<vtkActor2D> Bar;
  vtkSmartPointer<vtkPoints> BarPoints;
  vtkSmartPointer<vtkTextActor> BarLabel;
  double BarLength = 0.0;
};
} // namespace dbs

#endif
