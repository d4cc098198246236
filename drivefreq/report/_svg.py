"""Deterministic inline SVG from matplotlib figures, one reused figure per layout (private).

Every figure of a report goes through :func:`render_svg`:

- the figure is a bare :class:`matplotlib.figure.Figure` (no pyplot, no
  global state), drawn and saved inside one ``rc_context`` that fixes the
  style and ``svg.hashsalt`` (matplotlib otherwise salts clip-path ids with
  random numbers);
- one figure is made per kind of :class:`Layout` (the drawing function's
  kind and its axes grid) and process, and reused: before each drawing it
  is given the layout's size and margins, and only what the drawing adds —
  lines, collections, patches, texts, child axes, legends — is removed
  (:func:`_clear`); the axes, spines, tick objects and grid lines stay.
  Creating the axes and their ticks is a third of the cost of a figure, and
  a reused figure gives the same SVG as a new one
  (``tests/report/test_figures.py`` draws every figure function both ways);
- glyphs are written as paths (``svg.fonttype = "path"``), so the figure
  looks the same in every browser and printer, whatever fonts are installed;
- the XML declaration, DOCTYPE, ``<metadata>`` (creator and date) and all
  comments (matplotlib writes every text label as a comment) are removed;
- every ``id`` is prefixed with the figure's key, so several SVGs in one HTML
  document never share an id; ``xlink:href`` becomes the SVG 2 ``href`` and
  the namespace declarations go (the HTML parser does not need them), which
  leaves no URL in the output.

The same figure function with the same data therefore gives byte-identical
SVG text.
"""

from __future__ import annotations

import functools
import html
import io
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.rcsetup import cycler

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

from ._plot import grid_geometry

__all__: list[str] = []

#: Style of every report figure. Sizes in points; the figures are drawn at
#: 96 dpi-equivalent widths of 6.5–10 in and scaled by the browser.
RC: dict[RcKeyType, Any] = {
    "svg.hashsalt": "drivefreq",
    "svg.fonttype": "path",
    "svg.image_inline": True,
    "font.family": "DejaVu Sans",
    "font.size": 10.0,
    "axes.titlesize": 10.5,
    "axes.labelsize": 10.0,
    "xtick.labelsize": 9.0,
    "ytick.labelsize": 9.0,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.85,
    "legend.edgecolor": "#c8ced6",
    "axes.grid": True,
    "axes.grid.which": "major",
    "grid.color": "#dfe3e8",
    "grid.linewidth": 0.6,
    "axes.edgecolor": "#5b6470",
    "axes.linewidth": 0.8,
    "axes.prop_cycle": cycler(
        color=["#1f5fa8", "#d1495b", "#2e7d32", "#e08e0b", "#6a4c93", "#00798c", "#8c564b", "#5b6470"]
    ),
    "lines.linewidth": 1.4,
    "figure.dpi": 100.0,
    "savefig.dpi": 100.0,
    "path.simplify": True,
    "path.simplify_threshold": 0.2,
    # titles sit at the top of their axes: matplotlib's automatic placement only moves a title above x tick
    # labels at the top or a y offset text, which these figures never have (no offsets: tick labels are plain
    # numbers), and costs a layout pass of the y axis per titled axes
    "axes.titley": 1.0,
    "axes.formatter.useoffset": False,
    # the default colours of new artists spelt out (the first colour of the cycle): matplotlib resolves its
    # default "C0" through the colour cycle every time an artist is made (spines, legend handles, grids)
    "lines.color": "#1f5fa8",
    "patch.facecolor": "#1f5fa8",
}
if "svg.id" in matplotlib.rcParams:  # matplotlib >= 3.8: the root element's id
    RC["svg.id"] = None


@dataclass(frozen=True, kw_only=True)
class Layout:
    """The figure a drawing is made on: the drawing function's *kind*, the axes grid, the size and margins.

    Sizes in inches; the grid parameters are those of
    :func:`drivefreq.report._plot.grid` (margins and gaps in inches). Two
    drawings of the same kind and grid (:attr:`grid_key`) share one figure,
    resized and its margins set for each; the kind keeps figures of
    different drawing functions apart, so that a figure is only ever drawn
    on by the function that set its axes up (its scales, locators and tick
    label styles).
    """

    kind: str
    size_in: tuple[float, float]
    nrows: int = 1
    ncols: int = 1
    height_ratios: tuple[float, ...] | None = None
    width_ratios: tuple[float, ...] | None = None
    left: float = 0.95
    right: float = 0.25
    top: float = 0.35
    bottom: float = 0.55
    hgap: float = 0.12
    wgap: float = 0.75
    sharex: bool | str = False
    sharey: bool | str = False

    @property
    def grid_key(self) -> tuple[Any, ...]:
        """What the axes of a figure are made of: kind, rows, columns, ratios, sharing (not size or margins)."""
        return (self.kind, self.nrows, self.ncols, self.height_ratios, self.width_ratios, self.sharex, self.sharey)

    @property
    def geometry(self) -> dict[str, float]:
        """The gridspec's margins and gaps as figure fractions (:func:`drivefreq.report._plot.grid_geometry`)."""
        return grid_geometry(
            self.size_in,
            self.nrows,
            self.ncols,
            left=self.left,
            right=self.right,
            top=self.top,
            bottom=self.bottom,
            hgap=self.hgap,
            wgap=self.wgap,
        )


