"""The rig's plants as continuous linear systems: adapters, hidden effects, filters (private).

A drivefreq linear model, a model wrapped in ``WithEffects`` or a
python-control LTI system becomes a :class:`_Linear`: the single column of
``(A, B, C, D)`` that the command drives, with the quantity names of the
outputs. Hidden effects become a :class:`_CurrentPath`: the rational ones as
a state-space pre-filter in series with the plant, the delays summed (the
simulation applies them exactly), the current-loop lag also on its own (the
measured current sees it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from .. import lti, quantities
from ..chain import Lowpass
from ..errors import ParameterError
from ..models.effects import CurrentLoopLag, Effect, TimeDelay, WithEffects

__all__ = ["butterworth"]


def butterworth(order: int, fc_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """``(num, den)`` of an analog Butterworth low-pass of *order* with −3 dB at *fc_hz* (:class:`drivefreq.Lowpass`)."""
    n = v.positive_int("anti_alias_order", order)
    return Lowpass(f_hz=v.positive("anti_alias_hz", fc_hz, unit="Hz"), order=n).rational()


@dataclass(frozen=True, eq=False)
class _Linear:
    core: lti.SingleInputSS  # command input column -> native outputs
    names: tuple[str, ...]  # quantity names of the native outputs
    structure: str


@dataclass(frozen=True, eq=False)
class _CurrentPath:
    prefilter: lti.SingleInputSS | None  # rational effects before the plant
    lag: lti.SingleInputSS | None  # current-loop lag (seen by the measured current)
    delay_s: float


def _identity() -> lti.SingleInputSS:
    return lti.SingleInputSS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.ones(1))


def _chain(systems: Sequence[lti.SingleInputSS | None]) -> lti.SingleInputSS | None:
    out = None
    for s in systems:
        if s is not None:
            out = s if out is None else lti.series(out, s)
    return out


def _chain_to(systems: Sequence[lti.SingleInputSS | None], last: lti.SingleInputSS) -> lti.SingleInputSS:
    """:func:`_chain` of *systems*, then *last* (always there, so the chain is too)."""
    head = _chain(systems)
    return last if head is None else lti.series(head, last)


def _current_path(effects: Sequence[Effect]) -> _CurrentPath:
    pre, lag, delay = [], [], 0.0
    for e in effects:
        if isinstance(e, TimeDelay):
            delay += e.delay_s
            continue
        r = e.rational()
        if r is None:
            raise ParameterError(
                f"effect {e.name!r} has no rational form and is not a delay; the rig cannot simulate it"
            )
        ss = lti.rational_ss(r.num, r.den)
        pre.append(ss)
        if isinstance(e, CurrentLoopLag):
            lag.append(ss)
    return _CurrentPath(prefilter=_chain(pre), lag=_chain(lag), delay_s=delay)


def _from_control(sys: Any, input: str, plant_outputs: tuple[str, ...] | None) -> _Linear:
    import control

    ss = control.ss(sys)
    if not ss.isctime():
        raise ParameterError("the python-control system must be continuous-time (dt=0)")
    labels_in, labels_out = list(ss.input_labels), list(ss.output_labels)
    if input in labels_in:
        j = labels_in.index(input)
    elif ss.ninputs == 1:
        j = 0
    else:
        raise ParameterError(f"the python-control system has inputs {labels_in}; name one {input!r}")
    names = tuple(plant_outputs) if plant_outputs is not None else tuple(labels_out)
    if len(names) != ss.noutputs:
        raise ParameterError(f"plant_outputs names {len(names)} outputs, the system has {ss.noutputs}")
    for q in names:
        try:
            quantities.check_output(q)
        except ParameterError:
            raise ParameterError(
                f"output {q!r} of the python-control system is not a quantity name; give "
                "Rig(plant_outputs=('motor-velocity', ...))"
            ) from None
    a, b, c, d = (np.asarray(m, float) for m in (ss.A, ss.B, ss.C, ss.D))
    return _Linear(core=lti.SingleInputSS(a, b[:, j], c, d[:, j]), names=names, structure="python-control")


def _adapt(plant: Any, input: str, plant_outputs: tuple[str, ...] | None) -> tuple[Any, tuple[Effect, ...]]:
    """(_Linear or TimeDomainPlant, effects of a WithEffects wrapper)."""
    effects: tuple[Effect, ...] = ()
    if isinstance(plant, WithEffects):
        effects, plant = plant.effects, plant.model
    if hasattr(plant, "matrices") and hasattr(plant, "inputs") and hasattr(plant, "outputs"):
        if input not in plant.inputs:
            raise ParameterError(
                f"input={input!r} is not an input of the {plant.structure} model; use one of {', '.join(plant.inputs)}"
            )
        a, b, c, d = plant.matrices
        j = plant.inputs.index(input)
        return _Linear(
            core=lti.SingleInputSS(a, b[:, j], c, d[:, j]), names=tuple(plant.outputs), structure=plant.structure
        ), effects
    if type(plant).__module__.split(".")[0] == "control":
        return _from_control(plant, input, plant_outputs), effects
    if callable(getattr(plant, "simulate", None)) and hasattr(plant, "outputs"):  # a TimeDomainPlant
        if effects:
            raise ParameterError("wrap time-domain plants' effects with Rig(hidden=...), not WithEffects")
        return plant, effects
    raise ParameterError(
        f"plant of type {type(plant).__name__} is neither a drivefreq linear model, a "
        "python-control LTI system nor a TimeDomainPlant (outputs + simulate())"
    )
