"""Sample selection and noise diagnostics of the deflection signal.

Quasi-steady samples (paper assumption 4: eqs. 17-18 hold when the vehicle has
settled to the current deflection) are those where the lag-corrected deflection
changes slowly: |d delta_eff / dt| <= threshold.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.regressors import sg_derivative

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Default quasi-steady threshold, as a fraction of delta_max per second.
DEFAULT_RATE_FRACTION = 0.5


def quasi_steady(
    delta_eff: FloatArray, dt: float, threshold: float
) -> tuple[BoolArray, FloatArray]:
    """Mask of samples with |d delta_eff/dt| <= ``threshold`` (rad/s) and the rate itself.

    Parameters
    ----------
    delta_eff : (n,) rad, lag-corrected deflection.
    dt : s, sample interval.
    threshold : rad/s.

    Returns
    -------
    mask : (n,) bool
    rate : (n,) rad/s, Savitzky-Golay derivative of ``delta_eff`` (NaN in gaps).
    """
    rate = sg_derivative(delta_eff, dt)
    with np.errstate(invalid="ignore"):
        mask = np.abs(rate) <= threshold
    return mask & np.isfinite(delta_eff), rate


def white_noise_std(x: FloatArray) -> float:
    """Standard deviation (units of x) of white noise on a smooth signal.

    From the second differences, d2 = x[k+1] - 2 x[k] + x[k-1], whose variance is
    6 sigma^2 for white noise; the median absolute deviation makes steps and spikes
    of the underlying signal irrelevant.
    """
    x = np.asarray(x, dtype=float)
    d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
    d2 = d2[np.isfinite(d2)]
    if d2.size < 10:
        return 0.0
    mad = float(np.median(np.abs(d2 - np.median(d2))))
    return 1.4826 * mad / math.sqrt(6.0)
