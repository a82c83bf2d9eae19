"""DBSPlan: deep brain stimulation planning on VTK.

The compiled classes (``vtkDBS...``) of every wrapped DBSPlan module are
available directly from this package::

    import dbsplan
    phantom = dbsplan.vtkDBSHeadPhantomSource()

The pure-Python part holds the plan logic: :mod:`dbsplan.case` (case files),
:mod:`dbsplan.pipeline` (``dbsplan run``), :mod:`dbsplan.imageio`,
:mod:`dbsplan.render`, :mod:`dbsplan.report` and :mod:`dbsplan.cli`.
"""
import importlib as _importlib

from . import _build_info

__version__ = _build_info.VERSION

for _name in _build_info.WRAPPED_MODULES:
    _module = _importlib.import_module("." + _name, __name__)
    for _symbol in dir(_module):
        if _symbol.startswith("vtkDBS"):
            globals()[_symbol] = getattr(_module, _symbol)
del _name, _module, _symbol, _importlib
