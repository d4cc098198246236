"""Which physical effect is missing: add each candidate, refit, rank.

For a fitted model that does not match the data within noise, every
candidate effect of the library (``structural-mode``, ``time-delay``,
``current-loop-lag``, and — when FRFs at two or more excitation levels are
given — the nonlinear ``coulomb-friction``, ``stiffening-spring``,
``current-limit``, ``backlash``) is added in turn and the whole model is
refitted (starts for the new effect from the residual). Candidates are
ranked by an information criterion on the weighted residual — BIC
``χ² + p ln N`` by default (AIC ``χ² + 2p`` on request), ``N = 2·lines`` —
so extra parameters must earn their place: a candidate is *suggested* only
if it lowers the criterion by at least ``min_improvement`` (default 10, the
"very strong evidence" step of Kass & Raftery 1995, chosen) **and** lowers
χ² per line by at least 10 % (``MIN_FALL``, chosen): with very precise data
any flexible block buys a statistically significant sliver of a small
systematic error (an estimator's leakage, a sampling hold), and that sliver
is not what is missing. A structural mode that moves one of the drive's own
modes (inside the band) by more than 25 % has taken that resonance over
instead of adding one, and is not suggested either.

When the model is within noise (:mod:`drivefreq.analysis.stats`), nothing is
tried and nothing is suggested.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models.effects import LINEAR_EFFECTS
from .bands import FailingBand, failing_bands
from ._engine import one_blas_thread, using_reference
from ._params import resolve_effect
from .fitting import FitResult, fit, refit
from .nonlinear import NONLINEAR_EFFECTS, _has_level, excitation_level
from .stats import NOISE_TOLERANCE

__all__ = ["Suggestion", "Diagnosis", "diagnose", "diagnose_fit", "candidate_effects", "MIN_IMPROVEMENT", "MIN_FALL"]

#: Criterion drop an effect must achieve to be suggested (chosen: Kass & Raftery's "very strong").
MIN_IMPROVEMENT = 10.0
#: Relative fall of χ² per line an effect must achieve to be suggested (chosen, see the module docstring).
MIN_FALL = 0.1
#: Effects that may appear more than once in a model.
_REPEATABLE = ("structural-mode",)


@dataclass(frozen=True, kw_only=True, eq=False)
class Suggestion:
    """One candidate effect, added and refitted.

    Attributes
    ----------
    effect : str
        Effect name (``structural-mode``, ...).
    parameters : dict of str to float
        Its fitted parameters (``f_hz``, ``zeta``, ``delay_s``, ``fc_hz``, ...).
    stds : dict of str to float or None
        Their standard errors.
    description : str
        The fitted effect in words (``structural mode at 14.6 Hz, ζ 0.04``).
    explanation : str
        One sentence on the physics.
    chi2_before, chi2_after : float
        χ² per line without and with the effect.
    rms_db_before, rms_db_after : float
    delta_criterion : float
        Change of the information criterion (negative: better).
    earns_place : bool
        ``delta_criterion <= -min_improvement``,
        ``chi2_after <= (1 - MIN_FALL) · chi2_before`` and, for a structural
        mode, the drive's own modes inside the band stay within 25 % of
        their frequencies (an added mode must add, not replace).
    remark : str
        Why it does not earn its place ('' when it does).
    fit : FitResult
        The refitted model with the effect.
    """

    effect: str
    parameters: dict[str, float]
    stds: dict[str, float | None]
    description: str
    explanation: str
    chi2_before: float
    chi2_after: float
    rms_db_before: float
    rms_db_after: float
    delta_criterion: float
    earns_place: bool
    remark: str
    fit: FitResult

    def as_dict(self) -> dict[str, Any]:
        """The JSON form of the ``compare`` command."""
        return {"effect": self.effect, "parameters": dict(self.parameters),
                "error_after": {"chi2_per_line": self.chi2_after, "rms_db": self.rms_db_after},
                "explanation": self.explanation, "description": self.description,
                "delta_criterion": self.delta_criterion}


@dataclass(frozen=True, kw_only=True, eq=False)
class Diagnosis:
    """Where a fitted model fails and what is missing.

    Attributes
    ----------
    fit : FitResult
        The model as fitted.
    bands : tuple of FailingBand
    within_noise : bool
    candidates : tuple of Suggestion
        Every candidate tried, ranked by the criterion (best first).
    suggestions : tuple of Suggestion
        The candidates that earn their place, best first; empty when the
        model is within noise or nothing helps enough.
    criterion : str
        ``"bic"`` or ``"aic"``.
    message : str
        One line: what the diagnosis found.
    notes : tuple of str
        Remarks (e.g. why nonlinear effects were not tried, or which
        candidate could not be fitted and why).
    """

    fit: FitResult
    bands: tuple[FailingBand, ...]
    within_noise: bool
    candidates: tuple[Suggestion, ...]
    suggestions: tuple[Suggestion, ...]
    criterion: str
    message: str
    notes: tuple[str, ...] = ()


def candidate_effects(result: FitResult) -> tuple[str, ...]:
    """Effect names worth trying on a fitted model (see module docstring).

    Linear effects need an FRF from the current input; nonlinear ones need
    the two-inertia structure and current-input FRFs at two or more known
    excitation levels (:func:`~drivefreq.analysis.nonlinear.excitation_level`).
    """
    current = [f for f in result.frfs if f.input == "current"]
    if not current:
        return ()
    present = {getattr(e, "name", "") for e in result.effects}
    names = [n for n in LINEAR_EFFECTS if n in _REPEATABLE or n not in present]
    levels = {excitation_level(f).rms_a for f in current if _has_level(f)}
    if len(levels) >= 2 and result.layout.structure.name == "two-inertia":
        names += [n for n in NONLINEAR_EFFECTS if n not in present]
    return tuple(names)


def _level_note(result: FitResult) -> str:
    """Why nonlinear effects were not tried although the FRFs differ in amplitude_pct, or ''."""
    amps = {f.amplitude_pct for f in result.frfs if f.input == "current" and f.amplitude_pct is not None}
    known = {excitation_level(f).rms_a for f in result.frfs if f.input == "current" and _has_level(f)}
    if len(amps) >= 2 and len(known) < 2:
        return ("the FRFs are at several amplitude_pct levels but without current_limit_a (or excitation_rms_a) "
                "metadata, so nonlinear effects were not tried")
    return ""


def _criterion(result: FitResult, criterion: str) -> float:
    return result.bic if criterion == "bic" else result.aic


def _new_effect(before: FitResult, after: FitResult) -> Any:
    return after.effects[len(before.effects)]


def _suggestion(before: FitResult, after: FitResult, criterion: str, min_improvement: float) -> Suggestion:
    effect = _new_effect(before, after)
    slot = after.layout.slots[len(before.effects) + 1]
    params = {n: after.parameters[slot.full(n)].value for n in slot.names}
    stds = {n: after.parameters[slot.full(n)].std for n in slot.names}
    delta = _criterion(after, criterion) - _criterion(before, criterion)
    sb, sa = before.statistics, after.statistics
    if delta > -min_improvement:
        remark = f"lowers the {criterion.upper()} by less than {min_improvement:g}"
    elif sa.chi2_per_line > (1.0 - MIN_FALL) * sb.chi2_per_line:
        remark = f"lowers χ² per line by less than {MIN_FALL:.0%}"
    elif effect.name == "structural-mode" and _takes_over(before, after):
        remark = "takes over the drive's own resonance instead of adding one (a re-parametrization)"
    else:
        remark = ""
    return Suggestion(effect=effect.name, parameters=params, stds=stds, description=effect.describe(),
                      explanation=effect.explanation, chi2_before=sb.chi2_per_line, chi2_after=sa.chi2_per_line,
                      rms_db_before=sb.rms_db, rms_db_after=sa.rms_db, delta_criterion=float(delta),
                      earns_place=not remark, remark=remark, fit=after)


def _mode_frequencies(model: Any) -> list[float]:
    """Natural frequencies (Hz) of a model's oscillatory modes and anti-resonance."""
    out = [m.f_hz for m in model.modes() if m.f_hz is not None and (m.zeta is None or m.zeta < 1)]
    if hasattr(model, "antiresonance"):
        out.append(model.antiresonance().f_hz)
    return [float(f) for f in out]


