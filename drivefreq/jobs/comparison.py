"""The job behind ``drivefreq compare``: measured FRFs → fit, where the model fails, what is missing.

:func:`compare` climbs the model ladder (:func:`drivefreq.analysis.ladder`:
the bare structure, the effects the user adds, then — by default,
``refine=True`` — the top suggestion until the model is within noise or
nothing earns its place) and returns a :class:`Comparison`: the ladder, and
the job's outputs — the JSON document of ``drivefreq compare --json``
(:meth:`~Comparison.as_dict`, schema in docs/json.md) and the text the command
prints (:meth:`~Comparison.lines`). :func:`compare_files` does the same from
FRF files and, on request, writes the HTML report; :func:`compare_model` is
the comparison of the main job, with a model object under test.

What the user knows of the drive enters as options: an axis (``axis=``: its
torque constant and gear ratio are held, its current limit sizes nonlinear
effects in absolute units, its four-DOF preset is tried as a richer
structure) or the current limit alone (``current_limit_a=``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as v
from .._files import check_outputs
from ..analysis import Diagnosis, FitResult, Ladder, ladder
from ..chain import EstimatorStencil, MeasurementChain
from ..errors import DataError, ParameterError
from ..frf import FRF
from ..measure import read_frf
from ..measure.averaging import band_average
from ..models import Axis
from ..models.effects import format_effect
from ..models.four_dof import FOUR_DOF_AXES
from ._json import strict_json

__all__ = [
    "Comparison",
    "compare",
    "compare_model",
    "compare_files",
    "read_frf_files",
    "prepare_frfs",
    "with_current_limit",
    "windowed_reading",
    "MAX_FIT_LINES",
    "FIT_BANDS",
    "MAX_FIT_MAGNITUDE",
    "error_block",
    "error_notes",
    "NOISE_NOTES",
]


#: An FRF of more lines than this is band-averaged before the fit (:func:`prepare_frfs`, docs/limits.md). Set
#: above the 8193 lines of 16384-sample Welch segments and the 16385 of 32768-sample ones, so that the
#: segment lengths a drive test uses are fitted line by line (their window's smoothing modelled per line).
MAX_FIT_LINES = 20000
#: The log-spaced bands such an FRF is averaged into.
FIT_BANDS = 4000
#: Largest magnitude of a nonzero FRF value, std or frequency the fit takes (SI units); the smallest is its inverse.
MAX_FIT_MAGNITUDE = 1e100


@dataclass(frozen=True, kw_only=True, eq=False)
class Comparison:
    """The outcome of :func:`compare`.

    Attributes
    ----------
    ladder : Ladder
        Every step (bare structure, user-added effects, greedy additions).
    notes : tuple of str
        What the job did to the FRFs before the fit (a long FRF band-averaged).
    """

    ladder: Ladder
    notes: tuple[str, ...] = ()

    @property
    def fit(self) -> FitResult:
        """The last step's fit: the model that is reported."""
        return self.ladder.final

    @property
    def diagnosis(self) -> Diagnosis:
        """Diagnosis of the last step (bands, suggestions)."""
        return self.ladder.diagnosis

    def json(self) -> str:
        """:meth:`as_dict` as the strict JSON text ``--json`` prints."""
        return strict_json(self.as_dict())

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq compare --json``."""
        fit, diag = self.fit, self.diagnosis
        st = fit.statistics
        params = {
            name: {"value": p.value, "std": p.std, "unit": p.unit, "fixed": p.fixed, "note": p.note}
            for name, p in fit.parameters.items()
        }
        return {
            "model": fit.structure,
            "parameters": params,
            "error": error_block(st),
            "failing_bands": [b.as_dict() for b in diag.bands],
            "suggestions": [s.as_dict() for s in diag.suggestions],
            "not_identifiable": [n.as_dict() for n in self.ladder.not_identifiable],
            "ambiguities": [a.as_dict() for a in self.ladder.ambiguities],
            "ladder": [s.as_dict() for s in self.ladder.steps],
            "fits": self.ladder.n_fits,
            "scale": fit.scale_note,
            "notes": list(self.notes) + list(fit.notes) + list(diag.notes),
            "message": diag.message,
            "ladder_stopped": self.ladder.stopped,
            "frfs": [
                {
                    "input": f.input,
                    "output": f.output,
                    "n_lines": len(f),
                    "amplitude_pct": f.amplitude_pct,
                    "source": f.metadata.get("source", ""),
                }
                for f in fit.frfs
            ],
        }

    def lines(self) -> list[str]:
        """The text ``drivefreq compare`` prints: error, parameters, failing bands, suggestions, ladder."""
        doc = self.as_dict()
        err = doc["error"]
        out = [
            f"model {doc['model']}: χ² per line {err['chi2_per_line']:.3g}, RMS {err['rms_db']:.3g} dB, "
            f"{err['rms_deg']:.3g}°, fit {err['fit_pct']:.1f} % — "
            f"{'within noise' if err['within_noise'] else 'not within noise'}"
        ]
        out += [f"  {line}" for line in error_notes(err)]
        if doc["scale"]:
            out.append(f"  {doc['scale']}")
        out += [f"  note: {note}" for note in doc["notes"]]
        out.append("  parameters:")
        for name, p in doc["parameters"].items():
            std = "" if p["std"] is None else f" ± {p['std']:.3g}"
            tag = f"  ({p['note']})" if p["note"] else ""
            out.append(f"    {name:<26} {p['value']:<12.6g}{std:<14} {p['unit']}{tag}")
        if doc["failing_bands"]:
            out.append("  failing bands:")
            out += [f"    {b['f_lo_hz']:.4g}–{b['f_hi_hz']:.4g} Hz: {b['signature']}" for b in doc["failing_bands"]]
        if doc["suggestions"]:
            out.append("  suggestions (best first):")
            for s in doc["suggestions"]:
                e = s["error_after"]
                out.append(
                    f"    {s['effect']:<17} {s['description']}: χ² per line → {e['chi2_per_line']:.3g}, "
                    f"RMS → {e['rms_db']:.3g} dB"
                )
                out.append(f"      {s['explanation']}")
        if doc["not_identifiable"]:
            out.append("  not identifiable from these data:")
            out += [f"    {n['effect']:<17} {n['reason']}" for n in doc["not_identifiable"]]
        if doc["ambiguities"]:
            out.append("  the data cannot tell apart:")
            for a in doc["ambiguities"]:
                out.append(f"    {' / '.join(a['effects'])}: {a['reason']}")
                out.append(f"      next test: {a['next_test']}")
        out.append(f"  {doc['message']}")
        if len(doc["ladder"]) > 1:
            out.append("  ladder:")
            out += [
                f"    {step['model']:<48} χ² per line {step['chi2_per_line']:<10.3g} RMS {step['rms_db']:.3g} dB"
                for step in doc["ladder"]
            ]
        return out


#: What ``noise_source`` means, for the outputs (:mod:`drivefreq.analysis.stats`).
NOISE_NOTES = {
    "estimated": "the noise is estimated from the FRF itself (the data carry no std, nor coherence "
    "with n_averages): χ² rests on that estimate",
    "coherence": "the noise comes from the coherence and n_averages",
    "std": "the noise is the data's std",
}


def error_block(st: Any) -> dict[str, Any]:
    """The ``error`` block of the JSON documents: the error statistics, where σ comes from, and — where an
    FRF carries ``std_distortion`` — χ² against noise plus nonlinear distortion."""
    return {
        "chi2_per_line": st.chi2_per_line,
        "rms_db": st.rms_db,
        "rms_deg": st.rms_deg,
        "within_noise": st.within_noise,
        "fit_pct": st.fit_pct,
        "n_lines": st.n_lines,
        "n_params": st.n_params,
        "n_excluded": st.n_excluded,
        "chi2_threshold": st.chi2_threshold,
        "noise_source": st.noise_source,
        "chi2_per_line_distortion": st.chi2_per_line_distortion,
        "within_distortion": st.within_distortion,
    }


def error_notes(err: Mapping[str, Any]) -> list[str]:
    """Lines of text on an ``error`` block (:func:`error_block`): an estimated noise, the distortion's χ²."""
    out = []
    if err["noise_source"] == "estimated":
        out.append(f"noise: {NOISE_NOTES['estimated']}")
    if err["chi2_per_line_distortion"] is not None:
        out.append(
            f"with the measured nonlinear distortion: χ² per line {err['chi2_per_line_distortion']:.3g} — "
            f"{'within noise and distortion' if err['within_distortion'] else 'not within noise and distortion'}"
        )
    return out


