"""Fuzz harness (not a test): seeded damage of every log form and of the side inputs, run
through ``sttlog info``, ``identify`` and ``analyze``; counts per exit class and form.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/fuzz.py --out /tmp/fuzz --inputs 2000 --jobs 2

Inputs: a short simulated flight (:mod:`sttlog.sim`, 40 s) written in each storage form
(``mcap``, ``bag`` ROS 1, ``db3`` rosbag2 sqlite3 folder, ``ulg`` PX4 ULog, ``bin``
ArduPilot DataFlash), each damaged by :mod:`sttlog.bench.mutate` (the case's seed picks the
mutation); ``yaml`` (a sqlite3 folder whose metadata.yaml is damaged); ``special`` (a FIFO,
a folder, /dev/zero or /dev/null where a log belongs, a split file that is a folder); and
the side inputs ``config`` (a damaged TOML config), ``waypoints`` (a damaged waypoints file)
and ``plan`` (planner numbers at their edges: 0, denormals, 1e308, inf, nan).

Every command runs on a copy of the input in a fresh folder, in a child process with a
60 s timeout (``--timeout``) and a 3 GB address-space limit (``--mem-gb``, RLIMIT_AS),
child environment ``MIMALLOC_ARENA_RESERVE=65536`` (the Rust reader's allocator otherwise
reserves 1 GiB of address space up front) and single-threaded BLAS. By default the children
are forked from a warm server (the imports and the numba cache loaded once; each command
still runs ``sttlog.cli.main`` in a process of its own); ``--cold`` starts
``python -m sttlog.cli`` per command instead (subprocess with ``preexec_fn`` setting the
limit). Besides the three commands, every log input gets the ``read`` probe: what
``identify`` does without its report (``read_flightlog`` and ``identify``, coefficients
compared as for identify), in a forked child as well; ``--identify-every N`` runs the full
``sttlog identify`` (report included, 5x the time) on every N-th input only.
``analyze`` runs where ``identify`` exited 0 (it reads the log with the same reader
first), on every ``--analyze-every``-th input of a form (default 1: all; ``--analyze-all``
runs it whatever identify did).

Exit classes: ``error`` (exit 2, one line ``sttlog: error: ...``), ``error_lines`` (exit 2,
more than one line), ``warned`` (exit 0 with a warning the intact input does not give),
``ok`` (exit 0, no new warning; for ``identify`` the coefficients are compared with those of
the intact log: ``ok`` within 5 %, ``ok_differs`` beyond), ``traceback``, ``memory``
(MemoryError, numpy's allocation error, bad_alloc), ``hang`` (timeout), ``crash`` (killed
by a signal), ``other`` (another exit code). Besides: ``modified`` (the input's sha256
changed) and ``leftover`` (temporary files left in the output folder, or new files beside
the input). Writes ``<out>/results.jsonl`` (one record per command) and
``<out>/summary.json``; failing cases' folders are kept under ``<out>/failed/``.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import math
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

FORMS = ("mcap", "mcapraw", "bag", "db3", "ulg", "bin", "yaml", "special", "config",
         "waypoints", "plan")
LOG_FORMS = ("mcap", "mcapraw", "bag", "db3", "ulg", "bin")
SUFFIX = {"mcap": ".mcap", "mcapraw": ".mcap", "bag": ".bag", "ulg": ".ulg", "bin": ".bin"}
#: Config each form is read with (the ULog stores the servo control, DataFlash PWM).
FORM_CONFIG = {"ulg": "[rudder]\nscale = 0.35\n", "bin": "[rudder]\nfull_throw = 0.35\n"}
CHILD_ENV = {"MIMALLOC_ARENA_RESERVE": "65536", "MALLOC_ARENA_MAX": "2",
             "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
             "NUMBA_NUM_THREADS": "1", "RAYON_NUM_THREADS": "1", "MPLBACKEND": "Agg",
             "NO_COLOR": "1", "COLUMNS": "100"}
FAILING = {"traceback", "memory", "hang", "crash", "other", "ok_differs"}
BASE_CONFIG = """[topics]
pose = "/odom"
rudder = "/rudder"

[rudder]
scale = 1.0
offset = 0.0

[frames]
world = "auto"

