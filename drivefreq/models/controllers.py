"""The velocity controller of a drive: PI, notch filters, current-loop lag and delay.

A :class:`Controller` is what sits between the velocity error and the motor
current in the loop ``L = C·P`` (negative feedback, ``i = C·(ω_ref - ω)``):

- :class:`VelocityPI` — ``C_PI(s) = kp (1 + 1/(s ti)) = kp + ki/s``, ``kp`` in
  A·s/rad (A per rad/s), ``ki = kp/ti`` in A/rad;
- :class:`Notch` — the standard second-order notch
  ``N(s) = (s² + 2 ζz ω0 s + ω0²) / (s² + 2 ζp ω0 s + ω0²)``, ``ω0 = 2π f_hz``,
  given by its centre, width and depth (``ζp = width_hz/(2 f_hz)``,
  ``ζz = ζp · 10^(depth_db/20)``);
- the current loop's first-order lag and the servo's pure delay, the
  :class:`~drivefreq.models.effects.CurrentLoopLag` and
  :class:`~drivefreq.models.effects.TimeDelay` of :mod:`drivefreq.models.effects`
  (the same blocks a fit finds in a plant; here they are part of the loop
  being designed).

Every element has ``response(f_hz)`` (or ``factor(f_hz)`` for the two
effects), complex, with ``s = j 2π f_hz`` and time dependence ``exp(+jωt)``.
:meth:`Controller.to_control` gives a python-control ``TransferFunction``;
only there is the delay replaced by a Padé approximation, every computation
of :mod:`drivefreq.design` uses the exact ``exp(-jωτ)`` (and the test rig's
closed loop, :mod:`drivefreq.measure.closed_loop`, the exact delay of a
digital drive).

The classes live here, with the models, because two layers use them: the
loop design (:mod:`drivefreq.design`, which re-exports them) and the test
rig, which closes the drive's velocity loop around a plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..lti import Rational
from .effects import CurrentLoopLag, TimeDelay, split_effect_spec

__all__ = [
    "VelocityPI",
    "Notch",
    "Controller",
    "CurrentLoopLag",
    "TimeDelay",
    "PADE_ORDER",
    "parse_controller",
    "CONTROLLER_KEYS",
]

#: Order of the Padé approximation of the delay in :meth:`Controller.to_control`
#: (3: phase error below 0.1° up to ``ωτ = 2``, i.e. to ``f = 1/(πτ)``, 637 Hz
#: for a 0.5 ms delay; 0.9° at ``ωτ = 3``).
PADE_ORDER = 3


def _positive_frequencies(f_hz: Any, what: str) -> np.ndarray:
    f = v.frequencies_hz("f_hz", f_hz)
    if np.any(f == 0):
        raise ParameterError(
            f"f_hz must not contain 0 Hz: {what} has infinite gain there; drop the line "
            "(FRF.between) or start the grid above 0"
        )
    return f


@dataclass(frozen=True, kw_only=True, eq=False)
class VelocityPI:
    """A velocity PI ``kp (1 + 1/(s ti)) = kp + ki/s``.

    Parameters
    ----------
    kp : float
        Proportional gain in A·s/rad (A per rad/s of velocity error), > 0.
    ti_s : float, optional
        Integral (reset) time in s, > 0. Give ``ti_s`` or ``ki``, not both;
        neither makes a P controller.
    ki : float, optional
        Integral gain in A/rad, >= 0 (``ki = kp/ti``; 0 is a P controller).

    Raises
    ------
    ParameterError
        If a gain is not finite and positive, or both ``ti_s`` and ``ki`` are given.

    Examples
    --------
    >>> pi = VelocityPI(kp=0.072, ti_s=0.159)
    >>> round(pi.integral_gain, 4), round(pi.corner_hz, 3)
    (0.4528, 1.001)
    """

    kp: float
    ti_s: float | None = None
    ki: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", v.positive("kp", self.kp, unit="A·s/rad"))
        if self.ti_s is not None and self.ki is not None:
            raise ParameterError(f"give ti_s or ki, not both (ti_s={self.ti_s!r}, ki={self.ki!r}); ki = kp/ti_s")
        if self.ti_s is not None:
            object.__setattr__(self, "ti_s", v.positive("ti_s", self.ti_s, unit="s"))
        if self.ki is not None:
            object.__setattr__(self, "ki", v.nonnegative("ki", self.ki, unit="A/rad"))

    @property
    def integral_gain(self) -> float:
        """``ki = kp/ti`` in A/rad (0 for a P controller)."""
        if self.ti_s is not None:
            return self.kp / self.ti_s
        return 0.0 if self.ki is None else self.ki

    @property
    def integral_time_s(self) -> float:
        """``ti = kp/ki`` in s (``inf`` for a P controller)."""
        ki = self.integral_gain
        return math.inf if ki == 0 else self.kp / ki

    @property
    def corner_hz(self) -> float:
        """The PI's corner ``1/(2π ti)`` in Hz, where its phase is -45° (0 for a P controller)."""
        return self.integral_gain / (2 * math.pi * self.kp)

    def rational(self) -> Rational:
        """``(kp s + ki)/s`` (``kp`` for a P controller)."""
        ki = self.integral_gain
        if ki == 0:
            return Rational(np.array([self.kp]), np.ones(1))
        return Rational(np.array([self.kp, ki]), np.array([1.0, 0.0]))

    def response(self, f_hz: Any) -> np.ndarray:
        """``kp + ki/(j 2π f_hz)`` in A·s/rad.

        Raises
        ------
        ParameterError
            If ``f_hz`` contains 0 and the PI integrates.
        """
        if self.integral_gain == 0:
            return np.full(v.frequencies_hz("f_hz", f_hz).shape, complex(self.kp))
        f = _positive_frequencies(f_hz, "a PI with integral action")
        return self.kp + self.integral_gain / (2j * np.pi * f)

    def describe(self) -> str:
        if self.integral_gain == 0:
            return f"P, kp {self.kp:.4g} A·s/rad"
        return f"PI, kp {self.kp:.4g} A·s/rad, ti {self.integral_time_s:.4g} s (corner {self.corner_hz:.3g} Hz)"

    def as_dict(self) -> dict[str, Any]:
        ti = self.integral_time_s
        return {"kp": self.kp, "ki": self.integral_gain, "ti_s": ti if math.isfinite(ti) else None}


