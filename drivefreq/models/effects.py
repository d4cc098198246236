"""Linear effects that a drive model can miss, and models with effects added.

Each effect is a small physically parameterized block that multiplies every
response from the ``current`` input (it sits in the current → torque path):

``structural-mode`` (:class:`StructuralMode`)
    A lightly damped sway/yaw-like mode seen at the motor: an anti-resonance
    followed by a resonance (a collocated absorber),
    ``[(s/wa)² + 2ζ s/wa + 1] / [(s/wr)² + 2ζ s/wr + 1]`` with
    ``wr = 2π f_hz`` and ``wa = wr / sqrt(1 + strength)``. DC gain 1.
``time-delay`` (:class:`TimeDelay`)
    Sampling and computation delay of a digital servo, ``exp(-s τ)``.
``current-loop-lag`` (:class:`CurrentLoopLag`)
    Finite current-loop bandwidth (armature inductance; the arm-plus-actuator
    model of Lewis et al., seed 001): ``1 / (s/(2π fc) + 1)``.

:class:`WithEffects` wraps any :class:`~drivefreq.models._base.LinearModel`
with a tuple of effects. :func:`parse_effect` reads the CLI syntax
``NAME:key=value,key=value`` (e.g. ``structural-mode:f_hz=14,zeta=0.04``).
"""

from __future__ import annotations

import math
from dataclasses import MISSING, Field, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode, Rational

__all__ = [
    "EffectInterface",
    "Effect",
    "StructuralMode",
    "TimeDelay",
    "CurrentLoopLag",
    "LINEAR_EFFECTS",
    "WithEffects",
    "parse_effect",
    "split_effect_spec",
    "format_effect",
]


