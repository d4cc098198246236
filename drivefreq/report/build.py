"""Assemble a whole report from result objects: :func:`build_report`, :func:`write_report`.

Every argument is a result object the library computed (models, FRFs,
comparison results, describing functions, structural models); each present
group becomes its section, in the order of
:data:`~drivefreq.report.content.SECTION_IDS`. A section whose inputs are
absent is left out, and the summary lists it under "not in this report"
with the reason given in *omitted*.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Mode
from .content import InputFile, Provenance, Report, Section
from .html import render_html, write_html
from .sections import bode_section, measurement_label, parameters_section, summary_section

__all__ = ["build_report", "write_report"]


def _metadata(measurements: Sequence[FRF]) -> tuple[tuple[str, str], ...]:
    out = []
    for i, frf in enumerate(measurements):
        label = measurement_label(frf, i)
        for key, value in frf.metadata.items():
            out.append((f"{label}: {key}", value))
    return tuple(out)


def build_report(axis: Any, *, model: Any = None, measurements: Sequence[FRF] = (),
                 mode_sets: Sequence[tuple[str, Sequence[Mode]]] = (),
                 sway_yaw: Any = None, four_dof: Any = None,
                 omitted: Sequence[tuple[str, str]] = (),
                 input_files: Sequence[str | Path] = (), command: str = "", seed: int | None = None,
                 notes: Sequence[str] = (), title: str | None = None) -> Report:
    """A :class:`Report` of *axis* (and its model) against *measurements*.

    Parameters
    ----------
    axis : Axis
        The axis the report is about.
    model : LinearModel or WithEffects, optional
        The model compared; default ``axis.model``.
    measurements : sequence of FRF
        Measured (or simulated-measurement) FRFs; empty for a model-only report.
    mode_sets : sequence of (label, modes)
        Modes for the summary table (default: the model's, plus the four-DOF
        model's when given).
    sway_yaw, four_dof : models, optional
        The forearm sway/yaw sub-system and the four-DOF model; both given →
        section 6 (structural modes).
    omitted : sequence of (section, reason)
        Sections left out and why (listed in the summary).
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
    """
    model = axis.model if model is None else model
    measurements = tuple(measurements)
    for i, m in enumerate(measurements):
        if not isinstance(m, FRF):
            raise ParameterError(f"measurements[{i}] must be an FRF, got {type(m).__name__}")
    if (sway_yaw is None) != (four_dof is None):
        raise ParameterError("sway_yaw and four_dof go together: give both for the structural section, or neither")
    provenance = Provenance(version=__version__, command=command, seed=seed,
                            inputs=tuple(InputFile.from_path(p) for p in input_files),
                            metadata=_metadata(measurements), notes=tuple(notes))
    if not mode_sets:
        mode_sets = [(getattr(model, "structure", "model"), tuple(model.modes()))]
        if four_dof is not None:
            mode_sets.append((four_dof.structure, tuple(four_dof.modes())))
    omitted = list(omitted)
    sections: list[Section] = []
    sections.append(bode_section([(f"model ({getattr(model, 'structure', 'model')})", model)], measurements))
    if four_dof is not None:
        from .section_structural import structural_section

        sections.append(structural_section(sway_yaw, four_dof))
    sections.append(parameters_section(model, provenance))
    summary = summary_section(axis, model, mode_sets=mode_sets, omitted=omitted)
    return Report(title=title or f"drivefreq report — axis {axis.name}",
                  subtitle=axis.description, sections=(summary, *sections), provenance=provenance)


def write_report(path: str | Path, axis: Any, *, model: Any = None, measurements: Sequence[FRF] = (),
                 mode_sets: Sequence[tuple[str, Sequence[Mode]]] = (),
                 sway_yaw: Any = None, four_dof: Any = None,
                 omitted: Sequence[tuple[str, str]] = (),
                 input_files: Sequence[str | Path] = (), command: str = "", seed: int | None = None,
                 notes: Sequence[str] = (), title: str | None = None) -> Path:
    """Build the report (:func:`build_report`, same arguments) and write it atomically to *path*.

    *path* must not be one of *input_files* (an input is never overwritten).
    Returns the path written.
    """
    report = build_report(axis, model=model, measurements=measurements, mode_sets=mode_sets,
                          sway_yaw=sway_yaw, four_dof=four_dof, omitted=omitted, input_files=input_files,
                          command=command, seed=seed, notes=notes, title=title)
    return write_html(path, render_html(report), inputs=input_files)
