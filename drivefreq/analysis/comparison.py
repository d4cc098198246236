"""One call for the whole loop: fit, diagnose, refine — the ``drivefreq compare`` command.

:func:`compare` runs the ladder (:mod:`~drivefreq.analysis.model_ladder`):
the bare structure, then the effects the user adds (in order), then — when
asked — greedy refinement until the model is within noise. The result holds
every step and the diagnosis of the last one; :meth:`Comparison.as_dict` is
the JSON document of ``drivefreq compare --json`` (schema in the README).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from ..frf import FRF
from .diagnosis import MIN_IMPROVEMENT, Diagnosis
from .fitting import FitResult
from .model_ladder import Ladder, ladder
from .stats import NOISE_TOLERANCE

__all__ = ["Comparison", "compare"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Comparison:
    """The outcome of :func:`compare`.

    Attributes
    ----------
    ladder : Ladder
        Every step (bare structure, user-added effects, greedy additions).
    """

    ladder: Ladder

    @property
    def fit(self) -> FitResult:
        """The last step's fit: the model that is reported."""
        return self.ladder.final

    @property
    def diagnosis(self) -> Diagnosis:
        """Diagnosis of the last step (bands, suggestions)."""
        return self.ladder.diagnosis

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq compare --json``."""
        fit, diag = self.fit, self.diagnosis
        st = fit.statistics
        params = {name: {"value": p.value, "std": p.std, "unit": p.unit, "fixed": p.fixed, "note": p.note}
                  for name, p in fit.parameters.items()}
        return {
            "model": fit.structure,
            "parameters": params,
            "error": {"chi2_per_line": st.chi2_per_line, "rms_db": st.rms_db, "rms_deg": st.rms_deg,
                      "within_noise": st.within_noise, "fit_pct": st.fit_pct, "n_lines": st.n_lines,
                      "n_params": st.n_params, "n_excluded": st.n_excluded,
                      "chi2_threshold": st.chi2_threshold},
            "failing_bands": [b.as_dict() for b in diag.bands],
            "suggestions": [s.as_dict() for s in diag.suggestions],
            "ladder": [s.as_dict() for s in self.ladder.steps],
            "scale": fit.scale_note,
            "notes": list(fit.notes) + list(diag.notes),
            "message": diag.message,
            "ladder_stopped": self.ladder.stopped,
            "frfs": [{"input": f.input, "output": f.output, "n_lines": len(f), "amplitude_pct": f.amplitude_pct,
                      "source": f.metadata.get("source", "")} for f in fit.frfs],
        }


def compare(frfs: Sequence[FRF] | FRF, model: Any = "two-inertia", *, add: Sequence[Any] = (),
            refine: bool = False, max_steps: int = 4, fixed: Mapping[str, float] | None = None,
            criterion: Literal["bic", "aic"] = "bic", min_improvement: float = MIN_IMPROVEMENT,
            noise_tolerance: float = NOISE_TOLERANCE) -> Comparison:
    """Fit ``model`` to ``frfs``, add the effects in ``add``, optionally refine greedily, diagnose.

    Parameters
    ----------
    frfs, model, fixed
        As for :func:`~drivefreq.analysis.fit`.
    add : sequence
        Effects to add, in order (``"structural-mode"``,
        ``"time-delay:delay_s=0.002"``, effect objects).
    refine : bool
        Continue greedily with the top suggestion until within noise (the
        ``--ladder`` option).
    max_steps, criterion, min_improvement, noise_tolerance
        See :func:`~drivefreq.analysis.ladder` and
        :func:`~drivefreq.analysis.diagnose_fit`.
    """
    lad: Ladder = ladder(frfs, model, add=add, greedy=refine, max_steps=max_steps, fixed=fixed,
                         criterion=criterion, min_improvement=min_improvement, noise_tolerance=noise_tolerance)
    return Comparison(ladder=lad)