class EffectInterface:
    """What every effect — linear here, nonlinear in :mod:`drivefreq.analysis.nonlinear` — declares (mixin)."""

    name: ClassVar[str] = ""
    explanation: ClassVar[str] = ""
    #: parameter name -> unit
    units: ClassVar[dict[str, str]] = {}
    #: parameter name -> (lower, upper) bound used when the parameter is fitted
    #: (inside the validity range of the constructor).
    bounds: ClassVar[dict[str, tuple[float, float]]] = {}
    #: parameters fitted on a logarithmic scale (positive, spanning decades)
    log_parameters: ClassVar[tuple[str, ...]] = ()
    #: parameter -> the parameter whose start value it takes when a start does not give it
    start_like: ClassVar[dict[str, str]] = {}
    #: every effect is a dataclass (its fields are its parameters)
    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def parameters(self) -> dict[str, float]:
        """Parameter name -> value (SI; frequencies in Hz)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    def describe(self) -> str:
        """One line with the fitted numbers, e.g. ``structural mode at 14.6 Hz, ζ 0.04``."""
        return self.name


class Effect(EffectInterface):
    """Common interface of the linear effects (mixin): a factor on the current → output responses."""

    def factor(self, f_hz: Any) -> np.ndarray:  # pragma: no cover - abstract
        """Complex factor that multiplies the current → output responses."""
        raise NotImplementedError

    def rational(self) -> Rational | None:
        """The factor as a rational transfer function, or None (a delay)."""
        return None


@dataclass(frozen=True, kw_only=True, eq=False)
class StructuralMode(Effect):
    """A resonance/anti-resonance pair seen at the motor (``structural-mode``).

    Parameters
    ----------
    f_hz : float
        Resonance frequency in Hz, > 0.
    zeta : float
        Damping ratio of the resonance, in (0, 1).
    strength : float
        ``(f_res/f_anti)² - 1`` (> 0): the modal mass ratio of an absorber
        that would produce the pair; 0.1 puts the anti-resonance 4.7 % below
        the resonance.
    zeta_anti : float, optional
        Damping ratio of the anti-resonance, in (0, 1); default ``zeta``.
        The two are not tied in general: for an absorber of mass ``m`` on a
        body of mass ``M`` with a damper ``c`` the zero's ``2ζ_a ω_a = c/m``
        and the pole's ``2ζ ω_r = c(1/m + 1/M)``, and a mode of a distributed
        structure has its own modal damping at each; fitted separately, so a
        pair measured well above the noise is matched at both notches.

    The factor at the motor is ``[(s/ω_a)² + 2ζ_a s/ω_a + 1]/[(s/ω_r)² + 2ζ s/ω_r + 1]``
    (unit gain at DC and at high frequency: the mode redistributes the
    response around the pair and leaves the rigid-body asymptotes alone).
    """

    f_hz: float
    zeta: float = 0.05
    strength: float = 0.1
    zeta_anti: float | None = None

    name: ClassVar[str] = "structural-mode"
    explanation: ClassVar[str] = (
        "A lightly damped structural mode (like the forearm sway or yaw) couples into the drive and shows "
        "at the motor as an extra anti-resonance/resonance pair."
    )
    units: ClassVar[dict[str, str]] = {"f_hz": "Hz", "zeta": "1", "strength": "1", "zeta_anti": "1"}
    # Fitting bounds (chosen): damping 1e-4 … 0.95 covers every lightly to
    # heavily damped mode; strength 1e-4 … 100 puts the anti-resonance from
    # 0.005 % to 90 % below the resonance.
    bounds: ClassVar[dict[str, tuple[float, float]]] = {
        "f_hz": (1e-3, 1e6),
        "zeta": (1e-4, 0.95),
        "strength": (1e-4, 100.0),
        "zeta_anti": (1e-4, 0.95),
    }
    log_parameters: ClassVar[tuple[str, ...]] = ("f_hz", "zeta", "strength", "zeta_anti")
    start_like: ClassVar[dict[str, str]] = {"zeta_anti": "zeta"}

    def __post_init__(self) -> None:
        object.__setattr__(self, "f_hz", v.positive("f_hz", self.f_hz, unit="Hz"))
        object.__setattr__(self, "zeta", v.in_range("zeta", self.zeta, 0.0, 1.0, lo_open=True, hi_open=True))
        object.__setattr__(self, "strength", v.positive("strength", self.strength))
        za = self.zeta if self.zeta_anti is None else self.zeta_anti
        object.__setattr__(self, "zeta_anti", v.in_range("zeta_anti", za, 0.0, 1.0, lo_open=True, hi_open=True))

    @property
    def f_anti_hz(self) -> float:
        """Anti-resonance frequency ``f_hz / sqrt(1 + strength)`` in Hz."""
        return self.f_hz / math.sqrt(1.0 + self.strength)

    def rational(self) -> Rational:
        wr = 2 * math.pi * self.f_hz
        wa = 2 * math.pi * self.f_anti_hz
        za = self.zeta if self.zeta_anti is None else self.zeta_anti  # set in __post_init__: never None here
        return Rational(np.array([1 / wa**2, 2 * za / wa, 1.0]), np.array([1 / wr**2, 2 * self.zeta / wr, 1.0]))

    def factor(self, f_hz: Any) -> np.ndarray:
        return self.rational().response(f_hz)

    def describe(self) -> str:
        return f"structural mode at {self.f_hz:.3g} Hz, ζ {self.zeta:.2g}"


@dataclass(frozen=True, kw_only=True, eq=False)
class TimeDelay(Effect):
    """A pure delay ``exp(-s delay_s)`` (``time-delay``).

    Parameters
    ----------
    delay_s : float
        Delay in seconds, >= 0.
    """

    delay_s: float

    name: ClassVar[str] = "time-delay"
    explanation: ClassVar[str] = (
        "The digital servo samples, computes and then applies the current command, so the response lags "
        "by a fixed time: a phase lag growing linearly with frequency at unchanged magnitude."
    )
    units: ClassVar[dict[str, str]] = {"delay_s": "s"}
    # Fitting bounds (chosen): 0 … 0.1 s, far beyond any servo's sampling and
    # computation delay; fitted on a linear scale so that 0 is reachable.
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"delay_s": (0.0, 0.1)}

    def __post_init__(self) -> None:
        object.__setattr__(self, "delay_s", v.nonnegative("delay_s", self.delay_s, unit="s"))

    def factor(self, f_hz: Any) -> np.ndarray:
        return np.exp(-2j * np.pi * np.asarray(f_hz, float) * self.delay_s)

    def describe(self) -> str:
        return f"time delay of {self.delay_s * 1e3:.3g} ms"


@dataclass(frozen=True, kw_only=True, eq=False)
class CurrentLoopLag(Effect):
    """First-order lag of the current loop ``1/(s/(2π fc_hz) + 1)`` (``current-loop-lag``).

    Parameters
    ----------
    fc_hz : float
        Current-loop bandwidth (-3 dB) in Hz, > 0.
    """

    fc_hz: float

    name: ClassVar[str] = "current-loop-lag"
    explanation: ClassVar[str] = (
        "The current loop is not ideal: armature inductance and a finite current-loop bandwidth make the "
        "torque lag the current command, adding roll-off and phase lag at high frequency."
    )
    units: ClassVar[dict[str, str]] = {"fc_hz": "Hz"}
    # Fitting bounds (chosen): 0.1 Hz … 1 MHz, any current-loop bandwidth.
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"fc_hz": (0.1, 1e6)}
    log_parameters: ClassVar[tuple[str, ...]] = ("fc_hz",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "fc_hz", v.positive("fc_hz", self.fc_hz, unit="Hz"))

    def rational(self) -> Rational:
        return Rational(np.array([1.0]), np.array([1.0 / (2 * math.pi * self.fc_hz), 1.0]))

    def factor(self, f_hz: Any) -> np.ndarray:
        return self.rational().response(f_hz)

    def describe(self) -> str:
        return f"current-loop lag with bandwidth {self.fc_hz:.3g} Hz"


#: The linear effects by CLI name.
LINEAR_EFFECTS: dict[str, type[Effect]] = {cls.name: cls for cls in (StructuralMode, TimeDelay, CurrentLoopLag)}


@dataclass(frozen=True, kw_only=True, eq=False)
class WithEffects:
    """A linear model with effects in its current path.

    Responses from ``current`` are the model's times the product of the
    effects' factors; responses from other inputs are the model's.

    Parameters
    ----------
    model : LinearModel
        Any drivefreq linear model.
    effects : tuple of Effect
        Applied in order (they commute).
    """

    model: Any
    effects: tuple[Effect, ...] = ()

    def __post_init__(self) -> None:
        effects = tuple(self.effects)
        for e in effects:
            if not isinstance(e, Effect):
                raise ParameterError(f"effects must be Effect objects, got {type(e).__name__}")
        object.__setattr__(self, "effects", effects)

    @property
    def structure(self) -> str:
        names = "+".join(e.name for e in self.effects)
        return f"{self.model.structure}+{names}" if names else self.model.structure

    @property
    def inputs(self) -> tuple[str, ...]:
        return self.model.inputs

    @property
    def outputs(self) -> tuple[str, ...]:
        return self.model.outputs

    def factor(self, f_hz: Any) -> np.ndarray:
        """Product of the effects' factors at ``f_hz``."""
        out = np.ones(np.shape(np.atleast_1d(f_hz)), complex)
        for e in self.effects:
            out = out * e.factor(f_hz)
        return out

    def frequency_response(self, f_hz: Any, *, output: str, input: str = "current") -> FRF:
        """As :meth:`LinearModel.frequency_response`, with the effects applied."""
        frf = self.model.frequency_response(f_hz, output=output, input=input)
        if input != "current" or not self.effects:
            return frf
        return frf.replace(h=frf.h * self.factor(frf.f_hz), metadata={"source": f"model:{self.structure}"})

    def rational(self, output: str, input: str = "current") -> Rational:
        """Rational transfer function; raises ParameterError if an effect is a delay."""
        g = self.model.rational(output, input)
        if input != "current":
            return g
        for e in self.effects:
            r = e.rational()
            if r is None:
                raise ParameterError(f"effect {e.name!r} is not rational; use frequency_response() instead")
            g = g * r
        return g

    def modes(self) -> tuple[Mode, ...]:
        return self.model.modes()