[timebase]
rate_hz = 50.0
max_gap_s = 0.5
clock = "auto"
"""
BASE_WAYPOINTS = "north,east\n0,0\n600,0\n600,600\n0,600\n"


# ------------------------------------------------------------------ the intact inputs
def write_clean(d: Path) -> dict[str, Path]:
    """The simulated flight in every storage form (written once into ``d``)."""
    from sttlog.sim import (
        SimConfig,
        simulate,
        write_bag,
        write_dataflash,
        write_db3,
        write_mcap,
        write_ulog,
    )

    d.mkdir(parents=True, exist_ok=True)
    done = d / "done"
    paths = {"mcap": d / "f.mcap", "mcapraw": d / "raw.mcap", "bag": d / "f.bag",
             "db3": d / "f_db3",
             "ulg": d / "f.ulg", "bin": d / "f.bin"}
    if not done.exists():
        f = simulate(SimConfig(seed=11, duration=40.0))
        write_mcap(f, paths["mcap"], chunk_size=64 << 10, truth_json=False)
        write_mcap(f, paths["mcapraw"], compression="none", chunk_size=64 << 10,
                   truth_json=False)
        write_bag(f, paths["bag"], truth_json=False)
        write_db3(f, paths["db3"], truth_json=False)
        write_ulog(f, paths["ulg"], rudder_scale=0.35, truth_json=False)
        write_dataflash(f, paths["bin"], truth_json=False)
        done.write_text("ok\n")
    return paths


# ------------------------------------------------------------------ building one case
def _place_log(form: str, clean: dict[str, Path], case: Path, seed: int) -> tuple[Path, str]:
    """The damaged log of ``form`` in ``case``; (its path, what was done)."""
    from sttlog.bench.mutate import mutate_log, mutate_yaml

    if form in SUFFIX:
        data, name, what = mutate_log(clean[form].read_bytes(), form.replace("raw", ""),
                                      seed)
        p = case / f"log{SUFFIX[form]}"
        p.write_bytes(data)
        return p, f"{name}: {what}"
    folder = case / "log_db3"
    shutil.copytree(clean["db3"], folder)
    (db3,) = sorted(folder.glob("*.db3"))
    if form == "db3":
        data, name, what = mutate_log(db3.read_bytes(), "db3", seed)
        db3.write_bytes(data)
        return folder, f"{name}: {what}"
    meta = folder / "metadata.yaml"
    new, what = mutate_yaml(meta.read_text(), db3.name, seed)
    if isinstance(new, bytes):
        meta.write_bytes(new)
    else:
        meta.write_text(new)
    return folder, what


def _place_special(clean: dict[str, Path], case: Path, seed: int) -> tuple[Path, str]:
    kind = seed % 7
    if kind == 0:
        p = case / "pipe.mcap"
        os.mkfifo(p)
        return p, "a FIFO named .mcap"
    if kind == 1:
        p = case / "folder.bag"
        p.mkdir()
        (p / "x.txt").write_text("x")
        return p, "a folder named .bag"
    if kind == 2:
        p = case / "zero.ulg"
        p.symlink_to("/dev/zero")
        return p, "a symlink to /dev/zero"
    if kind == 3:
        p = case / "null.bin"
        p.symlink_to("/dev/null")
        return p, "a symlink to /dev/null"
    folder = case / "log_db3"
    shutil.copytree(clean["db3"], folder)
    (db3,) = sorted(folder.glob("*.db3"))
    if kind == 4:
        db3.unlink()
        db3.mkdir()
        return folder, "the split .db3 file is a folder"
    if kind == 5:
        os.mkfifo(folder / "pipe.db3")
        meta = folder / "metadata.yaml"
        meta.write_text(meta.read_text().replace(f"- {db3.name}", "- pipe.db3", 1)
                        .replace(f"path: {db3.name}", "path: pipe.db3", 1))
        return folder, "the split .db3 file is a FIFO"
    (folder / "metadata.yaml").unlink()
    (folder / "metadata.yaml").mkdir()
    return folder, "metadata.yaml is a folder"


def _bad_value(r: random.Random) -> str:
    return r.choice(['"x"', "true", "1e308", "-1", "1e9", "nan", "inf", "-inf", "0",
                     "5e-324", "[]", "{}", "[1, [2]]", '""', "9223372036854775808",
                     "2024-03-18T14:49:20Z", '"' + "a" * 5000 + '"'])


def _place_config(clean: dict[str, Path], case: Path, seed: int) -> tuple[Path, Path, str]:
    r = random.Random(seed)
    cfg = case / "cfg.toml"
    lines = BASE_CONFIG.splitlines()
    kind = r.randrange(10)
    if kind < 6:  # one key set to a bad value
        keys = [i for i, ln in enumerate(lines) if "=" in ln]
        i = r.choice(keys)
        k = lines[i].split("=")[0].strip()
        v = _bad_value(r)
        lines[i] = f"{k} = {v}"
        extra = r.choice(["", "\n[rudder]\nservo_index = true\n", "\n[vehicle]\ndelta_max = "
                          + _bad_value(r) + "\n", "\n[window]\nstart = " + _bad_value(r) + "\n"])
        text = "\n".join(lines) + "\n"
        if extra and "[rudder]" in extra:
            text = text.replace("[rudder]\n", "[rudder]\nservo_index = true\n", 1)
        elif extra:
            text += extra
        cfg.write_text(text)
        what = f"config {k} = {v[:40]}" + (f" + {extra.strip()[:40]}" if extra else "")
    elif kind == 6:
        cfg.write_bytes(r.randbytes(r.choice((10, 4000))))
        what = "config: binary"
    elif kind == 7:
        cfg.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
        what = "config: nested 5000 deep"
    elif kind == 8:
        cfg.mkdir()
        what = "config: a folder"
    else:
        from sttlog.bench.mutate import bitflip

        data, w = bitflip(BASE_CONFIG.encode(), r, "")
        cfg.write_bytes(data)
        what = "config " + w
    log = case / "log.mcap"
    shutil.copyfile(clean["mcap"], log)
    return log, cfg, what


def _place_waypoints(clean: dict[str, Path], case: Path, seed: int) -> tuple[Path, Path, str]:
    r = random.Random(seed)
    wp = case / "wp.csv"
    kind = r.randrange(8)
    if kind == 0:
        wp.write_bytes(r.randbytes(3000))
        what = "waypoints: binary"
    elif kind == 1:
        wp.mkdir()
        what = "waypoints: a folder"
    elif kind == 2:
        wp = case / "wp.toml"
        wp.write_text('frame = "ned"\npoints = ' + "[" * 3000 + "]" * 3000 + "\n")
        what = "waypoints: nested 3000 deep"
    elif kind == 3:
        n = r.choice((1, 0, 200000))
        wp.write_text("north,east\n" + "".join(f"{i},{i}\n" for i in range(n)))
        what = f"waypoints: {n} rows"
    else:
        rows = BASE_WAYPOINTS.splitlines()
        i = r.randrange(len(rows))
        rows[i] = r.choice(["nan,0", "1e308,1e308", "x,y", "1,2,3", "", "inf,-inf",
                            "5e-324,0", "0,0", ",", "1;2", "\x00\xff"])
        wp.write_text("\n".join(rows) + "\n")
        what = f"waypoints row {i} = {rows[i]!r}"
    log = case / "log.mcap"
    shutil.copyfile(clean["mcap"], log)
    return log, wp, what


PLAN_EDGES = ["0", "-0", "5e-324", "1e-300", "1e308", "-1e308", "inf", "-inf", "nan", "-1",
              "1e17", "3.14159", "x", "1e999"]


def _plan_args(seed: int) -> tuple[list[str], str]:
    r = random.Random(seed)
    good = {"start": "0,0,0", "goal": "400,300,1.5", "airspeed": "18", "a-psi": "1.2",
            "a-beta": "-0.8", "delta-max": "0.35", "wind": "2,1"}
    keys = r.sample(sorted(good), r.randint(1, 3))
    for k in keys:
        e = r.choice(PLAN_EDGES)
        if k in ("start", "goal"):
            parts = good[k].split(",")
            parts[r.randrange(3)] = e
            good[k] = ",".join(parts)
        elif k == "wind":
            good[k] = f"{e},{r.choice(PLAN_EDGES)}"
        else:
            good[k] = e
    method = r.choice(["fast", "rigorous", "both"])
    args = ["plan"] + [x for k, v in good.items() for x in (f"--{k}", v)]
    args += ["--method", method] + (["--json"] if r.random() < 0.5 else [])
    return args, f"plan {' '.join(f'{k}={good[k]}' for k in keys)} {method}"


def build_case(form: str, i: int, seed: int, clean: dict[str, Path], case: Path
               ) -> tuple[list[tuple[str, list[str]]], list[Path], str]:
    """The commands of case ``i`` (label, argv), the inputs to watch, and its description."""
    case.mkdir(parents=True)
    out = case / "out"
    if form == "plan":
        args, what = _plan_args(seed)
        return [("plan", args)], [], what
    cfg_args: list[str] = []
    if form == "config":
        log, cfg, what = _place_config(clean, case, seed)
        return [("identify", ["identify", str(log), "--out", str(out / "identify"),
                              "--config", str(cfg)])], [log, cfg], what
    if form == "waypoints":
        log, wp, what = _place_waypoints(clean, case, seed)
        return [("analyze", ["analyze", str(log), "--out", str(out / "analyze"),
                             "--waypoints", str(wp), "--no-rigorous", "--no-recording"])], \
            [log, wp], what
    if form == "special":
        log, what = _place_special(clean, case, seed)
    else:
        log, what = _place_log(form, clean, case, seed)
    if form in FORM_CONFIG:
        c = case / "read.toml"
        c.write_text(FORM_CONFIG[form])
        cfg_args = ["--config", str(c)]
    cmds = [("info", ["info", str(log), *cfg_args[:0]]),
            ("read", ["read", str(log), "--out", str(out / "read"), *cfg_args]),
            ("identify", ["identify", str(log), "--out", str(out / "identify"), *cfg_args]),
            ("analyze", ["analyze", str(log), "--out", str(out / "analyze"), *cfg_args])]
    return cmds, [log], what


# ------------------------------------------------------------------ running one command
def _digest(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for p in paths:
        items = sorted(p.rglob("*")) if p.is_dir() and not p.is_symlink() else [p]
        for q in items:
            h.update(str(q).encode())
            try:
                st = os.lstat(q)
            except OSError:
                continue
            h.update(str((st.st_mode, st.st_size)).encode())
            if q.is_file() and not q.is_symlink():
                import stat as _st

                if _st.S_ISREG(st.st_mode):
                    h.update(q.read_bytes())
    return h.hexdigest()


def _listing(case: Path) -> set[str]:
    out = set()
    for root, dirs, files in os.walk(case):
        rel = os.path.relpath(root, case)
        if rel == "out" or rel.startswith("out" + os.sep):
            continue
        for f in files + dirs:
            if not (rel == "." and f == "out"):
                out.add(os.path.join(rel, f))
    return out


def _limit(mem_gb: float) -> None:
    lim = int(mem_gb * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (lim, lim))


def _run_forked(argv: list[str], cwd: Path, timeout: float, mem_gb: float
                ) -> tuple[int | None, int | None, str, str, float]:
    """(exit code, signal, stdout, stderr, seconds) of ``sttlog argv`` in a forked child."""
    so, se = cwd / ".stdout", cwd / ".stderr"
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 1
        try:
            os.setsid()
            _limit(mem_gb)
            os.chdir(cwd)
            for fd, path in ((1, so), (2, se)):
                f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(f, fd)
                os.close(f)
            from sttlog.cli import app

            try:
                if argv[0] == "read":
                    code = _probe(argv[1:])
                else:
                    app(args=argv, prog_name="sttlog")
                    code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
            except BaseException:
                traceback.print_exc()
                code = 1
        except BaseException:
            try:
                traceback.print_exc()
            except BaseException:
                pass
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            except BaseException:
                pass
            os._exit(code)
    deadline = t0 + timeout
    status = None
    while True:
        done, st = os.waitpid(pid, os.WNOHANG)
        if done:
            status = st
            break
        if time.monotonic() > deadline:
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            break
        time.sleep(0.02)
    dt = time.monotonic() - t0
    out = so.read_text(errors="replace") if so.exists() else ""
    err = se.read_text(errors="replace") if se.exists() else ""
    for p in (so, se):
        p.unlink(missing_ok=True)
    if status is None:
        return None, None, out, err, dt
    if os.WIFSIGNALED(status):
        return None, os.WTERMSIG(status), out, err, dt
    return os.WEXITSTATUS(status), None, out, err, dt


def _probe(argv: list[str]) -> int:
    """``read LOG [--config C] --out D``: what ``identify`` does without its report:
    read_flightlog (warnings printed as ``warning: ...``) and identify, coefficients.json
    written into D. Exit 2 with one ``sttlog: error:`` line on a domain error."""
    import warnings

    from sttlog.cli.options import split_config
    from sttlog.errors import SttlogError
    from sttlog.identify import identify
    from sttlog.io import read_flightlog
    from sttlog.io.config import config_from_dict

    log, out = Path(argv[0]), Path(argv[argv.index("--out") + 1])
    cfg_path = Path(argv[argv.index("--config") + 1]) if "--config" in argv else None
    try:
        with warnings.catch_warnings(record=True) as got:
            warnings.simplefilter("always")
            doc, delta_max = split_config(cfg_path)
            flight = read_flightlog(log, config=config_from_dict(doc, "config"))
            ident = identify(flight, delta_max=delta_max)
        for w in got:
            print(f"warning: {w.message}", file=sys.stderr)
        out.mkdir(parents=True, exist_ok=True)
        (out / "coefficients.json").write_text(json.dumps(ident.to_json(), allow_nan=False))
        return 0
    except SttlogError as err:
        print(f"sttlog: error: {err}", file=sys.stderr)
        return 2


def _run_cold(argv: list[str], cwd: Path, timeout: float, mem_gb: float
              ) -> tuple[int | None, int | None, str, str, float]:
    t0 = time.monotonic()
    env = {**os.environ, **CHILD_ENV}
    try:
        res = subprocess.run([sys.executable, "-m", "sttlog.cli", *argv], cwd=cwd, env=env,
                             capture_output=True, timeout=timeout, text=True, errors="replace",
                             preexec_fn=lambda: _limit(mem_gb), start_new_session=True)
    except subprocess.TimeoutExpired as e:
        return None, None, str(e.stdout or ""), str(e.stderr or ""), time.monotonic() - t0
    dt = time.monotonic() - t0
    if res.returncode < 0:
        return None, -res.returncode, res.stdout, res.stderr, dt
    return res.returncode, None, res.stdout, res.stderr, dt


_PYWARN = re.compile(r"^\S+:\d+: \w*Warning: ")


def _lines(text: str) -> list[str]:
    """The non-blank lines of an output, a Python warning's source line dropped."""
    out: list[str] = []
    skip = False
    for ln in text.splitlines():
        if skip and ln.startswith("  "):
            skip = False
            continue
        skip = bool(_PYWARN.match(ln))
        if ln.strip():
            out.append(_PYWARN.sub("warning: ", ln).strip())
    return out


