"""JSON-safe numbers: the one place that turns NaN and inf into null."""

from __future__ import annotations

import json
import math
from typing import Any


def json_num(v: float | None) -> float | None:
    """``float(v)``, or None for None, NaN and inf (JSON has no NaN)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def clean(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, inf) replaced by None, in nested dicts,
    lists and tuples (tuples become lists, as JSON has them)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean(v) for v in obj]
    return obj


def dumps(obj: Any, **kwargs: Any) -> str:
    """Strict JSON of ``obj`` (``json.dumps`` of :func:`clean`, ``allow_nan=False``): what
    every command prints."""
    return json.dumps(clean(obj), allow_nan=False, **kwargs)
