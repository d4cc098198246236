"""Sensor models of the simulated test rig (Good, Sweet & Strobel 1985, §6 of the reference sheet).

The paper recorded motor current, motor velocity from a tachometer and arm
motion from an integrated accelerometer. Each sensor here names its
channel, the quantity it measures and its imperfections. Noise is white at
the sample rate (standard deviation given), drawn from the rig's ``rng``;
it is added after the anti-alias filter, i.e. it stands for the converter
and the sensor's broadband noise, already limited to ``fs/2``.
Quantization rounds to a multiple of the step, the last operation.

The default noise levels are zero; the CLI's levels are choices stated in
:mod:`drivefreq.cli`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import _validate as v
from .. import lti, quantities
from ..chain import LeakyIntegration, SensorElement
from ..errors import ParameterError

__all__ = ["CurrentSensor", "Tachometer", "Accelerometer", "Sensor"]


def _name(name: object) -> str:
    if not isinstance(name, str) or not name.strip() or name != name.strip() or "," in name or name.startswith("-"):
        raise ParameterError(
            f"sensor name={name!r} must be non-empty, without commas, surrounding spaces or a leading '-'"
        )
    return name


def _step(name: str, value: float | None) -> float | None:
    return None if value is None else v.positive(name, value)


def _quantize(x: np.ndarray, step: float | None) -> np.ndarray:
    """Round *x* in place to multiples of *step* (no-op for None)."""
    if step is not None:
        np.divide(x, step, out=x)
        np.round(x, out=x)
        x *= step
    return x


@dataclass(frozen=True, kw_only=True, eq=False)
class CurrentSensor:
    """Measured motor current (quantity ``current``).

    Parameters
    ----------
    name : str
        Channel name, default ``i_meas``.
    noise_a : float
        Standard deviation of white noise in A, >= 0.
    quantization_a : float, optional
        Converter step in A.
    """

    name: str = "i_meas"
    noise_a: float = 0.0
    quantization_a: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "noise_a", v.nonnegative("noise_a", self.noise_a, unit="A"))
        object.__setattr__(self, "quantization_a", _step("quantization_a", self.quantization_a))

    @property
    def quantity(self) -> str:
        return "current"

    @property
    def noise_sd(self) -> float:
        """Standard deviation of the white noise (A)."""
        return self.noise_a

    def chain(self) -> tuple[SensorElement, ...]:
        """The sensor's dynamics between the quantity and its reading: none."""
        return ()

    def finish(self, x: np.ndarray, white: np.ndarray | None, *, fs_hz: float) -> np.ndarray:
        """Noise (*white*: white noise samples with standard deviation ``noise_sd``, or None) and
        quantization on the true current *x*.

        *x* is modified in place.
        """
        if white is not None:
            x += white
        return _quantize(x, self.quantization_a)


@dataclass(frozen=True, kw_only=True, eq=False)
class Tachometer:
    """Motor velocity from a tachometer (quantity ``motor-velocity``).

    Parameters
    ----------
    name : str
        Channel name, default ``tach``.
    noise_rad_s : float
        Standard deviation of white noise in rad/s, >= 0.
    ripple_fraction : float
        Commutator ripple: the reading is multiplied by
        ``1 + ripple_fraction · sin(ripple_per_rev · θm)``, with ``θm`` the
        motor angle (integrated from the true velocity).
    ripple_per_rev : int
        Ripple cycles per motor revolution (commutator segments).
    quantization_rad_s : float, optional
        Converter step in rad/s.
    """

    name: str = "tach"
    noise_rad_s: float = 0.0
    ripple_fraction: float = 0.0
    ripple_per_rev: int = 0
    quantization_rad_s: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "noise_rad_s", v.nonnegative("noise_rad_s", self.noise_rad_s, unit="rad/s"))
        object.__setattr__(self, "ripple_fraction", v.in_range("ripple_fraction", self.ripple_fraction, 0.0, 1.0))
        if self.ripple_fraction and not self.ripple_per_rev:
            raise ParameterError("ripple_fraction > 0 needs ripple_per_rev >= 1 (ripple cycles per revolution)")
        if self.ripple_per_rev:
            object.__setattr__(self, "ripple_per_rev", v.positive_int("ripple_per_rev", self.ripple_per_rev))
        object.__setattr__(self, "quantization_rad_s", _step("quantization_rad_s", self.quantization_rad_s))

    @property
    def quantity(self) -> str:
        return "motor-velocity"

    @property
    def noise_sd(self) -> float:
        """Standard deviation of the white noise (rad/s)."""
        return self.noise_rad_s

    def chain(self) -> tuple[SensorElement, ...]:
        """The sensor's dynamics between the quantity and its reading: none (the ripple is not linear)."""
        return ()

    def finish(self, x: np.ndarray, white: np.ndarray | None, *, fs_hz: float) -> np.ndarray:
        """Ripple, noise (*white*: samples with standard deviation ``noise_sd``) and quantization on the
        true velocity *x* (modified in place)."""
        if self.ripple_fraction:
            theta = np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) / fs_hz)])
            x *= 1.0 + self.ripple_fraction * np.sin(self.ripple_per_rev * theta)
        if white is not None:
            x += white
        return _quantize(x, self.quantization_rad_s)


