"""Figures of the describing functions (report section 5; paper Fig. 9).

- :func:`df_family_figure` — ``G(jω; a)``: magnitude and phase vs frequency,
  one curve per input amplitude (percent of the current limit).
- :func:`thd_figure` — the output distortion of a sine-dwell map, where the
  describing-function hypothesis (one harmonic) holds and where it fails.
- :func:`sidf_figure` — the single-element describing functions ``N(A)``
  (limiter, friction, spring, ...) as small plots, with the random-input
  (Gaussian) describing function for comparison.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from markupsafe import Markup
from matplotlib import colormaps

from ._plot import db, hz_axis, legend_top, limits_from_lines, phase_axis, plain_log, ratio_unit
from ._svg import Layout, render_svg
from .content import Figure
from .palette import DANGER, FIT_DASHES, PRESET, RANDOM_INPUT, SINE_INPUT

__all__ = ["df_family_figure", "thd_figure", "sidf_figure", "amplitude_colors"]


def amplitude_colors(n: int) -> list[str]:
    """*n* colours from light to dark (viridis, trimmed so the lightest stays visible on white)."""
    cmap = colormaps["viridis"]
    pos = np.linspace(0.85, 0.05, n) if n > 1 else np.array([0.35])
    out = []
    for p in pos:
        r, g, b, _ = cmap(float(p))
        out.append(f"#{int(round(r * 255)):02x}{int(round(g * 255)):02x}{int(round(b * 255)):02x}")
    return out


def _amp_label(a: float) -> str:
    return f"a = {a:g} %"


def df_family_figure(
    key: str, dfmap: Any, *, caption: str, title: str | None = None, reference: tuple[str, Any] | None = None
) -> Figure:
    """``G(jω; a)`` for every amplitude of a describing-function map.

    Parameters
    ----------
    dfmap : DescribingFunctionMap
        ``amplitudes_pct``, ``f_hz``, ``g`` (amplitude × frequency), ``unit``,
        ``output``, ``input``; points where ``g == 0`` (drive stuck) are left out.
    reference : (label, FRF), optional
        A linear model response drawn dashed for comparison.
    """
    f = np.asarray(dfmap.f_hz, float)
    amps = np.asarray(dfmap.amplitudes_pct, float)
    colors = amplitude_colors(amps.size)
    title = title or f"{dfmap.output.replace('-', ' ')} / {dfmap.input.replace('-', ' ')}"
    n_labels = amps.size + (1 if reference else 0)
    top = 0.3 + 0.22 * ((n_labels + 5) // 6)

    layout = Layout(
        kind="df-family", size_in=(9.0, 5.0 + top - 0.35), nrows=2, height_ratios=(3.0, 2.0), sharex=True, top=top
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax_mag, ax_ph = grid[:, 0]
        for i, a in enumerate(amps):
            g = np.asarray(dfmap.g[i], complex)
            ok = np.abs(g) > 0
            mag = np.where(ok, np.abs(g), np.nan)
            ph = np.degrees(np.unwrap(np.angle(np.where(ok, g, 1.0))))
            ph = np.where(ok, ph, np.nan)
            ax_mag.plot(f, db(mag), color=colors[i], linewidth=1.4, marker="o", markersize=2.5, label=_amp_label(a))
            ax_ph.plot(f, ph, color=colors[i], linewidth=1.4, marker="o", markersize=2.5)
        if reference is not None:
            label, frf = reference
            ax_mag.plot(frf.f_hz, frf.mag_db, color=PRESET, linestyle=(0, FIT_DASHES), linewidth=1.4, label=label)
            ax_ph.plot(frf.f_hz, frf.phase_deg, color=PRESET, linestyle=(0, FIT_DASHES), linewidth=1.4)
        limits_from_lines(ax_mag)
        limits_from_lines(ax_ph)
        unit = ratio_unit(dfmap.unit)
        ax_mag.set_ylabel("|G| (dB)" if unit == "1" else f"|G| (dB re 1 {unit})")
        ax_mag.set_title(title, loc="left")
        ax_ph.set_ylabel("phase (°)")
        phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            hz_axis(ax, float(f[0]), float(f[-1]))
        ax_ph.set_xlabel("frequency (Hz)")
        legend_top(fig, ax_mag, ncols=6)

    svg = render_svg(draw, key=key, label=f"describing functions: {title}", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def thd_figure(key: str, dfmap: Any, *, caption: str, threshold_pct: float | None = None) -> Figure:
    """Distortion (percent) vs frequency for every amplitude of a simulated map.

    Parameters
    ----------
    dfmap : DescribingFunctionMap
        With ``thd`` (ratio; NaN where the output is zero).
    threshold_pct : float, optional
        A horizontal guide (e.g. the distortion above which the
        one-harmonic hypothesis is doubtful).
    """
    if dfmap.thd is None:
        raise ValueError("thd_figure needs a map with thd (method='simulate')")
    f = np.asarray(dfmap.f_hz, float)
    amps = np.asarray(dfmap.amplitudes_pct, float)
    colors = amplitude_colors(amps.size)
    top = 0.3 + 0.22 * ((amps.size + 5) // 6)

    layout = Layout(kind="df-distortion", size_in=(9.0, 3.4 + top - 0.35), top=top)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax = grid[0, 0]
        floor = 1e-3
        for i, a in enumerate(amps):
            thd = 100.0 * np.asarray(dfmap.thd[i], float)
            ax.plot(
                f,
                np.where(np.isfinite(thd), np.maximum(thd, floor), np.nan),
                color=colors[i],
                linewidth=1.4,
                marker="o",
                markersize=2.5,
                label=_amp_label(a),
            )
        plain_log(ax, "y")
        if threshold_pct is not None:
            ax.axhline(threshold_pct, color=DANGER, linestyle=(0, (4, 3)), linewidth=1.0)
        ax.set_ylabel("distortion of the output (%)")
        ax.set_title("harmonic distortion: where one harmonic is not the whole story", loc="left")
        hz_axis(ax, float(f[0]), float(f[-1]))
        ax.set_xlabel("frequency (Hz)")
        legend_top(fig, ax, ncols=6)

    svg = render_svg(draw, key=key, label="describing-function distortion", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def sidf_figure(key: str, panels: Sequence[tuple[str, Any, np.ndarray]], *, caption: str) -> Figure:
    """Small plots of single-element describing functions.

    Parameters
    ----------
    panels : sequence of (title, element, amplitudes)
        Each element has ``sidf(A)`` (complex ``N``), optionally ``ridf(σ)``,
        and ``input_unit``/``output_unit``; *amplitudes* (> 0, in the input
        unit) is the x axis (logarithmic).
    """
    n = len(panels)

    layout = Layout(kind="df-elements", size_in=(9.0, 3.0), ncols=n, top=0.55, bottom=0.62, left=0.8, wgap=0.85)

    def draw(fig: Any, grid: np.ndarray) -> None:
        axes = grid[0]
        for ax, (title, element, amps) in zip(axes, panels):
            amps = np.asarray(amps, float)
            nval = np.abs(np.asarray(element.sidf(amps), complex))
            ax.plot(amps, nval, color=SINE_INPUT, linewidth=1.8, label="sinusoidal input N(A)")
            if hasattr(element, "ridf"):
                rval = np.abs(np.asarray(element.ridf(amps), complex))
                ax.plot(
                    amps,
                    rval,
                    color=RANDOM_INPUT,
                    linewidth=1.4,
                    linestyle=(0, FIT_DASHES),
                    label="random input, A = RMS",
                )
            plain_log(ax, "x")
            ax.set_xlim(float(amps[0]), float(amps[-1]))
            limits_from_lines(ax, margin=0.08)
            ax.set_title(title, loc="left", fontsize=9.5)
            unit_in = getattr(element, "input_unit", "")
            unit_out = getattr(element, "output_unit", "")
            ax.set_xlabel(f"amplitude A ({unit_in})" if unit_in else "amplitude A")
            ratio = ratio_unit(f"{unit_out}/{unit_in}") if unit_out else ""
            if "/" in unit_in and ratio != "1":
                ratio = f"{unit_out}/({unit_in})"
            ax.set_ylabel(f"|N| ({ratio})" if ratio else "|N|")
        legend_top(fig, axes[0], ncols=2)

    svg = render_svg(draw, key=key, label="element describing functions", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