def split_effect_spec(text: str) -> tuple[str, dict[str, float]]:
    """Split ``NAME[:key=value,...]`` into the name and a dict of numbers.

    The one place that reads the CLI effect syntax; :func:`parse_effect`
    builds a linear effect from it, and callers that accept other effects
    (the nonlinear ones of :mod:`drivefreq.analysis`) or partial
    specifications (start values for a fit) use it directly. Keys are not
    checked against an effect here.

    Examples
    --------
    >>> split_effect_spec("structural-mode:f_hz=14,zeta=0.04")
    ('structural-mode', {'f_hz': 14.0, 'zeta': 0.04})

    Raises
    ------
    ParameterError
        An empty specification, an item that is not ``key=value``, a key
        given twice, or a value that is not a number.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError("effect specification is empty; use NAME[:key=value,...]")
    name, _, rest = text.strip().partition(":")
    name = name.strip()
    if not name:
        raise ParameterError(f"effect specification {text!r} has no name; use NAME[:key=value,...]")
    kwargs: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise ParameterError(f"effect {name!r}: {item!r} must be key=value")
        if key in kwargs:
            raise ParameterError(f"effect {name!r}: parameter {key!r} given twice")
        try:
            kwargs[key] = float(value)
        except ValueError:
            raise ParameterError(f"effect {name!r}: {key}={value.strip()!r} is not a number") from None
    return name, kwargs


def parse_effect(text: str) -> Effect:
    """Parse ``NAME[:key=value,...]`` into a linear effect.

    Examples
    --------
    >>> parse_effect("structural-mode:f_hz=14,zeta=0.04")
    StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)
    >>> parse_effect("time-delay:delay_s=0.002").delay_s
    0.002

    Raises
    ------
    ParameterError
        Unknown effect, unknown key, a value that is not a number, a missing
        required parameter, or a value out of range.
    """
    name, kwargs = split_effect_spec(text)
    cls = LINEAR_EFFECTS.get(name)
    if cls is None:
        raise ParameterError(f"effect {name!r} is not a linear effect; use one of {', '.join(LINEAR_EFFECTS)}")
    allowed = [f.name for f in fields(cls)]
    for key in kwargs:
        if key not in allowed:
            raise ParameterError(f"effect {name!r} has no parameter {key!r}; use {', '.join(allowed)}")
    try:
        return cls(**kwargs)
    except TypeError:
        missing = [f.name for f in fields(cls) if f.name not in kwargs and f.default is MISSING]
        raise ParameterError(f"effect {name!r} needs {', '.join(missing)} (e.g. {name}:{missing[0]}=...)") from None


def format_effect(effect: Effect) -> str:
    """The CLI syntax of an effect (inverse of :func:`parse_effect`)."""
    params = ",".join(f"{k}={val!r}" for k, val in effect.parameters().items())
    return f"{effect.name}:{params}"
