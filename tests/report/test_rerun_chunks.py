"""The chunks sttlog builds from numpy (sttlog.report.rerun_chunks) hold what Rerun's own
row and column APIs (rec.log(..., static=True), rec.send_columns) write for the same data:
the same components, Arrow types and rows, read back from the .rrd with rerun.chunk's
RrdReader; a long series split in pieces loses no row."""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from sttlog.report.rerun_chunks import Chunks, Paths, components, line_strips, one_row

TIMELINE = "flight_time"


def _record(path, fill, **chunk_args) -> dict[tuple[str, bool], dict[str, tuple[str, list]]]:
    """Run ``fill(rec, chunks)`` into ``path``; per (entity, static): component -> (Arrow
    type, values of all its chunks in row order)."""
    rec = rr.RecordingStream("test", recording_id="test")
    rec.set_sinks(rr.FileSink(str(path)))
    fill(rec, Chunks(rec, **chunk_args))
    rec.flush()
    rec.disconnect()
    out: dict[tuple[str, bool], dict[str, tuple[str, list]]] = {}
    for ch in RrdReader(path).stream():
        if ch.entity_path.startswith("/__"):
            continue
        batch = ch.to_record_batch()
        cols = out.setdefault((ch.entity_path, ch.is_static), {})
        for f in batch.schema:
            if f.name == "rerun.controls.RowId":
                continue
            typ, vals = cols.setdefault(f.name, (str(f.type), []))
            assert typ == str(f.type)
            vals.extend(batch.column(f.name).to_pylist())
    return out


def _rows(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.01, 0.03, n))
    xy = rng.normal(size=(n, 2)) * 100.0
    v = rng.normal(size=n)
    return t, xy, v


def test_a_long_series_in_pieces_holds_what_send_columns_writes(tmp_path):
    t, xy, v = _rows(53)
    pos, scal = rr.Points2D.descriptor_positions(), rr.Scalars.descriptor_scalars()

    def ours(rec, out):
        out.columns("p", TIMELINE, t, [(pos, xy)])
        out.columns("s", TIMELINE, t, [(scal, v)])
        out.send()

    def rerun_api(rec, _):
        rec.send_columns("p", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Points2D.columns(positions=xy))
        rec.send_columns("s", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Scalars.columns(scalars=v))

    # 53 rows in pieces of 7, each flushed (more than long_rows = 10)
    got = _record(tmp_path / "ours.rrd", ours, max_rows=7, long_rows=10)
    want = _record(tmp_path / "rerun.rrd", rerun_api)
    assert got == want
    assert len(got[("/p", False)]["Points2D:positions"][1]) == 53
    chunks = [ch for ch in RrdReader(tmp_path / "ours.rrd").stream() if ch.entity_path == "/s"]
    assert [ch.num_rows for ch in chunks] == [7] * 7 + [4]


def test_pieces_keep_only_the_rows_each_piece_keeps(tmp_path):
    t, _, v = _rows(40, seed=1)
    v[[0, 5, 6, 21, 39]] = np.nan
    scal = rr.Scalars.descriptor_scalars()

    def piece(sl):
        m = np.isfinite(v[sl])
        return t[sl][m], [(scal, v[sl][m])]

    got = _record(tmp_path / "r.rrd",
                  lambda rec, out: (out.series("s", TIMELINE, len(t), piece), out.send()),
                  max_rows=6, long_rows=0)
    ok = np.isfinite(v)
    secs = np.array([d.total_seconds() for d in got[("/s", False)][TIMELINE][1]])
    np.testing.assert_allclose(secs, t[ok], atol=1e-9)
    np.testing.assert_array_equal(np.ravel(got[("/s", False)]["Scalars:scalars"][1]), v[ok])


