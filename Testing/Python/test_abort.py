"""AbortExecute on the long filters: a progress observer that sets it (as an
interactive planner cancelling a stale run does) stops the filter early, with
an error that says "aborted" and no output; the same filter then runs to the
end again. (The field solver's abort between CG iterations is tested in
Testing/Cxx/TestFieldSolver.cxx.)"""
from vtkmodules.util.misc import calldata_type
from vtkmodules.util.vtkConstants import VTK_STRING

from dbsplan.vtkDBSFilters import (vtkDBSAnisotropicDiffusion, vtkDBSHeadPhantomSource,
                                   vtkDBSSkullStrip)


def phantom_mri():
    p = vtkDBSHeadPhantomSource()
    p.SetDimensions(64, 64, 64)
    p.SetSpacing(3.2, 3.2, 3.2)
    p.Update(vtkDBSHeadPhantomSource.MRIPort)
    return p.GetOutput(vtkDBSHeadPhantomSource.MRIPort)


class Abort:
    """Sets AbortExecute once progress reaches `at`; collects error messages."""

    def __init__(self, algorithm, at):
        self.at = at
        self.errors = []
        self.progress = []
        self.tags = [algorithm.AddObserver("ProgressEvent", self.on_progress),
                     algorithm.AddObserver("ErrorEvent", self.on_error)]

    def on_progress(self, algorithm, _event):
        self.progress.append(algorithm.GetProgress())
        if algorithm.GetProgress() >= self.at:
            algorithm.SetAbortExecute(1)

    @calldata_type(VTK_STRING)
    def on_error(self, _object, _event, message):
        self.errors.append(message)

    def remove(self, algorithm):
        for tag in self.tags:
            algorithm.RemoveObserver(tag)


def test_skull_strip_stops_after_the_step_in_progress():
    strip = vtkDBSSkullStrip()
    strip.SetInputData(phantom_mri())
    abort = Abort(strip, 0.2)
    assert strip.GetExecutive().Update() == 0
    assert any("aborted" in e and "step 2" in e for e in abort.errors), abort.errors
    assert max(abort.progress) < 0.3, "stopped after step 2 (progress 0.2)"
    assert strip.GetOutput().GetNumberOfPoints() == 0, "no mask after an abort"
    abort.remove(strip)
    strip.Modified()
    assert strip.GetExecutive().Update() == 1
    assert strip.GetOutput().GetNumberOfPoints() == 64 ** 3


def test_diffusion_stops_between_steps():
    diffusion = vtkDBSAnisotropicDiffusion()
    diffusion.SetInputData(phantom_mri())
    diffusion.SetNumberOfIterations(20)
    abort = Abort(diffusion, 0.1)
    assert diffusion.GetExecutive().Update() == 0
    assert any("aborted" in e for e in abort.errors), abort.errors
    executed = diffusion.GetNumberOfExecutedSteps()
    assert 0 < executed < 20, executed
    assert diffusion.GetOutput().GetNumberOfPoints() == 0, "no half-diffused image"
    abort.remove(diffusion)
    diffusion.Modified()
    assert diffusion.GetExecutive().Update() == 1
    assert diffusion.GetNumberOfExecutedSteps() >= 20