def compare(
    frfs: Sequence[FRF] | FRF,
    model: Any = None,
    *,
    add: Sequence[Any] = (),
    fixed: Mapping[str, float] | None = None,
    refine: bool = True,
    axis: Axis | None = None,
    current_limit_a: float | None = None,
    workers: int | None = None,
) -> Comparison:
    """Compare *model* with *frfs* as ``drivefreq compare`` does: fit, add the effects in *add*, diagnose, refine.

    The job's choices are those of the command; the ladder's tuning (the
    criterion, the noise tolerance, the greedy steps) stays at its defaults
    — call :func:`drivefreq.analysis.ladder` to change it, and wrap the
    result as ``Comparison(ladder=...)`` for the job's outputs.

    The FRFs are checked and long ones band-averaged first
    (:func:`prepare_frfs`; the result's ``notes`` say so), and the held
    values must be finite and in the physical range
    (:func:`drivefreq._validate.si_value`).

    Parameters
    ----------
    frfs, fixed
        As for :func:`~drivefreq.analysis.fit`.
    model : str or model, optional
        The structure to fit; default the axis's own, else ``"two-inertia"``.
    add : sequence
        Effects to add, in order (``"structural-mode"``,
        ``"time-delay:delay_s=0.002"``, effect objects).
    refine : bool
        Continue greedily with the top suggestion until within noise or
        nothing earns its place (the default; ``--no-ladder`` turns it off):
        without it the ladder holds the bare structure and the ``add``
        steps, and the last step's ranked suggestions.
    axis : Axis, optional
        The drive measured: its torque constant and gear ratio are held (so
        the fitted inertias, dampings and stiffness are absolute), its
        current limit sizes nonlinear effects in A and N·m, and its four-DOF
        model, if it has one, is tried as a richer structure.
    current_limit_a : float, optional
        The current limit the FRFs' ``amplitude_pct`` refers to (A, > 0):
        written into FRFs that lack it; one that states another limit is
        an error. Default: the axis's, else the FRFs' own metadata.
    workers : int, optional
        Threads refitting the diagnoses' candidates at once (default one
        per core); ``1`` where this comparison is one of several running in
        parallel (see :func:`drivefreq.analysis.diagnose_fit`).

    Raises
    ------
    ParameterError
        A bad limit, or one that contradicts an FRF's metadata, or bad *workers*.
    """
    frfs, notes = prepare_frfs([frfs] if isinstance(frfs, FRF) else list(frfs))
    fixed = dict(_held(fixed) or {})
    reasons = {}
    structures: tuple[str, ...] = ()
    if axis is not None:
        own = axis.model
        if model is None:
            model = own.structure
        known = {"gear_ratio": float(own.gear_ratio)}
        if not any(k in fixed for k in _SCALE_NAMES):  # a scale the user fixes wins over the axis's Kt
            known["torque_constant"] = float(own.torque_constant)
        for name, value in known.items():
            if name not in fixed:
                fixed[name] = value
                reasons[name] = f"from axis {axis.name}"
        if current_limit_a is None:
            current_limit_a = axis.current_limit_a
        if axis.name in FOUR_DOF_AXES and own.structure == "two-inertia":
            structures = ("four-dof",)
    if current_limit_a is not None:
        frfs = with_current_limit(frfs, current_limit_a)

    def run(stencil: Any = None) -> Ladder:
        return ladder(
            frfs,
            model or "two-inertia",
            add=add,
            greedy=refine,
            fixed=fixed,
            fixed_reasons=reasons,
            structures=structures,
            stencil=stencil,
            workers=workers,
        )

    result = run()
    windowed = windowed_reading(frfs)
    if windowed is not None:
        other = run(windowed)
        plain, hann = result.steps[-1].fit, other.steps[-1].fit
        better = hann.bic < plain.bic
        notes.append(
            f"the files do not state their estimator: read as a Hann-windowed H1 (each line the true FRF "
            f"averaged over its neighbours) the final model's χ² per line is "
            f"{hann.statistics.chi2_per_line:.3g}, read as exact lines {plain.statistics.chi2_per_line:.3g}; "
            f"the {'windowed' if better else 'exact'} reading is used (state 'estimator' and 'window' in "
            "the header to decide it)"
        )
        if better:
            result = other
    return Comparison(ladder=result, notes=tuple(notes))


