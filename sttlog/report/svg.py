"""The report figures as inline SVG: a small plotter drawing only what a figure can show.

A report figure is a few hundred pixels wide, so a series of 180,000 samples is drawn from
at most four samples per pixel column (:func:`envelope`: the first, the last, the lowest
and the highest of each column, so every spike and every extreme stays visible), and
point clouds are painted into a bitmap of the plot area (every point, one pixel each or a
little more, embedded in the SVG as a PNG), as matplotlib's ``rasterized`` does. Lines,
bands, bars, error bars, text, axes and legends are SVG elements. The figure is SVG text,
inlined in the page: no network, no script, no matplotlib; a figure of the hour-long log
takes milliseconds.

Usage::

    fig = Figure(1000, 320)
    ax, = fig.grid(1, 1)
    ax.line(t, y, C_DATA, label="airspeed")
    ax.dots(t, z, C_FIT)
    ax.labels("t (s)", "m/s", "title")
    ax.legend("upper right")
    text = fig.svg()

Coordinates: data x to the right and data y up; the caller chooses what they are (the map
passes east as x and north as y: north up).
"""

from __future__ import annotations

import base64
import html
import itertools
import math
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.jit import njit

FloatArray = NDArray[np.float64]

#: Font of every text (the stylesheet's).
FONT = "DejaVu Sans, Liberation Sans, Arial, sans-serif"
#: Font size of tick labels and legends, px; axis labels and titles are a little larger.
FONT_PX = 11.0
#: Width of a character as a fraction of the font size (to size legends and margins).
CHAR_W = 0.6
#: Margins around the plot areas of a figure, px: left (tick labels and the y label),
#: right, top (the title), bottom (tick labels and the x label), and between rows.
MARGIN = {"left": 64.0, "right": 14.0, "top": 26.0, "bottom": 40.0, "gap": 34.0}

_ids = itertools.count()


@njit(cache=True, nogil=True)
def _envelope(x: FloatArray, y: FloatArray, columns: int) -> NDArray[np.int64]:
    n = x.size
    first = -1
    last = -1
    gaps = 0
    for i in range(n):
        if math.isfinite(x[i]) and math.isfinite(y[i]):
            if first < 0:
                first = i
            last = i
        elif i > 0 and math.isfinite(x[i - 1]) and math.isfinite(y[i - 1]):
            gaps += 1
    if first < 0:
        return np.zeros(0, dtype=np.int64)
    lo = x[first]
    hi = x[last]
    span = hi - lo if hi > lo else 1.0
    runs = 0  # columns entered (more than ``columns`` only if x is not ascending)
    cur = -1
    for i in range(n):
        if math.isfinite(x[i]) and math.isfinite(y[i]):
            c = min(int((x[i] - lo) / span * columns), columns - 1)
            if c != cur:
                runs += 1
                cur = c
    out = np.empty(4 * runs + gaps, dtype=np.int64)
    m = 0
    cur = -1
    start = end = imin = imax = -1
    ymin = ymax = 0.0
    prev_ok = False
    for i in range(n):
        ok = math.isfinite(x[i]) and math.isfinite(y[i])
        if ok:
            c = min(int((x[i] - lo) / span * columns), columns - 1)
            if c != cur:  # a new column: the last one's four samples
                if cur >= 0:
                    out[m] = start
                    out[m + 1] = end
                    out[m + 2] = imin
                    out[m + 3] = imax
                    m += 4
                cur = c
                start = end = imin = imax = i
                ymin = ymax = y[i]
            else:
                end = i
                if y[i] < ymin:  # the first sample at the column's minimum
                    ymin = y[i]
                    imin = i
                if y[i] > ymax:
                    ymax = y[i]
                    imax = i
        elif prev_ok:  # the first missing sample of a gap
            out[m] = i
            m += 1
        prev_ok = ok
    out[m] = start
    out[m + 1] = end
    out[m + 2] = imin
    out[m + 3] = imax
    m += 4
    return np.unique(out[:m])


def envelope(x: FloatArray, y: FloatArray, columns: int) -> NDArray[np.intp]:
    """Indices of the samples that draw series ``y(x)`` at ``columns`` pixel columns.

    ``x`` must be ascending (NaN samples are gaps of the line). When the series has more
    than four samples per column, each column keeps its first, last, lowest and highest
    sample, and the first missing sample of each gap (so the line still breaks there);
    the line drawn through them lights the same pixel columns, from the same lowest to the
    same highest value, as the line through every sample. One compiled pass, no
    full-length temporaries (a 10-h log's series are 1.8 M samples).

    Returns
    -------
    ndarray of int
        Ascending indices into ``x`` and ``y``.
    """
    n = x.size
    if n <= 4 * columns:
        return np.arange(n)
    k = _envelope(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float),
                  int(columns))
    return np.asarray(k, dtype=np.intp)


