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

import numpy as np

from ..frf import FRF
from .content import Section, Table
from .figures import bode_figure, channel_label, nice_quantity
from .figures_analysis import error_figure, ladder_figure
from .format import fmt, measurement_label

__all__ = ["errors_section", "missing_section", "verdict", "fitted_parameter_rows", "fitted_curve"]


def fitted_curve(fit: Any, frf: FRF, f_hz: np.ndarray) -> FRF:
    """The fitted model's response on a dense grid at the level (metadata) of the measured *frf*."""
    template = FRF(f_hz=f_hz, h=np.zeros(len(f_hz), complex), input=frf.input, output=frf.output,
                   metadata=frf.metadata, chain=frf.chain)
    return fit.predict(template)


def _stats_facts(st: Any) -> list[tuple[str, str]]:
    return [
        ("χ² per line", f"{fmt(st.chi2_per_line, 3)} (within noise up to {fmt(st.chi2_threshold, 3)}; ≈ 1 for a "
                        "right model on honest data)"),
        ("RMS error", f"{fmt(st.rms_db, 3)} dB in magnitude, {fmt(st.rms_deg, 3)}° in phase"),
        ("fit", f"{fmt(st.fit_pct, 4)} % (100 % = exact)"),
        ("lines", f"{st.n_lines} used, {st.n_excluded} left out (signal below the noise)"),
        ("within noise", "yes" if st.within_noise else "no"),
    ] + ([("noise", "estimated from the FRF itself (the data carry no std, nor coherence with n_averages): "
                    "χ² rests on that estimate")] if st.noise_source == "estimated" else []) + \
        ([("with the nonlinear distortion", f"χ² per line {fmt(st.chi2_per_line_distortion, 3)} against noise plus "
                                            f"the measured nonlinear distortion — "
                                            f"{'within' if st.within_distortion else 'not within'} noise and "
                                            "distortion")] if st.chi2_per_line_distortion is not None else [])


def _level(le: Any) -> str:
    return f"{le.amplitude_pct:g} % of limit" if getattr(le, "amplitude_pct", None) is not None else \
        f"FRF {le.index + 1}"


