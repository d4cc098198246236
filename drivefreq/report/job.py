"""The main job behind ``drivefreq bode``: compute everything, build the report.

:func:`bode_report` runs the stages of the report in order, timing each one
with a :class:`StageTimer` (``drivefreq bode --verbose`` prints the times).
Each stage produces result objects; the section builders of
:mod:`drivefreq.report.sections` turn them into sections.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..frf import FRF
from .build import build_report
from .content import Report

__all__ = ["StageTime", "StageTimer", "bode_report", "Progress"]

#: A progress callback ``progress(done, total)``.
Progress = Callable[[int, int], None]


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
            st = StageTime(name=name, seconds=time.perf_counter() - t0)
            self._times.append(st)
            if self._on_stage is not None:
                self._on_stage(st)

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


def bode_report(axis: Any, *, model: Any = None, data: Sequence[FRF] = (),
                data_files: Sequence[str | Path] = (), seed: int = 0, command: str = "",
                timer: StageTimer | None = None,
                progress: Callable[[str], Any] | None = None) -> Report:
    """The report of ``drivefreq bode``.

    Parameters
    ----------
    axis : Axis
        The axis.
    model : LinearModel or WithEffects, optional
        The model to report on and compare; default ``axis.model``.
    data : sequence of FRF
        The user's measured FRFs (``--data``). Empty: the embedded default.
    data_files : sequence of paths
        The files *data* was read from (hashed into the provenance).
    seed : int
        Seed of the simulated default measurement.
    command : str
        The command line (provenance).
    timer : StageTimer, optional
        Receives the time of each stage.
    progress : callable, optional
        ``progress(label)`` returns a context manager yielding a
        ``(done, total)`` callback for long steps (the CLI's progress bar).
    """
    timer = timer or StageTimer()
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed={seed!r} must be an integer >= 0")
    with timer.stage("model"):
        model = axis.model if model is None else model
    omitted: list[tuple[str, str]] = []
    with timer.stage("structural models"):
        sway_yaw, four_dof = _structural(axis, omitted)
    with timer.stage("sections"):
        report = build_report(axis, model=model, measurements=data, sway_yaw=sway_yaw, four_dof=four_dof,
                              omitted=omitted, input_files=data_files, command=command,
                              seed=None if data else seed)
    return report


def _structural(axis: Any, omitted: list[tuple[str, str]]) -> tuple[Any, Any]:
    """The forearm sway/yaw model and the four-DOF model of *axis*, if it has them."""
    from ..models import FOREARM_SWAY_YAW
    from ..models.four_dof import FOUR_DOF_AXES, four_dof_for_axis

    if axis.name not in FOUR_DOF_AXES:
        omitted.append(("Structural modes", f"axis {axis.name!r} has no sway/yaw or four-DOF model; the paper "
                                            f"gives structural-mode data only for {', '.join(FOUR_DOF_AXES)}"))
        return None, None
    return FOREARM_SWAY_YAW, four_dof_for_axis(axis.name)
