"""The summary of a flight's re-planned legs: time lost and rigorous convergence, once.

:func:`summarize_legs` is computed by :func:`sttlog.analysis.pipeline.analyze` and stored
on the :class:`~sttlog.analysis.pipeline.Analysis` as ``leg_summary``; the report page, the
CLI's summary line and the fleet row all read it from there.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

from sttlog.analysis.replan import LegResult


@dataclass(frozen=True)
class LegSummary:
    """Totals over the legs of one flight.

    Attributes
    ----------
    n_legs : int
        Legs re-planned.
    n_rigorous : int
        Legs on which the rigorous planner was run (0 with ``rigorous=False``).
    n_rigorous_converged : int
        Legs on which it converged.
    time_lost_s : tuple of float
        Per-leg time lost (flown minus optimal time, s) of the legs where it exists (an
        optimal path was found), in leg order.
    time_lost_total_s, time_lost_median_s : float or None
        Sum and median of ``time_lost_s``, s; None when no leg has a time lost.
    """

    n_legs: int
    n_rigorous: int
    n_rigorous_converged: int
    time_lost_s: tuple[float, ...]
    time_lost_total_s: float | None
    time_lost_median_s: float | None


def summarize_legs(results: Sequence[LegResult]) -> LegSummary:
    """The :class:`LegSummary` of ``results`` (one :class:`LegResult` per leg)."""
    lost = tuple(float(r.time_lost_s) for r in results if math.isfinite(r.time_lost_s))
    ran = [r.rigorous for r in results if r.rigorous is not None]
    return LegSummary(
        n_legs=len(results),
        n_rigorous=len(ran),
        n_rigorous_converged=sum(1 for p in ran if p.converged),
        time_lost_s=lost,
        time_lost_total_s=math.fsum(lost) if lost else None,
        time_lost_median_s=statistics.median(lost) if lost else None,
    )
