"""A notch filter suggested at the identified resonance, with the loop's margins before and after.

The resonance comes from the plant:

- a model (e.g. a fitted ``FitResult.model``): its mode named *mode*
  (``torsional`` by default) from ``modes()``; for the motor-velocity loop
  also its anti-resonance (``antiresonance()``, reported alongside);
- a :class:`~drivefreq.Rational`: its least-damped complex pole pair (and
  the least-damped complex zero pair below it as the anti-resonance);
- a measured FRF: the highest interior local maximum of ``|2πf·H|`` (the
  acceleration per current, which removes the rigid-body -20 dB/decade of a
  velocity FRF) at ``f_p``, refined by a parabola in ``ln f``, and its
  half-power (-3 dB) frequencies ``f₁ < f_p < f₂``. For a second-order
  resonance ``1/(1 - r² + 2jζr)`` on a flat background these give exactly
  ``ζ² = (1 - 1/√(1+q²))/2`` with ``q = (f₂² - f₁²)/(f₂² + f₁²)`` and the
  natural frequency ``f_r = f_p/√(1 - 2ζ²)`` (the peak of a damped mode lies
  below its natural frequency; for light damping ``ζ ≈ (f₂ - f₁)/(2 f_r)``).
  The anti-resonance is the deepest interior local minimum below the peak.
  A resonance that does not stand 3 dB out of its surroundings — the
  heavily damped torsional mode seen at the motor, just above its
  anti-resonance — cannot be read this way: fit a model
  (:func:`drivefreq.fit`) and use its mode.

The rule (:data:`NOTCH_RULE`): the notch is centred on the resonance and
its zeros sit on the mode's poles (``ζz = ζ_r``), so it cancels the lightly
damped pair and puts a well-damped one (``ζp``) in its place; its depth at
the centre is ``ζ_r/ζp``. Of the pole dampings from ``max_zeta_pole``
(default 1, critically damped) down towards ``ζ_r`` (16 steps, geometric),
the widest is taken whose loop has a larger gain margin than without the
notch and whose phase margin is at most ``max_pm_loss_deg`` (default 5°)
below the phase margin without it. A wider notch attenuates more and keeps
attenuating when the resonance moves (load changes), but costs more phase
below its centre, where the crossover usually lies.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import DataError, FitError, ParameterError
from ..frf import FRF
from ..lti import Mode, Rational, modes_from_poles, pole_of
from . import _crossings as cr
from .controllers import Controller, Notch
from .loop import LoopAnalysis, analyze_loop

__all__ = ["NotchSuggestion", "suggest_notch", "find_resonance", "NOTCH_RULE", "N_NOTCH_CANDIDATES"]

#: Pole dampings tried between ``max_zeta_pole`` and the mode's damping.
N_NOTCH_CANDIDATES = 16

NOTCH_RULE = (
    "centre and zeros on the resonance (ζz = the mode's damping, cancelling its poles); the widest "
    "pole damping ζp ≤ max_zeta_pole whose loop has a higher gain margin and loses at most "
    "max_pm_loss_deg of phase margin"
)


@dataclass(frozen=True, kw_only=True, eq=False)
class NotchSuggestion:
    """A suggested notch and the loop with and without it (:func:`suggest_notch`).

    Attributes
    ----------
    notch : Notch
        The suggested filter.
    resonance : Mode
        The resonance it is placed on (``f_hz``, ``zeta``; name ``torsional`` or
        ``resonance`` when read from an FRF or a Rational).
    antiresonance : Mode or None
        The anti-resonance below it, where the plant has one (collocated motor loop).
    before, after : LoopAnalysis
        The loop without and with the notch (the notch added to the given controller).
    max_pm_loss_deg : float
        The phase-margin budget the notch was chosen within.
    rule : str
        The selection rule, in words.
    """

    notch: Notch
    resonance: Mode
    antiresonance: Mode | None
    before: LoopAnalysis
    after: LoopAnalysis
    max_pm_loss_deg: float
    rule: str = NOTCH_RULE

    def as_dict(self) -> dict[str, Any]:
        return {
            "notch": self.notch.as_dict(),
            "resonance": self.resonance.as_dict(),
            "antiresonance": None if self.antiresonance is None else self.antiresonance.as_dict(),
            "before": self.before.as_dict(),
            "after": self.after.as_dict(),
            "max_pm_loss_deg": self.max_pm_loss_deg,
            "rule": self.rule,
        }


def _from_frf(frf: FRF) -> tuple[Mode, Mode | None]:
    keep = frf.f_hz > 0
    f = frf.f_hz[keep]
    with np.errstate(divide="ignore"):
        a = np.log(np.abs(frf.h[keep]) * 2 * np.pi * f)
    x = np.log(f)
    if f.size < 3:
        raise DataError(f"the FRF has {f.size} lines above 0 Hz; a resonance peak needs at least 3")
    peaks = [i for i in range(1, f.size - 1) if a[i] > a[i - 1] and a[i] >= a[i + 1]]
    if not peaks:
        raise DataError(
            f"the FRF ({frf.input} → {frf.output}, {f[0]:g}–{f[-1]:g} Hz) has no resonance peak "
            "(no interior local maximum of |2πf·H|)"
        )
    i = max(peaks, key=lambda k: a[k])
    coef = np.polyfit(x[i - 1 : i + 2] - x[i], a[i - 1 : i + 2], 2)
    f_peak = float(f[i] * math.exp(-coef[1] / (2 * coef[0])))
    level = float(np.polyval(coef, -coef[1] / (2 * coef[0]))) - 0.5 * math.log(2.0)
    left = cr.crossings(x[: i + 1], a[: i + 1], level)
    right = cr.crossings(x[i:], a[i:], level)
    if not left or not right:
        side = "low" if not left else "high"
        raise DataError(
            f"|2πf·H| does not fall 3 dB below the resonance peak at {f_peak:.4g} Hz on its "
            f"{side}-frequency side within the lines, so its damping cannot be read from the half-power "
            "width; fit a model (drivefreq.fit) and use its mode, or measure a wider band"
        )
    f1, f2 = math.exp(left[-1].x), math.exp(right[0].x)
    q = (f2 * f2 - f1 * f1) / (f2 * f2 + f1 * f1)
    zeta = math.sqrt((1.0 - 1.0 / math.sqrt(1.0 + q * q)) / 2.0)  # < 1/√2 for every q
    f_n = f_peak / math.sqrt(1.0 - 2.0 * zeta * zeta)
    resonance = Mode(name="resonance", pole=pole_of(f_n, zeta), f_hz=f_n, zeta=zeta)
    dips = [k for k in range(1, i) if a[k] < a[k - 1] and a[k] <= a[k + 1]]
    anti = None
    if dips:
        k = min(dips, key=lambda j: a[j])
        anti = Mode(name="anti-resonance", pole=complex(0.0, 2 * np.pi * f[k]), f_hz=float(f[k]), zeta=None)
    return resonance, anti


def _least_damped(roots: np.ndarray, name: str) -> Mode | None:
    pairs = [(m.zeta, m) for m in modes_from_poles(roots) if m.f_hz is not None and m.zeta is not None]
    if not pairs:
        return None
    _, m = min(pairs, key=lambda pair: pair[0])
    return Mode(name=name, pole=m.pole, f_hz=m.f_hz, zeta=m.zeta)


def find_resonance(plant: Any, *, output: str = "motor-velocity", mode: str = "torsional") -> tuple[Mode, Mode | None]:
    """The resonance a notch should sit on, and the anti-resonance below it (or None).

    See the module docstring for the rule of each kind of plant.

    Raises
    ------
    ParameterError
        If a model has no mode called *mode*, or it is not oscillatory, or a
        Rational has no complex pole pair, or the plant is of another kind.
    DataError
        If an FRF has no resonance peak, or its half-power points lie outside its lines.
    """
    if isinstance(plant, FRF):
        return _from_frf(plant)
    if isinstance(plant, Rational):
        res = _least_damped(plant.poles, "resonance")
        if res is None:
            raise ParameterError("the transfer function has no complex pole pair: there is no resonance to notch")
        zeros = plant.zeros
        anti = _least_damped(zeros[np.abs(zeros) < abs(res.pole)], "anti-resonance")
        return res, anti
    if not callable(getattr(plant, "modes", None)):
        raise ParameterError(f"plant must be a model with modes(), a Rational or an FRF, got {type(plant).__name__}")
    found = [m for m in plant.modes() if m.name == mode]
    if not found:
        raise ParameterError(f"the model has no mode {mode!r}; it has {', '.join(m.name for m in plant.modes())}")
    res = found[0]
    if res.f_hz is None or res.zeta is None or res.zeta >= 1.0:
        raise ParameterError(f"the {mode} mode is not oscillatory (ζ = {res.zeta}): there is no resonance to notch")
    anti = None
    if output == "motor-velocity":
        source = plant if callable(getattr(plant, "antiresonance", None)) else getattr(plant, "model", None)
        if source is not None and callable(getattr(source, "antiresonance", None)):
            anti = source.antiresonance()
    return res, anti


def suggest_notch(
    plant: Any,
    controller: Controller,
    *,
    output: str = "motor-velocity",
    mode: str = "torsional",
    max_pm_loss_deg: float = 5.0,
    max_zeta_pole: float = 1.0,
    f_hz: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> NotchSuggestion:
    """A notch at the plant's resonance that raises the loop's gain margin (rule: :data:`NOTCH_RULE`).

    Parameters
    ----------
    plant : model, Rational or FRF
        As for :func:`~drivefreq.design.analyze_loop`.
    controller : Controller
        The loop's controller without the suggested notch (it may hold others).
    output : str
        The fed-back velocity of a model (``motor-velocity`` or ``load-velocity``).
    mode : str
        The model's mode to notch (default ``torsional``).
    max_pm_loss_deg : float
        Phase margin the notch may cost, degrees (>= 0, default 5).
    max_zeta_pole : float
        Widest pole damping tried (> 0, default 1: critically damped poles).
    f_hz : array_like, optional
        Model grid (see :func:`~drivefreq.design.analyze_loop`).
    progress : callable, optional
        ``progress(done, total)`` after each candidate.

    Raises
    ------
    ParameterError
        Bad options, or a resonance that is already damped beyond ``max_zeta_pole``.
    FitError
        If the loop has no phase crossover (nothing to raise), or no candidate
        raises the gain margin within the phase-margin budget.
    DataError
        If an FRF shows no usable resonance peak.
    """
    budget = v.nonnegative("max_pm_loss_deg", max_pm_loss_deg, unit="°")
    zeta_max = v.positive("max_zeta_pole", max_zeta_pole)
    before = analyze_loop(plant, controller, output=output, f_hz=f_hz)
    resonance, anti = find_resonance(plant, output=output, mode=mode)
    zeta_r = float(resonance.zeta)  # type: ignore[arg-type]  # find_resonance's resonance is oscillatory: zeta set
    if zeta_r >= zeta_max:
        raise ParameterError(
            f"the resonance at {resonance.f_hz:.4g} Hz has ζ = {zeta_r:.3g} >= max_zeta_pole="
            f"{zeta_max:g}: a notch with poles at most that damped would not attenuate it"
        )
    if not math.isfinite(before.gain_margin_db):
        raise FitError("the loop has no phase crossover, so its gain margin is infinite: a notch cannot raise it")
    best: LoopAnalysis | None = None
    n = N_NOTCH_CANDIDATES
    for k in range(n):
        zeta_p = zeta_r * (zeta_max / zeta_r) ** ((n - k) / n)
        notch = Notch.from_damping(resonance.f_hz, zeta_zero=zeta_r, zeta_pole=zeta_p)  # type: ignore[arg-type]  # oscillatory: f_hz set
        after = analyze_loop(plant, controller.with_notch(notch), output=output, f_hz=f_hz)
        if progress is not None:
            progress(k + 1, n)
        if after.gain_margin_db > before.gain_margin_db and after.phase_margin_deg >= before.phase_margin_deg - budget:
            return NotchSuggestion(
                notch=notch, resonance=resonance, antiresonance=anti, before=before, after=after, max_pm_loss_deg=budget
            )
        if best is None or after.gain_margin_db > best.gain_margin_db:
            best = after
    assert best is not None
    raise FitError(
        f"no notch at {resonance.f_hz:.4g} Hz (ζp {zeta_r:.3g}–{zeta_max:g}) raises the gain margin of "
        f"{before.gain_margin_db:.3g} dB (at {before.gain_margin_hz:.4g} Hz) while losing at most "
        f"{budget:g}° of the {before.phase_margin_deg:.3g}° phase margin; the best reached "
        f"{best.gain_margin_db:.3g} dB with {best.phase_margin_deg:.3g}°"
    )