def _warn_lines(text: str) -> set[str]:
    return {ln for ln in _lines(text)
            if any(w in ln.lower() for w in ("warn", "damaged", "cut short", "implausible",
                                             "left out", "skipped"))}


def classify(code: int | None, sig: int | None, out: str, err: str,
             baseline: set[str] | None) -> str:
    """The exit class of one command (see the module docstring)."""
    if code is None and sig is None:
        return "hang"
    mem = ("MemoryError" in err or "bad_alloc" in err or "Unable to allocate" in err
           or "memory allocation failed" in err)
    if mem and code != 2:
        return "memory"
    if "Traceback (most recent call last)" in err:
        return "traceback"
    if sig is not None:
        return "crash"
    if code == 2:
        lines = _lines(err)
        errs = [ln for ln in lines if ln.startswith("sttlog: error: ")]
        others = [ln for ln in lines if not ln.startswith("sttlog: error: ")
                  and ln not in _warn_lines(ln)]
        return "error" if len(errs) == 1 and not others else "error_lines"
    if code == 0:
        new = _warn_lines(out + "\n" + err) - (baseline or set())
        return "warned" if new else "ok"
    return "other"


def _coefficients(out_dir: Path) -> dict[str, float] | None:
    p = out_dir / "coefficients.json"
    try:
        doc = json.loads(p.read_text())
        return {"a_psi": float(doc["a_psi"]["value"]),
                "a_beta": float(doc["a_beta"]["value"]) if doc.get("a_beta") else math.nan}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _within(c: dict[str, float] | None, ref: dict[str, float] | None, tol: float = 0.05
            ) -> bool:
    if c is None or ref is None:
        return False
    return all(abs(c[k] - ref[k]) <= tol * abs(ref[k]) for k in ref if math.isfinite(ref[k]))


