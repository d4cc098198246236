"""The two-inertia drive: motor and load coupled by a compliant harmonic drive.

Good, Sweet & Strobel (1985), eq. 2. All quantities are referred to the motor
shaft. With current command ``Ic`` (torque ``Kt·Ic``, ideal current loop) and
an external load torque ``Tl``::

    Jm ω̇m = Kt Ic − Bm ωm − k Δθ − c (ωm − ωl)
    Jl ω̇l = Tl    − Bl ωl + k Δθ + c (ωm − ωl)
    Δθ̇   = ωm − ωl                       (shaft twist, motor minus load angle)

    D(s)  = Jm Jl s³ + [Jm(Bl+c) + Jl(Bm+c)] s² + [k(Jm+Jl) + Bm Bl + c(Bm+Bl)] s + k(Bm+Bl)
    Wm/Ic = Kt (Jl s² + (Bl+c) s + k) / D       Wm/Tl = (c s + k) / D
    Wl/Ic = Kt (c s + k) / D                    Wl/Tl = (Jm s² + (Bm+c) s + k) / D

Sign convention: ``Tl`` is a torque applied *to* the load in the positive
direction of rotation (a resisting load torque is negative), so all four
transfer functions have positive DC gain.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..lti import Mode, Rational, modes_from_poles
from ._base import LinearModel

__all__ = ["TwoInertiaDrive", "PAPER_SYMBOLS"]

#: The paper's symbol for each parameter field (Good, Sweet & Strobel 1985, eq. 2).
PAPER_SYMBOLS: dict[str, str] = {
    "inertia_motor": "Jm",
    "inertia_load": "Jl",
    "damping_motor": "Bm",
    "damping_load": "Bl",
    "stiffness": "k",
    "shaft_damping": "c",
    "torque_constant": "Kt",
    "gear_ratio": "N",
}

UNITS: dict[str, str] = {
    "inertia_motor": "kg·m²",
    "inertia_load": "kg·m²",
    "damping_motor": "N·m·s/rad",
    "damping_load": "N·m·s/rad",
    "stiffness": "N·m/rad",
    "shaft_damping": "N·m·s/rad",
    "torque_constant": "N·m/A",
    "gear_ratio": "1",
}


@dataclass(frozen=True, kw_only=True, eq=False)
class TwoInertiaDrive(LinearModel):
    """Two-inertia drive (paper eq. 2), parameters referred to the motor shaft.

    Parameters
    ----------
    inertia_motor : float
        ``Jm``, motor-side inertia, kg·m², > 0.
    inertia_load : float
        ``Jl``, load inertia referred to the motor shaft (``J_load/N²``), kg·m², > 0.
    damping_motor : float
        ``Bm``, viscous damping to ground on the motor, N·m·s/rad, >= 0.
    damping_load : float
        ``Bl``, viscous damping to ground on the load, N·m·s/rad, >= 0.
    stiffness : float
        ``k``, torsional stiffness of the harmonic drive, N·m/rad, > 0.
    shaft_damping : float
        ``c``, damping across the harmonic drive, N·m·s/rad, >= 0.
    torque_constant : float
        ``Kt``, motor torque per ampere of current command, N·m/A, > 0.
    gear_ratio : float
        ``N``, motor turns per load turn (> 0); used only to report load-side
        values (:meth:`load_side`). Default 1.

    Notes
    -----
    Inputs: ``current`` (``Ic``, A) and ``load-torque`` (``Tl``, N·m, motor
    side). Native outputs: ``motor-velocity`` (``Wm``), ``load-velocity``
    (``Wl``, motor side) in rad/s and ``shaft-twist`` (``Δθ``) in rad. Angles
    and accelerations are available through :meth:`frequency_response` and
    :meth:`rational`. States: ``ωm``, ``ωl``, ``Δθ``.

    The collocated mobility ``Wm/Ic`` is positive real (passive) for every
    valid parameter set.

    References
    ----------
    M. C. Good, L. M. Sweet, K. L. Strobel, "Dynamic models for control system
    design of integrated robot and drive systems", ASME J. Dyn. Sys. Meas.
    Control 107 (1985) 53–59, eq. 2–3.

    Examples
    --------
    >>> drive = TwoInertiaDrive(inertia_motor=0.985e-3, inertia_load=1e-3, damping_motor=36.9e-3,
    ...                         damping_load=0.0, stiffness=1.998, shaft_damping=9e-3,
    ...                         torque_constant=0.985)
    >>> round(drive.dc_gain("motor-velocity"), 2)          # Kt/(Bm+Bl), rad/s per A
    26.69
    >>> round(drive.mode("torsional").f_hz, 2)
    9.61
    """

    inertia_motor: float
    inertia_load: float
    damping_motor: float
    damping_load: float
    stiffness: float
    shaft_damping: float
    torque_constant: float
    gear_ratio: float = 1.0

    inputs: ClassVar[tuple[str, ...]] = ("current", "load-torque")
    outputs: ClassVar[tuple[str, ...]] = ("motor-velocity", "load-velocity", "shaft-twist")
    states: ClassVar[tuple[str, ...]] = ("omega_motor", "omega_load", "twist")
    structure: ClassVar[str] = "two-inertia"
    units: ClassVar[dict[str, str]] = UNITS

    def __post_init__(self) -> None:
        for name in ("inertia_motor", "inertia_load", "stiffness", "torque_constant", "gear_ratio"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit=UNITS[name]))
        for name in ("damping_motor", "damping_load", "shaft_damping"):
            object.__setattr__(self, name, v.nonnegative(name, getattr(self, name), unit=UNITS[name]))

    # --------------------------------------------------------------- algebra
    def parameters(self) -> dict[str, float]:
        """Field name → value (SI), in declaration order."""
        return {name: float(getattr(self, name)) for name in UNITS}

    def _abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        jm, jl = self.inertia_motor, self.inertia_load
        bm, bl, k, c, kt = (
            self.damping_motor,
            self.damping_load,
            self.stiffness,
            self.shaft_damping,
            self.torque_constant,
        )
        a = np.array(
            [
                [-(bm + c) / jm, c / jm, -k / jm],
                [c / jl, -(bl + c) / jl, k / jl],
                [1.0, -1.0, 0.0],
            ]
        )
        b = np.array([[kt / jm, 0.0], [0.0, 1.0 / jl], [0.0, 0.0]])
        cmat = np.eye(3)
        d = np.zeros((3, 2))
        return a, b, cmat, d

    def characteristic_polynomial(self) -> np.ndarray:
        """Coefficients of ``D(s)`` (paper eq. 2), highest power first."""
        jm, jl = self.inertia_motor, self.inertia_load
        bm, bl, k, c = self.damping_motor, self.damping_load, self.stiffness, self.shaft_damping
        return np.array(
            [
                jm * jl,
                jm * (bl + c) + jl * (bm + c),
                k * (jm + jl) + bm * bl + c * (bm + bl),
                k * (bm + bl),
            ]
        )

    def _rational_native(self, i_out: int, i_in: int) -> Rational:
        jm, jl = self.inertia_motor, self.inertia_load
        bm, bl, k, c, kt = (
            self.damping_motor,
            self.damping_load,
            self.stiffness,
            self.shaft_damping,
            self.torque_constant,
        )
        den = self.characteristic_polynomial()
        if (i_out, i_in) == (0, 0):
            num = kt * np.array([jl, bl + c, k])  # Wm/Ic
        elif (i_out, i_in) == (1, 0):
            num = kt * np.array([c, k])  # Wl/Ic
        elif (i_out, i_in) == (0, 1):
            num = np.array([c, k])  # Wm/Tl
        elif (i_out, i_in) == (1, 1):
            num = np.array([jm, bm + c, k])  # Wl/Tl
        elif (i_out, i_in) == (2, 0):
            num = kt * np.array([jl, bl])  # Δθ/Ic = Kt (Jl s + Bl)/D, from Δθ = (Wm - Wl)/s
        else:
            num = -np.array([jm, bm])  # Δθ/Tl = -(Jm s + Bm)/D
        if num[0] == 0.0:  # Bl = 0 or c = 0 leaves a zero leading coefficient: the checked path trims it
            return Rational(num, den)
        return Rational.unchecked(num, den)  # validated parameters: finite, Jm·Jl > 0

    # ---------------------------------------------------------------- modes
    def modes(self) -> tuple[Mode, ...]:
        """Rigid-body (real pole) and torsional (pole pair) modes.

        The rigid-body mode is the real pole closest to the origin
        (``tau_s = -1/p``; ``inf`` when ``Bm + Bl = 0``); the torsional mode is
        the remaining pole pair (two real poles when overdamped, then reported
        with ``zeta >= 1``).
        """
        poles = np.roots(self.characteristic_polynomial())
        real = sorted((p for p in poles if abs(p.imag) <= 1e-9 * abs(p)), key=abs)
        if len(real) == 3:
            rigid, p1, p2 = real
            wn = float(np.sqrt(abs(p1 * p2)))
            tors = Mode(
                name="torsional",
                pole=complex(-(abs(p1) + abs(p2)) / 2, 0.0),
                f_hz=wn / (2 * np.pi),
                zeta=float((abs(p1) + abs(p2)) / (2 * wn)),
            )
        else:
            rigid = real[0]
            pair = [m for m in modes_from_poles(poles) if m.f_hz is not None][0]
            tors = Mode(name="torsional", pole=pair.pole, f_hz=pair.f_hz, zeta=pair.zeta)
        rigid = complex(rigid).real
        tau = float("inf") if rigid == 0 else -1.0 / rigid
        return (Mode(name="rigid-body", pole=complex(rigid, 0.0), tau_s=tau), tors)

    def antiresonance(self) -> Mode:
        """The anti-resonance of ``Wm/Ic``: zeros of ``Jl s² + (Bl+c) s + k``.

        ``f_hz = sqrt(k/Jl)/2π`` and ``zeta = (Bl+c)/(2 sqrt(k Jl))``.
        """
        jl, k, c, bl = self.inertia_load, self.stiffness, self.shaft_damping, self.damping_load
        wn = float(np.sqrt(k / jl))
        zeta = float((bl + c) / (2.0 * np.sqrt(k * jl)))
        root = complex(-zeta * wn, wn * np.sqrt(max(0.0, 1.0 - zeta**2)))
        return Mode(name="anti-resonance", pole=root, f_hz=wn / (2 * np.pi), zeta=zeta)

    def load_side(self) -> dict[str, float]:
        """Load inertia, stiffness and dampings referred to the load (output) shaft.

        Multiplies the motor-side values by ``N²`` (and ``Kt`` by ``N`` for
        the torque at the load per ampere).
        """
        n2 = self.gear_ratio**2
        return {
            "inertia_load": self.inertia_load * n2,
            "damping_load": self.damping_load * n2,
            "stiffness": self.stiffness * n2,
            "shaft_damping": self.shaft_damping * n2,
            "torque_constant": self.torque_constant * self.gear_ratio,
        }

    def rigid(self) -> Any:
        """The rigid-body approximation: a :class:`~drivefreq.models.FirstOrderAxis` with the same inertias."""
        from .first_order import FirstOrderAxis

        return FirstOrderAxis(
            inertia_motor=self.inertia_motor,
            inertia_load=self.inertia_load,
            damping_motor=self.damping_motor,
            damping_load=self.damping_load,
            torque_constant=self.torque_constant,
            gear_ratio=self.gear_ratio,
        )
