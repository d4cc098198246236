"""The nonlinear drive of the paper's Fig. 8, open loop and inside its velocity servo.

Good, Sweet & Strobel (1985), "Nonlinear Models": the two-inertia drive of
eq. 2 with (A) the stiffening spring of the harmonic drive, (B) viscous plus
Coulomb friction on both the motor and the load inertia and (C) the motor
current (torque) limiter. All quantities are referred to the motor shaft::

    i      = sat(i_c)                                  current after the limiter, A
    Jm ω̇m = Kt·i − Tm(ωm) − T_k(Δθ) − c (ωm − ωl)      Tm: motor friction (Friction)
    Jl ω̇l =        − Tl(ωl) + T_k(Δθ) + c (ωm − ωl)      Tl: load friction
    Δθ̇    = ωm − ωl                                    T_k: spring torque (CubicSpring, ...)

:class:`NonlinearDrive` is this plant with the current command ``i_c`` as
input. :class:`VelocityServo` closes the velocity loop around it, a PI on
the motor velocity whose output goes through the same limiter::

    i_c = Kp (ω_ref − ωm) + Ki ∫(ω_ref − ωm) dt + i_x     (i_x: injected excitation)

Both follow the time-domain plant protocol of the test rig (:mod:`drivefreq.measure`)::

    outputs: tuple[str, ...]
    simulate(current_a, *, fs_hz) -> dict[str, np.ndarray]

with the command interpreted as a first-order hold between samples, ramping
from 0 at ``t = −1/fs_hz`` (where the plant is at rest, or in its
``initial`` state) to the first sample — the rig's convention, so linear and
nonlinear plants agree. For the
open-loop drive the command is the current command. For the servo it is the
current *injected* at the controller output (added to the PI's demand ahead
of the limiter), the usual way to measure a drive with its loop closed; the
velocity reference is zero unless ``velocity_command`` is given. The
``"current"`` output is always the torque-producing current after the
limiter.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from .compliance import CubicSpring, PiecewiseLinearSpring
from .elements import Friction, Saturation

__all__ = ["NonlinearDrive", "VelocityServo", "PLANT_OUTPUTS"]

#: Outputs of both plants, in the order of :meth:`NonlinearDrive.simulate`'s dict.
PLANT_OUTPUTS: tuple[str, ...] = ("motor-velocity", "load-velocity", "shaft-twist", "current")

_STATE_KEYS = ("motor-velocity", "load-velocity", "shaft-twist")


@dataclass(frozen=True, kw_only=True, eq=False)
class NonlinearDrive:
    """Two-inertia drive with hardening spring, friction on both inertias and a current limiter.

    Parameters
    ----------
    inertia_motor : float
        ``Jm``, kg·m² (> 0).
    inertia_load : float
        ``Jl``, load inertia referred to the motor shaft, kg·m² (> 0).
    torque_constant : float
        ``Kt``, N·m/A (> 0).
    spring : CubicSpring or PiecewiseLinearSpring
        The harmonic drive's torque–twist characteristic ``T_k(Δθ)`` (paper
        element A); its small-twist stiffness is the paper's ``k``.
    shaft_damping : float
        ``c``, linear damping across the harmonic drive, N·m·s/rad (>= 0).
    friction_motor, friction_load : Friction
        Friction on the motor and on the load (element B); the viscous parts
        are the paper's ``Bm``, ``Bl``. Default: none.
    limiter : Saturation or None
        Current limiter on the current command, limit in A (element C);
        ``None`` for an unlimited amplifier.
    gear_ratio : float
        ``N`` (motor turns per load turn), only for reporting load-side values.
    max_step_s : float
        Largest internal integration step of :meth:`simulate`, s (> 0);
        default 2e-4 s (see :mod:`drivefreq.nonlinear.simulate` for the
        accuracy this gives).
    """

    inertia_motor: float
    inertia_load: float
    torque_constant: float
    spring: CubicSpring | PiecewiseLinearSpring
    shaft_damping: float = 0.0
    friction_motor: Friction = field(default_factory=Friction)
    friction_load: Friction = field(default_factory=Friction)
    limiter: Saturation | None = None
    gear_ratio: float = 1.0
    max_step_s: float = 2e-4

    outputs: ClassVar[tuple[str, ...]] = PLANT_OUTPUTS
    closed_loop: ClassVar[bool] = False

    def __post_init__(self) -> None:
        for name, unit in (
            ("inertia_motor", "kg·m²"),
            ("inertia_load", "kg·m²"),
            ("torque_constant", "N·m/A"),
            ("gear_ratio", "1"),
            ("max_step_s", "s"),
        ):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit=unit))
        object.__setattr__(self, "shaft_damping", v.nonnegative("shaft_damping", self.shaft_damping, unit="N·m·s/rad"))
        if not isinstance(self.spring, (CubicSpring, PiecewiseLinearSpring)):
            raise ParameterError(
                f"spring must be a CubicSpring or PiecewiseLinearSpring, got {type(self.spring).__name__}"
            )
        for name in ("friction_motor", "friction_load"):
            if not isinstance(getattr(self, name), Friction):
                raise ParameterError(f"{name} must be a Friction, got {type(getattr(self, name)).__name__}")
        if self.limiter is not None and not isinstance(self.limiter, Saturation):
            raise ParameterError(f"limiter must be a Saturation or None, got {type(self.limiter).__name__}")

    @property
    def drive(self) -> NonlinearDrive:
        """The open-loop drive itself (so drive and servo answer the same question)."""
        return self

    @property
    def current_limit_a(self) -> float:
        """The limiter's current limit in A (``inf`` without a limiter)."""
        return float("inf") if self.limiter is None else self.limiter.limit

    def energy(self, motor_velocity: Any, load_velocity: Any, shaft_twist: Any) -> np.ndarray:
        """Mechanical energy ``½Jm ωm² + ½Jl ωl² + V(Δθ)`` in J (elementwise)."""
        wm, wl = np.asarray(motor_velocity, dtype=float), np.asarray(load_velocity, dtype=float)
        return 0.5 * self.inertia_motor * wm**2 + 0.5 * self.inertia_load * wl**2 + self.spring.potential(shaft_twist)

    def simulate(
        self, current_a: Any, *, fs_hz: float, initial: dict[str, float] | None = None, max_step_s: float | None = None
    ) -> dict[str, np.ndarray]:
        """Response to a sampled current command (first-order hold between samples).

        Parameters
        ----------
        current_a : array_like, shape (n,) or (n_records, n)
            Current command ``i_c`` in A at ``t = k/fs_hz``. A 2-D array runs
            several records at once (batched; each row gives exactly the result
            it gives alone).
        fs_hz : float
            Sample rate in Hz.
        initial : dict, optional
            State at ``t = −1/fs_hz``, when the command ramp starts from 0:
            ``motor-velocity``, ``load-velocity`` (rad/s) and ``shaft-twist``
            (rad); default at rest with no twist.
        max_step_s : float, optional
            Override :attr:`max_step_s`; the step used is ``1/(fs_hz·m)`` with
            the smallest integer ``m`` that keeps it at or below this.

        Returns
        -------
        dict of str to ndarray
            :attr:`outputs` → arrays shaped like ``current_a``, sampled at the
            command's instants ``t = k/fs_hz``.
        """
        from .simulate import simulate_records

        return simulate_records(self, current_a, fs_hz=fs_hz, initial=initial, max_step_s=max_step_s)


