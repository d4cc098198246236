"""The report's colours: each has one meaning, in every section and figure.

=====================  ===========================================================
role                   colours
=====================  ===========================================================
measurement            :data:`MEASUREMENT`, one per excitation level, lowest level
                       first (5 % red, 20 % amber in the default job); a measured
                       FRF, its confidence band, its coherence and its errors
                       (dB, °, ``|z|``) all take its level's colour
preset model           :data:`PRESET` (black, solid): the axis's model as given;
                       :data:`PRESET_ALT` (grey, dashed) for a second curve of a
                       preset (another station, the rigid-forearm reduction)
fitted model           :data:`RUNGS`, one per rung of the model ladder (0 the
                       structure fitted, then each effect added, the suggested
                       rung last), dashed; the same fit has the same colour in
                       sections 2, 3, 4 and 7; a fit with nonlinear effects
                       (one curve per level) varies its dashes by level
                       (:data:`LEVEL_DASHES`), not its colour
velocity loop          :data:`LOOPS` (greens), one per loop of the design section
structural mode        :data:`MODES` (dotted vertical lines, mode shapes)
describing function    amplitude colours from viridis, light (small) to dark
                       (large); :data:`SINE_INPUT` and :data:`RANDOM_INPUT` for
                       the single-element N(A)
failing, critical      :data:`DANGER`: failing bands, the critical point −1 and
                       the 0 dB / −180° lines of the loop, the distortion guide
guide                  :data:`GUIDE` (grey): reference lines — ``|z| = 1``, the
                       within-noise threshold, −3 dB
=====================  ===========================================================

The sets are disjoint (``tests/report/test_palette.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = [
    "MEASUREMENT",
    "PRESET",
    "PRESET_ALT",
    "RUNGS",
    "LOOPS",
    "MODES",
    "DANGER",
    "GUIDE",
    "SINE_INPUT",
    "RANDOM_INPUT",
    "BAND_PATCH",
    "LEVEL_DASHES",
    "FIT_DASHES",
    "level_colors",
    "rung_color",
    "loop_color",
    "ROLES",
]

MEASUREMENT = ("#d1495b", "#e08e0b", "#a0522d", "#e377c2", "#c9a227", "#f28e2b")
PRESET = "#1b1f24"
PRESET_ALT = "#7a828c"
RUNGS = ("#1f5fa8", "#6a4c93", "#00798c", "#3d5a80", "#8e7cc3", "#005f73")
LOOPS = ("#1b7837", "#8cc63f", "#0ab3b3", "#4d6600")
MODES = {"rigid-body": "#5b6470", "torsional": "#795548", "sway": "#c2185b", "yaw": "#00838f"}
DANGER = "#b3261e"
GUIDE = "#4a525c"
SINE_INPUT = "#440154"
RANDOM_INPUT = "#21918c"
#: The legend swatch of a confidence band (drawn in the measurement's colour).
BAND_PATCH = "#9aa3ad"
#: Dashes of a fitted model: one curve for all levels, or one per level (lowest first).
FIT_DASHES = (5.0, 2.0)
LEVEL_DASHES = ((5.0, 2.0), (1.5, 1.5), (7.0, 2.0, 1.5, 2.0), (3.0, 3.0))

#: Every role with its colours (for the tests and the docs).
ROLES: dict[str, tuple[str, ...]] = {
    "measurement": MEASUREMENT,
    "preset": (PRESET, PRESET_ALT),
    "fitted": RUNGS,
    "loop": LOOPS,
    "mode": tuple(MODES.values()),
    "danger": (DANGER,),
    "guide": (GUIDE,),
    "describing": (SINE_INPUT, RANDOM_INPUT),
}


def _level(frf: Any) -> float | None:
    return frf.amplitude_pct


def level_colors(frfs: Sequence[Any]) -> list[str]:
    """The colour of each FRF: by its excitation level (``amplitude_pct``) among those of *frfs*, lowest first.

    FRFs without a level follow, in their order. Pass every FRF of the
    report, so that a level has one colour in all figures.
    """
    levels = sorted({x for x in map(_level, frfs) if x is not None})
    out, unlevelled = [], 0
    for frf in frfs:
        lv = _level(frf)
        if lv is None:
            k = len(levels) + unlevelled
            unlevelled += 1
        else:
            k = levels.index(lv)
        out.append(MEASUREMENT[k % len(MEASUREMENT)])
    return out


def rung_color(k: int) -> str:
    """The colour of rung *k* of the model ladder (0: the structure fitted)."""
    return RUNGS[k % len(RUNGS)]


def loop_color(i: int) -> str:
    """The colour of the *i*-th loop of the design section."""
    return LOOPS[i % len(LOOPS)]
