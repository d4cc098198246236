"""Which physical effect (or richer structure) is missing: add each candidate, refit, rank.

For a fitted model that does not match the data within noise, every
candidate effect of the library (``structural-mode``, ``time-delay``,
``current-loop-lag``, and — when the current-input FRFs are at two or more
excitation levels — the nonlinear ``coulomb-friction``, ``stiffening-spring``,
``current-limit``, ``backlash``, absolute or relative to the current limit,
:mod:`~drivefreq.analysis.nonlinear`) is added in turn and the whole model is
refitted; on request the paper's richer structures are tried too
(``structures=("four-dof",)``: the same effects on the four-DOF drive +
forearm model). The criterion is a quasi-likelihood information criterion:

    ``Δ = (χ²_with − χ²_without) / ĉ + (p_with − p_without) · k``,
    ``ĉ = max(1, χ²_with / dof_with)``, ``k = ln N`` (BIC, default) or 2 (AIC),

``N = 2·lines``. With ``ĉ = 1`` it is the plain BIC of a Gaussian likelihood
with the stated noise; when even the richer model misses the data by more
than the noise (``ĉ > 1``), that misfit is treated as what it is — an
unexplained variance ``ĉ`` times the stated one (Burnham & Anderson's
quasi-likelihood, QAIC) — so that a candidate must remove a part of the
*misfit*, not merely of the noise: a nonlinear test's distortion, ten times
the noise, does not make every flexible block look significant.

A candidate is *suggested* only if

- it lowers the criterion by at least ``min_improvement`` (default 10, the
  "very strong evidence" step of Kass & Raftery 1995, chosen) **and** lowers
  χ² per line by at least 10 % (``MIN_FALL``, chosen: with very precise data
  any flexible block buys a significant sliver of a small systematic error);
- it is identifiable from the data (:mod:`~drivefreq.analysis.identifiable`:
  not on a search bound, inside the band, below Nyquist, resolved) — a
  candidate that is not is listed in :attr:`Diagnosis.not_identifiable` with
  the reason and not ranked;
- a structural mode explains a resonance the model without it missed: its
  anti-resonance/resonance pair (widened by its half-power bandwidth)
  overlaps a failing band of that model. A mode that sits where the model
  already matched the data re-parametrizes the drive's own resonance
  instead of adding one. (Which pair is the drive's and which the mode's is
  decided by the data: the refit starts from every assignment of the pairs
  the FRF shows, :mod:`~drivefreq.analysis.start`.)
- once a nonlinear effect explains the change with level, a structural mode
  does not sit on the drive's own resonance: its widened pair does not
  overlap the band over which that resonance moves with the level (each
  level's equivalent drive, its torsional resonance widened by its
  half-power bandwidth). A describing function is one gain per level for
  an element whose gain varies within the level's own amplitude
  distribution, so the measured resonance is a spread of equivalent ones
  (broader or skewed against a single second-order peak); a fixed pair on
  top of it reshapes that resonance — the describing function's
  approximation — and explains no resonance of the structure. A mode
  elsewhere, away from the drive's resonance, still counts;
- once a nonlinear effect is in the model, any further candidate must also
  earn its place (lower the criterion by ``min_improvement``, with the
  same ``ĉ`` and parameter count) on the levels other than the one it
  improves most: a nonlinear effect is seen by its change with level and a
  linear one is the same at every level, so what a further effect explains
  must show at more than one level; a gain confined to one level is that
  level's own misfit (Booton's Gaussian linearization is poorest where the
  nonlinearity is strongest against the excitation, friction at the lowest
  level) and no property of the drive, which every level measures. The
  price: a second nonlinear effect that acts at one level only (a current
  limit reached at the top level alone, beside friction) is not added from
  these data.

Where the data cannot tell effects apart the diagnosis says so
(:attr:`Diagnosis.ambiguities`, :mod:`~drivefreq.analysis.ambiguity`).
When the model is within noise (:mod:`drivefreq.analysis.stats`), nothing is
tried and nothing is suggested.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .._validate import positive_int
from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models.effects import LINEAR_EFFECTS, Effect, format_effect
from . import ambiguity as _ambiguity
from ._engine import one_blas_thread, using_reference
from ._params import resolve_effect
from .ambiguity import Ambiguity
from .bands import FailingBand, failing_bands
from .fitting import FitResult, fit, refit
from .identifiable import NotIdentifiable, effect_reason
from .nonlinear import NONLINEAR_EFFECTS, RelativeEffect, equivalent_models, excitation_level, level_mode
from .stats import NOISE_TOLERANCE

__all__ = ["Suggestion", "Diagnosis", "diagnose", "diagnose_fit", "candidate_effects", "MIN_IMPROVEMENT", "MIN_FALL"]

#: Criterion drop an effect must achieve to be suggested (chosen: Kass & Raftery's "very strong").
MIN_IMPROVEMENT = 10.0
#: Relative fall of χ² per line an effect must achieve to be suggested (chosen, see the module docstring).
MIN_FALL = 0.1
#: Effects that may appear more than once in a model.
_REPEATABLE = ("structural-mode",)
#: The paper's structures, each richer than the one before (first-order → two-inertia → four-DOF).
_RICHER = ("first-order", "two-inertia", "four-dof")


@dataclass(frozen=True, kw_only=True, eq=False)
class Suggestion:
    """One candidate (an effect, or a richer structure), added and refitted.

    Attributes
    ----------
    effect : str
        Effect name (``structural-mode``, ...) or, for ``kind == "structure"``,
        the structure (``four-dof``).
    kind : str
        ``"effect"`` or ``"structure"``.
    parameters : dict of str to float
        Its fitted parameters (``f_hz``, ``zeta``, ``delay_s``, ``fc_hz``,
        ``torque_pct``, ...; a structure's new modes ``sway.f_hz``, ...).
    stds : dict of str to float or None
        Their standard errors.
    description : str
        The fitted effect in words (``structural mode at 14.6 Hz, ζ 0.04``).
    explanation : str
        One sentence on the physics.
    chi2_before, chi2_after : float
        χ² per line without and with the candidate.
    rms_db_before, rms_db_after : float
    delta_criterion : float
        Change of the criterion (module docstring; negative: better).
    earns_place : bool
        It is suggested (module docstring).
    remark : str
        Why it does not earn its place ('' when it does).
    fit : FitResult
        The refitted model with the candidate.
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
    kind: str = "effect"

    def as_dict(self) -> dict[str, Any]:
        """The JSON form of the ``compare`` command."""
        return {
            "effect": self.effect,
            "kind": self.kind,
            "parameters": dict(self.parameters),
            "stds": dict(self.stds),
            "error_after": {"chi2_per_line": self.chi2_after, "rms_db": self.rms_db_after},
            "explanation": self.explanation,
            "description": self.description,
            "delta_criterion": self.delta_criterion,
        }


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
        Every identifiable candidate tried, ranked by the criterion (best first).
    suggestions : tuple of Suggestion
        The candidates that earn their place, best first; empty when the
        model is within noise or nothing helps enough.
    criterion : str
        ``"bic"`` or ``"aic"``.
    message : str
        One line: what the diagnosis found.
    notes : tuple of str
        Remarks (how nonlinear effects were sized, which candidate could not
        be fitted and why).
    not_identifiable : tuple of NotIdentifiable
        Candidates whose fit the data do not determine, with the reason.
    ambiguities : tuple of Ambiguity
        Effects the data cannot tell apart, with the test that would.
    n_fits : int
        Candidate fits run by this diagnosis.
    """

    fit: FitResult
    bands: tuple[FailingBand, ...]
    within_noise: bool
    candidates: tuple[Suggestion, ...]
    suggestions: tuple[Suggestion, ...]
    criterion: str
    message: str
    notes: tuple[str, ...] = ()
    not_identifiable: tuple[NotIdentifiable, ...] = ()
    ambiguities: tuple[Ambiguity, ...] = ()
    n_fits: int = 0


def _current(result: FitResult) -> list[FRF]:
    return [f for f in result.frfs if f.input == "current"]


def n_levels(result: FitResult) -> int:
    """Distinct excitation levels of the current-input FRFs (0 when they give none)."""
    current = _current(result)
    mode = level_mode(current)
    if mode is None:
        return 0
    return len({excitation_level(f, relative=mode == "relative").rms_a for f in current})


def candidate_effects(result: FitResult) -> tuple[str, ...]:
    """Effect names worth trying on a fitted model (see module docstring).

    Linear effects need an FRF from the current input; nonlinear ones need
    the two-inertia structure and current-input FRFs at two or more
    excitation levels (known in A, or as ``amplitude_pct`` only:
    :func:`~drivefreq.analysis.nonlinear.level_mode`).
    """
    if not _current(result):
        return ()
    present = {getattr(e, "name", "") for e in result.effects}
    names = [n for n in LINEAR_EFFECTS if n in _REPEATABLE or n not in present]
    if n_levels(result) >= 2 and result.layout.structure.name == "two-inertia":
        # backlash and a stiffening spring are two laws of the one harmonic-drive spring: one of them
        springs = {"backlash", "stiffening-spring"}
        names += [n for n in NONLINEAR_EFFECTS if n not in present and not (n in springs and present & springs)]
    return tuple(names)


def candidate_structures(result: FitResult, allowed: Sequence[str]) -> tuple[str, ...]:
    """The structures of ``allowed`` richer than the fit's (first-order → two-inertia → four-DOF)."""
    own = result.layout.structure.name
    if own not in _RICHER or any(not isinstance(e, Effect) for e in result.effects):
        return ()  # nonlinear effects live on the two-inertia drive
    rank = _RICHER.index(own)
    return tuple(s for s in _RICHER[rank + 1 :] if s in allowed)


def _level_note(result: FitResult) -> str:
    """How nonlinear effects are sized when the levels are relative, or ''."""
    if level_mode(result.frfs) == "relative" and n_levels(result) >= 2:
        return (
            "the FRFs give their levels as amplitude_pct without the current limit: nonlinear effects are "
            "fitted relative to it (torque_pct, stiffening_pct, half_width_pct, limit_pct); give the limit "
            "(--current-limit-a, --axis or metadata current_limit_a) for absolute values"
        )
    return ""


def delta_criterion(
    before: FitResult, after: FitResult, criterion: str = "bic", *, chi2: tuple[float, float] | None = None
) -> float:
    """The quasi-likelihood criterion change from ``before`` to ``after`` (module docstring).

    ``chi2``: (before, after) χ² on a part of the lines, in place of the whole (``ĉ`` and the
    parameter count stay the whole fit's).
    """
    sa = after.statistics
    c_hat = max(1.0, sa.chi2_per_line)
    step = math.log(2.0 * sa.n_lines) if criterion == "bic" else 2.0
    cb, ca = (before.statistics.chi2, sa.chi2) if chi2 is None else chi2
    return (ca - cb) / c_hat + step * (after.n_params - before.n_params)


def _new_slot(before: FitResult, after: FitResult) -> int:
    return len(before.effects) + 1


def _adds_resonance(bands: Sequence[FailingBand], params: Mapping[str, float]) -> bool:
    """True if a mode's pair, widened by its half-power bandwidth, overlaps a failing band (module docstring)."""
    lo, hi = _mode_band(params)
    return any(b.f_lo_hz <= hi and lo <= b.f_hi_hz for b in bands)


def _verdict(
    before: FitResult,
    after: FitResult,
    bands: Sequence[FailingBand],
    criterion: str,
    min_improvement: float,
    effect: str,
    params: Mapping[str, float],
) -> tuple[float, str]:
    delta = delta_criterion(before, after, criterion)
    sb, sa = before.statistics, after.statistics
    if delta > -min_improvement:
        return delta, f"lowers the {criterion.upper()} by less than {min_improvement:g}"
    if sa.chi2_per_line > (1.0 - MIN_FALL) * sb.chi2_per_line:
        return delta, f"lowers χ² per line by less than {MIN_FALL:.0%}"
    if effect == "structural-mode" and not _adds_resonance(bands, params):
        return delta, (
            f"sits at {params['f_hz']:.3g} Hz, where the model already matched the data: it "
            "re-parametrizes the drive's own resonance instead of explaining a new one"
        )
    if effect == "structural-mode" and _on_level_dependent_resonance(before, params):
        return delta, (
            f"sits at {params['f_hz']:.3g} Hz, on the drive's own resonance, which moves with the level through "
            "the nonlinear effect: it reshapes that resonance (the describing function's approximation of it) "
            "instead of explaining a resonance of the structure"
        )
    return delta, _further_effect_remark(before, after, criterion, min_improvement)


def _mode_band(params: Mapping[str, float]) -> tuple[float, float]:
    """A structural mode's anti-resonance to resonance, widened by its half-power bandwidth (Hz)."""
    f_res = params["f_hz"]
    f_anti = f_res / math.sqrt(1.0 + params["strength"])
    return f_anti * (1.0 - 2.0 * params["zeta"]), f_res * (1.0 + 2.0 * params["zeta"])


def _resonance_bands(before: FitResult) -> dict[int, tuple[float, float]]:
    """Per current-input FRF (its index) of a fit with a nonlinear effect: the band of its level's resonance.

    The torsional resonance of the level's equivalent drive, widened by its
    half-power bandwidth (Hz); empty without a nonlinear effect (module docstring).
    """
    nonlinear = tuple(e for e in before.effects if not isinstance(e, Effect))
    index = [i for i, f in enumerate(before.frfs) if f.input == "current"]
    if not nonlinear or not index:
        return {}
    relative = any(isinstance(e, RelativeEffect) for e in nonlinear)
    levels = [excitation_level(before.frfs[i], relative=relative) for i in index]
    try:
        drives = equivalent_models(before.base, nonlinear, levels)
    except FitError:
        return {}
    out = {}
    for i, d in zip(index, drives):
        for m in d.modes():
            if m.name == "torsional" and m.f_hz is not None:
                out[i] = (m.f_hz * (1.0 - (m.zeta or 0.0)), m.f_hz * (1.0 + (m.zeta or 0.0)))
    return out


def _on_level_dependent_resonance(before: FitResult, params: Mapping[str, float]) -> bool:
    """True if the mode's widened pair meets the band over which the drive's resonance moves (module docstring)."""
    bands = _resonance_bands(before)
    if not bands:
        return False
    lo, hi = min(b[0] for b in bands.values()), max(b[1] for b in bands.values())
    m_lo, m_hi = _mode_band(params)
    return m_lo <= hi and lo <= m_hi


def _further_effect_remark(before: FitResult, after: FitResult, criterion: str, min_improvement: float) -> str:
    """Why a candidate added to a model with a nonlinear effect does not earn its place, or '' (module docstring).

    It must lower the criterion by ``min_improvement`` on the levels other than the one it improves most.
    """
    if all(isinstance(e, Effect) for e in before.effects) or n_levels(before) < 2:
        return ""
    cb, ca = ([ln.chi2 for ln in r.statistics.lines] for r in (before, after))
    best = int(np.argmin(np.subtract(ca, cb)))
    rest = delta_criterion(before, after, criterion, chi2=(sum(cb) - cb[best], sum(ca) - ca[best]))
    if rest > -min_improvement:
        return (
            f"improves the fit at one excitation level only (at the others the {criterion.upper()} changes by "
            f"{rest:+.1f}): that is the level's own misfit — the describing function's approximation where the "
            "nonlinearity is strongest against the excitation — not a property of the drive every level measures"
        )
    return ""


def _effect_suggestion(
    before: FitResult, after: FitResult, bands: Sequence[FailingBand], criterion: str, min_improvement: float
) -> Suggestion:
    effect = after.effects[len(before.effects)]
    slot = after.layout.slots[_new_slot(before, after)]
    params = {n: after.parameters[slot.full(n)].value for n in slot.names}
    stds = {n: after.parameters[slot.full(n)].std for n in slot.names}
    delta, remark = _verdict(before, after, bands, criterion, min_improvement, effect.name, params)
    sb, sa = before.statistics, after.statistics
    return Suggestion(
        effect=effect.name,
        parameters=params,
        stds=stds,
        description=effect.describe(),
        explanation=effect.explanation,
        chi2_before=sb.chi2_per_line,
        chi2_after=sa.chi2_per_line,
        rms_db_before=sb.rms_db,
        rms_db_after=sa.rms_db,
        delta_criterion=float(delta),
        earns_place=not remark,
        remark=remark,
        fit=after,
    )


def _structure_suggestion(
    before: FitResult, after: FitResult, bands: Sequence[FailingBand], criterion: str, min_improvement: float
) -> Suggestion:
    """A richer structure as a candidate: its modes that the simpler structure lacks are its parameters."""
    old = {m.name for m in before.base.modes()}
    new = [m for m in after.base.modes() if m.name not in old and m.f_hz is not None]
    params = {f"{m.name}.f_hz": float(m.f_hz) for m in new}
    params.update({f"{m.name}.zeta": float(m.zeta) for m in new if m.zeta is not None})
    delta, remark = _verdict(before, after, bands, criterion, min_improvement, after.layout.structure.name, params)
    modes = ", ".join(f"{m.name} mode at {m.f_hz:.3g} Hz (ζ {m.zeta:.2g})" for m in new if m.zeta is not None)
    sb, sa = before.statistics, after.statistics
    return Suggestion(
        effect=after.layout.structure.name,
        kind="structure",
        parameters=params,
        stds=dict.fromkeys(params),
        description=f"use the {after.layout.structure.name} model" + (f", with its {modes}" if modes else ""),
        explanation=after.layout.structure.note or "the paper's richer structure",
        chi2_before=sb.chi2_per_line,
        chi2_after=sa.chi2_per_line,
        rms_db_before=sb.rms_db,
        rms_db_after=sa.rms_db,
        delta_criterion=float(delta),
        earns_place=not remark,
        remark=remark,
        fit=after,
    )


def _cores() -> int:
    """Cores this process may run on (the affinity mask where the platform has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _run_each(jobs: Sequence[Callable[[], FitResult]], *, workers: int | None = None) -> list[FitResult | FitError]:
    """Each candidate fit, in order; one whose fit fails gives its FitError.

    The fits are independent: they run on a pool of ``workers`` threads
    (default one a core available to the process; the time goes into numpy
    and LAPACK, which release the GIL), with BLAS on one thread, and come
    back in order with the numbers a serial run gives. Under
    :func:`~drivefreq.analysis._engine.reference_engine` they run one after
    another.
    """

    def one(job: Callable[[], FitResult]) -> FitResult | FitError:
        try:
            return job()
        except FitError as exc:
            return exc

    workers = min(len(jobs), _cores() if workers is None else workers)
    if workers < 2 or using_reference():
        return [one(job) for job in jobs]
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        with one_blas_thread():
            return list(pool.map(one, jobs))
    finally:
        pool.shutdown(cancel_futures=True)  # an interrupt does not wait for the candidates not yet started


def _refit_each(
    result: FitResult, specs: Sequence[tuple], noise_tolerance: float, *, workers: int | None = None
) -> list[FitResult | FitError]:
    """Each effect of ``specs`` added to ``result`` and refitted (:func:`_run_each`)."""
    return _run_each(
        [functools.partial(refit, result, [spec], noise_tolerance=noise_tolerance) for spec in specs], workers=workers
    )


def _structure_job(result: FitResult, structure: str, noise_tolerance: float) -> Callable[[], FitResult]:
    fixed, _ = result.layout.fixed_values()
    # what the caller fixed carries over; the scale rule of the richer structure fixes its own scale
    keep = {k: v for k, v in fixed.items() if not result.layout.fixed_reason[k].startswith("scale")}
    effects = [format_effect(e) for e in result.effects]
    return lambda: fit(list(result.frfs), structure, effects=effects, fixed=keep, noise_tolerance=noise_tolerance)


def _ambiguities(
    result: FitResult, tried: Sequence[Suggestion], unresolved: Sequence[tuple[str, float]], min_improvement: float
) -> list[Ambiguity]:
    """The ambiguity rules that apply to this diagnosis (:mod:`~drivefreq.analysis.ambiguity`).

    ``unresolved``: (name, criterion change) of the candidates that were not
    identifiable. A nonlinear one of them that lowers the criterion about as
    much as the suggested nonlinear effect, or more, is a rival reading of
    the level dependence whose size the data leave open: the pick is not
    confident either.
    """
    out = []
    nonlinear = [s for s in tried if s.effect in _ambiguity.NONLINEAR_NAMES and s.earns_place]
    if nonlinear:
        top = nonlinear[0]
        rivals = [(s.effect, s.delta_criterion) for s in nonlinear[1:]]
        rivals += [(name, d) for name, d in unresolved if name in _ambiguity.NONLINEAR_NAMES]
        close = [(name, d - top.delta_criterion) for name, d in rivals if d - top.delta_criterion < min_improvement]
        if close:
            name, gap = min(close, key=lambda c: c[1])
            out.append(_ambiguity.nonlinear_tie(top.effect, name, gap, n_levels(result)))
    levels = n_levels(result)
    if levels <= 1 and _current(result) and result.layout.structure.name == "two-inertia":
        st = result.statistics
        nonlinear_in = any(getattr(e, "name", "") in _ambiguity.NONLINEAR_NAMES for e in result.effects)
        if (st.within_noise and not nonlinear_in) or (not st.within_noise and not any(s.earns_place for s in tried)):
            out.append(_ambiguity.one_level(st.chi2_per_line, levels, within_noise=st.within_noise))
    return out


def _check_workers(workers: int | None) -> int | None:
    """*workers* of a diagnosis validated: None (one thread per core) or an integer >= 1.

    Raises
    ------
    ParameterError
        If *workers* is neither None nor an integer >= 1.
    """
    return None if workers is None else positive_int("workers", workers, minimum=1)


def diagnose_fit(
    result: FitResult,
    *,
    candidates: Sequence[str] | None = None,
    structures: Sequence[str] = (),
    criterion: Literal["bic", "aic"] = "bic",
    min_improvement: float = MIN_IMPROVEMENT,
    noise_tolerance: float = NOISE_TOLERANCE,
    workers: int | None = None,
) -> Diagnosis:
    """Diagnose a fitted model (see module docstring).

    Parameters
    ----------
    result : FitResult
        From :func:`~drivefreq.analysis.fit`.
    candidates : sequence of str, optional
        Effect names (or specifications with start values) to try; default
        :func:`candidate_effects`.
    structures : sequence of str
        Richer structures that may be tried (``"two-inertia"``, ``"four-dof"``):
        those richer than the fit's are (:func:`candidate_structures`).
    criterion : {"bic", "aic"}
    min_improvement : float
        Criterion drop needed to suggest an effect.
    workers : int, optional
        Threads refitting the candidates (effects and structures) at once: the
        refits are independent and give the same numbers in any order. Default
        one per core the process may run on; ``1`` refits them one after
        another — right where the process is already one of several working in
        parallel, one per core (a Dask worker of ``drivefreq fleet``, a process
        pool), where more threads would only oversubscribe the cores.

    Raises
    ------
    ParameterError
        A bad *criterion* or *workers*.
    """
    workers = _check_workers(workers)
    if criterion not in ("bic", "aic"):
        raise ParameterError(f"criterion={criterion!r} must be 'bic' or 'aic'")
    bands = failing_bands(result.statistics.lines, noise_tolerance=noise_tolerance)
    stats = result.statistics
    note = _level_note(result)
    if stats.within_noise:
        return Diagnosis(
            fit=result,
            bands=bands,
            within_noise=True,
            candidates=(),
            suggestions=(),
            criterion=criterion,
            message=f"{result.structure} fits within noise (χ² per line {stats.chi2_per_line:.3g}); nothing is missing",
            notes=(note,) if note else (),
            ambiguities=tuple(_ambiguities(result, (), (), min_improvement)),
        )
    names = candidate_effects(result) if candidates is None else tuple(candidates)
    specs = [resolve_effect(name) for name in names]
    shapes = candidate_structures(result, structures)
    jobs: list[Callable[[], FitResult]] = [
        functools.partial(refit, result, [spec], noise_tolerance=noise_tolerance) for spec in specs
    ]
    jobs += [_structure_job(result, s, noise_tolerance) for s in shapes]
    labels = [spec[0].name for spec in specs] + list(shapes)
    tried, failed, unknown, unresolved = [], [], [], []
    for i, (label, after) in enumerate(zip(labels, _run_each(jobs, workers=workers))):
        if isinstance(after, FitError):
            # one candidate that cannot be fitted does not stop the diagnosis: it is not ranked, and said so
            failed.append(f"candidate {label} was not ranked: its fit failed ({after})")
            continue
        if i < len(specs):
            reason = effect_reason(after, _new_slot(result, after))
            if reason is not None:
                unknown.append(NotIdentifiable(effect=label, reason=reason))
                unresolved.append((label, delta_criterion(result, after, criterion)))
                continue
            tried.append(_effect_suggestion(result, after, bands, criterion, min_improvement))
        else:
            tried.append(_structure_suggestion(result, after, bands, criterion, min_improvement))
    tried.sort(key=lambda s: s.delta_criterion)
    suggestions = tuple(s for s in tried if s.earns_place)
    amb = _ambiguities(result, tried, unresolved, min_improvement)
    if suggestions:
        top = suggestions[0]
        msg = (
            f"missing: {top.description} — χ² per line {top.chi2_before:.3g} → {top.chi2_after:.3g}, "
            f"RMS {top.rms_db_before:.2g} → {top.rms_db_after:.2g} dB"
        )
    else:
        why = "; ".join(f"{c.effect} {c.remark}" for c in tried) or (
            f"the candidates tried are not identifiable from these data ({', '.join(u.effect for u in unknown)})"
            if unknown
            else "no candidate effect applies to these FRFs"
        )
        msg = (
            f"{result.structure} misses the data (χ² per line {stats.chi2_per_line:.3g}) but no candidate "
            f"effect earns its place: {why}."
        )
    notes = ((note,) if note else ()) + tuple(failed)
    return Diagnosis(
        fit=result,
        bands=bands,
        within_noise=False,
        candidates=tuple(tried),
        suggestions=suggestions,
        criterion=criterion,
        message=msg,
        notes=notes,
        not_identifiable=tuple(unknown),
        ambiguities=tuple(amb),
        n_fits=len(jobs),
    )


def diagnose(
    frfs: Sequence[FRF] | FRF,
    model: Any = "two-inertia",
    *,
    effects: Sequence[Any] = (),
    fixed: Mapping[str, float] | None = None,
    candidates: Sequence[str] | None = None,
    structures: Sequence[str] = (),
    criterion: Literal["bic", "aic"] = "bic",
    min_improvement: float = MIN_IMPROVEMENT,
    noise_tolerance: float = NOISE_TOLERANCE,
    workers: int | None = None,
) -> Diagnosis:
    """Fit ``model`` (with ``effects``) to ``frfs`` and diagnose it; see :func:`diagnose_fit` (and its
    *workers*)."""
    workers = _check_workers(workers)
    result = fit(frfs, model, effects=effects, fixed=fixed, noise_tolerance=noise_tolerance)
    return diagnose_fit(
        result,
        candidates=candidates,
        structures=structures,
        criterion=criterion,
        min_improvement=min_improvement,
        noise_tolerance=noise_tolerance,
        workers=workers,
    )
