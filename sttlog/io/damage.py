"""Damaged logs: what is opened, how a library's failure on bad bytes is reported, and which
values no aircraft flies.

Three guards, each used by the reader before the data reaches a later stage:

- **What is opened** (:func:`regular_file`, :func:`rosbag2_metadata`): only regular files
  and folders; a FIFO, a device or a folder where a file belongs is a one-line
  :class:`~sttlog.errors.LogError` before any read (``os.stat`` first: opening a FIFO would
  wait for a writer forever). A rosbag2 ``metadata.yaml`` is parsed with its aliases'
  expansion bounded (no alias bombs, no self-references), checked against the keys and
  types sttlog reads, and every file it lists must be inside the folder, listed once, and
  a regular file.
- **One error boundary per reader** (:func:`boundary`): whatever a decoding library raises
  on bad bytes (``AssertionError``, ``struct.error``, ``KeyError``, ``IndexError``,
  ``MemoryError`` and numpy's allocation error, ``UnicodeDecodeError``, sqlite3 errors,
  ``RecursionError`` ...) becomes one ``LogError`` line that names the file, the format,
  the library's words and what to try (``rosbag reindex``, ``mcap recover``, a re-export).
- **Plausibility** (:func:`screen`): where the format has no checksum (an uncompressed ROS 1
  bag, a ULog, a DataFlash log, a sqlite3 bag), flipped bits decode as values. A sample whose
  time is far from its neighbours' (time going backwards, one wild timestamp that would
  stretch the time base), a position that jumps kilometres in one sample, an isolated NaN
  or a huge deflection, speed or rate, a velocity that jumps by 20 g is flagged
  (:attr:`~sttlog.io.readinfo.WarningKind.IMPLAUSIBLE`: how many samples, of which
  signal, where) and left out: a wild time drops the sample, a wild
  value becomes NaN, so the table rows next to it are NaN and identification skips them.
"""

from __future__ import annotations

import contextlib
import math
import os
import sqlite3
import stat
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sttlog.errors import LogError, SttlogError
from sttlog.jit import njit

# ------------------------------------------------------------------ what is opened
_KINDS = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISDIR, "a folder"))


def file_kind(p: Path) -> str | None:
    """None for a regular file, else what ``p`` is ("a named pipe (FIFO)", "a folder" ...);
    symbolic links are followed. Raises LogError when ``p`` does not exist."""
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise LogError(f"{p}: no such file or folder") from None
    except OSError as err:
        raise LogError(f"{p}: cannot be read ({err.strerror or err})") from None
    if stat.S_ISREG(mode):
        return None
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def regular_file(p: Path, role: str = "a log file") -> Path:
    """``p`` if it is a regular file; else a one-line LogError (checked before any open)."""
    kind = file_kind(p)
    if kind is not None:
        raise LogError(f"{p}: is {kind}, not a regular file; expected {role}")
    return p


#: metadata.yaml larger than this is not a rosbag2 metadata file (real ones: a few KiB).
MAX_METADATA_BYTES = 16 << 20


#: Nodes a metadata.yaml may expand to with its aliases (a real one: a few hundred).
MAX_YAML_NODES = 100_000


