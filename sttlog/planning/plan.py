"""Plan: the result object every planner returns.

A Plan is a minimum-time path from ``start`` to ``goal`` (paper frame: x north, y east,
psi clockwise from north; m, rad) in constant ``wind`` (m/s, north and east), for a
``VehicleModel``. It carries its control as segments and can sample itself at any rate
in the inertial or the air-mass frame (eq. 79: x = x_tilde + w_x t, y = y_tilde + w_y t).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from sttlog.model import VehicleModel
from sttlog.planning.kinematics import sample_schedule, sample_schedules

if TYPE_CHECKING:
    import pandas as pd

State = tuple[float, float, float]
Frame = Literal["inertial", "air"]


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of a piecewise-constant control schedule.

    kind is "R" (clockwise arc), "L" (counter-clockwise arc) or "S" (straight);
    delta_r in rad; duration in s.
    """

    kind: str
    delta_r: float
    duration: float


@dataclass(frozen=True, slots=True)
class Plan:
    """A planned path with a piecewise-constant control schedule from t = 0.

    Attributes
    ----------
    method : "fast" or another planner's name.
    start, goal : (x, y, psi), m and rad.
    wind : (w_x, w_y), m/s.
    model : the vehicle model used.
    converged : whether a path reaching the goal was found.
    time_s : total time, s (nan when not converged).
    path_type : e.g. "RSL", "RLR" ("" when not converged).
    segments : the control schedule.
    reason : why it did not converge, or notes.
    detail : planner-specific extras (e.g. the candidate variant "RL_sigma R").
    """

    method: str
    start: State
    goal: State
    wind: tuple[float, float]
    model: VehicleModel
    converged: bool
    time_s: float
    path_type: str = ""
    segments: tuple[Segment, ...] = ()
    reason: str = ""
    detail: dict[str, Any] = field(default_factory=dict)

    @property
    def schedule(self) -> list[tuple[float, float]]:
        """The control schedule as (delta_r rad, duration s) pairs."""
        return [(s.delta_r, s.duration) for s in self.segments]

    def sample_at(
        self, times: NDArray[np.float64], frame: Frame = "inertial"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """States (n, 3) as x, y, psi and delta_r (n,) at ``times`` (s from start)."""
        wind = self.wind if frame == "inertial" else (0.0, 0.0)
        return sample_schedule(self.start, self.schedule, self.model, times, wind)

    def sample_times(self, rate_hz: float = 10.0) -> NDArray[np.float64]:
        """The times (s from the start) :meth:`sample` takes at ``rate_hz``: evenly spaced
        from 0 to ``time_s``, both ends included, at least 2 (none when not converged)."""
        if not self.converged:
            return np.zeros(0)
        n = max(2, int(np.ceil(self.time_s * rate_hz)) + 1)
        return np.linspace(0.0, self.time_s, n)

    def sample_arrays(
        self, rate_hz: float = 10.0, frame: Frame = "inertial"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`sample` as arrays, without pandas: t (n,) s, states (n, 3) as x, y (m),
        psi (rad), delta_r (n,) rad; n = 0 when not converged."""
        times = self.sample_times(rate_hz)
        if times.size == 0:
            return times, np.zeros((0, 3)), np.zeros(0)
        states, delta = self.sample_at(times, frame)
        return times, states, delta

    def sample(self, rate_hz: float = 10.0, frame: Frame = "inertial") -> pd.DataFrame:
        """Sample the path at ``rate_hz`` (the end point is always included).

        Returns a DataFrame with columns t (s), x, y (m), psi (rad), delta_r (rad)
        (:meth:`sample_arrays` gives the same numbers as arrays).
        """
        import pandas as pd  # here: planning without sampling (`sttlog plan`) needs no pandas

        if not self.converged:
            return pd.DataFrame(columns=["t", "x", "y", "psi", "delta_r"])
        times, states, delta = self.sample_arrays(rate_hz, frame)
        return pd.DataFrame(
            {"t": times, "x": states[:, 0], "y": states[:, 1], "psi": states[:, 2],
             "delta_r": delta}
        )

    def end_state(self, frame: Frame = "inertial") -> State:
        """State reached at the end of the schedule."""
        states, _ = self.sample_at(np.array([self.time_s]), frame)
        return (float(states[0, 0]), float(states[0, 1]), float(states[0, 2]))

    def to_json(self) -> dict[str, Any]:
        """The planner's JSON object (see `sttlog plan --json`)."""
        out: dict[str, Any] = {
            "path_type": self.path_type,
            "time_s": self.time_s if self.converged else None,
            "converged": self.converged,
            "segments": [
                {"kind": s.kind, "delta_r": s.delta_r, "duration_s": s.duration}
                for s in self.segments
            ],
        }
        if self.reason:
            out["reason"] = self.reason
        out.update(self.detail)
        return out


def sample_plans(
    plans: Sequence[Plan], rate_hz: float = 10.0
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """(t (n,) s, states (n, 3) as x, y, psi) of each plan at ``rate_hz``, inertial frame:
    :meth:`Plan.sample_arrays` of every plan, the piecewise-constant ones
    (:class:`Plan` itself, not a subclass with its own sampling) in one array pass
    (:func:`~sttlog.planning.kinematics.sample_schedules`)."""
    out: list[tuple[NDArray[np.float64], NDArray[np.float64]] | None] = [None] * len(plans)
    batch = [i for i, p in enumerate(plans)
             if type(p).sample_at is Plan.sample_at and p.converged]
    times = [plans[i].sample_times(rate_hz) for i in batch]
    got = sample_schedules([plans[i].start for i in batch],
                           [plans[i].schedule for i in batch],
                           [plans[i].model for i in batch], times,
                           [plans[i].wind for i in batch])
    for i, t, (states, _) in zip(batch, times, got, strict=True):
        out[i] = (t, states)
    for i, p in enumerate(plans):
        if out[i] is None:
            t, states, _ = p.sample_arrays(rate_hz)
            out[i] = (t, states)
    return [o for o in out if o is not None]
