"""Figures of the comparison (report sections 3 and 4).

- :func:`error_figure` — the normalized error ``|z| = |h_m − ĥ|/σ`` against
  frequency, one panel per measured channel, with the failing bands shaded
  and numbered (their signatures are in the table under the figure).
- :func:`ladder_figure` — χ² per line at each step of the model ladder,
  with the "within noise" threshold.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import ticker
from markupsafe import Markup

from ._plot import MEAS_COLORS, hz_axis, legend_rows, legend_top, plain_log
from ._svg import Layout, render_svg
from .content import Figure

__all__ = ["error_figure", "ladder_figure"]

_BAND_COLOR = "#b3261e"


def error_figure(key: str, channels: Sequence[tuple[str, Sequence[tuple[str, Any]]]],
                 bands: Sequence[tuple[int, Any]], *, caption: str,
                 after: Sequence[tuple[str, Any]] = ()) -> Figure:
    """Normalized error vs frequency with the failing bands.

    Parameters
    ----------
    channels : sequence of (title, [(label, LineErrors), ...])
        One panel per channel; the LineErrors (``f_hz``, ``abs_z``) of each
        measured FRF of that channel (e.g. one per excitation level).
    bands : sequence of (number, FailingBand)
        ``f_lo_hz``, ``f_hi_hz`` and ``outputs``; shaded in the panels of
        their outputs and tagged with the number.
    after : sequence of (title, LineErrors)
        Errors of a refined model (same channels), drawn thin and grey for contrast.
    """
    n = len(channels)
    all_f = np.concatenate([np.asarray(le.f_hz, float) for _, group in channels for _, le in group])
    f_lo, f_hi = float(all_f[all_f > 0].min()), float(all_f.max())
    names = ["failing band (numbered, see table)", "|z| = 1: error equal to the noise"]
    names += [label for label, _ in channels[0][1]] + (["after the ladder's last step"] if after else [])
    top = 0.3 + 0.22 * legend_rows(len(names), max(len(x) for x in names))

    layout = Layout(kind="errors", size_in=(9.0, 0.9 + top + 2.6 * n), nrows=n, sharex=True, top=top, hgap=0.45)

    def draw(fig: Any, grid: np.ndarray) -> None:
        axes = grid[:, 0]
        handles: dict[str, Any] = {}
        for ax, (title, group) in zip(axes, channels):
            output = group[0][1].output
            for num, band in bands:
                if band.outputs and output not in band.outputs:
                    continue
                span = ax.axvspan(band.f_lo_hz, band.f_hi_hz, color=_BAND_COLOR, alpha=0.12, linewidth=0, zorder=0)
                handles.setdefault("failing band (numbered, see table)", span)
                ax.annotate(str(num), xy=(np.sqrt(band.f_lo_hz * band.f_hi_hz), 1.0),
                            xycoords=("data", "axes fraction"), xytext=(0, -3), textcoords="offset points",
                            ha="center", va="top", fontsize=9, fontweight="bold", color=_BAND_COLOR)
            for i, (label, le) in enumerate(group):
                line, = ax.plot(le.f_hz, np.maximum(le.abs_z, 1e-3), color=MEAS_COLORS[i % len(MEAS_COLORS)],
                                linewidth=1.1, marker="o", markersize=2.0, label=label)
                handles.setdefault(label, line)
            for t, le in after:
                if t == title:
                    line, = ax.plot(le.f_hz, np.maximum(le.abs_z, 1e-3), color="#8a929c", linewidth=0.9,
                                    linestyle=(0, (3, 2)))
                    handles.setdefault("after the ladder's last step", line)
            ref = ax.axhline(1.0, color="#1b1f24", linewidth=0.9, linestyle=(0, (5, 3)))
            handles.setdefault("|z| = 1: error equal to the noise", ref)
            plain_log(ax, "y")
            ymax = max(float(np.nanmax(np.maximum(le.abs_z, 1e-3))) for _, le in group)
            ax.set_ylim(0.05, max(10.0, 2.5 * ymax))
            ax.set_ylabel("|z| = |model − data| / σ")
            ax.set_title(title, loc="left")
            hz_axis(ax, f_lo, f_hi)
        axes[-1].set_xlabel("frequency (Hz)")
        legend_top(fig, axes[0], handles=list(handles.values()), labels=list(handles.keys()))

    svg = render_svg(draw, key=key, label="normalized model error vs frequency", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def ladder_figure(key: str, steps: Sequence[tuple[str, float]], *, threshold: float | None,
                  caption: str) -> Figure:
    """χ² per line at each step of the model ladder (log scale) and the within-noise threshold.

    Parameters
    ----------
    steps : sequence of (label, chi2_per_line)
        In ladder order; the label names the model (or the effect added).
    threshold : float, optional
        Largest χ² per line still called within noise.
    """
    x = np.arange(len(steps))
    y = np.array([c for _, c in steps], float)

    few = len(steps) <= 3
    layout = Layout(kind="ladder", size_in=(9.0, 3.0 if few else 3.6), top=0.6, bottom=0.6 if few else 1.25)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax = grid[0, 0]
        ax.plot(x, y, color="#1f5fa8", linewidth=1.6, marker="o", markersize=6, label="χ² per line")
        for xi, yi in zip(x, y):
            ax.annotate(f"{yi:.3g}", xy=(xi, yi), xytext=(6, 4), textcoords="offset points", fontsize=9)
        if threshold is not None:
            ax.axhline(threshold, color="#2e7d32", linestyle=(0, (5, 3)), linewidth=1.1,
                       label=f"within noise below {threshold:.3g}")
        plain_log(ax, "y")
        lo = min(float(np.nanmin(y)), threshold or np.inf)
        hi = max(float(np.nanmax(y)), threshold or 0.0)
        ax.set_ylim(lo / 1.6, hi * 1.6)
        ax.set_xticks(x)
        ax.set_xticklabels([label for label, _ in steps], rotation=0 if few else 12, ha="center" if few else "right",
                           fontsize=8.5)
        ax.xaxis.set_minor_locator(ticker.NullLocator())
        ax.set_xlim(-0.5, len(steps) - 0.5)
        ax.set_ylabel("χ² per line")
        ax.set_title("the model ladder: error at each step", loc="left")
        legend_top(fig, ax, ncols=2)

    svg = render_svg(draw, key=key, label="model ladder", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