def windowed_reading(frfs: Sequence[FRF]) -> list[EstimatorStencil | None] | None:
    """The stencils of the Hann-windowed reading of FRFs whose chain states no estimator, or None.

    An FRF from elsewhere often does not say how it was estimated; on a
    uniform grid of DFT lines (every frequency a whole multiple of the line
    spacing Δf) it may be a Welch H1 with a Hann window — the default of
    most estimators — whose every line is the true FRF averaged over its
    neighbours (weights 1/6, 2/3, 1/6 at −Δf, 0, +Δf;
    :meth:`~drivefreq.EstimatorStencil.hann_h1`), or an exact (periodic,
    boxcar) one. :func:`compare` fits both readings and keeps the one with
    the lower criterion, since the data, not a guess, can tell them apart at
    a resonance. FRFs whose chain states the estimator or the window keep
    their own stencil. None when no FRF is such an FRF.
    """
    out: list[EstimatorStencil | None] = []
    unstated = False
    for f in frfs:
        own = None if f.chain is None else f.chain.stencil()
        if (f.chain is None or (f.chain.estimator is None and f.chain.window is None)) and len(f) >= 3:
            step = float(np.median(np.diff(f.f_hz)))  # the spacing, from the span (files round f_hz)
            spacing = float(f.f_hz[-1] - f.f_hz[0]) / max(round(float(f.f_hz[-1] - f.f_hz[0]) / step), 1)
            k = f.f_hz / spacing
            if spacing > 0 and np.all(np.abs(k - np.round(k)) < 0.01):
                out.append(EstimatorStencil.hann_h1(spacing))
                unstated = True
                continue
        out.append(own)  # in a list, None is no smoothing
    return out if unstated else None