@dataclass(frozen=True, kw_only=True, eq=False)
class VelocityServo:
    """The velocity servo around a :class:`NonlinearDrive`: PI on the motor velocity.

    Parameters
    ----------
    drive : NonlinearDrive
        The plant; its ``limiter`` limits the PI's output (paper element C).
    proportional_gain : float
        ``Kp`` in A per rad/s (> 0).
    integral_gain : float
        ``Ki`` in A per rad (>= 0).

    Notes
    -----
    No anti-windup: the paper's analog servo has none described, and for the
    zero-mean sinusoidal and random tests of the paper the integrator stays
    bounded.
    """

    drive: NonlinearDrive
    proportional_gain: float
    integral_gain: float = 0.0

    outputs: ClassVar[tuple[str, ...]] = PLANT_OUTPUTS
    closed_loop: ClassVar[bool] = True

    def __post_init__(self) -> None:
        if not isinstance(self.drive, NonlinearDrive):
            raise ParameterError(f"drive must be a NonlinearDrive, got {type(self.drive).__name__}")
        object.__setattr__(
            self, "proportional_gain", v.positive("proportional_gain", self.proportional_gain, unit="A·s/rad")
        )
        object.__setattr__(self, "integral_gain", v.nonnegative("integral_gain", self.integral_gain, unit="A/rad"))

    @property
    def current_limit_a(self) -> float:
        """The drive's current limit in A."""
        return self.drive.current_limit_a

    def controller_response(self, f_hz: Any) -> np.ndarray:
        """PI frequency response ``C(jω) = Kp + Ki/(jω)`` in A per rad/s."""
        f = v.frequencies_hz("f_hz", f_hz)
        if np.any(f == 0) and self.integral_gain > 0:
            raise ParameterError("f_hz must not contain 0 for a PI with integral_gain > 0 (infinite gain)")
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.proportional_gain + np.where(
                f > 0, self.integral_gain / (2j * np.pi * np.where(f > 0, f, 1.0)), 0
            )

    def simulate(
        self,
        current_a: Any,
        *,
        fs_hz: float,
        velocity_command: Any = None,
        initial: dict[str, float] | None = None,
        max_step_s: float | None = None,
    ) -> dict[str, np.ndarray]:
        """Closed-loop response to an injected current (and optional velocity reference).

        Parameters
        ----------
        current_a : array_like, shape (n,) or (n_records, n)
            Current in A added to the PI's demand ahead of the limiter.
        fs_hz : float
            Sample rate in Hz.
        velocity_command : array_like, optional
            Velocity reference ``ω_ref`` in rad/s, same shape (first-order
            hold too); default zero.
        initial : dict, optional
            As for :meth:`NonlinearDrive.simulate`, plus ``integrator`` (the
            PI's integral of the velocity error, rad).
        max_step_s : float, optional
            Override the drive's :attr:`~NonlinearDrive.max_step_s`.

        Returns
        -------
        dict of str to ndarray
            :attr:`outputs` → arrays shaped like ``current_a``.
        """
        from .simulate import simulate_records

        return simulate_records(
            self, current_a, fs_hz=fs_hz, velocity_command=velocity_command, initial=initial, max_step_s=max_step_s
        )
