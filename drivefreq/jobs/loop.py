"""The job behind ``drivefreq loop``: the plant, the controller of the options, the design, the report.

:func:`loop_job` closes the velocity loop (:func:`.loop_design.loop_design`)
around an axis's model, the model a comparison of FRF files ends at, or one
measured FRF, and writes the report with the loop-design section
(:func:`design_section`) with ``--out``. :func:`failing_lines` gives the
report's section 3 each FRF's failing lines (here and in the main job).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import quantities
from .._files import check_output_path
from ..errors import ParameterError
from ..frf import FRF
from ._json import strict_json
from ._progress import ProgressFactory
from ._progress import bar as _bar
from ._progress import whole as _whole
from .loop_design import (
    DEFAULT_DELAY_S,
    DEFAULT_PHASE_MARGIN_DEG,
    LoopDesign,
    controller_from_options,
    filters_from_options,
    loop_design,
)
from .next_steps import next_steps

__all__ = ["LoopJob", "loop_job", "design_section", "failing_lines"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopJob:
    """What ``drivefreq loop`` made: the design, the next steps (after a comparison) and the report written."""

    design: LoopDesign
    next_steps: tuple[str, ...] = ()
    path: Path | None = None

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq loop --json``: the design's, the next steps and the report."""
        return {
            **self.design.as_dict(),
            "next_steps": list(self.next_steps),
            "report": None if self.path is None else str(self.path),
        }

    def json(self) -> str:
        return strict_json(self.as_dict())

    def lines(self) -> list[str]:
        out = self.design.lines()
        if self.next_steps:
            out.append("next steps:")
            out += [f"  - {s}" for s in self.next_steps]
        if self.path is not None:
            out.append(f"report: {self.path}")
        return out


def _measured_plant(frfs: Sequence[FRF]) -> FRF:
    if len(frfs) != 1:
        raise ParameterError(
            f"measured=True analyses the loop on one measured FRF; {len(frfs)} files were given", parameter="measured"
        )
    frf = frfs[0]
    where = quantities.location(frf.output)
    if quantities.unit(frf.output) != "rad/s" and where is not None:
        frf = frf.to_output(f"{where}-velocity")
    positive = frf.f_hz[frf.f_hz > 0]
    return frf.between(float(positive[0]), float(frf.f_hz[-1])) if positive.size < frf.f_hz.size else frf


def failing_lines(fit: Any) -> dict[int, tuple[tuple[float, float], ...]]:
    """Per measured FRF of *fit* (its index), the spans (Hz) of the lines where the fit fails on that FRF alone.

    The windowed test of the failing bands
    (:func:`drivefreq.analysis.stats.flagged_ranges`, its defaults, as the
    comparison uses them) on each FRF's normalized errors; the report's
    section 3 draws them under the bands, which merge them over levels.
    """

    return {
        le.index: tuple((float(le.f_hz[i0]), float(le.f_hz[i1])) for i0, i1 in le.flagged())
        for le in fit.statistics.lines
    }


def design_section(designs: Sequence[tuple[str, LoopDesign]], steps: Sequence[str] = ()) -> Any:
    """The report's loop-design section of *designs* (``(loop label, LoopDesign)``), with the next steps.

    Every design's loop is drawn; the notch shown is the one that raises its
    loop's gain margin most (the load loop's, in the main job); the gains
    are the first design's.
    """
    from ..report.section_design import design_section as build

    with_notch = [(d, d.notch) for _, d in designs if d.notch is not None]
    chosen = (
        max(with_notch, key=lambda dn: dn[1].after.gain_margin_db - dn[1].before.gain_margin_db) if with_notch else None
    )
    # the notch's "before" is the chosen design's loop (the same analysis, made again by suggest_notch): the
    # section draws each loop once, under the design's label
    notch = None if chosen is None else dataclasses.replace(chosen[1], before=chosen[0].loop)
    return build(
        [(label, d.loop) for label, d in designs],
        notch=notch,
        gains=designs[0][1].gains,
        next_steps=list(steps),
        plant=designs[0][1].plant,
    )


