"""Sections 3 and 4, the verdict of section 1 and the fitted parameters of section 7.

Data in: the comparison of :mod:`drivefreq.analysis` — a model ladder
(:class:`~drivefreq.analysis.Ladder`: every step's
:class:`~drivefreq.analysis.FitResult` and the last step's
:class:`~drivefreq.analysis.Diagnosis`) and the failing bands
(:class:`~drivefreq.analysis.FailingBand`) of the model under test (the
ladder's first step). Out:

- section 3, *where the model fails*: normalized error vs frequency with the
  failing bands, their signatures, and the error statistics;
- section 4, *what is missing*: the effects the ladder added, each with its
  explanation, fitted parameters and error before → after, the candidates
  tried on the last step, the χ² per line of every step and a Bode overlay
  of every step against the measurement;
- the summary's verdict, and the parameter rows with standard deviations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..frf import FRF
from .content import Section, Table
from .curves import channel_figures, fitted_curve
from .figures import channel_label, nice_quantity
from .figures_analysis import ErrorCurve, error_figure, ladder_figure
from .format import fmt, level_text, measurement_label
from .palette import level_colors, rung_color

__all__ = [
    "errors_section",
    "missing_section",
    "verdict",
    "fitted_parameter_rows",
    "fitted_curve",
    "rungs",
    "final_rung",
]


def rungs(ladder: Any) -> list[tuple[str, Any]]:
    """The rungs of the model ladder as the report shows them: ``(label, FitResult)`` in order.

    Every step (the structure fitted, then ``+ effect`` for each effect
    added), then the diagnosis's top suggestion fitted, when one earns its
    place (``+ effect (suggested)``). The last rung is the model the
    comparison ends at: sections 2, 3, 4 and 7 and the loop design all use it.
    """
    steps = list(ladder.steps)
    out = [(s.model if i == 0 else f"+ {s.added}", s.fit) for i, s in enumerate(steps)]
    sugg = ladder.diagnosis.suggestions
    if sugg:
        out.append((f"+ {sugg[0].effect} (suggested)", sugg[0].fit))
    return out


def final_rung(ladder: Any) -> tuple[str, Any, int]:
    """``(description, FitResult, rung)`` of the model the comparison ends at (:func:`rungs`)."""
    out = rungs(ladder)
    fit = out[-1][1]
    suggested = bool(ladder.diagnosis.suggestions)
    return f"{fit.structure}{', the top suggestion' if suggested else ''}", fit, len(out) - 1


def _stats_facts(st: Any) -> list[tuple[str, str]]:
    return (
        [
            (
                "χ² per line",
                f"{fmt(st.chi2_per_line, 3)} (within noise up to {fmt(st.chi2_threshold, 3)}; ≈ 1 for a "
                "right model on honest data)",
            ),
            ("RMS error", f"{fmt(st.rms_db, 3)} dB in magnitude, {fmt(st.rms_deg, 3)}° in phase"),
            ("fit", f"{fmt(st.fit_pct, 4)} % (100 % = exact)"),
            ("lines", f"{st.n_lines} used, {st.n_excluded} left out (signal below the noise)"),
            ("within noise", "yes" if st.within_noise else "no"),
        ]
        + (
            [
                (
                    "noise",
                    "estimated from the FRF itself (the data carry no std, nor coherence with n_averages): "
                    "χ² rests on that estimate",
                )
            ]
            if st.noise_source == "estimated"
            else []
        )
        + (
            [
                (
                    "with the nonlinear distortion",
                    f"χ² per line {fmt(st.chi2_per_line_distortion, 3)} against noise plus "
                    f"the measured nonlinear distortion — "
                    f"{'within' if st.within_distortion else 'not within'} noise and "
                    "distortion",
                )
            ]
            if st.chi2_per_line_distortion is not None
            else []
        )
    )


def _error_curves(
    fit: Any, failing: Mapping[int, Sequence[tuple[float, float]]] | None
) -> list[tuple[str, list[ErrorCurve]]]:
    """The fit's line errors grouped by channel, each labelled with its FRF's level and in its colour."""
    frfs = list(fit.frfs)
    colors = level_colors(frfs)
    groups: dict[tuple[str, str], list[ErrorCurve]] = {}
    for le in fit.statistics.lines:
        frf = frfs[le.index]
        label = level_text(frf.entries()) or measurement_label(frf, le.index)
        spans = tuple(failing.get(le.index, ())) if failing else ()
        groups.setdefault((le.output, le.input), []).append(
            ErrorCurve(label=label, errors=le, color=colors[le.index], failing=spans)
        )
    return [(f"{nice_quantity(o)} / {nice_quantity(i)}", g) for (o, i), g in groups.items()]


def _levels_text(amplitudes_pct: Sequence[float], frfs: Sequence[FRF]) -> str:
    """``5 % RMS of the current limit; 20 % RMS of the current limit`` (as the FRFs at those levels say), or —."""
    out = []
    for a in amplitudes_pct:
        texts = [level_text(f.entries()) for f in frfs if f.amplitude_pct is not None and f.amplitude_pct == float(a)]
        out.append(texts[0] if texts else f"{a:g} % of the current limit")
    return "; ".join(out) or "—"


def errors_section(
    fit: Any,
    bands: Sequence[Any],
    *,
    final: tuple[Any, int] | None = None,
    failing: Mapping[int, Sequence[tuple[float, float]]] | None = None,
) -> Section:
    """Section 3: where the model under test fails.

    Parameters
    ----------
    fit : FitResult
        The model under test, fitted (the ladder's first step).
    bands : sequence of FailingBand
        Its failing bands (``f_lo_hz``, ``f_hi_hz``, ``signature``,
        ``outputs``, ``amplitudes_pct``, ``max_abs_z``).
    final : (FitResult, rung), optional
        The model the comparison ends at (:func:`final_rung`); its errors are
        drawn thin in its rung's colour for contrast.
    failing : mapping, optional
        Per measured FRF (its index in ``fit.frfs``), the frequency spans of
        the lines where its own windowed test fails (computed by the job,
        ``drivefreq.analysis.stats.flagged_ranges``); drawn as bars.
    """
    st = fit.statistics
    channels = _error_curves(fit, failing)
    after = []
    if final is not None and final[0] is not fit:
        for le in final[0].statistics.lines:
            after.append((f"{nice_quantity(le.output)} / {nice_quantity(le.input)}", le, rung_color(final[1])))
    numbered = list(enumerate(bands, start=1))
    fig = error_figure(
        "errors-normalized",
        channels,
        numbered,
        after=after,
        caption=(
            f"Errors of the fitted {fit.structure} model against each measured FRF: magnitude and phase of data over "
            "model (dB, °), and the distance between them in units of the measurement's standard uncertainty σ "
            "(|z|; near 1 the model is as good as the data allow). The numbered brackets are the failing bands "
            "(their signatures are listed below)"
            + ("; the coloured bars mark the lines where each FRF on its own fails." if failing else ".")
        ),
    )
    rows = []
    for num, b in numbered:
        levels = _levels_text(b.amplitudes_pct, fit.frfs)
        rows.append(
            (
                str(num),
                f"{fmt(b.f_lo_hz, 3)}–{fmt(b.f_hi_hz, 3)}",
                ", ".join(nice_quantity(o) for o in b.outputs) or "—",
                levels,
                b.signature,
                fmt(b.max_abs_z, 3),
            )
        )
    table = Table(
        columns=(
            "band",
            "f (Hz)",
            "channel",
            "levels",
            "signature: what the data have that the model lacks",
            "max |z|",
        ),
        rows=tuple(rows),
        numeric=(True, False, False, False, False, True),
    )
    lead = (
        f"Where the {fit.structure} model, with its parameters fitted to the measurement, misses it by more "
        "than the noise, and what the miss looks like."
    )
    return Section(
        id="errors",
        title="Where the model fails",
        lead=lead,
        context={
            "figure": fig,
            "bands": table,
            "facts": _stats_facts(st),
            "structure": fit.structure,
            "none": "No failing band: the errors are consistent with the measurement noise." if not bands else "",
        },
    )


def _effect_of(step: Any) -> Any:
    """The effect object a ladder step added (the last of its fit's effects)."""
    effects = getattr(step.fit, "effects", ())
    return effects[-1] if effects and step.added else None


def _param_text(fit: Any, prefix_names: Sequence[str]) -> str:
    parts = []
    for name in prefix_names:
        p = fit.parameters.get(name)
        if p is None:
            continue
        std = "" if p.std is None else f" ± {fmt(p.std, 2)}"
        parts.append(f"{name.split('.', 1)[-1]} = {fmt(p.value, 4)}{std} {p.unit}".strip())
    return "; ".join(parts)


def _effect_param_names(fit: Any, effect_name: str) -> list[str]:
    names = [n for n in fit.parameters if n.startswith(f"{effect_name}.") or n.startswith(f"{effect_name}[")]
    if names:
        return names
    return [n for n in fit.parameters if effect_name in n]


def missing_section(ladder: Any, measurements: Sequence[FRF]) -> Section:
    """Section 4: what is missing — the ladder of effects and the candidates tried.

    Parameters
    ----------
    ladder : Ladder
        ``steps`` (``model``, ``added``, ``how``, ``fit``), ``diagnosis``
        (of the last step: ``candidates``, ``suggestions``, ``message``),
        ``stopped``.
    measurements : sequence of FRF
        The measured FRFs: one Bode overlay per channel of every rung's fit
        against every FRF of that channel (each level).
    """
    steps = list(ladder.steps)
    added_rows: list[tuple[str, ...]] = []
    explanations: list[tuple[str, str]] = []
    for prev, step in zip(steps, steps[1:]):
        effect = _effect_of(step)
        desc = effect.describe() if effect is not None and hasattr(effect, "describe") else (step.added or "")
        params = _param_text(step.fit, _effect_param_names(step.fit, step.added or ""))
        st0, st1 = prev.fit.statistics, step.fit.statistics
        added_rows.append(
            (
                step.added or "",
                desc,
                params or "—",
                f"{fmt(st0.chi2_per_line, 3)} → {fmt(st1.chi2_per_line, 3)}",
                f"{fmt(st0.rms_db, 3)} → {fmt(st1.rms_db, 3)}",
                {"user": "asked for", "greedy": "top suggestion"}.get(step.how, step.how),
            )
        )
        explanation: str = getattr(effect, "explanation", "") if effect is not None else ""
        if explanation:
            explanations.append((step.added or "", explanation))
    added = Table(
        columns=("effect", "fitted", "parameters", "χ² per line", "RMS (dB)", "why added"),
        rows=tuple(added_rows),
        numeric=(False, False, False, True, True, False),
    )
    diag = ladder.diagnosis
    cand_rows = []
    for rank, c in enumerate(diag.candidates, start=1):
        params = "; ".join(
            f"{k} = {fmt(val, 4)}" + ("" if c.stds.get(k) is None else f" ± {fmt(c.stds[k], 2)}")
            for k, val in c.parameters.items()
        )
        cand_rows.append(
            (
                str(rank),
                c.effect,
                c.description,
                params or "—",
                f"{fmt(c.chi2_before, 3)} → {fmt(c.chi2_after, 3)}",
                f"{fmt(c.rms_db_before, 3)} → {fmt(c.rms_db_after, 3)}",
                fmt(c.delta_criterion, 3),
                "suggested" if c.earns_place else (f"no: {c.remark}" if c.remark else "no"),
            )
        )
    candidates = Table(
        columns=(
            "rank",
            "effect",
            "fitted",
            "parameters",
            "χ² per line",
            "RMS (dB)",
            f"Δ{diag.criterion.upper()}",
            "verdict",
        ),
        rows=tuple(cand_rows),
        numeric=(True, False, False, False, True, True, True, False),
        caption=(
            f"Every candidate effect added in turn to the {steps[-1].model} model and refitted, "
            f"ranked by the change of the information criterion ({diag.criterion.upper()}, "
            "negative is better); suggested only if it earns its place."
        ),
    )
    for c in diag.suggestions:
        if c.explanation and c.effect not in [e for e, _ in explanations]:
            explanations.append((c.effect, c.explanation))
    threshold = steps[-1].fit.statistics.chi2_threshold
    ladder_rungs = rungs(ladder)
    figures = [
        ladder_figure(
            "missing-ladder",
            [(lab, f.statistics.chi2_per_line, rung_color(k)) for k, (lab, f) in enumerate(ladder_rungs)],
            threshold=threshold,
            caption=(
                "χ² per line of each rung of the model ladder (logarithmic): each rung adds one effect and refits "
                "everything; the last rung is the top suggestion when one earns its place. Below the dashed line the "
                "model explains the measurement within its noise."
            ),
        )
    ]
    if measurements and len(ladder_rungs) > 1:
        fitted = [(f"{k}: {lab}", f, k) for k, (lab, f) in enumerate(ladder_rungs)]
        figures += channel_figures(
            "missing-steps",
            measurements,
            fitted=fitted,
            caption=lambda ch, group: (
                f"{channel_label(ch)}: the fitted model of every rung against every FRF measured on this channel."
            ),
        )
    lead = (
        "What the model lacks: effects are added one at a time, the whole model is refitted, and an effect "
        "stays only if it lowers the error by more than its extra parameters are worth."
    )
    ambiguities = Table(
        columns=("effects", "why the data cannot tell them apart", "the test that would"),
        rows=tuple((", ".join(a.effects), a.reason, a.next_test) for a in ladder.ambiguities),
    )
    unknown = Table(
        columns=("effect", "why it is not ranked"), rows=tuple((u.effect, u.reason) for u in ladder.not_identifiable)
    )
    return Section(
        id="missing",
        title="What is missing",
        lead=lead,
        context={
            "added": added,
            "explanations": explanations,
            "candidates": candidates,
            "figures": figures,
            "ambiguities": ambiguities,
            "not_identifiable": unknown,
            "message": diag.message,
            "stopped": ladder.stopped,
            "greedy": any(s.how == "greedy" for s in steps),
            "final": steps[-1].model,
            "notes": list(diag.notes),
        },
    )


def verdict(ladder: Any) -> dict[str, str]:
    """The summary's headline: is the model under test within noise, and what helps."""
    steps = list(ladder.steps)
    first, last = steps[0].fit, steps[-1].fit
    st = first.statistics
    ok = bool(st.within_noise)
    text = (
        f"The {first.structure} model {'explains' if ok else 'does not explain'} the measurement within its "
        f"noise: χ² per line {fmt(st.chi2_per_line, 3)} (within noise up to {fmt(st.chi2_threshold, 3)}), "
        f"RMS error {fmt(st.rms_db, 2)} dB and {fmt(st.rms_deg, 2)}°."
    )
    parts = []
    if len(steps) > 1:
        sl = last.statistics
        added = ", ".join(s.added for s in steps[1:] if s.added)
        parts.append(
            f"With {added} added, the {last.structure} model reaches χ² per line "
            f"{fmt(sl.chi2_per_line, 3)}{' — within noise' if sl.within_noise else ''}."
        )
    sugg = ladder.diagnosis.suggestions
    if sugg:
        top = sugg[0]
        parts.append(
            f"Top suggestion: add {top.effect} ({top.description}): χ² per line "
            f"{fmt(top.chi2_before, 3)} → {fmt(top.chi2_after, 3)}, RMS {fmt(top.rms_db_before, 2)} → "
            f"{fmt(top.rms_db_after, 2)} dB."
        )
    elif not last.statistics.within_noise:
        parts.append(ladder.diagnosis.message)
    for a in ladder.ambiguities:
        parts.append(a.headline if a.summary else f"{a.headline[:-1]}; section 4 names the test that would.")
    return {"kind": "ok" if ok else "bad", "text": text, "suggestion": " ".join(parts)}


def fitted_parameter_rows(fit: Any, *, preset: Mapping[str, float] | None = None) -> list[tuple[str, ...]]:
    """``(parameter, value, std, unit, preset value, note)`` of every fitted (or held) parameter."""
    preset = dict(preset or {})
    rows: list[tuple[str, ...]] = []
    for name, p in fit.parameters.items():
        note = p.note or ("held" if p.fixed else "")
        rows.append((name, fmt(p.value), fmt(p.std, 3), p.unit, fmt(preset.get(name)), note))
    return rows