def errors_section(fit: Any, bands: Sequence[Any], *, final: Any = None) -> Section:
    """Section 3: where the model under test fails.

    Parameters
    ----------
    fit : FitResult
        The model under test, fitted (the ladder's first step).
    bands : sequence of FailingBand
        Its failing bands (``f_lo_hz``, ``f_hi_hz``, ``signature``,
        ``outputs``, ``amplitudes_pct``, ``max_abs_z``).
    final : FitResult, optional
        The ladder's last step; its errors are drawn grey for contrast.
    """
    st = fit.statistics
    groups: dict[tuple[str, str], list[tuple[str, Any]]] = {}
    for le in st.lines:
        groups.setdefault((le.output, le.input), []).append((_level(le), le))
    channels = [(f"{nice_quantity(o)} / {nice_quantity(i)}", g) for (o, i), g in groups.items()]
    after = []
    if final is not None and final is not fit:
        for le in final.statistics.lines:
            after.append((f"{nice_quantity(le.output)} / {nice_quantity(le.input)}", le))
    numbered = list(enumerate(bands, start=1))
    fig = error_figure("errors-normalized", channels, numbered, after=after, caption=(
        f"Normalized error of the fitted {fit.structure} model: the distance between model and measurement in "
        "units of the measurement's standard uncertainty σ. Near 1 the model is as good as the data allow; shaded, "
        "numbered bands are where the error is significant (their signatures are listed below)."))
    rows = []
    for num, b in numbered:
        levels = ", ".join(f"{a:g} %" for a in b.amplitudes_pct) if b.amplitudes_pct else "—"
        rows.append((str(num), f"{fmt(b.f_lo_hz, 3)}–{fmt(b.f_hi_hz, 3)}",
                     ", ".join(nice_quantity(o) for o in b.outputs) or "—", levels, b.signature, fmt(b.max_abs_z, 3)))
    table = Table(columns=("band", "f (Hz)", "channel", "levels", "signature: what the data have that the model lacks",
                           "max |z|"), rows=tuple(rows), numeric=(True, False, False, False, False, True))
    lead = (f"Where the {fit.structure} model, with its parameters fitted to the measurement, misses it by more "
            "than the noise, and what the miss looks like.")
    return Section(id="errors", title="Where the model fails", lead=lead, context={
        "figure": fig, "bands": table, "facts": _stats_facts(st), "structure": fit.structure,
        "none": "No failing band: the errors are consistent with the measurement noise." if not bands else ""})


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
        The measured FRFs (the Bode overlay uses the first channel).
    """
    steps = list(ladder.steps)
    added_rows = []
    explanations = []
    for prev, step in zip(steps, steps[1:]):
        effect = _effect_of(step)
        desc = effect.describe() if effect is not None and hasattr(effect, "describe") else (step.added or "")
        params = _param_text(step.fit, _effect_param_names(step.fit, step.added or ""))
        st0, st1 = prev.fit.statistics, step.fit.statistics
        added_rows.append((step.added or "", desc, params or "—",
                           f"{fmt(st0.chi2_per_line, 3)} → {fmt(st1.chi2_per_line, 3)}",
                           f"{fmt(st0.rms_db, 3)} → {fmt(st1.rms_db, 3)}",
                           {"user": "asked for", "greedy": "top suggestion"}.get(step.how, step.how)))
        if effect is not None and getattr(effect, "explanation", ""):
            explanations.append((step.added or "", effect.explanation))
    added = Table(columns=("effect", "fitted", "parameters", "χ² per line", "RMS (dB)", "why added"),
                  rows=tuple(added_rows), numeric=(False, False, False, True, True, False))
    diag = ladder.diagnosis
    cand_rows = []
    for rank, c in enumerate(diag.candidates, start=1):
        params = "; ".join(
            f"{k} = {fmt(val, 4)}" + ("" if c.stds.get(k) is None else f" ± {fmt(c.stds[k], 2)}")
            for k, val in c.parameters.items())
        cand_rows.append((str(rank), c.effect, c.description, params or "—",
                          f"{fmt(c.chi2_before, 3)} → {fmt(c.chi2_after, 3)}",
                          f"{fmt(c.rms_db_before, 3)} → {fmt(c.rms_db_after, 3)}", fmt(c.delta_criterion, 3),
                          "suggested" if c.earns_place else (f"no: {c.remark}" if c.remark else "no")))
    candidates = Table(columns=("rank", "effect", "fitted", "parameters", "χ² per line", "RMS (dB)",
                                f"Δ{diag.criterion.upper()}", "verdict"),
                       rows=tuple(cand_rows), numeric=(True, False, False, False, True, True, True, False),
                       caption=(f"Every candidate effect added in turn to the {steps[-1].model} model and refitted, "
                                f"ranked by the change of the information criterion ({diag.criterion.upper()}, "
                                "negative is better); suggested only if it earns its place."))
    for c in diag.suggestions:
        if c.explanation and c.effect not in [e for e, _ in explanations]:
            explanations.append((c.effect, c.explanation))
    threshold = steps[-1].fit.statistics.chi2_threshold
    rungs = [(s.model if i == 0 else f"+ {s.added}", s.fit) for i, s in enumerate(steps)]
    top = diag.suggestions[0] if diag.suggestions else None
    if top is not None:
        rungs.append((f"+ {top.effect} (suggested)", top.fit))
    figures = [ladder_figure("missing-ladder", [(lab, f.statistics.chi2_per_line) for lab, f in rungs],
                             threshold=threshold, caption=(
        "χ² per line of each rung of the model ladder (logarithmic): each rung adds one effect and refits "
        "everything; the last rung is the top suggestion when one earns its place. Below the dashed line the "
        "model explains the measurement within its noise."))]
    if measurements and len(rungs) > 1:
        frf = measurements[0]
        pos = frf.f_hz[frf.f_hz > 0]
        grid_f = np.logspace(np.log10(pos[0]), np.log10(pos[-1]), 400)
        curves = [(f"{i}: {lab}", fitted_curve(f, frf, grid_f)) for i, (lab, f) in enumerate(rungs)]
        figures.append(bode_figure("missing-steps", models=curves, measurements=[(measurement_label(frf, 0), frf)],
                                   caption=(f"{channel_label(frf)}: the fitted model of every rung against "
                                            "the measurement.")))
    lead = ("What the model lacks: effects are added one at a time, the whole model is refitted, and an effect "
            "stays only if it lowers the error by more than its extra parameters are worth.")
    return Section(id="missing", title="What is missing", lead=lead, context={
        "added": added, "explanations": explanations, "candidates": candidates, "figures": figures,
        "message": diag.message, "stopped": ladder.stopped, "greedy": any(s.how == "greedy" for s in steps),
        "final": steps[-1].model, "notes": list(diag.notes)})


def verdict(ladder: Any) -> dict[str, str]:
    """The summary's headline: is the model under test within noise, and what helps."""
    steps = list(ladder.steps)
    first, last = steps[0].fit, steps[-1].fit
    st = first.statistics
    ok = bool(st.within_noise)
    text = (f"The {first.structure} model {'explains' if ok else 'does not explain'} the measurement within its "
            f"noise: χ² per line {fmt(st.chi2_per_line, 3)} (within noise up to {fmt(st.chi2_threshold, 3)}), "
            f"RMS error {fmt(st.rms_db, 2)} dB and {fmt(st.rms_deg, 2)}°.")
    parts = []
    if len(steps) > 1:
        sl = last.statistics
        added = ", ".join(s.added for s in steps[1:] if s.added)
        parts.append(f"With {added} added, the {last.structure} model reaches χ² per line "
                     f"{fmt(sl.chi2_per_line, 3)}{' — within noise' if sl.within_noise else ''}.")
    sugg = ladder.diagnosis.suggestions
    if sugg:
        top = sugg[0]
        parts.append(f"Top suggestion: add {top.effect} ({top.description}): χ² per line "
                     f"{fmt(top.chi2_before, 3)} → {fmt(top.chi2_after, 3)}, RMS {fmt(top.rms_db_before, 2)} → "
                     f"{fmt(top.rms_db_after, 2)} dB.")
    elif not last.statistics.within_noise:
        parts.append(ladder.diagnosis.message)
    return {"kind": "ok" if ok else "bad", "text": text, "suggestion": " ".join(parts)}


def fitted_parameter_rows(fit: Any, *, preset: Mapping[str, float] | None = None) -> list[tuple[str, ...]]:
    """``(parameter, value, std, unit, preset value, note)`` of every fitted (or held) parameter."""
    preset = dict(preset or {})
    rows = []
    for name, p in fit.parameters.items():
        note = p.note or ("held" if p.fixed else "")
        rows.append((name, fmt(p.value), fmt(p.std, 3), p.unit, fmt(preset.get(name)), note))
    return rows
