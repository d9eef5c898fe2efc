"""The recording's planned paths, and the map conventions the whole recording shares.

* ``world/legs/<i>/{fast,optimal,dubins}`` each leg's plans as lines, with
  ``.../vehicle`` their planned position moving on the timeline from the leg's start;
  ``world/legs/<i>/band`` the leg's Monte Carlo paths (:mod:`sttlog.analysis.uncertainty`);
  ``world/mission`` the mission optimum and its vehicle (:func:`log_mission`).
* The map: :func:`to_view` (the only frame change: a point of the paper's frame, x north,
  y east, is drawn at (east, -north), north up), the colours (:data:`COLORS`) and draw
  orders (:data:`DRAW_ORDER`) and the timeline (:data:`TIMELINE`) of every entity of
  :mod:`sttlog.report.recording`.

The legs go in blocks of :data:`LEG_BLOCK`: every path of a block is sampled in one array
pass (:func:`~sttlog.planning.plan.sample_plans`) and converted in one
(:class:`~sttlog.report.rerun_chunks.Paths`), each entity's line and vehicle a slice of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import numpy as np
import numpy.typing as npt
import pyarrow as pa
import rerun as rr

from sttlog.analysis.replan import LegResult
from sttlog.analysis.uncertainty import Uncertainty
from sttlog.planning.mission import MissionPlan
from sttlog.planning.plan import Plan, sample_plans
from sttlog.report.rerun_chunks import Chunks, Paths, components, one_row, unit_rows

TIMELINE = "flight_time"
COLORS = {
    "flown": (230, 230, 230),
    "fast": (255, 160, 40),
    "optimal": (40, 200, 120),
    "dubins": (170, 110, 255),
    "mission": (255, 90, 170),
    "waypoints": (255, 220, 0),
    "wind": (90, 170, 255),
    "vehicle": (255, 255, 255),
    "band": (40, 200, 120, 70),
}
# Drawn bottom to top: flown, band, Dubins, fast, mission, optimal, then the points and
# arrows.
DRAW_ORDER = {"flown": 10.0, "band": 15.0, "dubins": 20.0, "fast": 30.0, "mission": 35.0,
              "optimal": 40.0, "points": 50.0}
#: Samples per second of the band's Monte Carlo paths: faint context lines, so fewer points
#: than the planned paths' (an arc of radius 60 m at 20 m/s drawn with 10 m chords is off
#: by at most 0.2 m; about 20 paths per leg, a fifth of the points of 10 Hz).
BAND_RATE_HZ = 2.0
#: Legs sampled, converted and sent together: sampling all 998 legs of a 10-hour log at
#: once took 440 MB at its peak (float64 samples and their temporaries), a block of 100
#: about a tenth of that.
LEG_BLOCK = 100
# Negative radii are UI points (constant on screen at any zoom), positive ones metres.


def to_view(x: np.ndarray, y: np.ndarray, dtype: npt.DTypeLike = float) -> np.ndarray:
    """Paper frame (x north, y east) -> Rerun 2D view (right = east, down = south), (n, 2)
    of ``dtype`` (float32: as Rerun stores positions), written straight into the result."""
    x, y = np.asarray(x), np.asarray(y)
    out: np.ndarray = np.empty((len(x), 2), dtype=dtype)
    out[:, 0] = y
    np.negative(x, out=out[:, 1], casting="unsafe")
    return out


_STRIPS = rr.LineStrips2D.descriptor_strips()
_LABELS = rr.LineStrips2D.descriptor_labels()
_POSITIONS = rr.Points2D.descriptor_positions()


@cache
def _styles() -> dict[str, tuple[list[rr.ComponentColumn], list[rr.ComponentColumn]]]:
    """Per plan kind: the line's and the vehicle's constant components, converted once and
    sent beside each leg's own strip and label."""
    out = {}
    for kind in ("fast", "optimal", "dubins", "mission"):
        out[kind] = (
            components(rr.LineStrips2D.from_fields(
                colors=COLORS[kind], radii=-1.5, show_labels=False,
                draw_order=DRAW_ORDER[kind])),
            components(rr.Points2D.from_fields(colors=COLORS[kind], radii=-4.0,
                                               draw_order=DRAW_ORDER["points"])))
    out["band"] = (components(rr.LineStrips2D.from_fields(
        colors=COLORS["band"], radii=-0.75, show_labels=False,
        draw_order=DRAW_ORDER["band"])), [])
    return out


def _drawable(plan: Plan | None) -> bool:
    return plan is not None and plan.converged and plan.time_s > 0.0


def _log_paths(out: Chunks, paths: Sequence[str], labels: Sequence[str],
               styles: Sequence[tuple[list[rr.ComponentColumn], list[rr.ComponentColumn]]],
               xy: np.ndarray, lengths: Sequence[int], t: np.ndarray) -> None:
    """Planned paths (view points ``xy`` of all paths one after the other, ``lengths`` per
    path, at ``t`` s of the log), each a line (``paths[i]``) and its vehicle moving on the
    timeline (``paths[i]/vehicle``)."""
    conv = Paths(xy, lengths, t)
    # the label shows on hover and in the selection panel, not drawn over the map
    for i, (path, label, (line, vehicle)) in enumerate(zip(
            paths, unit_rows(_LABELS, labels), styles, strict=True)):
        out.static(path, [conv.strip(_STRIPS, i), label, *line])
        out.static(f"{path}/vehicle", vehicle)
        out.temporal(f"{path}/vehicle", conv.times(TIMELINE, i),
                     [conv.points(_POSITIONS, i)], conv.length(i))


