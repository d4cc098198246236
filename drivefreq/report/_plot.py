"""Plot helpers shared by the figure modules (private).

Layout is fixed in inches (:func:`grid`) rather than computed by
constrained layout: the report's figures have a known structure, and a fixed
layout renders three times faster. Frequency axes are logarithmic in Hz with
plain-number labels; their minor grid is one line collection instead of
dozens of minor tick objects (again for speed; it looks the same).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import ticker

from .palette import MODES

__all__: list[str] = []

GRID_COLOR = "#dfe3e8"
MINOR_GRID_COLOR = "#eef0f3"


def grid_geometry(
    size_in: tuple[float, float],
    nrows: int = 1,
    ncols: int = 1,
    *,
    left: float = 0.95,
    right: float = 0.25,
    top: float = 0.35,
    bottom: float = 0.55,
    hgap: float = 0.12,
    wgap: float = 0.75,
) -> dict[str, float]:
    """The gridspec parameters (figure fractions) of margins and gaps given in inches on a *size_in* figure."""
    w, h = size_in
    ax_h = (h - top - bottom - hgap * (nrows - 1)) / nrows
    ax_w = (w - left - right - wgap * (ncols - 1)) / ncols
    return {
        "left": left / w,
        "right": 1 - right / w,
        "bottom": bottom / h,
        "top": 1 - top / h,
        "hspace": hgap / ax_h if nrows > 1 else 0.0,
        "wspace": wgap / ax_w if ncols > 1 else 0.0,
    }


def grid(
    fig: Any,
    nrows: int = 1,
    ncols: int = 1,
    *,
    height_ratios: Sequence[float] | None = None,
    width_ratios: Sequence[float] | None = None,
    left: float = 0.95,
    right: float = 0.25,
    top: float = 0.35,
    bottom: float = 0.55,
    hgap: float = 0.12,
    wgap: float = 0.75,
    sharex: bool | str = False,
    sharey: bool | str = False,
) -> np.ndarray:
    """Axes on a grid with margins and gaps in inches; returns a 2-D array of axes."""
    size = tuple(fig.get_size_inches())
    gs = fig.add_gridspec(
        nrows,
        ncols,
        height_ratios=height_ratios,
        width_ratios=width_ratios,
        **grid_geometry(size, nrows, ncols, left=left, right=right, top=top, bottom=bottom, hgap=hgap, wgap=wgap),
    )
    return gs.subplots(sharex=sharex, sharey=sharey, squeeze=False)


def hz_axis(ax: Any, f_lo: float, f_hi: float, *, labels: bool = True) -> None:
    """Logarithmic frequency axis from f_lo to f_hi Hz: ticks 1, 2, 5 × 10^k, minor grid at 1…9 × 10^k."""
    ax.set_xscale("log")
    # end on a labelled tick when the data stop just short of one (49.8 Hz → 50 Hz)
    decade = 10.0 ** np.floor(np.log10(f_hi))
    for m in (1.0, 2.0, 5.0, 10.0):
        if f_hi <= m * decade <= 1.03 * f_hi:
            f_hi = m * decade
            break
    ax.set_xlim(f_lo, f_hi)
    ax.xaxis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda x, _pos: f"{x:g}") if labels else ticker.NullFormatter())
    ax.xaxis.set_minor_locator(ticker.NullLocator())
    decades = np.arange(np.floor(np.log10(f_lo)), np.ceil(np.log10(f_hi)) + 1)
    minor = np.array([m * 10.0**d for d in decades for m in (3, 4, 6, 7, 8, 9)])
    minor = minor[(minor > f_lo) & (minor < f_hi)]
    if minor.size:
        from matplotlib.collections import LineCollection

        segments = [((x, 0.0), (x, 1.0)) for x in minor]
        ax.add_collection(
            LineCollection(
                segments, transform=ax.get_xaxis_transform(), colors=MINOR_GRID_COLOR, linewidths=0.5, zorder=0
            ),
            autolim=False,
        )


def plain_log(ax: Any, which: str = "x") -> None:
    """Logarithmic axis labelled with plain numbers (0.1, 1, 10) instead of powers of ten."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    axis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0,)))
    axis.set_major_formatter(ticker.FuncFormatter(lambda x, _pos: f"{x:g}"))
    axis.set_minor_formatter(ticker.NullFormatter())