def test_static_components_are_what_rec_log_writes(tmp_path):
    strip = np.array([[0.0, 0.0], [3.0, 4.0], [5.0, -1.0]])
    style = rr.LineStrips2D.from_fields(colors=(40, 200, 120, 70), radii=-0.75,
                                        show_labels=False, draw_order=15.0)

    def ours(rec, out):
        out.static("a", [one_row(rr.LineStrips2D.descriptor_strips(),
                                 line_strips([strip, strip[::-1]])),
                         one_row(rr.LineStrips2D.descriptor_labels(),
                                 np.array(["one", "two"], dtype=object)), *components(style)])
        out.static("b", components(rr.Points2D([[1.0, 2.0]], radii=-5.0, labels=["WP0"])))
        out.send()

    def rerun_api(rec, _):
        rec.log("a", rr.LineStrips2D.from_fields(strips=[strip, strip[::-1]],
                                                 labels=["one", "two"]), style, static=True)
        rec.log("b", rr.Points2D([[1.0, 2.0]], radii=-5.0, labels=["WP0"]), static=True)

    got = _record(tmp_path / "ours.rrd", ours)
    assert got == _record(tmp_path / "rerun.rrd", rerun_api)
    assert got[("/a", True)]["LineStrips2D:strips"][1] == [[strip.tolist(),
                                                             strip[::-1].tolist()]]


def test_paths_slices_give_each_path_its_own_points_and_times(tmp_path):
    t, xy, _ = _rows(30, seed=2)
    lengths = [4, 11, 15]
    conv = Paths(xy, lengths, t)
    strips = rr.LineStrips2D.descriptor_strips()
    pos = rr.Points2D.descriptor_positions()

    def fill(rec, out):
        for i in range(3):
            out.static(f"p{i}", [conv.strip(strips, i)])
            out.temporal(f"p{i}/v", conv.times(TIMELINE, i), [conv.points(pos, i)],
                         conv.length(i))
        out.send()

    got = _record(tmp_path / "r.rrd", fill)
    off = np.cumsum([0, *lengths])
    for i in range(3):
        want = xy[off[i]:off[i + 1]]
        (row,) = got[(f"/p{i}", True)]["LineStrips2D:strips"][1]
        np.testing.assert_allclose(np.array(row[0]), want, rtol=1e-6)  # float32
        v = got[(f"/p{i}/v", False)]
        np.testing.assert_allclose(np.array([p[0] for p in v["Points2D:positions"][1]]), want,
                                   rtol=1e-6)
        np.testing.assert_allclose([d.total_seconds() for d in v[TIMELINE][1]],
                                   t[off[i]:off[i + 1]], atol=1e-9)


def test_a_band_row_holds_its_group_of_strips(tmp_path):
    _, xy, _ = _rows(12, seed=3)
    conv = Paths(xy, [3, 3, 2, 4], groups=[0, 3, 4])
    got = _record(tmp_path / "r.rrd", lambda rec, out: (
        out.static("b0", [conv.strip(rr.LineStrips2D.descriptor_strips(), 0)]),
        out.static("b1", [conv.strip(rr.LineStrips2D.descriptor_strips(), 1)]), out.send()))
    (b0,) = got[("/b0", True)]["LineStrips2D:strips"][1]
    (b1,) = got[("/b1", True)]["LineStrips2D:strips"][1]
    assert [len(s) for s in b0] == [3, 3, 2] and [len(s) for s in b1] == [4]
    np.testing.assert_allclose(np.array(b1[0]), xy[8:], rtol=1e-6)


def test_columns_of_the_wrong_length_are_refused(tmp_path):
    rec = rr.RecordingStream("test")
    rec.set_sinks(rr.FileSink(str(tmp_path / "r.rrd")))
    with pytest.raises(ValueError, match="a column of 3 rows for 4 times"):
        Chunks(rec).columns("s", TIMELINE, np.arange(4.0),
                            [(rr.Scalars.descriptor_scalars(), np.zeros(3))])
    with pytest.raises(ValueError, match="paths of 5 points"):
        Paths(np.zeros((4, 2)), [2, 3])
    rec.disconnect()
