"""Figures of the structural modes (report section 6; paper Fig. 3, 6, 7).

- :func:`station_response_figure` — lateral displacement of stations along
  the forearm per base rotation (eq. 7), normalized to a DC gain of 1 as in
  the paper's Fig. 6, against frequency in Hz (the top axis shows the
  paper's normalized frequency ``ω/ω0``).
- :func:`mode_shape_figure` — the undamped sway and yaw mode shapes as the
  lateral displacement along the (rigid) forearm (Fig. 7).
- :func:`accelerance_figure` — one model FRF with its modes marked, e.g. the
  four-DOF model's wrist acceleration per wrist force (the impact-hammer
  test of Fig. 3).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from markupsafe import Markup
from matplotlib import ticker

from .. import quantities
from ..frf import FRF
from ._plot import db, hz_axis, legend_bottom, limits_from_lines, mark_modes, phase_axis
from ._svg import Layout, render_svg
from .content import Figure
from .palette import FIT_DASHES, GUIDE, MODES, PRESET, PRESET_ALT

__all__ = ["station_response_figure", "mode_shape_figure", "accelerance_figure"]


def station_response_figure(
    key: str,
    stations: Sequence[tuple[str, FRF]],
    *,
    modes: Sequence[Any] = (),
    reference_frequency_hz: float | None = None,
    caption: str,
) -> Figure:
    """Station displacement per base rotation, each normalized to DC gain 1 (paper Fig. 6).

    Parameters
    ----------
    stations : sequence of (label, FRF)
        Responses ``X_i/θ_b`` of the stations (from
        ``SwayYaw*.station_response``); each is divided by its value at the
        lowest line (the DC gain ``ȳ_i`` of eq. 7 when that line is low enough).
    modes : sequence of Mode
        Marked with vertical lines.
    reference_frequency_hz : float, optional
        ``ω0/2π``; adds a top axis in the paper's normalized frequency ``ω/ω0``.
    """
    f = stations[0][1].f_hz
    f_lo, f_hi = float(f[0]), float(f[-1])

    layout = Layout(
        kind="stations", size_in=(9.0, 6.0), nrows=2, height_ratios=(3.0, 2.0), sharex=True, top=0.7, bottom=0.95
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax_mag, ax_ph = grid[:, 0]
        for i, (label, frf) in enumerate(stations):
            h = frf.h / frf.h[0].real if frf.h[0].real != 0 else frf.h
            # stations of one preset model: black, then grey dashed (palette)
            color, style = (PRESET, "-") if i == 0 else (PRESET_ALT, (0, FIT_DASHES))
            ax_mag.plot(frf.f_hz, db(np.abs(h)), color=color, linestyle=style, label=label)
            ax_ph.plot(frf.f_hz, np.degrees(np.unwrap(np.angle(h))), color=color, linestyle=style)
        limits_from_lines(ax_mag)
        limits_from_lines(ax_ph)
        mark_modes(ax_mag, modes, label=True)
        mark_modes(ax_ph, modes, label=False)
        ax_mag.set_ylabel("magnitude (dB, DC gain = 0 dB)")
        ax_ph.set_ylabel("phase (°)")
        phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            hz_axis(ax, f_lo, f_hi)
        ax_ph.set_xlabel("frequency (Hz)")
        if reference_frequency_hz:
            f0 = float(reference_frequency_hz)
            top = ax_mag.secondary_xaxis("top", functions=(lambda x: x / f0, lambda x: x * f0))
            top.xaxis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
            top.xaxis.set_major_formatter(ticker.FuncFormatter(lambda x, _pos: f"{x:g}"))
            top.xaxis.set_minor_locator(ticker.NullLocator())
            top.set_xlabel(f"normalized frequency ω/ω0  (ω0/2π = {f0:.3g} Hz)")
        legend_bottom(fig, ax_mag)

    svg = render_svg(draw, key=key, label="sway and yaw: station responses to base rotation", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def mode_shape_figure(
    key: str, modes: Sequence[Any], *, stations: Sequence[tuple[str, float]], span: tuple[float, float], caption: str
) -> Figure:
    """Undamped mode shapes as lateral displacement along the rigid forearm (paper Fig. 7).

    Parameters
    ----------
    modes : sequence of Mode
        Modes of a sway/yaw model; ``shape = (x̄/θ, 1)`` (x̄ = x/a) as given by
        :meth:`SwayYaw.modes`, so the lateral displacement at ``ȳ = y/a`` is
        ``X̄(ȳ) = x̄/θ + ȳ`` (per unit yaw), drawn normalized to ``max |X̄| = 1``
        over *span*.
    stations : sequence of (label, ȳ)
        Points to mark along the forearm (O, centre of mass, wrist, ...).
    span : (float, float)
        ``ȳ`` range of the forearm drawn.
    """
    y = np.linspace(span[0], span[1], 200)

    layout = Layout(
        kind="mode-shapes", size_in=(9.0, 3.6), ncols=len(modes), sharey=True, top=0.35, bottom=0.62, wgap=0.35
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        axes = grid[0]
        for ax, m in zip(axes, modes):
            ratio, theta = m.shape
            raw = ratio + theta * y
            scale = float(np.max(np.abs(raw)))
            disp = raw / scale
            color = MODES.get(m.name, MODES["rigid-body"])
            ax.axhline(0.0, color=GUIDE, linewidth=0.9, linestyle=(0, (4, 3)))
            ax.plot(y, disp, color=color, linewidth=2.2)
            ax.fill_between(y, 0.0, disp, color=color, alpha=0.12, linewidth=0)
            for label, yb in stations:
                d = (ratio + theta * yb) / scale
                ax.plot([yb], [d], "o", color=color, markersize=5)
                ax.annotate(
                    label,
                    xy=(yb, d),
                    xytext=(0, 8 if d >= 0 else -14),
                    textcoords="offset points",
                    ha="center",
                    fontsize=8.5,
                )
            if theta and span[0] <= -ratio / theta <= span[1]:
                ax.annotate(
                    "node",
                    xy=(-ratio / theta, 0.0),
                    xytext=(0, 12),
                    textcoords="offset points",
                    ha="center",
                    fontsize=8.5,
                    arrowprops={"arrowstyle": "-", "color": GUIDE},
                )
            ax.set_title(f"{m.name}: {m.f_hz:.3g} Hz, ζ {m.zeta:.2g}   (x/(aθ) = {ratio:+.3g})", loc="left")
            ax.set_xlim(span[0] - 0.12, span[1] + 0.12)
            ax.set_ylim(-1.35, 1.35)
        axes[0].set_ylabel("lateral displacement (normalized)")
        fig.supxlabel("position along the forearm y/a (0 = elastic centre O, 1 = wrist)", fontsize=10, y=0.02)

    svg = render_svg(draw, key=key, label="sway and yaw mode shapes", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))


def accelerance_figure(
    key: str, frf: FRF, *, modes: Sequence[Any] = (), caption: str, title: str = "wrist acceleration per wrist force"
) -> Figure:
    """Magnitude and phase of one model FRF with its modes marked (paper Fig. 3)."""
    unit = quantities.frf_unit(frf.output, frf.input)
    f_lo, f_hi = float(frf.f_hz[0]), float(frf.f_hz[-1])

    layout = Layout(
        kind="accelerance", size_in=(9.0, 5.4), nrows=2, height_ratios=(3.0, 2.0), sharex=True, top=0.35, bottom=0.95
    )

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax_mag, ax_ph = grid[:, 0]
        ax_mag.plot(frf.f_hz, frf.mag_db, color=PRESET, label="four-DOF model")
        ax_ph.plot(frf.f_hz, frf.phase_deg, color=PRESET)
        limits_from_lines(ax_mag)
        limits_from_lines(ax_ph)
        mark_modes(ax_mag, modes, label=True)
        mark_modes(ax_ph, modes, label=False)
        ax_mag.set_ylabel(f"magnitude (dB re 1 {unit})")
        ax_mag.set_title(title, loc="left")
        ax_ph.set_ylabel("phase (°)")
        phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            hz_axis(ax, f_lo, f_hi)
        ax_ph.set_xlabel("frequency (Hz)")
        legend_bottom(fig, ax_mag)

    svg = render_svg(draw, key=key, label=title, layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
