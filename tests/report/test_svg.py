"""The SVG plotter of the reports: decimation keeps every extreme, bitmaps hold every point,
ticks and figures are what they say."""

from __future__ import annotations

import base64
import io
import re

import numpy as np

from sttlog.report.svg import Figure, envelope, nice_ticks, png_bytes, tick_labels


def _series(n: int = 180_001, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 3600.0, n)
    y = np.sin(t / 50.0) + 0.1 * rng.standard_normal(n)
    y[rng.integers(0, n, 25)] += rng.choice([-8.0, 8.0], 25)  # one-sample spikes
    return t, y


def test_envelope_keeps_each_columns_extremes_and_few_samples():
    t, y = _series()
    columns = 900
    k = envelope(t, y, columns)
    assert k.size <= 4 * columns < t.size / 40
    assert np.all(np.diff(k) > 0)  # ascending, no repeats
    # every pixel column keeps its lowest and its highest sample, so every spike is drawn
    col = np.minimum(((t - t[0]) / (t[-1] - t[0]) * columns).astype(int), columns - 1)
    want_lo = np.full(columns, np.inf)
    want_hi = np.full(columns, -np.inf)
    np.minimum.at(want_lo, col, y)
    np.maximum.at(want_hi, col, y)
    got_lo = np.full(columns, np.inf)
    got_hi = np.full(columns, -np.inf)
    np.minimum.at(got_lo, col[k], y[k])
    np.maximum.at(got_hi, col[k], y[k])
    np.testing.assert_array_equal(got_lo, want_lo)
    np.testing.assert_array_equal(got_hi, want_hi)
    assert y[k].max() == y.max() > 7.0 and y[k].min() == y.min() < -7.0
    assert k[0] == 0 and k[-1] == t.size - 1  # the line spans the whole series


def test_envelope_keeps_the_gaps_and_leaves_short_series_alone():
    t, y = _series(50_000)
    y[10_000:12_000] = np.nan
    k = envelope(t, y, 500)
    assert 10_000 in k and not np.isin(np.arange(10_001, 12_000), k).any()
    assert envelope(t[:1000], y[:1000], 500).tolist() == list(range(1000))


def test_a_long_line_is_drawn_from_at_most_four_points_per_pixel_column():
    t, y = _series()
    fig = Figure(1000, 300)
    (ax,) = fig.grid(1, 1)
    ax.line(t, y, "#1f77b4", label="y")
    ax.legend("upper right")
    svg = fig.svg()
    d = re.search(r'<path d="(M[^"]*)" fill="none" stroke="#1f77b4"', svg).group(1)
    pts = np.array(re.findall(r"[ML]([-\d.]+) ([-\d.]+)", d), dtype=float)
    assert len(pts) <= 4 * ax.box[2] and len(svg) < 120_000
    # the spikes reach the plot's top and bottom margins: y range is the data's, padded 5 %
    _bx, by, _bw, bh = ax.box
    assert abs(pts[:, 1].min() - (by + bh * 0.05 / 1.1)) < 0.2
    assert abs(pts[:, 1].max() - (by + bh * 1.05 / 1.1)) < 0.2
    assert ">y</text>" in svg  # the legend entry


def test_dots_paint_every_point_into_the_bitmap():
    from PIL import Image

    rng = np.random.default_rng(2)
    x, y = rng.uniform(0, 1, 300), rng.uniform(0, 1, 300)
    fig = Figure(400, 300)
    (ax,) = fig.grid(1, 1)
    ax.xlim[:] = [0.0, 1.0]
    ax.ylim[:] = [0.0, 1.0]
    ax.dots(x, y, "#ff0000", size=1)
    svg = fig.svg()
    png = base64.b64decode(re.search(r'href="data:image/png;base64,([^"]+)"', svg).group(1))
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))
    _bx, _by, bw, bh = ax.box
    assert img.shape[:2] == (int(np.ceil(bh)), int(np.ceil(bw)))
    ix = np.floor(x * bw).astype(int)
    iy = np.floor(bh - y * bh).astype(int)
    cells = set(zip(iy.tolist(), ix.tolist(), strict=True))
    lit = set(zip(*np.nonzero(img[..., 3]), strict=True))
    assert lit == cells  # each point's pixel, nothing else
    assert all(tuple(img[r, c]) == (255, 0, 0, 255) for r, c in cells)


def test_png_bytes_round_trips_through_pil():
    from PIL import Image

    a = np.random.default_rng(3).integers(0, 256, (7, 11, 4), dtype=np.uint8)
    back = np.asarray(Image.open(io.BytesIO(png_bytes(a))))
    np.testing.assert_array_equal(back, a)


def test_ticks_are_round_numbers_inside_the_range():
    t = nice_ticks(-0.37, 0.41, 5)
    assert t.tolist() == [-0.2, 0.0, 0.2, 0.4] or t.tolist() == [-0.25, 0.0, 0.25]
    assert tick_labels(np.array([0.8, 0.9, 1.0])) == ["0.8", "0.9", "1.0"]
    assert tick_labels(np.array([0.0, 0.25, 0.5])) == ["0.00", "0.25", "0.50"]
    assert tick_labels(np.array([0.0, 500.0, 1000.0])) == ["0", "500", "1000"]
    assert nice_ticks(0.0, 98.0, 10, integer=True).tolist() == list(range(0, 100, 10))


