"""Waypoints from a file, for logs that carry no waypoints topic (`--waypoints FILE`).

The frame must be stated, so a file cannot be read in the wrong one:

* CSV with a header naming the axes: ``north,east`` (the paper's and NED's x north,
  y east) or ``east,north`` (ENU, REP-103); ``x_north,y_east`` is accepted for the first,
  and with ``xy_north_east=True`` also ``x,y`` (a mission file of `sttlog plan-mission`,
  where x, y are sttlog's x north, y east; a log's ``x,y`` may be ENU, so not by default).
* TOML: ``frame = "ned"`` or ``"enu"`` and ``points = [[a, b], ...]`` in that frame's
  (x, y) order: (north, east) for ned, (east, north) for enu.

Metres, in the same local frame as the log's positions.
"""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import numpy as np

from sttlog.errors import InputError
from sttlog.frames import enu_to_paper, ned_to_paper

_NED = (("north", "east"), ("x_north", "y_east"))
_ENU = (("east", "north"), ("x_east", "y_north"))


def _to_paper(a: np.ndarray, b: np.ndarray, frame: str) -> np.ndarray:
    x, y = ned_to_paper(a, b) if frame == "ned" else enu_to_paper(a, b)
    return np.column_stack([x, y])


def _check(points: np.ndarray, path: Path) -> np.ndarray:
    if points.shape[0] < 2:
        raise InputError(f"{path}: needs at least 2 waypoints, found {points.shape[0]}")
    if not np.all(np.isfinite(points)):
        raise InputError(f"{path}: waypoint coordinates must be finite numbers (m)")
    return points


def read_waypoints(path: str | Path, *, xy_north_east: bool = False) -> np.ndarray:
    """(N, 2) waypoints in the paper's frame (x north, y east), m.

    ``xy_north_east``: a CSV header ``x,y`` states x north, y east.

    Raises
    ------
    InputError
        Missing file, unknown format, frame not stated, or bad numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"waypoints file {str(p)!r} does not exist")
    if p.suffix.lower() == ".toml":
        try:
            doc = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as err:
            raise InputError(f"{p}: not valid TOML ({err})") from None
        frame = str(doc.get("frame", "")).lower()
        if frame not in ("ned", "enu"):
            raise InputError(f'{p}: state the frame: frame = "ned" (north, east) or "enu" '
                             "(east, north)")
        try:
            pts = np.asarray(doc.get("points", []), dtype=float).reshape(-1, 2)
        except (TypeError, ValueError):
            raise InputError(f"{p}: points must be a list of [a, b] number pairs") from None
        return _check(_to_paper(pts[:, 0], pts[:, 1], frame), p)
    if p.suffix.lower() != ".csv":
        raise InputError(f"{p}: waypoints must be a .csv or .toml file")
    with p.open(newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise InputError(f"{p}: empty file")
    head = tuple(h.strip().lower() for h in rows[0][:2])
    if head in _NED or (xy_north_east and head == ("x", "y")):
        frame = "ned"
    elif head in _ENU:
        frame = "enu"
    else:
        ned = "'x,y' or 'north,east'" if xy_north_east else "'north,east'"
        raise InputError(f"{p}: the header must state the frame: {ned} (x north, "
                         f"y east) or 'east,north' (ENU); got {','.join(rows[0])!r}")
    try:
        vals = np.array([[float(r[0]), float(r[1])] for r in rows[1:] if r], dtype=float)
    except (ValueError, IndexError):
        raise InputError(f"{p}: every row needs two numbers (m)") from None
    vals = vals.reshape(-1, 2)
    if not all(math.isfinite(v) for v in vals.ravel()):
        raise InputError(f"{p}: waypoint coordinates must be finite numbers (m)")
    return _check(_to_paper(vals[:, 0], vals[:, 1], frame), p)
