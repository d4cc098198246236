"""The model ladder: refine a model step by step until it fits within noise.

Step 0 is the bare structure. Then the effects the user asks for are added
one at a time, in order (``add``); then, with ``greedy=True``, the top
suggestion of the diagnosis of the current step is added, until the model is
within noise, no candidate earns its place, or ``max_steps`` effects have
been added. Every step is kept (for the report): the error falls step by
step, and the last step carries the final diagnosis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

from ..errors import ParameterError
from ..frf import FRF
from .diagnosis import MIN_IMPROVEMENT, Diagnosis, diagnose_fit
from ._params import resolve_effect
from .bands import FailingBand, failing_bands
from .fitting import FitResult, fit, refit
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
        The effect added at this step.
    how : str
        ``"start"``, ``"user"`` (from ``add``) or ``"greedy"`` (top suggestion).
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
        return {"model": self.model, "chi2_per_line": self.chi2_per_line, "rms_db": self.rms_db,
                "added": self.added, "within_noise": self.fit.statistics.within_noise}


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
    """

    steps: tuple[LadderStep, ...]
    diagnosis: Diagnosis
    stopped: str

    @property
    def final(self) -> FitResult:
        return self.steps[-1].fit

    @cached_property
    def first_bands(self) -> tuple[FailingBand, ...]:
        """Failing bands of the model under test (the first step): where and how it misses the data."""
        if len(self.steps) == 1:
            return tuple(self.diagnosis.bands)
        return tuple(failing_bands(self.steps[0].fit.statistics.lines))


def ladder(frfs: Sequence[FRF] | FRF, model: Any = "two-inertia", *, add: Sequence[Any] = (),
           greedy: bool = True, max_steps: int = 4, fixed: Mapping[str, float] | None = None,
           criterion: Literal["bic", "aic"] = "bic", min_improvement: float = MIN_IMPROVEMENT,
           noise_tolerance: float = NOISE_TOLERANCE) -> Ladder:
    """Refine ``model`` on ``frfs`` (module docstring).

    Parameters
    ----------
    frfs, model, fixed
        As for :func:`~drivefreq.analysis.fit`.
    add : sequence
        Effects the user directs, added first, in order (names, specifications
        or objects).
    greedy : bool
        Continue with the diagnosis's top suggestion.
    max_steps : int
        At most this many greedy additions (>= 0).
    """
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ParameterError(f"max_steps={max_steps!r} must be an integer >= 0")
    current = fit(frfs, model, fixed=fixed, noise_tolerance=noise_tolerance)
    steps = [LadderStep(model=current.structure, added=None, how="start", fit=current)]
    for item in add:
        spec = resolve_effect(item)
        current = refit(current, [spec], noise_tolerance=noise_tolerance)
        steps.append(LadderStep(model=current.structure, added=spec[0].name, how="user", fit=current))
    diag = diagnose_fit(current, criterion=criterion, min_improvement=min_improvement,
                        noise_tolerance=noise_tolerance) if greedy else None
    stopped = "no greedy refinement asked"
    n_greedy = 0
    while greedy and diag is not None:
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
        diag = diagnose_fit(current, criterion=criterion, min_improvement=min_improvement,
                            noise_tolerance=noise_tolerance)
    if diag is None:
        diag = diagnose_fit(current, criterion=criterion, min_improvement=min_improvement,
                            noise_tolerance=noise_tolerance)
    return Ladder(steps=tuple(steps), diagnosis=diag, stopped=stopped)
