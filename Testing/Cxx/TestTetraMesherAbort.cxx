// DBSPlan — BSD 3-Clause licence, see LICENSE.
// vtkDBSTetraMesher honours AbortExecute: set by a progress observer between
// CGAL's stages, and set by another thread during the refinement (how an
// interactive host cancels a stale mesh), the mesher stops early with an
// error that says "aborted" and no mesh; the same filter then meshes again.
#include "vtkDBSTestUtilities.h"
#include "vtkDBSTetraMesher.h"

#include "vtkCommand.h"
#include "vtkExecutive.h"
#include "vtkImageData.h"
#include "vtkNew.h"
#include "vtkPointData.h"
#include "vtkSmartPointer.h"
#include "vtkUnsignedCharArray.h"
#include "vtkUnstructuredGrid.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>

namespace
{
/// A ball of label 1 (radius 18 mm) in a 40^3 grid of 1 mm voxels.
vtkSmartPointer<vtkImageData> Ball()
{
  auto image = vtkSmartPointer<vtkImageData>::New();
  const int n = 40;
  image->SetDimensions(n, n, n);
  image->SetOrigin(-19.5, -19.5, -19.5);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 1);
  auto* labels = static_cast<unsigned char*>(image->GetScalarPointer());
  for (int k = 0; k < n; ++k)
  {
    for (int j = 0; j < n; ++j)
    {
      for (int i = 0; i < n; ++i)
      {
        const double x = i - 19.5, y = j - 19.5, z = k - 19.5;
        labels[(k * n + j) * n + i] = std::sqrt(x * x + y * y + z * z) <= 18.0 ? 1 : 0;
      }
    }
  }
  return image;
}

class AbortAtStage : public vtkCommand
{
public:
  static AbortAtStage* New() { return new AbortAtStage; }
  void Execute(vtkObject* caller, unsigned long, void* data) override
  {
    if (*static_cast<double*>(data) >= this->At)
    {
      static_cast<vtkAlgorithm*>(caller)->SetAbortExecute(1);
    }
  }
  double At = 1.0;
};

/// Raises Flag when the mesher reports its initial points (progress 0.1):
/// the refinement starts.
class RefinementStarted : public vtkCommand
{
public:
  static RefinementStarted* New() { return new RefinementStarted; }
  void Execute(vtkObject*, unsigned long, void* data) override
  {
    if (*static_cast<double*>(data) >= 0.1)
    {
      this->Flag.store(true);
    }
  }
  std::atomic<bool> Flag{ false };
};

double Seconds(std::chrono::steady_clock::time_point start)
{
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}
}

int TestTetraMesherAbort(int, char*[])
{
  auto ball = Ball();
  vtkNew<dbstest::MessageCollector> messages;
  vtkNew<vtkDBSTetraMesher> mesher;
  messages->Watch(mesher);
  mesher->SetInputData(ball);
  // Fine enough that the refinement takes a while; no optimisers (they run
  // to their end once started, see the class documentation). Under the
  // sanitizer build (DBSPLAN_SANITIZE set, Documentation/Reliability.md) the
  // instrumented CGAL runs several times slower: cells twice as large (about
  // 8 x fewer), still seconds of refinement to interrupt.
  const bool sanitized = std::getenv("DBSPLAN_SANITIZE") != nullptr;
  const double size = sanitized ? 1.6 : 0.8;
  const vtkIdType minimumCells = sanitized ? 1500 : 10000;
  mesher->SetCellSize(size);
  mesher->SetFacetSize(size);
  mesher->SetFacetDistance(sanitized ? 0.1 : 0.05);
  mesher->SetPerturb(false);
  mesher->SetExude(false);

  auto start = std::chrono::steady_clock::now();
  DBS_CHECK(mesher->GetExecutive()->Update() == 1, "the full mesh is made");
  const double full = Seconds(start);
  const vtkIdType cells = mesher->GetOutput()->GetNumberOfCells();
  const double refinement = mesher->GetRefinementTime();
  DBS_CHECK(cells > minimumCells, "a fine mesh (" << cells << " cells)");
  std::cout << "full mesh: " << cells << " cells in " << full << " s (refinement " << refinement
            << " s)" << std::endl;

  // Between stages: an observer aborts at the "initial points" report (0.1).
  vtkNew<AbortAtStage> observer;
  observer->At = 0.1;
  const unsigned long tag = mesher->AddObserver(vtkCommand::ProgressEvent, observer);
  mesher->Modified();
  DBS_CHECK(mesher->GetExecutive()->Update() == 0, "aborted between stages fails");
  DBS_CHECK(messages->ErrorContains("aborted") && messages->ErrorContains("initial points"),
    "says aborted at the initial points");
  DBS_CHECK(mesher->GetOutput()->GetNumberOfCells() == 0, "no mesh after an abort");
  mesher->RemoveObserver(tag);

  // During the refinement: once the mesher reports the initial points (the
  // refinement starts), another thread sets AbortExecute after a tenth of the
  // full run's refinement time; the mesher must return well before the
  // refinement would have ended.
  vtkNew<RefinementStarted> started;
  const unsigned long startedTag = mesher->AddObserver(vtkCommand::ProgressEvent, started);
  mesher->Modified();
  const double delay = 0.1 * refinement;
  std::chrono::steady_clock::time_point cancelled;
  std::thread canceller([&] {
    while (!started->Flag.load())
    {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    cancelled = std::chrono::steady_clock::now();
    mesher->SetAbortExecute(1);
  });
  const int status = mesher->GetExecutive()->Update();
  canceller.join();
  const double latency = Seconds(cancelled);
  mesher->RemoveObserver(startedTag);
  std::cout << "cancelled " << delay << " s into the refinement (" << refinement
            << " s in full): returned " << latency << " s later" << std::endl;
  DBS_CHECK(status == 0, "aborted from another thread fails");
  DBS_CHECK(messages->ErrorContains("during the refinement"), "says aborted during the refinement");
  DBS_CHECK(latency < 0.5 * refinement, "stopped early (" << latency << " s after the abort, "
                                                         << refinement << " s of refinement)");
  DBS_CHECK(mesher->GetOutput()->GetNumberOfCells() == 0, "no mesh after an abort");

  mesher->Modified();
  DBS_CHECK(mesher->GetExecutive()->Update() == 1, "meshes again after an abort");
  DBS_CHECK(mesher->GetOutput()->GetNumberOfCells() == cells, "the same mesh as before");
  return dbstest::Summary("TestTetraMesherAbort");
}

int main(int argc, char* argv[])
{
  return TestTetraMesherAbort(argc, argv);
}
