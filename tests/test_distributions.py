"""The tails and quantiles of sttlog.distributions against scipy.special."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import chdtrc, ndtri, stdtrit

from sttlog.distributions import T_EXPANSION_MIN_DF, Z95, chi2_sf, t_quantile


def test_z95_is_the_normal_quantile():
    assert Z95 == pytest.approx(float(ndtri(0.975)), rel=1e-15)


@pytest.mark.parametrize("dof", [*range(1, 13), 37, 238, 1001])
def test_chi2_sf_equals_scipys(dof):
    xs = np.concatenate([np.geomspace(1e-8, 4000.0, 60), [dof * 0.5, dof, dof * 2.0]])
    for x in xs:
        ref = float(chdtrc(dof, x))
        if ref > 1e-290:
            assert chi2_sf(float(x), dof) == pytest.approx(ref, rel=1e-11)


def test_chi2_sf_edges():
    assert chi2_sf(0.0, 3) == 1.0 and chi2_sf(-1.0, 2) == 1.0
    assert chi2_sf(math.inf, 2) == 0.0 and math.isnan(chi2_sf(math.nan, 2))
    assert chi2_sf(7.0, 2) == pytest.approx(math.exp(-3.5), rel=1e-15)
    with pytest.raises(ValueError, match="whole number"):
        chi2_sf(1.0, 1.5)


@pytest.mark.parametrize("p", [0.025, 0.5, 0.9, 0.975, 0.995, 0.9995])
def test_t_quantile_equals_scipys(p):
    for df in [*np.geomspace(T_EXPANSION_MIN_DF, 1e9, 40), 5.0, 42.0, 999.0]:
        ref = float(stdtrit(df, p))
        assert t_quantile(float(df), p) == pytest.approx(ref, rel=1e-13, abs=1e-15)
    with pytest.raises(ValueError, match="p must be"):
        t_quantile(100.0, 1.0)
