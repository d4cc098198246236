"""Deterministic inline SVG from matplotlib figures (private).

Every figure of a report goes through :func:`render_svg`:

- the figure is a bare :class:`matplotlib.figure.Figure` (no pyplot, no
  global state), drawn and saved inside one ``rc_context`` that fixes the
  style and ``svg.hashsalt`` (matplotlib otherwise salts clip-path ids with
  random numbers);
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

import html
import io
import re
from collections.abc import Callable
from typing import Any

import matplotlib
from matplotlib.figure import Figure

__all__: list[str] = []

#: Style of every report figure. Sizes in points; the figures are drawn at
#: 96 dpi-equivalent widths of 6.5–10 in and scaled by the browser.
RC: dict[str, Any] = {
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
    "axes.prop_cycle": matplotlib.cycler(color=["#1f5fa8", "#d1495b", "#2e7d32", "#e08e0b",
                                                "#6a4c93", "#00798c", "#8c564b", "#5b6470"]),
    "lines.linewidth": 1.4,
    "figure.dpi": 100.0,
    "savefig.dpi": 100.0,
    "path.simplify": True,
    "path.simplify_threshold": 0.2,
}
if "svg.id" in matplotlib.rcParams:  # matplotlib >= 3.8: the root element's id
    RC["svg.id"] = None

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
    svg = head + svg[len("<svg"):]
    return svg.strip() + "\n"


def render_svg(draw: Callable[[Figure], None], *, key: str, label: str,
               size_in: tuple[float, float]) -> str:
    """Draw a figure with *draw(fig)* and return it as clean, deterministic SVG text.

    Parameters
    ----------
    draw : callable
        Receives an empty :class:`~matplotlib.figure.Figure` and draws on it
        (lay the axes out with :func:`drivefreq.report._plot.grid`: fixed
        margins in inches, several times faster than constrained layout).
    key : str
        Unique key of the figure in the report (letters, digits, ``-``);
        prefixes every id.
    label : str
        Accessible description (``aria-label``), escaped here.
    size_in : (float, float)
        Width and height in inches.
    """
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9-]*", key):
        raise ValueError(f"figure key {key!r} must be letters, digits and '-', starting with a letter")
    with matplotlib.rc_context(RC):
        fig = Figure(figsize=size_in)
        draw(fig)
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    return _clean(buf.getvalue(), key, label)
