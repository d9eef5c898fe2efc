"""How sure is the time lost: Monte Carlo of the optimal time of every leg.

What is propagated
------------------
* the identified coefficients, jointly: (a_psi, a_beta, delta_max) ~ normal with the
  covariance of :func:`sttlog.identify.joint.joint_coefficients` (the HAC variances of the
  two fits, their stacked-HAC correlation, delta_max's standard error where it is the
  observed percentile). A given coefficient (``Coefficients``, not identified) is exact;
* each leg's wind: the leg's mean wind (w_x north, w_y east, m/s) ~ normal with a 2 x 2
  covariance (:class:`sttlog.identify.windstats.WindEstimate`, ``Leg.wind_cov``). From
  the logged wind it is the covariance of the leg's mean
  (:func:`sttlog.identify.wind.logged_mean`): the samples' covariance over their
  effective number, which a Bartlett HAC long-run covariance gives (gusts make
  neighbouring samples alike: a leg of 30 s in gusts correlated over 8 s holds only a few
  independent wind values).

The airspeed V (a median of many samples) and the flown start and end states are taken
as exact, and so is the flown time (passage times).

How
---
``n_draws`` models are drawn once and shared by all legs (the same airframe flew them, so
the legs' errors are correlated, and the total's interval accounts for it); each leg draws
its own winds. All legs x draws are planned in one compiled loop
(:func:`sttlog.planning.fast.solve_batch_models`, ~10 us a plan), split over threads where
cores are free, in blocks of legs (:func:`solve_cases`). The fast planner's
times are shifted by the leg's (optimal - fast) gap at the point estimate, so that the
interval is that of the optimal time the leg reports (rigorous where it converged). The
95 % intervals are the 2.5th and 97.5th percentiles of the draws that could be planned;
the time lost's is flown time minus the optimal time's. The draws use a fixed seed: the
same analysis gives the same intervals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sttlog.analysis.legs import Leg
from sttlog.analysis.replan import LegResult
from sttlog.identify.joint import JointCoefficients, joint_coefficients
from sttlog.identify.result import Identification
from sttlog.identify.wind import logged_mean
from sttlog.identify.windstats import WindEstimate
from sttlog.jit import available_workers
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_from_solution, solve_batch_models
from sttlog.planning.plan import Plan

FloatArray = NDArray[np.float64]

#: Monte Carlo draws per leg.
DEFAULT_DRAWS = 1000
#: Seed of the draws (fixed: the same analysis gives the same intervals).
SEED = 20260315
#: Draws of each leg kept as paths for the recording's band.
BAND_PATHS = 20
#: Fewest cases per thread of the Monte Carlo's compiled planner.
MIN_CASES_PER_THREAD = 2000


#: Most cases one task of the Monte Carlo builds and plans at once: a long log's legs x
#: draws (a 10-h log: a million cases, 88 MB of inputs) are planned in blocks of legs, so
#: only the (legs, draws, 5) solutions are held whole.
BLOCK_CASES = 50_000


def _solve_blocks(make: Callable[[int, int], FloatArray], out: FloatArray, per_row: int,
                  workers: int | None) -> None:
    """``out[i0:i1] = solve_batch_models(make(i0, i1))`` over blocks of rows of ``out``
    (each row ``per_row`` cases: a leg's draws), in ``workers`` threads (None: the cores
    available). Each case is planned alone, so the result does not depend on the blocks
    or the threads."""
    n = out.shape[0]
    if n == 0:
        return
    step = max(1, BLOCK_CASES // max(per_row, 1))
    w = available_workers() if workers is None else max(1, int(workers))
    w = min(w, max(1, n * per_row // MIN_CASES_PER_THREAD))
    if w > 1:  # at least one block per thread
        step = min(step, math.ceil(n / w))
    blocks = [(i, min(i + step, n)) for i in range(0, n, step)]

    def one(ab: tuple[int, int]) -> None:
        i0, i1 = ab
        out[i0:i1] = np.asarray(solve_batch_models(make(i0, i1))).reshape(out[i0:i1].shape)

    if w <= 1:
        for ab in blocks:
            one(ab)
        return
    with ThreadPoolExecutor(max_workers=w, thread_name_prefix="montecarlo") as pool:
        list(pool.map(one, blocks))


def solve_cases(cases: FloatArray, workers: int | None = None) -> FloatArray:
    """(n, 11) cases -> (n, 5) solutions (:func:`sttlog.planning.fast.solve_batch_models`),
    in blocks over ``workers`` threads (None: the cores available). Each case is planned
    alone, so the result does not depend on the split."""
    cases = np.ascontiguousarray(cases, dtype=float)
    out = np.empty((len(cases), 5))
    _solve_blocks(lambda a, b: cases[a:b], out, 1, workers)
    return out


@dataclass(frozen=True)
class LegInterval:
    """One leg's intervals.

    Attributes
    ----------
    index : leg number (as legs.json).
    optimal_time_ci95, time_lost_ci95 : (lo, hi), s; None when the leg has no optimum.
    n_planned : draws the fast planner could plan (the others: wind at or above V, ...).
    shift_s : optimal minus fast time at the point estimate, added to every draw, s.
    """

    index: int
    optimal_time_ci95: tuple[float, float] | None
    time_lost_ci95: tuple[float, float] | None
    n_planned: int
    shift_s: float


@dataclass(frozen=True)
class Uncertainty:
    """The Monte Carlo of a flight's legs.

    Attributes
    ----------
    legs : one :class:`LegInterval` per leg, in leg order.
    time_lost_total_ci95 : (lo, hi) of the sum of the time lost over the legs that have
        one, s (the legs' draws summed draw by draw).
    coefficients : the joint distribution of the identified coefficients, or None when
        none was identified.
    varied : which inputs were drawn ("a_psi", "a_beta", "delta_max", "wind").
    winds : each leg's :class:`WindEstimate`.
    n_draws, seed : the draws.
    models : (n_draws, 4) drawn V, a_psi, a_beta, delta_max.
    wind_draws : (n_legs, k, 2) the drawn winds of each leg's first k = min(n_draws,
        :data:`BAND_PATHS`) draws, m/s: those :meth:`band` draws (the intervals used all
        n_draws; a ten-hour log's whole draws were 56 MB held for nothing).
    solutions : (n_legs, k, 5) their fast-planner solutions (candidate, time, phi1,
        middle, phi3; see :func:`sttlog.planning.fast.solve_batch`).
    states : each leg's (start, end) flown states, for :meth:`band`.
    """

    legs: tuple[LegInterval, ...]
    time_lost_total_ci95: tuple[float, float] | None
    coefficients: JointCoefficients | None
    varied: tuple[str, ...]
    winds: tuple[WindEstimate, ...]
    n_draws: int
    seed: int
    models: FloatArray
    wind_draws: FloatArray
    solutions: FloatArray

    states: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = ()

    def band(self, leg: int, k: int = BAND_PATHS) -> list[Plan]:
        """Up to ``k`` drawn plans of leg ``leg`` (position in ``legs``), for drawing: of
        its first :data:`BAND_PATHS` draws, the ones kept."""
        start, end = self.states[leg]
        out = []
        for j in range(min(k, self.solutions.shape[1])):
            ci, t, p1, pm, p3 = self.solutions[leg, j]
            if ci < 0 or not math.isfinite(t):
                continue
            v, a_psi, a_beta, dmax = (float(x) for x in self.models[j])
            w = self.wind_draws[leg, j]
            out.append(plan_from_solution(start, end, (float(w[0]), float(w[1])),
                                          VehicleModel(v, a_psi, a_beta, dmax), int(ci),
                                          float(t), float(p1), float(pm), float(p3)))
        return out


def leg_wind_estimate(leg: Leg, wx: FloatArray, wy: FloatArray) -> WindEstimate:
    """The wind of ``leg`` with its covariance: :attr:`Leg.wind_estimate` where the legs
    stage set one (the logged wind's HAC covariance of its mean, or the flight's own wind
    fitted without a wind topic, whose covariance also carries the fit's parameters), else
    the HAC covariance of the mean of the wind samples over the leg
    (:func:`sttlog.identify.wind.logged_mean`; ``wx``, ``wy``: table rows ``row_start`` to
    ``row_end``)."""
    if np.all(np.isfinite(np.asarray(leg.wind_cov, dtype=float))):
        return leg.wind_estimate
    est = logged_mean(np.zeros(len(wx)), wx, wy, np.arange(len(wx)), len(wx))
    return WindEstimate(leg.wind[0], leg.wind[1], est.cov, est.source, est.n, leg.t_start,
                        leg.t_end)


def _draw_models(model: VehicleModel, coef_cov: FloatArray, n: int,
                 rng: np.random.Generator) -> FloatArray:
    mean = np.array([model.a_psi, model.a_beta, model.delta_max])
    if np.any(coef_cov):
        d = rng.multivariate_normal(mean, coef_cov, size=n, method="eigh")
    else:
        d = np.tile(mean, (n, 1))
    d[:, 2] = np.maximum(d[:, 2], 1e-6)  # a drawn delta_max stays a limit > 0
    return np.column_stack([np.full(n, model.airspeed), d])


def _draw_winds(w: WindEstimate, n: int, rng: np.random.Generator) -> FloatArray:
    cov = np.asarray(w.cov, dtype=float)
    mean = np.asarray(w.value, dtype=float)
    if not np.all(np.isfinite(cov)) or not np.any(cov):
        return np.tile(mean, (n, 1))
    return rng.multivariate_normal(mean, cov, size=n, method="eigh")


def _interval(v: FloatArray) -> tuple[float, float] | None:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    lo, hi = np.percentile(v, [2.5, 97.5])
    return float(lo), float(hi)


def propagate(
    results: Sequence[LegResult],
    model: VehicleModel,
    coef_cov: FloatArray,
    winds: Sequence[WindEstimate],
    *,
    coefficients: JointCoefficients | None = None,
    n_draws: int = DEFAULT_DRAWS,
    seed: int = SEED,
    workers: int | None = None,
) -> Uncertainty:
    """Monte Carlo intervals of every leg's optimal time and time lost (module docstring).

    Parameters
    ----------
    results : the re-planned legs.
    model : the model they were planned with (the mean of the draws).
    coef_cov : (3, 3) covariance of (a_psi, a_beta, delta_max) (zeros: exact).
    winds : one :class:`WindEstimate` per leg.
    coefficients : the identification's joint distribution, kept on the result.
    n_draws, seed : the draws.
    workers : threads of the compiled planner (:func:`solve_cases`; None: the cores
        available); the result does not depend on it.
    """
    coef_cov = np.asarray(coef_cov, dtype=float)
    rng = np.random.default_rng(seed)
    n_legs = len(results)
    models = _draw_models(model, np.asarray(coef_cov, float), n_draws, rng)
    kink = models[:, 2] * models[:, 3] * np.sign(models[:, 1])  # VehicleModel.kink
    omega = np.abs(models[:, 1]) * models[:, 3]  # VehicleModel.turn_rate
    wind_draws = np.empty((n_legs, n_draws, 2))
    for i, w in enumerate(winds):  # in leg order: the draws do not depend on the blocks
        wind_draws[i] = _draw_winds(w, n_draws, rng)
    ends = np.array([(*r.leg.start, *r.leg.end) for r in results], dtype=float)

    def leg_cases(i0: int, i1: int) -> FloatArray:
        cases = np.empty((i1 - i0, n_draws, 11))
        cases[:, :, 0:6] = ends[i0:i1, None, :]
        cases[:, :, 6:8] = wind_draws[i0:i1]
        cases[:, :, 8] = models[:, 0]
        cases[:, :, 9] = omega
        cases[:, :, 10] = kink
        return cases.reshape(-1, 11)

    sol = np.empty((n_legs, n_draws, 5))
    _solve_blocks(leg_cases, sol, n_draws, workers)
    times = np.where(sol[:, :, 0] >= 0, sol[:, :, 1], np.nan)
    legs = []
    lost_draws = []
    for i, r in enumerate(results):
        opt = r.optimal
        if not (opt.converged and r.fast.converged and math.isfinite(r.time_lost_s)):
            legs.append(LegInterval(r.leg.index, None, None, 0, math.nan))
            continue
        shift = opt.time_s - r.fast.time_s
        t_opt = times[i] + shift
        ci = _interval(t_opt)
        flown = r.leg.flown_time_s
        lost = None if ci is None else (flown - ci[1], flown - ci[0])
        legs.append(LegInterval(r.leg.index, ci, lost, int(np.isfinite(t_opt).sum()), shift))
        lost_draws.append(flown - t_opt)
    total = _interval(np.sum(lost_draws, axis=0)) if lost_draws else None
    varied = tuple(name for name, k in (("a_psi", 0), ("a_beta", 1), ("delta_max", 2))
                   if coef_cov[k, k] > 0)
    if any(np.any(np.asarray(w.cov, float)) for w in winds):
        varied += ("wind",)
    del times, lost_draws
    k = min(n_draws, BAND_PATHS)  # what band() draws; the rest served the intervals only
    return Uncertainty(tuple(legs), total, coefficients, varied, tuple(winds), n_draws,
                       seed, models, wind_draws[:, :k].copy(), sol[:, :k].copy(),
                       tuple((r.leg.start, r.leg.end) for r in results))


def coefficient_covariance(ident: Identification | None, model_source: dict[str, str]
                           ) -> tuple[FloatArray, JointCoefficients | None]:
    """(3, 3) covariance of the model's (a_psi, a_beta, delta_max) and the identification's
    joint distribution: rows and columns of a coefficient that was given (not identified)
    are zero."""
    if ident is None:
        return np.zeros((3, 3)), None
    joint = joint_coefficients(ident)
    keep = np.array([model_source.get(k) == "identified"
                     for k in ("a_psi", "a_beta", "delta_max")])
    cov = np.where(np.outer(keep, keep), joint.cov, 0.0)
    return np.nan_to_num(cov, nan=0.0, posinf=0.0), joint


def flight_uncertainty(results: Sequence[LegResult], model: VehicleModel,
                       model_source: dict[str, str], ident: Identification | None,
                       wind_samples: FloatArray, n_draws: int = DEFAULT_DRAWS, *,
                       workers: int | None = None) -> Uncertainty:
    """:func:`propagate` for an analysis: the coefficients' covariance from ``ident``
    (:func:`coefficient_covariance`) and each leg's wind from ``wind_samples`` ((n, 2)
    table columns wx, wy; :func:`leg_wind_estimate`)."""
    cov, joint = coefficient_covariance(ident, model_source)
    winds = [leg_wind_estimate(r.leg, wind_samples[r.leg.row_start : r.leg.row_end + 1, 0],
                               wind_samples[r.leg.row_start : r.leg.row_end + 1, 1])
             for r in results]
    return propagate(results, model, cov, winds, coefficients=joint, n_draws=n_draws,
                     workers=workers)
