"""JSON-safe numbers: the one place that turns NaN and inf into null."""

from __future__ import annotations

import math


def json_num(v: float | None) -> float | None:
    """``float(v)``, or None for None, NaN and inf (JSON has no NaN)."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None
