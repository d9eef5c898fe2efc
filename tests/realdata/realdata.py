"""Where the real logs of ``manifest.toml`` are, and each one checked against its sha256.

The files are recorded by others (pyulog's, rosbag2's and evo's test data) and are never
committed here. They are looked up under the folder named by the environment variable
``STTLOG_REALDATA``, else ``../shared/realdata`` beside the repository root (CI's copy of
the steering repository's shared/). A file that is absent skips its test with the reason;
a file whose sha256 differs from the manifest fails it (it is not the file the test was
written for). ``scripts/realdata.md`` says how to obtain them.

``python -m tests.realdata.realdata`` lists which files are present and intact;
``python -m tests.realdata.realdata extract OWNER/NAME=GITDIR ...`` writes the files of each
named repository from a local git copy of it (``git show COMMIT:PATH``), checking each sha256.
"""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

MANIFEST = Path(__file__).with_name("manifest.toml")
REPO = Path(__file__).resolve().parents[2]
ENV = "STTLOG_REALDATA"


def root() -> Path:
    """The folder holding the real logs (it may not exist)."""
    env = os.environ.get(ENV)
    return Path(env) if env else REPO.parent / "shared" / "realdata"


@functools.cache
def manifest() -> dict[str, dict[str, object]]:
    """name -> manifest entry (repository, path, commit, licence, size, sha256, checks)."""
    doc = tomllib.loads(MANIFEST.read_text())
    return {f["name"]: f for f in doc["file"]}


@functools.cache
def _sha256(path: Path, mtime_ns: int, size: int) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _check(name: str) -> Path:
    entry = manifest().get(name)
    if entry is None:
        raise KeyError(f"{name} is not in {MANIFEST.name}")
    path = root() / name
    if not path.is_file():
        pytest.skip(f"real log {name} from {entry['repository']} not present: set {ENV} or "
                    f"put the files of tests/realdata/manifest.toml in shared/realdata "
                    f"(looked in {root()}; scripts/realdata.md says how to get them)")
    st = path.stat()
    got = _sha256(path, st.st_mtime_ns, st.st_size)
    if got != entry["sha256"]:
        pytest.fail(f"real log {path} has sha256 {got}, the manifest says {entry['sha256']} "
                    f"({entry['repository']} {entry['path']} at {entry['commit']}): not the "
                    "file these tests were written for")
    return path


def real_file(name: str) -> Path:
    """The verified path of manifest file ``name`` (skips if absent, fails if altered)."""
    return _check(name)


def real_folder(folder: str) -> Path:
    """A bag folder: every manifest file under ``folder`` verified; the folder's path."""
    names = [n for n in manifest() if n.startswith(folder.rstrip("/") + "/")]
    if not names:
        raise KeyError(f"no file of {MANIFEST.name} under {folder}")
    for n in names:
        _check(n)
    return root() / folder


def listing(folder: Path) -> dict[str, tuple[int, int]]:
    """name -> (size, mtime_ns) of every file in ``folder``: to show a reader left it as it was."""
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def _extract(sources: dict[str, Path]) -> int:
    """Write the manifest files of the repositories in ``sources`` (owner/name -> git dir)."""
    bad = 0
    for name, e in manifest().items():
        git = sources.get(str(e["repository"]))
        if git is None:
            continue
        blob = subprocess.run(["git", "-C", str(git), "show", f"{e['commit']}:{e['path']}"],
                              check=True, capture_output=True).stdout
        ok = hashlib.sha256(blob).hexdigest() == e["sha256"]
        bad += not ok
        if ok:
            out = root() / name
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = out.with_name(f".{out.name}.tmp")
            tmp.write_bytes(blob)
            os.replace(tmp, out)
        print(f"  {'wrote' if ok else 'SHA256 DIFFERS, not written'} {name}")
    return 1 if bad else 0


def _status() -> int:
    print(f"real logs under {root()} ({ENV}={os.environ.get(ENV, '')!r})")
    for name, e in manifest().items():
        p = root() / name
        if not p.is_file():
            state = "absent"
        else:
            st = p.stat()
            state = "ok" if _sha256(p, st.st_mtime_ns, st.st_size) == e["sha256"] else "ALTERED"
        print(f"  {state:8} {name}")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["extract"]:
        pairs = [a.split("=", 1) for a in args[1:]]
        sys.exit(_extract({repo: Path(git) for repo, git in pairs}))
    sys.exit(_status())
