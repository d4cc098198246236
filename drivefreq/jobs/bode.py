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
3. *comparison* — fit, failing bands, ranked suggestions (and, with
   ``refine=True``, the greedy model ladder; :func:`.compare_model`);
4. *describing functions* — ``G(jω; a)`` of the velocity servo by sine-dwell
   simulation, with distortion (:data:`.defaults.DEFAULT_DESCRIBING`);
5. *structural models* — the sway/yaw and four-DOF models of the axis;
6. *sections* — figures and tables (:func:`~drivefreq.report.build_report`).

The report package (matplotlib, jinja2) is imported when a report is built,
not when this module is.

A stage whose library is missing from this installation, or that does not
apply to the axis (no nonlinear or structural preset), is left out and the
report's summary says so and why.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import _validate as v
from .._files import check_output_path
from ..errors import FitError, ParameterError
from ..frf import FRF
from ..models import Axis, WithEffects
from ..models.effects import Effect
from ..models.four_dof import FOUR_DOF_AXES
from ._worker import _Worker
from .axes import Structure, axis_model, linear_effects, structural_models
from .comparison import compare_model, read_frf_files
from .defaults import default_describing, default_measurement

if TYPE_CHECKING:
    from ..report import Report

__all__ = ["StageTime", "StageTimer", "BodeJob", "bode_report", "side_sections", "bode_model", "bode_to_file",
           "default_report_name"]

#: A progress factory: ``progress(label)`` gives a context manager yielding a
#: ``(done, total)`` callback (the CLI's progress bar), or None.
ProgressFactory = Callable[[str], Any]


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


def _bar(progress: ProgressFactory | None, label: str) -> Any:
    return progress(label) if progress is not None else nullcontext(None)


def side_sections(axis: Axis, progress: ProgressFactory | None = None
                  ) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """Sections 5 and 6 of *axis*: ``(sections, omitted, stage times)``.

    They depend only on the axis (not on the measurement), so
    :func:`bode_report` builds them in a second process while the first
    simulates the test and runs the comparison.
    """
    sections: list[Any] = []
    omitted: list[tuple[str, str]] = []
    times: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    with _bar(progress, "describing functions") as cb:
        dfmap, drive, desc = default_describing(axis, progress=cb)
    if dfmap is None:
        omitted.append(("Describing functions", f"axis {axis.name!r} has no nonlinear preset"))
    else:
        from ..report.section_describing import describing_section

        sections.append(describing_section(dfmap, drive, description=desc))
    times.append(("describing functions", time.perf_counter() - t0))
    t0 = time.perf_counter()
    sway_yaw, four_dof = structural_models(axis)
    if four_dof is None:
        omitted.append(("Structural modes", f"axis {axis.name!r} has no sway/yaw or four-DOF model; the paper "
                                            f"gives structural-mode data only for {', '.join(FOUR_DOF_AXES)}"))
    else:
        from ..report.section_structural import structural_section

        sections.append(structural_section(sway_yaw, four_dof))
    times.append(("structural modes", time.perf_counter() - t0))
    return sections, omitted, times


def _side_result(side: Any, axis: Axis, progress: ProgressFactory | None = None
                 ) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """The second process's sections, or the same built here when it could not deliver them."""
    if side is None:
        return side_sections(axis, progress)
    from concurrent.futures.process import BrokenProcessPool

    try:
        return side.result()
    except BrokenProcessPool:  # the worker could not start (e.g. an unguarded main module) or died
        return side_sections(axis, progress)


