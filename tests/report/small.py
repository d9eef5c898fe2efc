"""A small hand-built Analysis: 4 legs flown straight north, no identification.

The numbers are chosen so that the leg summary can be worked out by hand:

=====  ==========  =======================  ===========
leg    flown (s)   rigorous (s)             time lost
=====  ==========  =======================  ===========
0      31.0        30.0, converged          1.0
1      43.0        40.0, converged          3.0
2      26.0        not converged (no fast)  none
3      27.5        25.0, converged          2.5
=====  ==========  =======================  ===========

so 4 legs, the rigorous planner run on 4 and converged on 3, time lost (1.0, 3.0, 2.5),
total 6.5 s, median 2.5 s.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from sttlog.analysis.legs import Leg, LegCut
from sttlog.analysis.pipeline import Analysis
from sttlog.analysis.replan import LegResult
from sttlog.analysis.summary import summarize_legs
from sttlog.flightlog import COLUMNS, FlightLog
from sttlog.model import VehicleModel
from sttlog.planning.plan import Plan, Segment

SPEED = 20.0  # m/s, north
DT = 0.5  # s
PASSAGES_T = (0.0, 31.0, 74.0, 100.0, 127.5)  # s
RIGOROUS_S = (30.0, 40.0, None, 25.0)  # None: the fast planner found no path
MODEL = VehicleModel(airspeed=SPEED, a_psi=1.2, a_beta=-0.8, delta_max=0.35)
WIND = (0.0, 0.0)


def _log() -> FlightLog:
    t = np.arange(0.0, PASSAGES_T[-1] + DT, DT)
    data = {c: np.zeros(t.size) for c in COLUMNS}
    data["t"], data["x"], data["vx"], data["airspeed"] = t, SPEED * t, np.full(t.size, SPEED), \
        np.full(t.size, SPEED)
    wp = np.array([[SPEED * tp, 0.0] for tp in PASSAGES_T])
    return FlightLog(pd.DataFrame(data), waypoints=wp)


def _plan(method: str, start, goal, time_s: float | None) -> Plan:
    if time_s is None:
        return Plan(method, start, goal, WIND, MODEL, False, math.nan, reason="no path (test)")
    return Plan(method, start, goal, WIND, MODEL, True, time_s, "S",
                (Segment("S", 0.0, time_s),))


def small_analysis() -> Analysis:
    """The Analysis of the table above (model given, identification None)."""
    log = _log()
    legs, results = [], []
    for i, (t0, t1) in enumerate(itertools.pairwise(PASSAGES_T)):
        r0, r1 = round(t0 / DT), round(t1 / DT)
        leg = Leg(i, i, i + 1, t0, t1, (SPEED * t0, 0.0, 0.0), (SPEED * t1, 0.0, 0.0), WIND,
                  (0.0, 0.0), r0, r1)
        rig_s = RIGOROUS_S[i]
        fast = _plan("fast", leg.start, leg.end, None if rig_s is None else rig_s + 0.5)
        rig = _plan("rigorous", leg.start, leg.end, rig_s)
        lost = leg.flown_time_s - rig_s if rig_s is not None else math.nan
        legs.append(leg)
        results.append(LegResult(leg, fast, rig, None, lost,
                                 "rigorous" if rig.converged else "fast", 0.0, 0.0))
    cut = LegCut(tuple(legs), (), (), 25.0, log.waypoints)
    source = {"a_psi": "given", "a_beta": "given", "delta_max": "given", "airspeed": "given"}
    return Analysis(log, None, MODEL, source, cut, tuple(results), summarize_legs(results),
                    {"identify": 0.0, "legs": 0.0, "replan": 0.0},
                    ("identification failed, using the given coefficients: test",))
