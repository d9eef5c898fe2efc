"""Angle wrapping: the one place for it.

All angles are radians. ``wrap_2pi`` is the paper's M(x) (Nomenclature): the
representative of x modulo 2 pi in [0, 2 pi). The scalar functions are compiled with
numba (:mod:`sttlog.jit`) so that the compiled planners use the same code; they can be
called from Python as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sttlog.jit import njit

TWO_PI = 2.0 * math.pi


def _wrap_2pi(a: float) -> float:
    """Return ``a`` mapped to [0, 2 pi) (the paper's M(x))."""
    r = a - TWO_PI * math.floor(a / TWO_PI)
    # floor rounding can leave r == 2 pi (tiny negative a) or r slightly below 0
    if r >= TWO_PI or r < 0.0:
        r = 0.0
    return r


#: ``a`` mapped to [0, 2 pi) (the paper's M(x)); compiled (:mod:`sttlog.jit`).
wrap_2pi: Callable[[float], float] = njit(cache=True)(_wrap_2pi)


def _wrap_pi_scalar(a: float) -> float:
    """Return ``a`` mapped to [-pi, pi)."""
    return wrap_2pi(a + math.pi) - math.pi


#: ``a`` mapped to [-pi, pi); compiled (:mod:`sttlog.jit`).
wrap_pi_scalar: Callable[[float], float] = njit(cache=True)(_wrap_pi_scalar)


def wrap_pi(a: ArrayLike) -> NDArray[np.float64] | float:
    """Return ``a`` mapped to [-pi, pi). Works on scalars and arrays."""
    out = (np.asarray(a, dtype=float) + math.pi) % TWO_PI - math.pi
    return float(out) if np.ndim(out) == 0 else out


def unwrap(a: ArrayLike) -> NDArray[np.float64]:
    """Unwrap a sequence of angles (rad) so successive samples differ by less than pi.

    NaNs are kept in place and do not break the unwrapping of the finite samples.
    """
    arr = np.asarray(a, dtype=float)
    out = np.full_like(arr, np.nan)
    ok = np.isfinite(arr)
    if ok.any():
        out[ok] = np.unwrap(arr[ok])
    return out
