"""Image-baseline harness for render tests, on VTK's regression machinery.

    window = ...                      # an offscreen vtkRenderWindow of fixed size
    dbsplan.testing.compare_with_baseline(window, "PhantomVolumeLead", threshold=10)

The rendered image is compared with ``Testing/Baseline/<name>.png`` by
vtkTesting (VTK 9.1's image difference: mean per-pixel error after VTK's
small-shift tolerance; 0 means identical, VTK's own tests use 10). On a
failure the rendered image and a difference image are left in the build
tree's ``Testing/Temporary/`` and their paths are in the AssertionError. A
missing baseline fails too, and the message says how to accept the image.
"""
import os
import shutil
from pathlib import Path

from vtkmodules.vtkIOImage import vtkPNGWriter
from vtkmodules.vtkTestingRendering import vtkTesting

from .resources import resource_dir
from .views.offscreen import grabber


def baseline_dir() -> Path:
    if "DBSPLAN_BASELINE_DIR" in os.environ:
        return Path(os.environ["DBSPLAN_BASELINE_DIR"])
    return resource_dir().parent / "Testing" / "Baseline"


def temporary_dir() -> Path:
    path = Path(os.environ.get("DBSPLAN_TEMP_DIR", "Testing/Temporary"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def compare_with_baseline(window, name: str, threshold: float) -> float:
    """Renders `window`, compares it with the baseline `name`; returns the error."""
    baseline = baseline_dir() / f"{name}.png"
    temporary = temporary_dir()
    grab = grabber(window)
    if not baseline.is_file():
        rendered = temporary / f"{name}.png"
        writer = vtkPNGWriter()
        writer.SetInputConnection(grab.GetOutputPort())
        writer.SetFileName(str(rendered))
        writer.Write()
        raise AssertionError(
            f"no baseline image {baseline}; the rendered image is {rendered}. "
            f"Look at it, and if it is right accept it with: cp {rendered} {baseline}")
    testing = vtkTesting()
    for argument in ("-T", str(temporary), "-V", str(baseline)):
        testing.AddArgument(argument)
    testing.SetRenderWindow(window)
    result = testing.RegressionTest(grab, threshold)
    error = testing.GetImageDifference() if hasattr(testing, "GetImageDifference") else float("nan")
    if result != vtkTesting.PASSED:
        rendered = temporary / f"{name}.png"
        difference = temporary / f"{name}.diff.png"
        raise AssertionError(
            f"{name}: image differs from {baseline} by {error:.3g} (threshold {threshold}); "
            f"rendered: {rendered}; difference: {difference}. If the new image is right, "
            f"accept it after looking at both with: cp {rendered} {baseline}")
    return error


def accept(name: str) -> Path:
    """Copies the last rendered image of `name` over its baseline."""
    source = temporary_dir() / f"{name}.png"
    target = baseline_dir() / f"{name}.png"
    shutil.copyfile(source, target)
    return target
