"""JSON of results: one sanitiser, one policy, for every record this distribution writes.

Numpy scalars and arrays become JSON numbers and lists, tuples lists, complex numbers
``[re, im]``, paths strings, string enumerations their values, and a non-finite float (NaN,
+/-inf) ``null``: JSON has no such numbers, and "no value" is what they mean in every record.
"""
from __future__ import annotations

import enum
import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(obj: Any) -> Any:
    """``obj`` with every value JSON can hold as JSON holds it (see the module docstring)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (complex, np.complexfloating)):
        return [to_jsonable(obj.real), to_jsonable(obj.imag)]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_text(obj: Any) -> str:
    """The JSON text of ``obj`` after :func:`to_jsonable` (strict: no NaN literals)."""
    return json.dumps(to_jsonable(obj), indent=1, allow_nan=False) + "\n"
