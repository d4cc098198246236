"""The non-resonant axis: a rigid drive, a first-order lag.

Good, Sweet & Strobel (1985), eq. 4: when the load inertia is small against
the motor inertia and the load is heavily damped (the wrist bend and twist
axes), anti-resonance and resonance merge and the drive is ::

    Wm/Ic = Kt / ((Jm + Jl) s + (Bm + Bl))

a first-order lag with pole ``(Bm+Bl)/(Jm+Jl)`` rad/s (74.4 rad/s for the
wrist twist, eq. 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as v
from ..lti import Mode, Rational
from ._base import LinearModel

__all__ = ["FirstOrderAxis"]

UNITS: dict[str, str] = {
    "inertia_motor": "kg·m²",
    "inertia_load": "kg·m²",
    "damping_motor": "N·m·s/rad",
    "damping_load": "N·m·s/rad",
    "torque_constant": "N·m/A",
    "gear_ratio": "1",
}


@dataclass(frozen=True, kw_only=True, eq=False)
class FirstOrderAxis(LinearModel):
    """Rigid (non-resonant) drive, paper eq. 4; motor-shaft referred parameters.

    Parameters
    ----------
    inertia_motor : float
        ``Jm``, kg·m², > 0.
    inertia_load : float
        ``Jl`` referred to the motor shaft, kg·m², >= 0.
    damping_motor, damping_load : float
        ``Bm``, ``Bl``, viscous damping, N·m·s/rad, >= 0.
    torque_constant : float
        ``Kt``, N·m/A, > 0.
    gear_ratio : float
        ``N`` (reporting only), default 1.

    Notes
    -----
    Inputs ``current`` and ``load-torque``; outputs ``motor-velocity`` and
    ``load-velocity`` (equal: the drive is rigid). One state, ``ωm``.

    Examples
    --------
    >>> ax = FirstOrderAxis(inertia_motor=3e-5, inertia_load=1e-5, damping_motor=2.976e-3,
    ...                     damping_load=0.0, torque_constant=0.1)
    >>> round(ax.pole_rad_s, 1)
    74.4
    """

    inertia_motor: float
    inertia_load: float
    damping_motor: float
    damping_load: float
    torque_constant: float
    gear_ratio: float = 1.0

    inputs: ClassVar[tuple[str, ...]] = ("current", "load-torque")
    outputs: ClassVar[tuple[str, ...]] = ("motor-velocity", "load-velocity")
    states: ClassVar[tuple[str, ...]] = ("omega_motor",)
    structure: ClassVar[str] = "first-order"
    units: ClassVar[dict[str, str]] = UNITS

    def __post_init__(self) -> None:
        for name in ("inertia_motor", "torque_constant", "gear_ratio"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit=UNITS[name]))
        for name in ("inertia_load", "damping_motor", "damping_load"):
            object.__setattr__(self, name, v.nonnegative(name, getattr(self, name), unit=UNITS[name]))

    def parameters(self) -> dict[str, float]:
        """Field name → value (SI), in declaration order."""
        return {name: float(getattr(self, name)) for name in UNITS}

    @property
    def total_inertia(self) -> float:
        """``Jm + Jl`` in kg·m²."""
        return self.inertia_motor + self.inertia_load

    @property
    def total_damping(self) -> float:
        """``Bm + Bl`` in N·m·s/rad."""
        return self.damping_motor + self.damping_load

    @property
    def pole_rad_s(self) -> float:
        """Corner ``(Bm+Bl)/(Jm+Jl)`` in rad/s (the paper's ``(a)``)."""
        return self.total_damping / self.total_inertia

    def _abcd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        j, b = self.total_inertia, self.total_damping
        a = np.array([[-b / j]])
        bm = np.array([[self.torque_constant / j, 1.0 / j]])
        c = np.array([[1.0], [1.0]])
        d = np.zeros((2, 2))
        return a, bm, c, d

    def _rational_native(self, i_out: int, i_in: int) -> Rational:
        gain = self.torque_constant if i_in == 0 else 1.0
        return Rational(np.array([gain]), np.array([self.total_inertia, self.total_damping]))

    def modes(self) -> tuple[Mode, ...]:
        """One real mode, ``rigid-body``, with ``tau_s = (Jm+Jl)/(Bm+Bl)``."""
        p = -self.pole_rad_s
        tau = float("inf") if p == 0 else -1.0 / p
        return (Mode(name="rigid-body", pole=complex(p, 0.0), tau_s=tau),)
