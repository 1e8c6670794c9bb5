"""JSON as RFC 8259 defines it, for every `--json` of the coman tools and the files they
write.  Python's json module writes NaN and Infinity as bare `NaN` / `Infinity`, which are
not JSON and which strict parsers (jq, JavaScript, Go, ...) refuse; an undefined number
(0/0, a metric of an empty selection) is written as null instead.  numpy scalars and
arrays become plain numbers and lists."""
from __future__ import annotations

import json
import math

import numpy as np


def finite(obj):
    """obj with every non-finite float replaced by None and numpy values made plain."""
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def dumps(obj, **kwargs) -> str:
    """json.dumps of finite(obj); raises ValueError if anything non-finite is left."""
    return json.dumps(finite(obj), allow_nan=False, **kwargs)
