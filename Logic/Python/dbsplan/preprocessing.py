"""The preprocessing section of a case: its steps as VTK filters, in order.

Each step of ``preprocessing.mri`` / ``preprocessing.ct`` (validated by
:mod:`dbsplan.case`) becomes one vtkDBS filter; see
Documentation/Preprocessing.md for the methods.
"""
from vtkmodules.vtkCommonDataModel import vtkImageData

from .case import PreprocessingStep
from .errors import ErrorCatcher, PreprocessingError, last_line
from .vtkDBSFilters import (vtkDBSAnisotropicDiffusion, vtkDBSHistogramEqualization,
                            vtkDBSPowerLawContrast)


def make_filter(step: PreprocessingStep):
    p = step.parameters
    if step.filter == "anisotropic_diffusion":
        f = vtkDBSAnisotropicDiffusion()
        f.SetNumberOfIterations(p["iterations"])
        f.SetTimeStep(p["time_step"])
        f.SetConductance(p["conductance"])
        f.SetConductanceFunction(0 if p["conductance_function"] == "exponential" else 1)
        f.SetNeighbourhood(p["neighbourhood"])
        f.SetScheme(0 if p["scheme"] == "explicit" else 1)
        f.SetStabilityPolicy(0 if p["stability"] == "split" else 1)
    elif step.filter == "power_law":
        f = vtkDBSPowerLawContrast()
        f.SetGamma(p["gamma"])
        f.SetScale(p["scale"])
        f.SetClampToWindow(p["clamp"])
        if "window" in p:
            f.UseExplicitWindowOn()
            f.SetWindowMinimum(p["window"][0])
            f.SetWindowMaximum(p["window"][1])
        if "output_range" in p:
            f.UseExplicitOutputRangeOn()
            f.SetOutputMinimum(p["output_range"][0])
            f.SetOutputMaximum(p["output_range"][1])
    elif step.filter == "histogram_equalization":
        f = vtkDBSHistogramEqualization()
        f.SetMode({"per_slice": 0, "volume": 1, "clahe": 2}[p["mode"]])
        f.SetSliceAxis(p["slice_axis"])
        f.SetNumberOfLevels(p["levels"])
        f.SetNumberOfBins(p["bins"])
        f.SetClipLimit(p["clip_limit"])
        f.SetTileGridSize(p["tile_grid_size"])
        if "background_threshold" in p:
            f.UseBackgroundThresholdOn()
            f.SetBackgroundThreshold(p["background_threshold"])
    else:
        raise PreprocessingError(f"unknown preprocessing filter '{step.filter}'")
    return f


def diffusion_steps(step: PreprocessingStep, spacing) -> tuple:
    """(time steps, the filter's limit) that an anisotropic_diffusion step
    would run on an image of `spacing` mm: with the explicit scheme and the
    "split" policy, iterations x ceil(time_step / tau_max) (see
    vtkDBSAnisotropicDiffusion::ComputeNumberOfSteps), computed before any work."""
    f = make_filter(step)
    return f.ComputeNumberOfSteps(tuple(float(h) for h in spacing)), f.GetMaximumNumberOfSteps()


def describe(step: PreprocessingStep, f) -> str:
    """One line for the report: the filter, its parameters, what it ran."""
    text = f"{step.filter}(" + ", ".join(f"{k}={v}" for k, v in step.parameters.items()) + ")"
    if isinstance(f, vtkDBSAnisotropicDiffusion):
        text += (f": {f.GetNumberOfExecutedSteps()} steps, explicit limit "
                 f"tau_max = {f.GetMaximumStableTimeStep():.4g}")
    return text


def apply_steps(image: vtkImageData, steps, progress=None):
    """Runs the steps in order; returns the result and one report line per step."""
    lines = []
    current = image
    for number, step in enumerate(steps):
        f = make_filter(step)
        catcher = ErrorCatcher(f)
        if progress:
            progress.watch(f)
        f.SetInputData(current)
        f.Update()
        if catcher.messages:
            raise PreprocessingError(f"step {number} ({step.filter}): {last_line(catcher.messages)}")
        result = vtkImageData()
        result.ShallowCopy(f.GetOutput())
        current = result
        lines.append(describe(step, f))
    return current, lines