def _envelope_numpy(x, y, columns):
    """The envelope in numpy, as sttlog had it before the compiled pass (the reference)."""
    if x.size <= 4 * columns:
        return np.arange(x.size)
    ok = np.isfinite(x) & np.isfinite(y)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return idx
    xs, ys = x[idx], y[idx]
    span = xs[-1] - xs[0] if xs[-1] > xs[0] else 1.0
    col = np.minimum(((xs - xs[0]) / span * columns).astype(np.intp), columns - 1)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], xs.size] - 1
    run = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, xs.size]))
    at_min = np.flatnonzero(ys == np.minimum.reduceat(ys, starts)[run])
    at_max = np.flatnonzero(ys == np.maximum.reduceat(ys, starts)[run])
    first_min = at_min[np.r_[True, run[at_min][1:] != run[at_min][:-1]]]
    first_max = at_max[np.r_[True, run[at_max][1:] != run[at_max][:-1]]]
    keep = idx[np.concatenate([starts, ends, first_min, first_max])]
    gaps = np.flatnonzero(~ok[1:] & ok[:-1]) + 1
    return np.unique(np.concatenate([keep, gaps]))


def test_the_compiled_envelope_equals_the_numpy_one():
    # ties (rounded values), gaps in y and in x, one column, many columns
    rng = np.random.default_rng(5)
    for trial in range(200):
        n, columns = int(rng.integers(10, 20_000)), int(rng.integers(1, 600))
        x = np.sort(rng.normal(size=n)) * rng.uniform(0.1, 100.0)
        y = rng.normal(size=n).round(int(rng.integers(0, 3)))
        if trial % 3 == 0:
            y[rng.random(n) < 0.2] = np.nan
        if trial % 5 == 0:
            x[rng.random(n) < 0.1] = np.nan
        np.testing.assert_array_equal(envelope(x, y, columns), _envelope_numpy(x, y, columns))
    assert envelope(np.arange(100.0), np.full(100, np.nan), 10).size == 0


def _fill_gaps_numpy(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The former numpy gap filling of a track (points every pixel between consecutive
    finite samples), the reference of svg._cover."""
    ok = np.isfinite(px) & np.isfinite(py)
    if px.size < 2:
        return px[ok], py[ok]
    seg = ok[1:] & ok[:-1]
    dx, dy = np.diff(px), np.diff(py)
    steps = np.where(seg, np.ceil(np.maximum(np.abs(dx), np.abs(dy))), 0).astype(np.int64)
    steps = np.minimum(steps, 4000)
    n = int(steps.sum())
    if n == 0:
        return px[ok], py[ok]
    src = np.repeat(np.arange(steps.size), steps)
    first = np.cumsum(steps) - steps
    frac = (np.arange(n) - first[src]) / steps[src]
    return (np.r_[px[ok], px[src] + frac * dx[src]], np.r_[py[ok], py[src] + frac * dy[src]])


def _cover_numpy(x, y, m, joined: bool, w: int, h: int, size: int) -> np.ndarray:
    """The former numpy painter's covered pixels (placement by _Map, squares of ``size``
    px), the reference of svg._cover."""
    px, py = m.px(x) - m.bx, m.py(y) - m.by
    if joined:
        px, py = _fill_gaps_numpy(px, py)
    ok = np.isfinite(px) & np.isfinite(py)
    ix = np.floor(px[ok]).astype(np.int64)
    iy = np.floor(py[ok]).astype(np.int64)
    lo, hi = size // 2, size - size // 2
    inside = (ix >= -hi) & (ix < w + lo) & (iy >= -hi) & (iy < h + lo)
    wm = w + 2 * size
    base = (iy[inside] + size) * wm + (ix[inside] + size)
    grid = np.zeros((h + 2 * size) * wm, dtype=bool)
    for dx in range(-lo, hi):
        for dy in range(-lo, hi):
            grid[base + (dy * wm + dx)] = True
    return grid


def test_the_compiled_painter_equals_the_numpy_one():
    # tracks and clouds, inside and beyond the plot area, gaps (NaN), long jumps (the
    # 4000-step cap), squares of 1-3 px: the same pixels as the numpy painter
    from sttlog.report.svg import _cover, _Map

    rng = np.random.default_rng(6)
    lit = 0
    for trial in range(120):
        n = int(rng.integers(1, 5_000))
        w, h = int(rng.integers(5, 400)), int(rng.integers(5, 300))
        box = (float(rng.uniform(0, 80)), float(rng.uniform(0, 40)), w - 0.3, h - 0.6)
        m = _Map(box, (-1.0, 1.0, -2.0, 3.0))
        if trial % 2:  # a wandering track
            x = np.cumsum(rng.normal(0, 0.02 * (1 + trial % 7), n))
            y = np.cumsum(rng.normal(0, 0.05, n))
        else:  # a cloud over and beyond the area
            x, y = rng.uniform(-1.5, 1.5, n), rng.uniform(-3.0, 4.0, n)
        if trial % 3 == 0:
            x[rng.random(n) < 0.1] = np.nan
        if trial % 11 == 0 and n > 2:
            x[n // 2] = 1e4  # a jump far beyond 4000 px
        joined, size = bool(trial % 2), int(rng.integers(1, 4))
        got = _cover(x, y, m.x0, m.sx, m.bx, m.y0, m.sy, m.by + m.bh, m.by, joined, w, h,
                     size)
        want = _cover_numpy(x, y, m, joined, w, h, size)
        np.testing.assert_array_equal(got, want)
        lit += int(got.any())
    assert lit > 100  # the cases painted something to compare
