"""Re-planning flown legs with the fast and the rigorous planners, and the time lost.

For each leg the planners go from the flown start state to the flown end state under the
leg's mean wind (paper frame: x north, y east, psi clockwise from north; m, s, rad). The
time lost is the flown time minus the optimum (the rigorous time where it converged, else
the fast time), and the deviation is the distance of each flown position from the optimal
path.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sttlog.analysis.legs import Leg
from sttlog.analysis.polyline import distances_to_polyline
from sttlog.errors import SttlogError
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast
from sttlog.planning.plan import Plan

#: Spacing (m, along the ground track) of the optimal-path vertices the deviation measures
#: against: the flown positions' distances are to the segments between them, so the
#: chord error is at most step^2 / (8 rho), 1 cm for the paper's rho = 50 m.
DEVIATION_STEP_M = 2.0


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
    rigorous_s : wall-clock time of the rigorous solve, s (NaN when not run).
    rigorous_cpu_s : CPU time of its thread over that solve, s (NaN when not run).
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
    rigorous_s: float = math.nan
    rigorous_cpu_s: float = math.nan

    @property
    def optimal(self) -> Plan:
        """The plan the time lost is measured against."""
        if self.optimal_source == "rigorous" and self.rigorous is not None:
            return self.rigorous
        return self.fast


def _switch_times(plan: Plan) -> np.ndarray:
    """Times (s) at which ``plan``'s control switches: its segments' ends, or a rigorous
    plan's arcs' starts."""
    pieces = getattr(plan, "pieces", None)
    if pieces is not None and len(pieces):
        t = np.asarray(pieces, dtype=float)[:, 1]
    else:
        t = np.cumsum([sg.duration for sg in plan.segments])
    return np.clip(t[np.isfinite(t)], 0.0, plan.time_s)


def _deviation(plan: Plan, xy: np.ndarray, airspeed: float) -> tuple[float, float]:
    """Mean and largest distance (m) of the flown positions ``xy`` from ``plan``'s path.

    The path is sampled every :data:`DEVIATION_STEP_M` of ground track (at most) and at
    its control switches (the corners the sideslip kink makes), and each position's
    distance is to that polyline (:func:`~sttlog.analysis.polyline.distances_to_polyline`,
    exact).
    """
    pts = xy[np.isfinite(xy).all(axis=1)] if len(xy) else xy
    if not plan.converged or len(pts) == 0:
        return math.nan, math.nan
    ground = airspeed + math.hypot(*plan.wind)  # fastest ground speed, m/s
    n = max(2, math.ceil(plan.time_s * ground / DEVIATION_STEP_M) + 1)
    # the control switches too: the sideslip kink (a_beta delta_r) is a corner of the track
    times = np.union1d(np.linspace(0.0, plan.time_s, n), _switch_times(plan))
    states, _ = plan.sample_at(times)
    best = distances_to_polyline(pts, states[:, :2])
    return float(np.mean(best)), float(np.max(best))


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
    rig_s = rig_cpu = math.nan
    if rigorous:
        if fast.converged:
            w0, c0 = time.perf_counter(), time.thread_time()
            rig = _rigorous(leg, model, fast)
            rig_s, rig_cpu = time.perf_counter() - w0, time.thread_time() - c0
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
    return LegResult(leg, fast, rig, dub, lost, source, dev_mean, dev_max, "; ".join(notes),
                     rig_s, rig_cpu)
