"""Strict JSON for every file qp_servo writes: no ``NaN`` or ``Infinity`` tokens (which
JSON does not have), ``null`` where a number is undefined.

A metric that is undefined for a run (a mean over no steps, a run that never settled)
is ``None`` already; a NaN or infinity that reaches here is written as ``null`` too,
never as the bare ``NaN`` Python's :mod:`json` writes by default.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float (also inside lists and dicts) as None, and
    NumPy scalars and arrays as Python values."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(v) for v in value]
    if isinstance(value, np.ndarray):
        return finite_or_none(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """Strict JSON text of ``value`` (:func:`finite_or_none`, ``allow_nan=False``)."""
    return json.dumps(finite_or_none(value), allow_nan=False, **kwargs)


def write_json(path: str | Path, value: Any, indent: int = 2, **kwargs: Any) -> Path:
    """Write ``value`` as strict JSON (and a final newline) to ``path``; ``kwargs`` go to
    :func:`json.dumps` (e.g. ``default=str``)."""
    path = Path(path)
    path.write_text(dumps(value, indent=indent, **kwargs) + "\n")
    return path
