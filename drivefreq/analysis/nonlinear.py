"""Nonlinear effects, seen by random-excitation FRFs at several levels.

A random test at one level measures a *linear* drive: each nonlinear
element acts as its Gaussian random-input describing function (RIDF) at the
RMS it sees (Booton's statistical linearization; the elements and their
RIDFs are those of :mod:`drivefreq.nonlinear`). Across levels the
equivalent drive changes, and that change is what identifies the
nonlinearity. The effects (their names are the CLI's):

``coulomb-friction`` (:class:`CoulombFriction`, ``torque_nm``)
    Coulomb friction ``Fc`` on the motor: ``Bm_eq = Bm + sqrt(2/π) Fc/σ_v``.
``stiffening-spring`` (:class:`StiffeningSpring`, ``cubic_stiffness``)
    Hardening harmonic drive ``k x + k3 x³``: ``k_eq = k + 3 k3 σ_x²``.
``current-limit`` (:class:`CurrentLimit`, ``limit_a``)
    Current limiter on the command: gain ``erf(limit/(σ_i √2))``.
``backlash`` (:class:`Backlash`, ``half_width_rad``)
    A clearance of half-width ``b`` in series with the harmonic drive's
    stiffness (a dead-zone spring): ``k_eq = k (1 - erf(b/(σ_x √2)))``.

The level of an FRF comes from its measurement chain (:func:`excitation_level`,
:class:`drivefreq.MeasurementChain`): the RMS current of the random excitation
``excitation_rms_a``, else ``amplitude_pct/100 · current_limit_a``, and its
band ``excitation_band_hz`` (default 0 Hz to the FRF's highest line, a flat
spectrum assumed). ``drivefreq measure`` writes all of them. The equivalent drive at each level is the nonlinear
package's random-input equivalent (:func:`drivefreq.nonlinear.equivalent_gains`,
the one solver, which also serves :func:`drivefreq.nonlinear.equivalent_linear`)
of the base drive with the effects as its elements: this module only maps
the effects to elements (:func:`equivalent_models`) and the FRFs' chains to
the excitation (:func:`level_excitation`, ``n_points`` midpoint lines of each
band, built once per fit). Linear effects in series are left out of the RMS
integrals (they change the RMS values little).

Relative levels. Files often carry the level as ``amplitude_pct`` only, the
current limit ``I_lim`` it refers to unknown. That is enough: every RIDF
depends on its element's size against the RMS the element sees, and those
RMS values scale with the excitation, so a drive whose friction, spring,
clearance and limiter scale with ``I_lim`` gives the same FRFs whatever
``I_lim`` is. The relative effects (:data:`RELATIVE_EFFECTS`, the same CLI
names) carry the size in % of what the limit produces, fitted with the levels
in units of the limit (:func:`excitation_level` with ``relative=True``):

- ``coulomb-friction.torque_pct = 100 Tc / (Kt I_lim)`` — of the torque at the limit;
- ``stiffening-spring.stiffening_pct = 100 k3 θ_lim² / k`` with ``θ_lim = Kt I_lim / k``
  — the relative rise of the stiffness at the twist the limit's torque makes;
- ``backlash.half_width_pct = 100 b / θ_lim``;
- ``current-limit.limit_pct = 100 I_sat / I_lim``.

With the limit known (metadata ``current_limit_a``) the absolute effects are
fitted and ``torque_nm``, ``cubic_stiffness``, ``half_width_rad`` and
``limit_a`` reported; :func:`level_mode` says which applies to a set of FRFs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from .. import _validate as v
from ..errors import DataError, FitError, ParameterError
from ..frf import FRF
from ..models.effects import EffectInterface

__all__ = [
    "NonlinearEffect",
    "CoulombFriction",
    "StiffeningSpring",
    "CurrentLimit",
    "Backlash",
    "NONLINEAR_EFFECTS",
    "RelativeEffect",
    "RelativeCoulombFriction",
    "RelativeStiffeningSpring",
    "RelativeCurrentLimit",
    "RelativeBacklash",
    "RELATIVE_EFFECTS",
    "level_class",
    "level_mode",
    "ExcitationLevel",
    "excitation_level",
    "level_excitation",
    "equivalent_models",
    "equivalent_model",
]


class NonlinearEffect(EffectInterface):
    """Common interface of the nonlinear effects (mixin): seen through its RIDF, not a linear factor."""

    @classmethod
    def starts(
        cls,
        lines: Sequence[Any],
        frfs: Sequence[FRF],
        base: dict[str, float],
        structure: str,
        *,
        relative: bool = False,
    ) -> list[dict[str, float]]:  # pragma: no cover
        """Start values from the fit without the effect (``relative``: the levels in units of the limit)."""
        raise NotImplementedError


@dataclass(frozen=True, kw_only=True, eq=False)
class CoulombFriction(NonlinearEffect):
    """Coulomb friction on the motor (``coulomb-friction``).

    Parameters
    ----------
    torque_nm : float
        ``Fc``, kinetic friction torque at the motor, N·m, > 0.
    """

    torque_nm: float
    name: ClassVar[str] = "coulomb-friction"
    explanation: ClassVar[str] = (
        "Dry (Coulomb) friction resists motion with a constant torque, which acts like damping that is large at "
        "small motion and fades at large motion: the low-frequency gain rises with the excitation level."
    )
    units: ClassVar[dict[str, str]] = {"torque_nm": "N·m"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"torque_nm": (1e-9, 1e6)}
    log_parameters: ClassVar[tuple[str, ...]] = ("torque_nm",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque_nm", v.positive("torque_nm", self.torque_nm, unit="N·m"))

    def describe(self) -> str:
        return f"Coulomb friction of {self.torque_nm:.3g} N·m at the motor"

    @classmethod
    def starts(cls, lines, frfs, base, structure, *, relative=False):
        sig = _linear_rms(base, frfs, relative)
        if sig is None:
            return [{"torque_nm": 0.1 * base.get("damping_motor", 1e-3)}]
        s_v = float(np.median(sig[:, 0]))
        b = max(base["damping_motor"], 1e-12)
        # half of the fitted damping is Coulomb at the median level (chosen), the rest viscous
        fc = 0.5 * b * s_v / _SQRT_2_PI
        return [
            {"torque_nm": fc, "damping_motor": 0.5 * b},
            {"torque_nm": 0.2 * fc, "damping_motor": 0.9 * b},
            {"torque_nm": 1.6 * fc, "damping_motor": 0.2 * b},
        ]


@dataclass(frozen=True, kw_only=True, eq=False)
class StiffeningSpring(NonlinearEffect):
    """Hardening harmonic drive ``k x + k3 x³`` (``stiffening-spring``).

    Parameters
    ----------
    cubic_stiffness : float
        ``k3``, N·m/rad³, > 0 (motor side, like ``k``).
    """

    cubic_stiffness: float
    name: ClassVar[str] = "stiffening-spring"
    explanation: ClassVar[str] = (
        "The harmonic drive stiffens as it twists further, so the torsional resonance moves up in frequency "
        "as the excitation level rises."
    )
    units: ClassVar[dict[str, str]] = {"cubic_stiffness": "N·m/rad³"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"cubic_stiffness": (1e-12, 1e12)}
    log_parameters: ClassVar[tuple[str, ...]] = ("cubic_stiffness",)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "cubic_stiffness", v.positive("cubic_stiffness", self.cubic_stiffness, unit="N·m/rad³")
        )

    def describe(self) -> str:
        return f"stiffening spring, k3 = {self.cubic_stiffness:.3g} N·m/rad³"

    @classmethod
    def starts(cls, lines, frfs, base, structure, *, relative=False):
        sig = _linear_rms(base, frfs, relative)
        k = base.get("stiffness", 1.0)
        if sig is None:
            return [{"cubic_stiffness": k}]
        s_x = float(np.median(sig[:, 1]))
        # stiffer by 20 % (chosen) at the median level, 3 k3 σ² = 0.2 k
        k3 = 0.2 * k / (3 * s_x**2)
        return [
            {"cubic_stiffness": k3, "stiffness": 0.9 * k},
            {"cubic_stiffness": 0.2 * k3},
            {"cubic_stiffness": 3.0 * k3, "stiffness": 0.7 * k},
        ]


@dataclass(frozen=True, kw_only=True, eq=False)
class CurrentLimit(NonlinearEffect):
    """Saturation of the current command (``current-limit``).

    Parameters
    ----------
    limit_a : float
        Current limit, A, > 0.
    """

    limit_a: float
    name: ClassVar[str] = "current-limit"
    explanation: ClassVar[str] = (
        "The servo amplifier clips the current at its limit, so at high excitation levels part of the command "
        "never reaches the motor: the whole response drops with level."
    )
    units: ClassVar[dict[str, str]] = {"limit_a": "A"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"limit_a": (1e-6, 1e6)}
    log_parameters: ClassVar[tuple[str, ...]] = ("limit_a",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "limit_a", v.positive("limit_a", self.limit_a, unit="A"))

    def describe(self) -> str:
        return f"current limit at {self.limit_a:.3g} A"

    @classmethod
    def starts(cls, lines, frfs, base, structure, *, relative=False):
        rms = [excitation_level(f, relative=relative).rms_a for f in frfs if _has_level(f, relative=relative)]
        top = max(rms) if rms else 1.0
        return [{"limit_a": 2.0 * top}, {"limit_a": 1.0 * top}, {"limit_a": 4.0 * top}]


@dataclass(frozen=True, kw_only=True, eq=False)
class Backlash(NonlinearEffect):
    """A clearance in series with the harmonic drive (``backlash``), a dead-zone spring.

    Parameters
    ----------
    half_width_rad : float
        ``b``, half the clearance, rad at the motor, > 0.
    """

    half_width_rad: float
    name: ClassVar[str] = "backlash"
    explanation: ClassVar[str] = (
        "Play in the gearing lets the motor turn a little before it drives the load, which softens the "
        "coupling most at small motion: the torsional resonance moves down as the excitation level falls."
    )
    units: ClassVar[dict[str, str]] = {"half_width_rad": "rad"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"half_width_rad": (1e-12, 1e3)}
    log_parameters: ClassVar[tuple[str, ...]] = ("half_width_rad",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_width_rad", v.positive("half_width_rad", self.half_width_rad, unit="rad"))

    def describe(self) -> str:
        return f"backlash of ±{self.half_width_rad:.3g} rad at the motor"

    @classmethod
    def starts(cls, lines, frfs, base, structure, *, relative=False):
        sig = _linear_rms(base, frfs, relative)
        k = base.get("stiffness", 1.0)
        if sig is None:
            return [{"half_width_rad": 1e-3}]
        s_x = float(np.min(sig[:, 1]))
        return [
            {"half_width_rad": 0.3 * s_x, "stiffness": 1.3 * k},
            {"half_width_rad": 0.1 * s_x},
            {"half_width_rad": 1.0 * s_x, "stiffness": 2.0 * k},
        ]


#: The nonlinear effects by CLI name.
NONLINEAR_EFFECTS: dict[str, type[NonlinearEffect]] = {
    c.name: c for c in (CoulombFriction, StiffeningSpring, CurrentLimit, Backlash)
}

_SQRT_2_PI = math.sqrt(2.0 / math.pi)


# ------------------------------------------------------------ relative sizes
def _torque_at_limit(drive: Any, limit_a: float) -> float:
    """``Kt I_lim``, N·m: the motor torque at the current limit."""
    return drive.torque_constant * limit_a


def _twist_at_limit(drive: Any, limit_a: float) -> float:
    """``θ_lim = Kt I_lim / k``, rad: the shaft twist the limit's torque makes on the linear spring."""
    return drive.torque_constant * limit_a / drive.stiffness


