"""Figures of the loop-design section: open-loop Bode with margins, Nichols chart, |S| and |T|.

Every function takes ``(label, LoopAnalysis)`` pairs
(:func:`drivefreq.design.analyze_loop`) and draws what the analysis found;
nothing is recomputed but the positions of the marks (the unwrapped phase of
``L`` at a crossing, interpolated in ``ln f`` between the curve's points).

- :func:`open_loop_figure` — ``|L|`` in dB and its phase in degrees; the gain
  margin as a bar from ``|L|`` up to 0 dB at the phase crossover, the phase
  margin as a bar from the -180° line up to the phase at the gain crossover;
  the numbers (:func:`margins_text`) in the legend and the SVG's ``aria-label``.
- :func:`nichols_figure` — ``|L|`` (dB) against its phase: the critical
  point (-180°, 0 dB), the margins as bars to it, and the contour of
  ``|S| = 6 dB`` (``Ms = 2``, a common robustness guide — chosen here).
- :func:`sensitivity_figure` — ``|S|`` and ``|T|`` in dB with the peak Ms
  and the -3 dB bandwidth marked (numbers in the legend).

The frequency axis spans from a decade below the lowest to 2.2 times the
highest marked frequency (inside the analysed band).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from markupsafe import Markup
from matplotlib import ticker

from ._plot import db, hz_axis, legend_rows, legend_top, limits_from_lines, phase_axis
from ._svg import Layout, render_svg
from .content import Figure
from .palette import DANGER, GUIDE, loop_color

__all__ = [
    "open_loop_figure",
    "nichols_figure",
    "sensitivity_figure",
    "margins_text",
    "sensitivity_text",
    "GUIDE_MS_DB",
]

#: The |S| contour drawn on the Nichols chart, dB (Ms = 2).
GUIDE_MS_DB = 6.0
_CRITICAL_COLOR = DANGER


def _marked(a: Any) -> list[float]:
    return [x for x in (a.crossover_hz, a.gain_margin_hz, a.ms_hz, a.bandwidth_hz) if math.isfinite(x)]


def _band(loops: Sequence[tuple[str, Any]]) -> tuple[float, float]:
    marks = [x for _, a in loops for x in _marked(a)]
    f_lo = max(min(float(a.f_hz[0]) for _, a in loops), 0.1 * min(marks)) if marks else float(loops[0][1].f_hz[0])
    f_hi = min(max(float(a.f_hz[-1]) for _, a in loops), 2.2 * max(marks)) if marks else float(loops[0][1].f_hz[-1])
    return f_lo, f_hi


def _window(a: Any, f_lo: float, f_hi: float) -> np.ndarray:
    return (a.f_hz >= f_lo) & (a.f_hz <= f_hi)


def _phase_at(a: Any, f_hz: float) -> float:
    return float(np.interp(math.log(f_hz), np.log(a.f_hz), a.open_loop_phase_deg))


def _color(i: int) -> str:
    return loop_color(i)


def _num(x: float, digits: int) -> str:
    return f"{x:.{digits}g}".replace("-", "−")


def margins_text(a: Any) -> str:
    """``GM 2.38 dB at 11.1 Hz, PM 16.6° at 10.1 Hz`` (∞ for a margin without a crossing)."""
    gm = (
        f"GM {_num(a.gain_margin_db, 3)} dB at {_num(a.gain_margin_hz, 3)} Hz"
        if math.isfinite(a.gain_margin_db)
        else "GM ∞"
    )
    pm = (
        f"PM {_num(a.phase_margin_deg, 3)}° at {_num(a.crossover_hz, 3)} Hz"
        if math.isfinite(a.phase_margin_deg)
        else "PM ∞"
    )
    return f"{gm}, {pm}"


def _top(labels: Sequence[str], ncols: int = 2) -> float:
    """Top margin in inches for a legend of *labels* (see :func:`~drivefreq.report._plot.legend_rows`)."""
    return 0.3 + 0.22 * legend_rows(len(labels), max(len(x) for x in labels), ncols=ncols)


def _by_length(bars: list[tuple[float, Any]]) -> list[tuple[float, Any]]:
    """Longest bar first, so that shorter ones drawn later stay visible on top of it."""
    return sorted(bars, key=lambda b: -abs(b[0]))


def open_loop_figure(key: str, loops: Sequence[tuple[str, Any]], *, caption: str) -> Figure:
    """Open-loop Bode plot of each loop with its worst gain and phase margins marked as bars."""
    f_lo, f_hi = _band(loops)
    labels = [f"{label}: {margins_text(a)}" for label, a in loops]
    top = _top(labels)

    layout = Layout(
        kind="open-loop",
        size_in=(9.0, 5.9 + top),
        nrows=2,
        height_ratios=(1.0, 1.0),
        sharex=True,
        top=top,
        bottom=0.55,
        hgap=0.15,
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax_mag, ax_ph = grid[:, 0]
        for i, (_, a) in enumerate(loops):
            w = _window(a, f_lo, f_hi)
            ax_mag.plot(a.f_hz[w], db(np.abs(a.open_loop[w])), color=_color(i), label=labels[i])
            ax_ph.plot(a.f_hz[w], a.open_loop_phase_deg[w], color=_color(i))
        limits_from_lines(ax_mag)
        limits_from_lines(ax_ph)
        levels = set()
        gm_bars, pm_bars = [], []
        for i, (_, a) in enumerate(loops):
            if math.isfinite(a.gain_margin_db):
                phase = _phase_at(a, a.gain_margin_hz)
                levels.add(round((phase + 180.0) / 360.0) * 360.0 - 180.0)
                gm_bars.append((a.gain_margin_db, (i, a.gain_margin_hz, phase)))
            if math.isfinite(a.phase_margin_deg):
                phase = _phase_at(a, a.crossover_hz)
                levels.add(phase - a.phase_margin_deg)
                pm_bars.append((a.phase_margin_deg, (i, a.crossover_hz, phase)))
        for gm, (i, f, phase) in _by_length(gm_bars):
            ax_mag.plot([f, f], [-gm, 0.0], color=_color(i), linewidth=3.0, solid_capstyle="butt")
            ax_ph.plot([f], [phase], "o", color=_color(i), markersize=4.5)
        for pm, (i, f, phase) in _by_length(pm_bars):
            ax_ph.plot([f, f], [phase - pm, phase], color=_color(i), linewidth=3.0, solid_capstyle="butt")
            ax_mag.plot([f], [0.0], "o", color=_color(i), markersize=4.5)
        ax_mag.axhline(0.0, color=_CRITICAL_COLOR, linewidth=0.9, linestyle=(0, (4, 3)), zorder=1)
        for level in sorted(levels):
            ax_ph.axhline(level, color=_CRITICAL_COLOR, linewidth=0.9, linestyle=(0, (4, 3)), zorder=1)
        ax_mag.set_ylabel("|L| (dB)")
        ax_mag.set_title("open loop L = C·P; bars: gain margin (top), phase margin (bottom)", loc="left")
        ax_ph.set_ylabel("∠L (°)")
        phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            hz_axis(ax, f_lo, f_hi)
        ax_ph.set_xlabel("frequency (Hz)")
        legend_top(fig, ax_mag, ncols=2)

    svg = render_svg(
        draw, key=key, label="open-loop Bode plot with gain and phase margins: " + "; ".join(labels), layout=layout
    )
    return Figure(key=key, caption=caption, svg=Markup(svg))


def nichols_figure(key: str, loops: Sequence[tuple[str, Any]], *, caption: str) -> Figure:
    """Nichols chart (|L| in dB against its phase) with the critical point and the margins as bars to it."""
    f_lo, f_hi = _band(loops)
    labels = [f"{label}: {margins_text(a)}" for label, a in loops]
    guide_label = f"|S| = {GUIDE_MS_DB:g} dB"
    top = _top(labels + [guide_label])

    layout = Layout(kind="nichols", size_in=(9.0, 4.9 + top), top=top, bottom=0.6)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax = grid[0, 0]
        for i, (_, a) in enumerate(loops):
            w = _window(a, f_lo, f_hi)
            ax.plot(a.open_loop_phase_deg[w], db(np.abs(a.open_loop[w])), color=_color(i), label=labels[i])
        limits_from_lines(ax)
        x_lo, x_hi = ax.get_xlim()
        y_lo, y_hi = ax.get_ylim()
        ax.set_ylim(max(y_lo, -60.0), min(max(y_hi, 10.0), 60.0))
        # the contour |1 + L| = 1/Ms around each critical point: L = -1 + r e^{jθ}, r < 1, so ∠(-L) stays
        # within ±90° and ∠L = ∠(-L) - 180° is continuous around -180°
        circle = -1.0 + 10.0 ** (-GUIDE_MS_DB / 20.0) * np.exp(1j * np.linspace(0.0, 2 * np.pi, 721))
        circle_phase = np.degrees(np.angle(-circle)) - 180.0
        label: str | None = guide_label
        for k in range(math.floor((x_lo - 90.0) / 360.0), math.ceil((x_hi + 270.0) / 360.0)):
            centre = -180.0 + 360.0 * k
            if x_lo - 60.0 <= centre <= x_hi + 60.0:
                ax.plot([centre], [0.0], "+", color=_CRITICAL_COLOR, markersize=11, markeredgewidth=1.6)
                ax.plot(
                    circle_phase + 360.0 * k,
                    db(np.abs(circle)),
                    color=_CRITICAL_COLOR,
                    linewidth=0.8,
                    linestyle=":",
                    label=label,
                )
                label = None
        gm_bars = [
            (a.gain_margin_db, (i, _phase_at(a, a.gain_margin_hz)))
            for i, (_, a) in enumerate(loops)
            if math.isfinite(a.gain_margin_db)
        ]
        pm_bars = [
            (a.phase_margin_deg, (i, _phase_at(a, a.crossover_hz)))
            for i, (_, a) in enumerate(loops)
            if math.isfinite(a.phase_margin_deg)
        ]
        for gm, (i, phase) in _by_length(gm_bars):
            ax.plot([phase, phase], [-gm, 0.0], color=_color(i), linewidth=3.0, solid_capstyle="butt")
        for pm, (i, phase) in _by_length(pm_bars):
            ax.plot([phase - pm, phase], [0.0, 0.0], color=_color(i), linewidth=3.0, solid_capstyle="butt")
        ax.set_xlim(x_lo, x_hi)
        ax.xaxis.set_major_locator(ticker.MaxNLocator(nbins=8, steps=[1, 1.5, 3, 4.5, 9, 10]))
        ax.set_title(
            "Nichols chart; +: critical point; bars: gain margin (vertical), phase margin (along 0 dB)", loc="left"
        )
        ax.set_xlabel("∠L (°)")
        ax.set_ylabel("|L| (dB)")
        legend_top(fig, ax, ncols=2)

    svg = render_svg(draw, key=key, label="Nichols chart of the open loop: " + "; ".join(labels), layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def sensitivity_text(a: Any) -> tuple[str, str]:
    """``(Ms 15.2 dB at 10.6 Hz, bandwidth 13.1 Hz)``."""
    bw = f"bandwidth {_num(a.bandwidth_hz, 3)} Hz" if math.isfinite(a.bandwidth_hz) else "no −3 dB bandwidth"
    return f"Ms {_num(a.ms_db, 3)} dB at {_num(a.ms_hz, 3)} Hz", bw


def sensitivity_figure(key: str, loops: Sequence[tuple[str, Any]], *, caption: str) -> Figure:
    """|S| (solid) and |T| (dashed) in dB with Ms (dot) and the -3 dB bandwidth (square) marked."""
    f_lo, f_hi = _band(loops)
    texts = [sensitivity_text(a) for _, a in loops]
    labels = [x for (label, _), (ms, bw) in zip(loops, texts) for x in (f"|S|, {label}: {ms}", f"|T|, {label}: {bw}")]
    top = _top(labels)

    layout = Layout(kind="sensitivity", size_in=(9.0, 4.5 + top), top=top, bottom=0.6)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax = grid[0, 0]
        for i, (_, a) in enumerate(loops):
            w = _window(a, f_lo, f_hi)
            ax.plot(a.f_hz[w], db(np.abs(a.sensitivity[w])), color=_color(i), label=labels[2 * i])
            ax.plot(a.f_hz[w], db(np.abs(a.complementary[w])), color=_color(i), linestyle="--", label=labels[2 * i + 1])
        limits_from_lines(ax)
        y_lo, y_hi = ax.get_ylim()
        ax.set_ylim(max(y_lo, -40.0), y_hi)
        ax.axhline(-3.0, color=GUIDE, linewidth=0.8, linestyle=":", zorder=1)
        for i, (_, a) in enumerate(loops):
            ax.plot([a.ms_hz], [a.ms_db], "o", color=_color(i), markersize=5.5)
            if math.isfinite(a.bandwidth_hz):
                ax.plot([a.bandwidth_hz], [-3.0], "s", color=_color(i), markersize=5.5)
        ax.set_title(
            "sensitivity |S| (solid), complementary |T| (dashed); dot: Ms, square: −3 dB bandwidth", loc="left"
        )
        ax.set_ylabel("magnitude (dB)")
        hz_axis(ax, f_lo, f_hi)
        ax.set_xlabel("frequency (Hz)")
        legend_top(fig, ax, ncols=2)

    svg = render_svg(
        draw, key=key, label="sensitivity and complementary sensitivity: " + "; ".join(labels), layout=layout
    )
    return Figure(key=key, caption=caption, svg=Markup(svg))