@dataclass(frozen=True, kw_only=True, eq=False)
class Accelerometer:
    """Arm motion from an accelerometer, integrated to velocity or angle.

    The accelerometer measures the acceleration of ``location`` plus white
    noise and a constant bias. Recording ``velocity`` or ``angle``
    integrates it once or twice; each integration is a drift-removing
    ("leaky") integrator ``1/(s + 2π highpass_hz)``, so the recorded signal
    is the true one times ``(jω/(jω + 2π highpass_hz))^m`` (m = number of
    integrations) and a bias gives a constant offset instead of a ramp.

    Parameters
    ----------
    name : str
        Channel name, default ``accel``.
    location : str
        ``load``, ``motor``, ``base``, ``wrist``, ... (see
        :mod:`drivefreq.quantities`).
    record : {"angle", "velocity", "acceleration"}
        What the channel holds (``angle`` means displacement for the
        translational locations ``wrist`` and ``sway``).
    noise : float
        Standard deviation of the acceleration noise (rad/s² or m/s²).
    bias : float
        Constant acceleration offset (same unit).
    highpass_hz : float
        Corner of each leaky integrator in Hz (> 0; a choice, default
        0.2 Hz, a decade below the lowest line analysed in a typical test).
    quantization : float, optional
        Converter step in the unit of the recorded quantity.
    """

    name: str = "accel"
    location: str = "load"
    record: Literal["angle", "velocity", "acceleration"] = "angle"
    noise: float = 0.0
    bias: float = 0.0
    highpass_hz: float = 0.2
    quantization: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        if self.location not in quantities.OUTPUT_LOCATIONS:
            raise ParameterError(f"location={self.location!r} must be one of {', '.join(quantities.OUTPUT_LOCATIONS)}")
        v.choice("record", self.record, ("angle", "velocity", "acceleration"))
        object.__setattr__(self, "noise", v.nonnegative("noise", self.noise))
        object.__setattr__(self, "bias", v.real_scalar("bias", self.bias))
        object.__setattr__(self, "highpass_hz", v.positive("highpass_hz", self.highpass_hz, unit="Hz"))
        object.__setattr__(self, "quantization", _step("quantization", self.quantization))

    @property
    def integrations(self) -> int:
        """Number of leaky integrations (0, 1 or 2)."""
        return {"acceleration": 0, "velocity": 1, "angle": 2}[self.record]

    @property
    def quantity(self) -> str:
        """Quantity of the recorded channel, e.g. ``load-angle`` or ``wrist-displacement``."""
        return quantities.with_order(f"{self.location}-acceleration", 2 - self.integrations)

    @property
    def noise_sd(self) -> float:
        """Standard deviation of the white acceleration noise."""
        return self.noise

    def finish(self, x: np.ndarray, white: np.ndarray | None, *, fs_hz: float) -> np.ndarray:
        """Bias and noise (*white*: acceleration noise with standard deviation ``noise_sd``), both
        through the integrators, then quantization, on the true reading *x*."""
        if white is not None or self.bias:
            raw = np.full(x.size, self.bias)
            if white is not None:
                raw += white
            x += lti.simulate_foh(lti.rational_ss(*self.integrator()), raw, fs_hz=fs_hz)[0]
        return _quantize(x, self.quantization)

    def chain(self) -> tuple[LeakyIntegration, ...]:
        """The sensor's dynamics against the quantity it records: one :class:`~drivefreq.LeakyIntegration` a
        integration (the reading is the ideal integral times ``s/(s + ωh)`` for each)."""
        return (LeakyIntegration(f_hz=self.highpass_hz),) * self.integrations

    def integrator(self) -> tuple[np.ndarray, np.ndarray]:
        """``(num, den)`` of the integration filter ``1/(s + ωh)^m`` (highest power first): its elements' product."""
        num, den = np.ones(1), np.ones(1)
        for e in self.chain():
            n_e, d_e = e.integrator()
            num, den = np.polymul(num, n_e), np.polymul(den, d_e)
        return num, den


#: Any of the sensor models.
Sensor = CurrentSensor | Tachometer | Accelerometer
