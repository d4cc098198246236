"""The "next steps" of the loop-design section: what a comparison and its loop designs say to do next.

:func:`next_steps` holds the rules (its docstring lists them, in order): what
to add to the model, which test to run, which filter to try. They read the
diagnosis (its suggestions), the fitted effects, what was measured and the
loop designs (:func:`drivefreq.jobs.loop.loop_design`); they compute nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..models.effects import LINEAR_EFFECTS

__all__ = ["next_steps", "design_steps", "NOTCH_WORTH_DB", "EXCLUDED_WORTH"]

#: A suggested notch is worth trying when it raises its loop's gain margin by at least this much, dB (chosen:
#: less is within what a change of the load or of the gains moves anyway).
NOTCH_WORTH_DB = 3.0
#: Lines left out below the noise are worth a longer or stronger test when they are at least this share of all.
EXCLUDED_WORTH = 0.05


def _nonlinear(name: str) -> bool:
    return name not in LINEAR_EFFECTS


def next_steps(ladder: Any, final: tuple[str, Any], designs: Sequence[tuple[str, Any]] = ()) -> list[str]:
    """What to do next, drawn from a comparison and its loop designs (the rules, in order).

    1. *What to add*: the top suggestion not yet in the model, or that the
       model is within noise, or that nothing tried helps.
    2. *Which test to run*: more excitation levels (or a sine dwell) when a
       nonlinear effect is suggested or fitted — its FRF differs with level;
       a wider band when a delay or a current-loop lag is; a load-side (or
       wrist) measurement when only the motor side was measured; a longer or
       stronger test when at least :data:`EXCLUDED_WORTH` of the lines were
       left out below the noise.
    3. *Which filter to try*: each design's suggested notch that raises its
       loop's gain margin by at least :data:`NOTCH_WORTH_DB`, with the margins
       it buys; a lower crossover when the gains asked for could not be met.

    *final* is ``(description, FitResult)`` of the model the comparison ends at.
    """
    steps: list[str] = []
    diag = ladder.diagnosis
    desc, fit = final
    st = fit.statistics
    if diag.suggestions:
        top = diag.suggestions[0]
        steps.append(
            f"Add {top.effect} to the model ({top.description}): χ² per line {top.chi2_before:.3g} → "
            f"{top.chi2_after:.3g}; `drivefreq bode --ladder` keeps adding the top suggestion until the "
            "model is within noise."
        )
    elif st.within_noise:
        steps.append(
            f"The {fit.structure} model explains the measurement within its noise (χ² per line "
            f"{st.chi2_per_line:.3g}): design on it."
        )
    else:
        steps.append(
            f"{diag.message} Look at the failing bands of section 3 for what the data have that the "
            f"{fit.structure} model lacks."
        )
    names = {getattr(e, "name", "") for e in fit.effects} | {s.effect for s in diag.suggestions[:1]}
    nonlinear = sorted(n for n in names if n and _nonlinear(n))
    if nonlinear:
        steps.append(
            f"Measure at more excitation levels (e.g. 2 % and 50 % RMS of the current limit), or by sine "
            f"dwell (`drivefreq sidf --method simulate`), to pin down {', '.join(nonlinear)}: a "
            "nonlinear drive has another FRF at each level, and the loop's margins change with it."
        )
    if names & {"time-delay", "current-loop-lag"}:
        top_hz = max(float(f.f_hz[-1]) for f in fit.frfs)
        steps.append(
            f"Measure to a higher frequency than {top_hz:.3g} Hz to separate the delay from the current "
            "loop's lag: both cost phase at the crossover, differently above it."
        )
    outputs = {f.output for f in fit.frfs}
    if outputs and all(o.startswith("motor-") for o in outputs):
        steps.append(
            "Measure the load side as well (an accelerometer on the arm): the motor side barely sees the "
            "load's damping and the structural modes, which decide the load loop."
        )
    if st.n_excluded >= EXCLUDED_WORTH * (st.n_excluded + st.n_lines):
        steps.append(
            f"{st.n_excluded} line(s) were below the noise and left out: a longer record or a higher "
            "level would use them."
        )
    steps += design_steps(designs)
    return steps


def design_steps(designs: Sequence[tuple[str, Any]]) -> list[str]:
    """Rule 3 of :func:`next_steps` alone: the filter to try for each ``(loop label, LoopDesign)``."""
    steps: list[str] = []
    for label, d in designs:
        if d.notch is not None and d.notch.after.gain_margin_db - d.notch.before.gain_margin_db >= NOTCH_WORTH_DB:
            n, b, a = d.notch.notch, d.notch.before, d.notch.after
            steps.append(
                f"Try the suggested notch on the {label} ({n.describe()}): gain margin "
                f"{b.gain_margin_db:.3g} → {a.gain_margin_db:.3g} dB, phase margin {b.phase_margin_deg:.3g}° "
                f"→ {a.phase_margin_deg:.3g}°."
            )
        for note in d.notes:
            if note.startswith("gains:"):
                steps.append(f"{label}: the requested phase margin cannot be met ({note[7:]}); lower the crossover.")
    return steps
