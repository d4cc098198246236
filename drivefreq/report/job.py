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

import importlib.util
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FitError, ParameterError
from ..frf import FRF
from .build import build_report
from .content import Report

__all__ = ["StageTime", "StageTimer", "BodeJob", "bode_report", "default_measurement", "default_describing",
           "DEFAULT_TEST", "DEFAULT_DESCRIBING"]

#: The embedded default measurement (all values chosen, see the notes):
#: band-limited white current, 0–50 Hz (the paper's model validity range), at
#: 5 % RMS of the current limit — the nonlinear preset's nominal level, where
#: its random-input equivalent is the linear preset — and at 20 %, where
#: Coulomb friction has faded and the spring has stiffened, so that the two
#: FRFs differ as the paper's measurements at several levels do; 30 s each
#: at 2 kHz, Welch H1 with 4096-sample Hann segments (0.49 Hz lines, about 28
#: averages with half overlap); the rig's default sensors (measurement noise
#: on tachometer and accelerometer).
DEFAULT_TEST: dict[str, Any] = {
    "levels_pct": (5.0, 20.0),
    "duration_s": 30.0,
    "fs_hz": 2000.0,
    "f_lo_hz": 0.0,
    "f_hi_hz": 50.0,
    "nperseg": 4096,
    "outputs": ("motor-velocity", "load-angle"),
}

#: The describing-function map of section 5 (chosen to follow the paper's
#: Fig. 9): the velocity servo driven by sines of 3, 10, 30 and 100 % of the
#: current limit, 60–1000 rad/s (9.5–159 Hz) at 30 log-spaced frequencies,
#: by sine-dwell simulation so that the distortion is known.
DEFAULT_DESCRIBING: dict[str, Any] = {
    "amplitudes_pct": (3.0, 10.0, 30.0, 100.0),
    "f_hz": tuple(np.logspace(np.log10(60.0 / (2 * np.pi)), np.log10(1000.0 / (2 * np.pi)), 30)),
    "method": "simulate",
}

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


def _available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def _bar(progress: ProgressFactory | None, label: str) -> Any:
    return progress(label) if progress is not None else nullcontext(None)


def _nonlinear_axis(axis: Any) -> Any:
    from ..nonlinear import NONLINEAR_AXIS_NAMES, get_nonlinear_axis

    return get_nonlinear_axis(axis.name) if axis.name in NONLINEAR_AXIS_NAMES else None


def _truth(axis: Any) -> tuple[Any, str]:
    nl = _nonlinear_axis(axis) if _available("drivefreq.nonlinear") else None
    if nl is not None:
        return nl.drive, "nonlinear drive (" + nl.description + ")"
    return axis.model, f"linear {axis.model.structure} model"


def measure_level(axis: Any, level_pct: float, seeds: tuple[Any, Any], *,
                  progress: Callable[[int, int], None] | None = None) -> list[FRF]:
    """One level of the default measurement: the FRFs of :data:`DEFAULT_TEST` at *level_pct* % RMS.

    *seeds* are the ``SeedSequence`` s of the excitation and of the sensor
    noise (see :func:`default_measurement`).
    """
    from ..measure import Rig, random_noise, welch_frf
    from ..measure.pipeline import default_sensors

    t = DEFAULT_TEST
    fs = float(t["fs_hz"])
    n = int(round(t["duration_s"] * fs))
    plant, truth = _truth(axis)
    rig = Rig(plant=plant, sensors=default_sensors(axis, structure="two-inertia"))
    exc = random_noise(fs_hz=fs, n_samples=n, f_lo_hz=t["f_lo_hz"], f_hi_hz=t["f_hi_hz"],
                       rng=np.random.default_rng(seeds[0]), amplitude_pct=level_pct,
                       current_limit_a=axis.current_limit_a)
    rec = rig.run(exc, rng=np.random.default_rng(seeds[1]), progress=progress)
    u = rec.channel(rig.command_name)
    frfs = []
    for sensor in rig.sensors:
        if sensor.quantity not in t["outputs"]:
            continue
        meta = {"source": "simulated test", "label": f"simulated test, {level_pct:g} % RMS",
                "truth": truth, "axis": axis.name, "excitation": "random",
                "amplitude_pct": f"{level_pct:g}", "current_limit_a": repr(float(axis.current_limit_a)),
                "f_lo_hz": repr(float(t["f_lo_hz"])), "f_hi_hz": repr(float(t["f_hi_hz"])),
                "duration_s": repr(float(t["duration_s"])), "fs_hz": repr(fs), "sensor": sensor.name}
        frfs.append(welch_frf(u, rec.channel(sensor.name), fs_hz=fs, nperseg=int(t["nperseg"]),
                              f_hi_hz=t["f_hi_hz"], output=sensor.quantity, metadata=meta))
    return frfs


