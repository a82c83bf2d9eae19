# DBSPlan — BSD 3-Clause licence, see LICENSE.
"""Tissue conductivity tables: ``Resources/Conductivity/*.json`` (S/m, tissue
name -> value; ``default.json`` unless a case names another).

A table is checked when it is read: an object ``tissues`` of numbers >= 0
that names ``insulation``. The case validation reads it (a bad table or
tissue name fails before anything runs) and the field solve uses it.
"""
from pathlib import Path
from typing import Dict

import numpy as np

from .errors import FieldError
from .resources import load_json, resource


#: S/m: the values a conducting tissue may have (0 is a non-conductor).
CONDUCTIVITY_RANGE = (1e-4, 100.0)


def conductivities(path=None) -> Dict[str, float]:
    """The conductivity table (tissue name -> S/m)."""
    path = Path(path) if path else resource("Conductivity", "default.json")
    try:
        data = load_json(path)
    except (OSError, ValueError) as error:
        raise FieldError(f"conductivity table '{path}': {error}") from None
    table = data.get("tissues") if isinstance(data, dict) else None
    if not isinstance(table, dict) or not table:
        raise FieldError(f"conductivity table '{path}': expected an object 'tissues' "
                         "(tissue name -> S/m)")
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0 \
                or not np.isfinite(value):
            raise FieldError(f"conductivity table '{path}': '{name}' is {value!r}; "
                             "expected a number >= 0 S/m")
        # 0 marks a non-conductor; a conducting tissue lies in a range that
        # holds every biological tissue (bone ~0.01, CSF ~1.8 S/m) with
        # margin: 1e12 S/m gave a 0 ohm contact, 1e-9 an "impedance" of 1e11.
        low, high = CONDUCTIVITY_RANGE
        if value != 0 and not low <= value <= high:
            raise FieldError(f"conductivity table '{path}': '{name}' is {value!r} S/m; "
                             f"expected 0 (non-conducting) or a value in [{low:g}, {high:g}] S/m")
    if "insulation" not in table:
        raise FieldError(f"conductivity table '{path}': tissue 'insulation' is missing")
    return {k: float(v) for k, v in table.items()}
