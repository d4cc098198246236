"""Figures of the structural modes (report section 6; paper Fig. 3, 6, 7).

- :func:`station_response_figure` — lateral displacement of stations along
  the forearm per base rotation (eq. 7), normalized to a DC gain of 1 as in
  the paper's Fig. 6, against frequency in Hz (the top axis shows the
  paper's normalized frequency ``ω/ω0``).
- :func:`mode_shape_figure` — the undamped sway and yaw mode shapes as the
  lateral displacement along the (rigid) forearm (Fig. 7).
- :func:`accelerance_figure` — the four-DOF model's wrist acceleration per
  wrist force (the impact-hammer test of Fig. 3), with its modes marked.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from markupsafe import Markup

from ..frf import FRF
from ._svg import render_svg
from .content import Figure
from .figures import _MODEL_COLORS, _db, _hz_axis, _limits_from_lines, _phase_axis

__all__ = ["station_response_figure", "mode_shape_figure", "accelerance_figure"]

_MODE_COLORS = {"rigid-body": "#5b6470", "torsional": "#1f5fa8", "sway": "#d1495b", "yaw": "#2e7d32"}


def _mark_modes(ax: Any, modes: Sequence[Any], *, label_axis: bool) -> None:
    """Dotted vertical lines at the modes' natural frequencies (named in the legend, not over the data)."""
    for m in modes:
        if m.f_hz is None:
            continue
        color = _MODE_COLORS.get(m.name, "#5b6470")
        ax.axvline(m.f_hz, color=color, linestyle=":", linewidth=1.3, zorder=1,
                   label=f"{m.name} mode {m.f_hz:.3g} Hz" if label_axis else None)


def _legend_below(fig: Any, ax: Any) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if labels:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 4), frameon=False)


def station_response_figure(key: str, stations: Sequence[tuple[str, FRF]], *, modes: Sequence[Any] = (),
                            reference_frequency_hz: float | None = None, caption: str) -> Figure:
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
    def draw(fig: Any) -> None:
        ax_mag, ax_ph = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
        for i, (label, frf) in enumerate(stations):
            h = frf.h / frf.h[0].real if frf.h[0].real != 0 else frf.h
            color = _MODEL_COLORS[i % len(_MODEL_COLORS)]
            ax_mag.plot(frf.f_hz, _db(np.abs(h)), color=color, label=label)
            ax_ph.plot(frf.f_hz, np.degrees(np.unwrap(np.angle(h))), color=color)
        _limits_from_lines(ax_mag)
        _limits_from_lines(ax_ph)
        _mark_modes(ax_mag, modes, label_axis=True)
        _mark_modes(ax_ph, modes, label_axis=False)
        ax_mag.set_ylabel("magnitude (dB, DC gain = 0 dB)")
        ax_mag.set_title("lateral displacement per base rotation, normalized", loc="left")
        ax_ph.set_ylabel("phase (°)")
        _phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            _hz_axis(ax)
        ax_ph.set_xlabel("frequency (Hz)")
        f = stations[0][1].f_hz
        ax_ph.set_xlim(float(f[0]), float(f[-1]))
        if reference_frequency_hz:
            f0 = float(reference_frequency_hz)
            top = ax_mag.secondary_xaxis("top", functions=(lambda x: x / f0, lambda x: x * f0))
            top.set_xlabel(f"normalized frequency ω/ω0 (ω0/2π = {f0:.3g} Hz)")
            _hz_axis_secondary(top)
        _legend_below(fig, ax_mag)

    svg = render_svg(draw, key=key, label="sway and yaw: station responses to base rotation", size_in=(9.0, 5.8))
    return Figure(key=key, caption=caption, svg=Markup(svg))


def _hz_axis_secondary(ax: Any) -> None:
    from matplotlib import ticker

    ax.xaxis.set_major_locator(ticker.LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda x, _pos: f"{x:g}"))
    ax.xaxis.set_minor_formatter(ticker.NullFormatter())


def mode_shape_figure(key: str, modes: Sequence[Any], *, stations: Sequence[tuple[str, float]],
                      span: tuple[float, float], caption: str) -> Figure:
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

    def draw(fig: Any) -> None:
        axes = fig.subplots(1, len(modes), sharey=True, squeeze=False)[0]
        for ax, m in zip(axes, modes):
            ratio, theta = m.shape
            disp = ratio + theta * y if theta else np.full_like(y, ratio)
            disp = disp / np.max(np.abs(disp))
            color = _MODE_COLORS.get(m.name, "#1f5fa8")
            ax.axhline(0.0, color="#5b6470", linewidth=0.9, linestyle=(0, (4, 3)))
            ax.plot(y, disp, color=color, linewidth=2.2)
            ax.fill_between(y, 0.0, disp, color=color, alpha=0.12, linewidth=0)
            for label, yb in stations:
                d = (ratio + theta * yb) / np.max(np.abs(ratio + theta * y)) if theta else disp[0]
                ax.plot([yb], [d], "o", color=color, markersize=5)
                ax.annotate(label, xy=(yb, d), xytext=(0, 8 if d >= 0 else -14), textcoords="offset points",
                            ha="center", fontsize=8.5)
            if theta and span[0] <= -ratio / theta <= span[1]:
                ax.annotate("node", xy=(-ratio / theta, 0.0), xytext=(0, 12), textcoords="offset points",
                            ha="center", fontsize=8.5, arrowprops={"arrowstyle": "-", "color": "#5b6470"})
            ax.set_title(f"{m.name}: {m.f_hz:.3g} Hz, ζ {m.zeta:.2g}   (x/(aθ) = {ratio:+.3g})", loc="left")
            ax.set_xlim(span[0] - 0.12, span[1] + 0.12)
            ax.set_ylim(-1.35, 1.35)
        axes[0].set_ylabel("lateral displacement (normalized)")
        fig.supxlabel("position along the forearm y/a (0 = elastic centre O, 1 = wrist)", fontsize=10)

    svg = render_svg(draw, key=key, label="sway and yaw mode shapes", size_in=(9.0, 3.6))
    return Figure(key=key, caption=caption, svg=Markup(svg))


def accelerance_figure(key: str, frf: FRF, *, modes: Sequence[Any] = (), caption: str,
                       title: str = "wrist acceleration per wrist force") -> Figure:
    """Magnitude and phase of one model FRF with its modes marked (paper Fig. 3)."""
    from .. import quantities

    unit = quantities.frf_unit(frf.output, frf.input)

    def draw(fig: Any) -> None:
        ax_mag, ax_ph = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
        ax_mag.plot(frf.f_hz, frf.mag_db, color=_MODEL_COLORS[0])
        ax_ph.plot(frf.f_hz, frf.phase_deg, color=_MODEL_COLORS[0])
        _limits_from_lines(ax_mag)
        _limits_from_lines(ax_ph)
        _mark_modes(ax_mag, modes, label_axis=True)
        _mark_modes(ax_ph, modes, label_axis=False)
        ax_mag.set_ylabel(f"magnitude (dB re 1 {unit})")
        ax_mag.set_title(title, loc="left")
        ax_ph.set_ylabel("phase (°)")
        _phase_axis(ax_ph)
        for ax in (ax_mag, ax_ph):
            _hz_axis(ax)
        ax_ph.set_xlabel("frequency (Hz)")
        ax_ph.set_xlim(float(frf.f_hz[0]), float(frf.f_hz[-1]))
        _legend_below(fig, ax_mag)

    svg = render_svg(draw, key=key, label=title, size_in=(9.0, 5.3))
    return Figure(key=key, caption=caption, svg=Markup(svg))
