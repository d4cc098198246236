"""Which fitted effects mean something: the rules that keep a number from being shown as a finding.

A candidate effect that lowers the criterion is still no finding when the
data do not determine it. Its fit is then "not identifiable from these
data", listed with the reason and not ranked (:mod:`~drivefreq.analysis.diagnosis`):

- **On a search bound.** The optimum sits where the search stopped, not
  where the data put it: in that direction the data set no limit, and the
  number is the bound's (a delay of 0, a damping ratio of 0.95). So is a
  value without a standard error within :data:`BOUND_RTOL` of its bound:
  the search approaches a bound it is pushed against without landing on it
  (a structural mode's strength of 1.00001e-4 against its bound 1e-4 is the
  bound's number, not a measured one).
- **Outside the data's band.** A structural mode whose resonance or
  anti-resonance lies outside the lines measured shows only its tail, which
  any smooth block (a gain, a lag, the drive's own parameters) imitates.
- **Above Nyquist.** With the sample rate known (the chain's ``fs_hz``) a
  sampled test carries nothing above ``fs/2``; a resonance or a
  current-loop bandwidth fitted there is the fit's extrapolation.
- **Not resolved.** A standard error at least as large as the value (or
  none: a direction of the fit the data do not constrain) means the data do
  not tell the parameter from zero (a delay shorter than the phase noise can
  resolve, a friction torque lost in the noise). Where the structure
  itself leaves a combination of its parameters undetermined (a load-side
  output with the torque constant held and the load damping free: N/D has
  five numbers for six base parameters, and all six move along the family), an
  effect parameter that shares that direction has no standard error either,
  though the data place it (the fit ends at the same value from any start):
  that alone does not make the effect "not identifiable"; the other rules
  still apply. Where that combination is determined only loosely (a free
  parameter of the structure with a standard error at least its value), an
  effect parameter's standard error is judged with the structure's
  parameters held (its conditional standard error): a relative size such as
  ``stiffening_pct`` is measured against the drive's own stiffness, whose
  loose direction it then shares without being any less placed by the
  change with level.

The band is that of the used lines of all FRFs (the union of their
ranges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..frf import FRF

__all__ = ["NotIdentifiable", "effect_reason", "data_band", "nyquist_hz", "BOUND_RTOL"]

#: Relative distance to a search bound under which a value without a standard error is the bound's (chosen:
#: no candidate parameter is known to 0.1 % without a standard error to say so, and the search stops well
#: inside it when pushed against a bound).
BOUND_RTOL = 1e-3

#: The frequency parameters of the linear effects (Hz); their band rules are in the module docstring.
_RESONANCES = {"structural-mode": ("f_hz",)}
_BANDWIDTHS = {"current-loop-lag": ("fc_hz",)}


@dataclass(frozen=True, kw_only=True)
class NotIdentifiable:
    """A candidate the data cannot determine: the effect and why (one sentence)."""

    effect: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        return {"effect": self.effect, "reason": self.reason}


def data_band(result: Any) -> tuple[float, float]:
    """(lowest, highest) used line of a fit's FRFs, Hz."""
    lines = result.statistics.lines
    return min(float(ln.f_hz[0]) for ln in lines), max(float(ln.f_hz[-1]) for ln in lines)


def nyquist_hz(frfs: tuple[FRF, ...]) -> float | None:
    """Half the lowest sample rate the FRFs state (their measurement chain's ``fs_hz``), or None."""
    rates = [f.chain.fs_hz for f in frfs if f.chain is not None and f.chain.fs_hz is not None]
    rates = [r for r in rates if r > 0]
    return 0.5 * min(rates) if rates else None


def effect_reason(result: Any, slot_index: int) -> str | None:
    """Why the effect in layout slot ``slot_index`` (1 = the first effect) of a fit is not identifiable, or None.

    Rules: module docstring.
    """
    slot = result.layout.slots[slot_index]
    name = slot.prefix.split("#")[0]
    params = {n: result.parameters[slot.full(n)] for n in slot.names}
    bounds = getattr(result.effects[slot_index - 1], "bounds", {})
    for n, p in params.items():
        if p.fixed:
            continue
        if p.note == "at its fitting bound" or _near_bound(p, bounds.get(n)):
            return f"{n} = {p.value:.3g}{_unit(p)} sits on its search bound: the data set no limit there"
    lo, hi = data_band(result)
    for n in _RESONANCES.get(name, ()):
        f_res = params[n].value
        f_anti = f_res / math.sqrt(1.0 + params["strength"].value) if "strength" in params else f_res
        for what, f in (("resonance", f_res), ("anti-resonance", f_anti)):
            if not lo <= f <= hi:
                return (
                    f"its {what} at {f:.3g} Hz is outside the data's band {lo:.4g}–{hi:.4g} Hz: only its "
                    "tail shows, which other blocks imitate"
                )
    nyq = nyquist_hz(result.frfs)
    for n in (*_RESONANCES.get(name, ()), *_BANDWIDTHS.get(name, ())):
        if nyq is not None and params[n].value > nyq:
            return (
                f"{n} = {params[n].value:.3g} Hz is above the Nyquist frequency {nyq:.4g} Hz of the test: "
                "a sampled test carries nothing there"
            )
    for n, p in params.items():
        if p.fixed:
            continue
        if p.std is None:
            if _base_undetermined(result):
                continue  # the structure's own undetermined combination reaches this column (module docstring)
            return f"{n} is not determined by these data ({p.note or 'no standard error'})"
        if p.std >= abs(p.value) and _std_given_base(result, slot.full(n), p.std) >= abs(p.value):
            return (
                f"{n} = {p.value:.3g} ± {p.std:.2g}{_unit(p)}: the standard error is as large as the value, "
                "the data do not tell it from zero"
            )
    return None


def _near_bound(p: Any, bound: tuple[float, float] | None) -> bool:
    """True if a fitted value without a standard error is within BOUND_RTOL of its search bound."""
    if bound is None or p.std is not None:
        return False
    return any(abs(p.value - b) <= BOUND_RTOL * max(abs(p.value), abs(b)) for b in bound)


def _base_undetermined(result: Any) -> bool:
    """True when a free parameter of the fit's structure itself has no standard error (not identifiable)."""
    return any(
        q.std is None and not q.fixed and q.note == "not identifiable from these data"
        for name, q in result.parameters.items()
        if name in result.layout.slots[0].names
    )


def _std_given_base(result: Any, name: str, std: float) -> float:
    """The standard error of parameter *name* with the structure's own parameters held, where those are not
    resolved (a free one with a standard error at least its value); else *std* itself (module docstring)."""
    base = [
        n
        for n in result.layout.slots[0].names
        if n in result.parameters
        and not result.parameters[n].fixed
        and result.parameters[n].std is not None
        and result.parameters[n].std >= abs(result.parameters[n].value)
    ]
    names = list(result.correlation_names)
    if not base or name not in names:
        return std
    held = [names.index(n) for n in result.layout.slots[0].names if n in names]
    r = np.asarray(result.correlations)
    i = names.index(name)
    r_eb = r[i, held]
    # the share of the parameter's variance its correlation with the structure's parameters explains
    explained = float(r_eb @ np.linalg.pinv(r[np.ix_(held, held)], rcond=1e-12) @ r_eb)
    return std * math.sqrt(max(0.0, 1.0 - explained))


def _unit(p: Any) -> str:
    return "" if p.unit in ("", "1") else f" {p.unit}"
