"""One log's line of the fleet table (:class:`FleetRow`) and the table's CSV / JSON forms."""

from __future__ import annotations

import csv
import io
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from sttlog.jsonsafe import json_num

STATUS_OK = "ok"
STATUS_FAILED = "failed"



@dataclass(frozen=True)
class FleetRow:
    """What the fleet reports about one log.

    Attributes
    ----------
    name : str, the log's folder in the output, DIR/<name>/.
    path : str, absolute path of the log (file or rosbag2 folder).
    sha256 : str or None, content hash of the log's bytes (None: unreadable).
    status : "ok" or "failed".
    reason : str or None, why it failed (the error's message; its type for an unexpected one).
    skipped : bool, True when the outputs were up to date and the log was not re-analysed
        (the other fields are those of the run that made them).
    a_psi, a_psi_ci95_lo, a_psi_ci95_hi : float or None, the a_psi used (1/s) and its
        identification's 95 % interval (None when given, not identified).
    a_beta, a_beta_ci95_lo, a_beta_ci95_hi : float or None, likewise for a_beta (rad/rad).
    airspeed : float or None, V, m/s.
    delta_max : float or None, delta_r_max, rad.
    n_legs : int or None, legs re-planned.
    time_lost_median_s, time_lost_total_s : float or None, flown minus optimal time over the
        legs, s.
    rigorous_converged : int or None, legs on which the rigorous planner converged.
    wall_time_s : float or None, wall-clock time of the analysis of this log, s.
    log_start_unix_s : float or None, time of the log's first sample (orders the flights).
    a_psi_stderr, a_beta_stderr : float or None, HAC standard errors of the identified
        coefficients (None when given); a_psi_a_beta_corr : float or None, the correlation
        of the two estimates (stacked HAC, :mod:`sttlog.identify.joint`).
    vehicle_id : str or None, the log's own vehicle identity where its format has one
        (:attr:`sttlog.io.readinfo.ReadInfo.vehicle_id`); groups the flights by airframe.
    time_lost_legs_s : tuple of float, per-leg time lost, s (fleet.json and the report only).
    warnings : tuple of str, the analysis' warnings (fleet.json only).
    """

    name: str
    path: str
    sha256: str | None
    status: str
    reason: str | None = None
    skipped: bool = False
    a_psi: float | None = None
    a_psi_ci95_lo: float | None = None
    a_psi_ci95_hi: float | None = None
    a_beta: float | None = None
    a_beta_ci95_lo: float | None = None
    a_beta_ci95_hi: float | None = None
    airspeed: float | None = None
    delta_max: float | None = None
    n_legs: int | None = None
    time_lost_median_s: float | None = None
    time_lost_total_s: float | None = None
    rigorous_converged: int | None = None
    wall_time_s: float | None = None
    log_start_unix_s: float | None = None
    a_psi_stderr: float | None = None
    a_beta_stderr: float | None = None
    a_psi_a_beta_corr: float | None = None
    vehicle_id: str | None = None
    time_lost_legs_s: tuple[float, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """True when the log was analysed."""
        return self.status == STATUS_OK

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (tuples as lists)."""
        d = asdict(self)
        d["time_lost_legs_s"] = list(self.time_lost_legs_s)
        d["warnings"] = list(self.warnings)
        return d

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> FleetRow:
        """The inverse of :meth:`to_json` (unknown keys ignored)."""
        known = {f.name for f in fields(cls)}
        d = {k: v for k, v in doc.items() if k in known}
        d["time_lost_legs_s"] = tuple(float(v) for v in d.get("time_lost_legs_s") or ())
        d["warnings"] = tuple(d.get("warnings") or ())
        return cls(**d)

    def as_skipped(self) -> FleetRow:
        """This row, marked as taken from up-to-date outputs."""
        return replace(self, skipped=True)


def failed_row(name: str, path: str, sha256: str | None, reason: str,
               wall_time_s: float | None = None) -> FleetRow:
    """The row of a log that could not be analysed."""
    return FleetRow(name=name, path=path, sha256=sha256, status=STATUS_FAILED, reason=reason,
                    wall_time_s=wall_time_s)


def row_from_analysis(name: str, path: str, sha256: str, analysis: Any,
                      wall_time_s: float) -> FleetRow:
    """The row of an analysed log.

    Parameters
    ----------
    name, path, sha256 : str
        The log's output name, path and content hash.
    analysis : sttlog.analysis.pipeline.Analysis
        The result of :func:`sttlog.analysis.pipeline.analyze`.
    wall_time_s : float
        Wall-clock time of reading, analysing and writing, s.
    """
    m = analysis.model
    ident = analysis.identification

    def identified(coef_name: str) -> Any:
        coef = getattr(ident, coef_name, None) if ident is not None else None
        return coef if analysis.model_source.get(coef_name) == "identified" else None

    def interval(coef_name: str) -> tuple[float | None, float | None]:
        coef = identified(coef_name)
        if coef is None:
            return None, None
        return json_num(coef.ci95[0]), json_num(coef.ci95[1])

    def stderr(coef_name: str) -> float | None:
        coef = identified(coef_name)
        return None if coef is None else json_num(coef.stderr)

    corr = None
    if identified("a_psi") is not None and identified("a_beta") is not None:
        unc = getattr(analysis, "uncertainty", None)
        joint = unc.coefficients if unc is not None else None
        if joint is None:
            from sttlog.identify.joint import joint_coefficients

            joint = joint_coefficients(ident)
        corr = json_num(joint.corr_psi_beta)

    legs = analysis.leg_summary
    tb = analysis.log.read.time_base
    t0 = tb.t0_unix_ns if tb is not None else None
    psi_lo, psi_hi = interval("a_psi")
    beta_lo, beta_hi = interval("a_beta")
    return FleetRow(
        name=name, path=path, sha256=sha256, status=STATUS_OK,
        a_psi=json_num(m.a_psi), a_psi_ci95_lo=psi_lo, a_psi_ci95_hi=psi_hi,
        a_beta=json_num(m.a_beta), a_beta_ci95_lo=beta_lo, a_beta_ci95_hi=beta_hi,
        airspeed=json_num(m.airspeed), delta_max=json_num(m.delta_max),
        n_legs=legs.n_legs,
        time_lost_median_s=legs.time_lost_median_s,
        time_lost_total_s=legs.time_lost_total_s,
        rigorous_converged=legs.n_rigorous_converged,
        wall_time_s=float(wall_time_s),
        log_start_unix_s=float(t0) / 1e9 if t0 is not None else None,
        a_psi_stderr=stderr("a_psi"), a_beta_stderr=stderr("a_beta"), a_psi_a_beta_corr=corr,
        vehicle_id=analysis.log.read.vehicle_id,
        time_lost_legs_s=legs.time_lost_s,
        warnings=tuple(str(w) for w in analysis.warnings),
    )


#: fleet.csv columns, in order (the per-leg list and the warnings are in fleet.json only).
CSV_FIELDS: tuple[str, ...] = tuple(
    f.name for f in fields(FleetRow) if f.name not in ("time_lost_legs_s", "warnings"))


def fleet_csv(rows: tuple[FleetRow, ...] | list[FleetRow]) -> str:
    """fleet.csv text: one line per log, empty cells where a value does not exist."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        d = r.to_json()
        w.writerow({k: ("" if d[k] is None else d[k]) for k in CSV_FIELDS})
    return buf.getvalue()


def summary_counts(rows: tuple[FleetRow, ...] | list[FleetRow]) -> dict[str, int]:
    """{"logs", "ok", "failed", "skipped"}."""
    return {"logs": len(rows), "ok": sum(r.ok for r in rows),
            "failed": sum(not r.ok for r in rows), "skipped": sum(r.skipped for r in rows)}


def fleet_json(rows: tuple[FleetRow, ...] | list[FleetRow], meta: dict[str, Any],
               airframes: dict[str, Any]) -> dict[str, Any]:
    """fleet.json content: ``meta`` (run settings), the counts, one record per log and the
    airframes' histories (``airframes``: :func:`pipelines.fleet_airframes.airframes_json`)."""
    return {**meta, "counts": summary_counts(rows), "logs": [r.to_json() for r in rows],
            "airframes": airframes}
