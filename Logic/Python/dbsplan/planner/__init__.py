# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""The planning window of ``./dbsplan plan CASE.json``.

:mod:`.document` (the plan being edited and saving it), :mod:`.overlay`
(the live VTA in the views) and :mod:`.jobs` (work in other processes) do
not use Qt; :mod:`.window` is the Qt main window (PyQt5 and VTK's
QVTKRenderWindowInteractor), the only module of the package that imports
Qt. :func:`launch` checks for a display first and loads the window module
only then, so the other commands never load Qt.
"""
import importlib
import os

from ..errors import DBSPlanError


class DisplayError(DBSPlanError, RuntimeError):
    """No display to open the planner window on."""


def display_available() -> bool:
    """True when an X11 or Wayland display is named in the environment (or
    Qt is asked for its offscreen platform, as in tests)."""
    if os.environ.get("QT_QPA_PLATFORM", "").startswith("offscreen"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def launch(case_path, outdir=None) -> int:
    """Opens the planner on `case_path`; returns the Qt exit code. Raises
    DisplayError (one line) when there is no display, before Qt starts."""
    if not display_available():
        raise DisplayError("the planner window needs a display (DISPLAY or WAYLAND_DISPLAY is "
                           "not set); './dbsplan run' and './dbsplan render' work without one")
    # Qt is loaded here, not at import: every other command stays free of it.
    window = importlib.import_module(".window", __name__)
    return window.main(case_path, outdir)
