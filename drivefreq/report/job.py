"""The main job behind ``drivefreq bode``: compute everything, build the report.

:func:`bode_report` runs the stages in order, timing each with a
:class:`StageTimer` (``drivefreq bode --verbose`` prints the times):

1. *model* — the model under test (the axis's, or the one given);
2. *simulated test* — without ``--data``: the embedded default measurement,
   a random-excitation test of the axis's **nonlinear** drive (hardening
   spring, Coulomb friction, current limiter; :mod:`drivefreq.nonlinear`)
   on the simulated test rig (:mod:`drivefreq.measure`) at two levels, H1
   estimates of motor velocity and load angle with coherence and
   uncertainty (:data:`DEFAULT_TEST`);
3. *comparison* — fit, failing bands, ranked suggestions (and, with
   ``refine=True``, the greedy model ladder; :func:`drivefreq.analysis.compare`);
4. *describing functions* — ``G(jω; a)`` of the velocity servo by sine-dwell
   simulation, with distortion (:data:`DEFAULT_DESCRIBING`);
5. *structural models* — the sway/yaw and four-DOF models of the axis;
6. *sections* — figures and tables (:func:`~drivefreq.report.build_report`).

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
from typing import Any

import numpy as np

from ..errors import FitError, ParameterError
from ..frf import FRF
from ._worker import _Worker
from .build import build_report
from .content import Report
from .defaults import (DEFAULT_DESCRIBING, DEFAULT_TEST, _structural, default_describing,
                       default_measurement)

__all__ = ["StageTime", "StageTimer", "BodeJob", "bode_report", "default_measurement", "default_describing",
           "DEFAULT_TEST", "DEFAULT_DESCRIBING"]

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
    failures : tuple of str
        Computations that failed (the report is complete apart from the
        sections they feed, and says so); empty when everything worked.
    """

    report: Report
    failures: tuple[str, ...] = ()


def _bar(progress: ProgressFactory | None, label: str) -> Any:
    return progress(label) if progress is not None else nullcontext(None)


def side_sections(axis: Any, progress: ProgressFactory | None = None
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
        from .section_describing import describing_section

        sections.append(describing_section(dfmap, drive, description=desc))
    times.append(("describing functions", time.perf_counter() - t0))
    t0 = time.perf_counter()
    sway_yaw, four_dof = _structural(axis)
    if four_dof is None:
        from ..models.four_dof import FOUR_DOF_AXES

        omitted.append(("Structural modes", f"axis {axis.name!r} has no sway/yaw or four-DOF model; the paper "
                                            f"gives structural-mode data only for {', '.join(FOUR_DOF_AXES)}"))
    else:
        from .section_structural import structural_section

        sections.append(structural_section(sway_yaw, four_dof))
    times.append(("structural modes", time.perf_counter() - t0))
    return sections, omitted, times


def _side_result(side: Any, axis: Any, progress: ProgressFactory | None = None
                 ) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """The second process's sections, or the same built here when it could not deliver them."""
    if side is None:
        return side_sections(axis, progress)
    from concurrent.futures.process import BrokenProcessPool

    try:
        return side.result()
    except BrokenProcessPool:  # the worker could not start (e.g. an unguarded main module) or died
        return side_sections(axis, progress)


def _compare_args(model: Any) -> tuple[str, list[str], dict[str, float]]:
    """The analysis structure name, the effects to add and the known scale of the model under test.

    From a current input only ratios of the parameters are identifiable; the
    axis knows its torque constant (and gear ratio), so the fit holds them at
    the axis's values and the fitted inertias, dampings and stiffness are
    absolute and comparable with the model's.
    """
    from ..models.effects import format_effect

    base = getattr(model, "model", model)
    effects = [format_effect(e) for e in getattr(model, "effects", ())]
    known = {name: float(getattr(base, name)) for name in ("torque_constant", "gear_ratio") if hasattr(base, name)}
    return base.structure, effects, known


def bode_report(axis: Any, *, model: Any = None, data: Sequence[FRF] = (),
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
        The model under test; default ``axis.model``. Its structure is fitted
        to the measurement and its effects are added as the ladder's first
        steps.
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
        noise (:func:`drivefreq.analysis.compare` with ``refine=True``;
        slower). Default: fit, diagnose and show the ranked suggestions, the
        top one as the next rung of the ladder.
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
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed={seed!r} must be an integer >= 0")
    seed = int(seed)
    # a second process pays off only when this one has a test to simulate or a comparison to run
    worker = _Worker(parallel)
    try:
        return _bode(axis, model, data, data_files, seed, command, timer, progress, refine, worker)
    finally:
        worker.close()


def _bode(axis: Any, model: Any, data: Sequence[FRF], data_files: Sequence[str | Path], seed: int, command: str,
          timer: StageTimer, progress: ProgressFactory | None, refine: bool, worker: _Worker) -> BodeJob:
    omitted: list[tuple[str, str]] = []
    notes: list[str] = []
    failures: list[str] = []
    with timer.stage("model"):
        model = axis.model if model is None else model
        sway_yaw, four_dof = _structural(axis)  # cheap; the summary lists their modes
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
        from ..analysis import compare

        structure, add, known = _compare_args(model)
        with timer.stage("comparison"):
            try:
                ladder = compare(measurements, structure, add=add, refine=refine, fixed=known).ladder
            except FitError as exc:
                failures.append(f"comparison: {exc}")
                omitted.append(("Where the model fails; What is missing", f"the comparison failed: {exc}"))
    with timer.stage("wait for sections 5-6" if in_parallel else "sections 5-6"):
        prebuilt, side_omitted, side_times = _side_result(side, axis, progress)
    if in_parallel:
        for name, seconds in side_times:
            timer.record(f"{name} (parallel)", seconds)
    with timer.stage("sections"):
        report = build_report(axis, model=model, measurements=measurements, ladder=ladder, sway_yaw=sway_yaw,
                              four_dof=four_dof, omitted=omitted + side_omitted, prebuilt=prebuilt,
                              input_files=data_files, command=command, seed=None if data else seed, notes=notes)
    return BodeJob(report=report, failures=tuple(failures))