@functools.cache
def _canvas(grid_key: tuple[Any, ...]) -> tuple[Figure, np.ndarray]:
    """The figure of a grid (:attr:`Layout.grid_key`) and its axes (2-D array), made once per process.

    Call inside ``rc_context(RC)``; :func:`_place` gives it its size and margins.
    """
    _, nrows, ncols, height_ratios, width_ratios, sharex, sharey = grid_key
    fig = Figure()
    gs = fig.add_gridspec(nrows, ncols, height_ratios=height_ratios, width_ratios=width_ratios)
    return fig, gs.subplots(sharex=sharex, sharey=sharey, squeeze=False)


def _place(fig: Figure, axes: np.ndarray, layout: Layout) -> None:
    """Give the figure the layout's size and its axes the layout's margins and gaps (where new axes would be)."""
    fig.set_size_inches(layout.size_in)
    axes[0, 0].get_subplotspec().get_gridspec().update(**layout.geometry)
    for ax in axes.flat:
        ax.set_position(ax.get_subplotspec().get_position(fig))


def _clear(fig: Figure) -> None:
    """Remove what a drawing added, keeping the axes with their spines, ticks and grid lines.

    Data limits are forgotten, autoscaling is switched back on and the
    colour cycle starts again, so the next drawing's limits and default
    colours come from its own data, as on a new figure;
    titles and axis labels are emptied (a drawing sets those it wants).
    The figure's own texts (``supxlabel``) are set again by the drawing
    that uses them.
    """
    for legend in list(fig.legends):
        legend.remove()
    for ax in fig.axes:
        for artist in (*ax.child_axes, *ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images, *ax.artists):
            artist.remove()
        drawn = ax.get_legend()
        if drawn is not None:
            drawn.remove()
        for loc in ("left", "center", "right"):
            ax.set_title("", loc=loc)
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.relim()
        ax.set_autoscale_on(True)
        ax.set_prop_cycle(None)  # lines without a colour start the colour cycle again


_ID = re.compile(r'\bid="([^"]+)"')


def _clean(svg: str, prefix: str, label: str) -> str:
    start = svg.find("<svg")
    if start < 0:  # pragma: no cover - matplotlib always writes one
        raise RuntimeError("matplotlib produced no <svg> element")
    svg = svg[start:]
    svg = re.sub(r"\s*<metadata>.*?</metadata>", "", svg, flags=re.S)
    svg = re.sub(r"\s*<!--.*?-->", "", svg, flags=re.S)
    svg = svg.replace(' xmlns:xlink="http://www.w3.org/1999/xlink"', "")
    svg = svg.replace(' xmlns="http://www.w3.org/2000/svg"', "")
    svg = svg.replace("xlink:href=", "href=")
    ids = set(_ID.findall(svg))

    def sub_id(m: re.Match[str]) -> str:
        return f'id="{prefix}-{m.group(1)}"'

    def sub_ref(m: re.Match[str]) -> str:
        name = m.group(2)
        return f"{m.group(1)}{prefix}-{name}{m.group(3)}" if name in ids else m.group(0)

    svg = _ID.sub(sub_id, svg)
    svg = re.sub(r'(href="#)([^"]+)(")', sub_ref, svg)
    svg = re.sub(r"(url\(#)([^)]+)(\))", sub_ref, svg)
    head = f'<svg role="img" aria-label="{html.escape(label, quote=True)}"'
    svg = head + svg[len("<svg") :]
    return svg.strip() + "\n"


def render_svg(draw: Callable[[Figure, np.ndarray], None], *, key: str, label: str, layout: Layout) -> str:
    """Draw a figure with *draw(fig, axes)* and return it as clean, deterministic SVG text.

    Parameters
    ----------
    draw : callable
        Receives the figure of *layout* and its axes (a 2-D array, rows ×
        columns), emptied of any earlier drawing (module docstring), and
        draws on them: data, limits, scales, labels, titles, legends.
    key : str
        Unique key of the figure in the report (letters, digits, ``-``);
        prefixes every id.
    label : str
        Accessible description (``aria-label``), escaped here.
    layout : Layout
        The figure's size and axes grid.
    """
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9-]*", key):
        raise ValueError(f"figure key {key!r} must be letters, digits and '-', starting with a letter")
    with matplotlib.rc_context(RC):
        fig, axes = _canvas(layout.grid_key)
        _place(fig, axes, layout)
        _clear(fig)
        draw(fig, axes)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    return _clean(buf.getvalue(), key, label)
