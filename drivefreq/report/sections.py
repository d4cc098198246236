"""Section builders: result objects in, one display-ready :class:`Section` out.

Each function here takes the objects the library computes (an
:class:`~drivefreq.models.Axis`, models, :class:`~drivefreq.FRF` s, comparison
results, describing functions, structural models), formats numbers, draws
the figures and returns a :class:`~drivefreq.report.content.Section`. The
templates only lay the result out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import quantities
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode
from .content import Provenance, Section, Table
from .curves import channel_figures, preset_curves
from .figures import bode_figure, channel_label, nice_quantity
from .format import fmt, measurement_label
from .section_analysis import fitted_parameter_rows

__all__ = [
    "summary_section",
    "bode_section",
    "parameters_section",
    "metadata_tables",
    "fmt",
    "measurement_label",
    "transfer_function_rows",
    "DEFAULT_F_HZ",
]

#: Frequencies of model-only plots: 0.5–100 Hz, 600 log-spaced lines (the
#: paper's models are valid to 50 Hz; a little beyond shows the trend).
DEFAULT_F_HZ = np.logspace(np.log10(0.5), 2.0, 600)


_DRIVE_OUTPUTS = ("motor-velocity", "load-velocity")
_DRIVE_INPUTS = ("current", "load-torque")


def _channels(model: Any) -> list[tuple[str, str]]:
    """The drive channels of eq. 2 (Wm, Wl per Ic, Tl) that the model has."""
    return [
        (out, inp) for inp in _DRIVE_INPUTS if inp in model.inputs for out in _DRIVE_OUTPUTS if out in model.outputs
    ]


def _short(name: str) -> str:
    """Paper-style channel symbol: motor-velocity → Wm, current → Ic."""
    table = {
        "motor-velocity": "Wm",
        "load-velocity": "Wl",
        "current": "Ic",
        "load-torque": "Tl",
        "motor-angle": "θm",
        "load-angle": "θl",
    }
    return table.get(name, nice_quantity(name))


def transfer_function_rows(model: Any) -> list[tuple[str, str, str, str]]:
    """``(channel, factored form, DC gain, unit)`` for every output/input pair of a drive model.

    The factored form is in the paper's notation (:mod:`drivefreq.notation`,
    ``a`` and ``w`` in rad/s). Effects in the current path
    (:class:`~drivefreq.models.WithEffects`) multiply in; a time delay is
    shown as a factor ``exp(−sτ)`` after the rational part.
    """
    from ..notation import factor

    base = getattr(model, "model", model)
    rows = []
    for out, inp in _channels(base):
        g = base.rational(out, inp)
        delay = 0.0
        if inp == "current":
            for e in getattr(model, "effects", ()):
                r = e.rational()
                if r is None:
                    delay += float(getattr(e, "delay_s", 0.0))
                else:
                    g = g * r
        text = factor(g).format()
        if delay:
            text += f" · exp(−s·{fmt(delay, 3)} s)"
        rows.append(
            (
                f"{_short(out)}/{_short(inp)}  ({nice_quantity(out)} per {nice_quantity(inp)})",
                text,
                fmt(g.dc_gain),
                quantities.frf_unit(out, inp),
            )
        )
    return rows


def _mode_rows(mode_sets: Sequence[tuple[str, Sequence[Mode]]]) -> list[tuple[str, ...]]:
    rows: list[tuple[str, ...]] = []
    for source, modes in mode_sets:
        for m in modes:
            rows.append((m.name, source, fmt(m.f_hz), fmt(m.zeta, 3), fmt(m.tau_s)))
    return rows


def summary_section(
    axis: Any,
    model: Any,
    *,
    mode_sets: Sequence[tuple[str, Sequence[Mode]]] = (),
    verdict: Mapping[str, str] | None = None,
    measurements: Sequence[FRF] = (),
    omitted: Sequence[tuple[str, str]] = (),
) -> Section:
    """Section 1: what was analysed and the headline result.

    Parameters
    ----------
    axis : Axis or None
        The axis (name, description, source, current limit); None for a
        comparison of measured FRFs with a fitted model (no axis).
    model : LinearModel or WithEffects or None
        The model the report is about; its factored transfer functions and DC
        gains are listed. None for a report of measurements alone (the loop
        designed on a measured FRF).
    mode_sets : sequence of (model label, modes)
        Modes to tabulate (e.g. the drive model's rigid-body and torsional
        modes, the four-DOF model's sway and yaw). Default: the model's own.
    verdict : mapping, optional
        ``{"kind": "ok" | "bad", "text": ..., "suggestion": ...}`` from the
        comparison (section 3/4 data); omitted when nothing was compared.
    measurements : sequence of FRF
        What was measured (listed: labels, channels, frequency range).
    omitted : sequence of (section, reason)
        Sections not in this report and why.
    """
    structure = getattr(model, "structure", "model")
    if axis is None and model is None:
        facts = [("model", "none: the measured FRFs as they are")]
    elif axis is None:
        facts = [
            ("model", f"{structure}, its parameters fitted to the measured FRFs"),
            ("transfer functions", "of the fitted model"),
        ]
    else:
        facts = [
            ("axis", f"{axis.name} — {axis.description}" if axis.description else axis.name),
            ("model", structure),
            ("parameters from", axis.source or "—"),
        ]
    if axis is not None and getattr(axis, "current_limit_a", None) is not None:
        facts.append(
            (
                "current limit",
                f"{fmt(axis.current_limit_a)} A (torque limit {fmt(axis.torque_limit_nm)} N·m at the motor)",
            )
        )
    if measurements:
        labels = list(dict.fromkeys(measurement_label(m, i) for i, m in enumerate(measurements)))
        channels = list(dict.fromkeys(channel_label(m) for m in measurements))
        lo = min(float(m.f_hz[0]) for m in measurements)
        hi = max(float(m.f_hz[-1]) for m in measurements)
        facts.append(
            (
                "measurement",
                f"{len(measurements)} FRF(s): {'; '.join(labels)} — {'; '.join(channels)}, "
                f"{fmt(lo, 3)}–{fmt(hi, 3)} Hz",
            )
        )
    tf = Table(
        columns=("channel", "factored form K(a)[z,w]  (a, w in rad/s)", "DC gain", "unit"),
        rows=tuple(transfer_function_rows(model)) if model is not None else (),
        numeric=(False, False, True, False),
        caption="K(a)[z,w] = K·(s/a+1)·((s/w)²+2z·s/w+1), Good, Sweet & Strobel 1985, eq. 2.",
    )
    if not mode_sets and model is not None:
        mode_sets = [(structure, model.modes())]
    modes = Table(
        columns=("mode", "model", "f (Hz)", "ζ", "τ (s)"),
        rows=tuple(_mode_rows(mode_sets)),
        numeric=(False, False, True, True, True),
        caption="f natural frequency, ζ damping ratio, τ time constant of a real pole.",
    )
    anti = []
    base = getattr(model, "model", model)
    if hasattr(base, "antiresonance"):
        a = base.antiresonance()
        anti.append(f"anti-resonance of Wm/Ic (motor side): {fmt(a.f_hz)} Hz, ζ {fmt(a.zeta, 3)}")
    lead = (
        "What was analysed and the headline result: the drive model's transfer functions in the paper's "
        "notation, its modes and, when a measurement was compared, whether the model explains it."
    )
    return Section(
        id="summary",
        title="Summary",
        lead=lead,
        context={
            "facts": facts,
            "transfer_functions": tf,
            "modes": modes,
            "notes": anti,
            "verdict": dict(verdict) if verdict else None,
            "omitted": [(str(a), str(b)) for a, b in omitted],
        },
    )


def bode_section(
    models: Sequence[tuple[str, Any]],
    measurements: Sequence[FRF] = (),
    *,
    fitted: Sequence[tuple[str, Any, int]] = (),
    outputs: Sequence[str] = ("motor-velocity", "load-velocity"),
    f_hz: Any = None,
) -> Section:
    """Section 2: Bode plots of the model(s) against the measurement(s).

    Parameters
    ----------
    models : sequence of (label, model)
        Preset models with ``frequency_response(f_hz, output=, input=)`` (none
        for measurements alone); the first is the reference (its phase branch is used for the
        measurements), black; the others grey (:mod:`~drivefreq.report.palette`).
    measurements : sequence of FRF
        One figure per measured channel (output, input), with every FRF of
        that channel (e.g. several amplitudes) and the models at 600 lines over
        the measured range (:func:`~drivefreq.report.curves.channel_figures`).
        Without measurements, one model-only figure per entry of *outputs*
        (from ``current``) over *f_hz*.
    fitted : sequence of (label, FitResult, rung)
        Fitted models (:mod:`drivefreq.analysis`) in the colour of their rung
        of the model ladder, drawn at the level of each measured FRF
        (``fit.predict``): one curve per excitation level when they differ.
    outputs : sequence of str
        Model-only case: which outputs to plot.
    f_hz : array_like, optional
        Model-only case: frequencies in Hz (default :data:`DEFAULT_F_HZ`).
    """
    if not models and not measurements:
        raise ParameterError("bode_section needs at least one model or measurement")
    if measurements:

        def caption(ch: FRF, group: Sequence[FRF]) -> str:
            side = quantities.location(ch.output) or ch.output
            return (
                f"{channel_label(ch)}: model and measurement with its 95 % confidence band"
                + (" and coherence" if any(f.coherence is not None for f in group) else "")
                + f" ({side} side)."
            )

        figures = channel_figures("bode", measurements, models=models, fitted=fitted, caption=caption)
    else:
        figures = []
        grid = DEFAULT_F_HZ if f_hz is None else np.asarray(f_hz, float)
        base = models[0][1]
        for out in outputs:
            try:
                curves = preset_curves(models, grid, output=out, input="current")
            except ParameterError:
                continue
            key = f"bode-{out}-current"
            figures.append(
                bode_figure(
                    key,
                    models=curves,
                    caption=(f"{nice_quantity(out)} per current: model response (no measurement given)."),
                )
            )
        if not figures:
            raise ParameterError(
                f"none of the outputs {', '.join(outputs)} is an output of the "
                f"{getattr(base, 'structure', 'given')} model"
            )
    lead = "Magnitude and phase of the frequency response, frequency in Hz. " + (
        "The measurement is drawn with its 95 % confidence band; where coherence is low the band is wide "
        "and the measurement says little."
        if measurements
        else "No measurement was given, so only the model is shown."
    )
    return Section(id="bode", title="Bode plots: model and measurement", lead=lead, context={"figures": figures})


def _model_parameter_rows(model: Any) -> list[tuple[str, ...]]:
    from ..models.sway_yaw import SWAY_YAW_SYMBOLS
    from ..models.two_inertia import PAPER_SYMBOLS

    symbols = {**SWAY_YAW_SYMBOLS, **PAPER_SYMBOLS, "base_inertia": "J_b"}
    base = getattr(model, "model", model)
    rows: list[tuple[str, ...]] = []
    units = getattr(base, "units", {})
    for name, value in base.parameters().items():
        rows.append((name, symbols.get(name, ""), fmt(value), units.get(name, "")))
    for effect in getattr(model, "effects", ()):
        for name, value in effect.parameters().items():
            rows.append((f"{effect.name}.{name}", "", fmt(value), effect.units.get(name, "")))
    return rows


def metadata_tables(measurements: Sequence[FRF]) -> tuple[Table, Table]:
    """The measurements' metadata as two tables: keys with one value for all FRFs, and the rest per FRF."""
    entries = [m.entries() for m in measurements]
    keys = list(dict.fromkeys(k for e in entries for k in e))
    common: list[tuple[str, list[str]]] = []
    differing: list[tuple[str, list[str]]] = []
    for key in keys:
        values = [e.get(key, "—") for e in entries]
        (common if len(set(values)) == 1 else differing).append((key, values))
    heads = tuple(f"FRF {i + 1}: {channel_label(m)}" for i, m in enumerate(measurements))
    return (
        Table(columns=("key", "value (all FRFs)"), rows=tuple((k, v[0]) for k, v in common)),
        Table(columns=("key", *heads), rows=tuple((k, *v) for k, v in differing)),
    )


def parameters_section(
    model: Any, provenance: Provenance, *, fit: Any = None, fit_label: str = "", measurements: Sequence[FRF] = ()
) -> Section:
    """Section 7: the parameters and where everything came from.

    Parameters
    ----------
    model : LinearModel or WithEffects or None
        The model of the axis (its ``parameters()`` and ``units``); with a fit
        these are the preset values shown next to the fitted ones. None: no
        model (a report of measurements alone).
    provenance : Provenance
        Version, command line, seed, input files (sha256), metadata.
    fit : FitResult, optional
        The model the comparison ends at (:func:`~drivefreq.report.section_analysis.rungs`:
        the ladder's last step, or the top suggestion fitted): its parameters
        with their standard deviations.
    fit_label : str
        What that fit is, in words (default its structure).
    measurements : sequence of FRF
        Their metadata is tabulated (:func:`metadata_tables`); without them,
        the provenance's ``metadata`` pairs are.
    """
    if fit is not None:
        base = getattr(model, "model", model)
        preset = base.parameters() if hasattr(base, "parameters") else {}
        params = Table(
            columns=("parameter", "fitted value", "std", "unit", "model value", "note"),
            rows=tuple(fitted_parameter_rows(fit, preset=preset)),
            numeric=(False, True, True, False, True, False),
            caption=(
                f"The model the comparison ends at ({fit_label or fit.structure}); SI units, "
                "referred to the motor shaft, "
                "frequencies in Hz. std is the standard error (— when the parameter is held or not "
                "identifiable). " + (fit.scale_note or "")
            ),
        )
    elif model is None:
        params = Table(
            columns=("parameter", "symbol", "value", "unit"),
            rows=(),
            numeric=(False, False, True, False),
            caption="No model: the measured FRFs were used as they are.",
        )
    else:
        params = Table(
            columns=("parameter", "symbol", "value", "unit"),
            rows=tuple(_model_parameter_rows(model)),
            numeric=(False, False, True, False),
            caption="SI units, referred to the motor shaft. Nothing was fitted.",
        )
    inputs = Table(
        columns=("file", "sha256", "bytes"),
        rows=tuple((f.name, f.sha256, str(f.size_bytes)) for f in provenance.inputs),
        numeric=(False, False, True),
    )
    if measurements:
        meta, per_frf = metadata_tables(measurements)
    else:
        meta, per_frf = Table(columns=("key", "value"), rows=provenance.metadata), Table(columns=("key",), rows=())
    facts = [
        ("drivefreq version", provenance.version),
        ("command", provenance.command or "—"),
        ("seed", "—" if provenance.seed is None else str(provenance.seed)),
    ]
    lead = (
        "The numbers behind the report: the parameters (with their standard deviation where they were "
        "fitted) and the provenance — input files with their sha256, metadata, seed and version — so the "
        "report can be reproduced."
    )
    return Section(
        id="parameters",
        title="Parameters and provenance",
        lead=lead,
        context={
            "parameters": params,
            "facts": facts,
            "inputs": inputs,
            "metadata": meta,
            "per_frf": per_frf,
            "notes": list(provenance.notes),
        },
    )