def bode_report(axis: Axis, *, model: Any = None, data: Sequence[FRF] = (),
                data_files: Sequence[str | Path] = (), seed: int = 0, command: str = "",
                timer: StageTimer | None = None, progress: ProgressFactory | None = None,
                refine: bool = False, parallel: bool = False) -> BodeJob:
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
        noise (:func:`.compare` with ``refine=True``; slower). Default: fit,
        diagnose and show the ranked suggestions, the top one as the next
        rung of the ladder.
    parallel : bool
        Build sections 5 and 6 in a second process (:func:`side_sections`)
        while this one simulates and compares; the report is the same either
        way, and their stage times are reported with "(parallel)". The
        command line does this. The process is *spawned*, so a script that
        asks for it must guard its top level with
        ``if __name__ == "__main__":`` (the spawned process imports the main
        module); should the second process fail to start or die, the
        sections are built here instead.

    Raises
    ------
    ParameterError
        If *seed* is not an integer >= 0.
    """
    timer = timer or StageTimer()
    seed = v.positive_int("seed", seed, minimum=0)
    # a second process pays off only when this one has a test to simulate or a comparison to run
    worker = _Worker(parallel)
    try:
        return _bode(axis, model, data, data_files, seed, command, timer, progress, refine, worker)
    finally:
        worker.close()


def _bode(axis: Axis, model: Any, data: Sequence[FRF], data_files: Sequence[str | Path], seed: int, command: str,
          timer: StageTimer, progress: ProgressFactory | None, refine: bool, worker: _Worker) -> BodeJob:
    from .. import report

    omitted: list[tuple[str, str]] = []
    notes: list[str] = []
    failures: list[str] = []
    with timer.stage("model"):
        model = axis.model if model is None else model
        sway_yaw, four_dof = structural_models(axis)  # cheap; the summary lists their modes
    measurements = list(data)
    in_parallel = worker.parallel
    simulate = not measurements
    # sections 5-6 depend only on the axis: the second process builds them while this one simulates
    # and compares (the comparison is the longest stage)
    side = worker.submit(side_sections, axis) if in_parallel else None
    if simulate:
        with timer.stage("simulated test"), _bar(progress, "simulating the test") as cb:
            measurements, note = default_measurement(axis, seed=seed, progress=cb)
        notes.append(note)
    ladder = None
    if measurements:
        with timer.stage("comparison"):
            try:
                ladder = compare_model(measurements, model, refine=refine).ladder
            except FitError as exc:
                failures.append(f"comparison: {exc}")
                omitted.append(("Where the model fails; What is missing", f"the comparison failed: {exc}"))
    with timer.stage("wait for sections 5-6" if in_parallel else "sections 5-6"):
        prebuilt, side_omitted, side_times = _side_result(side, axis, progress)
    if in_parallel:
        for name, seconds in side_times:
            timer.record(f"{name} (parallel)", seconds)
    with timer.stage("sections"):
        rep = report.build_report(axis, model=model, measurements=measurements, ladder=ladder, sway_yaw=sway_yaw,
                                  four_dof=four_dof, omitted=omitted + side_omitted, prebuilt=prebuilt,
                                  input_files=data_files, command=command, seed=None if data else seed, notes=notes)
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


def bode_to_file(axis: Axis, *, out: str | Path | None = None, data: Sequence[str | Path] = (),
                 model: Structure | None = None, effects: Sequence[Effect | str] = (), seed: int = 0,
                 refine: bool = False, command: str = "", axes_file: str | Path | None = None,
                 timer: StageTimer | None = None, progress: ProgressFactory | None = None,
                 parallel: bool = False, input_quantity: str | None = None, output_quantity: str | None = None,
                 record: int | None = None, n_averages: int | None = None) -> BodeJob:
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
        ``import report modules``, ``read inputs``, ``html`` and ``write``.

    Returns
    -------
    BodeJob
        With :attr:`~BodeJob.path`, the file written.
    """
    timer = timer or StageTimer()
    if not data:
        for name, given in (("input_quantity", input_quantity), ("output_quantity", output_quantity),
                            ("record", record), ("n_averages", n_averages)):
            if given is not None:
                raise ParameterError(f"{name}={given!r} says how to read the data files; there is no data file",
                                     parameter=name)
    with timer.stage("import report modules"):
        from .. import report
    with timer.stage("read inputs"):
        under_test = bode_model(axis, model, effects)
        path = default_report_name(axis) if out is None else Path(out)
        inputs = [*data, *([axes_file] if axes_file is not None else [])]
        check_output_path(path, inputs=inputs)
        frfs = read_frf_files(data, input_quantity=input_quantity, output_quantity=output_quantity, record=record,
                              n_averages=n_averages)
    job = bode_report(axis, model=under_test, data=frfs, data_files=data, seed=seed, refine=refine,
                      command=command, timer=timer, progress=progress, parallel=parallel)
    with timer.stage("html"):
        text = report.render_html(job.report)
    with timer.stage("write"):
        written = report.write_html(path, text, inputs=inputs)
    return BodeJob(report=job.report, failures=job.failures, path=written)