def _leftovers(case: Path, before: set[str]) -> list[str]:
    left = []
    for root, _dirs, files in os.walk(case):
        left += [os.path.join(root, f) for f in files if f.endswith(".tmp")
                 or f.startswith("tmp")]
    left += sorted(_listing(case) - before)
    return left


# ------------------------------------------------------------------ the pool
_STATE: dict[str, Any] = {}


def _warm() -> None:
    """Import what the commands use (not rerun: its threads do not survive a fork)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for k, v in CHILD_ENV.items():
        os.environ.setdefault(k, v)
    if _STATE.get("cold"):
        return
    import matplotlib

    matplotlib.use("Agg")
    import typer.main

    import sttlog.analysis.pipeline
    import sttlog.cli
    import sttlog.cli.analyze
    import sttlog.cli.identify
    import sttlog.cli.logs
    import sttlog.cli.plan
    import sttlog.identify
    import sttlog.io
    import sttlog.report.identification  # noqa: F401
    from sttlog.cli import app

    typer.main.get_command(app)  # the click command built once: typer's lazy imports done


def run_case(job: dict[str, Any]) -> list[dict[str, Any]]:
    """Build case ``job`` in its folder, run its commands, classify each."""
    form, i, seed = job["form"], job["i"], job["seed"]
    case = Path(job["root"]) / f"{form}_{i:05d}"
    shutil.rmtree(case, ignore_errors=True)
    clean = {k: Path(v) for k, v in job["clean"].items()}
    try:
        cmds, inputs, what = build_case(form, i, seed, clean, case)
    except Exception as err:  # the harness's own failure: reported, not hidden
        return [{"form": form, "i": i, "seed": seed, "cmd": "build", "cls": "harness",
                 "what": repr(err)}]
    runner = _run_cold if job["cold"] else _run_forked
    recs: list[dict[str, Any]] = []
    ident_ok = True
    for label, argv in cmds:
        if label == "analyze" and form != "waypoints" and not job["analyze_all"] and (
                not ident_ok or i % job["analyze_every"]):
            continue
        if label == "identify" and form != "config" and i % job["identify_every"]:
            continue
        before = _listing(case)
        digest = _digest(inputs)
        code, sig, out, err, dt = runner(argv, case, job["timeout"], job["mem_gb"])
        base = job["baseline"].get(f"{form}:{label}") if form in LOG_FORMS or form in (
            "yaml", "config", "waypoints") else None
        cls = classify(code, sig, out, err, None if base is None else set(base["warn"]))
        rec: dict[str, Any] = {"form": form, "i": i, "seed": seed, "cmd": label, "cls": cls,
                               "code": code, "sig": sig, "s": round(dt, 2), "what": what}
        if label in ("read", "identify", "analyze") and code == 0 and base and base.get("coef"):
            coef = _coefficients(case / "out" / label)
            rec["coef"] = coef
            if cls == "ok" and not _within(coef, base["coef"]):
                rec["cls"] = cls = "ok_differs"
        if label in ("read", "identify"):
            ident_ok = code == 0
        if _digest(inputs) != digest:
            rec["modified"] = True
        left = _leftovers(case, before)
        if left:
            rec["leftover"] = left[:5]
        if cls in FAILING or cls == "error_lines" or rec.get("modified") or left:
            rec["stderr"] = err[-3000:]
            rec["stdout"] = out[-1500:]
        recs.append(rec)
    bad = any(r["cls"] in FAILING or r.get("modified") or r.get("leftover") for r in recs)
    if bad:
        dest = Path(job["failed"]) / case.name
        shutil.rmtree(dest, ignore_errors=True)
        try:
            shutil.copytree(case, dest, symlinks=True, ignore=lambda d, n: [
                x for x in n if Path(d, x).is_fifo()])
        except OSError:
            pass
    shutil.rmtree(case, ignore_errors=True)
    return recs


def baselines(clean: dict[str, Path], root: Path, cold: bool, timeout: float, mem_gb: float
              ) -> dict[str, dict[str, Any]]:
    """The warning lines and coefficients of the intact inputs, per form and command."""
    out: dict[str, dict[str, Any]] = {}
    runner = _run_cold if cold else _run_forked
    for form in LOG_FORMS:
        src = clean[form]
        case = root / f"baseline_{form}"
        shutil.rmtree(case, ignore_errors=True)
        case.mkdir(parents=True)
        log = case / src.name
        (shutil.copytree if src.is_dir() else shutil.copyfile)(src, log)
        cfg: list[str] = []
        if form in FORM_CONFIG:
            (case / "read.toml").write_text(FORM_CONFIG[form])
            cfg = ["--config", str(case / "read.toml")]
        for label, argv in (("info", ["info", str(log)]),
                            ("read", ["read", str(log), "--out", str(case / "out" / "read"),
                                      *cfg]),
                            ("identify", ["identify", str(log), "--out",
                                          str(case / "out" / "identify"), *cfg]),
                            ("analyze", ["analyze", str(log), "--out",
                                         str(case / "out" / "analyze"), *cfg])):
            code, sig, o, e, dt = runner(argv, case, timeout * 2, mem_gb)
            if code != 0:
                raise SystemExit(f"baseline {form} {label} failed ({code}, {sig}): {e[-2000:]}")
            rec = {"warn": sorted(_warn_lines(o + "\n" + e)), "s": dt,
                   "coef": _coefficients(case / "out" / label)}
            out[f"{form}:{label}"] = rec
            print(f"baseline {form:5s} {label:8s} {dt:5.1f} s  {rec['coef'] or ''}",
                  flush=True)
    # the side inputs are read with the intact mcap log: its warnings are their baseline
    for form, label in (("config", "identify"), ("waypoints", "analyze"), ("yaml", "info"),
                        ("yaml", "read"), ("yaml", "identify"), ("yaml", "analyze")):
        src = "db3" if form == "yaml" else "mcap"
        out[f"{form}:{label}"] = dict(out[f"{src}:{label}"])
        if form != "yaml":
            out[f"{form}:{label}"]["coef"] = None  # another config: other coefficients
    for label in ("info", "read", "identify", "analyze"):
        out[f"special:{label}"] = {"warn": [], "coef": None}
    return out


def summarize(recs: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts per form and class, per command, and the failures."""
    by_form: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    by_cmd: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    inputs: dict[str, set[int]] = collections.defaultdict(set)
    for r in recs:
        by_form[r["form"]][r["cls"]] += 1
        by_cmd[r["cmd"]][r["cls"]] += 1
        inputs[r["form"]].add(r["i"])
        for flag in ("modified", "leftover"):
            if r.get(flag):
                by_form[r["form"]][flag] += 1
    return {"inputs": {f: len(v) for f, v in inputs.items()},
            "total_inputs": sum(len(v) for v in inputs.values()),
            "runs": len(recs),
            "by_form": {f: dict(c) for f, c in by_form.items()},
            "by_command": {f: dict(c) for f, c in by_cmd.items()}}


