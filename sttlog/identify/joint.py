"""The joint distribution of the identified coefficients: a_psi, a_beta and delta_max.

a_psi and a_beta come from two regressions on the same deflection (eqs. 17-18,
:func:`sttlog.identify.core.identify`). Their errors are correlated: the deflection noise
and the lag correction enter both fits, and a heading error enters both the yaw rate
(where it is derived from psi) and the sideslip. Their covariance is the off-diagonal
block of the stacked sandwich (HAC) estimator over the samples the two fits share::

    g_t = [e1_t, x_t e1_t, e2_t, x_t e2_t]           (e1, e2: the OLS residuals)
    Omega = G(0) + sum_{k=1}^{L} (1 - k/(L+1)) (G(k) + G(k)')   (Bartlett, G(k) = sum g_t g_{t-k}')
    cov = B Omega B',   B = blockdiag((X'X)^-1, (X'X)^-1)

with L the larger of the two fits' HAC bandwidths. Only the correlation of the slopes is
taken from it; the variances stay those of each fit's own interval, so the joint
distribution agrees with the intervals of coefficients.json.

delta_max, when it is the observed 99.5th percentile of |delta_r| (no configured value),
is uncertain too: its standard error combines a moving-block bootstrap of the percentile
(blocks of 0.1 s) with the deflection noise (the percentile of a noisy deflection at its
limit lies a few noise standard deviations from the limit, a bias the bootstrap does not
see), ``se = sqrt(se_boot^2 + sigma_noise^2)``. A configured delta_max is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.core import DELTA_MAX_OBSERVED, DELTA_MAX_PERCENTILE
from sttlog.identify.hac import long_run_sum_of_series
from sttlog.identify.result import Identification
from sttlog.jit import njit
from sttlog.jsonsafe import json_num

FloatArray = NDArray[np.float64]

#: Block length of the delta_max bootstrap, s.
BOOT_BLOCK_S = 0.1
#: Bootstrap replications of the delta_max percentile.
BOOT_REPS = 200
#: Only values of |delta_r| above this percentile can be a replication's 99.5th percentile.
PREFILTER_PERCENTILE = 99.0


@dataclass(frozen=True)
class JointCoefficients:
    """Mean and covariance of (a_psi, a_beta, delta_max) as identified.

    Attributes
    ----------
    mean : (3,) a_psi (1/s), a_beta (rad/rad), delta_max (rad).
    cov : (3, 3) covariance; a row and column of zeros for a value without uncertainty
        (a_beta not identified, delta_max configured).
    corr_psi_beta : float or None, correlation of the a_psi and a_beta estimates (stacked
        HAC); None when a_beta was not identified.
    n_common : int, samples both fits share (0 without a_beta).
    delta_max_stderr : float, standard error of delta_max, rad (0 when configured).
    """

    mean: FloatArray
    cov: FloatArray
    corr_psi_beta: float | None
    n_common: int
    delta_max_stderr: float

    def to_json(self) -> dict[str, object]:
        """The record of the joint distribution (plain JSON types)."""
        sd = np.sqrt(np.maximum(np.diag(self.cov), 0.0))
        return {
            "order": ["a_psi", "a_beta", "delta_max"],
            "mean": [json_num(float(v)) for v in self.mean],
            "stderr": [json_num(float(v)) for v in sd],
            "cov": [[json_num(float(v)) for v in row] for row in self.cov],
            "corr_a_psi_a_beta": json_num(self.corr_psi_beta),
            "n_common_samples": self.n_common,
        }


def slope_correlation(x: FloatArray, y1: FloatArray, y2: FloatArray, lags: int) -> float:
    """Correlation of the OLS slopes of y1 on x and y2 on x (same samples, time order),
    from the stacked Bartlett HAC sandwich (module docstring).

    The scores ``g = (e1, x e1, e2, x e2)`` are the one (n, 4) array formed (a 10-h log:
    58 MB); the design matrix [1, x] enters only through its sums.
    """
    x = np.asarray(x, float)
    n = x.size
    sx = float(x.sum())
    xtx_inv = np.linalg.inv(np.array([[float(n), sx], [sx, float(x @ x)]]))
    g = np.empty((n, 4))
    for j, y in ((0, np.asarray(y1, float)), (2, np.asarray(y2, float))):
        c0, c1 = xtx_inv @ np.array([float(y.sum()), float(x @ y)])
        e = g[:, j]
        np.multiply(x, -c1, out=e)
        e += y
        e -= c0  # the residual y - c0 - c1 x
        np.multiply(x, e, out=g[:, j + 1])
    omega = long_run_sum_of_series(g, max(0, min(lags, n - 1)))
    B = np.zeros((4, 4))
    B[:2, :2] = xtx_inv
    B[2:, 2:] = xtx_inv
    cov = B @ omega @ B.T
    den = math.sqrt(cov[1, 1] * cov[3, 3])
    return float(np.clip(cov[1, 3] / den, -1.0, 1.0)) if den > 0 else 0.0


@njit(cache=True, nogil=True)
def _block_percentile(high: FloatArray, cum: NDArray[np.int64], starts: NDArray[np.int64],
                      block: int, n: int, q: float, buf: FloatArray) -> float:
    """The ``q``-th percentile (numpy's linear rule) of the moving-block resample made of
    the blocks ``a[s : s + block]`` (``s`` in ``starts``, the last block cut at ``n``
    values), from the values above a threshold only: ``high`` holds them in row order,
    ``cum[i]`` how many of them lie before row ``i``. NaN when the percentile falls
    below the threshold (the caller then takes the whole resample)."""
    h = 0
    left = n
    for s in starts:
        take = min(block, left)
        left -= take
        for j in range(cum[s], cum[s + take]):
            buf[h] = high[j]
            h += 1
        if left == 0:
            break
    pos = q / 100.0 * (n - 1)
    lo = math.floor(pos)
    k = lo - (n - h)  # rank of the lower neighbour among the high values
    if k < 0:
        return math.nan
    # the k-th and the next value of the sorted high values, by selection (O(h), not a
    # sort): after the partition vals[k] is in place and every later value is >= it
    vals = np.partition(buf[:h], k)
    v_k = vals[k]
    v_next = np.min(vals[k + 1:h]) if k + 1 < h else v_k
    return float(v_k + (v_next - v_k) * (pos - lo))


def delta_max_stderr(delta_r: FloatArray, dt: float, noise_std: float,
                     seed: int = 0) -> float:
    """Standard error (rad) of the observed 99.5th percentile of |delta_r|: moving-block
    bootstrap (blocks of :data:`BOOT_BLOCK_S`) and the deflection noise in quadrature.

    Each replication is ``ceil(n / block)`` blocks of ``block`` consecutive samples (block
    starts drawn uniformly, the last block cut so that the replication holds ``n``
    values), and its percentile is numpy's (linear interpolation). Only the values above
    the 99th percentile of the log can be the 99.5th percentile of a replication, so each
    replication gathers just those (:func:`_block_percentile`, a compiled loop); a
    replication whose percentile falls below them (never seen) is computed whole. No
    (replications x n) array is formed: memory stays O(n).
    """
    a = np.abs(np.asarray(delta_r, float))
    a = a[np.isfinite(a)]
    n = a.size
    if n < 20:
        return math.inf
    block = max(1, min(n, round(BOOT_BLOCK_S / dt))) if dt > 0 else 1
    n_blocks = math.ceil(n / block)
    rng = np.random.default_rng(seed)
    cut = float(np.percentile(a, PREFILTER_PERCENTILE))
    above = a >= cut  # ties at the cut too (a surface held at its stop): see below
    high = a[above]
    cum = np.concatenate([[0], np.cumsum(above)]).astype(np.int64)
    buf = np.empty(n)
    reps = np.empty(BOOT_REPS)
    offsets = np.arange(block)
    for r in range(BOOT_REPS):
        starts = rng.integers(0, n - block + 1, size=n_blocks)
        v = _block_percentile(high, cum, starts, block, n,
                              DELTA_MAX_PERCENTILE, buf)
        if not math.isfinite(v):  # the percentile lies below the prefilter: the whole resample
            idx = (starts[:, None] + offsets[None, :]).ravel()[:n]
            v = float(np.percentile(a[idx], DELTA_MAX_PERCENTILE))
        reps[r] = v
    return float(math.sqrt(float(np.var(reps, ddof=1)) + noise_std**2))


def joint_coefficients(ident: Identification) -> JointCoefficients:
    """The joint distribution of ``ident``'s a_psi, a_beta and delta_max.

    Needs ``ident.data`` (kept by :func:`~sttlog.identify.core.identify`) for the
    correlation and the delta_max bootstrap; without it the coefficients are taken as
    independent and a configured-or-not delta_max as exact.
    """
    sd_psi = ident.a_psi.stderr
    b = ident.a_beta
    sd_beta = b.stderr if b is not None else 0.0
    mean = np.array([ident.a_psi.value, b.value if b is not None else math.nan,
                     ident.delta_max])
    corr: float | None = None
    n_common = 0
    sd_d = 0.0
    d = ident.data
    beta_rows = d.beta_rows if d is not None else None
    if d is not None and b is not None and beta_rows is not None and d.beta_fit is not None:
        rows = beta_rows[d.selected[beta_rows]]  # the rows common to both fits
        reg = d.regressors
        # the beta the fit used: from the logged wind, or from the flight's own wind
        beta = d.beta if d.beta is not None else reg.beta
        assert beta is not None
        x, y1, y2 = d.delta_eff[rows], reg.psi_dot[rows], beta[rows]
        ok = np.isfinite(x) & np.isfinite(y1) & np.isfinite(y2)
        n_common = int(ok.sum())
        if n_common >= 10 and float(np.ptp(x[ok])) > 0:
            lags = max(d.psi_fit.maxlags, d.beta_fit.maxlags)
            corr = slope_correlation(x[ok], y1[ok], y2[ok], lags)
    elif b is not None:
        corr = 0.0
    if d is not None and ident.delta_max_source == DELTA_MAX_OBSERVED:
        sd_d = delta_max_stderr(d.regressors.delta_r, d.regressors.dt, ident.deflection_noise)
    cov = np.zeros((3, 3))
    cov[0, 0] = sd_psi**2
    cov[1, 1] = sd_beta**2
    cov[0, 1] = cov[1, 0] = (corr or 0.0) * sd_psi * sd_beta
    cov[2, 2] = sd_d**2
    return JointCoefficients(mean, cov, corr, n_common, sd_d)
