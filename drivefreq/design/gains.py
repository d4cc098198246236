"""PI gains for a crossover, a phase margin at a crossover, or a phase margin at a bandwidth.

With everything else in the loop fixed — the plant ``P`` and the filters
``F`` (notches, current-loop lag, delay) — the PI
``kp (1 + 1/(jω ti))`` sets the crossover and the phase margin there:

- :func:`gains_for_crossover` — a given ``ti`` (or none: a P controller),
  ``kp = 1/|(1 + 1/(jωc ti)) P F|`` at ``fc``, so that ``|L(fc)| = 1``;
- :func:`gains_for_phase_margin` at a crossover ``fc`` — the PI must supply
  the phase ``φ_PI = -180° + PM - ∠(P F)(fc)`` (wrapped to (-180°, 180°]);
  a PI's phase ``-atan(1/(ωc ti))`` lies in (-90°, 0], so
  ``ti = 1/(ωc tan(-φ_PI))``, and the request cannot be met when ``φ_PI > 0``
  (the loop needs phase lead: at most ``PM + φ_PI`` is reachable) or
  ``φ_PI <= -90°``; then ``kp`` as above;
- :func:`gains_for_phase_margin` at a bandwidth — the crossover whose
  phase-margin design has ``|T| = -3 dB`` at the requested frequency, found
  by bracketing on a grid of crossovers (:data:`BANDWIDTH_SEARCH`) and
  ``brentq`` in ``ln fc``.

Each design is checked on the whole loop (:func:`~drivefreq.design.analyze_loop`):
when a phase crossover has a gain margin <= 0 (the Nyquist curve crosses the
negative real axis left of -1: unstable, or at best conditionally stable),
or ``|L|`` crosses 1 elsewhere (a resonance peak) with a smaller phase
margin, the request is not met and :class:`~drivefreq.FitError` says where.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize

from .. import _validate as v
from ..errors import FitError, ParameterError
from ._plant import Plant
from .controllers import Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI
from .loop import F_TOL_REL, LoopAnalysis, analyze_loop

__all__ = ["GainDesign", "gains_for_crossover", "gains_for_phase_margin", "BANDWIDTH_SEARCH"]

#: Crossovers tried for a bandwidth target: 32 log-spaced from 1/20 of the
#: target to twice the target (a PI loop with 30–75° phase margin on a rigid
#: plant has its -3 dB bandwidth at 1.1–2 times its crossover; a resonance
#: can pull it below the crossover).
BANDWIDTH_SEARCH = (0.05, 2.0, 32)


@dataclass(frozen=True, kw_only=True, eq=False)
class GainDesign:
    """PI gains and the loop they make.

    Attributes
    ----------
    controller : Controller
        The designed controller (the PI and the given filters).
    analysis : LoopAnalysis
        The loop with it.
    target : str
        What was asked, in words (``PM 60° at 5 Hz``).
    """

    controller: Controller
    analysis: LoopAnalysis
    target: str

    @property
    def pi(self) -> VelocityPI:
        return self.controller.pi

    def as_dict(self) -> dict[str, Any]:
        return {"target": self.target, "controller": self.controller.as_dict(), "loop": self.analysis.as_dict()}


def _filters(
    notches: Notch | Sequence[Notch], current_loop: CurrentLoopLag | None, delay: TimeDelay | None
) -> Controller:
    """A controller holding the filters (with a unit P as placeholder)."""
    return Controller(
        pi=VelocityPI(kp=1.0),
        notches=(notches,) if isinstance(notches, Notch) else tuple(notches),
        current_loop=current_loop,
        delay=delay,
    )


def _rest(plant: Plant, filters: Controller, fc_hz: float) -> complex:
    f = np.array([fc_hz])
    return complex(plant.response(f)[0] * filters.filters_response(f)[0])


def _check(design: GainDesign, fc_hz: float, what: str) -> GainDesign:
    a = design.analysis
    negative = [f"{c.margin:.3g} dB at {c.f_hz:.4g} Hz" for c in a.phase_crossovers if c.margin <= 0]
    if negative:
        raise FitError(
            f"{what}: the gains {design.controller.pi.describe()} give the loop a gain margin <= 0 "
            f"({'; '.join(negative)}): unstable or at best conditionally stable; a resonance peak above "
            "0 dB wants a notch (suggest_notch) or a lower crossover"
        )
    if not math.isfinite(a.crossover_hz) or abs(a.crossover_hz / fc_hz - 1.0) > F_TOL_REL:
        others = ", ".join(f"{c.f_hz:.4g} Hz (PM {c.margin:.3g}°)" for c in a.gain_crossovers)
        raise FitError(
            f"{what}: the gains {design.controller.pi.describe()} put |L| = 1 at {fc_hz:.4g} Hz, but the "
            f"loop's worst crossover is elsewhere — it crosses 0 dB at {others or 'no frequency'}; "
            "a resonance peak above 0 dB wants a notch (suggest_notch) or a lower crossover"
        )
    return design


def gains_for_crossover(
    plant: Any,
    *,
    crossover_hz: float,
    ti_s: float | None = None,
    output: str = "motor-velocity",
    notches: Notch | Sequence[Notch] = (),
    current_loop: CurrentLoopLag | None = None,
    delay: TimeDelay | None = None,
    f_hz: Any = None,
) -> GainDesign:
    """``kp`` for ``|L| = 1`` at *crossover_hz* with a given integral time.

    Parameters
    ----------
    plant : model, Rational or FRF
        As for :func:`~drivefreq.design.analyze_loop`.
    crossover_hz : float
        Crossover in Hz (> 0; inside the lines of an FRF).
    ti_s : float, optional
        Integral time of the PI in s; None for a P controller.
    output : str
        The fed-back velocity of a model.
    notches, current_loop, delay
        The other elements of the loop, kept as given.
    f_hz : array_like, optional
        Model grid of the analysis.

    Raises
    ------
    ParameterError
        Bad options, or a crossover outside an FRF's lines.
    """
    fc = v.positive("crossover_hz", crossover_hz, unit="Hz")
    filters = _filters(notches, current_loop, delay)
    p = Plant(plant, output=output)
    shape = VelocityPI(kp=1.0, ti_s=ti_s)
    gain = abs(_rest(p, filters, fc) * shape.response(np.array([fc]))[0])
    if not gain > 0:
        raise ParameterError(f"the plant's response is 0 at crossover_hz={fc:g}: no gain makes |L| = 1 there")
    controller = filters.with_pi(VelocityPI(kp=1.0 / gain, ti_s=ti_s))
    analysis = analyze_loop(plant, controller, output=output, f_hz=f_hz)
    ti = "P only" if ti_s is None else f"ti {ti_s:.4g} s"
    return GainDesign(controller=controller, analysis=analysis, target=f"crossover {fc:.4g} Hz, {ti}")


def _pm_design(plant: Any, p: Plant, filters: Controller, pm: float, fc: float, output: str, f_hz: Any) -> GainDesign:
    rest = _rest(p, filters, fc)
    need = math.remainder(math.radians(pm) - math.pi - math.atan2(rest.imag, rest.real), 2 * math.pi)
    target = f"phase margin {pm:.4g}° at {fc:.4g} Hz"
    if need > 1e-12:
        phase = math.degrees(math.atan2(rest.imag, rest.real))
        raise FitError(
            f"{target} cannot be reached with a PI: the plant and filters have phase "
            f"{phase - 360.0 if phase > 0 else phase:.4g}° there, so the best a PI gives is a phase margin "
            f"of {pm - math.degrees(need):.3g}° (with no integral action); lower the crossover or add "
            "phase lead"
        )
    if need <= -math.pi / 2:
        raise FitError(
            f"{target} cannot be reached with a PI: it would need more than 90° of phase lag from the PI; "
            f"the least phase margin a PI gives there is {pm - math.degrees(need) - 90:.3g}°; ask for more "
            "or move the crossover"
        )
    ti = None if need > -1e-12 else 1.0 / (2 * math.pi * fc * math.tan(-need))
    d = gains_for_crossover(
        plant,
        crossover_hz=fc,
        ti_s=ti,
        output=output,
        notches=filters.notches,
        current_loop=filters.current_loop,
        delay=filters.delay,
        f_hz=f_hz,
    )
    d = GainDesign(controller=d.controller, analysis=d.analysis, target=target)
    return _check(d, fc, target)


def gains_for_phase_margin(
    plant: Any,
    *,
    phase_margin_deg: float,
    crossover_hz: float | None = None,
    bandwidth_hz: float | None = None,
    output: str = "motor-velocity",
    notches: Notch | Sequence[Notch] = (),
    current_loop: CurrentLoopLag | None = None,
    delay: TimeDelay | None = None,
    f_hz: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> GainDesign:
    """PI gains ``kp, ti`` for a phase margin at a crossover, or at a velocity bandwidth.

    Parameters
    ----------
    plant : model, Rational or FRF
        As for :func:`~drivefreq.design.analyze_loop`.
    phase_margin_deg : float
        Requested phase margin in degrees, in (0, 180).
    crossover_hz : float, optional
        The crossover at which to have it. Give this or *bandwidth_hz*.
    bandwidth_hz : float, optional
        The velocity bandwidth (``|T| = -3 dB``) to have with that phase margin.
    output : str
        The fed-back velocity of a model.
    notches, current_loop, delay
        The other elements of the loop, kept as given.
    f_hz : array_like, optional
        Model grid of the analysis.
    progress : callable, optional
        ``progress(done, total)`` during the bandwidth search.

    Raises
    ------
    ParameterError
        Bad options (both or neither of crossover_hz and bandwidth_hz).
    FitError
        If a PI cannot give that phase margin there (needs lead, or more
        than 90° of lag), the loop crosses 0 dB elsewhere with a worse
        margin, or no crossover gives the bandwidth.

    Examples
    --------
    >>> import drivefreq as df
    >>> d = gains_for_phase_margin(df.get_axis("base").model.rigid(), phase_margin_deg=60, crossover_hz=5)
    >>> round(d.analysis.phase_margin_deg, 6), round(d.analysis.crossover_hz, 6)
    (60.0, 5.0)
    """
    pm = v.in_range("phase_margin_deg", phase_margin_deg, 0.0, 180.0, lo_open=True, hi_open=True, unit="°")
    if (crossover_hz is None) == (bandwidth_hz is None):
        raise ParameterError("give crossover_hz or bandwidth_hz (one of them)")
    filters = _filters(notches, current_loop, delay)
    p = Plant(plant, output=output)
    if crossover_hz is not None:
        return _pm_design(plant, p, filters, pm, v.positive("crossover_hz", crossover_hz, unit="Hz"), output, f_hz)
    bw = v.positive("bandwidth_hz", bandwidth_hz, unit="Hz")
    lo, hi, n = BANDWIDTH_SEARCH
    candidates = np.geomspace(lo * bw, hi * bw, n)
    designs: dict[float, GainDesign] = {}

    def miss(x: float) -> float:
        d = _pm_design(plant, p, filters, pm, math.exp(x), output, f_hz)
        designs[x] = d
        return math.log(d.analysis.bandwidth_hz / bw) if math.isfinite(d.analysis.bandwidth_hz) else math.nan

    values = []
    for k, fc in enumerate(candidates):
        try:
            values.append(miss(math.log(fc)))
        except FitError:
            values.append(math.nan)
        if progress is not None:
            progress(k + 1, n)
    xs = np.log(candidates)
    for k in range(n - 1):
        a, b = values[k], values[k + 1]
        if math.isfinite(a) and math.isfinite(b) and a * b <= 0:
            x = xs[k] if a == 0 else (xs[k + 1] if b == 0 else optimize.brentq(miss, xs[k], xs[k + 1], xtol=1e-10))
            miss(x)
            d = designs[x]
            return GainDesign(
                controller=d.controller,
                analysis=d.analysis,
                target=f"phase margin {pm:.4g}° at a bandwidth of {bw:.4g} Hz",
            )
    reached = [(fc, math.exp(val) * bw) for fc, val in zip(candidates, values) if math.isfinite(val)]
    span = (
        f"bandwidths {min(r[1] for r in reached):.4g}–{max(r[1] for r in reached):.4g} Hz"
        if reached
        else "no feasible design"
    )
    raise FitError(
        f"no crossover between {candidates[0]:.4g} and {candidates[-1]:.4g} Hz gives a bandwidth of "
        f"{bw:.4g} Hz with a phase margin of {pm:.4g}° (the crossovers tried give {span})"
    )
