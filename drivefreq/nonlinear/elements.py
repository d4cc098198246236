"""Nonlinear elements of the drive, each with its describing functions.

Good, Sweet & Strobel (1985), section "Nonlinear Models", Fig. 8: the current
(torque) limiter, viscous plus Coulomb friction on both inertias, and the
stiffening spring of the harmonic drive. Backlash (clearance, seed ``000_…``)
is here too, although the paper found it negligible on its robot.

Every element is a small frozen dataclass of physical parameters with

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

__all__ = ["Saturation", "Friction", "CubicSpring", "PiecewiseLinearSpring", "Backlash"]

_SQRT_2_PI = math.sqrt(2.0 / math.pi)


def _levels(name: str, value: Any) -> np.ndarray:
    """Amplitudes or RMS values: finite, >= 0, any shape (float ndarray)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a real number or an array of them") from None
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}={value!r} must be finite")
    if np.any(arr < 0):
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
        fs = fc if self.breakaway_torque is None else v.nonnegative("breakaway_torque", self.breakaway_torque,
                                                                     unit="N·m")
        if fs < fc:
            raise ParameterError(f"breakaway_torque={fs!r} must be >= coulomb_torque={fc!r} N·m")
        vs = self.stribeck_velocity
        if fs > fc:
            if vs is None:
                raise ParameterError(f"stribeck_velocity is required (> 0 rad/s) when breakaway_torque={fs!r} "
                                     f"exceeds coulomb_torque={fc!r}")
            vs = v.positive("stribeck_velocity", vs, unit="rad/s")
        elif vs is not None:
            vs = v.positive("stribeck_velocity", vs, unit="rad/s")
        object.__setattr__(self, "viscous_damping", b)
        object.__setattr__(self, "coulomb_torque", fc)
        object.__setattr__(self, "breakaway_torque", fs)
        object.__setattr__(self, "stribeck_velocity", vs)

    @property
    def has_stribeck(self) -> bool:
        """True when the static friction exceeds the Coulomb friction."""
        return self.breakaway_torque > self.coulomb_torque  # type: ignore[operator]

    def kinetic_torque(self, speed: Any) -> np.ndarray:
        """Magnitude of the dry (non-viscous) friction at speed ``|v|`` > 0, N·m."""
        s = np.abs(np.asarray(speed, dtype=float))
        fc, fs = self.coulomb_torque, float(self.breakaway_torque)  # type: ignore[arg-type]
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
        with np.errstate(divide="ignore", over="ignore"):
            inv = np.where(a > 0, 1.0 / np.where(a > 0, a, 1.0), np.inf)
        dry = self.coulomb_torque
        out = self.viscous_damping + (4.0 / np.pi) * dry * inv if dry > 0 else self.viscous_damping + 0.0 * a
        if self.has_stribeck:
            extra = (4.0 / np.pi) * (float(self.breakaway_torque) - dry) * inv  # type: ignore[arg-type]
            out = out + extra * _stribeck_j(a / self.stribeck_velocity)
        return np.asarray(out, dtype=complex)

    def ridf(self, rms: Any) -> np.ndarray:
        """Equivalent viscous damping for a Gaussian velocity of RMS ``σ`` (N·m·s/rad)."""
        from scipy.special import erfcx

        s = _levels("rms", rms)
        with np.errstate(divide="ignore", over="ignore"):
            inv = np.where(s > 0, 1.0 / np.where(s > 0, s, 1.0), np.inf)
        out = self.viscous_damping + _SQRT_2_PI * self.coulomb_torque * inv if self.coulomb_torque > 0 \
            else self.viscous_damping + 0.0 * s
        if self.has_stribeck:
            z = s / self.stribeck_velocity
            bracket = 1.0 - z * math.sqrt(math.pi / 2.0) * erfcx(z / math.sqrt(2.0))
            out = out + _SQRT_2_PI * (float(self.breakaway_torque) - self.coulomb_torque) * inv * bracket  # type: ignore[arg-type]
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
    zs = np.where(z[small] < 1e-200, 0.0, z[small])     # scipy's Struve function fails on denormals
    out[small] = 1.0 - (np.pi / 2.0) * (iv(1, zs) - modstruve(1, zs))
    zl = z[~small]
    if zl.size:
        top = np.minimum(np.pi / 2.0, 60.0 / zl)[..., None]
        theta = 0.5 * top * (_GL_X + 1.0)
        s = np.sin(theta)
        out[~small] = 0.5 * top[..., 0] * np.sum(_GL_W * s * np.exp(-zl[..., None] * s), axis=-1)
    return out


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
        object.__setattr__(self, "linear_stiffness", v.positive("linear_stiffness", self.linear_stiffness,
                                                                unit="N·m/rad"))
        object.__setattr__(self, "cubic_stiffness", v.nonnegative("cubic_stiffness", self.cubic_stiffness,
                                                                  unit="N·m/rad³"))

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
        object.__setattr__(self, "inner_stiffness", v.nonnegative("inner_stiffness", self.inner_stiffness,
                                                                  unit="N·m/rad"))
        object.__setattr__(self, "outer_stiffness", v.positive("outer_stiffness", self.outer_stiffness,
                                                               unit="N·m/rad"))
        object.__setattr__(self, "breakpoint_twist", v.positive("breakpoint_twist", self.breakpoint_twist,
                                                                unit="rad"))

    @property
    def linear_stiffness(self) -> float:
        """Small-twist stiffness ``k1`` (N·m/rad)."""
        return self.inner_stiffness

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
                n = complex(self.sidf(sig * math.sqrt(2.0 * u)))
                return (n.real if k == 0 else n.imag) * u * math.exp(-u)

            re = quad(part, u0, u0 + 60.0, args=(0,), epsabs=0, epsrel=1e-12, limit=200)[0]
            im = quad(part, u0, u0 + 60.0, args=(1,), epsabs=0, epsrel=1e-12, limit=200)[0]
            out[idx] = re + 1j * im
        return out