@dataclass(frozen=True, kw_only=True, eq=False)
class Notch:
    """A second-order notch ``(s² + 2 ζz ω0 s + ω0²) / (s² + 2 ζp ω0 s + ω0²)``.

    Parameters
    ----------
    f_hz : float
        Centre frequency ``ω0/2π`` in Hz, > 0; the gain there is the depth.
    width_hz : float
        Width in Hz, > 0: ``2 ζp f_hz``, the distance between the -3 dB points
        of the infinitely deep notch with the same poles (for a finite depth
        the -3 dB points lie closer together or do not exist).
    depth_db : float
        Gain at ``f_hz`` in dB, ``20 log10(ζz/ζp)``, <= 0 (0 is no notch).
        DC and high-frequency gains are 1.

    Raises
    ------
    ParameterError
        If ``f_hz`` or ``width_hz`` is not finite and > 0, or ``depth_db`` is
        not finite and <= 0 dB.

    Examples
    --------
    >>> n = Notch.from_damping(9.61, zeta_zero=0.29, zeta_pole=1.0)
    >>> round(n.width_hz, 2), round(n.depth_db, 2)
    (19.22, -10.75)
    >>> round(float(abs(n.response(9.61)[0])), 3)
    0.29
    """

    f_hz: float
    width_hz: float
    depth_db: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "f_hz", v.positive("f_hz", self.f_hz, unit="Hz"))
        object.__setattr__(self, "width_hz", v.positive("width_hz", self.width_hz, unit="Hz"))
        depth = v.real_scalar("depth_db", self.depth_db, unit="dB")
        if depth > 0:
            raise ParameterError(f"depth_db={depth!r} must be <= 0 dB (a notch attenuates; 0 dB is no notch)")
        object.__setattr__(self, "depth_db", depth)

    @classmethod
    def from_damping(cls, f_hz: float, *, zeta_zero: float, zeta_pole: float) -> Notch:
        """The notch with zero damping ``ζz`` and pole damping ``ζp`` at ``f_hz``.

        Raises
        ------
        ParameterError
            If ``zeta_pole`` is not > 0, or ``zeta_zero`` not in ``[0, zeta_pole]``
            (0 is the infinitely deep notch, which has no finite depth in dB).
        """
        zp = v.positive("zeta_pole", zeta_pole)
        zz = v.in_range("zeta_zero", zeta_zero, 0.0, zp, lo_open=True)
        return cls(
            f_hz=f_hz, width_hz=2.0 * zp * v.positive("f_hz", f_hz, unit="Hz"), depth_db=20.0 * math.log10(zz / zp)
        )

    @property
    def zeta_pole(self) -> float:
        """``ζp = width_hz / (2 f_hz)``."""
        return self.width_hz / (2.0 * self.f_hz)

    @property
    def zeta_zero(self) -> float:
        """``ζz = ζp · 10^(depth_db/20)``."""
        return self.zeta_pole * 10.0 ** (self.depth_db / 20.0)

    def rational(self) -> Rational:
        w = 2 * math.pi * self.f_hz
        return Rational(np.array([1.0, 2 * self.zeta_zero * w, w * w]), np.array([1.0, 2 * self.zeta_pole * w, w * w]))

    def response(self, f_hz: Any) -> np.ndarray:
        """Complex gain at ``f_hz`` (dimensionless)."""
        return self.rational().response(v.frequencies_hz("f_hz", f_hz))

    def describe(self) -> str:
        return f"notch {self.f_hz:.4g} Hz, width {self.width_hz:.3g} Hz, depth {self.depth_db:.3g} dB"

    def as_dict(self) -> dict[str, float]:
        return {
            "f_hz": self.f_hz,
            "width_hz": self.width_hz,
            "depth_db": self.depth_db,
            "zeta_zero": self.zeta_zero,
            "zeta_pole": self.zeta_pole,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class Controller:
    """Velocity PI, notches, current-loop lag and delay in series: velocity error → motor current.

    Parameters
    ----------
    pi : VelocityPI
        The velocity PI.
    notches : tuple of Notch
        Notch filters (none by default), in series.
    current_loop : CurrentLoopLag, optional
        First-order lag of the current loop (bandwidth ``fc_hz``); None: ideal.
    delay : TimeDelay, optional
        Sampling and computation delay ``exp(-s τ)``; None: no delay.

    Raises
    ------
    ParameterError
        If an element has the wrong type.

    Examples
    --------
    >>> c = Controller(pi=VelocityPI(kp=0.072, ti_s=0.16), delay=TimeDelay(delay_s=5e-4))
    >>> c.describe()
    'PI, kp 0.072 A·s/rad, ti 0.16 s (corner 0.995 Hz); delay 0.5 ms'
    """

    pi: VelocityPI
    notches: tuple[Notch, ...] = ()
    current_loop: CurrentLoopLag | None = None
    delay: TimeDelay | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.pi, VelocityPI):
            raise ParameterError(f"pi must be a VelocityPI, got {type(self.pi).__name__}")
        notches = (self.notches,) if isinstance(self.notches, Notch) else tuple(self.notches)
        for n in notches:
            if not isinstance(n, Notch):
                raise ParameterError(f"notches must be Notch objects, got {type(n).__name__}")
        object.__setattr__(self, "notches", notches)
        if self.current_loop is not None and not isinstance(self.current_loop, CurrentLoopLag):
            raise ParameterError(
                f"current_loop must be a CurrentLoopLag (fc_hz=...) or None, got {type(self.current_loop).__name__}"
            )
        if self.delay is not None and not isinstance(self.delay, TimeDelay):
            raise ParameterError(f"delay must be a TimeDelay (delay_s=...) or None, got {type(self.delay).__name__}")

    def with_notch(self, notch: Notch) -> Controller:
        """A copy with *notch* added after the existing notches."""
        return Controller(pi=self.pi, notches=self.notches + (notch,), current_loop=self.current_loop, delay=self.delay)

    def with_pi(self, pi: VelocityPI) -> Controller:
        """A copy with another PI (same filters, lag and delay)."""
        return Controller(pi=pi, notches=self.notches, current_loop=self.current_loop, delay=self.delay)

    def filters_response(self, f_hz: Any) -> np.ndarray:
        """Product of everything but the PI (notches, lag, delay) at ``f_hz``."""
        f = v.frequencies_hz("f_hz", f_hz)
        out = np.ones(f.shape, complex)
        for n in self.notches:
            out = out * n.response(f)
        for e in (self.current_loop, self.delay):
            if e is not None:
                out = out * e.factor(f)
        return out

    def response(self, f_hz: Any) -> np.ndarray:
        """``C(j 2π f_hz)`` in A·s/rad: PI × notches × lag × exact delay."""
        return self.pi.response(f_hz) * self.filters_response(f_hz)

    def to_control(self, *, pade_order: int = PADE_ORDER) -> Any:
        """The controller as a :class:`control.TransferFunction` (s in rad/s; imports python-control).

        The delay, if any, becomes a Padé approximation of order *pade_order*
        (``control.pade``); this is the only place where it is approximated.
        """
        import control

        order = v.positive_int("pade_order", pade_order)
        rationals = [self.pi.rational(), *(n.rational() for n in self.notches)]
        if self.current_loop is not None:
            rationals.append(self.current_loop.rational())
        g = rationals[0]
        for r in rationals[1:]:
            g = g * r
        tf = g.to_control()
        if self.delay is not None and self.delay.delay_s > 0:
            tf = tf * control.tf(*control.pade(self.delay.delay_s, order))
        return tf

    def describe(self) -> str:
        """One line: ``PI, kp … ; notch … ; current loop … Hz; delay … ms``."""
        parts = [self.pi.describe(), *(n.describe() for n in self.notches)]
        if self.current_loop is not None:
            parts.append(f"current loop {self.current_loop.fc_hz:.4g} Hz")
        if self.delay is not None:
            parts.append(f"delay {self.delay.delay_s * 1e3:.4g} ms")
        return "; ".join(parts)

    def as_dict(self) -> dict[str, Any]:
        return {
            "pi": self.pi.as_dict(),
            "notches": [n.as_dict() for n in self.notches],
            "current_loop_hz": None if self.current_loop is None else self.current_loop.fc_hz,
            "delay_s": None if self.delay is None else self.delay.delay_s,
        }


