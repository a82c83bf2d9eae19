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
    if "insulation" not in table:
        raise FieldError(f"conductivity table '{path}': tissue 'insulation' is missing")
    return {k: float(v) for k, v in table.items()}