def ratio_unit(unit: str) -> str:
    """``rad/s/rad/s`` → ``1``; other units unchanged."""
    parts = unit.split("/")
    half = len(parts) // 2
    if len(parts) % 2 == 0 and parts[:half] == parts[half:]:
        return "1"
    return unit


def phase_axis(ax: Any) -> None:
    """Phase ticks at multiples of 15, 30, 45 or 90 degrees."""
    ax.yaxis.set_major_locator(ticker.MaxNLocator(nbins=6, steps=[1, 1.5, 3, 4.5, 9, 10]))


def db(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(x)


def limits_from_lines(ax: Any, margin: float = 0.06) -> None:
    """Y limits from the plotted lines only (confidence bands may run off the axes)."""
    values = [np.asarray(line.get_ydata(), float) for line in ax.get_lines()]
    finite = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.zeros(0)
    if finite.size == 0:
        return
    lo, hi = float(finite.min()), float(finite.max())
    pad = margin * (hi - lo) if hi > lo else 1.0
    ax.set_ylim(lo - pad, hi + pad)


def legend_columns(fig: Any, labels: Sequence[str], ncols: int) -> int:
    """Columns so that a one-row-per-``ncols`` legend fits the figure width.

    Entry width estimated as the handle (0.55 in) plus 0.065 in per
    character at the 8.5 pt legend font plus 0.3 in of spacing (measured on
    DejaVu Sans; generous, so the legend never runs off the figure).
    """
    width = fig.get_size_inches()[0] - 0.3
    widest = max((0.55 + 0.065 * len(lab) + 0.3) for lab in labels)
    return max(1, min(ncols, len(labels), int(width // widest)))


def legend_rows(labels_count: int, longest: int, width_in: float = 9.0, ncols: int = 4) -> int:
    """Rows the legend will take (for reserving the margin): see :func:`legend_columns`."""
    per_row = max(1, min(ncols, int((width_in - 0.3) // (0.55 + 0.065 * longest + 0.3))))
    return -(-labels_count // per_row)


def legend_top(fig: Any, ax: Any, *, ncols: int = 4, handles: Any = None, labels: Any = None) -> None:
    """The legend of *ax* in the figure's top margin, centred, outside every axes."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if labels:
        fig.legend(
            handles,
            labels,
            loc="upper center",
            bbox_to_anchor=(0.5, 1.0),
            ncols=legend_columns(fig, labels, ncols),
            frameon=False,
            borderaxespad=0.3,
        )


def legend_bottom(fig: Any, ax: Any, *, ncols: int = 4) -> None:
    """The legend of *ax* in the figure's bottom margin, below the x label."""
    handles, labels = ax.get_legend_handles_labels()
    if labels:
        fig.legend(
            handles,
            labels,
            loc="lower center",
            bbox_to_anchor=(0.5, 0.0),
            ncols=legend_columns(fig, labels, ncols),
            frameon=False,
            borderaxespad=0.3,
        )


def mark_modes(ax: Any, modes: Sequence[Any], *, label: bool) -> None:
    """Dotted vertical lines at the modes' natural frequencies (named in the legend, not over the data)."""
    for m in modes:
        if m.f_hz is None:
            continue
        ax.axvline(
            m.f_hz,
            color=MODES.get(m.name, MODES["rigid-body"]),
            linestyle=":",
            linewidth=1.3,
            zorder=1,
            label=f"{m.name} mode {m.f_hz:.3g} Hz" if label else None,
        )