def loop_job(
    frf_files: Sequence[str | Path] = (),
    *,
    axis: Any = None,
    model: Any = None,
    add: Sequence[str] = (),
    refine: bool = False,
    measured: bool = False,
    output: str = "motor-velocity",
    kp: float | None = None,
    ti_s: float | None = None,
    notch: Sequence[str] = (),
    current_loop_hz: float | None = None,
    delay_s: float | None = DEFAULT_DELAY_S,
    phase_margin_deg: float = DEFAULT_PHASE_MARGIN_DEG,
    crossover_hz: float | None = None,
    out: str | Path | None = None,
    command: str = "",
    axes_file: str | Path | None = None,
    progress: ProgressFactory | None = None,
) -> LoopJob:
    """What ``drivefreq loop`` does: the plant, the controller of the options, the design, the report.

    The plant is *axis*'s model of structure *model* (:func:`.axis_model`);
    or, with *frf_files*, the model the comparison of those files ends at
    (:func:`.compare` with *model*, *add*, *refine*; the ladder's last rung,
    :func:`drivefreq.report.section_analysis.final_rung`); or, with
    *measured*, the one measured FRF itself (an angle or acceleration FRF is
    converted to the velocity at the same place). The controller options are
    those of :func:`controller_from_options`, the design's of
    :func:`loop_design`. *out* (checked before any computation, never an
    input file) gets the report with the loop-design section.

    Raises
    ------
    ParameterError
        Both or neither of *axis* and *frf_files*; *measured* with a model
        option or more than one file; bad options.
    """
    files = [Path(p) for p in frf_files]
    if (axis is None) == (not files):
        raise ParameterError(
            "give FRF files or axis=… (one of them): the loop is closed around the axis's model, "
            "the model a comparison of the files ends at, or a measured FRF",
            parameter="axis",
        )
    if measured and (not files or model is not None or add or refine):
        raise ParameterError(
            "measured=True analyses one FRF file as it is: it takes no axis=…, model=…, add=… or refine",
            parameter="measured",
        )
    inputs = [*files, *([axes_file] if axes_file is not None else [])]
    path = None if out is None else check_output_path(out, inputs=inputs)
    controller = controller_from_options(
        kp=kp, ti_s=ti_s, notch=notch, current_loop_hz=current_loop_hz, delay_s=delay_s
    )
    filters = filters_from_options(notch=notch, current_loop_hz=current_loop_hz, delay_s=delay_s)
    comparison, final, frfs = None, None, []
    if files:
        from .comparison import compare, read_frf_files

        frfs = read_frf_files(files)
    if measured:
        plant: Any = _measured_plant(frfs)
        label = f"measured FRF {files[0]} ({plant.input} → {plant.output}, {len(plant)} lines)"
        output = plant.output
    elif files:
        from ..report.section_analysis import final_rung

        with _whole(progress, "fitting and diagnosing"):
            comparison = compare(frfs, model or "two-inertia", add=list(add), refine=refine)
        desc, fit, _ = final_rung(comparison.ladder)
        final = (desc, fit)
        plant, label = fit.model, f"the fitted {desc} model of {len(frfs)} FRF file(s)"
    else:
        from .axes import axis_model

        plant = axis_model(axis, model)
        label = f"axis {axis.name}, {plant.structure} model (preset)"
    with _bar(progress, "loop design") as cb:
        design = loop_design(
            plant,
            output=output,
            controller=controller,
            filters=filters,
            phase_margin_deg=phase_margin_deg,
            crossover_hz=crossover_hz,
            label=label,
            progress=cb,
        )
    steps = (
        tuple(next_steps(comparison.ladder, final, [(f"{output.split('-')[0]} loop", design)]))
        if comparison is not None and final is not None
        else ()
    )
    if path is not None:
        with _whole(progress, "writing the report"):
            path = _write(path, design, steps, comparison, axis, plant, frfs if measured else [], files, command)
    return LoopJob(design=design, next_steps=steps, path=path)


def _write(
    path: Path,
    design: LoopDesign,
    steps: Sequence[str],
    comparison: Any,
    axis: Any,
    plant: Any,
    measured: Sequence[FRF],
    files: Sequence[Path],
    command: str,
) -> Path:
    from .. import report

    section = design_section([(f"{design.loop.output.split('-')[0]} loop", design)], steps)
    if comparison is not None:
        return report.write_compare_report(
            comparison,
            path,
            command=command,
            input_files=list(files),
            failing_lines=failing_lines(comparison.ladder.steps[0].fit),
            prebuilt=[section],
        )
    if measured:
        rep = report.build_report(
            None,
            measurements=list(measured),
            prebuilt=[section],
            input_files=files,
            command=command,
            title="drivefreq loop design — measured FRF",
        )
    else:
        rep = report.build_report(
            axis, model=plant, prebuilt=[section], command=command, title=f"drivefreq loop design — axis {axis.name}"
        )
    return report.write_html(path, report.render_html(rep), inputs=files)
