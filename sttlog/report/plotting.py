"""The shared palette of the reports, and the matplotlib figure helper of the fleet page.

The analysis and identification reports draw their figures as inline SVG
(:mod:`sttlog.report.svg`) in these colours. The fleet page (a few dozen points per figure)
still draws with matplotlib: a styled figure, point thinning, an inline PNG
(``<img src="data:image/png;base64,...">``). Figures are plain
:class:`matplotlib.figure.Figure` objects, never pyplot's: no global figure registry to
close, no backend to switch (saving a Figure to PNG uses the Agg renderer by itself), and
matplotlib is imported only when a figure is made. Usage::

    with plotting.figure(10.0, 3.2) as fig:
        ax = fig.subplots()
        ax.plot(t[k], y[k])            # k = plotting.thin(t.size)
    b64 = plotting.png_base64(fig)
"""

from __future__ import annotations

import base64
import contextlib
import io
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Page width of a full-width figure, inches; half-width figures use half of it.
WIDTH_IN = 10.0
#: Resolution of every embedded PNG, dots per inch.
DPI = 100

#: The shared palette (matplotlib's tab10 where a meaning is common to the reports).
C_DATA = "#1f77b4"  # measured data, a_psi
C_FIT = "#d62728"  # fitted / predicted lines
C_OTHER = "#b0b0b0"  # context samples not used by a fit
C_OUT = "#ff7f0e"  # outliers, a_beta
C_GREEN = "#2ca02c"  # wind east, time-lost histogram
C_FLOWN = "#7f7f7f"  # the flown path
C_FAST = "#ff8c1a"  # the fast planner's path
C_OPT = "#1a9e5c"  # the optimal path, time lost per leg
C_WP = "#d4a800"  # waypoints
C_WIND = "#3b7dd8"  # wind arrows and leg numbers

#: matplotlib settings every report figure is drawn with.
STYLE: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 10.0,
    "axes.titlesize": 11.0,
    "legend.fontsize": 8.0,
    "grid.alpha": 0.3,
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "figure.facecolor": "white",
}
#: Colour cycle of lines drawn without an explicit colour.
PALETTE = (C_DATA, C_OUT, C_GREEN, C_FIT, "#9467bd", "#8c564b", "#e377c2", C_FLOWN)

#: At most this many samples are drawn per series; longer logs are thinned by a stride
#: (the fits always use every sample; only the pictures are thinned).
MAX_DRAWN = 20_000


def thin(n: int, limit: int = MAX_DRAWN) -> slice:
    """Slice taking every k-th of ``n`` samples so that at most ``limit`` are drawn.

    Parameters
    ----------
    n : int
        Number of samples of the series.
    limit : int
        Most samples to draw (>= 1).

    Returns
    -------
    slice
        ``slice(None, None, k)`` with ``k = ceil(n / limit)`` (at least 1).
    """
    return slice(None, None, max(1, -(-n // limit)))


def _style() -> dict[str, Any]:
    from cycler import cycler

    return {**STYLE, "axes.prop_cycle": cycler(color=list(PALETTE))}


@contextlib.contextmanager
def figure(width_in: float, height_in: float) -> Iterator[Figure]:
    """A new Figure of ``width_in`` x ``height_in`` inches, drawn in the shared style.

    Everything drawn inside the ``with`` block takes :data:`STYLE`; pass the figure to
    :func:`png_base64` afterwards.
    """
    import matplotlib
    from matplotlib.figure import Figure

    with matplotlib.rc_context(_style()):  # type: ignore[arg-type]  # keys checked by matplotlib
        yield Figure(figsize=(width_in, height_in))


def png_base64(fig: Figure) -> str:
    """Render ``fig`` to PNG at :data:`DPI` and return it base64-encoded (ASCII text)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", facecolor="white")
    return base64.b64encode(buf.getvalue()).decode("ascii")
