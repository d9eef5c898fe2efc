"""The tail probabilities and quantiles of the identification's tests and intervals.

* :data:`Z95`: the standard normal's 0.975 quantile (two-sided 95 % intervals);
* :func:`chi2_sf`: the chi-square survival function for whole degrees of freedom, in closed
  form (the tests have 1, 2 or ``2 (k - 1)`` degrees of freedom);
* :func:`t_quantile`: Student's t quantile, by the Cornish-Fisher expansion for many degrees
  of freedom (every fit of a flight log has thousands), scipy's below that.

Why not scipy.special throughout: importing it costs about 0.2 s of every analysis' start-up
(scipy's array-API layer), more than the identification of a short log, for three functions
that have exact closed forms (the chi-square tail for whole degrees of freedom) or an
expansion that is exact in double precision where it is used. tests/test_distributions.py
checks both against scipy.special over their ranges.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

#: Standard normal 0.975 quantile: the half-width of a 95 % interval, in standard errors.
Z95 = 1.959963984540054

#: Degrees of freedom from which :func:`t_quantile` uses the Cornish-Fisher expansion: its
#: first omitted term is below 1e-14 of the quantile there (p in [0.5, 0.9995]).
T_EXPANSION_MIN_DF = 1000.0


def chi2_sf(x: float, dof: int) -> float:
    """P(X > x) for X chi-square with ``dof`` (whole, >= 1) degrees of freedom.

    Closed forms (Abramowitz & Stegun 26.4.4-26.4.5): with m = dof // 2 and y = x / 2,
    even dof: ``exp(-y) sum_{i<m} y^i / i!``; odd dof: ``erfc(sqrt(y)) + exp(-y)
    sum_{i<m} y^(i+1/2) / Gamma(i + 3/2)``. The terms are summed in logarithms (no
    overflow for large x or dof) with ``math.fsum``.
    """
    if dof < 1 or int(dof) != dof:
        raise ValueError(f"chi2_sf: dof must be a whole number >= 1, not {dof!r}")
    if math.isnan(x):
        return math.nan
    if x <= 0.0:
        return 1.0
    if math.isinf(x):
        return 0.0
    dof = int(dof)
    y = 0.5 * x
    m = dof // 2
    if dof % 2 == 0:
        i = np.arange(m, dtype=float)
        head = 0.0
        log_gamma = np.concatenate(([0.0], np.cumsum(np.log(i[1:])))) if m else i
    else:
        i = np.arange(m, dtype=float) + 0.5
        head = math.erfc(math.sqrt(y))
        # Gamma(i + 3/2) = Gamma(3/2) prod_{j=1..i} (j + 1/2)
        log_gamma = (math.lgamma(1.5) + np.concatenate(([0.0], np.cumsum(np.log(i[1:])))))[:m]
    terms = np.exp(-y + i * math.log(y) - log_gamma)
    return min(1.0, math.fsum([head, *terms.tolist()]))


def t_quantile(df: float, p: float) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom.

    For ``df >= T_EXPANSION_MIN_DF`` the Cornish-Fisher expansion about the normal quantile
    z to the fourth order in 1/df (Abramowitz & Stegun 26.7.5); below it, scipy's
    ``stdtrit`` (imported then).
    """
    if not 0.0 < p < 1.0:
        raise ValueError(f"t_quantile: p must be in (0, 1), not {p!r}")
    if not df > 0.0:
        raise ValueError(f"t_quantile: df must be > 0, not {df!r}")
    if df < T_EXPANSION_MIN_DF:
        from scipy.special import stdtrit

        return float(stdtrit(df, p))
    z = NormalDist().inv_cdf(p)
    z2 = z * z
    g1 = (z2 + 1.0) * z / 4.0
    g2 = ((5.0 * z2 + 16.0) * z2 + 3.0) * z / 96.0
    g3 = (((3.0 * z2 + 19.0) * z2 + 17.0) * z2 - 15.0) * z / 384.0
    g4 = ((((79.0 * z2 + 776.0) * z2 + 1482.0) * z2 - 1920.0) * z2 - 945.0) * z / 92160.0
    v = 1.0 / df
    return z + v * (g1 + v * (g2 + v * (g3 + v * g4)))