CLASSES = ["error", "error_lines", "warned", "ok", "ok_differs", "traceback", "memory", "hang",
           "crash", "other", "harness", "modified", "leftover"]


def print_table(s: dict[str, Any]) -> None:
    """Runs per form and class (all commands), then per command and class."""
    head = " ".join(f"{c[:8]:>8s}" for c in CLASSES)
    print(f"{'form':10s} {'inputs':>6s} {head}")
    for f in FORMS:
        if f in s["by_form"]:
            c = s["by_form"][f]
            print(f"{f:10s} {s['inputs'][f]:6d} " + " ".join(f"{c.get(k, 0):8d}" for k in CLASSES))
    print(f"{'command':10s} {'':6s} {head}")
    for cmd, c in sorted(s["by_command"].items()):
        print(f"{cmd:10s} {'':6s} " + " ".join(f"{c.get(k, 0):8d}" for k in CLASSES))
    print(f"total inputs {s['total_inputs']}, command runs {s['runs']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/sttlog_fuzz"))
    ap.add_argument("--inputs", type=int, default=200, help="mutated inputs in all")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--forms", default=",".join(FORMS))
    ap.add_argument("--weights", default="mcap=2,mcapraw=2,bag=3,db3=3,ulg=3,bin=3,yaml=1,"
                    "special=1,"
                    "config=1,waypoints=1,plan=1", help="share of the inputs per form")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--mem-gb", type=float, default=3.0)
    ap.add_argument("--cold", action="store_true", help="python -m sttlog.cli per command")
    ap.add_argument("--analyze-all", action="store_true", help="analyze every input")
    ap.add_argument("--identify-every", type=int, default=1,
                    help="run `sttlog identify` on every n-th input of a form (the `read` "
                         "probe runs on all)")
    ap.add_argument("--analyze-every", type=int, default=1,
                    help="analyze every n-th input of a form (where identify exited 0)")
    ap.add_argument("--only", default="", help="form:i[,form:i...]: replay these cases")
    ap.add_argument("--report", action="store_true",
                    help="print the tables of <out>/results.jsonl again, run nothing")
    a = ap.parse_args(argv)
    if a.report:
        recs = [json.loads(ln) for ln in open(a.out / "results.jsonl")]
        print_table(summarize(recs))
        return 0
    forms = [f for f in a.forms.split(",") if f]
    w = {k: float(v) for k, v in (x.split("=") for x in a.weights.split(","))}
    a.out.mkdir(parents=True, exist_ok=True)
    for k, v in CHILD_ENV.items():
        os.environ.setdefault(k, v)
    clean = write_clean(a.out / "clean")
    _STATE["cold"] = a.cold
    _warm()
    signal.signal(signal.SIGINT, signal.default_int_handler)
    base = baselines(clean, a.out / "work", a.cold, a.timeout, a.mem_gb)
    (a.out / "baseline.json").write_text(json.dumps(base, indent=1))
    jobs = []
    if a.only:
        pairs = [(p.split(":")[0], int(p.split(":")[1])) for p in a.only.split(",")]
    else:
        r = random.Random(a.seed)
        pool = [f for f in forms for _ in range(max(1, round(w.get(f, 1.0) * 10)))]
        counts: collections.Counter[str] = collections.Counter()
        pairs = []
        for _ in range(a.inputs):
            f = r.choice(pool)
            pairs.append((f, counts[f]))
            counts[f] += 1
    for f, i in pairs:
        jobs.append({"form": f, "i": i, "seed": a.seed * 1_000_003 + i * 7919 + FORMS.index(f),
                     "root": str(a.out / "work"), "failed": str(a.out / "failed"),
                     "clean": {k: str(v) for k, v in clean.items()}, "cold": a.cold,
                     "timeout": a.timeout, "mem_gb": a.mem_gb, "analyze_all": a.analyze_all,
                     "analyze_every": max(1, a.analyze_every),
                     "identify_every": max(1, a.identify_every),
                     "baseline": base})
    import multiprocessing as mp

    recs: list[dict[str, Any]] = []
    t0 = time.monotonic()
    with open(a.out / "results.jsonl", "w") as fh, \
            mp.get_context("fork").Pool(a.jobs, initializer=_warm) as pool_:
        for n, rs in enumerate(pool_.imap_unordered(run_case, jobs), 1):
            for rec in rs:
                fh.write(json.dumps(rec) + "\n")
                if rec["cls"] in FAILING or rec.get("modified") or rec.get("leftover"):
                    print(f"FAIL {rec['form']}:{rec['i']} {rec['cmd']} {rec['cls']} "
                          f"{rec['what'][:80]} :: {rec.get('stderr', '')[-300:]!r}", flush=True)
            fh.flush()
            recs += rs
            if n % 25 == 0:
                print(f"{n}/{len(jobs)} inputs, {time.monotonic() - t0:.0f} s", flush=True)
    s = summarize(recs)
    s["command"] = " ".join(["benchmarks/fuzz.py", *(argv if argv is not None else sys.argv[1:])])
    s["seconds"] = round(time.monotonic() - t0, 1)
    (a.out / "summary.json").write_text(json.dumps(s, indent=1))
    print_table(s)
    bad = sum(c.get(k, 0) for c in s["by_form"].values()
              for k in (*FAILING, "modified", "leftover", "harness"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
