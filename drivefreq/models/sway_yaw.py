"""The forearm sway/yaw sub-system: a rigid forearm on a compliant support.

Good, Sweet & Strobel (1985), "Structural Modes", eq. 6–7, Fig. 4, 6, 7.
The forearm (with the contributions of the upper arm) is one rigid body of
mass ``M`` and inertia ``I_G = M r²`` about its centre of mass ``G``. It is
held at the elastic centre ``O`` of the upper-arm linkage, which lies on the
base rotation axis, by a lateral spring/damper ``(k_x, c_x)`` and a torsional
spring/damper ``(k_z, c_z)``. ``c`` is the distance O→G and ``a`` the
distance O→wrist. The input is the base rotation ``θ_b``; the degrees of
freedom are the sway ``x`` (lateral displacement of O) and the yaw ``θ``
(absolute rotation of the forearm about a vertical axis)::

    T = ½ M (ẋ + c θ̇)² + ½ M r² θ̇²
    V = ½ k_x x² + ½ k_z (θ − θ_b)²
    R = ½ c_x ẋ² + ½ c_z (θ̇ − θ̇_b)²                    (dissipation function)

    M_q = [[M, M c], [M c, M (c² + r²)]],   C_q = diag(c_x, c_z),   K_q = diag(k_x, k_z)
    M_q q̈ + C_q q̇ + K_q q = [0, k_z θ_b + c_z θ̇_b],   q = (x, θ)

Nondimensional form (the paper's): ``p = s/ω0`` with ``ω0 = sqrt(k_z/(M a²))``,
``x̄ = x/a``, ``c̄ = c/a``, ``r̄ = r/a``, ``B = c_z/sqrt(k_z M a²)``,
``K = a² k_x/k_z``, ``A = a² c_x/c_z``::

    D      = r̄² p⁴ + B[1 + A(c̄²+r̄²)] p³ + [1 + A B² + K(c̄²+r̄²)] p² + B(A+K) p + K
    θ/θ_b  = (Bp + 1)(p² + ABp + K) / D                                  (eq. 6)
    x̄/θ_b  = −c̄ p² (Bp + 1) / D                                          (eq. 6)
    X̄_i/θ_b = (Bp + 1)[(ȳ_i − c̄) p² + ȳ_i ABp + ȳ_i K] / D                (eq. 7)

where ``X_i = x + y_i θ`` is the lateral displacement of the station at
``y_i = a ȳ_i`` from O (``ȳ = 1`` is the wrist; ``ȳ < 0`` lies behind O, like
the rear elbow). Eq. 7 is written here multiplied out, so that it also holds
at ``ȳ = 0``; the paper's form is ``ȳ_i (Bp+1)[(1 − c̄/ȳ_i)p² + ABp + K]/D``.

Two classes share all of this:

- :class:`SwayYaw` — dimensional parameters (SI). Displacements in metres.
- :class:`SwayYawNondimensional` — the paper's ``c̄, r̄, B, K, A`` plus the
  reference frequency ``ω0``. Its displacement outputs are **divided by a**
  (``x̄ = x/a``, wrist ``X̄ = x̄ + θ``), although the FRF vocabulary labels them
  ``m``; its time axis is physical (``s`` in rad/s, ``f_hz`` in Hz) through
  ``ω0``; :meth:`SwayYawNondimensional.natural_frequencies` is in units of ω0.

Both are :class:`~drivefreq.models.LinearModel` s with input ``base-angle``
(rad) and native outputs ``sway-displacement``, ``yaw-angle`` and
``wrist-displacement`` (their velocities and accelerations follow by ``s``).
Modes are named by strain energy: ``sway`` stores most of its strain energy
in the lateral spring ``k_x``, ``yaw`` in the torsional spring ``k_z``.

:data:`FOREARM_SWAY_YAW` is the reference sheet's parameter set
(``c̄ = 0.5, r̄ = 0.424, B = 0.106, K = 1.062, A = 0.982``, ``ω0 = 88 rad/s``),
which gives the paper's dimensionless natural frequencies 0.9 and 2.7 and
damping ratios 0.045 and 0.14.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode, Rational
from ._base import LinearModel
from ._mechanical import classify_modes

__all__ = ["SwayYaw", "SwayYawNondimensional", "FOREARM_SWAY_YAW", "SWAY_YAW_SYMBOLS"]

#: The paper's symbol for each parameter field (dimensional and nondimensional).
SWAY_YAW_SYMBOLS: dict[str, str] = {
    "mass": "M",
    "radius_of_gyration": "r",
    "offset_cm": "c",
    "length_wrist": "a",
    "stiffness_lateral": "k_x",
    "damping_lateral": "c_x",
    "stiffness_torsional": "k_z",
    "damping_torsional": "c_z",
    "offset_cm_ratio": "c̄",
    "radius_of_gyration_ratio": "r̄",
    "torsional_damping_number": "B",
    "lateral_stiffness_ratio": "K",
    "lateral_damping_ratio": "A",
    "reference_frequency_hz": "ω0/2π",
}

_UNITS: dict[str, str] = {
    "mass": "kg",
    "radius_of_gyration": "m",
    "offset_cm": "m",
    "length_wrist": "m",
    "stiffness_lateral": "N/m",
    "damping_lateral": "N·s/m",
    "stiffness_torsional": "N·m/rad",
    "damping_torsional": "N·m·s/rad",
}

_ND_UNITS: dict[str, str] = {
    "offset_cm_ratio": "1",
    "radius_of_gyration_ratio": "1",
    "torsional_damping_number": "1",
    "lateral_stiffness_ratio": "1",
    "lateral_damping_ratio": "1",
    "reference_frequency_hz": "Hz",
}


def _p_to_s(coeffs: np.ndarray, omega0: float) -> np.ndarray:
    """Polynomial in ``p = s/ω0`` (highest power first) → polynomial in ``s``."""
    deg = len(coeffs) - 1
    return np.array([c / omega0 ** (deg - i) for i, c in enumerate(coeffs)])


class _SwayYawBase(LinearModel):
    """Shared algebra of the dimensional and nondimensional sway/yaw models."""

    inputs: ClassVar[tuple[str, ...]] = ("base-angle",)
    outputs: ClassVar[tuple[str, ...]] = ("sway-displacement", "yaw-angle", "wrist-displacement")
    states: ClassVar[tuple[str, ...]] = ("sway", "yaw", "sway_rate_shifted", "yaw_rate_shifted")

    # ---- provided by the subclasses
    def _physical(self) -> tuple[float, ...]:  # pragma: no cover
        """``(M, r, c, a, k_x, c_x, k_z, c_z)`` in SI (nondimensional: M = 1 kg, a = 1 m)."""
        raise NotImplementedError

    # ---- nondimensional numbers that always exist (AB instead of A: c_z may be 0)
    def _numbers(self) -> tuple[float, float, float, float, float, float]:
        """``(c̄, r̄, B, K, AB, ω0)``; ``AB = a² c_x/sqrt(k_z M a²)`` exists even for ``c_z = 0``."""
        m, r, c, a, kx, cx, kz, cz = self._physical()
        omega0 = math.sqrt(kz / (m * a * a))
        root = math.sqrt(kz * m * a * a)
        return c / a, r / a, cz / root, a * a * kx / kz, a * a * cx / root, omega0

    @property
    def omega0(self) -> float:
        """Reference frequency ``ω0 = sqrt(k_z/(M a²))`` in rad/s (``p = s/ω0``)."""
        return self._numbers()[5]

    @property
    def _length(self) -> float:
        """``a`` of the physical realization: the dimensional ``a``, or 1 (outputs are ``x/a``)."""
        return self._physical()[3]

    # ---- matrices
    def mechanical_matrices(self) -> dict[str, np.ndarray]:
        """Mass, damping and stiffness matrices of ``q = (x, θ)`` and the input vectors.

        Returns
        -------
        dict
            ``"mass"``, ``"damping"``, ``"stiffness"`` (2×2) and ``"input_stiffness"``,
            ``"input_damping"`` (length 2): ``M q̈ + C q̇ + K q = f_k θ_b + f_c θ̇_b``.
            SI units (for the nondimensional model: M = 1 kg, a = 1 m). Read-only.
        """
        m, r, c, a, kx, cx, kz, cz = self._physical()
        out = {
            "mass": np.array([[m, m * c], [m * c, m * (c * c + r * r)]]),
            "damping": np.diag([cx, cz]),
            "stiffness": np.diag([kx, kz]),
            "input_stiffness": np.array([0.0, kz]),
            "input_damping": np.array([0.0, cz]),
        }
        for arr in out.values():
            arr.setflags(write=False)
        return out

    def _abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # States (q, w) with w = q̇ − M⁻¹ f_c θ_b absorb the derivative of the input.
        mm = self.mechanical_matrices()
        mass, damp, stiff = mm["mass"], mm["damping"], mm["stiffness"]
        f0, f1 = mm["input_stiffness"], mm["input_damping"]
        g1 = np.linalg.solve(mass, f1)
        a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(mass, stiff), -np.linalg.solve(mass, damp)]])
        b = np.r_[g1, np.linalg.solve(mass, f0 - damp @ g1)].reshape(4, 1)
        cmat = np.array(
            [
                [1.0, 0.0, 0.0, 0.0],  # x
                [0.0, 1.0, 0.0, 0.0],  # θ
                [1.0, self._length, 0.0, 0.0],
            ]
        )  # x + a θ
        return a, b, cmat, np.zeros((3, 1))

    # ---- closed forms, eq. 6–7
    def characteristic_polynomial_p(self) -> np.ndarray:
        """Coefficients of ``D(p)`` (eq. 6), highest power of ``p`` first."""
        cb, rb, b, k, ab, _ = self._numbers()
        g2 = cb * cb + rb * rb
        return np.array([rb * rb, b + ab * g2, 1.0 + ab * b + k * g2, ab + k * b, k])

    def _station_num_p(self, ybar: float) -> np.ndarray:
        cb, _, b, k, ab, _ = self._numbers()
        return np.polymul([b, 1.0], [ybar - cb, ybar * ab, ybar * k])

    def rational_p(self, output: str) -> Rational:
        """Eq. 6–7 as functions of the nondimensional ``p = s/ω0``.

        Parameters
        ----------
        output : {"yaw-angle", "sway-displacement", "wrist-displacement"}
            ``θ/θ_b``, ``x̄/θ_b`` or ``X̄_wrist/θ_b`` — displacements divided by ``a``.

        Raises
        ------
        ParameterError
            For any other output.
        """
        cb, _, b, k, ab, _ = self._numbers()
        den = self.characteristic_polynomial_p()
        if output == "yaw-angle":
            num = np.polymul([b, 1.0], [1.0, ab, k])
        elif output == "sway-displacement":
            num = -cb * np.polymul([b, 1.0], [1.0, 0.0, 0.0])
        elif output == "wrist-displacement":
            num = self._station_num_p(1.0)
        else:
            raise ParameterError(
                f"output={output!r} has no eq. 6–7 form; use yaw-angle, sway-displacement or wrist-displacement"
            )
        return Rational(num, den)

    def _rational_native(self, i_out: int, i_in: int) -> Rational:
        g = self.rational_p(self.outputs[i_out])
        scale = 1.0 if i_out == 1 else self._length
        w0 = self.omega0
        return Rational(scale * _p_to_s(g.num, w0), _p_to_s(g.den, w0))

    def _check_station(self, station: Any) -> float:
        return v.real_scalar("station", station, unit=self._station_unit)

    _station_unit: ClassVar[str] = "m"

    def station_rational(self, station: float) -> Rational:
        """Lateral displacement at a station over base angle, ``X_i/θ_b`` (eq. 7), in ``s``.

        Parameters
        ----------
        station : float
            Distance ``y_i`` from O towards the wrist, in the model's length
            unit (m for :class:`SwayYaw`, ``ȳ = y/a`` for the nondimensional
            model); negative behind O. ``station = a`` (or 1) is the wrist.

        Returns
        -------
        Rational
            ``X_i/θ_b`` with ``s`` in rad/s; m/rad (or ``X/a`` per rad).
        """
        y = self._check_station(station)
        length = self._length
        w0 = self.omega0
        num = length * self._station_num_p(y / length)
        return Rational(_p_to_s(num, w0), _p_to_s(self.characteristic_polynomial_p(), w0))

    def station_response(self, f_hz: Any, station: float) -> FRF:
        """Frequency response of :meth:`station_rational` as an :class:`~drivefreq.FRF`.

        Evaluates the closed form (eq. 7), which stays accurate where the
        station barely moves (near a node, or ``x ∝ ω²`` at low frequency).

        The output quantity is ``station-displacement``; the station is in the
        metadata (``station_m``, in the model's length unit).
        """
        f = v.frequencies_hz("f_hz", f_hz)
        h = self.station_rational(station).response(f)
        y = self._check_station(station)
        return FRF(
            f_hz=f,
            h=h,
            input="base-angle",
            output="station-displacement",
            metadata={"source": f"model:{self.structure}", "station_m": repr(y)},
        )

    # ---- modes
    def _modal(self) -> list[Any]:
        mm = self.mechanical_matrices()
        springs = {
            "sway": (mm["stiffness"][0, 0], np.array([1.0, 0.0])),
            "yaw": (mm["stiffness"][1, 1], np.array([0.0, 1.0])),
        }
        return classify_modes(np.asarray(mm["mass"]), np.asarray(mm["damping"]), springs)

    def modes(self) -> tuple[Mode, ...]:
        """The ``sway`` and ``yaw`` modes (with the base held, ``θ_b = 0``), by frequency.

        ``f_hz`` and ``zeta`` come from the damped poles; ``shape`` is the
        undamped mode shape ``(x̄, θ)`` scaled to ``θ = 1``, i.e. ``(x̄/θ, 1)``
        with ``x̄ = x/a`` (``(1, 0)`` for a mode without yaw).
        """
        out = []
        a = self._physical()[3]
        for m in self._modal():
            xbar, th = m.shape[0] / a, m.shape[1]
            shape = (float(xbar / th), 1.0) if abs(th) > 1e-12 * abs(xbar) else (1.0, 0.0)
            out.append(
                Mode(
                    name=m.mode.name,
                    pole=m.mode.pole,
                    f_hz=m.mode.f_hz,
                    zeta=m.mode.zeta,
                    tau_s=m.mode.tau_s,
                    shape=shape,
                )
            )
        return tuple(out)

    def damping_ratios(self) -> dict[str, float]:
        """``{"sway": ζ, "yaw": ζ}`` of the damped poles."""
        return {m.name: float(m.zeta) for m in self.modes()}  # type: ignore[arg-type]  # both modes are damped pairs

    def mode_shapes(self) -> dict[str, float]:
        """Undamped mode shapes as ``x̄/θ = x/(a θ)`` (``inf`` for a pure sway mode)."""
        return {m.name: (m.shape[0] if m.shape[1] else math.inf) for m in self.modes()}  # type: ignore[index]  # modes() gives every mode a shape


_PAPER = "Good, Sweet & Strobel 1985, eq. 6–7"


@dataclass(frozen=True, kw_only=True, eq=False)
class SwayYaw(_SwayYawBase):
    """Forearm sway/yaw sub-system in SI units (paper eq. 6–7, Fig. 4).

    Parameters
    ----------
    mass : float
        ``M``, mass of the forearm (with the upper-arm contributions), kg, > 0.
    radius_of_gyration : float
        ``r``, radius of gyration about the centre of mass, ``I_G = M r²``, m, > 0.
    offset_cm : float
        ``c``, distance from the elastic centre O to the centre of mass G
        (towards the wrist positive), m, finite.
    length_wrist : float
        ``a``, distance from O to the wrist, m, > 0.
    stiffness_lateral : float
        ``k_x``, lateral stiffness at O, N/m, > 0.
    damping_lateral : float
        ``c_x``, lateral damping at O, N·s/m, >= 0.
    stiffness_torsional : float
        ``k_z``, torsional (yaw) stiffness between base and forearm, N·m/rad, > 0.
    damping_torsional : float
        ``c_z``, torsional damping between base and forearm, N·m·s/rad, >= 0.

    Notes
    -----
    Input ``base-angle`` (``θ_b``, rad). Outputs ``sway-displacement``
    (``x``, m), ``yaw-angle`` (``θ``, rad, absolute), ``wrist-displacement``
    (``x + a θ``, m); :meth:`station_rational` gives any station (eq. 7).
    :meth:`nondimensional` gives the paper's form and ``ω0``.

    Examples
    --------
    >>> arm = FOREARM_SWAY_YAW.dimensional(mass=4.0, length_wrist=1.0)
    >>> {k: round(f, 1) for k, f in arm.natural_frequencies().items()}   # Hz
    {'sway': 12.6, 'yaw': 37.8}
    """

    mass: float
    radius_of_gyration: float
    offset_cm: float
    length_wrist: float
    stiffness_lateral: float
    damping_lateral: float
    stiffness_torsional: float
    damping_torsional: float

    structure: ClassVar[str] = "sway-yaw"
    units: ClassVar[dict[str, str]] = _UNITS

    def __post_init__(self) -> None:
        for name in ("mass", "radius_of_gyration", "length_wrist", "stiffness_lateral", "stiffness_torsional"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit=_UNITS[name]))
        for name in ("damping_lateral", "damping_torsional"):
            object.__setattr__(self, name, v.nonnegative(name, getattr(self, name), unit=_UNITS[name]))
        object.__setattr__(self, "offset_cm", v.real_scalar("offset_cm", self.offset_cm, unit="m"))

    def _physical(self) -> tuple[float, ...]:
        return (
            self.mass,
            self.radius_of_gyration,
            self.offset_cm,
            self.length_wrist,
            self.stiffness_lateral,
            self.damping_lateral,
            self.stiffness_torsional,
            self.damping_torsional,
        )

    def parameters(self) -> dict[str, float]:
        """Field name → value (SI), in declaration order."""
        return {name: float(getattr(self, name)) for name in _UNITS}

    @property
    def inertia_about_axis(self) -> float:
        """``M (c² + r²)``: inertia of the forearm about the base axis through O, kg·m²."""
        return self.mass * (self.offset_cm**2 + self.radius_of_gyration**2)

    def natural_frequencies(self) -> dict[str, float]:
        """``{"sway": f, "yaw": f}`` in Hz, ``|p|/2π`` of the damped poles."""
        return {m.name: float(m.f_hz) for m in self.modes()}  # type: ignore[arg-type]  # both modes are pairs

    def nondimensional(self) -> SwayYawNondimensional:
        """The paper's nondimensional form (``c̄, r̄, B, K, A`` and ``ω0``).

        Raises
        ------
        ParameterError
            If ``c_z = 0`` but ``c_x > 0``: then ``A = a² c_x/c_z`` is infinite.
            (With both zero, ``A = 0``.)
        """
        cb, rb, b, k, ab, omega0 = self._numbers()
        if b == 0.0:
            if ab != 0.0:
                raise ParameterError(
                    f"damping_torsional=0 with damping_lateral={self.damping_lateral!r} > 0 "
                    "has no nondimensional form: A = a² c_x/c_z is infinite"
                )
            a_ratio = 0.0
        else:
            a_ratio = ab / b
        return SwayYawNondimensional(
            offset_cm_ratio=cb,
            radius_of_gyration_ratio=rb,
            torsional_damping_number=b,
            lateral_stiffness_ratio=k,
            lateral_damping_ratio=a_ratio,
            reference_frequency_hz=omega0 / (2 * math.pi),
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class SwayYawNondimensional(_SwayYawBase):
    """Forearm sway/yaw sub-system in the paper's nondimensional form (eq. 6–7).

    Parameters
    ----------
    offset_cm_ratio : float
        ``c̄ = c/a``, finite.
    radius_of_gyration_ratio : float
        ``r̄ = r/a``, > 0.
    torsional_damping_number : float
        ``B = c_z/sqrt(k_z M a²)``, >= 0.
    lateral_stiffness_ratio : float
        ``K = a² k_x/k_z``, > 0.
    lateral_damping_ratio : float
        ``A = a² c_x/c_z``, >= 0 (the ratio of two dampings, not a ζ).
    reference_frequency_hz : float
        ``ω0/2π`` with ``ω0 = sqrt(k_z/(M a²))``, Hz, > 0. It only sets the time
        scale of :meth:`rational`, :meth:`frequency_response` and ``Mode.f_hz``.

    Notes
    -----
    Displacement outputs are nondimensional: ``sway-displacement`` is
    ``x̄ = x/a`` and ``wrist-displacement`` is ``X̄ = x̄ + θ`` (the FRF vocabulary
    still labels them ``m``). :meth:`rational_p` gives eq. 6–7 in ``p``;
    :meth:`natural_frequencies` is in units of ω0. Build it from the paper's
    symbols with :meth:`from_paper`; :meth:`dimensional` gives SI parameters
    for a chosen mass and length.
    """

    offset_cm_ratio: float
    radius_of_gyration_ratio: float
    torsional_damping_number: float
    lateral_stiffness_ratio: float
    lateral_damping_ratio: float
    reference_frequency_hz: float

    structure: ClassVar[str] = "sway-yaw (nondimensional)"
    units: ClassVar[dict[str, str]] = _ND_UNITS
    _station_unit: ClassVar[str] = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset_cm_ratio", v.real_scalar("offset_cm_ratio", self.offset_cm_ratio))
        for name in ("radius_of_gyration_ratio", "lateral_stiffness_ratio"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name)))
        for name in ("torsional_damping_number", "lateral_damping_ratio"):
            object.__setattr__(self, name, v.nonnegative(name, getattr(self, name)))
        object.__setattr__(
            self, "reference_frequency_hz", v.positive("reference_frequency_hz", self.reference_frequency_hz, unit="Hz")
        )

    @classmethod
    def from_paper(
        cls,
        *,
        cbar: float,
        rbar: float,
        B: float,
        K: float,
        A: float,  # noqa: N803
        omega0: float,
    ) -> SwayYawNondimensional:
        """From the paper's symbols; ``omega0`` in rad/s (the paper's 88 rad/s)."""
        w0 = v.positive("omega0", omega0, unit="rad/s")
        return cls(
            offset_cm_ratio=cbar,
            radius_of_gyration_ratio=rbar,
            torsional_damping_number=B,
            lateral_stiffness_ratio=K,
            lateral_damping_ratio=A,
            reference_frequency_hz=w0 / (2 * math.pi),
        )

    def symbols(self) -> dict[str, float]:
        """``{"cbar", "rbar", "B", "K", "A", "omega0"}`` (``omega0`` in rad/s)."""
        return {
            "cbar": self.offset_cm_ratio,
            "rbar": self.radius_of_gyration_ratio,
            "B": self.torsional_damping_number,
            "K": self.lateral_stiffness_ratio,
            "A": self.lateral_damping_ratio,
            "omega0": self.omega0,
        }

    def parameters(self) -> dict[str, float]:
        """Field name → value, in declaration order."""
        return {name: float(getattr(self, name)) for name in _ND_UNITS}

    def _physical(self) -> tuple[float, ...]:
        # the dimensional model with M = 1 kg and a = 1 m: then x = x̄ exactly
        w0 = 2 * math.pi * self.reference_frequency_hz
        b = self.torsional_damping_number
        return (
            1.0,
            self.radius_of_gyration_ratio,
            self.offset_cm_ratio,
            1.0,
            self.lateral_stiffness_ratio * w0 * w0,
            self.lateral_damping_ratio * b * w0,
            w0 * w0,
            b * w0,
        )

    def natural_frequencies(self) -> dict[str, float]:
        """``{"sway": |p|/ω0, "yaw": |p|/ω0}``: natural frequencies in units of ω0 (the paper's 0.9, 2.7)."""
        w0 = self.omega0
        return {m.name: float(abs(m.pole)) / w0 for m in self.modes()}

    def dimensional(self, *, mass: float, length_wrist: float) -> SwayYaw:
        """SI parameters for a forearm of mass ``M`` (kg) and O→wrist distance ``a`` (m).

        ``k_z = ω0² M a²``, ``c_z = B ω0 M a²``, ``k_x = K k_z/a²``,
        ``c_x = A c_z/a²``, ``c = c̄ a``, ``r = r̄ a``.
        """
        m = v.positive("mass", mass, unit="kg")
        a = v.positive("length_wrist", length_wrist, unit="m")
        w0 = self.omega0
        kz = w0 * w0 * m * a * a
        cz = self.torsional_damping_number * w0 * m * a * a
        return SwayYaw(
            mass=m,
            radius_of_gyration=self.radius_of_gyration_ratio * a,
            offset_cm=self.offset_cm_ratio * a,
            length_wrist=a,
            stiffness_lateral=self.lateral_stiffness_ratio * kz / (a * a),
            damping_lateral=self.lateral_damping_ratio * cz / (a * a),
            stiffness_torsional=kz,
            damping_torsional=cz,
        )


#: The reference sheet's parameter set for the paper's forearm (eq. 6–7):
#: c̄ = 0.5, r̄ = 0.424, B = 0.106, K = 1.062, A = 0.982, ω0 = 88 rad/s (14 Hz).
#: Natural frequencies 0.900/2.700 ω0 (12.6/37.8 Hz), damping ratios 0.045/0.140.
FOREARM_SWAY_YAW: SwayYawNondimensional = SwayYawNondimensional.from_paper(
    cbar=0.5, rbar=0.424, B=0.106, K=1.062, A=0.982, omega0=88.0
)