@njit(cache=True, nogil=True)
def _finite_range(a: FloatArray) -> tuple[float, float]:
    lo = math.inf
    hi = -math.inf
    for v in a:
        if math.isfinite(v):
            lo = min(lo, v)
            hi = max(hi, v)
    if lo > hi:
        return math.nan, math.nan
    return lo, hi


def nice_ticks(lo: float, hi: float, target: int, integer: bool = False) -> FloatArray:
    """Ticks at 1, 2 or 5 times a power of ten inside [lo, hi], about ``target`` of them
    (whole numbers only with ``integer``)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return np.array([lo]) if math.isfinite(lo) else np.zeros(0)
    raw = (hi - lo) / max(target, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw)
    if integer:
        step = max(1.0, round(step))
    first = math.ceil(lo / step - 1e-9) * step
    ticks = np.arange(first, hi + step * 1e-9, step)
    ticks = np.round(ticks, max(0, 3 - math.floor(math.log10(step))))  # 0.4, not 0.4000...1
    return np.where(np.abs(ticks) < step * 1e-9, 0.0, ticks)


def tick_labels(ticks: FloatArray) -> list[str]:
    """Tick texts with as many decimals as the step needs."""
    if ticks.size < 2:
        return [f"{v:.4g}" for v in ticks]
    step = float(np.min(np.diff(ticks)))
    big = max(abs(float(ticks[0])), abs(float(ticks[-1])))
    if big >= 1e5 or (0 < big < 1e-3):
        return [f"{v:.2e}" for v in ticks]
    dec = max(0, -math.floor(math.log10(step) + 1e-9)) if step > 0 else 0
    scaled = step * 10**dec
    if dec and abs(scaled - round(scaled)) > 1e-6:  # e.g. 0.25 steps need one more decimal
        dec += 1
    return [f"{v:.{dec}f}" for v in ticks]


def rgba(color: str, alpha: float = 1.0) -> tuple[int, int, int, float]:
    """'#rrggbb' -> (r, g, b, alpha)."""
    c = color.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16), alpha


def png_bytes(image: NDArray[np.uint8]) -> bytes:
    """An (h, w, 4) RGBA image as PNG bytes (8 bits per channel, no filter, zlib)."""
    h, w, _ = image.shape
    raw = np.zeros((h, 1 + 4 * w), dtype=np.uint8)
    raw[:, 1:] = image.reshape(h, 4 * w)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw.tobytes(), 3)) + chunk(b"IEND", b""))


def _esc(s: str) -> str:
    return html.escape(s, quote=True)


def _num(v: float) -> str:
    return f"{v:.1f}"


def _points(px: FloatArray, py: FloatArray) -> str:
    """SVG path data through the points, a new subpath after each NaN."""
    ok = np.isfinite(px) & np.isfinite(py)
    if not ok.any():
        return ""
    xy = np.column_stack([px, py])
    starts = np.flatnonzero(ok & ~np.r_[False, ok[:-1]])
    ends = np.flatnonzero(ok & ~np.r_[ok[1:], False]) + 1
    out = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        flat = tuple(xy[a:b].ravel().tolist())
        # one printf-style call per run: several times faster than a format per point
        out.append("M%.1f %.1f" % flat[:2] + "L%.1f %.1f" * (b - a - 1) % flat[2:])  # noqa: UP031
    return "".join(out)


@dataclass
class _Item:
    kind: str
    data: tuple[Any, ...]
    style: dict[str, Any]
    label: str | None = None
    extent: tuple[float, float, float, float] = (math.nan, math.nan, math.nan, math.nan)


def _extent(x: Any, y: Any) -> tuple[float, float, float, float]:
    """The finite range of x and of y: (xmin, xmax, ymin, ymax), NaN where none."""
    xa = np.ascontiguousarray(x, dtype=float).ravel() if x is not None else np.zeros(0)
    ya = np.ascontiguousarray(y, dtype=float).ravel() if y is not None else np.zeros(0)
    (x0, x1), (y0, y1) = _finite_range(xa), _finite_range(ya)
    return float(x0), float(x1), float(y0), float(y1)


@dataclass
class Axes:
    """One plot area of a :class:`Figure`: add data, then labels, limits and a legend."""

    box: tuple[float, float, float, float]  # x, y, width, height of the plot area, px
    items: list[_Item] = field(default_factory=list)
    xlim: list[float | None] = field(default_factory=lambda: [None, None])
    ylim: list[float | None] = field(default_factory=lambda: [None, None])
    equal: bool = False
    integer_x: bool = False
    yticks: tuple[Sequence[float], Sequence[str]] | None = None
    xlabel: str = ""
    ylabel: str = ""
    title: str = ""
    show_xticks: bool = True
    legend_at: tuple[str, int] | None = None
    legend_size: float = FONT_PX

    # -- data ------------------------------------------------------------------------
    def line(self, x: Any, y: Any, color: str, lw: float = 1.0, label: str | None = None,
             dash: str | None = None, alpha: float = 1.0) -> None:
        """A line through ``y(x)`` (x ascending; NaN breaks it), decimated to the pixel
        columns by :func:`envelope`."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        k = envelope(x, y, int(self.box[2]))
        self._add("line", (x[k], y[k]), dict(color=color, lw=lw, dash=dash, alpha=alpha),
                  label, x, y)

    def path(self, x: Any, y: Any, color: str, lw: float = 1.0, label: str | None = None,
             dash: str | None = None) -> None:
        """A polyline in any direction (a map track; NaN breaks it), all points kept:
        for short paths (a few thousand points). Long tracks go to :meth:`trace`."""
        self._add("line", (np.asarray(x, float), np.asarray(y, float)),
                  dict(color=color, lw=lw, dash=dash, alpha=1.0), label, x, y)

    def trace(self, x: Any, y: Any, color: str, width: int = 1, label: str | None = None
              ) -> None:
        """A long polyline in any direction painted into the bitmap (every sample, the
        gaps between consecutive ones filled)."""
        self._add("trace", (np.asarray(x, float), np.asarray(y, float)),
                  dict(color=color, size=width, alpha=1.0), label, x, y)

    def dots(self, x: Any, y: Any, color: str, size: int = 2, alpha: float = 1.0,
             label: str | None = None) -> None:
        """Every point painted into the bitmap as a ``size`` px square."""
        self._add("dots", (np.asarray(x, float), np.asarray(y, float)),
                  dict(color=color, size=size, alpha=alpha), label, x, y)

    def markers(self, x: Any, y: Any, color: str, r: float = 4.0, label: str | None = None,
                marker: str = "o") -> None:
        """A few points as SVG markers: "o" filled circles, "x" crosses."""
        self._add("markers", (np.asarray(x, float), np.asarray(y, float)),
                  dict(color=color, r=r, marker=marker), label, x, y)

    def band(self, x: Any, lo: Any, hi: Any, color: str, alpha: float = 0.3,
             label: str | None = None) -> None:
        """The area between ``lo(x)`` and ``hi(x)``."""
        x = np.asarray(x, float)
        self._add("band", (x, np.asarray(lo, float), np.asarray(hi, float)),
                  dict(color=color, alpha=alpha), label, x, np.r_[lo, hi])

    def segments(self, x0: Any, y0: Any, x1: Any, y1: Any, color: str, lw: float = 1.0,
                 label: str | None = None, dash: str | None = None) -> None:
        """Separate straight segments (x0, y0)-(x1, y1), all in one SVG path."""
        a = [np.asarray(v, float).ravel() for v in (x0, y0, x1, y1)]
        self._add("segments", tuple(a), dict(color=color, lw=lw, dash=dash), label,
                  np.r_[a[0], a[2]], np.r_[a[1], a[3]])

    def hlines(self, y: Any, x0: Any, x1: Any, color: str, lw: float = 1.0,
               label: str | None = None) -> None:
        """Horizontal segments at ``y`` from ``x0`` to ``x1``."""
        self.segments(x0, y, x1, y, color, lw, label)

    def errorbars(self, x: Any, lo: Any, hi: Any, color: str, lw: float = 1.0,
                  cap: float = 3.0, label: str | None = None) -> None:
        """Vertical bars from ``lo`` to ``hi`` at ``x`` with caps ``cap`` px wide."""
        a = [np.asarray(v, float).ravel() for v in (x, lo, hi)]
        self._add("errorbars", tuple(a), dict(color=color, lw=lw, cap=cap), label,
                  a[0], np.r_[a[1], a[2]])

    def bars(self, x: Any, height: Any, color: str, width: float = 0.8,
             label: str | None = None) -> None:
        """Bars from 0 to ``height`` centred on ``x``, ``width`` in data units."""
        x, h = np.asarray(x, float), np.asarray(height, float)
        self._add("bars", (x, h), dict(color=color, width=width), label,
                  np.r_[x - width / 2, x + width / 2], np.r_[h, 0.0])

    def vspans(self, x0: Any, x1: Any, color: str, alpha: Any = 0.1) -> None:
        """Shaded vertical stripes from ``x0`` to ``x1`` over the whole height; ``alpha``
        one value or one per stripe."""
        x0, x1 = np.asarray(x0, float), np.asarray(x1, float)
        al = np.broadcast_to(np.asarray(alpha, float), x0.shape)
        self._add("vspans", (x0, x1, al), dict(color=color), None, np.r_[x0, x1], None)

    def axhline(self, y: float, color: str, lw: float = 0.8, dash: str | None = None,
                label: str | None = None) -> None:
        """A horizontal line across the plot."""
        self._add("axhline", (y,), dict(color=color, lw=lw, dash=dash), label, None, [y])

    def axvline(self, x: float, color: str, lw: float = 0.8, dash: str | None = None,
                label: str | None = None) -> None:
        """A vertical line across the plot."""
        self._add("axvline", (x,), dict(color=color, lw=lw, dash=dash), label, [x], None)

    def arrows(self, x: Any, y: Any, u: Any, v: Any, color: str, lw: float = 1.2) -> None:
        """Arrows from (x, y) to (x + u, y + v), data units, heads 6 px."""
        a = [np.asarray(q, float).ravel() for q in (x, y, u, v)]
        self._add("arrows", tuple(a), dict(color=color, lw=lw), None,
                  np.r_[a[0], a[0] + a[2]], np.r_[a[1], a[1] + a[3]])

    def text(self, x: float, y: float, s: str, color: str = "#222", dx: float = 0.0,
             dy: float = 0.0, size: float = FONT_PX, anchor: str = "start") -> None:
        """Text at data point (x, y), offset by (dx, dy) px (dy down)."""
        self._add("text", (x, y, s), dict(color=color, dx=dx, dy=dy, size=size,
                                          anchor=anchor), None, None, None)

    def note(self, s: str, color: str, size: float = 14.0) -> None:
        """Text in the middle of the plot area (e.g. 'no wind in the log')."""
        self._add("note", (s,), dict(color=color, size=size), None, None, None)

    def _add(self, kind: str, data: tuple[Any, ...], style: dict[str, Any],
             label: str | None, x: Any, y: Any) -> None:
        self.items.append(_Item(kind, data, style, label, _extent(x, y)))

    # -- decorations -------------------------------------------------------------------
    def labels(self, xlabel: str = "", ylabel: str = "", title: str = "") -> None:
        """Axis labels and the title above the plot."""
        self.xlabel, self.ylabel, self.title = xlabel, ylabel, title

    def legend(self, loc: str = "upper right", ncol: int = 1, size: float = FONT_PX) -> None:
        """A legend of the labelled items at a fixed place: "upper/lower left/right",
        "upper center"."""
        self.legend_at = (loc, ncol)
        self.legend_size = size

    def data_limits(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) of the data with 5 % margins, the set limits, equal scales."""
        ext = np.array([it.extent for it in self.items], dtype=float).reshape(-1, 4)

        def most(col: int, f: Any) -> float:
            v = ext[:, col][np.isfinite(ext[:, col])]
            return float(f(v)) if v.size else math.nan

        x0, x1 = most(0, np.min), most(1, np.max)
        y0, y1 = most(2, np.min), most(3, np.max)
        x0, x1 = _pad(float(x0), float(x1))
        y0, y1 = _pad(float(y0), float(y1))
        x0 = self.xlim[0] if self.xlim[0] is not None else x0
        x1 = self.xlim[1] if self.xlim[1] is not None else x1
        y0 = self.ylim[0] if self.ylim[0] is not None else y0
        y1 = self.ylim[1] if self.ylim[1] is not None else y1
        if self.equal:
            w, h = self.box[2], self.box[3]
            s = max((x1 - x0) / w, (y1 - y0) / h)  # metres per pixel of the coarser axis
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            x0, x1, y0, y1 = cx - s * w / 2, cx + s * w / 2, cy - s * h / 2, cy + s * h / 2
        return x0, x1, y0, y1


def _pad(lo: float, hi: float) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, 1.0
    if hi <= lo:
        d = abs(lo) * 0.05 or 0.5
        return lo - d, hi + d
    d = 0.05 * (hi - lo)
    return lo - d, hi + d


class Figure:
    """An SVG figure of ``width`` x ``height`` px holding a grid of :class:`Axes`."""

    def __init__(self, width: float, height: float) -> None:
        self.width, self.height = float(width), float(height)
        self.axes: list[Axes] = []
        self.shared: list[list[Axes]] = []
        self.id = f"f{next(_ids)}"

    def grid(self, rows: int, cols: int = 1, *, sharex: bool = False,
             height_ratios: Sequence[float] | None = None) -> list[Axes]:
        """Rows x cols plot areas filling the figure (row by row). With ``sharex`` each
        column shares its x range and only the bottom row shows x ticks."""
        m = MARGIN
        ratios = list(height_ratios or [1.0] * rows)
        gap_y = m["gap"] if not sharex else 18.0
        avail_h = self.height - m["top"] - m["bottom"] - gap_y * (rows - 1)
        col_w = (self.width - m["left"] * cols - m["right"] * cols) / cols
        out: list[Axes] = []
        y = m["top"]
        for r in range(rows):
            h = avail_h * ratios[r] / sum(ratios)
            for c in range(cols):
                x = m["left"] + c * (col_w + m["left"] + m["right"])
                ax = Axes((x, y, col_w, h))
                ax.show_xticks = not sharex or r == rows - 1
                out.append(ax)
            y += h + gap_y
        self.axes.extend(out)
        if sharex:
            for c in range(cols):
                self.shared.append(out[c::cols])
        return out

    def svg(self) -> str:
        """The figure as one ``<svg>`` element, for inlining in an HTML page (whose parser
        puts it in the SVG namespace: no xmlns, so the page names no URL)."""
        limits = {id(ax): ax.data_limits() for ax in self.axes}
        for group in self.shared:
            lo = min(limits[id(a)][0] for a in group)
            hi = max(limits[id(a)][1] for a in group)
            for a in group:
                limits[id(a)] = (lo, hi, *limits[id(a)][2:])
        parts = [f'<svg class="plot" width="{self.width:.0f}" '
                 f'height="{self.height:.0f}" viewBox="0 0 {self.width:.0f} {self.height:.0f}" '
                 f'font-family="{FONT}" font-size="{FONT_PX:g}">',
                 f'<rect width="{self.width:.0f}" height="{self.height:.0f}" fill="white"/>']
        for k, ax in enumerate(self.axes):
            parts.append(_render(ax, limits[id(ax)], f"{self.id}a{k}"))
        parts.append("</svg>")
        return "".join(parts)


class _Map:
    def __init__(self, box: tuple[float, float, float, float],
                 lim: tuple[float, float, float, float]) -> None:
        self.bx, self.by, self.bw, self.bh = box
        self.x0, self.x1, self.y0, self.y1 = lim
        self.sx = self.bw / (self.x1 - self.x0) if self.x1 > self.x0 else 1.0
        self.sy = self.bh / (self.y1 - self.y0) if self.y1 > self.y0 else 1.0

    def px(self, x: Any) -> Any:
        return self.bx + (np.asarray(x, float) - self.x0) * self.sx

    def py(self, y: Any) -> Any:
        return self.by + self.bh - (np.asarray(y, float) - self.y0) * self.sy


def _stroke(st: dict[str, Any]) -> str:
    s = f'fill="none" stroke="{st["color"]}" stroke-width="{st["lw"]:g}"'
    if st.get("dash"):
        s += f' stroke-dasharray="{st["dash"]}"'
    if st.get("alpha", 1.0) != 1.0:
        s += f' stroke-opacity="{st["alpha"]:g}"'
    return s


@njit(cache=True, nogil=True)
def _mark(grid: NDArray[np.bool_], wm: int, w: int, h: int, size: int, px: float,
          py: float) -> None:
    """Cover the ``size`` px square at pixel (px, py) of a ``w`` x ``h`` area on ``grid``
    (rows of ``wm`` = w + 2 size, a margin of ``size`` px all round), if it touches it."""
    lo = size // 2
    hi = size - lo  # a square from -lo to hi - 1 px around the point
    fx = math.floor(px)
    fy = math.floor(py)
    if fx >= -hi and fx < w + lo and fy >= -hi and fy < h + lo:
        base = (int(fy) + size) * wm + (int(fx) + size)
        for dx in range(-lo, hi):
            for dy in range(-lo, hi):
                grid[base + (dy * wm + dx)] = True


@njit(cache=True, nogil=True)
def _cover(x: FloatArray, y: FloatArray, x0: float, sx: float, bx: float, y0: float,
           sy: float, byh: float, by: float, joined: bool, w: int, h: int, size: int
           ) -> NDArray[np.bool_]:
    """The pixels a layer of points covers, in one pass and no full-length temporaries.

    Each finite point (x, y) (data units) goes to the plot area's pixels as
    :class:`_Map` puts it, ``px = (bx + (x - x0) sx) - bx``, ``py = (by + bh - (y - y0) sy)
    - by`` (``byh`` = by + bh), and covers a ``size`` px square; with ``joined`` (a
    track) the gap to the previous finite point is filled too, a point every pixel:
    ``ceil(max(|dx|, |dy|))`` steps (at most 4000) at fractions k / steps. Returns the
    (h + 2 size) x (w + 2 size) grid, flattened, with a margin of ``size`` px."""
    wm = w + 2 * size
    grid = np.zeros((h + 2 * size) * wm, dtype=np.bool_)
    have = False
    qx = 0.0
    qy = 0.0
    for i in range(x.size):
        px = (bx + (x[i] - x0) * sx) - bx
        py = (byh - (y[i] - y0) * sy) - by
        ok = math.isfinite(px) and math.isfinite(py)
        if ok:
            _mark(grid, wm, w, h, size, px, py)
            if joined and have:
                dx = px - qx
                dy = py - qy
                steps = int(min(math.ceil(max(abs(dx), abs(dy))), 4000.0))
                for k in range(steps):
                    f = k / steps
                    _mark(grid, wm, w, h, size, qx + f * dx, qy + f * dy)
        have = ok
        qx = px
        qy = py
    return grid


class _Raster:
    """Premultiplied RGBA bitmap of a plot area."""

    def __init__(self, w: int, h: int) -> None:
        self.w, self.h = w, h
        self.img = np.zeros((h, w, 4), dtype=np.float32)

    def paint(self, x: Any, y: Any, m: _Map, color: str, size: int, alpha: float, *,
              joined: bool = False) -> None:
        """Paint the points (x, y), data units placed by ``m``, as ``size`` px squares
        of ``color`` over the bitmap (``joined``: a track, the gaps between consecutive
        points filled; :func:`_cover`)."""
        grid = _cover(np.asarray(x, dtype=float), np.asarray(y, dtype=float), m.x0, m.sx,
                      m.bx, m.y0, m.sy, m.by + m.bh, m.by, joined, self.w, self.h, size)
        wm = self.w + 2 * size
        mask = grid.reshape(-1, wm)[size:size + self.h, size:size + self.w].ravel()
        r, g, b, _ = rgba(color)
        src = np.array([r / 255 * alpha, g / 255 * alpha, b / 255 * alpha, alpha], np.float32)
        view = self.img.reshape(-1, 4)
        view[mask] = src + view[mask] * np.float32(1.0 - alpha)

    def png_b64(self) -> str:
        flat = self.img.reshape(-1, 4)
        out = np.zeros((self.h * self.w, 4), dtype=np.uint8)
        on = np.flatnonzero(flat[:, 3] > 0)
        px = flat[on]
        out[on, :3] = np.clip(np.rint(px[:, :3] / px[:, 3:4] * 255), 0, 255)
        out[on, 3] = np.clip(np.rint(px[:, 3] * 255), 0, 255)
        return base64.b64encode(png_bytes(out.reshape(self.h, self.w, 4))).decode("ascii")


def _render(ax: Axes, lim: tuple[float, float, float, float], uid: str) -> str:
    m = _Map(ax.box, lim)
    bx, by, bw, bh = ax.box
    out: list[str] = []
    # grid and ticks
    xt = nice_ticks(m.x0, m.x1, max(3, int(bw / 90)), ax.integer_x)
    if ax.yticks is not None:
        yt, ylab = np.asarray(ax.yticks[0], float), list(ax.yticks[1])
    else:
        yt = nice_ticks(m.y0, m.y1, max(3, int(bh / 45)))
        ylab = tick_labels(yt)
    grid = [f"M{_num(float(p))} {_num(by)}V{_num(by + bh)}" for p in m.px(xt)]
    grid += [f"M{_num(bx)} {_num(float(p))}H{_num(bx + bw)}" for p in m.py(yt)]
    out.append(f'<path d="{"".join(grid)}" stroke="#000" stroke-opacity="0.12" '
               'stroke-width="1" fill="none"/>')
    out.append(f'<clipPath id="{uid}"><rect x="{_num(bx)}" y="{_num(by)}" width="{_num(bw)}" '
               f'height="{_num(bh)}"/></clipPath><g clip-path="url(#{uid})">')
    raster: _Raster | None = None
    for it in ax.items:
        st, d = it.style, it.data
        if it.kind in ("dots", "trace"):
            raster = raster or _Raster(math.ceil(bw), math.ceil(bh))
            raster.paint(d[0], d[1], m, st["color"], st["size"], st["alpha"],
                         joined=it.kind == "trace")
            continue
        if raster is not None:  # keep the drawing order: flush the bitmap below this item
            out.append(_image(raster, ax.box))
            raster = None
        out.append(_item(it, m))
    if raster is not None:
        out.append(_image(raster, ax.box))
    out.append("</g>")
    out.append(f'<rect x="{_num(bx)}" y="{_num(by)}" width="{_num(bw)}" height="{_num(bh)}" '
               'fill="none" stroke="#444" stroke-width="1"/>')
    # tick labels
    txt = []
    if ax.show_xticks:
        for p, s in zip(m.px(xt), tick_labels(xt), strict=True):
            txt.append(f'<text x="{_num(float(p))}" y="{_num(by + bh + 14)}" '
                       f'text-anchor="middle">{_esc(s)}</text>')
    for p, s in zip(m.py(yt), ylab, strict=True):
        txt.append(f'<text x="{_num(bx - 4)}" y="{_num(float(p) + 4)}" '
                   f'text-anchor="end">{_esc(s)}</text>')
    ticks = [f"M{_num(float(p))} {_num(by + bh)}v4" for p in m.px(xt)] if ax.show_xticks else []
    ticks += [f"M{_num(bx)} {_num(float(p))}h-4" for p in m.py(yt)]
    out.append(f'<path d="{"".join(ticks)}" stroke="#444" fill="none"/>')
    out.append(f'<g fill="#222">{"".join(txt)}</g>')
    if ax.xlabel and ax.show_xticks:
        out.append(f'<text x="{_num(bx + bw / 2)}" y="{_num(by + bh + 31)}" text-anchor="middle" '
                   f'font-size="12">{_esc(ax.xlabel)}</text>')
    if ax.ylabel:
        ly = by + bh / 2
        out.append(f'<text x="{_num(bx - 50)}" y="{_num(ly)}" text-anchor="middle" font-size="12" '
                   f'transform="rotate(-90 {_num(bx - 50)} {_num(ly)})">{_esc(ax.ylabel)}</text>')
    if ax.title:
        out.append(f'<text x="{_num(bx + bw / 2)}" y="{_num(by - 8)}" text-anchor="middle" '
                   f'font-size="12.5">{_esc(ax.title)}</text>')
    if ax.legend_at is not None:
        out.append(_legend(ax))
    return "".join(out)


def _image(r: _Raster, box: tuple[float, float, float, float]) -> str:
    return (f'<image x="{_num(box[0])}" y="{_num(box[1])}" width="{r.w}" height="{r.h}" '
            f'preserveAspectRatio="none" href="data:image/png;base64,{r.png_b64()}"/>')


def _item(it: _Item, m: _Map) -> str:
    st, d = it.style, it.data
    k = it.kind
    if k == "line":
        return f'<path d="{_points(m.px(d[0]), m.py(d[1]))}" {_stroke(st)}/>'
    if k == "markers":
        px, py = m.px(d[0]), m.py(d[1])
        ok = np.isfinite(px) & np.isfinite(py)
        r = st["r"]
        if st["marker"] == "x":
            p = "".join(f"M{a - r:.1f} {b - r:.1f}l{2 * r:g} {2 * r:g}m0 {-2 * r:g}"
                        f"l{-2 * r:g} {2 * r:g}" for a, b in zip(px[ok], py[ok], strict=True))
            return f'<path d="{p}" stroke="{st["color"]}" stroke-width="1.3" fill="none"/>'
        return "".join(f'<circle cx="{a:.1f}" cy="{b:.1f}" r="{r:g}" fill="{st["color"]}"/>'
                       for a, b in zip(px[ok], py[ok], strict=True))
    if k == "band":
        x, lo, hi = d
        ok = np.isfinite(x) & np.isfinite(lo) & np.isfinite(hi)
        px = m.px(x[ok])
        p = _points(np.r_[px, px[::-1]], np.r_[m.py(lo[ok]), m.py(hi[ok])[::-1]])
        return (f'<path d="{p}Z" fill="{st["color"]}" fill-opacity="{st["alpha"]:g}" '
                'stroke="none"/>')
    if k == "segments":
        x0, y0, x1, y1 = (m.px(d[0]), m.py(d[1]), m.px(d[2]), m.py(d[3]))
        ok = np.isfinite(x0) & np.isfinite(y0) & np.isfinite(x1) & np.isfinite(y1)
        p = "".join(f"M{a:.1f} {b:.1f}L{c:.1f} {e:.1f}" for a, b, c, e in
                    zip(x0[ok], y0[ok], x1[ok], y1[ok], strict=True))
        return f'<path d="{p}" {_stroke(st)}/>'
    if k == "errorbars":
        x, lo, hi = m.px(d[0]), m.py(d[1]), m.py(d[2])
        ok = np.isfinite(x) & np.isfinite(lo) & np.isfinite(hi)
        c = st["cap"]
        p = "".join(f"M{a:.1f} {b:.1f}V{e:.1f}M{a - c:.1f} {b:.1f}h{2 * c:g}M{a - c:.1f} {e:.1f}"
                    f"h{2 * c:g}" for a, b, e in zip(x[ok], lo[ok], hi[ok], strict=True))
        return f'<path d="{p}" {_stroke(st)}/>'
    if k == "bars":
        x, h = d
        ok = np.isfinite(x) & np.isfinite(h)
        half = st["width"] / 2
        xa, xb = m.px(x[ok] - half), m.px(x[ok] + half)
        ya, yb = m.py(np.maximum(h[ok], 0.0)), m.py(np.minimum(h[ok], 0.0))
        p = "".join(f"M{a:.1f} {b:.1f}H{c:.1f}V{e:.1f}H{a:.1f}Z" for a, b, c, e in
                    zip(xa, ya, xb, yb, strict=True))
        return f'<path d="{p}" fill="{st["color"]}"/>'
    if k == "vspans":
        x0, x1, al = d
        out = []
        for a in np.unique(al):
            sel = al == a
            p = "".join(f"M{u:.1f} {m.by:.1f}H{w:.1f}V{m.by + m.bh:.1f}H{u:.1f}Z" for u, w in
                        zip(m.px(x0[sel]), m.px(x1[sel]), strict=True))
            out.append(f'<path d="{p}" fill="{st["color"]}" fill-opacity="{a:g}"/>')
        return "".join(out)
    if k == "axhline":
        y = float(m.py(d[0]))
        return f'<path d="M{m.bx:.1f} {y:.1f}H{m.bx + m.bw:.1f}" {_stroke(st)}/>'
    if k == "axvline":
        x = float(m.px(d[0]))
        return f'<path d="M{x:.1f} {m.by:.1f}V{m.by + m.bh:.1f}" {_stroke(st)}/>'
    if k == "arrows":
        return _arrows(d, st, m)
    if k == "text":
        x, y, s = d
        return (f'<text x="{float(m.px(x)) + st["dx"]:.1f}" y="{float(m.py(y)) + st["dy"]:.1f}" '
                f'fill="{st["color"]}" font-size="{st["size"]:g}" '
                f'text-anchor="{st["anchor"]}">{_esc(s)}</text>')
    if k == "note":
        return (f'<text x="{m.bx + m.bw / 2:.1f}" y="{m.by + m.bh / 2:.1f}" '
                f'fill="{st["color"]}" font-size="{st["size"]:g}" '
                f'text-anchor="middle">{_esc(d[0])}</text>')
    raise ValueError(f"unknown item {k}")


def _arrows(d: tuple[Any, ...], st: dict[str, Any], m: _Map) -> str:
    x0, y0 = m.px(d[0]), m.py(d[1])
    x1, y1 = m.px(d[0] + d[2]), m.py(d[1] + d[3])
    ok = np.isfinite(x0) & np.isfinite(y0) & np.isfinite(x1) & np.isfinite(y1)
    parts = []
    for a, b, c, e in zip(x0[ok], y0[ok], x1[ok], y1[ok], strict=True):
        L = math.hypot(c - a, e - b)
        parts.append(f"M{a:.1f} {b:.1f}L{c:.1f} {e:.1f}")
        if L > 0:
            ux, uy = (c - a) / L, (e - b) / L
            h = min(6.0, 0.6 * L)
            parts.append(f"M{c - h * ux + 0.5 * h * uy:.1f} {e - h * uy - 0.5 * h * ux:.1f}"
                         f"L{c:.1f} {e:.1f}L{c - h * ux - 0.5 * h * uy:.1f} "
                         f"{e - h * uy + 0.5 * h * ux:.1f}")
    return f'<path d="{"".join(parts)}" {_stroke(st)}/>'


def _legend(ax: Axes) -> str:
    entries = [it for it in ax.items if it.label]
    if not entries or ax.legend_at is None:
        return ""
    loc, ncol = ax.legend_at
    fs = ax.legend_size
    rows = math.ceil(len(entries) / ncol)
    col_w = max(len(it.label or "") for it in entries) * fs * CHAR_W + 30.0
    w, h = col_w * ncol + 8.0, rows * (fs + 5.0) + 8.0
    bx, by, bw, bh = ax.box
    x = {"left": bx + 6, "right": bx + bw - w - 6, "center": bx + (bw - w) / 2}[
        loc.split()[1]]
    y = by + 6 if loc.startswith("upper") else by + bh - h - 6
    out = [f'<g font-size="{fs:g}"><rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" '
           f'height="{h:.1f}" fill="white" fill-opacity="0.85" stroke="#ccc"/>']
    for i, it in enumerate(entries):
        cx = x + 6 + (i // rows) * col_w
        cy = y + 4 + (i % rows) * (fs + 5.0) + fs / 2 + 1
        st = it.style
        color = st.get("color", "#222")
        if it.kind in ("dots", "markers"):
            out.append(f'<rect x="{cx + 7:.1f}" y="{cy - 3:.1f}" width="6" height="6" '
                       f'fill="{color}"/>')
        elif it.kind in ("band", "bars"):
            op = st.get("alpha", 1.0)
            out.append(f'<rect x="{cx:.1f}" y="{cy - 5:.1f}" width="20" height="10" '
                       f'fill="{color}" fill-opacity="{op:g}"/>')
        else:
            dash = f' stroke-dasharray="{st["dash"]}"' if st.get("dash") else ""
            lw = max(float(st.get("lw", st.get("size", 1.0))), 1.5)
            out.append(f'<path d="M{cx:.1f} {cy:.1f}h20" stroke="{color}" '
                       f'stroke-width="{lw:g}"{dash}/>')
        out.append(f'<text x="{cx + 25:.1f}" y="{cy + fs / 2 - 1.5:.1f}">{_esc(it.label or "")}'
                   '</text>')
    out.append("</g>")
    return "".join(out)
