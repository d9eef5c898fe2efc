"""The fleet's inputs: which logs (paths and globs), their output names, their content hash."""

from __future__ import annotations

import glob
import hashlib
import os
import re
from pathlib import Path

from sttlog.errors import InputError, SttlogError

_MAGIC = re.compile(r"[*?\[]")
_CHUNK = 1 << 20


LOG_SUFFIXES = (".mcap", ".bag", ".db3", ".ulg")


def _is_log_candidate(p: Path) -> bool:
    """A glob match that can be a log: a folder (rosbag2), a file with a log suffix
    (kept even if damaged, so that it becomes a failed row rather than vanish), or a file
    whose first bytes are those of a supported format whatever its name."""
    if p.is_dir():
        return True
    if not p.is_file():
        return False
    if p.suffix.lower() in LOG_SUFFIXES:
        return True
    from sttlog.io.detect import sniff

    try:
        return sniff(p) is not None
    except OSError:
        return False


def expand_logs(patterns: list[str] | tuple[str, ...]) -> tuple[Path, ...]:
    """Files, rosbag2 folders and globs -> the logs, sorted and de-duplicated.

    A literal path is taken as it is (it must exist); a glob (``*``, ``?``, ``[``; ``**``
    recurses) keeps its matches that are log files (by content) or folders, so
    ``flights/*`` does not pick up the .json files beside the logs.

    Parameters
    ----------
    patterns : sequence of str
        The LOGS arguments.

    Returns
    -------
    tuple of Path
        Absolute paths, sorted, each once.

    Raises
    ------
    InputError
        No pattern given, a literal path that does not exist, or a glob that matches no log
        (the message names it).
    """
    if not patterns:
        raise InputError("no logs given: name log files, rosbag2 folders or globs")
    found: dict[Path, None] = {}
    for pat in patterns:
        expanded = os.path.expanduser(pat)
        if _MAGIC.search(expanded):
            hits = [Path(h) for h in glob.glob(expanded, recursive=True)]
            hits = [h for h in hits if _is_log_candidate(h)]
            if not hits:
                raise InputError(f"{pat!r} matches no log (MCAP, ROS 1 .bag, .db3, PX4 .ulg "
                                 "file or rosbag2 folder)")
        else:
            p = Path(expanded)
            if not p.exists():
                raise InputError(f"log {pat} not found")
            hits = [p]
        for h in hits:
            found[h.resolve()] = None
    return tuple(sorted(found))


def log_name(path: Path) -> str:
    """A log's name: the folder name of a rosbag2 folder, else the file name without its
    suffix."""
    return path.name if path.is_dir() else path.stem


def output_names(paths: tuple[Path, ...]) -> tuple[str, ...]:
    """The DIR/<name>/ folder of each log: its name, made unique where names collide.

    Colliding names (``a/flight.mcap`` and ``b/flight.mcap``) get ``-<8 hex>`` of their
    absolute path, so a log keeps its folder whatever else is in the run.
    """
    names = [log_name(p) for p in paths]
    counts: dict[str, int] = {}
    for n in names:
        counts[n] = counts.get(n, 0) + 1
    out = []
    for p, n in zip(paths, names, strict=True):
        if counts[n] > 1 or n.startswith(".") or n in ("", "fleet"):
            tag = hashlib.sha256(str(p).encode()).hexdigest()[:8]
            n = f"{n.lstrip('.') or 'log'}-{tag}"
        out.append(n)
    return tuple(out)


def _hash_files(files: list[Path], root: Path | None) -> str:
    h = hashlib.sha256()
    for f in files:
        if root is not None:
            h.update(str(f.relative_to(root)).encode() + b"\0")
        with open(f, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                h.update(chunk)
        if root is not None:
            h.update(b"\0")
    return h.hexdigest()


def content_hash(path: Path) -> str:
    """sha256 (hex) of a log's bytes.

    A file: its bytes (what ``sha256sum`` prints). A rosbag2 folder: its metadata.yaml and
    the .mcap files it lists (names and bytes, in order); a folder that is not a readable
    rosbag2 folder: every file in it. The log is only read.

    Raises
    ------
    OSError
        The log cannot be read at all.
    """
    if path.is_file():
        return _hash_files([path], None)
    from sttlog.io.mcap.files import resolve_files

    try:
        files = list(resolve_files(path))
        meta = path / "metadata.yaml"
        if meta.is_file():
            files.insert(0, meta)
    except SttlogError:
        files = sorted(f for f in path.rglob("*") if f.is_file())
    return _hash_files(files, path)
