"""The velocity loop of a plant — margins, Ms, bandwidth, a notch, gains (``drivefreq loop``, the main job).

:func:`loop_design` closes the velocity loop around a plant (a model, e.g.
the model a comparison ends at, or a measured FRF from current to a
velocity) and returns a :class:`LoopDesign`: the loop of the controller
(:func:`drivefreq.design.analyze_loop`: gain and phase margins with their
frequencies, Ms, the velocity bandwidth), PI gains for the requested phase
margin (:func:`drivefreq.design.gains_for_phase_margin`) and a notch
suggested at the resonance with the margins before and after
(:func:`drivefreq.design.suggest_notch`). :func:`controller_from_options`
and :func:`filters_from_options` are the one place that turns the command's
options into a :class:`~drivefreq.design.Controller`. The command is
:func:`drivefreq.jobs.loop.loop_job`; the main job's loop-design section is
:func:`drivefreq.jobs.bode_parts.loop_section`.

Defaults (chosen; ``drivefreq loop --help`` says them):

- the controller: without ``kp``, the PI of the gain design —
  :data:`DEFAULT_PHASE_MARGIN_DEG` (60°, a common target for a velocity
  loop: little overshoot, Ms near 1.5) at the crossover;
- the crossover: half the plant's lowest anti-resonance or resonance
  (:func:`drivefreq.design.find_resonance`) — a velocity loop is usually
  closed well below the first anti-resonance, where the drive still moves
  as one body; give ``crossover_hz`` for a plant without one;
- the servo delay: :data:`DEFAULT_DELAY_S` (0.5 ms: one sample of a 2 kHz
  loop plus its computation, as in ``examples/velocity_loop_design.py``);
  without any delay a PI loop on a drive model never reaches −180° and has no
  gain margin to speak of;
- no notch and an ideal current loop unless given.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from .. import _validate as v
from ..design import (
    Controller,
    CurrentLoopLag,
    GainDesign,
    LoopAnalysis,
    Notch,
    NotchSuggestion,
    TimeDelay,
    VelocityPI,
    analyze_loop,
    find_resonance,
    gains_for_phase_margin,
    suggest_notch,
)
from ..errors import DataError, FitError, ParameterError
from ..models.effects import split_effect_spec
from ._json import strict_json
from .next_steps import NOTCH_WORTH_DB

__all__ = [
    "LoopDesign",
    "loop_design",
    "controller_from_options",
    "filters_from_options",
    "default_crossover_hz",
    "DEFAULT_PHASE_MARGIN_DEG",
    "DEFAULT_DELAY_S",
    "CROSSOVER_FRACTION",
]

#: Phase margin of the default gain design, degrees.
DEFAULT_PHASE_MARGIN_DEG = 60.0
#: Servo delay of the default controller, s.
DEFAULT_DELAY_S = 0.5e-3
#: The default crossover as a fraction of the plant's lowest anti-resonance or resonance.
CROSSOVER_FRACTION = 0.5

Progress = Callable[[int, int], None]


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopDesign:
    """What :func:`loop_design` found.

    Attributes
    ----------
    plant : str
        The plant, in words.
    loop : LoopAnalysis
        The loop of the controller (given, or the gain design's).
    controller_from : str
        ``given`` or the gain design's target (``phase margin 60° at 3.65 Hz``).
    gains : GainDesign or None
        PI gains for the requested phase margin; None when no PI meets it
        (the reason is in *notes*).
    notch : NotchSuggestion or None
        A notch at the resonance with the loop before and after; None when
        none raises the gain margin (reason in *notes*).
    notes : tuple of str
        Why gains or a notch are missing.
    """

    plant: str
    loop: LoopAnalysis
    controller_from: str
    gains: GainDesign | None = None
    notch: NotchSuggestion | None = None
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq loop --json`` (schema in docs/json.md)."""
        return {
            "plant": self.plant,
            "controller_from": self.controller_from,
            "loop": self.loop.as_dict(),
            "gains": None if self.gains is None else self.gains.as_dict(),
            "notch": None if self.notch is None else self.notch.as_dict(),
            "notes": list(self.notes),
        }

    def json(self) -> str:
        return strict_json(self.as_dict())

    def lines(self) -> list[str]:
        """The text ``drivefreq loop`` prints."""
        a = self.loop
        out = [
            f"velocity loop on {a.output}: {self.plant}",
            f"  controller ({self.controller_from}): {a.controller.describe()}",
        ]
        out += _margin_lines(a, "  ")
        if self.gains is not None:
            g = self.gains
            out.append(f"  gains for {g.target}: {g.controller.pi.describe()}")
            out.append(f"    reached: {_pm(g.analysis)}, {_gm(g.analysis)}, bandwidth {_hz(g.analysis.bandwidth_hz)}")
        if self.notch is not None:
            n = self.notch
            out.append(
                f"  suggested notch: {n.notch.describe()} on the {n.resonance.name} mode at "
                f"{n.resonance.f_hz:.4g} Hz (ζ {n.resonance.zeta:.3g})"
            )
            out.append(f"    without: {_gm(n.before)}, {_pm(n.before)}, Ms {n.before.ms_db:.3g} dB")
            out.append(f"    with:    {_gm(n.after)}, {_pm(n.after)}, Ms {n.after.ms_db:.3g} dB")
            gain = n.after.gain_margin_db - n.before.gain_margin_db
            if gain < NOTCH_WORTH_DB:
                out.append(
                    f"    (it raises the gain margin by only {gain:.2g} dB, less than the {NOTCH_WORTH_DB:g} dB "
                    "a notch is worth trying for)"
                )
        out += [f"  note: {x}" for x in (*self.notes, *a.warnings)]
        return out


def _hz(x: float) -> str:
    return f"{x:.4g} Hz" if math.isfinite(x) else "none"


def _gm(a: LoopAnalysis) -> str:
    return (
        f"GM {a.gain_margin_db:.3g} dB at {a.gain_margin_hz:.4g} Hz"
        if math.isfinite(a.gain_margin_db)
        else "GM ∞ (no phase crossover)"
    )


def _pm(a: LoopAnalysis) -> str:
    return (
        f"PM {a.phase_margin_deg:.3g}° at {a.crossover_hz:.4g} Hz"
        if math.isfinite(a.phase_margin_deg)
        else "PM ∞ (no gain crossover)"
    )


def _margin_lines(a: LoopAnalysis, indent: str) -> list[str]:
    return [
        f"{indent}gain margin   {_gm(a)[3:]}",
        f"{indent}phase margin  {_pm(a)[3:]}",
        f"{indent}Ms            {a.ms:.3g} ({a.ms_db:.3g} dB) at {a.ms_hz:.4g} Hz",
        f"{indent}bandwidth     {_hz(a.bandwidth_hz)} (|T| = −3 dB)",
    ]


def _notch(text: str) -> Notch:
    """``f_hz=9.6,width_hz=19,depth_db=-10`` → :class:`Notch` (the effect syntax's key=value list)."""
    _, kwargs = split_effect_spec(f"notch:{text}")
    allowed = ("f_hz", "width_hz", "depth_db")
    unknown = sorted(set(kwargs) - set(allowed))
    missing = [k for k in allowed if k not in kwargs]
    if unknown or missing:
        raise ParameterError(
            f"notch={text!r} must give f_hz, width_hz and depth_db (e.g. "
            f"f_hz=9.6,width_hz=19,depth_db=-10)" + (f"; unknown {', '.join(unknown)}" if unknown else ""),
            parameter="notch",
        )
    return Notch(**kwargs)


def controller_from_options(
    *,
    kp: float | None = None,
    ti_s: float | None = None,
    notch: Sequence[str] = (),
    current_loop_hz: float | None = None,
    delay_s: float | None = DEFAULT_DELAY_S,
) -> Controller | None:
    """The controller the options give, or None without *kp* (then :func:`loop_design` designs the PI).

    *notch* are ``f_hz=…,width_hz=…,depth_db=…`` specifications (Hz, Hz,
    dB <= 0); *delay_s* 0 or None: no delay.

    Raises
    ------
    ParameterError
        A bad value (named), or *ti_s* without *kp*.
    """
    if kp is None and ti_s is not None:
        raise ParameterError(
            f"ti_s={ti_s!r} needs kp=… too (give both, or neither for the gain design)", parameter="ti_s"
        )
    filters = filters_from_options(notch=notch, current_loop_hz=current_loop_hz, delay_s=delay_s)
    return None if kp is None else filters.with_pi(VelocityPI(kp=kp, ti_s=ti_s))


def filters_from_options(
    *, notch: Sequence[str] = (), current_loop_hz: float | None = None, delay_s: float | None = DEFAULT_DELAY_S
) -> Controller:
    """The notches, current-loop lag and delay of the options, in a controller with a unit P as placeholder."""
    return Controller(
        pi=VelocityPI(kp=1.0),
        notches=tuple(_notch(t) for t in notch),
        current_loop=None if current_loop_hz is None else CurrentLoopLag(fc_hz=current_loop_hz),
        delay=TimeDelay(delay_s=delay_s) if delay_s else None,
    )


def default_crossover_hz(plant: Any, *, output: str = "motor-velocity") -> float:
    """:data:`CROSSOVER_FRACTION` of the plant's lowest anti-resonance or resonance, Hz.

    Raises
    ------
    ParameterError
        When the plant shows no resonance to place it below (give ``crossover_hz``).
    """
    try:
        resonance, anti = find_resonance(plant, output=output)
    except (ParameterError, DataError) as exc:
        raise ParameterError(
            f"crossover_hz: no default for this plant ({exc}); give crossover_hz", parameter="crossover_hz"
        ) from None
    # (find_resonance's resonance is oscillatory, so it has a frequency; an anti-resonance may lack one)
    lowest = min((float(m.f_hz) for m in (resonance, anti) if m is not None and m.f_hz), default=math.inf)
    return CROSSOVER_FRACTION * lowest


def loop_design(
    plant: Any,
    *,
    output: str = "motor-velocity",
    controller: Controller | None = None,
    filters: Controller | None = None,
    phase_margin_deg: float = DEFAULT_PHASE_MARGIN_DEG,
    crossover_hz: float | None = None,
    with_gains: bool = True,
    label: str = "",
    progress: Progress | None = None,
) -> LoopDesign:
    """The velocity loop around *plant*: the controller's margins, gains for a phase margin, a notch.

    Parameters
    ----------
    plant : model or FRF
        As for :func:`drivefreq.design.analyze_loop`.
    output : str
        The fed-back velocity of a model (``motor-velocity`` or ``load-velocity``).
    controller : Controller, optional
        The loop's controller; None: the gain design's (module docstring).
    filters : Controller, optional
        The notches, current-loop lag and delay the gain design keeps
        (default: those of *controller*, else the default delay).
    phase_margin_deg, crossover_hz : float
        The gain design's target; *crossover_hz* None: :func:`default_crossover_hz`.
    with_gains : bool
        With a *controller*: also design the gains for the target (default);
        False: only analyse the controller (and suggest its notch).
    label : str
        The plant in words (default the analysis's own).
    progress : callable, optional
        ``progress(done, total)`` over the gain design and the notch search.

    Raises
    ------
    ParameterError
        Bad options; no default crossover for the plant.
    FitError
        Without a controller, when no PI meets the phase margin at the crossover.
    """
    pm = v.in_range("phase_margin_deg", phase_margin_deg, 0.0, 180.0, lo_open=True, hi_open=True, unit="°")
    if controller is None and not with_gains:
        raise ParameterError("with_gains=False needs a controller to analyse", parameter="with_gains")
    keep = filters or controller or filters_from_options()
    notes: list[str] = []
    gains: GainDesign | None = None
    if with_gains:
        try:
            fc = (
                default_crossover_hz(plant, output=output)
                if crossover_hz is None
                else v.positive("crossover_hz", crossover_hz, unit="Hz")
            )
            gains = gains_for_phase_margin(
                plant,
                phase_margin_deg=pm,
                crossover_hz=fc,
                output=output,
                notches=keep.notches,
                current_loop=keep.current_loop,
                delay=keep.delay,
            )
        except (FitError, ParameterError) as exc:
            if controller is None or exc.parameter not in (None, "crossover_hz"):
                raise
            notes.append(f"gains: {exc}")  # a given controller is analysed all the same
    if progress is not None:
        progress(1, 3)
    loop = analyze_loop(plant, controller, output=output) if controller is not None else gains.analysis  # type: ignore[union-attr]  # controller None: gains designed (errors re-raised above)
    if progress is not None:
        progress(2, 3)
    notch = None
    try:
        notch = suggest_notch(plant, loop.controller, output=output)
    except (FitError, ParameterError, DataError) as exc:
        notes.append(f"notch: {exc}")
    if progress is not None:
        progress(3, 3)
    return LoopDesign(
        plant=label or loop.plant_label,
        loop=loop,
        controller_from="given" if controller is not None else gains.target,  # type: ignore[union-attr]  # as above
        gains=gains,
        notch=notch,
        notes=tuple(notes),
    )
