"""The main job behind ``drivefreq bode``: compute everything, build the report, write it.

:func:`bode_to_file` is the command: the model under test
(:func:`bode_model`), the measured FRF files, :func:`bode_report`, the HTML
written atomically. :func:`bode_report` runs the stages in order, timing
each with a :class:`StageTimer` (``drivefreq bode --verbose`` prints the
times):

1. *model* — the model under test (the axis's, or the one given);
2. *simulated test* — without ``--data``: the embedded default measurement,
   a random-excitation test of the axis's **nonlinear** drive (hardening
   spring, Coulomb friction, current limiter; :mod:`drivefreq.nonlinear`)
   on the simulated test rig (:mod:`drivefreq.measure`) at two levels, H1
   estimates of motor velocity and load angle with coherence and
   uncertainty (:data:`.defaults.DEFAULT_TEST`);
3. *comparison* — fit, failing bands, ranked suggestions and the greedy
   model ladder (``refine=False``: one step; :func:`.compare_model`);
4. *loop design* — the velocity loop closed around the model the
   comparison ends at (:func:`.bode_parts.loop_section`): the motor loop with PI gains
   for the default phase margin, the load loop with the same controller, the
   suggested notch and the next steps drawn from the diagnosis;
5. *describing functions* — ``G(jω; a)`` of the velocity servo by sine-dwell
   simulation, with distortion (:data:`.defaults.DEFAULT_DESCRIBING`);
6. *structural models* — the sway/yaw and four-DOF models of the axis;
7. *sections* — figures and tables (:func:`~drivefreq.report.build_report`).

The report package (matplotlib, jinja2) is imported when a report is built,
not when this module is.

A stage whose library is missing from this installation, or that does not
apply to the axis (no nonlinear or structural preset), is left out and the
report's summary says so and why.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from .. import _validate as v
from .._files import check_outputs
from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models import Axis, WithEffects
from ..models.effects import Effect
from ._progress import ProgressFactory
from ._progress import bar as _bar
from ._progress import whole as _whole
from ._worker import _Done, _Worker, second_process_pays
from .axes import Structure, axis_model, linear_effects, structural_models
from .bode_parts import design_part, missing_part, plant_text, side_sections
from .comparison import compare_model, read_frf_files
from .defaults import default_measurement
from .loop import failing_lines
from .next_steps import next_steps

if TYPE_CHECKING:
    from ..report import Report

__all__ = ["StageTime", "StageTimer", "BodeJob", "bode_report", "bode_model", "bode_to_file", "default_report_name"]


@dataclass(frozen=True, kw_only=True)
class StageTime:
    """Wall-clock time of one stage, in seconds."""

    name: str
    seconds: float


class StageTimer:
    """Times named stages: ``with timer.stage("model"): ...``.

    *on_stage*, if given, is called with each :class:`StageTime` as the stage
    ends (the CLI prints them with ``--verbose``).
    """

    def __init__(self, on_stage: Callable[[StageTime], None] | None = None) -> None:
        self._times: list[StageTime] = []
        self._on_stage = on_stage

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.record(name, time.perf_counter() - t0)

    def record(self, name: str, seconds: float) -> None:
        """Add a stage timed elsewhere."""
        st = StageTime(name=name, seconds=float(seconds))
        self._times.append(st)
        if self._on_stage is not None:
            self._on_stage(st)

    @property
    def times(self) -> tuple[StageTime, ...]:
        return tuple(self._times)

    @property
    def total_s(self) -> float:
        return sum(t.seconds for t in self._times)


@dataclass(frozen=True, kw_only=True, eq=False)
class BodeJob:
    """What :func:`bode_report` made.

    Attributes
    ----------
    report : Report
        The report (:class:`drivefreq.report.Report`).
    failures : tuple of str
        Computations that failed (the report is complete apart from the
        sections they feed, and says so); empty when everything worked.
    path : Path or None
        Where :func:`bode_to_file` wrote it.
    """

    report: Report
    failures: tuple[str, ...] = ()
    path: Path | None = None


def bode_report(
    axis: Axis,
    *,
    model: Any = None,
    data: Sequence[FRF] = (),
    data_files: Sequence[str | Path] = (),
    seed: int = 0,
    command: str = "",
    timer: StageTimer | None = None,
    progress: ProgressFactory | None = None,
    refine: bool = True,
    parallel: bool | Literal["auto"] = False,
) -> BodeJob:
    """The report of ``drivefreq bode`` (module docstring).

    A computation that fails (a fit that does not converge) does not stop
    the job: its sections are left out, the summary says why, and the
    failure is returned in :attr:`BodeJob.failures`.

    Parameters
    ----------
    axis : Axis
        The axis.
    model : LinearModel or WithEffects, optional
        The model under test (:func:`bode_model`); default ``axis.model``.
        Its structure is fitted to the measurement and its effects are added
        as the ladder's first steps (:func:`.compare_model`).
    data : sequence of FRF
        The user's measured FRFs (``--data``). Empty: the default measurement.
    data_files : sequence of paths
        The files *data* was read from (hashed into the provenance).
    seed : int
        Seed of the default measurement (integer >= 0).
    command : str
        The command line (provenance).
    timer : StageTimer, optional
        Receives the time of each stage.
    progress : callable, optional
        ``progress(label)`` → context manager yielding a ``(done, total)``
        callback, for the long stages.
    refine : bool
        Let the model ladder add the top suggestion until the model is within
        noise or nothing earns its place (the default; :func:`.compare`).
        ``False``: fit, diagnose and show the ranked suggestions, the top one
        as the next rung of the ladder.
    parallel : bool or "auto"
        Run the independent parts in a second process: sections 5 and 6
        (:func:`.bode_parts.side_sections`) while this one simulates the
        test and compares, and the loop design
        (:func:`.bode_parts.design_part`) and section 4
        (:func:`.bode_parts.missing_part`) while this one draws sections
        2-3; the report is the same either way, and
        their stage times are reported with "(parallel)". ``"auto"`` (what
        the command line does): only when a core is free for it
        (``drivefreq.jobs._worker.second_process_pays``; the choice is
        reported as a stage of no duration). The process is *spawned*, so a
        script that asks for it must guard its top level with
        ``if __name__ == "__main__":`` (the spawned process imports the main
        module); should the second process fail to start or die, its parts
        are built here instead.

    Raises
    ------
    ParameterError
        If *seed* is not an integer >= 0.
    """
    timer = timer or StageTimer()
    seed = v.positive_int("seed", seed, minimum=0)
    if parallel == "auto":
        parallel, why = second_process_pays()
        timer.record(why, 0.0)
    with _Worker(bool(parallel)) as worker:  # an error or an interrupt ends the second process at once
        return _bode(axis, model, data, data_files, seed, command, timer, progress, refine, worker)


def _bode(
    axis: Axis,
    model: Any,
    data: Sequence[FRF],
    data_files: Sequence[str | Path],
    seed: int,
    command: str,
    timer: StageTimer,
    progress: ProgressFactory | None,
    refine: bool,
    worker: _Worker,
) -> BodeJob:
    omitted: list[tuple[str, str]] = []
    notes: list[str] = []
    failures: list[str] = []
    in_parallel = worker.parallel
    # sections 5-6 depend only on the axis: the second process starts on them at once (it is started here,
    # so its start and imports overlap this one's), while this one simulates the test and compares (the
    # comparison is the longest stage). The test stays here: both levels take less time than the second
    # process takes to start.
    side = worker.submit(side_sections, axis) if in_parallel else None
    with timer.stage("model"):
        model = axis.model if model is None else model
        sway_yaw, four_dof = structural_models(axis)  # cheap; the summary lists their modes
    with timer.stage("import report modules"):
        from .. import report
    measurements = list(data)
    if not measurements:
        with timer.stage("simulated test"), _bar(progress, "simulating the test") as cb:
            measurements, note = default_measurement(axis, seed=seed, progress=cb)
        notes.append(note)
    ladder = None
    if measurements:
        with timer.stage("comparison"), _whole(progress, "fitting and diagnosing"):
            try:
                # the candidates on one thread: their threads hold the GIL for most of a fit, so on two free
                # cores they made the comparison slower (3.2 s against 2.0 s, 2026-12-17), and beside a second
                # process they would contend with it
                ladder = compare_model(measurements, model, refine=refine, workers=1).ladder
            except FitError as exc:
                failures.append(f"comparison: {exc}")
                omitted.append(("Where the model fails; What is missing", f"the comparison failed: {exc}"))
    failing, design = None, None
    remote: list[Any] = [side]  # what the second process builds (submitted exactly when in parallel)
    if ladder is not None:
        from ..report.section_analysis import final_rung

        failing = failing_lines(ladder.steps[0].fit)
        desc, fit, _ = final_rung(ladder)
        # the loop design needs only the fitted model, section 4 the ladder: in the second process they are
        # built while this one draws sections 2-3
        args = (fit.model, plant_text(desc, fit), next_steps(ladder, (desc, fit)), desc)
        design = worker.submit(design_part, *args) if in_parallel else _Done(design_part(*args, progress))
        remote += [design, worker.submit(missing_part, ladder, measurements)] if in_parallel else []
    elif measurements:
        omitted.append(("Loop design", "there is no fitted model to design on (the comparison failed)"))

    def collect() -> tuple[list[Any], list[tuple[str, str]]]:
        """What the second process built (:data:`remote`), once this one has drawn sections 2-3."""
        t0 = time.perf_counter()
        sections: list[Any] = []
        more_omitted: list[tuple[str, str]] = []
        for part in remote:
            p_sections, p_omitted, times = part.result()
            sections, more_omitted = sections + p_sections, more_omitted + p_omitted
            for name, seconds in times:
                timer.record(f"{name} (parallel)", seconds)
        timer.record("of which waiting for the second process", time.perf_counter() - t0)
        return sections, more_omitted

    prebuilt: list[Any] = []
    if not in_parallel:  # the same work, here, before the report is drawn
        prebuilt, side_omitted, times = side_sections(axis, progress)
        omitted += side_omitted
        if design is not None:
            d_sections, d_omitted, d_times = design.result()
            prebuilt, omitted, times = prebuilt + d_sections, omitted + d_omitted, d_times + times
        for name, seconds in times:
            timer.record(name, seconds)
    with timer.stage("sections"), _whole(progress, "drawing the report"):
        rep = report.build_report(
            axis,
            model=model,
            measurements=measurements,
            ladder=ladder,
            sway_yaw=sway_yaw,
            four_dof=four_dof,
            omitted=omitted,
            failing_lines=failing,
            prebuilt=prebuilt,
            more=collect if in_parallel else None,
            input_files=data_files,
            command=command,
            seed=None if data else seed,
            notes=notes,
        )
    return BodeJob(report=rep, failures=tuple(failures))


def bode_model(axis: Axis, model: Structure | None = None, effects: Sequence[Effect | str] = ()) -> Any:
    """The model under test: *axis*'s model of structure *model* (:func:`.axis_model`) with linear *effects*.

    *effects* are objects or ``NAME:key=value,...`` specifications
    (:func:`drivefreq.models.parse_effect`), in the current path
    (:class:`~drivefreq.models.WithEffects`).
    """
    base = axis_model(axis, model)
    return WithEffects(model=base, effects=linear_effects("effects", effects)) if effects else base


def default_report_name(axis: Axis) -> Path:
    """``drivefreq-<axis>.html`` in the current directory, the axis name made safe for a file name."""
    safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in axis.name)
    return Path(f"drivefreq-{safe}.html")


def bode_to_file(
    axis: Axis,
    *,
    out: str | Path | None = None,
    data: Sequence[str | Path] = (),
    model: Structure | None = None,
    effects: Sequence[Effect | str] = (),
    seed: int = 0,
    refine: bool = True,
    command: str = "",
    axes_file: str | Path | None = None,
    timer: StageTimer | None = None,
    progress: ProgressFactory | None = None,
    parallel: bool | Literal["auto"] = False,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    record: int | None = None,
    n_averages: int | None = None,
) -> BodeJob:
    """What ``drivefreq bode`` does: the report of *axis* (:func:`bode_report`) written to *out*.

    Parameters
    ----------
    out : path, optional
        The HTML file (replaced atomically); default :func:`default_report_name`.
        Checked before any computation; never one of the input files.
    data : sequence of paths
        Measured FRF files (FRF CSV, magnitude/phase CSV, UFF58; :func:`.read_frf_files`); none:
        the default measurement.
    input_quantity, output_quantity, record, n_averages
        Passed to :func:`.read_frf_files` for every *data* file (the quantities a magnitude/phase CSV
        needs, the record of a UFF file of several FRFs, the averages behind a coherence).
    model, effects
        The model under test (:func:`bode_model`).
    axes_file : path, optional
        The user's axes file the axis came from (an input: never overwritten).
    seed, refine, command, timer, progress, parallel
        As for :func:`bode_report`; the timer also gets the stages
        ``read inputs``, ``html`` and ``write``.

    Returns
    -------
    BodeJob
        With :attr:`~BodeJob.path`, the file written.
    """
    timer = timer or StageTimer()
    if not data:
        for name, given in (
            ("input_quantity", input_quantity),
            ("output_quantity", output_quantity),
            ("record", record),
            ("n_averages", n_averages),
        ):
            if given is not None:
                raise ParameterError(
                    f"{name}={given!r} says how to read the data files; there is no data file", parameter=name
                )
    with timer.stage("read inputs"):
        under_test = bode_model(axis, model, effects)
        path = default_report_name(axis) if out is None else out
        inputs = [*data, *([axes_file] if axes_file is not None else [])]
        check_outputs({"out": path}, inputs=inputs)
        frfs = read_frf_files(
            data, input_quantity=input_quantity, output_quantity=output_quantity, record=record, n_averages=n_averages
        )
    job = bode_report(
        axis,
        model=under_test,
        data=frfs,
        data_files=data,
        seed=seed,
        refine=refine,
        command=command,
        timer=timer,
        progress=progress,
        parallel=parallel,
    )
    from .. import report  # imported by bode_report

    with timer.stage("html"):
        text = report.render_html(job.report)
    with timer.stage("write"):
        written = report.write_html(path, text, inputs=inputs)
    return BodeJob(report=job.report, failures=job.failures, path=written)