def _pack(frfs: list[FRF]) -> list[dict[str, Any]]:
    """FRFs as plain dicts (their read-only metadata view does not pickle)."""
    return [{"f_hz": f.f_hz, "h": f.h, "input": f.input, "output": f.output, "coherence": f.coherence,
             "std": f.std, "n_averages": f.n_averages, "metadata": dict(f.metadata)} for f in frfs]


def _measure_level_packed(axis: Any, level_pct: float, seeds: tuple[Any, Any]) -> list[dict[str, Any]]:
    """:func:`measure_level` for the second process."""
    return _pack(measure_level(axis, level_pct, seeds))


def _level_seeds(seed: int) -> list[tuple[Any, Any]]:
    """(excitation, noise) ``SeedSequence`` pairs of the default levels, spawned from *seed*."""
    levels = DEFAULT_TEST["levels_pct"]
    seeds = np.random.SeedSequence(int(seed)).spawn(2 * len(levels))
    return [(seeds[2 * k], seeds[2 * k + 1]) for k in range(len(levels))]


def _measurement_note(axis: Any, seed: int) -> str:
    t = DEFAULT_TEST
    return (f"Default measurement (no --data): simulated random-excitation test of the {_truth(axis)[1]}; "
            f"band-limited white current {t['f_lo_hz']:g}–{t['f_hi_hz']:g} Hz at "
            f"{', '.join(f'{x:g}' for x in t['levels_pct'])} % RMS of the {axis.current_limit_a:g} A limit, "
            f"{t['duration_s']:g} s each at {t['fs_hz']:g} Hz, Welch H1 with {t['nperseg']}-sample Hann segments; "
            f"seed {seed}.")


def _sorted(frfs: list[FRF]) -> list[FRF]:
    outputs = DEFAULT_TEST["outputs"]
    return sorted(frfs, key=lambda f: (outputs.index(f.output), float(f.metadata["amplitude_pct"])))


def default_measurement(axis: Any, *, seed: int = 0, progress: Callable[[int, int], None] | None = None
                        ) -> tuple[list[FRF], str]:
    """The embedded default "measurement" of *axis* (:data:`DEFAULT_TEST`) and a note on what it is.

    The truth plant is the axis's nonlinear drive when it has a nonlinear
    preset (:func:`drivefreq.nonlinear.get_nonlinear_axis`), else its linear
    model. Each level gets its own two seeds (excitation, sensor noise),
    spawned from *seed* (``numpy.random.SeedSequence``), so the result
    depends only on *seed*, whichever process simulates which level
    (:func:`bode_report` runs the first level in a second process).
    """
    levels = DEFAULT_TEST["levels_pct"]
    n = int(round(DEFAULT_TEST["duration_s"] * float(DEFAULT_TEST["fs_hz"])))
    frfs: list[FRF] = []
    for k, (level, pair) in enumerate(zip(levels, _level_seeds(seed))):
        sub = None if progress is None else (lambda d, tot, k=k: progress(k * n + int(d * n / max(tot, 1)),
                                                                          len(levels) * n))
        frfs += measure_level(axis, level, pair, progress=sub)
    return _sorted(frfs), _measurement_note(axis, seed)


def default_describing(axis: Any, *, progress: Callable[[int, int], None] | None = None) -> tuple[Any, Any, str]:
    """``(map, nonlinear drive, description)`` of section 5 for *axis* (:data:`DEFAULT_DESCRIBING`), or Nones."""
    from ..nonlinear import describing_function_map

    nl = _nonlinear_axis(axis)
    if nl is None:
        return None, None, ""
    d = DEFAULT_DESCRIBING
    frac = None if progress is None else (lambda x: progress(int(round(1000 * x)), 1000))
    dfmap = describing_function_map(nl.servo, np.asarray(d["f_hz"]), list(d["amplitudes_pct"]), method=d["method"],
                                    progress=frac)
    return dfmap, nl.drive, f"{nl.description} ({nl.source})"


def _structural(axis: Any) -> tuple[Any, Any]:
    from ..models import FOREARM_SWAY_YAW
    from ..models.four_dof import FOUR_DOF_AXES, four_dof_for_axis

    if axis.name not in FOUR_DOF_AXES:
        return None, None
    return FOREARM_SWAY_YAW, four_dof_for_axis(axis.name)


