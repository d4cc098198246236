"""Nonlinear elements of the drive, each with its describing functions: limiter and friction.

Good, Sweet & Strobel (1985), section "Nonlinear Models", Fig. 8: the current
(torque) limiter and viscous plus Coulomb friction on both inertias are here;
the stiffening spring of the harmonic drive and backlash (clearance, seed
``000_…``, which the paper found negligible on its robot) are in
:mod:`drivefreq.nonlinear.compliance`. All share one interface:

a small frozen dataclass of physical parameters with

``evaluate(x)``
    the time-domain characteristic, vectorized over any array shape (the
    backlash, which has memory, runs along the last axis);
``sidf(amplitude)``
    the sinusoidal-input describing function ``N(A)``: for ``x = A sin ωt``
    the first harmonic of the output is ``Im(N(A)·A·e^{jωt})``, i.e.
    ``N = (b1 + j a1)/A`` with ``y ≈ a1 cos ωt + b1 sin ωt`` (complex; only
    the backlash has an imaginary part, a phase lag);
``ridf(rms)``
    the Gaussian random-input describing function, the equivalent gain
    ``E[x·f(x)]/σ²`` for a zero-mean Gaussian input of standard deviation
    ``σ = rms`` (Booton's statistical linearization): what a random-excitation
    FRF at that level sees.

Amplitudes and RMS values are in the element's input unit (``input_unit``);
``N`` has the unit ``output_unit/input_unit``. Friction acts on velocity, so
its describing functions are equivalent viscous dampings (N·m·s/rad).

References
----------
A. Gelb, W. E. Vander Velde, *Multiple-Input Describing Functions and
Nonlinear System Design*, McGraw-Hill 1968, ch. 2 (sinusoidal input) and
ch. 3 (Gaussian input) — the standard formulas used below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["Saturation", "Friction"]

_SQRT_2_PI = math.sqrt(2.0 / math.pi)


def _levels(name: str, value: Any) -> np.ndarray:
    """Amplitudes or RMS values: finite, >= 0, any shape (float ndarray)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number or an array of them") from None
    if not np.isfinite(arr).all():
        raise ParameterError(f"{name}={value!r} must be finite")
    if (arr < 0).any():
        bad = arr[arr < 0].ravel()[0]
        raise ParameterError(f"{name}={float(bad)!r} must be >= 0")
    return arr


def _sat_sidf_unit(ratio: np.ndarray) -> np.ndarray:
    """SIDF of a unit-slope saturation as a function of ``limit/A`` (>= 0)."""
    r = np.minimum(ratio, 1.0)
    return (2.0 / np.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r))


def _ratio(limit: float, amplitude: np.ndarray) -> np.ndarray:
    """``limit/A`` with ``A = 0`` mapped to ``inf`` (inside the linear range)."""
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(amplitude > 0, limit / np.where(amplitude > 0, amplitude, 1.0), np.inf)


@dataclass(frozen=True, kw_only=True, eq=False)
class Saturation:
    """Saturation (the current limiter): ``y = slope · clip(x, -limit, limit)``.

    Parameters
    ----------
    limit : float
        Input level where the output saturates, in the input unit (> 0); for
        the current limiter the current limit in A.
    slope : float
        Gain inside the linear range (> 0), default 1.

    Notes
    -----
    SIDF (Gelb & Vander Velde eq. 2.3-13 form, reference sheet §5), ``r = δ/A``::

        N(A) = slope                                        A <= δ
        N(A) = slope · (2/π) [asin r + r sqrt(1 - r²)]      A >  δ

    RIDF: ``N = slope · erf(δ / (σ √2))``.
    """

    limit: float
    slope: float = 1.0
    input_unit: str = "A"
    output_unit: str = "A"

    def __post_init__(self) -> None:
        object.__setattr__(self, "limit", v.positive("limit", self.limit, unit=self.input_unit))
        object.__setattr__(self, "slope", v.positive("slope", self.slope))

    def evaluate(self, x: Any) -> np.ndarray:
        """``slope · clip(x, -limit, limit)``."""
        return self.slope * np.clip(np.asarray(x, dtype=float), -self.limit, self.limit)

    def sidf(self, amplitude: Any) -> np.ndarray:
        """Sinusoidal-input describing function, in ``(0, slope]``."""
        a = _levels("amplitude", amplitude)
        return (self.slope * _sat_sidf_unit(_ratio(self.limit, a))).astype(complex)

    def ridf(self, rms: Any) -> np.ndarray:
        """Gaussian random-input describing function ``slope · erf(δ/(σ√2))``."""
        from scipy.special import erf

        s = _levels("rms", rms)
        return self.slope * erf(_ratio(self.limit, s) / math.sqrt(2.0))