def _held(fixed: Mapping[str, float] | None) -> dict[str, float] | None:
    """The held values, each finite and in the physical range (:func:`drivefreq._validate.si_value`)."""
    if fixed is None:
        return None
    return {name: v.si_value(f"fixed[{name}]", value) for name, value in dict(fixed).items()}


def prepare_frfs(frfs: Sequence[FRF]) -> tuple[list[FRF], list[str]]:
    """The FRFs as the fit takes them, and notes on what was done.

    Each FRF's nonzero values, uncertainties and frequencies must have
    magnitudes within ``[1/MAX_FIT_MAGNITUDE, MAX_FIT_MAGNITUDE]`` (so that
    their squares and ratios stay finite in double precision); an FRF of
    more than :data:`MAX_FIT_LINES` lines is averaged into :data:`FIT_BANDS`
    log-spaced bands (:func:`drivefreq.measure.averaging.band_average`,
    each band with its standard uncertainty): the comparison's time grows
    with the lines fitted (docs/limits.md), a few thousand lines resolve any
    model with a handful of parameters.

    Raises
    ------
    DataError
        A value out of that range, naming the FRF (its source) and the line.
    """
    out, notes = [], []
    for frf in frfs:
        if not isinstance(frf, FRF):
            out.append(frf)  # the fit names what it cannot take
            continue
        name = frf.metadata.get("source", "an FRF")
        for what, x in (("|h|", np.abs(frf.h)), ("std", frf.std), ("f_hz", frf.f_hz)):
            if x is None:
                continue
            bad = (x != 0) & ((x < 1.0 / MAX_FIT_MAGNITUDE) | (x > MAX_FIT_MAGNITUDE))
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise DataError(
                    f"{name}: {what}={float(x[i])!r} at line {i + 1} (f_hz={float(frf.f_hz[i]):g}) is "
                    f"outside the range the fit takes: nonzero values within "
                    f"[{1 / MAX_FIT_MAGNITUDE:g}, {MAX_FIT_MAGNITUDE:g}] in SI units"
                )
        if frf.metadata.get("nonlinear_distortion"):
            notes.append(f"{name}: nonlinear distortion {frf.metadata['nonlinear_distortion']}")
        if len(frf) > MAX_FIT_LINES and frf.uncertainty() is not None:
            reduced = band_average(frf, n_bands=FIT_BANDS)
            notes.append(
                f"{name}: {len(frf)} lines averaged into {len(reduced)} log-spaced bands before the fit "
                f"(inverse-variance means with their standard uncertainty; above {MAX_FIT_LINES} lines, "
                "docs/limits.md)"
            )
            frf = reduced
        out.append(frf)
    return out, notes


#: Parameters that fix the unidentifiable scale of a current-input fit (a user's one wins over the axis's Kt).
_SCALE_NAMES = ("torque_constant", "inertia_motor", "inertia_load", "stiffness")


