"""Assemble a whole report from result objects: :func:`build_report`, :func:`write_report`.

Every argument is a result object the library computed — models, FRFs, the
comparison's model ladder, a describing-function map, structural models —
and each present group becomes its section, in the order of
:data:`~drivefreq.report.content.SECTION_IDS`:

1. summary (always), 2. Bode plots (always), 3. where the model fails and
4. what is missing (with ``ladder``), 5. describing functions (with
``describing``), 6. structural modes (with ``sway_yaw`` and ``four_dof``),
the loop design (a prebuilt ``design`` section, :func:`~drivefreq.report.section_design.design_section`),
7. parameters and provenance (always).

With a comparison, sections 2, 3, 4 and 7 show the same model the
comparison ends at (:func:`~drivefreq.report.section_analysis.final_rung`),
in the same colour (:mod:`drivefreq.report.palette`).

A section whose inputs are absent is left out; the summary lists the
sections of *omitted* with their reasons.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode
from .content import InputFile, Provenance, Report, Section
from .format import measurement_label
from .html import render_html, write_html
from .sections import bode_section, parameters_section, summary_section

__all__ = ["build_report", "write_report", "write_compare_report"]


def _metadata(measurements: Sequence[FRF]) -> tuple[tuple[str, str], ...]:
    out = []
    for i, frf in enumerate(measurements):
        label = measurement_label(frf, i)
        for key, value in frf.entries().items():
            out.append((f"{label}: {key}", value))
    return tuple(out)


def build_report(
    axis: Any,
    *,
    model: Any = None,
    measurements: Sequence[FRF] = (),
    ladder: Any = None,
    bands: Sequence[Any] | None = None,
    failing_lines: Mapping[int, Sequence[tuple[float, float]]] | None = None,
    describing: Any = None,
    nonlinear_drive: Any = None,
    nonlinear_description: str = "",
    sway_yaw: Any = None,
    four_dof: Any = None,
    mode_sets: Sequence[tuple[str, Sequence[Mode]]] = (),
    omitted: Sequence[tuple[str, str]] = (),
    prebuilt: Sequence[Section] = (),
    more: Callable[[], tuple[Sequence[Section], Sequence[tuple[str, str]]]] | None = None,
    input_files: Sequence[str | Path] = (),
    command: str = "",
    seed: int | None = None,
    notes: Sequence[str] = (),
    title: str | None = None,
) -> Report:
    """A :class:`Report` from result objects.

    Parameters
    ----------
    axis : Axis or None
        The axis the report is about; None for a comparison of measured FRFs
        without an axis (then *model* is the fitted model under test), or for
        measurements alone (no *model* either).
    model : LinearModel or WithEffects, optional
        The model under test; default ``axis.model``.
    measurements : sequence of FRF
        Measured (or simulated-measurement) FRFs; empty for a model-only report.
    ladder : Ladder, optional
        The comparison (:func:`drivefreq.analysis.ladder` or
        ``drivefreq.jobs.compare(...).ladder``) of the model with *measurements*; gives
        sections 3 and 4, the verdict and the fitted parameters.
    bands : sequence of FailingBand, optional
        Failing bands of the ladder's first step (default:
        :attr:`Ladder.first_bands <drivefreq.analysis.Ladder.first_bands>`).
    failing_lines : mapping, optional
        Per measured FRF (its index in *measurements*), the frequency spans of
        the lines where the first step fails on that FRF alone (the job
        computes them, :func:`drivefreq.analysis.stats.flagged_ranges`);
        section 3 draws them as bars.
    describing : DescribingFunctionMap, optional
        ``G(jω; a)`` → section 5, with *nonlinear_drive* for its elements.
    sway_yaw, four_dof : models, optional
        Both given → section 6 (structural modes).
    mode_sets : sequence of (label, modes)
        Modes for the summary table (default: the model's, plus the four-DOF
        model's when given).
    omitted : sequence of (section, reason)
        Sections left out and why (listed in the summary).
    prebuilt : sequence of Section
        Sections ``missing`` (with *ladder*), ``describing`` or
        ``structural`` already built (e.g. in another process), used as they
        are instead of building them from *ladder* / *describing* /
        *four_dof*; and the ``design`` section (the loop design of a job),
        placed before the parameters.
    more : callable, optional
        Called once, after sections 2–3 are drawn: ``more() -> (sections,
        omitted)``, further prebuilt sections and omissions — so that a job
        can collect what another process built meanwhile.
    input_files : sequence of paths
        Files the report was made from; hashed (sha256) into the provenance.
    command : str
        The command line, for the provenance.
    seed : int, optional
        Seed of a simulated measurement.
    notes : sequence of str
        Extra provenance notes.
    title : str, optional
        Default ``drivefreq report — axis <name>``.

    Raises
    ------
    ParameterError
        If a measurement is not an FRF, only one of *sway_yaw*/*four_dof* is
        given, a ladder comes without measurements, a prebuilt section is
        not one of those named, or a prebuilt ``missing`` section without a
        ladder.
    """
    if axis is None and model is None and not measurements:
        raise ParameterError("build_report needs an axis, a model or measurements")
    if model is None and axis is not None:
        model = axis.model
    measurements = tuple(measurements)
    for i, m in enumerate(measurements):
        if not isinstance(m, FRF):
            raise ParameterError(f"measurements[{i}] must be an FRF, got {type(m).__name__}")
    if (sway_yaw is None) != (four_dof is None):
        raise ParameterError("sway_yaw and four_dof go together: give both for the structural section, or neither")
    if ladder is not None and not measurements:
        raise ParameterError("a ladder (comparison) needs the measurements it was fitted to")
    provenance = Provenance(
        version=__version__,
        command=command,
        seed=seed,
        inputs=tuple(InputFile.from_path(p) for p in input_files),
        metadata=_metadata(measurements),
        notes=tuple(notes),
    )
    if not mode_sets and model is not None:
        mode_sets = [(getattr(model, "structure", "model"), tuple(model.modes()))]
        if four_dof is not None and getattr(model, "structure", "") != four_dof.structure:
            mode_sets.append((four_dof.structure, tuple(four_dof.modes())))
    sections: list[Section] = []
    fitted = []
    verdict = None
    final = None
    if ladder is not None:
        from .section_analysis import final_rung

        final = final_rung(ladder)
        fitted.append(
            (
                f"fitted {final[1].structure}" + (" (suggested)" if final[0] != final[1].structure else ""),
                final[1],
                final[2],
            )
        )
    label = f"{'fitted ' if axis is None else 'model '}({getattr(model, 'structure', 'model')})"
    sections.append(bode_section([(label, model)] if model is not None else [], measurements, fitted=fitted))
    if ladder is not None and final is not None:
        from .section_analysis import errors_section
        from .section_analysis import verdict as make_verdict

        first = ladder.steps[0].fit
        if bands is None:
            bands = ladder.first_bands
        sections.append(errors_section(first, bands, final=(final[1], final[2]), failing=failing_lines))
        verdict = make_verdict(ladder)
    extra, late_omitted = more() if more is not None else ((), ())
    omitted = [*omitted, *late_omitted]
    pre = {s.id: s for s in (*prebuilt, *extra)}
    unknown = sorted(set(pre) - {"missing", "describing", "structural", "design"})
    if unknown:
        raise ParameterError(
            f"prebuilt sections must be 'missing', 'describing', 'structural' or 'design', got {', '.join(unknown)}"
        )
    if "missing" in pre and ladder is None:
        raise ParameterError("a prebuilt 'missing' section needs the ladder it shows")
    if ladder is not None:
        from .section_analysis import missing_section

        sections.append(pre["missing"] if "missing" in pre else missing_section(ladder, measurements))
    if "describing" in pre:
        sections.append(pre["describing"])
    elif describing is not None:
        from .section_describing import describing_section

        sections.append(describing_section(describing, nonlinear_drive, description=nonlinear_description))
    if "structural" in pre:
        sections.append(pre["structural"])
    elif four_dof is not None:
        from .section_structural import structural_section

        sections.append(structural_section(sway_yaw, four_dof))
    if "design" in pre:
        sections.append(pre["design"])
    sections.append(
        parameters_section(
            model,
            provenance,
            fit=None if final is None else final[1],
            fit_label="" if final is None else final[0],
            measurements=measurements,
        )
    )
    summary = summary_section(
        axis, model, mode_sets=mode_sets, verdict=verdict, measurements=measurements, omitted=list(omitted)
    )
    if axis is None and model is None:
        default_title, subtitle = "drivefreq report — measured FRFs", ""
    elif axis is None:
        default_title, subtitle = f"drivefreq report — {getattr(model, 'structure', 'model')} model", ""
    else:
        default_title, subtitle = f"drivefreq report — axis {axis.name}", axis.description
    return Report(title=title or default_title, subtitle=subtitle, sections=(summary, *sections), provenance=provenance)


def write_report(
    path: str | Path,
    axis: Any,
    *,
    model: Any = None,
    measurements: Sequence[FRF] = (),
    ladder: Any = None,
    bands: Sequence[Any] | None = None,
    failing_lines: Mapping[int, Sequence[tuple[float, float]]] | None = None,
    describing: Any = None,
    nonlinear_drive: Any = None,
    nonlinear_description: str = "",
    sway_yaw: Any = None,
    four_dof: Any = None,
    mode_sets: Sequence[tuple[str, Sequence[Mode]]] = (),
    omitted: Sequence[tuple[str, str]] = (),
    prebuilt: Sequence[Section] = (),
    input_files: Sequence[str | Path] = (),
    command: str = "",
    seed: int | None = None,
    notes: Sequence[str] = (),
    title: str | None = None,
) -> Path:
    """Build the report (:func:`build_report`, same arguments) and write it atomically to *path*.

    *path* must not be one of *input_files* (an input is never overwritten).
    Returns the path written.
    """
    report = build_report(
        axis,
        model=model,
        measurements=measurements,
        ladder=ladder,
        bands=bands,
        failing_lines=failing_lines,
        describing=describing,
        nonlinear_drive=nonlinear_drive,
        nonlinear_description=nonlinear_description,
        sway_yaw=sway_yaw,
        four_dof=four_dof,
        mode_sets=mode_sets,
        omitted=omitted,
        prebuilt=prebuilt,
        input_files=input_files,
        command=command,
        seed=seed,
        notes=notes,
        title=title,
    )
    return write_html(path, render_html(report), inputs=input_files)


def _frf_files(frfs: Sequence[FRF]) -> list[str]:
    """Names of existing files the FRFs say they came from (metadata ``source`` or ``file``)."""
    out: list[str] = []
    for frf in frfs:
        for key in ("file", "source"):
            name = frf.metadata.get(key)
            if name and Path(name).is_file() and name not in out:
                out.append(name)
                break
    return out


def write_compare_report(
    comparison: Any,
    path: str | Path,
    *,
    axis: Any = None,
    command: str = "",
    input_files: Sequence[str | Path] | None = None,
    failing_lines: Mapping[int, Sequence[tuple[float, float]]] | None = None,
    prebuilt: Sequence[Section] = (),
) -> Path:
    """The report of ``drivefreq compare ... --out``: a comparison written atomically to *path*.

    Parameters
    ----------
    comparison : Comparison
        From :func:`drivefreq.jobs.compare` (its ``ladder`` and the
        measured FRFs of its fits).
    path : str or Path
        The HTML file; never one of the input files.
    axis : Axis, optional
        The axis, if known; without it the summary describes the fitted model
        under test (the ladder's first step).
    command : str
        The command line, for the provenance.
    input_files : sequence of paths, optional
        The FRF files; default: the FRFs' metadata ``file``/``source`` where
        that names an existing file.
    failing_lines, prebuilt
        As for :func:`build_report` (e.g. the ``design`` section of ``drivefreq loop``).
    """
    ladder = comparison.ladder
    first = ladder.steps[0].fit
    frfs = tuple(first.frfs)
    files = _frf_files(frfs) if input_files is None else list(input_files)
    title = f"drivefreq comparison — {first.structure} model vs {len(frfs)} measured FRF(s)"
    return write_report(
        path,
        axis,
        model=first.model if axis is None else axis.model,
        measurements=frfs,
        ladder=ladder,
        failing_lines=failing_lines,
        prebuilt=prebuilt,
        input_files=files,
        command=command,
        title=title,
    )
