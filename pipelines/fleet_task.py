"""One log = one Dask task: analyse it and write its outputs into DIR/<name>/.

:func:`run_log_task` is what the workers run. It reads the log, runs the analyze pipeline
(:func:`sttlog.analysis.pipeline.analyze`), writes the analysis files and then ``fleet_task.json``
(the log's content hash, the settings' fingerprint and its :class:`FleetRow`), each
atomically, before it returns; so a run that dies halfway keeps every log finished so far.
A log whose fleet_task.json says it was analysed with the same bytes and settings is not
analysed again (unless ``force``). Everything heavy is imported inside the task.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pipelines.fleet_row import FleetRow, failed_row

#: The per-log record of the fleet, in DIR/<name>/.
RECORD_NAME = "fleet_task.json"
RECORD_FORMAT = "sttlog-fleet-task/1"


@dataclass(frozen=True)
class LogTask:
    """Everything a worker needs to analyse one log (pickled to the worker).

    Attributes
    ----------
    name : str, output folder name (DIR/<name>/).
    path : str, the log (absolute; a .mcap file or a rosbag2 folder).
    out_dir : str, DIR/<name>/ (absolute).
    reader_doc : dict, the reader's part of --config.
    topics : dict, role -> topic overrides.
    options : sttlog.analysis.pipeline.AnalyzeOptions
    recording : bool, also write recording.rrd.
    force : bool, analyse even when the outputs are up to date.
    fingerprint : str, :func:`settings_fingerprint` of the settings above.
    run_id : str, the run's token, stored in the record: a task re-run within the same run
        (its worker died after it finished, and the result with it) reports its outputs as
        this run's work, not as skipped.
    """

    name: str
    path: str
    out_dir: str
    reader_doc: dict[str, Any] = field(default_factory=dict)
    topics: dict[str, str | None] = field(default_factory=dict)
    options: Any = None
    recording: bool = True
    force: bool = False
    fingerprint: str = ""
    run_id: str = ""


def settings_fingerprint(reader_doc: dict[str, Any], topics: dict[str, str | None],
                         options: Any, recording: bool) -> str:
    """sha256 of everything besides the log's bytes that the outputs depend on.

    Parameters
    ----------
    reader_doc, topics : dict
        The reader's configuration and role overrides.
    options : sttlog.analysis.pipeline.AnalyzeOptions
    recording : bool

    Returns
    -------
    str
        Hex digest; outputs made with another fingerprint are not up to date.
    """
    import sttlog

    c = options.coefficients
    wp = None if options.waypoints is None else [[float(v) for v in p] for p in options.waypoints]
    doc = {
        "sttlog": sttlog.__version__,
        "reader": reader_doc,
        "topics": {k: v for k, v in sorted(topics.items()) if v is not None},
        "acceptance_radius": float(options.acceptance_radius),
        "waypoints": wp,
        "rigorous": bool(options.rigorous),
        "dubins": bool(options.dubins),
        "coefficients": [c.a_psi, c.a_beta, c.delta_max, c.airspeed],
        "recording": bool(recording),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def read_record(out_dir: Path) -> dict[str, Any] | None:
    """DIR/<name>/fleet_task.json, or None when missing or unreadable."""
    try:
        doc = json.loads((out_dir / RECORD_NAME).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == RECORD_FORMAT else None


def up_to_date_row(record: dict[str, Any] | None, out_dir: Path, sha256: str,
                   fingerprint: str) -> FleetRow | None:
    """The stored row when the record shows an ok analysis of these bytes with these settings.

    Up to date means: status ok, same content hash, same settings fingerprint, and every
    output the record lists still present. Failed logs are never up to date (retried).
    """
    if record is None or record.get("status") != "ok":
        return None
    if record.get("sha256") != sha256 or record.get("fingerprint") != fingerprint:
        return None
    if not all((out_dir / n).is_file() for n in record.get("outputs", [])):
        return None
    try:
        return FleetRow.from_json(record["row"])
    except (KeyError, TypeError, ValueError):
        return None


def write_record(out_dir: Path, row: FleetRow, fingerprint: str, outputs: list[str],
                 run_id: str = "") -> Path:
    """Write DIR/<name>/fleet_task.json atomically (after the outputs it lists)."""
    from sttlog.atomic import atomic_output

    doc = {"format": RECORD_FORMAT, "name": row.name, "log": row.path, "sha256": row.sha256,
           "fingerprint": fingerprint, "run_id": run_id, "status": row.status,
           "finished_utc": datetime.now(UTC).isoformat(timespec="seconds"),
           "outputs": outputs, "row": row.to_json()}
    path = out_dir / RECORD_NAME
    with atomic_output(path, "w") as fh:
        fh.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return path


def _analyse(task: LogTask, sha256: str, t0: float) -> tuple[FleetRow, list[str]]:
    import warnings

    from pipelines.fleet_row import row_from_analysis
    from sttlog.analysis.outputs import write_outputs
    from sttlog.analysis.pipeline import analyze
    from sttlog.cli.options import load_log, required_roles

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        flight = load_log(Path(task.path), task.reader_doc, task.topics,
                          required_roles(task.options))
        result = analyze(flight, task.options)
        written = write_outputs(result, task.out_dir, recording=task.recording)
    row = row_from_analysis(task.name, task.path, sha256, result, time.perf_counter() - t0)
    extra = tuple(dict.fromkeys(str(w.message) for w in caught))
    if extra:
        from dataclasses import replace

        row = replace(row, warnings=row.warnings + tuple(e for e in extra
                                                         if e not in row.warnings))
    return row, sorted(p.name for p in written.paths.values())


def _remove_outputs(out_dir: Path) -> None:
    from sttlog.analysis.outputs import FILES

    for name in FILES.values():
        (out_dir / name).unlink(missing_ok=True)


def run_log_task(task: LogTask) -> FleetRow:
    """Analyse one log on a worker and write its outputs; never raises for a bad log.

    A :class:`~sttlog.errors.SttlogError` (unreadable, corrupt, not identifiable, ...)
    becomes a failed row with its message; any other exception a failed row with its type
    and message. A failed log's analysis files are removed (no stale results beside a
    failed record).

    Parameters
    ----------
    task : LogTask

    Returns
    -------
    FleetRow
        ``skipped`` when the outputs were up to date (and not ``force``); a log this run
        already finished (the task re-run after its worker died) is not analysed again.
    """
    from pipelines.fleet_inputs import content_hash
    from sttlog.errors import SttlogError

    t0 = time.perf_counter()
    out = Path(task.out_dir)
    try:
        sha = content_hash(Path(task.path))
    except OSError as err:
        sha = None
        row = failed_row(task.name, task.path, None, f"cannot read the log: {err}")
    if sha is not None:
        record = read_record(out)
        kept = up_to_date_row(record, out, sha, task.fingerprint)
        same_run = bool(task.run_id) and record is not None \
            and record.get("run_id") == task.run_id
        if kept is not None and same_run:  # done by this run already (result lost since)
            return kept
        if kept is not None and not task.force:
            return kept.as_skipped()
    out.mkdir(parents=True, exist_ok=True)
    (out / RECORD_NAME).unlink(missing_ok=True)  # no record = redo, if this run dies now
    outputs: list[str] = []
    if sha is not None:
        try:
            row, outputs = _analyse(task, sha, t0)
        except SttlogError as err:
            row = failed_row(task.name, task.path, sha, str(err), time.perf_counter() - t0)
        except Exception as err:  # the task boundary: any bug is this log's failure
            row = failed_row(task.name, task.path, sha, f"{type(err).__name__}: {err}",
                             time.perf_counter() - t0)
    if not row.ok:
        _remove_outputs(out)
    write_record(out, row, task.fingerprint, outputs, task.run_id)
    return row
