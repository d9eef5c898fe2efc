"""Waypoints from a file, for logs that carry no waypoints topic (`--waypoints FILE`).

The frame must be stated, so a file cannot be read in the wrong one:

* CSV with a header naming the axes: ``north,east`` (the paper's and NED's x north,
  y east) or ``east,north`` (ENU, REP-103); ``x_north,y_east`` is accepted for the first,
  and with ``xy_north_east=True`` also ``x,y`` (a mission file of `sttlog plan-mission`,
  where x, y are sttlog's x north, y east; a log's ``x,y`` may be ENU, so not by default).
* TOML: ``frame = "ned"`` or ``"enu"`` and ``points = [[a, b], ...]`` in that frame's
  (x, y) order: (north, east) for ned, (east, north) for enu.

Metres, in the same local frame as the log's positions. The file is checked before it is
parsed (:func:`sttlog.inputs.read_text`: a regular file, at most 8 MiB, UTF-8), and holds
at most :data:`sttlog.inputs.MAX_WAYPOINTS` waypoints, each coordinate within 1e7 m.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from sttlog.errors import InputError
from sttlog.frames import enu_to_paper, ned_to_paper
from sttlog.inputs import MAX_WAYPOINTS, POSITION, WAYPOINTS_BYTES, read_text

_NED = (("north", "east"), ("x_north", "y_east"))
_ENU = (("east", "north"), ("x_east", "y_north"))


def _to_paper(a: np.ndarray, b: np.ndarray, frame: str) -> np.ndarray:
    x, y = ned_to_paper(a, b) if frame == "ned" else enu_to_paper(a, b)
    return np.column_stack([x, y])


def _check(points: np.ndarray, path: Path) -> np.ndarray:
    if points.shape[0] < 2:
        raise InputError(f"{path}: needs at least 2 waypoints, found {points.shape[0]}")
    _count(points.shape[0], path)
    if not np.all(np.isfinite(points)):
        raise InputError(f"{path}: waypoint coordinates must be finite numbers (m)")
    far = np.flatnonzero(np.abs(points).max(axis=1) > POSITION.hi)
    if far.size:
        raise InputError(f"{path}: waypoint {far[0] + 1} is {np.abs(points[far[0]]).max():.3g} "
                         f"m from the origin; coordinates must be within {POSITION.hi:g} m")
    return points


def _count(n: int, path: Path) -> None:
    if n > MAX_WAYPOINTS:
        raise InputError(f"{path}: {n:,} waypoints; at most {MAX_WAYPOINTS:,} are planned (a "
                         "mission of more is not a mission; is it the right file?)")


def read_waypoints(path: str | Path, *, xy_north_east: bool = False) -> np.ndarray:
    """(N, 2) waypoints in the paper's frame (x north, y east), m.

    ``xy_north_east``: a CSV header ``x,y`` states x north, y east.

    Raises
    ------
    InputError
        Missing file, unknown format, frame not stated, or bad numbers.
    """
    from sttlog.io.config import parse_toml

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".toml", ".csv"):
        raise InputError(f"{p}: waypoints must be a .csv or .toml file")
    text = read_text(p, "waypoints file", WAYPOINTS_BYTES)
    if suffix == ".toml":
        doc = parse_toml(text, str(p))
        frame = str(doc.get("frame", "")).lower()
        if frame not in ("ned", "enu"):
            raise InputError(f'{p}: state the frame: frame = "ned" (north, east) or "enu" '
                             "(east, north)")
        points = doc.get("points", [])
        if not isinstance(points, list) or not all(
                isinstance(q, list) and len(q) == 2 and all(
                    isinstance(v, int | float) and not isinstance(v, bool) for v in q)
                for q in points):
            raise InputError(f"{p}: points must be a list of [a, b] number pairs")
        _count(len(points), p)
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        return _check(_to_paper(pts[:, 0], pts[:, 1], frame), p)
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if header is None:
            raise InputError(f"{p}: empty file")
        head = tuple(h.strip().lower() for h in header[:2])
        if head in _NED or (xy_north_east and head == ("x", "y")):
            frame = "ned"
        elif head in _ENU:
            frame = "enu"
        else:
            ned = "'x,y' or 'north,east'" if xy_north_east else "'north,east'"
            raise InputError(f"{p}: the header must state the frame: {ned} (x north, "
                             f"y east) or 'east,north' (ENU); got {','.join(header)[:80]!r}")
        vals: list[tuple[float, float]] = []
        for row in reader:
            if not row:
                continue
            try:
                a, b = float(row[0]), float(row[1])
            except (ValueError, IndexError):
                raise InputError(f"{p}: line {reader.line_num}: every row needs two numbers "
                                 f"(m), got {','.join(row)[:80]!r}") from None
            if not (math.isfinite(a) and math.isfinite(b)):
                raise InputError(f"{p}: line {reader.line_num}: waypoint coordinates must be "
                                 "finite numbers (m)")
            vals.append((a, b))
            _count(len(vals), p)
    except csv.Error as err:
        raise InputError(f"{p}: line {reader.line_num}: not CSV: {err}") from None
    pts = np.array(vals, dtype=float).reshape(-1, 2)
    return _check(_to_paper(pts[:, 0], pts[:, 1], frame), p)
