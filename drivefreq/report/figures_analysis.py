"""Figures of the comparison (report sections 3 and 4).

- :func:`error_figure` — what the data have that the model lacks, against
  frequency, one column per measured channel: the magnitude error
  ``20 log10|h_m/ĥ|`` in dB, the phase error ``arg(h_m/ĥ)`` in degrees and
  the normalized error ``|z| = |h_m − ĥ|/σ``; the failing bands marked and
  numbered along the top (their signatures are in the table under the
  figure) and, per measured FRF, the lines where its own windowed test
  fails.
- :func:`ladder_figure` — χ² per line at each step of the model ladder,
  with the "within noise" threshold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from markupsafe import Markup
from matplotlib import ticker

from ._plot import hz_axis, legend_rows, legend_top, plain_log
from ._svg import Layout, render_svg
from .content import Figure
from .palette import DANGER, GUIDE

__all__ = ["ErrorCurve", "error_figure", "ladder_figure"]

_BAND_LABEL = "failing band (numbered, see table)"
_RUG_LABEL = "bars: lines where that FRF fails"
_UNIT_LABEL = "|z| = 1: error equal to the noise"
_AFTER_LABEL = "after the ladder's last rung"


@dataclass(frozen=True, kw_only=True, eq=False)
class ErrorCurve:
    """The errors of a model against one measured FRF, as :func:`error_figure` draws them.

    Attributes
    ----------
    label : str
        Legend entry (the FRF's level).
    errors : LineErrors
        ``f_hz``, ``err_db``, ``err_deg``, ``abs_z`` (:mod:`drivefreq.analysis`).
    color : str
        The FRF's colour (:mod:`drivefreq.report.palette`).
    failing : tuple of (float, float)
        Frequency spans (Hz) of the lines where this FRF's own windowed test
        fails (``drivefreq.analysis.stats.flagged_ranges``); empty: none, or
        not known.
    """

    label: str
    errors: Any
    color: str
    failing: tuple[tuple[float, float], ...] = ()


def _panels(ax_db: Any, ax_deg: Any, ax_z: Any, le: Any, color: str, *, thin: bool, label: str | None) -> Any:
    """One FRF's errors in the three panels; its lines are dotted in |z| (where each line's test is read)."""
    style: dict[str, Any] = (
        {"color": color, "linewidth": 0.9, "linestyle": (0, (3, 2))} if thin else {"color": color, "linewidth": 1.1}
    )
    ax_db.plot(le.f_hz, le.err_db, **style)
    ax_deg.plot(le.f_hz, le.err_deg, **style)
    marks = {} if thin else {"marker": "o", "markersize": 2.0}
    (line,) = ax_z.plot(le.f_hz, np.maximum(le.abs_z, 1e-3), label=label, **style, **marks)
    return line


def error_figure(
    key: str,
    channels: Sequence[tuple[str, Sequence[ErrorCurve]]],
    bands: Sequence[tuple[int, Any]],
    *,
    caption: str,
    after: Sequence[tuple[str, Any, str]] = (),
) -> Figure:
    """Magnitude, phase and normalized errors vs frequency, with the failing bands.

    Parameters
    ----------
    channels : sequence of (title, [ErrorCurve, ...])
        One column per channel, the errors of each measured FRF of that
        channel (e.g. one per excitation level); every FRF's ``output`` of a
        channel is the same.
    bands : sequence of (number, FailingBand)
        ``f_lo_hz``, ``f_hi_hz`` and ``outputs``: drawn as a numbered bracket
        over their span at the top of the columns of their outputs (nothing
        outside the span is marked).
    after : sequence of (title, LineErrors, color)
        Errors of a refined model (same channels), drawn thin and dashed in
        its colour for contrast.
    """
    n = len(channels)
    all_f = np.concatenate([np.asarray(c.errors.f_hz, float) for _, group in channels for c in group])
    f_lo, f_hi = float(all_f[all_f > 0].min()), float(all_f.max())
    rugs = any(c.failing for _, group in channels for c in group)
    names = [_BAND_LABEL] + ([_RUG_LABEL] if rugs else []) + [_UNIT_LABEL]
    names += list(dict.fromkeys(c.label for _, group in channels for c in group))
    names += [_AFTER_LABEL] if after else []
    top = 0.55 + 0.22 * legend_rows(len(names), max(len(x) for x in names))
    layout = Layout(
        kind="errors",
        size_in=(9.0, top + 0.6 + 3 * 1.75 + 2 * 0.12),
        nrows=3,
        ncols=n,
        height_ratios=(1.0, 1.0, 1.3),
        sharex=True,
        top=top,
        left=0.9,
        wgap=0.85,
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        handles: dict[str, Any] = {}
        for col, (title, group) in enumerate(channels):
            ax_db, ax_deg, ax_z = grid[:, col]
            output = group[0].errors.output
            for ax in (ax_db, ax_deg):
                ax.axhline(0.0, color=GUIDE, linewidth=0.8, linestyle=(0, (5, 3)))
            for c in group:
                handles.setdefault(c.label, _panels(ax_db, ax_deg, ax_z, c.errors, c.color, thin=False, label=c.label))
            for t, le, color in after:
                if t == title:
                    handles.setdefault(_AFTER_LABEL, _panels(ax_db, ax_deg, ax_z, le, color, thin=True, label=None))
            ref = ax_z.axhline(1.0, color=GUIDE, linewidth=0.9, linestyle=(0, (5, 3)))
            handles.setdefault(_UNIT_LABEL, ref)
            # each FRF's failing lines: a bar per FRF near the top of the |z| panel, in its colour
            for k, c in enumerate(group):
                y = 0.93 - 0.045 * k
                for lo, hi in c.failing:
                    bar = ax_z.hlines(y, lo, hi, colors=c.color, linewidth=3.0, transform=ax_z.get_xaxis_transform())
                    handles.setdefault(_RUG_LABEL, bar)
            # the numbered bands: a bracket over the span at the top of the magnitude panel
            for num, band in bands:
                if band.outputs and output not in band.outputs:
                    continue
                bracket = ax_db.hlines(
                    1.0,
                    band.f_lo_hz,
                    band.f_hi_hz,
                    colors=DANGER,
                    linewidth=2.5,
                    transform=ax_db.get_xaxis_transform(),
                    clip_on=False,
                )
                handles.setdefault(_BAND_LABEL, bracket)
                ax_db.annotate(
                    str(num),
                    xy=(np.sqrt(band.f_lo_hz * band.f_hi_hz), 1.0),
                    xycoords=("data", "axes fraction"),
                    xytext=(0, 3),
                    textcoords="offset points",
                    ha="center",
                    va="bottom",
                    fontsize=9,
                    fontweight="bold",
                    color=DANGER,
                )
            plain_log(ax_z, "y")
            ymax = max(float(np.nanmax(np.maximum(c.errors.abs_z, 1e-3))) for c in group)
            ax_z.set_ylim(0.05, max(10.0, 2.5 * ymax))
            ax_db.set_title(title, loc="left", pad=14.0)
            if col == 0:
                ax_db.set_ylabel("data − model (dB)")
                ax_deg.set_ylabel("data − model (°)")
                ax_z.set_ylabel("|z| = |model − data| / σ")
            ax_deg.yaxis.set_major_locator(ticker.MaxNLocator(nbins=5, steps=[1, 1.5, 3, 4.5, 9, 10]))
            for ax in (ax_db, ax_deg, ax_z):
                hz_axis(ax, f_lo, f_hi)
            ax_z.set_xlabel("frequency (Hz)")
        order = [x for x in names if x in handles]
        legend_top(fig, grid[0, 0], handles=[handles[x] for x in order], labels=order)

    svg = render_svg(draw, key=key, label="model errors vs frequency: magnitude, phase, normalized", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def ladder_figure(
    key: str, steps: Sequence[tuple[str, float, str]], *, threshold: float | None, caption: str
) -> Figure:
    """χ² per line at each step of the model ladder (log scale) and the within-noise threshold.

    Parameters
    ----------
    steps : sequence of (label, chi2_per_line, color)
        In ladder order; the label names the model (or the effect added), the
        colour is the rung's (:func:`~drivefreq.report.palette.rung_color`).
    threshold : float, optional
        Largest χ² per line still called within noise.
    """
    x = np.arange(len(steps))
    y = np.array([c for _, c, _ in steps], float)
    few = len(steps) <= 3
    layout = Layout(kind="ladder", size_in=(9.0, 3.0 if few else 3.6), top=0.6, bottom=0.6 if few else 1.25)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax = grid[0, 0]
        ax.plot(x, y, color=GUIDE, linewidth=1.2, label="χ² per line")
        for xi, (_, yi, color) in zip(x, steps):
            ax.plot([xi], [yi], "o", color=color, markersize=7)
            ax.annotate(f"{yi:.3g}", xy=(xi, yi), xytext=(6, 4), textcoords="offset points", fontsize=9)
        if threshold is not None:
            ax.axhline(
                threshold,
                color=GUIDE,
                linestyle=(0, (5, 3)),
                linewidth=1.1,
                label=f"within noise below {threshold:.3g}",
            )
        plain_log(ax, "y")
        lo = min(float(np.nanmin(y)), threshold or np.inf)
        hi = max(float(np.nanmax(y)), threshold or 0.0)
        ax.set_ylim(lo / 1.6, hi * 1.6)
        ax.set_xticks(x)
        ax.set_xticklabels(
            [label for label, _, _ in steps], rotation=0 if few else 12, ha="center" if few else "right", fontsize=8.5
        )
        ax.xaxis.set_minor_locator(ticker.NullLocator())
        ax.set_xlim(-0.5, len(steps) - 0.5)
        ax.set_ylabel("χ² per line")
        ax.set_title("the model ladder: error at each rung (dots in the rung's colour)", loc="left")
        legend_top(fig, ax, ncols=2)

    svg = render_svg(draw, key=key, label="model ladder", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