def _takes_over(before: FitResult, after: FitResult) -> bool:
    """True if a mode of the base model inside the data's band moved by more than 25 % (chosen)."""
    f = [fr.f_hz for fr in before.frfs]
    lo, hi = min(float(x[0]) for x in f), max(float(x[-1]) for x in f)
    new = _mode_frequencies(after.base)
    for f0 in _mode_frequencies(before.base):
        if lo <= f0 <= hi and not any(abs(f1 / f0 - 1.0) <= 0.25 for f1 in new):
            return True
    return False


def _cores() -> int:
    """Cores this process may run on (the affinity mask where the platform has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _refit_each(result: FitResult, specs: Sequence[tuple], noise_tolerance: float, *,
                workers: int | None = None) -> list[FitResult | FitError]:
    """Each candidate added to ``result`` and refitted, in order; a candidate whose fit fails gives its FitError.

    The fits are independent: they run on a pool of ``workers`` threads
    (default one a core available to the process; the time goes into numpy
    and LAPACK, which release the GIL), with BLAS on one thread, and come
    back in the order of ``specs`` with the numbers a serial run gives. Under
    :func:`~drivefreq.analysis._engine.reference_engine` they run one after
    another.
    """
    def one(spec: tuple) -> FitResult | FitError:
        try:
            return refit(result, [spec], noise_tolerance=noise_tolerance)
        except FitError as exc:
            return exc

    workers = min(len(specs), _cores() if workers is None else workers)
    if workers < 2 or using_reference():
        return [one(spec) for spec in specs]
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        with one_blas_thread():
            return list(pool.map(one, specs))
    finally:
        pool.shutdown(cancel_futures=True)   # an interrupt does not wait for the candidates not yet started


def diagnose_fit(result: FitResult, *, candidates: Sequence[str] | None = None,
                 criterion: Literal["bic", "aic"] = "bic", min_improvement: float = MIN_IMPROVEMENT,
                 noise_tolerance: float = NOISE_TOLERANCE) -> Diagnosis:
    """Diagnose a fitted model (see module docstring).

    Parameters
    ----------
    result : FitResult
        From :func:`~drivefreq.analysis.fit`.
    candidates : sequence of str, optional
        Effect names (or specifications with start values) to try; default
        :func:`candidate_effects`.
    criterion : {"bic", "aic"}
    min_improvement : float
        Criterion drop needed to suggest an effect.
    """
    if criterion not in ("bic", "aic"):
        raise ParameterError(f"criterion={criterion!r} must be 'bic' or 'aic'")
    bands = failing_bands(result.statistics.lines, noise_tolerance=noise_tolerance)
    stats = result.statistics
    if stats.within_noise:
        return Diagnosis(fit=result, bands=bands, within_noise=True, candidates=(), suggestions=(),
                         criterion=criterion,
                         message=f"{result.structure} fits within noise (χ² per line {stats.chi2_per_line:.3g}); "
                                 "nothing is missing")
    names = candidate_effects(result) if candidates is None else tuple(candidates)
    specs = [resolve_effect(name) for name in names]
    tried = []
    failed = []
    for spec, after in zip(specs, _refit_each(result, specs, noise_tolerance)):
        if isinstance(after, FitError):
            # one candidate that cannot be fitted does not stop the diagnosis: it is not ranked, and said so
            failed.append(f"candidate {spec[0].name} was not ranked: its fit failed ({after})")
            continue
        tried.append(_suggestion(result, after, criterion, min_improvement))
    tried.sort(key=lambda s: s.delta_criterion)
    suggestions = tuple(s for s in tried if s.earns_place)
    if suggestions:
        top = suggestions[0]
        msg = (f"missing: {top.description} — χ² per line {top.chi2_before:.3g} → {top.chi2_after:.3g}, "
               f"RMS {top.rms_db_before:.2g} → {top.rms_db_after:.2g} dB")
    else:
        why = "; ".join(f"{c.effect} {c.remark}" for c in tried) or "no candidate effect applies to these FRFs"
        msg = (f"{result.structure} misses the data (χ² per line {stats.chi2_per_line:.3g}) but no candidate "
               f"effect earns its place: {why}")
    note = _level_note(result)
    notes = ((note,) if note else ()) + tuple(failed)
    return Diagnosis(fit=result, bands=bands, within_noise=False, candidates=tuple(tried),
                     suggestions=suggestions, criterion=criterion, message=msg, notes=notes)


def diagnose(frfs: Sequence[FRF] | FRF, model: Any = "two-inertia", *, effects: Sequence[Any] = (),
             fixed: Mapping[str, float] | None = None, candidates: Sequence[str] | None = None,
             criterion: Literal["bic", "aic"] = "bic", min_improvement: float = MIN_IMPROVEMENT,
             noise_tolerance: float = NOISE_TOLERANCE) -> Diagnosis:
    """Fit ``model`` (with ``effects``) to ``frfs`` and diagnose it; see :func:`diagnose_fit`."""
    result = fit(frfs, model, effects=effects, fixed=fixed, noise_tolerance=noise_tolerance)
    return diagnose_fit(result, candidates=candidates, criterion=criterion, min_improvement=min_improvement,
                        noise_tolerance=noise_tolerance)
