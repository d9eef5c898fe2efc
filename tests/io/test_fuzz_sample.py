"""A short seeded sample of the fuzz harness (benchmarks/fuzz.py), in-process: damaged logs
of every form end in a one-line LogError naming the file, or load (the complete part with a
warning, or without one only when the table is the intact log's)."""

from __future__ import annotations

import io
import random
import warnings

import numpy as np
import pytest
from fmt_helpers import ULOG_CFG, db3_file

from sttlog.bench.mutate import mutate_log
from sttlog.errors import LogError
from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig
from sttlog.sim import write_dataflash

BIN_CFG = ReadConfig(full_throw=0.35)
CFG = {"ulg": ULOG_CFG, "bin": BIN_CFG}
#: (form, seeds): 36 mutated inputs in all
SAMPLE = [(form, seed) for form in ("mcap", "bag", "db3", "ulg", "bin")
          for seed in range(1000, 1007)] + [("mcap", 2000)]


@pytest.fixture(scope="module")
def forms(written, flight, tmp_path_factory):
    d = tmp_path_factory.mktemp("bin")
    out = dict(written)
    out["bin"] = write_dataflash(flight, d / "flight.bin", truth_json=False)
    return out


@pytest.fixture(scope="module")
def clean_tables(forms):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return {f: read_flightlog(p, config=CFG.get(f)).table for f, p in forms.items()}


def _place(forms, form, data, tmp_path):
    if form == "db3":
        import shutil

        d = tmp_path / "bag_db3"
        shutil.copytree(forms["db3"], d)
        db3_file(d).write_bytes(data)
        return d
    p = tmp_path / f"log.{form}"
    p.write_bytes(data)
    return p


@pytest.mark.parametrize(("form", "seed"), SAMPLE, ids=[f"{f}-{s}" for f, s in SAMPLE])
def test_a_damaged_log_never_crashes_nor_lies(forms, clean_tables, tmp_path, form, seed):
    src = forms[form]
    raw = (db3_file(src) if form == "db3" else src).read_bytes()
    data, name, what = mutate_log(raw, form, seed)
    p = _place(forms, form, data, tmp_path)
    try:
        with warnings.catch_warnings(record=True) as got:
            warnings.simplefilter("always")
            log = read_flightlog(p, config=CFG.get(form))
    except LogError as err:
        msg = str(err)
        assert "\n" not in msg and msg.isprintable(), msg
        assert str(p) in msg or p.name in msg, msg
        return
    said = [w for w in got if issubclass(w.category, UserWarning)]
    if said:
        return  # the complete part, with a warning
    # no warning: the same flight as the intact log (a flipped bit in a value it does not
    # read, or below any plausibility limit: within 5 % of the intact values), or its first
    # part (a DataFlash log cut at a message boundary ends as an intact one would)
    full = clean_tables[form]
    if name == "truncate" and form == "bin":
        assert len(log.table) <= len(full)
    else:
        assert abs(len(log.table) - len(full)) <= 1, (name, what)
    n = min(len(log.table), len(full))
    for c in ("x", "y", "delta_r"):
        a, b = log.table[c].to_numpy()[:n], full[c].to_numpy()[:n]
        ok = np.isfinite(a) & np.isfinite(b)
        close = np.abs(a[ok] - b[ok]) <= 0.05 * np.abs(b[ok]).max()
        assert close.mean() > 0.99, (c, name, what)


def test_a_ulog_whose_sizes_point_past_its_end_is_an_error_not_a_hang(written, tmp_path):
    """pyulog seeks back over a size beyond the end and reads the same bytes forever; the
    read budget stops it (benchmarks/fuzz.py found it: 64 random bytes after the header)."""
    p = tmp_path / "junk.ulg"
    p.write_bytes(written["ulg"].read_bytes()[:16] + random.Random(1).randbytes(64))
    with pytest.raises(LogError, match=r"damaged PX4 ULog: pyulog made no progress near byte"):
        read_flightlog(p, config=ULOG_CFG)


def test_the_read_budget_allows_a_whole_intact_log(written):
    from sttlog.io.ulog.source import _Bounded

    data = written["ulg"].read_bytes()
    b = _Bounded(data)
    assert b.read() == data and b.budget > 6 * len(data)
    assert isinstance(b, io.BytesIO)