#: Per absolute effect: its parameter and the size that parameter is relative to (at I_lim).
_REFERENCE: dict[type[NonlinearEffect], tuple[str, Any]] = {
    CoulombFriction: ("torque_nm", _torque_at_limit),
    StiffeningSpring: ("cubic_stiffness", lambda d, lim: d.stiffness / _twist_at_limit(d, lim) ** 2),
    Backlash: ("half_width_rad", _twist_at_limit),
    CurrentLimit: ("limit_a", lambda d, lim: lim),
}


class RelativeEffect(NonlinearEffect):
    """A nonlinear effect sized in % of what the current limit produces (mixin; module docstring).

    ``absolute_cls`` is the effect it stands for; :meth:`absolute` gives it
    for a drive and a limit (the fit's normalization ``I_lim = 1`` A when the
    limit is not known: the levels are then in units of the limit).
    """

    absolute_cls: ClassVar[type[NonlinearEffect]]
    relative: ClassVar[bool] = True

    @property
    def pct(self) -> float:
        return float(getattr(self, next(iter(self.units))))

    def absolute(self, drive: Any, limit_a: float = 1.0) -> NonlinearEffect:
        key, reference = _REFERENCE[self.absolute_cls]
        return self.absolute_cls(**{key: self.pct / 100.0 * reference(drive, limit_a)})

    @classmethod
    def percent_of(cls, value: float, drive: Any, limit_a: float = 1.0) -> float:
        """The relative size (%) of an absolute parameter value."""
        return 100.0 * value / _REFERENCE[cls.absolute_cls][1](drive, limit_a)

    @classmethod
    def starts(cls, lines, frfs, base, structure, *, relative=True):
        # relative: the base class's flag; a relative effect's starts are relative sizes whatever it says
        from ..models.two_inertia import TwoInertiaDrive

        out = []
        key = _REFERENCE[cls.absolute_cls][0]
        for s in cls.absolute_cls.starts(lines, frfs, base, structure, relative=True):
            vals = {**base, **{k: x for k, x in s.items() if k in base}}
            drive = TwoInertiaDrive(**{k: vals[k] for k in _DRIVE_FIELDS})
            rel = {k: x for k, x in s.items() if k != key}
            rel[next(iter(cls.units))] = cls.percent_of(s[key], drive)
            out.append(rel)
        return out


