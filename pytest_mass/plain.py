"""Plain Python values for reports, JUnit properties, JSON lines and recording properties.

NumPy scalars break pytest-xdist's report serialisation and rerun's property typing, and JSON has no
NaN or infinity; everything that leaves a run goes through :func:`plain` first.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def plain(obj: Any, *, json_safe: bool = False) -> Any:
    """``obj`` with NumPy scalars and arrays turned into Python ones, recursively through dicts,
    lists and tuples; other objects become ``str``. ``json_safe`` writes NaN/inf as ``"nan"``/``"inf"``."""
    if isinstance(obj, dict):
        return {str(k): plain(v, json_safe=json_safe) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [plain(v, json_safe=json_safe) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        v = float(obj)
        if json_safe and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return v
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)
