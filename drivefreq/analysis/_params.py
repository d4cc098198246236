"""Parameter layout of a model structure with effects (private).

A fit works on one flat vector of *internal* coordinates: ``ln θ`` for
positive parameters that span decades (inertias, stiffness, dampings,
frequencies), ``θ`` itself for the others (a delay, which may be 0). This
module maps between the physical parameters of a structure (plus its
effects) and that vector, holds the bounds, and builds the model.

Parameter names: the model's own field names (``inertia_motor``, ...) and,
for an effect, ``EFFECT.PARAM`` (``structural-mode.f_hz``); a second effect
of the same kind is ``structural-mode#2.f_hz``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models.effects import Effect, EffectInterface
from ..models.first_order import FirstOrderAxis
from ..models.two_inertia import TwoInertiaDrive

__all__: list[str] = []

#: Relative span of the bounds of a positive parameter around its start (chosen:
#: six decades either way never binds a physical fit, and keeps the optimizer
#: away from overflow on a flat direction).
_SPAN = 1e6


@dataclass(frozen=True, kw_only=True)
class StructureInfo:
    """How a model structure is fitted.

    ``build`` makes the model from a dict of every parameter in ``names``
    (default ``cls(**values)``); ``values_of`` reads that dict back from a
    model (default ``model.parameters()``); ``starts(frfs, kt)`` gives
    data-driven start values (optional).
    """

    name: str
    cls: type
    #: parameters that are fitted (unless the caller fixes them); all others are held at their start value
    fitted: tuple[str, ...]
    #: fitted parameters that may physically be 0 (fitted linearly with a bound at 0)
    may_be_zero: tuple[str, ...] = ()
    #: any one of these, fixed at a value > 0, fixes the unidentifiable scale of
    #: current → motion responses (Kt and the inertias scale together)
    scale_parameters: tuple[str, ...] = ()
    #: fitted parameters of either sign (fitted linearly, unbounded)
    signed: tuple[str, ...] = ()
    #: the parameter fixed by default to fix the scale
    default_scale: str = "torque_constant"
    #: its value when the start comes from the data (a normalization)
    default_kt: float = 1.0
    note: str = ""
    names: tuple[str, ...] = ()
    units: dict[str, str] = field(default_factory=dict)
    build: Callable[[dict[str, float]], Any] | None = None
    values_of: Callable[[Any], dict[str, float]] | None = None
    starts: Callable[..., list[dict[str, float]]] | None = None
    #: why a held parameter is held (default: not identifiable from FRFs)
    held_reasons: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.names:
            object.__setattr__(self, "names", tuple(f.name for f in dataclasses.fields(self.cls)))
        if not self.units:
            object.__setattr__(self, "units", dict(getattr(self.cls, "units", {})))

    def make(self, values: dict[str, float]) -> Any:
        if self.build is not None:
            return self.build(values)
        return self.cls(**{n: values[n] for n in self.names})

    def read(self, model: Any) -> dict[str, float]:
        vals = self.values_of(model) if self.values_of is not None else dict(model.parameters())
        return {n: float(vals[n]) for n in self.names}


_GEAR = {"gear_ratio": "reporting only"}

STRUCTURES: dict[str, StructureInfo] = {
    "two-inertia": StructureInfo(
        name="two-inertia",
        cls=TwoInertiaDrive,
        fitted=(
            "inertia_motor",
            "inertia_load",
            "damping_motor",
            "damping_load",
            "stiffness",
            "shaft_damping",
            "torque_constant",
        ),
        may_be_zero=("damping_motor", "damping_load", "shaft_damping"),
        scale_parameters=("torque_constant", "inertia_motor", "inertia_load", "stiffness"),
        held_reasons=_GEAR,
    ),
    "first-order": StructureInfo(
        name="first-order",
        cls=FirstOrderAxis,
        fitted=("inertia_motor", "damping_motor", "torque_constant"),
        may_be_zero=("damping_motor",),
        scale_parameters=("torque_constant", "inertia_motor"),
        held_reasons=_GEAR,
        note=(
            "a rigid axis shows only the sums Jm+Jl and Bm+Bl: the fit adjusts inertia_motor and "
            "damping_motor and holds inertia_load and damping_load at their start values"
        ),
    ),
}


def register_structure(info: StructureInfo) -> None:
    """Make a further model structure fittable (used by the structural models)."""
    STRUCTURES[info.name] = info


def structure_info(name: str) -> StructureInfo:
    if name not in STRUCTURES:
        raise ParameterError(f"model={name!r} is not a fittable structure; use one of {', '.join(STRUCTURES)}")
    return STRUCTURES[name]


@dataclass(frozen=True, kw_only=True)
class Slot:
    """One block of parameters: the base model (prefix '') or one effect."""

    prefix: str
    kind: str  # "base" | "linear" | "nonlinear"
    cls: type
    names: tuple[str, ...]
    units: dict[str, str]
    log: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]

    def full(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    @property
    def effect(self) -> type[EffectInterface]:
        """The class of an effect's slot (callers never ask the base model's)."""
        assert issubclass(self.cls, EffectInterface), f"slot {self.prefix!r} holds an effect"
        return self.cls


@dataclass(frozen=True, kw_only=True)
class Layout:
    """All parameters of a structure + effects, which are free, and how to build the model."""

    structure: StructureInfo
    slots: tuple[Slot, ...]
    values: dict[str, float]  # every parameter (full name) -> value (start or fixed)
    free: tuple[str, ...]  # fitted parameters, in vector order
    fixed_reason: dict[str, str]  # fixed parameter -> why
    log: dict[str, bool] = field(default_factory=dict)
    lo: dict[str, float] = field(default_factory=dict)
    hi: dict[str, float] = field(default_factory=dict)
    typ: dict[str, float] = field(default_factory=dict)  # typical size of a linear parameter (difference steps)
    held_by_caller: frozenset[str] = frozenset()  # fixed by the caller or the scale rule (not merely held)

    # ----------------------------------------------------------- vectors
    def to_internal(self, values: dict[str, float]) -> np.ndarray:
        out = []
        for n in self.free:
            x = float(np.clip(values[n], self.lo[n], self.hi[n]))
            out.append(math.log(x) if self.log[n] else x)
        return np.array(out)

    def bounds_internal(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [math.log(self.lo[n]) if self.log[n] else self.lo[n] for n in self.free]
        hi = [math.log(self.hi[n]) if self.log[n] else self.hi[n] for n in self.free]
        return np.array(lo), np.array(hi)

    def from_internal(self, u: np.ndarray) -> dict[str, float]:
        vals = dict(self.values)
        for n, x in zip(self.free, u):
            vals[n] = math.exp(x) if self.log[n] else float(x)
        return vals

    def fixed_values(self) -> tuple[dict[str, float], dict[str, str]]:
        """(values, reasons) of the parameters the caller or the scale rule fixed (not the held ones)."""
        keep = {n: r for n, r in self.fixed_reason.items() if n in self.held_by_caller}
        return {n: self.values[n] for n in keep}, keep

    # ------------------------------------------------------------- build
    def unit(self, full: str) -> str:
        for s in self.slots:
            for n in s.names:
                if s.full(n) == full:
                    return s.units.get(n, "")
        return ""

    def build(self, values: dict[str, float]) -> tuple[Any, tuple[Effect, ...], tuple[Any, ...]]:
        """(base model, linear effects, nonlinear effects) at these parameter values."""
        model = self.structure.make(values)
        linear: list[Effect] = []
        nonlinear: list[Any] = []
        for s in self.slots[1:]:
            obj = s.cls(**{n: values[s.full(n)] for n in s.names})
            (linear if s.kind == "linear" else nonlinear).append(obj)
        return model, tuple(linear), tuple(nonlinear)

    @property
    def structure_name(self) -> str:
        names = [s.prefix.split("#")[0] for s in self.slots[1:]]
        return "+".join([self.structure.name, *names])


def _effect_slot(cls: type[EffectInterface], prefix: str, kind: str) -> Slot:
    names = tuple(f.name for f in dataclasses.fields(cls))
    return Slot(
        prefix=prefix,
        kind=kind,
        cls=cls,
        names=names,
        units=dict(cls.units),
        log=tuple(getattr(cls, "log_parameters", ())),
        bounds=dict(getattr(cls, "bounds", {})),
    )


def make_layout(
    structure: str,
    base_values: dict[str, float],
    effects: list[tuple[type[EffectInterface], dict[str, float], str]],
    fixed: dict[str, float],
    reasons: dict[str, str] | None = None,
) -> Layout:
    """Build the layout.

    Parameters
    ----------
    structure : str
        Name in :data:`STRUCTURES`.
    base_values : dict
        Start values of the base model's parameters (every field).
    effects : list of (effect class, start values, kind)
        ``kind`` is ``"linear"`` or ``"nonlinear"``.
    fixed : dict
        Full parameter name -> value held fixed (user's choice or the scale).
    reasons : dict, optional
        Why a fixed parameter is fixed (default "fixed by the caller").
    """
    reasons = reasons or {}
    info = structure_info(structure)
    names = info.names
    base = Slot(
        prefix="",
        kind="base",
        cls=info.cls,
        names=names,
        units=dict(info.units),
        log=tuple(n for n in info.fitted),
        bounds={},
    )
    slots = [base]
    counts: dict[str, int] = {}
    for ecls, _, kind in effects:
        counts[ecls.name] = counts.get(ecls.name, 0) + 1
        prefix = ecls.name if counts[ecls.name] == 1 else f"{ecls.name}#{counts[ecls.name]}"
        slots.append(_effect_slot(ecls, prefix, kind))

    values: dict[str, float] = {}
    free: list[str] = []
    reason: dict[str, str] = {}
    log: dict[str, bool] = {}
    typ: dict[str, float] = {}
    lo: dict[str, float] = {}
    hi: dict[str, float] = {}
    all_names = {s.full(n) for s in slots for n in s.names}
    damp_scale = max([abs(float(base_values[n])) for n in info.may_be_zero] or [1.0])
    for key in fixed:
        if key not in all_names:
            raise ParameterError(
                f"fixed parameter {key!r} is not a parameter of {structure} with these effects; "
                f"use one of {', '.join(sorted(all_names))}"
            )
    for n in names:
        v = float(base_values[n])
        if n in fixed:
            values[n] = float(fixed[n])
            reason[n] = reasons.get(n, "fixed by the caller")
        elif n not in info.fitted:
            values[n] = v
            reason[n] = info.held_reasons.get(n, "held (not identifiable from these FRFs)")
        elif n in info.signed:
            values[n] = v
            free.append(n)
            log[n] = False
            lo[n], hi[n] = -math.inf, math.inf
            typ[n] = max(abs(v), 1e-6)
        elif n in info.may_be_zero:
            # may physically be 0: linear coordinate, bounded below by 0 (a log would never reach 0)
            values[n] = v
            free.append(n)
            log[n] = False
            lo[n], hi[n] = 0.0, math.inf
            typ[n] = max(abs(v), 1e-3 * damp_scale, 1e-300)
        else:
            if not v > 0:
                raise ParameterError(f"start value {n}={v!r} must be > 0")
            values[n] = v
            free.append(n)
            log[n] = True
            lo[n], hi[n] = v / _SPAN, v * _SPAN
    for s, (ecls, start, _) in zip(slots[1:], effects):
        for n in s.names:
            full = s.full(n)
            if full in fixed:
                values[full] = float(fixed[full])
                reason[full] = reasons.get(full, "fixed by the caller")
                continue
            like = getattr(ecls, "start_like", {}).get(n, n)
            values[full] = float(start[n] if n in start else start[like])
            free.append(full)
            log[full] = n in s.log
            lo[full], hi[full] = s.bounds.get(n, (1e-300, 1e300) if n in s.log else (-math.inf, math.inf))
            span = hi[full] - lo[full]
            typ[full] = max(abs(values[full]), 1e-3 * span if math.isfinite(span) else 1.0, 1e-300)
    return Layout(
        structure=info,
        slots=tuple(slots),
        values=values,
        free=tuple(free),
        fixed_reason=reason,
        log=log,
        lo=lo,
        hi=hi,
        typ=typ,
        held_by_caller=frozenset(fixed),
    )


def resolve_effect(item: Any) -> tuple[type[EffectInterface], dict[str, float], str]:
    """(class, given start values, kind) of an effect given as an object, class or spec string."""
    from ..models.effects import LINEAR_EFFECTS, split_effect_spec
    from .nonlinear import NONLINEAR_EFFECTS, RELATIVE_EFFECTS

    if isinstance(item, str):
        name, given = split_effect_spec(item)
        cls = LINEAR_EFFECTS.get(name) or NONLINEAR_EFFECTS.get(name)
        if cls is None:
            known = ", ".join([*LINEAR_EFFECTS, *NONLINEAR_EFFECTS])
            raise ParameterError(f"effect {name!r} is not known; use one of {known}")
        # a nonlinear effect's start may be absolute or relative to the current limit (the fit takes the
        # form the FRFs' levels allow, analysis.nonlinear.level_mode)
        owner = {key: c for c in (cls, RELATIVE_EFFECTS.get(name)) if c is not None for key in c.units}
        allowed = list(owner)
        for key in given:
            if key not in allowed:
                raise ParameterError(f"effect {name!r} has no parameter {key!r}; use {', '.join(allowed)}")
        if len({owner[key] for key in given}) > 1:
            raise ParameterError(f"effect {name!r}: give either the absolute size or the relative one, not both")
        for key, value in given.items():  # start values: within the range the fit searches
            lo, hi = getattr(owner[key], "bounds", {}).get(key, (-math.inf, math.inf))
            if not (math.isfinite(value) and lo <= value <= hi):
                unit = owner[key].units[key]
                raise ParameterError(
                    f"effect {name!r}: start value {key}={value!r} must be finite and within the "
                    f"range the fit searches, [{lo:g}, {hi:g}]{'' if unit == '1' else ' ' + unit}"
                )
    elif isinstance(item, type):
        cls, given = item, {}
    else:
        cls, given = type(item), dict(item.parameters())
    kind = "linear" if issubclass(cls, Effect) else "nonlinear"
    return cls, given, kind
