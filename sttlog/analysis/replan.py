"""Re-planning flown legs with the fast and the rigorous planners, and the time lost.

For each leg the planners go from the flown start state to the flown end state under the
leg's mean wind (paper frame: x north, y east, psi clockwise from north; m, s, rad). The
time lost is the flown time minus the optimum (the rigorous time where it converged, else
the fast time), and the deviation is the distance of each flown position from the optimal
path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sttlog.analysis.legs import Leg
from sttlog.errors import SttlogError
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast
from sttlog.planning.plan import Plan

_DEVIATION_STEP_M = 0.25  # spacing of the optimal-path samples used for the deviation


@dataclass(frozen=True)
class LegResult:
    """A leg with its re-planned paths.

    Attributes
    ----------
    leg : the flown leg.
    fast : the fast planner's path (always attempted).
    rigorous : the rigorous path, or None when not requested.
    dubins : the fast planner's path for the bank-to-turn model (a_beta = 0), or None.
    time_lost_s : flown time minus the optimal time, s.
    optimal_source : "rigorous" or "fast": which plan the time lost refers to.
    deviation_mean_m, deviation_max_m : distance of the flown positions from the optimal
        path, m.
    note : why a planner did not converge, if one did not.
    """

    leg: Leg
    fast: Plan
    rigorous: Plan | None
    dubins: Plan | None
    time_lost_s: float
    optimal_source: str
    deviation_mean_m: float
    deviation_max_m: float
    note: str = ""

    @property
    def optimal(self) -> Plan:
        """The plan the time lost is measured against."""
        if self.optimal_source == "rigorous" and self.rigorous is not None:
            return self.rigorous
        return self.fast


def _deviation(plan: Plan, xy: np.ndarray, airspeed: float) -> tuple[float, float]:
    if not plan.converged or len(xy) == 0:
        return math.nan, math.nan
    rate = max(10.0, airspeed / _DEVIATION_STEP_M)
    samples = plan.sample(rate_hz=rate)
    tree = cKDTree(samples[["x", "y"]].to_numpy())
    d, _ = tree.query(xy[np.isfinite(xy).all(axis=1)])
    return (float(np.mean(d)), float(np.max(d))) if d.size else (math.nan, math.nan)


def _rigorous(leg: Leg, model: VehicleModel, fast: Plan) -> Plan:
    from sttlog.planning.rigorous import plan_rigorous

    return plan_rigorous(leg.start, leg.end, leg.wind, model, init=fast)


def replan_leg(
    leg: Leg,
    model: VehicleModel,
    flown_xy: np.ndarray,
    *,
    rigorous: bool = True,
    dubins: bool = True,
) -> LegResult:
    """Re-plan one leg; a planner failure is recorded on the leg, never raised.

    Parameters
    ----------
    leg : the flown leg (states and mean wind).
    model : the identified (or given) vehicle model.
    flown_xy : (n, 2) flown positions over the leg, m, for the deviation.
    rigorous, dubins : also run the rigorous planner / the a_beta = 0 model.
    """
    notes = []
    try:
        fast = plan_fast(leg.start, leg.end, leg.wind, model)
    except SttlogError as err:
        fast = Plan("fast", leg.start, leg.end, leg.wind, model, False, math.nan,
                    reason=str(err))
    if not fast.converged:
        notes.append(f"fast: {fast.reason}")
    rig = None
    if rigorous:
        if fast.converged:
            rig = _rigorous(leg, model, fast)
        else:
            rig = Plan("rigorous", leg.start, leg.end, leg.wind, model, False, math.nan,
                       reason="no fast path to start from")
        if not rig.converged:
            notes.append(f"rigorous: {rig.reason}")
    dub = None
    if dubins:
        bank = VehicleModel(model.airspeed, model.a_psi, 0.0, model.delta_max)
        try:
            dub = plan_fast(leg.start, leg.end, leg.wind, bank)
        except SttlogError as err:
            dub = Plan("fast", leg.start, leg.end, leg.wind, bank, False, math.nan,
                       reason=str(err))
    source = "rigorous" if rig is not None and rig.converged else "fast"
    best = rig if source == "rigorous" else fast
    assert best is not None
    lost = leg.flown_time_s - best.time_s if best.converged else math.nan
    dev_mean, dev_max = _deviation(best, flown_xy, model.airspeed)
    return LegResult(leg, fast, rig, dub, lost, source, dev_mean, dev_max, "; ".join(notes))
