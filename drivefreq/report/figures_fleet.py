"""Figures of the fleet report: each axis type's torsional frequency and damping over the fleet.

:func:`fleet_mode_figure` draws, for one axis type, the latest torsional
mode of every axis (:class:`drivefreq.fleet.FleetPoint`): frequency against
damping ratio as a scatter, and the frequencies as a histogram, with the
flagged axes marked (red, and labelled by robot when there are few).
Nothing is computed but the histogram's bins.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from markupsafe import Markup

from ._plot import legend_top
from ._svg import Layout, render_svg
from .content import Figure
from .palette import DANGER, rung_color

__all__ = ["fleet_mode_figure"]

#: Each axis's fitted torsional mode: a fitted model's colour; flagged axes: the colour of what fails (palette).
_HEALTHY = rung_color(0)
_FLAGGED = DANGER
#: Flagged axes labelled by name on the scatter, at most (more would cover the points).
_MAX_LABELS = 12


def fleet_mode_figure(key: str, axis: str, points: Sequence[Any], *, caption: str) -> Figure:
    """Scatter (f, ζ) and histogram of f of one axis type's torsional modes, flagged axes marked.

    Parameters
    ----------
    key : str
        The figure's key in the report.
    axis : str
        The axis type (its name), for the titles.
    points : sequence of FleetPoint
        The axes of this type (``torsional_f_hz``, ``torsional_zeta``, ``flagged``, ``robot``).
    caption : str
    """
    f = np.array([p.torsional_f_hz for p in points], float)
    z = np.array([p.torsional_zeta for p in points], float)
    flagged = np.array([p.flagged for p in points], bool)

    layout = Layout(kind="fleet-modes", size_in=(9.0, 3.4), ncols=2, top=0.6, bottom=0.6, wgap=0.9)

    def draw(fig: Any, grid: np.ndarray) -> None:
        ax_s, ax_h = grid[0]
        ax_s.scatter(
            f[~flagged],
            z[~flagged],
            s=14,
            color=_HEALTHY,
            alpha=0.75,
            linewidths=0,
            label=f"not flagged ({int((~flagged).sum())})",
        )
        if flagged.any():
            ax_s.scatter(
                f[flagged],
                z[flagged],
                s=34,
                color=_FLAGGED,
                marker="D",
                linewidths=0,
                label=f"flagged ({int(flagged.sum())})",
            )
            if flagged.sum() <= _MAX_LABELS:
                for p in (p for p in points if p.flagged):
                    ax_s.annotate(
                        p.robot,
                        xy=(p.torsional_f_hz, p.torsional_zeta),
                        xytext=(4, 3),
                        textcoords="offset points",
                        fontsize=7.5,
                        color=_FLAGGED,
                    )
        ax_s.set_xlabel("torsional frequency (Hz)")
        ax_s.set_ylabel("torsional damping ratio ζ")
        ax_s.set_title(f"{axis}: latest torsional mode of each axis", loc="left")
        bins = np.histogram_bin_edges(f, bins=min(30, max(5, int(np.sqrt(f.size)) + 1)))
        ax_h.hist(
            [f[~flagged], f[flagged]],
            bins=bins,
            stacked=True,
            color=[_HEALTHY, _FLAGGED],
            label=["not flagged", "flagged"],
        )
        ax_h.set_xlabel("torsional frequency (Hz)")
        ax_h.set_ylabel("axes")
        ax_h.set_title(f"{axis}: frequencies over the fleet", loc="left")
        legend_top(fig, ax_s, ncols=2)

    svg = render_svg(draw, key=key, label=f"{axis}: torsional frequency and damping over the fleet", layout=layout)
    return Figure(key=key, caption=caption, svg=Markup(svg))
