"""The report's figures: matplotlib drawings returned as inline SVG.

Every function takes result objects (FRFs, models, comparison results) and
returns a :class:`~drivefreq.report.content.Figure` with deterministic SVG
(:mod:`drivefreq.report._svg`). Conventions of all plots:

- frequency axes are logarithmic, in **Hz**, labelled with plain numbers
  (1, 2, 5, 10, 20, 50 …);
- magnitudes in dB of the SI value (``20 log10 |h|``, the unit is in the
  axis label);
- phase in degrees, unwrapped along frequency; a measurement is put on the
  same 360° branch as the model it is compared with (its phase is the
  model's plus the unwrapped difference), so noise at low coherence does not
  throw it a full turn away;
- legends sit outside the data area (above or below the panels);
- colours follow :mod:`drivefreq.report.palette` (one meaning each): every
  curve is a :class:`Curve` that carries its colour and dashes, chosen by
  the section that knows what the curve is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from markupsafe import Markup
from matplotlib import ticker

from .. import quantities
from ..frf import FRF
from ._plot import db, hz_axis, legend_rows, legend_top, limits_from_lines, phase_axis
from ._svg import Layout, render_svg
from .content import Figure
from .palette import BAND_PATCH

__all__ = ["Curve", "bode_figure", "measurement_phase_deg", "channel_label", "nice_quantity", "BAND_SIGMA"]

#: Half-width of the plotted confidence band in standard deviations (≈ 95 %
#: for a Gaussian error of each component).
BAND_SIGMA = 1.96


@dataclass(frozen=True, kw_only=True, eq=False)
class Curve:
    """One curve of a Bode plot: its legend label, its FRF, its colour and dashes.

    Attributes
    ----------
    label : str
        Legend entry (plain text).
    frf : FRF
        The response (a model's, or a measurement's with its ``std`` and ``coherence``).
    color : str
        ``#rrggbb`` (:mod:`drivefreq.report.palette`).
    dashes : tuple of float, optional
        On/off lengths in points; None for a solid line.
    """

    label: str
    frf: FRF
    color: str
    dashes: tuple[float, ...] | None = None


def nice_quantity(name: str) -> str:
    """``motor-velocity`` → ``motor velocity``."""
    return name.replace("-", " ")


def channel_label(frf: FRF) -> str:
    """``motor velocity / current``."""
    return f"{nice_quantity(frf.output)} / {nice_quantity(frf.input)}"


def _wrap_rad(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def measurement_phase_deg(frf: FRF, reference: FRF | None = None) -> np.ndarray:
    """Unwrapped phase of *frf* in degrees, on the branch of *reference*.

    Without a reference: ``frf.phase_deg`` (unwrapped from the first line,
    which lies in (-180, 180]). With one: the reference's unwrapped phase
    (interpolated in log frequency at the lines of *frf*) plus the unwrapped
    phase difference, so the two curves are never a spurious 360° apart.
    """
    if reference is None:
        return frf.phase_deg
    ref = np.interp(
        np.log(np.maximum(frf.f_hz, 1e-300)),
        np.log(np.maximum(reference.f_hz, 1e-300)),
        np.unwrap(np.angle(reference.h)),
    )
    delta = np.unwrap(_wrap_rad(np.angle(frf.h) - ref))
    return np.degrees(ref + delta)


def f_range(frfs: Sequence[FRF]) -> tuple[float, float]:
    """Lowest positive and highest frequency of several FRFs, Hz."""
    lo = min(float(x.f_hz[x.f_hz > 0][0]) for x in frfs)
    hi = max(float(x.f_hz[-1]) for x in frfs)
    return lo, hi


def bode_figure(
    key: str,
    *,
    models: Sequence[Curve] = (),
    measurements: Sequence[Curve] = (),
    caption: str,
    title: str | None = None,
) -> Figure:
    """Magnitude, phase and (when a measurement has it) coherence vs frequency.

    Parameters
    ----------
    key : str
        Figure key (unique in the report).
    models : sequence of Curve
        Model responses, drawn as lines (the first one is the phase reference
        for the measurements).
    measurements : sequence of Curve
        Measured FRFs, drawn thin with their confidence band (``±BAND_SIGMA``
        standard deviations of each component: ``σ/√2`` in magnitude and
        ``σ/(√2 |h|)`` rad in phase, where ``σ = frf.uncertainty()``) and,
        when present, their coherence in a third panel.
    caption : str
        Caption under the figure (plain text).
    title : str, optional
        Panel title; default the channel of the first curve.
    """
    curves = list(models) + list(measurements)
    if not curves:
        raise ValueError("bode_figure needs at least one model or measurement")
    first = curves[0].frf
    title = title or channel_label(first)
    unit = quantities.frf_unit(first.output, first.input)
    with_coh = any(m.frf.coherence is not None for m in measurements)
    reference = models[0].frf if models else None
    f_lo, f_hi = f_range([c.frf for c in curves])
    band_label = "shaded: 95 % confidence band"
    labels = [c.label for c in curves] + (
        [band_label] if any(m.frf.uncertainty() is not None for m in measurements) else []
    )
    top = 0.3 + 0.22 * legend_rows(len(labels), max(len(x) for x in labels))
    ratios = (3.0, 2.0, 1.1) if with_coh else (3.0, 2.0)
    height = (6.2 if with_coh else 5.0) + top - 0.35
    layout = Layout(kind="bode", size_in=(9.0, height), nrows=len(ratios), height_ratios=ratios, sharex=True, top=top)

    def draw(fig: Any, grid: np.ndarray) -> None:
        axes = grid[:, 0]
        ax_mag, ax_ph = axes[0], axes[1]
        for m in measurements:
            frf, color = m.frf, m.color
            mag = np.abs(frf.h)
            ph = measurement_phase_deg(frf, reference)
            std = frf.uncertainty()
            if std is not None:
                s = BAND_SIGMA * np.asarray(std) / np.sqrt(2.0)
                lo = np.where(mag - s > 0, mag - s, mag * 1e-3)
                ax_mag.fill_between(frf.f_hz, db(lo), db(mag + s), color=color, alpha=0.2, linewidth=0)
                with np.errstate(divide="ignore", invalid="ignore"):
                    dph = np.degrees(np.minimum(s / mag, np.pi))
                ax_ph.fill_between(frf.f_hz, ph - dph, ph + dph, color=color, alpha=0.2, linewidth=0)
            ax_mag.plot(frf.f_hz, db(mag), color=color, linewidth=1.0, label=m.label)
            ax_ph.plot(frf.f_hz, ph, color=color, linewidth=1.0)
            if with_coh and frf.coherence is not None:
                axes[2].plot(frf.f_hz, frf.coherence, color=color, linewidth=1.0)
        for m in models:
            style = "-" if m.dashes is None else (0, m.dashes)
            ax_mag.plot(m.frf.f_hz, m.frf.mag_db, color=m.color, linestyle=style, linewidth=1.6, label=m.label)
            ax_ph.plot(m.frf.f_hz, m.frf.phase_deg, color=m.color, linestyle=style, linewidth=1.6)
        limits_from_lines(ax_mag)
        limits_from_lines(ax_ph)
        ax_mag.set_ylabel(f"magnitude (dB re 1 {unit})")
        ax_mag.set_title(title, loc="left")
        ax_ph.set_ylabel("phase (°)")
        phase_axis(ax_ph)
        if with_coh:
            axes[2].set_ylabel("coherence γ²")
            axes[2].set_ylim(0.0, 1.05)
            axes[2].yaxis.set_major_locator(ticker.FixedLocator([0.0, 0.5, 1.0]))
        for ax in axes:
            hz_axis(ax, f_lo, f_hi)
        axes[-1].set_xlabel("frequency (Hz)")
        handles, names = ax_mag.get_legend_handles_labels()
        if band_label in labels:
            from matplotlib.patches import Patch

            handles.append(Patch(facecolor=BAND_PATCH, alpha=0.35, linewidth=0))
            names.append(band_label)
        legend_top(fig, ax_mag, handles=handles, labels=names)

    svg = render_svg(draw, key=key, label=f"Bode plot: {title}", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
