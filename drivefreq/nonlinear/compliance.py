"""The harmonic drive's compliance and clearance: hardening springs and backlash.

Good, Sweet & Strobel (1985), Fig. 8 element (A), the stiffening spring of the
harmonic drive, as a cubic or a two-slope characteristic; and backlash (seed
``000_…``, clearance in flexible joints), which the paper found negligible but
users may want to test. Same interface as :mod:`drivefreq.nonlinear.elements`
(``evaluate``, ``sidf``, ``ridf``; springs also ``potential``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from .elements import _levels, _ratio, _sat_sidf_unit

__all__ = ["CubicSpring", "PiecewiseLinearSpring", "Backlash"]


@dataclass(frozen=True, kw_only=True, eq=False)
class CubicSpring:
    """Hardening spring ``T(x) = k1·x + k3·x³`` (torque for twist ``x``).

    Parameters
    ----------
    linear_stiffness : float
        ``k1`` (the small-twist value of the paper's ``k``), N·m/rad, > 0.
    cubic_stiffness : float
        ``k3 >= 0`` (hardening), N·m/rad³.

    Notes
    -----
    SIDF ``N(A) = k1 + ¾ k3 A²`` (reference sheet §5); RIDF
    ``N(σ) = k1 + 3 k3 σ²`` (``E[x⁴] = 3σ⁴``). Both are >= k1.
    """

    linear_stiffness: float
    cubic_stiffness: float = 0.0
    input_unit: ClassVar[str] = "rad"
    output_unit: ClassVar[str] = "N·m"

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "linear_stiffness", v.positive("linear_stiffness", self.linear_stiffness, unit="N·m/rad")
        )
        object.__setattr__(
            self, "cubic_stiffness", v.nonnegative("cubic_stiffness", self.cubic_stiffness, unit="N·m/rad³")
        )

    @property
    def is_linear(self) -> bool:
        """True without the cubic term (describing functions ``k1`` at any amplitude)."""
        return self.cubic_stiffness == 0

    def evaluate(self, x: Any) -> np.ndarray:
        """Spring torque ``k1 x + k3 x³``."""
        x = np.asarray(x, dtype=float)
        return self.linear_stiffness * x + self.cubic_stiffness * x**3

    def potential(self, x: Any) -> np.ndarray:
        """Stored energy ``k1 x²/2 + k3 x⁴/4`` in J."""
        x = np.asarray(x, dtype=float)
        return 0.5 * self.linear_stiffness * x**2 + 0.25 * self.cubic_stiffness * x**4

    def sidf(self, amplitude: Any) -> np.ndarray:
        """Equivalent stiffness ``k1 + ¾ k3 A²`` for twist amplitude ``A`` (N·m/rad)."""
        a = _levels("amplitude", amplitude)
        return (self.linear_stiffness + 0.75 * self.cubic_stiffness * a**2).astype(complex)

    def ridf(self, rms: Any) -> np.ndarray:
        """Equivalent stiffness ``k1 + 3 k3 σ²`` for a Gaussian twist of RMS ``σ`` (N·m/rad)."""
        s = _levels("rms", rms)
        return self.linear_stiffness + 3.0 * self.cubic_stiffness * s**2

    def _spec(self) -> tuple[str, float, float, float]:
        return ("cubic", self.linear_stiffness, self.cubic_stiffness, 0.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class PiecewiseLinearSpring:
    """Two-slope spring: stiffness ``k1`` for ``|x| <= xb``, ``k2`` beyond.

    ``T(x) = k2·x + (k1 − k2)·clip(x, −xb, xb)``, continuous. The harmonic
    drive catalogues give their stiffness curves in this form; with
    ``k1 = 0`` it is a clearance (dead zone of half-width ``xb``), which is
    what a backlash in series with the drive's compliance amounts to.

    Parameters
    ----------
    inner_stiffness : float
        ``k1 >= 0``, N·m/rad.
    outer_stiffness : float
        ``k2 > 0``, N·m/rad (``k2 > k1`` hardens).
    breakpoint_twist : float
        ``xb > 0``, rad.

    Notes
    -----
    SIDF ``N(A) = k2 + (k1 − k2)·Nsat(A; xb)`` and RIDF
    ``N(σ) = k2 + (k1 − k2)·erf(xb/(σ√2))``, from the saturation's.
    """

    inner_stiffness: float
    outer_stiffness: float
    breakpoint_twist: float
    input_unit: ClassVar[str] = "rad"
    output_unit: ClassVar[str] = "N·m"

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "inner_stiffness", v.nonnegative("inner_stiffness", self.inner_stiffness, unit="N·m/rad")
        )
        object.__setattr__(self, "outer_stiffness", v.positive("outer_stiffness", self.outer_stiffness, unit="N·m/rad"))
        object.__setattr__(self, "breakpoint_twist", v.positive("breakpoint_twist", self.breakpoint_twist, unit="rad"))

    @property
    def linear_stiffness(self) -> float:
        """Small-twist stiffness ``k1`` (N·m/rad)."""
        return self.inner_stiffness

    @property
    def is_linear(self) -> bool:
        """True when both slopes are equal (describing functions ``k1`` at any amplitude)."""
        return self.inner_stiffness == self.outer_stiffness

    def evaluate(self, x: Any) -> np.ndarray:
        """Spring torque."""
        x = np.asarray(x, dtype=float)
        xb = self.breakpoint_twist
        return self.outer_stiffness * x + (self.inner_stiffness - self.outer_stiffness) * np.clip(x, -xb, xb)

    def potential(self, x: Any) -> np.ndarray:
        """Stored energy (J)."""
        x = np.asarray(x, dtype=float)
        xb, k1, k2 = self.breakpoint_twist, self.inner_stiffness, self.outer_stiffness
        inner = np.minimum(np.abs(x), xb)
        excess = np.abs(x) - inner
        return 0.5 * k1 * inner**2 + k1 * xb * excess + 0.5 * k2 * excess**2

    def sidf(self, amplitude: Any) -> np.ndarray:
        """Equivalent stiffness for twist amplitude ``A`` (N·m/rad)."""
        a = _levels("amplitude", amplitude)
        k1, k2 = self.inner_stiffness, self.outer_stiffness
        return (k2 + (k1 - k2) * _sat_sidf_unit(_ratio(self.breakpoint_twist, a))).astype(complex)

    def ridf(self, rms: Any) -> np.ndarray:
        """Equivalent stiffness for a Gaussian twist of RMS ``σ`` (N·m/rad)."""
        from scipy.special import erf

        s = _levels("rms", rms)
        k1, k2 = self.inner_stiffness, self.outer_stiffness
        return k2 + (k1 - k2) * erf(_ratio(self.breakpoint_twist, s) / math.sqrt(2.0))

    def _spec(self) -> tuple[str, float, float, float]:
        return ("piecewise", self.inner_stiffness, self.outer_stiffness, self.breakpoint_twist)


@dataclass(frozen=True, kw_only=True, eq=False)
class Backlash:
    """Backlash (play) of total width ``2b``: the output follows the input only when pushed.

    ``y`` stays constant while ``|x − y| < b`` and moves with ``x`` (unit
    slope) at contact, ``y = x ∓ b``. An element with memory: the output
    depends on the input's history, and its SIDF has a phase lag.

    Parameters
    ----------
    half_width : float
        ``b > 0``, half the clearance, in the input unit (rad for a gear).

    Notes
    -----
    SIDF (Gelb & Vander Velde, ch. 2, backlash), ``β = b/A``, zero for ``A <= b``::

        Re N = (1/π) [π/2 + asin(1 − 2β) + 2 (1 − 2β) sqrt(β (1 − β))]
        Im N = −(4/π) β (1 − β)

    RIDF: backlash has memory, so ``E[x f(x)]`` depends on the input's
    spectrum, not only on its RMS. :meth:`ridf` gives the narrow-band value:
    a Gaussian process concentrated near one frequency is a sine with a
    slowly varying Rayleigh-distributed amplitude, so
    ``N(σ) = ∫ N_sidf(A) · A³/(2σ⁴) · e^{−A²/(2σ²)} dA`` (complex). For
    memoryless elements this average equals ``E[x f(x)]/σ²`` exactly (a
    property the tests check), so it is the natural extension.
    """

    half_width: float
    input_unit: ClassVar[str] = "rad"
    output_unit: ClassVar[str] = "rad"

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_width", v.positive("half_width", self.half_width, unit="rad"))

    def evaluate(self, x: Any, *, initial_output: Any = 0.0) -> np.ndarray:
        """Play operator along the last axis of ``x``, starting from ``initial_output``.

        ``y[n] = clip(y[n-1], x[n] − b, x[n] + b)`` with ``y[-1] = initial_output``
        (exact for piecewise-monotone sampled inputs).
        """
        x = np.asarray(x, dtype=float)
        if x.ndim == 0:
            x = x[None]
        b = self.half_width
        y = np.empty_like(x)
        prev = np.broadcast_to(np.asarray(initial_output, dtype=float), x.shape[:-1]).copy()
        for n in range(x.shape[-1]):
            prev = np.minimum(np.maximum(prev, x[..., n] - b), x[..., n] + b)
            y[..., n] = prev
        return y

    def sidf(self, amplitude: Any) -> np.ndarray:
        """Complex describing function (phase lag), 0 for ``A <= b``."""
        a = _levels("amplitude", amplitude)
        with np.errstate(divide="ignore"):
            beta = np.where(a > self.half_width, self.half_width / np.where(a > 0, a, 1.0), 1.0)
        re = (np.pi / 2 + np.arcsin(1.0 - 2.0 * beta) + 2.0 * (1.0 - 2.0 * beta) * np.sqrt(beta * (1.0 - beta))) / np.pi
        im = -(4.0 / np.pi) * beta * (1.0 - beta)
        return re + 1j * im

    def ridf(self, rms: Any) -> np.ndarray:
        """Narrow-band Gaussian describing function (complex); see Notes."""
        from scipy.integrate import quad

        s = _levels("rms", rms)
        out = np.empty(s.shape, dtype=complex)
        for idx, sig in np.ndenumerate(s):
            if sig == 0:
                out[idx] = 0.0
                continue
            # A = σ sqrt(2u): the Rayleigh weight A³/(2σ⁴) e^{-A²/2σ²} dA becomes u e^{-u} du
            u0 = 0.5 * (self.half_width / sig) ** 2

            def part(u: float, k: int) -> float:
                n = complex(self.sidf(sig * math.sqrt(2.0 * u)))  # noqa: B023 - integrated at once
                return (n.real if k == 0 else n.imag) * u * math.exp(-u)

            re = quad(part, u0, u0 + 60.0, args=(0,), epsabs=0, epsrel=1e-12, limit=200)[0]
            im = quad(part, u0, u0 + 60.0, args=(1,), epsabs=0, epsrel=1e-12, limit=200)[0]
            out[idx] = re + 1j * im
        return out