#: The keys of :func:`parse_controller` (the CLI's ``--closed-loop``) and their units.
CONTROLLER_KEYS: dict[str, str] = {
    "kp": "A·s/rad",
    "ti_s": "s",
    "ki": "A/rad",
    "notch_hz": "Hz",
    "notch_width_hz": "Hz",
    "notch_depth_db": "dB",
    "current_loop_hz": "Hz",
    "delay_s": "s",
}


def parse_controller(text: str) -> Controller:
    """A :class:`Controller` from ``kp=…,ti_s=…[,notch_hz=…,notch_width_hz=…,notch_depth_db=…][,…]``.

    Keys (:data:`CONTROLLER_KEYS`): ``kp`` (required) with ``ti_s`` or
    ``ki`` (neither: a P controller) for the :class:`VelocityPI`;
    ``notch_hz`` with ``notch_width_hz`` and ``notch_depth_db`` for one
    :class:`Notch`; ``current_loop_hz`` for the :class:`CurrentLoopLag`;
    ``delay_s`` for the :class:`TimeDelay`. Numbers as in the effect syntax
    (read by :func:`~drivefreq.models.effects.split_effect_spec`).

    Examples
    --------
    >>> parse_controller("kp=0.05,ti_s=0.1,notch_hz=9.6,notch_width_hz=8,notch_depth_db=-20").describe()
    'PI, kp 0.05 A·s/rad, ti 0.1 s (corner 1.59 Hz); notch 9.6 Hz, width 8 Hz, depth -20 dB'

    Raises
    ------
    ParameterError
        An item that is not ``key=value`` with a number, an unknown or
        repeated key, ``kp`` missing, a notch key without the other two, or
        a value the element refuses.
    """
    try:
        _, values = split_effect_spec(f"velocity-loop:{text}" if isinstance(text, str) else text)
    except ParameterError as exc:
        raise exc.reworded(
            str(exc)
            .replace("effect 'velocity-loop': ", "")
            .replace("effect specification is empty; use NAME[:key=value,...]", "the controller is empty")
        ) from None
    unknown = [k for k in values if k not in CONTROLLER_KEYS]
    if unknown:
        raise ParameterError(f"unknown controller key {unknown[0]!r}; use {', '.join(CONTROLLER_KEYS)}")
    if "kp" not in values:
        raise ParameterError(f"the controller needs kp (A·s/rad), e.g. kp=0.05,ti_s=0.1; got {text!r}")
    notch_keys = ("notch_hz", "notch_width_hz", "notch_depth_db")
    given = [k for k in notch_keys if k in values]
    if given and len(given) < 3:
        raise ParameterError(f"a notch needs {', '.join(notch_keys)} together; got only {', '.join(given)}")
    notches = (
        (Notch(f_hz=values["notch_hz"], width_hz=values["notch_width_hz"], depth_db=values["notch_depth_db"]),)
        if given
        else ()
    )
    lag = CurrentLoopLag(fc_hz=values["current_loop_hz"]) if "current_loop_hz" in values else None
    delay = TimeDelay(delay_s=values["delay_s"]) if "delay_s" in values else None
    pi = VelocityPI(kp=values["kp"], ti_s=values.get("ti_s"), ki=values.get("ki"))
    return Controller(pi=pi, notches=notches, current_loop=lag, delay=delay)