def side_sections(axis: Any) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """Sections 5 and 6 of *axis*: ``(sections, omitted, stage times)``.

    They depend only on the axis (not on the measurement), so
    :func:`bode_report` builds them in a second process while the first
    simulates the test and runs the comparison.
    """
    sections: list[Any] = []
    omitted: list[tuple[str, str]] = []
    times: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    if _available("drivefreq.nonlinear"):
        dfmap, drive, desc = default_describing(axis)
        if dfmap is None:
            omitted.append(("Describing functions", f"axis {axis.name!r} has no nonlinear preset"))
        else:
            from .section_describing import describing_section

            sections.append(describing_section(dfmap, drive, description=desc))
    else:
        omitted.append(("Describing functions", "the nonlinear drive models (drivefreq.nonlinear) are not in "
                                                "this installation"))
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


class _Done:
    """A finished "future" (the inline fallback of :class:`_Worker`)."""

    def __init__(self, value: Any) -> None:
        self._value = value

    def result(self) -> Any:
        return self._value


class _Worker:
    """A second (spawned) process for independent parts of the job; inline when it cannot start.

    Jobs run in submission order, one at a time. The results are the same as
    inline (every random number comes from seeds passed along).
    """

    def __init__(self, enabled: bool) -> None:
        self._pool = None
        if enabled:
            try:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
            except (OSError, ImportError, RuntimeError, ValueError):  # no processes here: run inline
                self._pool = None

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        if self._pool is None:
            return _Done(fn(*args))
        return self._pool.submit(fn, *args)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _compare_args(model: Any) -> tuple[str, list[str]]:
    """The analysis structure name and the effects to add for the model under test."""
    from ..models.effects import format_effect

    base = getattr(model, "model", model)
    effects = [format_effect(e) for e in getattr(model, "effects", ())]
    return base.structure, effects


def bode_report(axis: Any, *, model: Any = None, data: Sequence[FRF] = (),
                data_files: Sequence[str | Path] = (), seed: int = 0, command: str = "",
                timer: StageTimer | None = None, progress: ProgressFactory | None = None,
                refine: bool = False, parallel: bool = True) -> BodeJob:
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
        way. Their stage times are then reported with "(parallel)".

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
    worker = _Worker(parallel and (bool(data) or _available("drivefreq.measure")))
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
    simulate = not measurements and _available("drivefreq.measure")
    side = None
    if simulate and in_parallel:
        # the second process simulates the first level, then builds sections 5-6; this one the other levels
        levels, pairs = DEFAULT_TEST["levels_pct"], _level_seeds(seed)
        with timer.stage("simulated test"), _bar(progress, "simulating the test") as cb:
            first = worker.submit(_measure_level_packed, axis, levels[0], pairs[0])
            side = worker.submit(side_sections, axis)
            frfs = []
            rest = list(zip(levels[1:], pairs[1:]))
            for k, (level, pair) in enumerate(rest):
                sub = None if cb is None else (lambda d, tot, k=k: cb(k * tot + d, len(rest) * tot))
                frfs += measure_level(axis, level, pair, progress=sub)
            measurements = _sorted(frfs + [FRF(**d) for d in first.result()])
        notes.append(_measurement_note(axis, seed))
    elif simulate:
        with timer.stage("simulated test"), _bar(progress, "simulating the test") as cb:
            measurements, note = default_measurement(axis, seed=seed, progress=cb)
        notes.append(note)
    if in_parallel and side is None:
        side = worker.submit(side_sections, axis)
    if not measurements and not _available("drivefreq.measure"):
        omitted.append(("Measurement", "no --data was given and the simulated test rig (drivefreq.measure) is "
                                           "not in this installation"))
    ladder = None
    if measurements:
        if _available("drivefreq.analysis"):
            from ..analysis import compare

            structure, add = _compare_args(model)
            with timer.stage("comparison"):
                try:
                    ladder = compare(measurements, structure, add=add, refine=refine).ladder
                except FitError as exc:
                    failures.append(f"comparison: {exc}")
                    omitted.append(("Where the model fails; What is missing", f"the comparison failed: {exc}"))
        else:
            omitted.append(("Where the model fails; What is missing",
                            "the comparison (drivefreq.analysis) is not in this installation"))
    with timer.stage("wait for sections 5-6" if in_parallel else "sections 5-6"):
        prebuilt, side_omitted, side_times = side.result() if side is not None else side_sections(axis)
    if in_parallel:
        for name, seconds in side_times:
            timer.record(f"{name} (parallel)", seconds)
    with timer.stage("sections"):
        report = build_report(axis, model=model, measurements=measurements, ladder=ladder, sway_yaw=sway_yaw,
                              four_dof=four_dof, omitted=omitted + side_omitted, prebuilt=prebuilt,
                              input_files=data_files, command=command, seed=None if data else seed, notes=notes)
    return BodeJob(report=report, failures=tuple(failures))
