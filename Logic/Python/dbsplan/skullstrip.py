"""Skull stripping of T1 MRI from Python: vtkDBSSkullStrip with errors as exceptions.

:func:`strip` runs the filter (Documentation/SkullStrip.md) and returns the
brain mask, the masked MRI and the thresholds it used; a failure raises
:class:`SkullStripError` with the filter's one-line message (which step
failed, the thresholds, what to try). `dbsplan strip` and the pipeline's
``brain_mask`` / ``brain`` outputs use it.
"""
from dataclasses import dataclass, field
from typing import Dict, Optional

from vtkmodules.vtkCommonDataModel import vtkImageData

from .errors import ErrorCatcher, SkullStripError, last_line
from .vtkDBSFilters import vtkDBSSkullStrip


@dataclass
class StripResult:
    mask: vtkImageData
    brain: vtkImageData
    low_threshold: float
    high_threshold: float
    statistics: Dict[str, float]
    volume_ml: float
    step_seconds: Dict[str, float]
    steps: Dict[int, vtkImageData] = field(default_factory=dict)


#: Filter properties that callers may set, by their keyword names.
OPTIONS = {
    "bridge_erosion_mm": "BridgeErosionSize",
    "connection_erosion_mm": "ConnectionErosionSize",
    "max_slice_hole_mm2": "MaximumSliceHoleArea",
    "minimum_erosion_voxels": "MinimumErosionRadius",
    "reconstruction_margin_mm": "ReconstructionMargin",
    "low_sigmas": "LowSigmas",
    "high_sigmas": "HighSigmas",
    "minimum_brain_ml": "MinimumBrainVolume",
    "maximum_brain_ml": "MaximumBrainVolume",
}


def strip(image: vtkImageData, statistics: Optional[Dict[str, float]] = None,
          keep_steps: bool = False, progress=None, **options) -> StripResult:
    """Skull-strips `image` (a T1 MRI). `statistics` may give
    ventricle_mean, ventricle_sigma, white_mean, white_sigma (all four)
    instead of estimating them; `options` are the keywords of OPTIONS."""
    f = vtkDBSSkullStrip()
    catcher = ErrorCatcher(f)
    # The executive repeats a failure as "returned failure for request" with a
    # dump of the request; the filter's own message says it better.
    ErrorCatcher(f.GetExecutive())
    f.SetInputData(image)
    for key, value in options.items():
        if key not in OPTIONS:
            raise TypeError(f"unknown skull-strip option {key!r} (allowed: {', '.join(OPTIONS)})")
        setter = getattr(f, "Set" + OPTIONS[key])
        setter(int(value) if key == "minimum_erosion_voxels" else float(value))
    if statistics:
        f.AutomaticStatisticsOff()
        f.SetVentricleMean(statistics["ventricle_mean"])
        f.SetVentricleSigma(statistics["ventricle_sigma"])
        f.SetWhiteMatterMean(statistics["white_mean"])
        f.SetWhiteMatterSigma(statistics["white_sigma"])
    f.SetKeepSteps(keep_steps)
    if progress is not None:
        progress.watch(f)
    f.Update()
    if catcher.messages or f.GetMaskOutput().GetNumberOfPoints() == 0:
        reason = last_line(catcher.messages) if catcher.messages else "no mask was produced"
        raise SkullStripError(reason)
    mask, brain = vtkImageData(), vtkImageData()
    mask.ShallowCopy(f.GetMaskOutput())
    brain.ShallowCopy(f.GetBrainOutput())
    steps = {}
    if keep_steps:
        for s in range(1, vtkDBSSkullStrip.NumberOfSteps + 1):
            steps[s] = f.GetStepOutput(s)
    names = ["statistics"] + [vtkDBSSkullStrip.GetStepName(s) for s in range(1, 8)] + ["outputs"]
    return StripResult(
        mask=mask, brain=brain,
        low_threshold=f.GetLowThreshold(), high_threshold=f.GetHighThreshold(),
        statistics={"ventricle_mean": f.GetEstimatedVentricleMean(),
                    "ventricle_sigma": f.GetEstimatedVentricleSigma(),
                    "grey_mean": f.GetEstimatedGreyMatterMean(),
                    "white_mean": f.GetEstimatedWhiteMatterMean(),
                    "white_sigma": f.GetEstimatedWhiteMatterSigma()},
        volume_ml=f.GetBrainVolume(),
        step_seconds={names[i]: f.GetStepSeconds(i) for i in range(9)},
        steps=steps)