def _expanded_size(root: yaml.Node, meta: Path) -> int:
    """Nodes of the document with every alias expanded; LogError past MAX_YAML_NODES or
    for a node that contains itself (an alias bomb, a self-reference)."""
    memo: dict[int, int] = {}
    open_: set[int] = set()

    def size(n: yaml.Node) -> int:
        if id(n) in memo:
            return memo[id(n)]
        if id(n) in open_:
            raise LogError(f"{meta}: not a rosbag2 metadata file (a YAML alias refers to the "
                           f"node that contains it, line {n.start_mark.line + 1})")
        open_.add(id(n))
        if isinstance(n, yaml.SequenceNode):
            total = 1 + sum(size(c) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            total = 1 + sum(size(k) + size(v) for k, v in n.value)
        else:
            total = 1
        open_.discard(id(n))
        memo[id(n)] = total
        if total > MAX_YAML_NODES:
            raise LogError(f"{meta}: not a rosbag2 metadata file (its YAML aliases expand to "
                           f"more than {MAX_YAML_NODES} nodes)")
        return total

    return size(root)


def _load_yaml(text: str, meta: Path) -> Any:
    """yaml.safe_load, with the aliases' expansion bounded before anything is built."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node, meta)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _yaml_problem(err: yaml.YAMLError) -> str:
    """One line: the parser's problem and where."""
    mark = getattr(err, "problem_mark", None)
    problem = getattr(err, "problem", None) or str(err).splitlines()[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


@dataclass(frozen=True)
class Rosbag2Metadata:
    """What sttlog reads of a rosbag2 ``metadata.yaml``: the storage plugin, the split files
    in recording order (relative to the folder) and the recorded distro (None: not said)."""

    storage: str
    files: tuple[str, ...]
    distro: str | None


def _str_list(meta: Path, value: Any, key: str) -> list[str]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise LogError(f"{meta}: {key} must be a list, got {type(value).__name__}")
    for v in value:
        if not isinstance(v, str) or not v.strip():
            raise LogError(f"{meta}: {key} must list file names, got {v!r:.60}")
    return value


def rosbag2_metadata(folder: Path) -> Rosbag2Metadata:
    """Read and check ``folder/metadata.yaml`` (:class:`Rosbag2Metadata`).

    Checked before use: a regular file, UTF-8, at most :data:`MAX_METADATA_BYTES`, YAML
    whose aliases expand to at most :data:`MAX_YAML_NODES` nodes and never into
    themselves; ``rosbag2_bagfile_information`` a mapping; ``storage_identifier`` a
    string; ``relative_file_paths`` a list of names, else ``files`` a list of mappings with a
    ``path`` string; every file listed once, inside the folder, and a regular file.

    Raises
    ------
    LogError
        One line naming the file and the key that is wrong.
    """
    meta = folder / "metadata.yaml"
    regular_file(meta, "a rosbag2 metadata.yaml")
    if meta.stat().st_size > MAX_METADATA_BYTES:
        raise LogError(f"{meta}: {meta.stat().st_size} bytes, too large for a rosbag2 "
                       f"metadata file (at most {MAX_METADATA_BYTES})")
    try:
        text = meta.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise LogError(f"{meta}: not a rosbag2 metadata file (not UTF-8 text: byte "
                       f"{err.start})") from None
    try:
        doc = _load_yaml(text, meta)
    except yaml.YAMLError as err:
        raise LogError(f"{meta}: not a rosbag2 metadata file ({_yaml_problem(err)})") from None
    except RecursionError:
        raise LogError(f"{meta}: not a rosbag2 metadata file (nested too deeply)") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise LogError(f"{meta}: not a rosbag2 metadata file (no rosbag2_bagfile_information "
                       "mapping)")
    storage = info.get("storage_identifier", "mcap")
    if not isinstance(storage, str):
        raise LogError(f"{meta}: storage_identifier must be a string, got {storage!r:.60}")
    rel = _str_list(meta, info.get("relative_file_paths"), "relative_file_paths")
    files = info.get("files")
    if files is not None:
        if not isinstance(files, list) or not all(isinstance(f, dict) for f in files):
            raise LogError(f"{meta}: files must be a list of mappings with a path")
        for f in files:
            if "path" not in f:
                raise LogError(f"{meta}: an entry of files has no path")
        paths = _str_list(meta, [f["path"] for f in files], "files[].path")
        rel = rel or paths
    twice = sorted({r for r in rel if rel.count(r) > 1})
    if twice:
        raise LogError(f"{meta}: lists {', '.join(twice)} more than once; every split file "
                       "must be listed once (remove the duplicate entry)")
    root = folder.resolve()
    for r in rel:
        p = (folder / r).resolve()
        if root not in p.parents:
            raise LogError(f"{meta}: lists {r!r}, which is not a file inside {folder}")
        if os.path.lexists(folder / r):  # a missing file: said by the caller, per storage
            regular_file(folder / r, f"a split file of the bag (listed in {meta.name})")
    distro = info.get("ros_distro")
    return Rosbag2Metadata(storage, tuple(rel), distro if isinstance(distro, str) else None)


# ------------------------------------------------------------------ the error boundary
#: What decoding libraries raise on bad bytes (besides their own error types).
LIBRARY_ERRORS: tuple[type[BaseException], ...] = (
    AssertionError, struct.error, KeyError, IndexError, MemoryError, UnicodeError,
    sqlite3.Error, RecursionError, OverflowError, ValueError, TypeError, EOFError,
    AttributeError, zlib.error, OSError, ArithmeticError, LookupError, NotImplementedError,
)

#: What to try, per format (sttlog.io.detect names).
ADVICE = {
    "mcap": "try 'mcap recover' on a copy (it keeps the complete chunks), or re-export the "
            "recording",
    "ros1": "try 'rosbag reindex' on a copy, or re-export the bag",
    "db3": "try 'sqlite3 FILE .recover' or 'ros2 bag reindex' on a copy, or re-export the bag",
    "ulog": "download the log again from the vehicle; a log cut short loads up to the cut",
    "dataflash": "download the .bin again from the flight controller; a log cut short loads "
                 "up to the cut",
}


def one_line(text: str) -> str:
    """``text`` with whitespace runs as one space and other control characters escaped."""
    text = " ".join(text.split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def describe_failure(path: Path | str, fmt_name: str, fmt: str, err: BaseException,
                     stage: str) -> str:
    """One line: the file, the format, what failed and what to try."""
    what = type(err).__name__
    text = one_line(str(err))[:200]
    if isinstance(err, MemoryError):
        text = "it claims more memory than the file holds (a damaged size field)"
    elif isinstance(err, RecursionError):
        text = "nested too deeply"
    at = getattr(err, "offset", None) or getattr(err, "pos", None)
    where = f" at byte {at}" if isinstance(at, int) else ""
    return (f"{path}: a damaged {fmt_name}: {stage} failed{where} ({what}: {text or 'no detail'})"
            f"; {ADVICE.get(fmt, 're-export the log')}")


@contextlib.contextmanager
def boundary(path: Path | str, fmt_name: str, fmt: str, stage: str) -> Iterator[None]:
    """Turn a library's failure on bad bytes inside the block into one LogError line.

    ``stage``: what was being done ("reading the summary", "decoding the messages").
    SttlogError passes unchanged (it already says what is wrong).
    """
    try:
        yield
    except SttlogError as err:
        text = str(err)
        if text.isprintable():
            raise
        # a message quoting the library's words may quote the damaged bytes: one line
        raise type(err)(one_line(text), setting=err.settings) from err
    except LIBRARY_ERRORS as err:
        raise LogError(describe_failure(path, fmt_name, fmt, err, stage)) from err


# ------------------------------------------------------------------ plausibility
#: |value| above which a sample is no aircraft's (per column): m, m/s, rad, rad/s.
LIMITS: dict[str, float] = {
    "x": 2.0e7, "y": 2.0e7,  # farther than half the Earth's circumference from the origin
    "vx": 400.0, "vy": 400.0,  # faster than any skid-to-turn UAV (Mach 1.2)
    "wx": 150.0, "wy": 150.0,  # wind beyond the strongest jet stream
    "airspeed": 400.0,
    "delta_r": math.pi / 2,  # a control surface beyond 90 degrees
    "r": 50.0,  # yaw rate, rad/s (8 turns per second)
    "psi": 1.0e6,  # heading: finite (unwrapped later)
}
#: Columns where one NaN between two values is damage (elsewhere NaN may be the adapter's:
#: a disarmed servo, an unused channel, a rate the topic does not carry).
ISOLATED_NAN = frozenset({"x", "y", "psi", "delta_r"})
#: A position sample farther than this from the median of its neighbours is a jump no
#: aircraft flies (m), unless the sample period is long (see :func:`_jumps`).
JUMP_M = 500.0
#: Fastest ground speed considered flown (m/s), for the jump threshold of slow topics.
MAX_SPEED = 400.0
#: A velocity sample farther than this from the median of its neighbours (m/s), or than
#: MAX_ACCEL (m/s^2, 20 g) times 4 sample periods, is no aircraft's: one damaged message.
VJUMP_MS = 10.0
MAX_ACCEL = 200.0


@dataclass(frozen=True)
class Implausible:
    """Samples of one signal left out: role, topic, what, how many, where (s from t = 0)."""

    role: str
    topic: str
    what: str
    count: int
    first_s: float
    last_s: float

    def message(self) -> str:
        where = (f"at t = {self.first_s:.3f} s" if self.count == 1 or
                 self.first_s == self.last_s else
                 f"between t = {self.first_s:.3f} and {self.last_s:.3f} s")
        return (f"{self.role} topic {self.topic}: {self.count} sample(s) with {self.what} "
                f"{where}: left out (implausible: damaged bytes?)")


@njit(cache=True, nogil=True)
def _insert_sorted(buf: np.ndarray, c: int, v: float) -> int:
    """Insert ``v`` into the sorted ``buf[:c]`` if it is finite; the new count."""
    if not math.isfinite(v):
        return c
    p = c
    while p > 0 and buf[p - 1] > v:
        buf[p] = buf[p - 1]
        p -= 1
    buf[p] = v
    return c + 1


@njit(cache=True, nogil=True)
def _running_median(x: np.ndarray, h: int) -> np.ndarray:
    """Median of the finite values of each window ``x[i-h : i+h+1]`` (clipped at the ends),
    the mean of the two middle ones when their count is even; NaN where there is none.

    O(n k) time for the window k = 2h + 1 and O(k) memory: the window's finite values are
    kept sorted in a small buffer, one insertion and one removal per step.
    """
    n = x.size
    out = np.empty(n)
    buf = np.empty(2 * h + 1)
    c = 0  # finite values in buf, sorted
    for j in range(min(h, n)):  # the first window's right half, before its centre moves
        c = _insert_sorted(buf, c, x[j])
    for i in range(n):
        j = i + h
        if j < n:  # the value entering at the right
            c = _insert_sorted(buf, c, x[j])
        j = i - h - 1
        if j >= 0:  # the value leaving at the left
            v = x[j]
            if math.isfinite(v):
                p = 0
                while buf[p] != v:
                    p += 1
                for q in range(p, c - 1):
                    buf[q] = buf[q + 1]
                c -= 1
        if c == 0:
            out[i] = math.nan
        elif c % 2:
            out[i] = buf[c // 2]
        else:
            out[i] = 0.5 * (buf[c // 2 - 1] + buf[c // 2])
    return out


def _median_filter(x: np.ndarray, k: int) -> np.ndarray:
    """Running median of odd width ``k`` (edges: the window shrinks; NaN values are left
    out of their windows)."""
    n = len(x)
    if n < 3:
        return np.array(x, dtype=float)
    k = min(k, n if n % 2 else n - 1)
    return np.asarray(_running_median(np.ascontiguousarray(x, dtype=float), k // 2))


def _time_outliers(t: np.ndarray) -> np.ndarray:
    """Mask of samples whose time (s, log order) is not that of their neighbours: far from
    the main run of samples (one wild timestamp), or away from the local median by more
    than 20 sample periods and 1 s (time going backwards, a flipped bit)."""
    n = len(t)
    bad = ~np.isfinite(t)
    if n < 5:
        return bad
    ok = np.flatnonzero(~bad)
    tt = t[ok]
    d = np.diff(tt)
    in_order = bool(np.all(d >= 0))  # the usual case: no sort needed
    if not in_order:
        d = np.diff(np.sort(tt))
    pos = d[d > 0]
    period = float(np.median(pos)) if len(pos) else 0.0
    # clusters split at gaps far longer than any recording pause of the same log
    order = np.arange(len(tt)) if in_order else np.argsort(tt, kind="stable")
    gap = max(3600.0, 1e4 * period)
    cuts = np.flatnonzero((d if in_order else np.diff(tt[order])) > gap)
    if len(cuts):
        bounds = np.concatenate([[0], cuts + 1, [len(tt)]])
        sizes = np.diff(bounds)
        big = int(np.argmax(sizes))
        keep = np.zeros(len(tt), dtype=bool)
        keep[order[bounds[big]:bounds[big + 1]]] = True
        bad[ok[~keep]] = True
    ok = np.flatnonzero(~bad)
    if len(ok) >= 5:
        tt = t[ok]
        tol = max(20.0 * period, 1.0)
        if _within(tt, 9, tol):
            return bad
        med = _median_filter(tt, 9)
        bad[ok[np.abs(tt - med) > tol]] = True
    return bad


def _reach(x: np.ndarray, h: int) -> np.ndarray:
    """Per sample, the farthest any value within ``h`` samples of it lies from it."""
    d = np.diff(x)
    if len(x) > 2 * h and bool(np.all(d >= 0)):  # in order (times): the window's ends
        ahead = np.empty_like(x)
        ahead[:-h] = x[h:] - x[:-h]
        ahead[-h:] = x[-1] - x[-h:]
        behind = np.empty_like(x)
        behind[h:] = x[h:] - x[:-h]
        behind[:h] = x[:h] - x[0]
        return np.maximum(ahead, behind)
    lo, hi = x.copy(), x.copy()
    for j in range(1, h + 1):  # shifted copies: faster than scipy's filters at this width
        np.minimum(lo[:-j], x[j:], out=lo[:-j])
        np.minimum(lo[j:], x[:-j], out=lo[j:])
        np.maximum(hi[:-j], x[j:], out=hi[:-j])
        np.maximum(hi[j:], x[:-j], out=hi[j:])
    return np.maximum(x - lo, hi - x)


def _within(x: np.ndarray, k: int, tol: float, y: np.ndarray | None = None) -> bool:
    """Whether no sample of ``x`` (or of the 2-vector ``x, y``) can be farther than ``tol``
    from the running median of width ``k`` around it (:func:`_median_filter`): that median
    lies between the extremes of the window, so no farther than the farthest value within
    ``k // 2`` samples. Then the median filter would flag nothing and is skipped (the usual
    case). NaN or inf anywhere: not decided here (False)."""
    if len(x) < 3:
        return False
    h = k // 2
    x = np.asarray(x, dtype=float)
    y = None if y is None else np.asarray(y, dtype=float)
    if not np.isfinite(x).all() or (y is not None and not np.isfinite(y).all()):
        return False
    reach = _reach(x, h)
    if y is not None:
        reach = np.hypot(reach, _reach(y, h))
    return bool(np.all(reach <= tol * (1.0 - 1e-12)))


def _jumps(t: np.ndarray, x: np.ndarray, y: np.ndarray, least: float, rate: float
           ) -> np.ndarray:
    """Mask of samples of a 2-vector (time order) away from their neighbours' median by
    more than ``least`` (or ``rate`` times 4 sample periods, if more): a position jump
    (least JUMP_M, rate MAX_SPEED), a velocity jump (VJUMP_MS, MAX_ACCEL)."""
    n = len(x)
    if n < 5:
        return np.zeros(n, dtype=bool)
    d = np.diff(t)
    pos = d[d > 0]
    period = float(np.median(pos)) if len(pos) else 0.0
    tol = max(least, rate * 4 * period)
    if _within(x, 7, tol, y):
        return np.zeros(n, dtype=bool)
    mx, my = _median_filter(x, 7), _median_filter(y, 7)
    with np.errstate(invalid="ignore"):
        return np.hypot(x - mx, y - my) > tol


@dataclass(frozen=True)
class Screened:
    """The signals with implausible samples left out, their times (ns, on one clock), and
    what was left out."""

    signals: dict[str, Any]
    t_abs: dict[str, np.ndarray]
    found: tuple[Implausible, ...]

    def messages(self) -> list[str]:
        return [f.message() for f in self.found]


def _span(t: np.ndarray, m: np.ndarray) -> tuple[float, float]:
    tt = t[m]
    tt = tt[np.isfinite(tt)]
    return (float(tt.min()), float(tt.max())) if len(tt) else (math.nan, math.nan)


def _screen_one(role: str, sig: Any, t_ns: np.ndarray, t0: int | None
                ) -> tuple[Any, np.ndarray, list[Implausible], int]:
    t_ns = np.asarray(t_ns, dtype=np.int64)
    ref = int(np.median(t_ns)) if t0 is None and len(t_ns) else (t0 or 0)
    t = (t_ns.astype(float) - float(ref)) / 1e9  # float: a wild stamp must not wrap around
    found: list[Implausible] = []
    bad_t = _time_outliers(t)
    vals = dict(sig.values)
    if bad_t.any():
        good = np.flatnonzero(~bad_t)
        idx = np.flatnonzero(bad_t)
        before = np.searchsorted(good, idx) - 1
        if t0 is None:
            ref = int(t_ns[good].min()) if len(good) else ref
        tg = (t_ns[good].astype(float) - float(ref)) / 1e9
        at = tg[np.clip(before, 0, max(len(good) - 1, 0))] if len(good) else np.zeros(1)
        found.append(Implausible(role, sig.topic, "a time far from that of their neighbours "
                                 "(time going backwards, or a wild timestamp)",
                                 int(bad_t.sum()), float(at.min()), float(at.max())))
        vals = {k: np.asarray(v)[good] for k, v in vals.items()}
        sig = replace(sig, values=vals, t_ns=sig.t_ns[good], log_ns=sig.log_ns[good])
        t_ns = t_ns[good]
    elif t0 is None and len(t_ns):
        ref = int(t_ns.min())
    t = (t_ns.astype(float) - float(ref)) / 1e9
    for k, v in list(vals.items()):
        lim = LIMITS.get(k)
        if lim is None:
            continue
        a = np.asarray(v, dtype=float)
        with np.errstate(invalid="ignore"):
            bad = np.abs(a) > lim  # inf included
        if k in ISOLATED_NAN and len(a) > 2:
            # an adapter leaves runs of NaN where nothing was commanded (PWM 0, an unused
            # channel); one NaN between two values is a damaged number
            nan = np.isnan(a)
            bad[1:-1] |= nan[1:-1] & ~nan[:-2] & ~nan[2:]
        if bad.any():
            lo, hi = _span(t, bad)
            found.append(Implausible(role, sig.topic, f"{k} NaN or beyond {lim:g}",
                                     int(bad.sum()), lo, hi))
            a = a.copy()
            a[bad] = np.nan
            vals[k] = a
    o = (slice(None) if len(t) < 2 or bool(np.all(np.diff(t) >= 0))
         else np.argsort(t, kind="stable"))
    for (ka, kb), least, rate, what, cols in (
            (("x", "y"), JUMP_M, MAX_SPEED, f"a position jump of more than {JUMP_M:g} m",
             ("x", "y", "psi")),
            (("vx", "vy"), VJUMP_MS, MAX_ACCEL, "a velocity jump of more than "
             f"{VJUMP_MS:g} m/s", ("vx", "vy", "r"))):
        if ka not in vals or kb not in vals or not len(t):
            continue
        jump = np.zeros(len(t), dtype=bool)
        jump[o] = _jumps(t[o], np.asarray(vals[ka], dtype=float)[o],
                         np.asarray(vals[kb], dtype=float)[o], least, rate)
        if jump.any():
            lo, hi = _span(t, jump)
            found.append(Implausible(role, sig.topic, f"{what} in one sample",
                                     int(jump.sum()), lo, hi))
            # the message is damaged: its other values of the same kind too
            vals = {k: (np.where(jump, np.nan, np.asarray(v, dtype=float)) if k in cols
                        else v) for k, v in vals.items()}
    return replace(sig, values=vals), t_ns, found, ref


def screen(signals: dict[str, Any], t_abs: dict[str, np.ndarray]) -> Screened:
    """Leave out the implausible samples of every role signal (:class:`Implausible`).

    ``signals``: role -> :class:`~sttlog.io.adapters.base.RoleSignal` (must hold "pose");
    ``t_abs``: role -> sample times, ns, on one clock, in the signal's order. A sample with a
    wild time is dropped (from the signal and its times); a wild value becomes NaN. Where
    is said in seconds from the first kept pose sample (the table's t = 0).
    """
    found: list[Implausible] = []
    sigs, times = dict(signals), dict(t_abs)
    sigs["pose"], times["pose"], found, t0 = _screen_one("pose", signals["pose"],
                                                         t_abs["pose"], None)
    said = {(f.topic, f.what) for f in found}
    pose, t_pose = signals["pose"], t_abs["pose"]
    for role, sig in signals.items():
        if role != "pose":
            if (sig.values is pose.values and t_abs[role] is t_pose and not found
                    and not _time_outliers((np.asarray(t_pose, dtype=np.int64).astype(float)
                                            - float(t0)) / 1e9).any()):
                # the pose's own samples in another role (Odometry: pose and velocity), on
                # the same clock, nothing left out of them: the pose's outcome, as the same
                # screen of the same values and times would give it
                sigs[role], times[role] = replace(sigs["pose"], role=role), times["pose"]
                continue
            sigs[role], times[role], fs, _ = _screen_one(role, sig, t_abs[role], t0)
            # a topic in two roles (Odometry: pose and velocity) is said once
            found += [f for f in fs if (f.topic, f.what) not in said]
            said |= {(f.topic, f.what) for f in fs}
    return Screened(sigs, times, tuple(found))