@dataclass(frozen=True, kw_only=True, eq=False)
class Friction:
    """Viscous plus Coulomb friction, optionally with the Stribeck (Tustin) term.

    ``T(v) = B·v + sgn(v)·[Fc + (Fs − Fc)·exp(−|v|/vs)]`` for ``v ≠ 0``, the
    friction torque (opposing motion) at velocity ``v``; seed ``002_…``
    (Quach & Liu, Tustin's model). At ``v = 0`` the torque is set-valued,
    anything in ``[−Fs, Fs]`` (sticking); the simulator resolves it exactly,
    :meth:`evaluate` returns 0 there.

    Parameters
    ----------
    viscous_damping : float
        ``B`` (the viscous part of the paper's ``Bm`` or ``Bl``), N·m·s/rad, >= 0.
    coulomb_torque : float
        ``Fc``, kinetic (Coulomb) friction torque, N·m, >= 0.
    breakaway_torque : float, optional
        ``Fs >= Fc``, static friction (stiction), N·m. Default ``Fc`` (plain
        Coulomb friction, no Stribeck term).
    stribeck_velocity : float, optional
        ``vs > 0`` in rad/s, how fast the friction falls from ``Fs`` to ``Fc``;
        required when ``Fs > Fc``.

    Notes
    -----
    The describing functions are equivalent viscous dampings (N·m·s/rad) for a
    velocity amplitude ``V`` or a velocity RMS ``σ``::

        SIDF  N(V) = B + 4 Fc/(π V) + 4 (Fs−Fc)/(π V) · J(V/vs)
        RIDF  N(σ) = B + sqrt(2/π) Fc/σ
                       + sqrt(2/π) (Fs−Fc)/σ · [1 − (σ/vs) sqrt(π/2) erfcx(σ/(vs √2))]

    with ``J(z) = ∫₀^{π/2} sin θ e^{−z sin θ} dθ = 1 − (π/2)[I₁(z) − L₁(z)]``
    (modified Bessel and Struve functions, DLMF 11.5.4). ``4Fc/(πV)`` is the
    reference sheet's Coulomb SIDF; ``N → ∞`` as the amplitude goes to 0.
    """

    viscous_damping: float = 0.0
    coulomb_torque: float = 0.0
    breakaway_torque: float | None = None
    stribeck_velocity: float | None = None
    input_unit: ClassVar[str] = "rad/s"
    output_unit: ClassVar[str] = "N·m"

    def __post_init__(self) -> None:
        b = v.nonnegative("viscous_damping", self.viscous_damping, unit="N·m·s/rad")
        fc = v.nonnegative("coulomb_torque", self.coulomb_torque, unit="N·m")
        fs = (
            fc
            if self.breakaway_torque is None
            else v.nonnegative("breakaway_torque", self.breakaway_torque, unit="N·m")
        )
        if fs < fc:
            raise ParameterError(f"breakaway_torque={fs!r} must be >= coulomb_torque={fc!r} N·m")
        vs = self.stribeck_velocity
        if fs > fc:
            if vs is None:
                raise ParameterError(
                    f"stribeck_velocity is required (> 0 rad/s) when breakaway_torque={fs!r} "
                    f"exceeds coulomb_torque={fc!r}"
                )
            vs = v.positive("stribeck_velocity", vs, unit="rad/s")
        elif vs is not None:
            vs = v.positive("stribeck_velocity", vs, unit="rad/s")
        object.__setattr__(self, "viscous_damping", b)
        object.__setattr__(self, "coulomb_torque", fc)
        object.__setattr__(self, "breakaway_torque", fs)
        object.__setattr__(self, "stribeck_velocity", vs)

    @property
    def _fs(self) -> float:
        """``Fs``, N·m (``__post_init__`` has already put ``Fc`` for None)."""
        fs = self.breakaway_torque
        return self.coulomb_torque if fs is None else fs

    @property
    def has_stribeck(self) -> bool:
        """True when the static friction exceeds the Coulomb friction."""
        return self._fs > self.coulomb_torque

    @property
    def is_linear(self) -> bool:
        """True for purely viscous friction (its describing functions are ``B`` at any amplitude)."""
        return self.coulomb_torque == 0 and not self.has_stribeck

    def kinetic_torque(self, speed: Any) -> np.ndarray:
        """Magnitude of the dry (non-viscous) friction at speed ``|v|`` > 0, N·m."""
        s = np.abs(np.asarray(speed, dtype=float))
        fc, fs = self.coulomb_torque, self._fs
        if not self.has_stribeck:
            return np.full_like(s, fc)
        return fc + (fs - fc) * np.exp(-s / self.stribeck_velocity)

    def evaluate(self, x: Any) -> np.ndarray:
        """Friction torque at velocity ``x`` (rad/s); 0 at exactly zero velocity."""
        vel = np.asarray(x, dtype=float)
        return self.viscous_damping * vel + np.sign(vel) * self.kinetic_torque(vel)

    def sidf(self, amplitude: Any) -> np.ndarray:
        """Equivalent viscous damping for a sinusoidal velocity of amplitude ``V`` (N·m·s/rad)."""
        a = _levels("amplitude", amplitude)
        dry = self.coulomb_torque
        with np.errstate(divide="ignore", over="ignore"):  # inf at A = 0, and for A next to 0
            inv = 1.0 / a
            out = self.viscous_damping + (4.0 / np.pi) * dry * inv if dry > 0 else self.viscous_damping + 0.0 * a
            if self.has_stribeck:
                extra = (4.0 / np.pi) * (self._fs - dry) * inv
                out = out + extra * _stribeck_j(a / self.stribeck_velocity)
        return np.asarray(out, dtype=complex)

    def ridf(self, rms: Any) -> np.ndarray:
        """Equivalent viscous damping for a Gaussian velocity of RMS ``σ`` (N·m·s/rad)."""
        s = _levels("rms", rms)
        with np.errstate(divide="ignore", over="ignore"):  # inf at σ = 0, and for σ next to 0
            inv = 1.0 / s
            out = (
                self.viscous_damping + _SQRT_2_PI * self.coulomb_torque * inv
                if self.coulomb_torque > 0
                else self.viscous_damping + 0.0 * s
            )
            if self.has_stribeck:
                from scipy.special import erfcx

                z = s / self.stribeck_velocity
                bracket = 1.0 - z * math.sqrt(math.pi / 2.0) * erfcx(z / math.sqrt(2.0))
                out = out + _SQRT_2_PI * (self._fs - self.coulomb_torque) * inv * bracket
        return np.asarray(out, dtype=float)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _stribeck_j(z: np.ndarray) -> np.ndarray:
    """``J(z) = ∫₀^{π/2} sin θ · exp(−z sin θ) dθ`` for z >= 0.

    Closed form ``1 − (π/2)(I₁(z) − L₁(z))`` up to z = 2 (beyond, the
    cancellation between the growing I₁ and L₁ costs digits); there,
    64-point Gauss–Legendre on
    ``[0, min(π/2, 60/z)]`` (the rest is below e^{-38} relative).
    """
    from scipy.special import iv, modstruve

    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    small = z <= 2.0
    zs = np.where(z[small] < 1e-200, 0.0, z[small])  # scipy's Struve function fails on denormals
    out[small] = 1.0 - (np.pi / 2.0) * (iv(1, zs) - modstruve(1, zs))
    zl = z[~small]
    if zl.size:
        top = np.minimum(np.pi / 2.0, 60.0 / zl)[..., None]
        theta = 0.5 * top * (_GL_X + 1.0)
        s = np.sin(theta)
        out[~small] = 0.5 * top[..., 0] * np.sum(_GL_W * s * np.exp(-zl[..., None] * s), axis=-1)
    return out
