"""The analysis pipeline: FlightLog -> coefficients -> legs -> plans.

:func:`analyze` is pure (no files): identify the coefficients (or take them as given),
cut the legs, re-plan each with the fast and the rigorous planner (and the a_beta = 0
model), plan the mission optimum through the legs' end points (headings free), summarise
the legs and time each stage; it returns a frozen :class:`Analysis`.
:func:`sttlog.analysis.outputs.write_outputs` writes it into a folder.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from sttlog.analysis.legs import (
    DEFAULT_ACCEPTANCE_RADIUS,
    WIND_FLIGHT_LEG,
    Leg,
    LegCut,
    cut_legs,
)
from sttlog.analysis.replan import LegResult, replan_leg
from sttlog.analysis.summary import LegSummary, summarize_legs
from sttlog.analysis.uncertainty import DEFAULT_DRAWS, Uncertainty, flight_uncertainty
from sttlog.errors import IdentificationError, InputError, SttlogError
from sttlog.flightlog import FlightLog
from sttlog.identify import Identification, identify
from sttlog.memory import release
from sttlog.model import VehicleModel
from sttlog.planning.mission import MissionPlan, plan_mission

Progress = Callable[[str, int, int], None]  # (stage, done, total)


@dataclass(frozen=True)
class Coefficients:
    """Model coefficients given by the user instead of identified (None: identify)."""

    a_psi: float | None = None
    a_beta: float | None = None
    delta_max: float | None = None
    airspeed: float | None = None

    @property
    def complete(self) -> bool:
        """True when a_psi, a_beta and delta_max are all given."""
        return None not in (self.a_psi, self.a_beta, self.delta_max)


@dataclass(frozen=True)
class AnalyzeOptions:
    """Options of :func:`analyze`.

    acceptance_radius : m; waypoints : (N, 2) x north / y east, m, or None for the log's;
    rigorous, dubins : also run the rigorous planner and the a_beta = 0 model;
    coefficients : given coefficients (any not given are identified);
    uncertainty_draws : Monte Carlo draws of the legs' 95 % intervals
    (:mod:`sttlog.analysis.uncertainty`); 0: no intervals.
    workers : threads that run the Monte Carlo's batch planner (None: the cores this
    process may run on, :func:`sttlog.jit.available_workers`) and, when given, re-plan the
    legs (None: one; see :func:`replan_legs`); the results do not depend on it.
    """

    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS
    waypoints: np.ndarray | None = None
    rigorous: bool = True
    dubins: bool = True
    coefficients: Coefficients = field(default_factory=Coefficients)
    uncertainty_draws: int = DEFAULT_DRAWS
    workers: int | None = None


def replan_legs(cut: LegCut, model: VehicleModel, xy: np.ndarray, opt: AnalyzeOptions,
                progress: Progress | None = None) -> tuple[LegResult, ...]:
    """:func:`replan_leg` for every leg of ``cut`` (flown positions from ``xy``, the
    table's (n, 2) x, y), in a pool of ``opt.workers`` threads; in leg order.

    Every leg is planned from its own data alone (the rigorous multi-starts are seeded per
    solve), so the results are the same for any number of workers. ``opt.workers`` None
    means one thread: a leg's re-planning is bound by Python (the rigorous solver's Newton
    steps around its compiled residuals, the sampling of the optimal path for the
    deviation), so threads hold the GIL in turn; on the hour-long log (99 legs, 2 cores)
    two threads took the same wall time as one (0.3 s).
    """
    say = progress or (lambda stage, done, total: None)
    legs = cut.legs
    n = len(legs)

    def one(leg: Leg) -> LegResult:
        return replan_leg(leg, model, xy[leg.row_start : leg.row_end + 1],
                          rigorous=opt.rigorous, dubins=opt.dubins)

    workers = min(opt.workers if opt.workers is not None else 1, n)
    results: list[LegResult] = []
    say("replan", 0, n)
    if workers <= 1:
        for leg in legs:
            results.append(one(leg))
            say("replan", len(results), n)
    else:
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="replan") as pool:
            for r in pool.map(one, legs):
                results.append(r)
                say("replan", len(results), n)
    return tuple(results)


def rigorous_timings(results: tuple[LegResult, ...]) -> dict[str, float]:
    """Median and 90th percentile over the legs of the rigorous solve's wall-clock and
    thread CPU time, s (``rigorous_leg_median_s``, ``rigorous_leg_p90_s``,
    ``rigorous_leg_cpu_median_s``, ``rigorous_leg_cpu_p90_s``); {} without rigorous solves."""
    wall = np.array([r.rigorous_s for r in results], dtype=float)
    cpu = np.array([r.rigorous_cpu_s for r in results], dtype=float)
    wall, cpu = wall[np.isfinite(wall)], cpu[np.isfinite(cpu)]
    if wall.size == 0:
        return {}
    return {"rigorous_leg_median_s": float(np.median(wall)),
            "rigorous_leg_p90_s": float(np.percentile(wall, 90.0)),
            "rigorous_leg_cpu_median_s": float(np.median(cpu)),
            "rigorous_leg_cpu_p90_s": float(np.percentile(cpu, 90.0))}


@dataclass(frozen=True)
class Analysis:
    """Everything an analysis found.

    Attributes
    ----------
    log : the analysed flight.
    identification : the identification, or None when it failed and the coefficients
        were all given.
    model : the vehicle model the legs were re-planned with.
    model_source : where each coefficient came from ("identified", "given", ...).
    cut : the legs, passages and missed waypoints.
    results : one re-planned leg per leg of ``cut``.
    leg_summary : time lost and rigorous convergence over ``results``.
    timings : wall-clock seconds of the stages of :func:`analyze` ("identify", "legs",
        "replan", "uncertainty", "mission") and the legs' rigorous solves
        (:func:`rigorous_timings`: "rigorous_leg_median_s", "rigorous_leg_p90_s" and their
        thread-CPU twins); read-only. Writing the outputs reports its own stages
        (:class:`sttlog.analysis.outputs.WrittenOutputs`).
    warnings : what the user should know (missed waypoints, identification fallback).
    identification_skipped : the reason when identification was not run (the coefficients
        were given and the log has no deflection to identify from); '' when it ran.
    uncertainty : the legs' 95 % intervals (None with ``uncertainty_draws = 0``).
    mission : the mission optimum (:func:`mission_of_legs`), or None when it could not be
        planned (``warnings`` says why).
    """

    log: FlightLog
    identification: Identification | None
    model: VehicleModel
    model_source: dict[str, str]
    cut: LegCut
    results: tuple[LegResult, ...]
    leg_summary: LegSummary
    timings: Mapping[str, float]
    warnings: tuple[str, ...] = ()
    #: Why identification did not run (None: it ran, or failed and said so in warnings).
    identification_skipped: str | None = None
    uncertainty: Uncertainty | None = None
    mission: MissionPlan | None = None


def mission_of_legs(legs: tuple[Leg, ...], model: VehicleModel) -> MissionPlan:
    """The mission optimum of a flight (fast planner per leg, docs/mission.md).

    It starts at the flown state at the first leg's start and passes the end point of
    every leg in order (the flown positions at the waypoint passages, so that the legs
    re-planned with the flown headings are one of its choices), each leg in its own mean
    wind; the heading at every passage, the last one included, is free. The flown
    headings are seeds of the search, so its total is never above the sum of the legs'
    fast times.

    Raises
    ------
    InputError
        No legs, or what :func:`sttlog.planning.mission.plan_mission` rejects.
    """
    if not legs:
        raise InputError("no legs to plan a mission through")
    return plan_mission(legs[0].start, [lg.end[:2] for lg in legs], [lg.wind for lg in legs],
                        model, seed_headings=[lg.end[2] for lg in legs])


def _model(log: FlightLog, ident: Identification | None, given: Coefficients
           ) -> tuple[VehicleModel, dict[str, str]]:
    src: dict[str, str] = {}

    def pick(name: str, identified: float | None) -> float:
        v = getattr(given, name)
        if v is not None:
            src[name] = "given"
            return float(v)
        if identified is None or not math.isfinite(identified):
            raise IdentificationError(
                f"{name} could not be identified from this log; give it "
                f"(Coefficients({name}=...))", setting=name,
            )
        src[name] = "identified"
        return float(identified)

    a_psi = pick("a_psi", ident.a_psi.value if ident else None)
    a_beta = pick("a_beta", ident.a_beta.value if ident and ident.a_beta else None)
    dmax = pick("delta_max", ident.delta_max if ident else None)
    if given.airspeed is not None:
        v = float(given.airspeed)
        src["airspeed"] = "given"
    elif ident is not None:
        v = float(ident.airspeed)
        src["airspeed"] = "identified (median)"
        if not math.isfinite(v):
            raise IdentificationError(
                "no airspeed topic and no wind in the log, so the airspeed V cannot be derived "
                "(|ground velocity - wind|): name an airspeed topic ([topics] airspeed in the "
                "config) or give V (the airspeed coefficient)",
                setting=("topics.airspeed", "airspeed"))
    else:
        air = log.table["airspeed"].to_numpy(float)
        if not np.isfinite(air).any():
            raise InputError(
                "the log has no airspeed topic and no wind topic (airspeed = |ground velocity "
                "- wind| needs the wind), so the airspeed is unknown: give it (the airspeed "
                "coefficient V, m/s)", setting=("topics.airspeed", "airspeed"))
        v = float(np.nanmedian(air))
        src["airspeed"] = "median of the log"
    return VehicleModel(v, a_psi, a_beta, dmax), src


def analyze(log: FlightLog, options: AnalyzeOptions | None = None,
            progress: Progress | None = None,
            identified: Callable[[Identification | None], None] | None = None) -> Analysis:
    """Identify, cut legs and re-plan every leg of ``log``.

    ``identified``, if given, is called with the identification (None when it was
    skipped or failed) as soon as it exists, before the legs: `sttlog analyze` hands it to
    the recording's child then (:mod:`sttlog.report.recorder`).

    Identification is skipped when a_psi, a_beta and delta_max are all given and the log
    has no deflection data (``Analysis.identification_skipped`` says so).

    Raises
    ------
    IdentificationError
        Coefficients neither identifiable nor given.
    InputError
        The airspeed is neither given nor in the log (no airspeed and no wind topic).
    LogError
        No legs (no waypoints, fewer than two passages, no wind: neither a wind topic nor
        the flight's own wind fit).
    """
    opt = options or AnalyzeOptions()
    timings: dict[str, float] = {}
    warnings: list[str] = []
    say = progress or (lambda stage, done, total: None)

    release()  # what reading the log freed, back to the OS before the analysis starts
    t0 = time.perf_counter()
    say("identify", 0, 1)
    ident: Identification | None = None
    skipped = None
    if opt.coefficients.complete and not np.isfinite(log.table["delta_r"].to_numpy(float)).any():
        # nothing to identify from (no deflection topic), nothing needed: the coefficients
        # are given
        skipped = ("identification skipped: a_psi, a_beta and delta_max are given and the log "
                   "has no deflection (delta_r) to identify from")
    else:
        try:
            ident = identify(log, delta_max=opt.coefficients.delta_max)
        except IdentificationError as err:
            if not opt.coefficients.complete:
                raise
            warnings.append(f"identification failed, using the given coefficients: {err}")
    model, source = _model(log, ident, opt.coefficients)
    timings["identify"] = time.perf_counter() - t0
    release()  # the stage's temporaries back to the OS (sttlog.memory)
    say("identify", 1, 1)
    if identified is not None:
        identified(ident)

    t0 = time.perf_counter()
    cut = cut_legs(log, opt.waypoints, opt.acceptance_radius,
                   flight_wind=ident.flight_wind if ident is not None else None)
    if cut.wind_test is not None and any(lg.wind_source == WIND_FLIGHT_LEG for lg in cut.legs):
        why = ("the winds of the legs differ" if not cut.wind_test.constant
               else "the identification's windows show the wind changed")
        warnings.append(f"no wind topic, and one constant wind does not fit the flight ({why}; "
                        f"legs test p = {cut.wind_test.p_value:.2g}): each leg is re-planned "
                        "in its own wind fitted from the flight")
    if cut.missed:
        warnings.append(f"waypoint(s) {', '.join(map(str, cut.missed))} not passed within "
                        f"{cut.acceptance_radius:g} m: skipped")
    timings["legs"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    xy = np.column_stack([log.table["x"].to_numpy(float), log.table["y"].to_numpy(float)])
    results = replan_legs(cut, model, xy, opt, say)
    del xy  # (n, 2): not needed after the re-planning
    timings["replan"] = time.perf_counter() - t0
    release()  # the stage's temporaries back to the OS (sttlog.memory)
    timings.update(rigorous_timings(results))

    unc = None
    if opt.uncertainty_draws > 0 and results:
        t0 = time.perf_counter()
        say("uncertainty", 0, 1)
        unc = flight_uncertainty(results, model, source, ident,
                                 log.table[["wx", "wy"]].to_numpy(float),
                                 opt.uncertainty_draws, workers=opt.workers)
        say("uncertainty", 1, 1)
        timings["uncertainty"] = time.perf_counter() - t0
        release()  # the stage's temporaries back to the OS (sttlog.memory)

    t0 = time.perf_counter()
    say("mission", 0, 1)
    mission = None
    try:
        mission = mission_of_legs(cut.legs, model)
    except SttlogError as err:
        warnings.append(f"mission optimum not planned: {err}")
    say("mission", 1, 1)
    timings["mission"] = time.perf_counter() - t0
    return Analysis(log, ident, model, source, cut, results, summarize_legs(results),
                    timings, tuple(warnings), skipped, unc, mission)
