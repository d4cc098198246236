"""The model ladder: refine a model step by step until it fits within noise.

Step 0 is the bare structure. Then the effects the user asks for are added
one at a time, in order (``add``); then, with ``greedy=True`` (the default),
the top suggestion of the diagnosis of the current step is added (an effect,
or a richer structure when ``structures`` allows one), until the model is
within noise, no candidate earns its place, or ``max_steps`` additions have
been made. After each greedy addition the effects added greedily before it
are checked again (backward elimination, the second half of a stepwise
selection): a greedy step is a local choice, and a later effect may explain
what an earlier one stood in for (a mode fitted at a compromise, then the
right mode beside it). An effect whose removal now changes the criterion by
less than ``min_improvement`` no longer earns its place and is removed
(the model refitted without it, a step ``how="removed"``), so that every
effect of the final model earns its place against the model without it. Every step is kept (for the report): the error falls step by
step, and the last step carries the final diagnosis. What the data cannot
tell (:attr:`Ladder.ambiguities`) is gathered from every step's diagnosis;
an effect the user added that the data do not determine is listed in
:attr:`Ladder.not_identifiable` with the final diagnosis's candidates.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

from ..errors import FitError, ParameterError
from ..frf import FRF
from ._params import resolve_effect
from .ambiguity import Ambiguity
from .bands import FailingBand, failing_bands
from .diagnosis import MIN_IMPROVEMENT, Diagnosis, _check_workers, delta_criterion, diagnose_fit
from .fitting import FitResult, fit, refit, swapped_reading, with_rival_reading, without_effect
from .identifiable import NotIdentifiable, effect_reason
from .stats import NOISE_TOLERANCE

__all__ = ["LadderStep", "Ladder", "ladder"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LadderStep:
    """One rung: the model after adding ``added`` (None for the bare structure).

    Attributes
    ----------
    model : str
        Structure with its effects (``two-inertia+structural-mode``).
    added : str or None
        The effect (or structure) added at this step.
    how : str
        ``"start"``, ``"user"`` (from ``add``), ``"greedy"`` (top suggestion) or
        ``"removed"`` (``added`` names the effect taken out again) or
        ``"reread"`` (the same model with the drive's pair and a structural
        mode's exchanged, :func:`_drive_takes_the_lowest_pair`).
    fit : FitResult
    """

    model: str
    added: str | None
    how: str
    fit: FitResult

    @property
    def chi2_per_line(self) -> float:
        return self.fit.statistics.chi2_per_line

    @property
    def rms_db(self) -> float:
        return self.fit.statistics.rms_db

    def as_dict(self) -> dict[str, Any]:
        """The JSON form of the ``compare`` command."""
        return {
            "model": self.model,
            "chi2_per_line": self.chi2_per_line,
            "rms_db": self.rms_db,
            "added": self.added,
            "how": self.how,
            "within_noise": self.fit.statistics.within_noise,
        }


@dataclass(frozen=True, kw_only=True, eq=False)
class Ladder:
    """All steps, and the diagnosis of the last one.

    Attributes
    ----------
    steps : tuple of LadderStep
    diagnosis : Diagnosis
        Of the last step's fit.
    stopped : str
        Why the ladder stopped.
    diagnoses : tuple of Diagnosis
        Every diagnosis the ladder ran (the last is :attr:`diagnosis`).
    user_not_identifiable : tuple of NotIdentifiable
        Effects of ``add`` whose fit the data do not determine.
    reading_ambiguities : tuple of Ambiguity
        Which pair is the drive's own where the data fit both readings
        (:func:`_drive_takes_the_lowest_pair`).
    """

    steps: tuple[LadderStep, ...]
    diagnosis: Diagnosis
    stopped: str
    diagnoses: tuple[Diagnosis, ...] = ()
    user_not_identifiable: tuple[NotIdentifiable, ...] = ()
    reading_ambiguities: tuple[Ambiguity, ...] = ()

    @property
    def ambiguities(self) -> tuple[Ambiguity, ...]:
        """What the data cannot tell, from every step's diagnosis (each set of effects once, the last word kept)."""
        out: dict[frozenset[str], Ambiguity] = {}
        for d in self.diagnoses or (self.diagnosis,):
            for a in d.ambiguities:
                out[frozenset(a.effects)] = a
        return tuple(out.values()) + self.reading_ambiguities

    @property
    def not_identifiable(self) -> tuple[NotIdentifiable, ...]:
        """Effects the data do not determine: the user's, then the final diagnosis's candidates."""
        return self.user_not_identifiable + tuple(self.diagnosis.not_identifiable)

    @property
    def n_fits(self) -> int:
        """Fits the ladder ran: one a step, and every candidate of every diagnosis."""
        return len(self.steps) + sum(d.n_fits for d in self.diagnoses or (self.diagnosis,))

    @property
    def final(self) -> FitResult:
        return self.steps[-1].fit

    @cached_property
    def first_bands(self) -> tuple[FailingBand, ...]:
        """Failing bands of the model under test (the first step): where and how it misses the data."""
        if len(self.steps) == 1:
            return tuple(self.diagnosis.bands)
        return tuple(failing_bands(self.steps[0].fit.statistics.lines))


def _added_greedily(steps: list[LadderStep], current: FitResult, index: int) -> bool:
    """True if effect ``index`` of ``current`` came from a greedy step (the user's are kept as asked)."""
    n_user = sum(1 for s in steps if s.how == "user")
    return index >= n_user


def _prune(
    current: FitResult, indices: Sequence[int], criterion: str, min_improvement: float, noise_tolerance: float
) -> tuple[str, FitResult] | None:
    """(name, fit without it) of the greedy effect that no longer earns its place (the best such), or None."""
    best = None
    for i in indices:
        try:
            without = without_effect(current, i, noise_tolerance=noise_tolerance)
        except FitError:
            continue
        gain = delta_criterion(without, current, criterion)  # what the effect buys now (negative: it helps)
        if gain > -min_improvement and (best is None or gain > best[0]):
            best = (gain, current.effects[i].name, without)
    return None if best is None else best[1:]


def ladder(
    frfs: Sequence[FRF] | FRF,
    model: Any = "two-inertia",
    *,
    add: Sequence[Any] = (),
    greedy: bool = True,
    max_steps: int = 4,
    fixed: Mapping[str, float] | None = None,
    fixed_reasons: Mapping[str, str] | None = None,
    structures: Sequence[str] = (),
    criterion: Literal["bic", "aic"] = "bic",
    min_improvement: float = MIN_IMPROVEMENT,
    noise_tolerance: float = NOISE_TOLERANCE,
    stencil: Any = None,
    workers: int | None = None,
) -> Ladder:
    """Refine ``model`` on ``frfs`` (module docstring).

    Parameters
    ----------
    frfs, model, fixed, fixed_reasons
        As for :func:`~drivefreq.analysis.fit`.
    add : sequence
        Effects the user directs, added first, in order (names, specifications
        or objects).
    greedy : bool
        Continue with the diagnosis's top suggestion.
    max_steps : int
        At most this many greedy additions (>= 0).
    structures : sequence of str
        Richer structures the diagnoses may try (:func:`~drivefreq.analysis.diagnose_fit`).
    stencil : EstimatorStencil or sequence, optional
        The estimators' smoothing, as for :func:`~drivefreq.analysis.fit`
        (default: what each FRF's chain says); every step and candidate
        refits on the same data.
    workers : int, optional
        Threads refitting a diagnosis's candidates at once; ``1``: one after
        another (see :func:`~drivefreq.analysis.diagnose_fit`).
    """
    workers = _check_workers(workers)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ParameterError(f"max_steps={max_steps!r} must be an integer >= 0")
    current = fit(
        frfs, model, fixed=fixed, fixed_reasons=fixed_reasons, noise_tolerance=noise_tolerance, stencil=stencil
    )
    steps = [LadderStep(model=current.structure, added=None, how="start", fit=current)]
    user_unknown = []
    for item in add:
        spec = resolve_effect(item)
        before = current
        current = refit(current, [spec], noise_tolerance=noise_tolerance)
        steps.append(LadderStep(model=current.structure, added=spec[0].name, how="user", fit=current))
        reason = effect_reason(current, len(before.effects) + 1)
        if reason is not None:
            user_unknown.append(NotIdentifiable(effect=spec[0].name, reason=f"{reason} (added as asked)"))

    def diagnose(result: FitResult) -> Diagnosis:
        return diagnose_fit(
            result,
            structures=structures,
            criterion=criterion,
            min_improvement=min_improvement,
            noise_tolerance=noise_tolerance,
            workers=workers,
        )

    diag = diagnose(current)
    diagnoses = [diag]
    stopped = "no greedy refinement asked"
    n_greedy = 0
    while greedy:
        if diag.within_noise:
            stopped = "within noise"
            break
        if not diag.suggestions:
            stopped = "no candidate effect earns its place"
            break
        if n_greedy >= max_steps:
            stopped = f"max_steps={max_steps} reached"
            break
        top = diag.suggestions[0]
        current = top.fit
        steps.append(LadderStep(model=current.structure, added=top.effect, how="greedy", fit=current))
        n_greedy += 1
        greedy_effects = [i for i, e in enumerate(current.effects[:-1]) if _added_greedily(steps, current, i)]
        pruned = _prune(current, greedy_effects, criterion, min_improvement, noise_tolerance)
        if pruned is not None:
            name, current = pruned
            steps.append(LadderStep(model=current.structure, added=name, how="removed", fit=current))
        diag = diagnose(current)
        diagnoses.append(diag)
    reread, readings = _drive_takes_the_lowest_pair(current, criterion, min_improvement, noise_tolerance)
    if reread is not current:
        current = reread
        steps.append(LadderStep(model=current.structure, added=None, how="reread", fit=current))
        diag = diagnose(current)
        diagnoses.append(diag)
    return Ladder(
        steps=tuple(steps),
        diagnosis=diag,
        stopped=stopped,
        diagnoses=tuple(diagnoses),
        user_not_identifiable=tuple(user_unknown),
        reading_ambiguities=readings,
    )


def _drive_takes_the_lowest_pair(
    current: FitResult, criterion: str, min_improvement: float, noise_tolerance: float
) -> tuple[FitResult, tuple[Ambiguity, ...]]:
    """The reading of the pairs where the drive's own is the lowest, when the data allow it.

    A structural mode whose resonance lies below the drive's is exchanged
    with it (:func:`~drivefreq.analysis.fitting.swapped_reading`); the
    exchanged reading is kept unless it is worse by ``min_improvement`` or
    more. Where it is better by that much it is a better minimum the steps
    missed; where both fit within it, the motor-side data cannot say which
    pair is the drive's compliance and which a structure's, and the result
    says so. On a load-side output (every current-input FRF's) the drive's
    compliance shows as a resonance without an anti-resonance beside it,
    and the exchanged reading needs a strong mode (its anti-resonance at
    the structure's pair, its resonance at the drive's) for the same poles
    and zeros: there every structural mode, above the drive's resonance as
    well as below, is exchanged with it, the reading with the weaker
    structural mode is kept within the threshold, and a motor-side
    measurement is the test. Where the two readings both fit, the
    parameters they place apart lose their standard errors
    (:func:`~drivefreq.analysis.fitting.with_rival_reading`): each holds
    only within its reading.
    """
    out: list[Ambiguity] = []
    if current.layout.structure.name != "two-inertia":
        return current, ()
    torsional = [m.f_hz for m in current.base.modes() if m.name == "torsional" and m.f_hz is not None]
    if not torsional:
        return current, ()
    f_drive = torsional[0]
    load_side = all(f.output.startswith("load") for f in current.frfs if f.input == "current")
    for i, effect in enumerate(current.effects):
        if getattr(effect, "name", "") != "structural-mode" or not (load_side or effect.f_hz < f_drive):
            continue
        try:
            other = swapped_reading(current, i, noise_tolerance=noise_tolerance)
        except FitError:
            continue
        if other is None:
            continue
        cost = delta_criterion(current, other, criterion)  # > 0: the exchanged reading is worse
        if cost >= min_improvement:
            continue
        if cost <= -min_improvement:  # a better minimum the steps missed: no question which
            return other, ()
        if load_side:
            kept = current if effect.strength <= other.effects[i].strength else other
            what, rule = (
                "resonances",
                (
                    "on a load-side output the reading with the weaker structural mode is kept (the drive's "
                    "compliance shows there as a resonance without an anti-resonance beside it)"
                ),
            )
            test = "a motor-side measurement (motor velocity) tells which resonance is the drive's"
        else:
            kept, what, rule = other, "pairs", "the lower is taken as the drive's compliance"
            test = "a load-side measurement (load angle or acceleration) tells which pair is the drive's"
        out.append(
            Ambiguity(
                effects=("structural-mode",),
                reason=(
                    f"the {what} at {effect.f_hz:.3g} Hz and {f_drive:.3g} Hz fit as well with either as the "
                    f"drive's own (criterion {cost:+.1f}): {rule}"
                ),
                next_test=test,
            )
        )
        return with_rival_reading(kept, other if kept is current else current), tuple(out)
    return current, ()