def _states_view(sampled: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The sampled paths' points one after the other, (N, 2) float32 in view coordinates."""
    if not sampled:
        return np.zeros((0, 2), np.float32)
    st = np.concatenate([s for _, s in sampled])
    return to_view(st[:, 0], st[:, 1], np.float32)


def log_legs(out: Chunks, results: Sequence[LegResult],
              rate_hz: float, uncertainty: Uncertainty | None = None) -> None:
    """Each leg's fast, optimal and Dubins plans and its band of Monte Carlo paths, in
    blocks of :data:`LEG_BLOCK` legs: every path of a block sampled in one pass
    (:func:`~sttlog.planning.plan.sample_plans`), converted in one
    (:class:`~sttlog.report.rerun_chunks.Paths`) and sent before the next block is
    sampled."""
    intervals = {li.index: li for li in uncertainty.legs} if uncertainty is not None else {}
    for a in range(0, len(results), LEG_BLOCK):
        if a:
            out.flush()  # the previous block written: memory for one block at a time
        _log_leg_block(out, results, range(a, min(len(results), a + LEG_BLOCK)), rate_hz,
                       uncertainty, intervals)


def _log_leg_block(out: Chunks, results: Sequence[LegResult], block: range, rate_hz: float,
                   uncertainty: Uncertainty | None, intervals: dict) -> None:
    styles = _styles()
    lines: list[tuple[str, Plan, float, str, str]] = []  # path, plan, t0, kind, label
    bands: list[tuple[str, list[Plan], str]] = []  # path, drawn plans, label
    for k in block:
        r = results[k]
        i, t0 = r.leg.index, r.leg.t_start
        if _drawable(r.fast):
            lines.append((f"world/legs/{i}/fast", r.fast, t0, "fast",
                          f"leg {i} fast {r.fast.path_type} {r.fast.time_s:.2f} s"))
        opt = r.optimal
        li = intervals.get(i)
        ci = "" if li is None or li.optimal_time_ci95 is None else (
            " (95 %: {:.2f} to {:.2f} s)".format(*li.optimal_time_ci95))
        if _drawable(opt):
            lines.append((f"world/legs/{i}/optimal", opt, t0, "optimal",
                          f"leg {i} optimal ({r.optimal_source}) {opt.time_s:.2f} s{ci}"))
        if uncertainty is not None and li is not None and li.optimal_time_ci95 is not None:
            band = uncertainty.band(k)
            bands.append((f"world/legs/{i}/band", [p for p in band if _drawable(p)],
                          f"leg {i}: {len(band)} of {uncertainty.n_draws} Monte Carlo paths; "
                          f"optimal time{ci}"))
        if r.dubins is not None and _drawable(r.dubins):
            lines.append((f"world/legs/{i}/dubins", r.dubins, t0, "dubins",
                          f"leg {i} Dubins {r.dubins.time_s:.2f} s"))
    sampled = sample_plans([ln[1] for ln in lines], rate_hz)
    if lines:
        t = np.concatenate([ln[2] + ts for ln, (ts, _) in zip(lines, sampled, strict=True)])
        _log_paths(out, [ln[0] for ln in lines], [ln[4] for ln in lines],
                   [styles[ln[3]] for ln in lines], _states_view(sampled),
                   [len(ts) for ts, _ in sampled], t)
    del sampled
    drawn = sample_plans([p for b in bands for p in b[1]], BAND_RATE_HZ)
    kept = [(path, label, len(plans)) for path, plans, label in bands if plans]
    if kept:
        conv = Paths(_states_view(drawn), [len(ts) for ts, _ in drawn],
                     groups=np.cumsum([0, *[n for _, _, n in kept]]))
        for j, (path, label, n) in enumerate(kept):
            out.static(path, [conv.strip(_STRIPS, j), one_row(_LABELS, pa.array([label] * n)),
                              *styles["band"][0]])
    out.send()


def log_mission(out: Chunks, mission: MissionPlan | None,
                 t0: float, rate_hz: float) -> None:
    """The mission optimum as one line, and its vehicle from ``t0`` (s of the log) on."""
    if mission is None:
        return
    parts = [p.sample_arrays(rate_hz)[:2] for p in mission.legs if p.converged]
    if not parts:
        return
    offsets = np.cumsum([0.0, *[p.time_s for p in mission.legs if p.converged][:-1]])
    t = np.concatenate([ts + o for (ts, _), o in zip(parts, offsets, strict=True)])
    _log_paths(out, ["world/mission"], [f"mission optimum {mission.time_s:.2f} s (headings free)"],
               [_styles()["mission"]], _states_view(parts), [len(t)], t0 + t)