_DRIVE_FIELDS = (
    "inertia_motor",
    "inertia_load",
    "damping_motor",
    "damping_load",
    "stiffness",
    "shaft_damping",
    "torque_constant",
    "gear_ratio",
)
# Fitting bounds of the relative sizes (chosen): a millionth of the limit's size to a million times it,
# the absolute effects' span of twelve decades around any physical value
_PCT_BOUNDS = (1e-4, 1e8)


@dataclass(frozen=True, kw_only=True, eq=False)
class RelativeCoulombFriction(RelativeEffect):
    """Coulomb friction in % of the torque at the current limit (``coulomb-friction``, limit not known).

    Parameters
    ----------
    torque_pct : float
        ``100 Tc / (Kt I_lim)``, > 0.
    """

    torque_pct: float
    name: ClassVar[str] = "coulomb-friction"
    absolute_cls: ClassVar[type] = CoulombFriction
    explanation: ClassVar[str] = CoulombFriction.explanation
    units: ClassVar[dict[str, str]] = {"torque_pct": "%"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"torque_pct": _PCT_BOUNDS}
    log_parameters: ClassVar[tuple[str, ...]] = ("torque_pct",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque_pct", v.positive("torque_pct", self.torque_pct, unit="%"))

    def describe(self) -> str:
        return f"Coulomb friction of {self.torque_pct:.3g} % of the torque at the current limit (Kt·I_lim)"


@dataclass(frozen=True, kw_only=True, eq=False)
class RelativeStiffeningSpring(RelativeEffect):
    """Hardening spring sized at the twist of the limit's torque (``stiffening-spring``, limit not known).

    Parameters
    ----------
    stiffening_pct : float
        ``100 k3 θ_lim² / k`` with ``θ_lim = Kt I_lim / k``, > 0.
    """

    stiffening_pct: float
    name: ClassVar[str] = "stiffening-spring"
    absolute_cls: ClassVar[type] = StiffeningSpring
    explanation: ClassVar[str] = StiffeningSpring.explanation
    units: ClassVar[dict[str, str]] = {"stiffening_pct": "%"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"stiffening_pct": _PCT_BOUNDS}
    log_parameters: ClassVar[tuple[str, ...]] = ("stiffening_pct",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffening_pct", v.positive("stiffening_pct", self.stiffening_pct, unit="%"))

    def describe(self) -> str:
        return (
            f"stiffening spring, k3 θ_lim²/k = {self.stiffening_pct:.3g} % at the twist of the current "
            "limit's torque (θ_lim = Kt·I_lim/k)"
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class RelativeBacklash(RelativeEffect):
    """Backlash in % of the twist of the limit's torque (``backlash``, limit not known).

    Parameters
    ----------
    half_width_pct : float
        ``100 b / θ_lim`` with ``θ_lim = Kt I_lim / k``, > 0.
    """

    half_width_pct: float
    name: ClassVar[str] = "backlash"
    absolute_cls: ClassVar[type] = Backlash
    explanation: ClassVar[str] = Backlash.explanation
    units: ClassVar[dict[str, str]] = {"half_width_pct": "%"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"half_width_pct": _PCT_BOUNDS}
    log_parameters: ClassVar[tuple[str, ...]] = ("half_width_pct",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_width_pct", v.positive("half_width_pct", self.half_width_pct, unit="%"))

    def describe(self) -> str:
        return (
            f"backlash of ±{self.half_width_pct:.3g} % of the twist of the current limit's torque (θ_lim = Kt·I_lim/k)"
        )


@dataclass(frozen=True, kw_only=True, eq=False)
class RelativeCurrentLimit(RelativeEffect):
    """Saturation of the current command in % of the nominal limit (``current-limit``, limit not known).

    Parameters
    ----------
    limit_pct : float
        ``100 I_sat / I_lim``, > 0.
    """

    limit_pct: float
    name: ClassVar[str] = "current-limit"
    absolute_cls: ClassVar[type] = CurrentLimit
    explanation: ClassVar[str] = CurrentLimit.explanation
    units: ClassVar[dict[str, str]] = {"limit_pct": "%"}
    bounds: ClassVar[dict[str, tuple[float, float]]] = {"limit_pct": _PCT_BOUNDS}
    log_parameters: ClassVar[tuple[str, ...]] = ("limit_pct",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "limit_pct", v.positive("limit_pct", self.limit_pct, unit="%"))

    def describe(self) -> str:
        return f"current limit at {self.limit_pct:.3g} % of the limit the levels refer to"


#: The relative nonlinear effects by CLI name (the limit not known; module docstring).
RELATIVE_EFFECTS: dict[str, type[NonlinearEffect]] = {
    c.name: c for c in (RelativeCoulombFriction, RelativeStiffeningSpring, RelativeCurrentLimit, RelativeBacklash)
}


def level_class(cls: type[EffectInterface], mode: str | None) -> type[NonlinearEffect]:
    """The class of a nonlinear effect for a level mode (:func:`level_mode`): relative, else absolute."""
    if mode == "relative":
        return RELATIVE_EFFECTS[cls.name]
    return NONLINEAR_EFFECTS[cls.name]


# ------------------------------------------------------------------- levels
@dataclass(frozen=True, kw_only=True, eq=False)
class ExcitationLevel:
    """RMS current (A) and band (Hz) of the random excitation behind an FRF."""

    rms_a: float
    band_hz: tuple[float, float]


def _has_level(frf: FRF, *, relative: bool = False) -> bool:
    try:
        excitation_level(frf, relative=relative)
    except DataError:
        return False
    return True


def level_mode(frfs: Sequence[FRF]) -> str | None:
    """How the current-input FRFs give their excitation levels: ``"absolute"``, ``"relative"`` or None.

    ``absolute`` when every one has an RMS current (``excitation_rms_a``, or
    ``amplitude_pct`` with ``current_limit_a``, of its measurement chain);
    else ``relative`` when every one has ``amplitude_pct`` (the limit it
    refers to unknown: the relative effects apply, module docstring); else
    None (nonlinear effects cannot be fitted).
    """
    current = [f for f in frfs if f.input == "current"]
    if not current:
        return None
    if all(_has_level(f) for f in current):
        return "absolute"
    if all(_has_level(f, relative=True) for f in current):
        return "relative"
    return None


def excitation_level(frf: FRF, *, relative: bool = False) -> ExcitationLevel:
    """The random excitation's RMS current and band, from the FRF's measurement chain.

    RMS: ``chain.excitation_rms_a`` (A) if known, else ``amplitude_pct/100 ·
    current_limit_a`` (the random excitation's amplitude is its RMS). Band:
    ``chain.excitation_band_hz``, default 0 Hz to the FRF's highest line.
    With ``relative`` the RMS is ``amplitude_pct/100`` in units of the
    current limit (whatever the chain says of the limit; the relative
    effects' normalization ``I_lim = 1``, module docstring).

    Raises
    ------
    DataError
        If the level cannot be found (nonlinear effects need it).
    """
    chain = frf.chain
    if relative:
        pct = frf.amplitude_pct
        if pct is None:
            raise DataError(
                f"FRF {frf.input} → {frf.output}: nonlinear effects need the excitation level: "
                "amplitude_pct (in % of the current limit) of its measurement chain"
            )
        rms = pct / 100.0
    else:
        given = None if chain is None else chain.excitation_rms_a
        if given is None:
            pct, lim = (None, None) if chain is None else (chain.amplitude_pct, chain.current_limit_a)
            if pct is None or lim is None:
                raise DataError(
                    f"FRF {frf.input} → {frf.output}: nonlinear effects need the excitation level: "
                    "amplitude_pct and current_limit_a (or excitation_rms_a) of its measurement chain"
                )
            rms = pct / 100.0 * lim
        else:
            rms = given
    if not rms > 0:
        raise DataError(f"FRF {frf.input} → {frf.output}: the excitation RMS must be > 0 A, got {rms!r}")
    band = None if chain is None else chain.excitation_band_hz
    lo, hi = (0.0, float(frf.f_hz[-1])) if band is None else band
    return ExcitationLevel(rms_a=rms, band_hz=(lo, hi))


# -------------------------------------------------------- the equivalent drive
def _drive(base: Any, effects: Sequence[NonlinearEffect]) -> Any:
    """The nonlinear drive (:class:`drivefreq.nonlinear.NonlinearDrive`) of a two-inertia model with the effects.

    Relative effects are sized against ``I_lim = 1`` (the levels are then in units of the limit).
    """
    from ..nonlinear import CubicSpring, Friction, NonlinearDrive, PiecewiseLinearSpring, Saturation

    effects = [e.absolute(base) if isinstance(e, RelativeEffect) else e for e in effects]
    kinds = {type(e) for e in effects}
    if StiffeningSpring in kinds and Backlash in kinds:
        raise ParameterError("backlash and stiffening-spring both replace the harmonic drive's spring; add one of them")
    fc = sum(e.torque_nm for e in effects if isinstance(e, CoulombFriction))
    k3 = sum(e.cubic_stiffness for e in effects if isinstance(e, StiffeningSpring))
    gaps = [e.half_width_rad for e in effects if isinstance(e, Backlash)]
    spring: CubicSpring | PiecewiseLinearSpring
    if gaps:
        spring = PiecewiseLinearSpring(inner_stiffness=0.0, outer_stiffness=base.stiffness, breakpoint_twist=sum(gaps))
    else:
        spring = CubicSpring(linear_stiffness=base.stiffness, cubic_stiffness=k3)
    limits = [e.limit_a for e in effects if isinstance(e, CurrentLimit)]
    return NonlinearDrive(
        inertia_motor=base.inertia_motor,
        inertia_load=base.inertia_load,
        torque_constant=base.torque_constant,
        spring=spring,
        shaft_damping=base.shaft_damping,
        friction_motor=Friction(viscous_damping=base.damping_motor, coulomb_torque=fc),
        friction_load=Friction(viscous_damping=base.damping_load),
        limiter=Saturation(limit=min(limits)) if limits else None,
        gear_ratio=base.gear_ratio,
    )


def level_excitation(levels: Sequence[ExcitationLevel], *, n_points: int = 64) -> Any:
    """The random current excitations of *levels*, prepared once per fit for :func:`equivalent_models`.

    A :class:`drivefreq.nonlinear.RandomExcitation`: the levels' RMS
    currents, their bands and ``n_points`` midpoint lines in each band.
    """
    from ..nonlinear import RandomExcitation

    return RandomExcitation(
        excitation_rms=[lv.rms_a for lv in levels],
        band_hz=[lv.band_hz for lv in levels],
        input="current",
        n_points=n_points,
    )


def equivalent_models(
    base: Any,
    effects: Sequence[NonlinearEffect],
    levels: Sequence[ExcitationLevel] | Any,
    *,
    n_points: int = 64,
    tol: float = 1e-9,
    max_iter: int = 50,
) -> list[Any]:
    """RIDF-equivalent two-inertia drives, one per excitation level.

    The base drive with the effects as its elements, linearized at every
    level at once by :func:`drivefreq.nonlinear.equivalent_gains`: ``Bm``
    becomes the motor friction's RIDF, ``k`` the spring's and ``Kt`` carries
    the limiter's. The load side stays linear (``Bl``): the effects have none
    there.

    Parameters
    ----------
    base : TwoInertiaDrive
    effects : sequence of NonlinearEffect
    levels : sequence of ExcitationLevel, or RandomExcitation
        The levels; a fit passes them prepared once (:func:`level_excitation`,
        which is what a sequence is turned into, with ``n_points``).
    n_points : int
        Midpoint lines per band when *levels* is a sequence.
    tol, max_iter
        Convergence on the log-RMS values and the Newton iterations.

    Raises
    ------
    FitError
        If the self-consistency does not converge, or the friction holds the
        drive at rest at some level.
    """
    from ..nonlinear import RandomExcitation, equivalent_gains

    excitation = levels if isinstance(levels, RandomExcitation) else level_excitation(levels, n_points=n_points)
    sol = equivalent_gains(_drive(base, effects), excitation, tol=tol, max_iter=max_iter)
    if not sol.converged.all():
        raise FitError(f"the random-input describing-function equivalent did not converge in {max_iter} iterations")
    if sol.stuck.any():
        raise FitError(
            "at an excitation level of the fit the Coulomb friction holds the drive at rest "
            "(no moving random-input equivalent)"
        )
    g = sol.gains
    return [
        replace(base, damping_motor=float(bm), stiffness=float(k), torque_constant=float(base.torque_constant * n))
        for n, bm, k in zip(g["limiter"], g["friction-motor"], g["spring"])
    ]


def equivalent_model(
    base: Any, effects: Sequence[NonlinearEffect], level: ExcitationLevel, *, n_points: int = 64
) -> Any:
    """The RIDF-equivalent two-inertia drive at one excitation level (see :func:`equivalent_models`)."""
    if getattr(base, "structure", "") != "two-inertia":
        raise ParameterError(f"nonlinear effects need the two-inertia model, not {getattr(base, 'structure', base)!r}")
    return equivalent_models(base, effects, [level], n_points=n_points)[0]


def _linear_rms(base: dict[str, float], frfs: Sequence[FRF], relative: bool = False) -> np.ndarray | None:
    """RMS (motor velocity, twist) of the linear base drive at the levels of the FRFs, shape (levels, 2), or None."""
    from ..models.two_inertia import TwoInertiaDrive
    from ..nonlinear import equivalent_gains

    levels = [
        excitation_level(f, relative=relative)
        for f in frfs
        if f.input == "current" and _has_level(f, relative=relative)
    ]
    if not levels or "stiffness" not in base:
        return None
    drive = TwoInertiaDrive(
        **{
            k: base[k]
            for k in (
                "inertia_motor",
                "inertia_load",
                "damping_motor",
                "damping_load",
                "stiffness",
                "shaft_damping",
                "torque_constant",
                "gear_ratio",
            )
        }
    )
    rms = equivalent_gains(_drive(drive, ()), level_excitation(levels)).rms
    return np.stack([rms["motor-velocity"], rms["shaft-twist"]], axis=1)