def with_current_limit(frfs: Sequence[FRF], current_limit_a: float) -> list[FRF]:
    """The FRFs with ``current_limit_a`` in their measurement chain (those from the current input that lack it).

    Raises
    ------
    ParameterError
        The limit is not finite and > 0, or an FRF states another one.
    """
    limit = v.positive("current_limit_a", current_limit_a, unit="A")
    out = []
    for i, f in enumerate(frfs):
        own = None if f.chain is None else f.chain.current_limit_a
        if own is not None:
            if abs(own - limit) > 1e-9 * limit:
                src = f.metadata.get("source", f"FRF {i}")
                raise ParameterError(
                    f"{src} states a current limit of {own:g} A in its metadata, not the {limit:g} A given",
                    parameter="current_limit_a",
                )
            out.append(f)
        elif f.input == "current":
            chain = (
                MeasurementChain(current_limit_a=limit) if f.chain is None else f.chain.replace(current_limit_a=limit)
            )
            out.append(f.replace(chain=chain))
        else:
            out.append(f)
    return out


def compare_model(frfs: Sequence[FRF], model: Any, *, refine: bool = True, workers: int | None = None) -> Comparison:
    """:func:`compare` of a model object under test (the axis's, or a model with effects) with *frfs*.

    Its structure is fitted and its effects are the ladder's first steps.
    From a current input only ratios of the parameters are identifiable; the
    model knows its torque constant (and gear ratio), so the fit holds them
    at the model's values and the fitted inertias, dampings and stiffness
    are absolute and comparable with the model's. *workers* as for :func:`compare`.
    """
    base = getattr(model, "model", model)
    effects = [format_effect(e) for e in getattr(model, "effects", ())]
    known = {name: float(getattr(base, name)) for name in ("torque_constant", "gear_ratio") if hasattr(base, name)}
    return Comparison(
        ladder=ladder(
            list(frfs),
            base.structure,
            add=effects,
            greedy=refine,
            fixed=known,
            fixed_reasons=dict.fromkeys(known, "from the model under test"),
            workers=workers,
        )
    )


def read_frf_files(
    paths: Sequence[str | Path],
    *,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    record: int | None = None,
    n_averages: int | None = None,
) -> list[FRF]:
    """Read FRF files (a DataError names the file and line); ``source`` defaults to the file name.

    Each file is FRF CSV, magnitude/phase CSV or UFF58 (:func:`drivefreq.measure.read_frf`, by
    suffix and first line); *input_quantity*, *output_quantity* and *record* are passed to it for
    every file (a magnitude/phase CSV needs the two quantities, a UFF file of several FRFs the record).
    *n_averages* is the number of averages behind the coherence of files that do not say it (a
    drive tool's magnitude/phase CSV), from which the comparison derives the uncertainty
    (:meth:`drivefreq.FRF.uncertainty`).

    Raises
    ------
    ParameterError
        *n_averages* not an integer >= 1, or given for a file without a coherence or contradicting
        the number of averages the file states; what :func:`drivefreq.measure.read_frf` refuses.
    """
    if n_averages is not None:
        n_averages = v.positive_int("n_averages", n_averages)
    frfs = []
    for path in paths:
        frf = read_frf(path, input_quantity=input_quantity, output_quantity=output_quantity, record=record)
        if n_averages is not None and frf.n_averages != n_averages:
            if frf.coherence is None or frf.n_averages is not None:
                said = "has no coherence" if frf.coherence is None else f"states n_averages {frf.n_averages}"
                raise ParameterError(
                    f"n_averages={n_averages} is for files with a coherence and no number of averages; {path} {said}",
                    parameter="n_averages",
                )
            frf = frf.replace(n_averages=n_averages)
        if "source" not in frf.metadata:
            frf = frf.replace(metadata={**frf.metadata, "source": str(path)})
        frfs.append(frf)
    return frfs


def compare_files(
    paths: Sequence[str | Path],
    *,
    model: str | None = None,
    add: Sequence[Any] = (),
    fixed: Mapping[str, float] | None = None,
    refine: bool = True,
    axis: Axis | None = None,
    current_limit_a: float | None = None,
    out: str | Path | None = None,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    record: int | None = None,
    n_averages: int | None = None,
) -> Comparison:
    """:func:`compare` of the FRF files *paths*; with *out*, the HTML report written there too.

    *out* is checked before the fit and is never one of the input files; the files are read by
    :func:`read_frf_files` (with *input_quantity*, *output_quantity*, *record* and *n_averages*).
    """
    check_outputs({"out": out}, inputs=paths)
    frfs = read_frf_files(
        paths, input_quantity=input_quantity, output_quantity=output_quantity, record=record, n_averages=n_averages
    )
    result = compare(frfs, model, add=list(add), refine=refine, fixed=fixed, axis=axis, current_limit_a=current_limit_a)
    if out is not None:
        from ..report import write_compare_report

        write_compare_report(result, out, input_files=list(paths))
    return result
