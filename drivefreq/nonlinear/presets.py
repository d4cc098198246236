"""Nonlinear presets: the base axis of the paper's robot with its Fig. 8 nonlinearities.

The paper gives the structure of the nonlinear model (Fig. 8) but no numbers
for it, so every nonlinear parameter below is *chosen*; each choice keeps the
linear base preset (:data:`drivefreq.AXES` ``["base"]``, paper eq. 3) as the
drive's small-signal, random-excitation behaviour and reproduces the
amplitude effects the paper reports.

Base axis (:func:`get_nonlinear_axis` ``("base")``)
    *Inertias, c, Kt, N*: the linear preset's, unchanged.

    *Nominal level.* The linear preset is what a random test "for a given
    (small) signal level" (paper Fig. 2) identifies. We take that level as a
    band-limited white current, 0–50 Hz (the paper's model validity range),
    of RMS 5 % of the 10 A limit, and choose the nonlinear parameters so that
    the RIDF-equivalent linear drive (:func:`equivalent_linear`) at exactly
    this level *is* the linear preset (``Bm``, ``Bl``, ``k``, ``Kt``; the
    tests check it).

    *Motor friction.* Viscous part ``B = Bm/4`` (9.2e-3 N·m·s/rad): at large
    amplitude the Coulomb part fades and the DC gain ``Kt/(Bm+Bl)`` rises to
    4× its nominal value, the paper's "gain variations of 300 percent". The
    Coulomb torque then follows from the nominal condition
    ``B + sqrt(2/π)·Fc/σ_v = Bm`` with the preset's motor-velocity RMS σ_v at
    the nominal level: ``Fc ≈ 0.166 N·m``, 1.7 % of the 9.85 N·m torque
    limit, so a 3 % sine still breaks the motor away (as in Fig. 9, whose
    lowest level is a few percent). No Stribeck term (the paper's model is
    viscous plus Coulomb).

    *Load friction.* None: the paper's identified base-axis model has
    ``Bl ≈ 0`` (reference sheet §1), so any load friction would spoil the
    small-signal match. The model supports it (tests exercise it).

    *Spring.* Cubic, ``k1·x + k3·x³``. ``k3`` makes the SIDF stiffness at the
    reference twist ``x_ref = (Jl/(Jm+Jl))·T_limit/k`` — the twist that passes
    the load's share of a full-torque acceleration, 2.48 rad at the motor
    (25 mrad at the base) — equal to ``1.96·k1``: the torsional frequency is
    then 40 % higher, the paper's largest shift. ``k1`` is set slightly
    below the preset's ``k`` so that the RIDF stiffness ``k1 + 3 k3 σ_x²`` at
    the nominal level equals it.

    *Servo.* PI on motor velocity, ``Kp = 0.03 A·s/rad``, ``Ki = 0.3 A/rad``
    (PI zero at 10 rad/s). A low-gain loop, as the paper recommends ("motion
    controls must utilize relatively low gains, to avoid excitation of drive
    system resonances"): rigid-body velocity bandwidth ``Kp·Kt/(Jm+Jl)`` =
    15 rad/s, a quarter of the 60 rad/s torsional mode. With it the
    closed-loop torsional poles of the equivalent linear system move from
    about 57 rad/s (ζ 0.37) at 10 % to 88 rad/s (ζ 0.22) at 100 % of the
    limit, overlapping Fig. 9's 60–1000 rad/s, and — as in the paper — lose
    damping and gain frequency as the amplitude rises. (A stiffer loop,
    ``Kp >= 0.1``, holds the motor so firmly that the friction no longer
    matters to those poles and the trend reverses.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from ..errors import ParameterError
from ..models.presets import AXES, Axis
from ..models.two_inertia import TwoInertiaDrive
from .compliance import CubicSpring
from .drive import NonlinearDrive, VelocityServo
from .elements import Friction, Saturation
from .equivalent import RandomExcitation

__all__ = ["NonlinearAxis", "get_nonlinear_axis", "NONLINEAR_AXIS_NAMES", "NOMINAL_RMS_PCT", "NOMINAL_BAND_HZ"]

#: Axes with a nonlinear preset.
NONLINEAR_AXIS_NAMES: tuple[str, ...] = ("base",)
#: Random-excitation level (RMS, % of the current limit) at which a preset equals its linear axis.
NOMINAL_RMS_PCT: float = 5.0
#: Band of that nominal excitation, Hz.
NOMINAL_BAND_HZ: tuple[float, float] = (0.0, 50.0)

_VISCOUS_SHARE = 0.25  # B_viscous / Bm: large-amplitude DC gain 4x nominal ("300 percent")
_SHIFT = 0.40  # torsional frequency rise at the reference twist (the paper's "40 percent")


@dataclass(frozen=True, kw_only=True, eq=False)
class NonlinearAxis:
    """A nonlinear axis preset.

    Attributes
    ----------
    name : str
    drive : NonlinearDrive
        The open-loop nonlinear drive (current command in).
    servo : VelocityServo
        The velocity servo around it.
    linear : TwoInertiaDrive
        The linear axis preset it reproduces at the nominal level.
    axis : Axis
        The linear axis preset (current limit, description, source).
    nominal_rms_pct : float
        Level (RMS, % of the current limit) of the nominal random excitation.
    nominal_band_hz : tuple of float
        Its band.
    description, source : str
    """

    name: str
    drive: NonlinearDrive
    servo: VelocityServo
    linear: TwoInertiaDrive
    axis: Axis
    nominal_rms_pct: float
    nominal_band_hz: tuple[float, float]
    description: str
    source: str


def _band_rms(model: TwoInertiaDrive, output: str, rms: float, band: tuple[float, float], n: int = 4000) -> float:
    """RMS of ``output`` for a flat current spectrum of RMS ``rms`` over ``band`` (the equivalents' midpoint rule)."""
    exc = RandomExcitation(excitation_rms=rms, band_hz=band, n_points=n)
    h = model.frequency_response(exc.f_hz[0], output=output).h
    return float(np.sqrt(np.sum(np.abs(h) ** 2)) * exc.line_amplitude[0])


@cache
def _base() -> NonlinearAxis:
    axis = AXES["base"]
    lin = axis.model
    assert isinstance(lin, TwoInertiaDrive), "the base axis's model is a two-inertia drive (models.presets)"
    limit = axis.current_limit_a
    level = NOMINAL_RMS_PCT / 100.0 * limit
    # motor friction: viscous share fixed, Coulomb from the nominal RIDF condition
    viscous = _VISCOUS_SHARE * lin.damping_motor
    sigma_v = _band_rms(lin, "motor-velocity", level, NOMINAL_BAND_HZ)
    coulomb = (lin.damping_motor - viscous) * sigma_v / math.sqrt(2.0 / math.pi)
    # spring: SIDF stiffness (1+shift)^2 k1 at x_ref; RIDF stiffness at the nominal level = k
    x_ref = lin.inertia_load / (lin.inertia_motor + lin.inertia_load) * limit * lin.torque_constant / lin.stiffness
    alpha = ((1.0 + _SHIFT) ** 2 - 1.0) / (0.75 * x_ref**2)  # k3 = alpha * k1
    sigma_x = _band_rms(lin, "shaft-twist", level, NOMINAL_BAND_HZ)
    k1 = lin.stiffness / (1.0 + 3.0 * alpha * sigma_x**2)
    drive = NonlinearDrive(
        inertia_motor=lin.inertia_motor,
        inertia_load=lin.inertia_load,
        torque_constant=lin.torque_constant,
        spring=CubicSpring(linear_stiffness=k1, cubic_stiffness=alpha * k1),
        shaft_damping=lin.shaft_damping,
        friction_motor=Friction(viscous_damping=viscous, coulomb_torque=coulomb),
        friction_load=Friction(viscous_damping=lin.damping_load),
        limiter=Saturation(limit=limit),
        gear_ratio=lin.gear_ratio,
    )
    servo = VelocityServo(drive=drive, proportional_gain=0.03, integral_gain=0.3)
    return NonlinearAxis(
        name="base",
        drive=drive,
        servo=servo,
        linear=lin,
        axis=axis,
        nominal_rms_pct=NOMINAL_RMS_PCT,
        nominal_band_hz=NOMINAL_BAND_HZ,
        description="base rotation with hardening spring, motor viscous + Coulomb friction, 10 A current limiter",
        source="structure: Good, Sweet & Strobel 1985 Fig. 8; numbers chosen (drivefreq.nonlinear.presets) to "
        "match the linear base preset at 5 % RMS random excitation",
    )


def get_nonlinear_axis(name: str) -> NonlinearAxis:
    """The nonlinear preset of axis *name* (built once, then cached).

    Raises
    ------
    ParameterError
        If the axis has no nonlinear preset (the message lists those that do).
    """
    if name not in NONLINEAR_AXIS_NAMES:
        known = "an axis preset" if name in AXES else "not a known axis"
        raise ParameterError(
            f"axis={name!r} ({known}) has no nonlinear preset; nonlinear presets: {', '.join(NONLINEAR_AXIS_NAMES)}"
        )
    return _base()
