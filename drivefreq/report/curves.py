"""The Bode figures of measured channels (sections 2 and 4): one figure per channel, every curve in its colour.

:func:`channel_figures` draws, for each measured channel (output, input),
every measured FRF of that channel (each excitation level) with the given
preset models and fitted models (:mod:`drivefreq.report.palette`: preset
black/grey, fitted by rung, measurements by level). A fitted model with
nonlinear effects responds differently at each level; it is drawn at the
level of each measured FRF, dashes by level.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..frf import FRF
from .content import Figure
from .figures import Curve, bode_figure
from .format import level_text, measurement_label
from .palette import FIT_DASHES, LEVEL_DASHES, MEASUREMENT, PRESET, PRESET_ALT, level_colors, rung_color

__all__ = ["fitted_curve", "fitted_curves", "preset_curves", "channel_figures", "group_by_channel", "grid_for"]


def fitted_curve(fit: Any, frf: FRF, f_hz: np.ndarray) -> FRF:
    """The fitted model's response on a dense grid at the level (metadata) of the measured *frf*."""
    template = FRF(
        f_hz=f_hz,
        h=np.zeros(len(f_hz), complex),
        input=frf.input,
        output=frf.output,
        metadata=frf.metadata,
        chain=frf.chain,
    )
    return fit.predict(template)


def group_by_channel(frfs: Sequence[FRF]) -> list[list[FRF]]:
    """The FRFs grouped by (output, input), in order of first appearance."""
    groups: dict[tuple[str, str], list[FRF]] = {}
    for frf in frfs:
        groups.setdefault((frf.output, frf.input), []).append(frf)
    return list(groups.values())


def grid_for(frfs: Sequence[FRF], n: int = 600) -> np.ndarray:
    """*n* log-spaced lines over the positive frequencies of *frfs* (the models' curves)."""
    f = np.concatenate([x.f_hz[x.f_hz > 0] for x in frfs])
    return np.logspace(np.log10(float(f.min())), np.log10(float(f.max())), n)


def fitted_curves(
    label: str, fit: Any, rung: int, group: Sequence[FRF], f_hz: np.ndarray, colors: Sequence[str]
) -> list[Curve]:
    """The fit of rung *rung* on the channel of *group*: one curve, or one per level when they differ.

    *colors* are the measurement colours of *group* (their level's), which
    pick the dashes of each level's curve.
    """
    per_level = [fitted_curve(fit, frf, f_hz) for frf in group]
    color = rung_color(rung)
    if all(np.allclose(c.h, per_level[0].h, rtol=1e-12, atol=0) for c in per_level[1:]):
        return [Curve(label=label, frf=per_level[0], color=color, dashes=FIT_DASHES)]  # linear: one for all levels
    out = []
    for frf, c, mc in zip(group, per_level, colors):
        level = level_text(frf.entries())
        dashes = LEVEL_DASHES[MEASUREMENT.index(mc) % len(LEVEL_DASHES)]
        out.append(Curve(label=f"{label} at {level}" if level else label, frf=c, color=color, dashes=dashes))
    return out


def preset_curves(models: Sequence[tuple[str, Any]], f_hz: np.ndarray, *, output: str, input: str) -> list[Curve]:
    """Preset models' responses: the first black and solid, the others grey and dashed."""
    return [
        Curve(
            label=label,
            frf=m.frequency_response(f_hz, output=output, input=input),
            color=PRESET if i == 0 else PRESET_ALT,
            dashes=None if i == 0 else FIT_DASHES,
        )
        for i, (label, m) in enumerate(models)
    ]


def channel_figures(
    key_prefix: str,
    measurements: Sequence[FRF],
    *,
    models: Sequence[tuple[str, Any]] = (),
    fitted: Sequence[tuple[str, Any, int]] = (),
    caption: Callable[[FRF, Sequence[FRF]], str],
) -> list[Figure]:
    """One Bode figure per measured channel: *models* (preset), *fitted* and every FRF of the channel.

    Parameters
    ----------
    key_prefix : str
        Figure keys are ``<key_prefix>-<output>-<input>``.
    measurements : sequence of FRF
        All measured FRFs (their levels set the colours, the same in every figure).
    models : sequence of (label, model)
        Preset models (``frequency_response``), at 600 lines over the channel's range.
    fitted : sequence of (label, FitResult, rung)
        Fitted models and their rung of the model ladder (its colour).
    caption : callable
        ``caption(first FRF of the channel, the channel's FRFs)`` → text.
    """
    colors = level_colors(measurements)
    index = {id(m): i for i, m in enumerate(measurements)}
    figures = []
    for group in group_by_channel(measurements):
        grid = grid_for(group)
        ch = group[0]
        group_colors = [colors[index[id(frf)]] for frf in group]
        curves = preset_curves(models, grid, output=ch.output, input=ch.input)
        for label, fit, rung in fitted:
            curves += fitted_curves(label, fit, rung, group, grid, group_colors)
        meas = [
            Curve(label=measurement_label(frf, index[id(frf)]), frf=frf, color=c) for frf, c in zip(group, group_colors)
        ]
        figures.append(
            bode_figure(
                f"{key_prefix}-{ch.output}-{ch.input}", models=curves, measurements=meas, caption=caption(ch, group)
            )
        )
    return figures
