"""Damped Newton solver for the shooting residuals of sttlog.planning.arcs (step 8).

Frame and units as in arcs.py. Unknowns are scaled by typical magnitudes before the
Newton step; the Jacobian is by forward differences with steps relative to those scales
(the residuals are analytic and accurate to ~1e-15, so a 1e-7 relative step gives a
Jacobian good to ~1e-7, ample for convergence to a 1e-8 residual).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sttlog.planning import arcs

Residual = Callable[[NDArray[np.float64]], "NDArray[np.float64] | None"]

TOL = 1e-8  # success: max |scaled residual|


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of ``newton``: z, residual r (None if never evaluable), success, message."""

    z: NDArray[np.float64]
    r: NDArray[np.float64] | None
    ok: bool
    message: str
    iterations: int


def newton(fun: Residual, z0: NDArray[np.float64], scale: NDArray[np.float64],
           tol: float = TOL, max_iter: int = 40, max_step: float = 0.5) -> NewtonResult:
    """Damped Newton on fun(z) = 0 with a finite-difference Jacobian.

    Parameters
    ----------
    fun : residual function; returns None where the path cannot be evaluated.
    z0 : initial unknowns. scale : their typical magnitudes (same units).
    tol : success threshold on max |r|. max_step : largest scaled step (inf-norm).
    """
    z = np.array(z0, dtype=float)
    r = fun(z)
    if r is None or not np.all(np.isfinite(r)):
        return NewtonResult(z, None, False, "the initial guess gives no evaluable path", 0)
    nrm = float(np.max(np.abs(r)))
    n = z.size
    jac = np.empty((r.size, n))
    for it in range(max_iter):
        if nrm <= tol:
            return NewtonResult(z, r, True, "converged", it)
        for j in range(n):
            h = 1e-7 * scale[j]
            zp = z.copy()
            zp[j] += h
            rp = fun(zp)
            if rp is None:
                zp[j] = z[j] - h
                rp = fun(zp)
                h = -h
            if rp is None:
                return NewtonResult(z, r, False, "the path structure changes at the guess", it)
            jac[:, j] = (rp - r) / h
        js = jac * scale  # Jacobian in scaled unknowns
        try:
            dzs = np.linalg.solve(js, -r)
        except np.linalg.LinAlgError:
            dzs = np.linalg.lstsq(js, -r, rcond=None)[0]
        big = float(np.max(np.abs(dzs)))
        if not math.isfinite(big):
            return NewtonResult(z, r, False, "singular Jacobian", it)
        if big > max_step:
            dzs *= max_step / big
        alpha = 1.0
        for _ in range(30):
            zt = z + alpha * dzs * scale
            rt = fun(zt)
            if rt is not None and np.all(np.isfinite(rt)):
                nt = float(np.max(np.abs(rt)))
                if nt < (1.0 - 1e-4 * alpha) * nrm or nt <= tol:
                    break
            alpha *= 0.5
        else:
            return NewtonResult(z, r, False, "line search failed (no descent)", it)
        z, r, nrm = zt, rt, nt
    if nrm <= tol:
        return NewtonResult(z, r, True, "converged", max_iter)
    return NewtonResult(z, r, False, f"no convergence in {max_iter} iterations "
                        f"(residual {nrm:.1e})", max_iter)


class Problem:
    """One planning problem packed for the compiled residuals (not part of the API)."""

    def __init__(self, start: tuple[float, float, float], goal: tuple[float, float, float],
                 wind: tuple[float, float], v: float, ap: float, ab: float, dm: float) -> None:
        rho = v / (abs(ap) * dm)
        self.prob = np.array([*start, *goal, *wind, v, ap, ab, dm, rho,
                              2.5 * 2.0 * math.pi * rho / v])
        self.rho = rho
        self.rec_f = np.zeros((64, arcs.REC_COLS))
        self.rec_b = np.zeros((64, arcs.REC_COLS))
        self.ends = np.zeros(12)
        self._out4 = np.zeros(4)
        self._out5 = np.zeros(5)

    def single(self, z: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """Residual of the paper's single shooting, z = (lx, ly, lpsi0, t_e)."""
        n = arcs.residual_single(z, self.prob, self.rec_f, self._out4)
        return None if n < 0 else self._out4.copy()

    def turnpike(self, z: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """Residual of the two-sided shooting, z = (lx, ly, lpsi0, lpsi_e, tau)."""
        n = arcs.residual_turnpike(z, self.prob, self.rec_f, self.rec_b, self._out5,
                                   self.ends)
        return None if n < 0 else self._out5.copy()
