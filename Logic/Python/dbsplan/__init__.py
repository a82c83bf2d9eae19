"""DBSPlan: deep brain stimulation planning on VTK.

The compiled classes (``vtkDBS...``) of every wrapped DBSPlan module are
available directly from this package::

    import dbsplan
    phantom = dbsplan.vtkDBSHeadPhantomSource()

The pure-Python part holds the plan logic in layers; a module imports only
from its own layer or lower ones, never in a cycle
(Testing/Python/test_package_layers.py checks it):

0. errors (one base class, DBSPlanError), resources;
1. case (the case schema and FieldOptions), catalogue, tissues (conductivities);
2. imageio, leads, files (atomic writes), meshfiles, progress;
3. preprocessing, skullstrip, meshing, meshquality, field (computation);
4. views: everything that draws (:mod:`dbsplan.views`);
5. pipeline (``dbsplan run``), report, cli, testing.
"""
import importlib as _importlib
import sys as _sys

from . import _build_info

try:
    import vtkmodules.vtkCommonCore  # noqa: F401  (the bindings every wrapped class needs)
except ImportError as _error:
    raise ImportError(
        f"dbsplan needs VTK's Python bindings (vtkmodules), which this interpreter "
        f"({_sys.executable}) does not have ({_error}); on Debian 12 they come with "
        f"python3-vtk9 for /usr/bin/python3 only: run /usr/bin/python3, or ./dbsplan python"
    ) from None

__version__ = _build_info.VERSION

for _name in _build_info.WRAPPED_MODULES:
    _module = _importlib.import_module("." + _name, __name__)
    for _symbol in dir(_module):
        if _symbol.startswith("vtkDBS"):
            globals()[_symbol] = getattr(_module, _symbol)
del _name, _module, _symbol, _importlib, _sys
