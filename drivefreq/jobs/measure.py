"""The job behind ``drivefreq measure``: a simulated frequency-response test of an axis.

:func:`simulate_test` chooses the truth plant (the axis's model, or its
four-DOF model, with hidden effects) and the rig's default sensors, and
runs the test (:func:`drivefreq.measure.run_test`); :func:`measure_to_file`
writes its FRF (and, on request, the recording) as ``drivefreq measure``
does.

Default sensors of the rig (chosen, not from the paper; they give
coherence close to 1 away from anti-resonances at 20 % excitation on the
base axis, as a careful laboratory test would):

- ``i_cmd``: the commanded current (digital, exact);
- ``i_meas``: measured current, noise 0.2 % of the current limit (RMS);
- ``tach``: tachometer, noise 0.05 rad/s RMS (about 0.5 rpm);
- ``accel``: accelerometer on the load (two-inertia: recorded as
  ``load-angle``, integrated twice with leaky integrators at 0.2 Hz, noise
  0.5 rad/s² RMS) or at the wrist (four-DOF: ``wrist-acceleration``, noise
  0.05 m/s² RMS).

With ``closed_loop`` (a :class:`~drivefreq.models.Controller` or its
``kp=…,ti_s=…`` text, :func:`~drivefreq.models.parse_controller`) the test
runs with the drive's velocity loop closed on the tachometer
(:class:`~drivefreq.measure.ClosedLoop`), the excitation added at the
current command or the velocity reference (``excite``); the recording gains
the excitation channel ``r`` and the FRF is the three-channel estimate from
the current command (:func:`~drivefreq.measure.three_channel_frf`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .. import _validate as v
from .._files import check_outputs
from ..errors import ParameterError
from ..measure import (
    Accelerometer,
    ClosedLoop,
    CurrentSensor,
    Rig,
    SimulatedTest,
    Tachometer,
    run_test,
    write_frf,
    write_recording,
)
from ..measure.recording_io import RECORDING_SUFFIXES
from ..models import Axis, Controller, parse_controller
from ..models.effects import Effect
from .axes import axis_model, linear_effects
from .frf import frf_summary

__all__ = ["default_sensors", "simulate_test", "MeasureJob", "measure_to_file"]

Excitation = Literal["random", "multisine", "chirp", "impact"]
Grid = Literal["full", "odd", "odd-odd"]
Excite = Literal["current", "reference"]


def default_sensors(axis: Axis, *, structure: str) -> tuple[Any, ...]:
    """The rig's default sensors (module docstring) for *axis* and the truth model's *structure*."""
    accel = (
        Accelerometer(location="wrist", record="acceleration", noise=0.05)
        if structure == "four-dof"
        else Accelerometer(location="load", record="angle", noise=0.5)
    )
    return (CurrentSensor(noise_a=0.002 * axis.current_limit_a), Tachometer(noise_rad_s=0.05), accel)


def simulate_test(
    axis: Axis,
    *,
    model: Literal["two-inertia", "four-dof"] | None = None,
    hidden: Sequence[Effect | str] = (),
    excitation: Excitation = "random",
    amplitude_pct: float = 20.0,
    duration_s: float = 60.0,
    fs_hz: float = 2000.0,
    seed: int = 0,
    output: str = "motor-velocity",
    f_max_hz: float = 200.0,
    nperseg: int = 4096,
    period_samples: int = 4096,
    grid: Grid = "full",
    closed_loop: Controller | str | None = None,
    excite: Excite = "current",
    amplitude_rad_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulatedTest:
    """Simulate a frequency-response test of *axis* and estimate its FRF.

    Parameters
    ----------
    axis : Axis
        The axis (its model and current limit).
    model : {"two-inertia", "four-dof"}, optional
        The truth model (:func:`.axis_model`); default the axis's own.
    hidden : sequence of Effect or str
        Linear effects hidden in the truth plant (objects or
        ``NAME:key=value,...`` specifications).
    excitation, amplitude_pct, duration_s, fs_hz, seed, output, f_max_hz, nperseg, period_samples, grid
        The test (:func:`drivefreq.measure.run_test`): ``output`` is
        ``motor-velocity`` (tachometer), ``current`` (measured current) or
        the accelerometer's quantity (module docstring). The record,
        ``fs_hz × duration_s`` samples, has at most
        :data:`drivefreq._validate.MAX_SAMPLES` (docs/limits.md).
    closed_loop : Controller or str, optional
        The drive's velocity controller, closed on the tachometer (module
        docstring); None: an open-loop test.
    excite : {"current", "reference"}
        Where a closed loop's excitation is added: the current command
        (level ``amplitude_pct``) or the velocity reference (level
        ``amplitude_rad_s``, rad/s).
    amplitude_rad_s : float, optional
        Level of an excitation at the velocity reference
        (:func:`drivefreq.measure.run_test`).
    progress : callable, optional
        ``progress(done, total)`` of the simulation.

    Returns
    -------
    SimulatedTest

    Raises
    ------
    ParameterError
        A bad option; a controller text that :func:`~drivefreq.models.parse_controller`
        refuses (named ``closed_loop``); ``excite="reference"`` without a closed loop.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    duration = v.positive("duration_s", duration_s, unit="s")
    v.at_most(
        "duration_s",
        fs * duration,
        v.MAX_SAMPLES,
        what=f"the samples of the record, fs_hz × duration_s ({fs:g} Hz × {duration:g} s)",
    )
    effects = linear_effects("hidden", hidden)
    if model is not None:
        v.choice("model", model, ("two-inertia", "four-dof"))
    loop = _loop(closed_loop, excite)
    plant = axis_model(axis, model)
    rig = Rig(plant=plant, sensors=default_sensors(axis, structure=plant.structure), hidden=effects, loop=loop)
    return run_test(
        rig,
        current_limit_a=axis.current_limit_a,
        excitation=excitation,
        amplitude_pct=amplitude_pct,
        duration_s=duration_s,
        fs_hz=fs_hz,
        seed=seed,
        output=output,
        f_max_hz=f_max_hz,
        nperseg=nperseg,
        period_samples=period_samples,
        grid=grid,
        amplitude_rad_s=amplitude_rad_s,
        metadata={"axis": axis.name, "model": plant.structure},
        progress=progress,
    )


def _loop(closed_loop: Controller | str | None, excite: Excite) -> ClosedLoop | None:
    """The rig's closed loop for the job's options (None: open loop)."""
    v.choice("excite", excite, ("current", "reference"))
    if closed_loop is None:
        if excite != "current":
            raise ParameterError(
                f"excite={excite!r} places the excitation in a closed velocity loop; give the controller (closed_loop)",
                parameter="excite",
            )
        return None
    if isinstance(closed_loop, str):
        try:
            closed_loop = parse_controller(closed_loop)
        except ParameterError as exc:
            raise ParameterError(f"closed_loop={closed_loop!r}: {exc}", parameter="closed_loop") from None
    return ClosedLoop(controller=closed_loop, excite=excite)


@dataclass(frozen=True, kw_only=True, eq=False)
class MeasureJob:
    """What :func:`measure_to_file` did.

    Attributes
    ----------
    test : SimulatedTest
    out : Path
        The FRF file written.
    time_series : Path or None
        The recording written, if asked for.
    """

    test: SimulatedTest
    out: Path
    time_series: Path | None

    def lines(self) -> list[str]:
        """What ``drivefreq measure`` prints: the FRF written, distortion levels, the recording written."""
        out = [frf_summary(self.out, self.test.frf)]
        if self.test.recording.metadata.get("controller"):
            meta = self.test.recording.metadata
            out.append(
                f"  closed loop: {meta['controller']}; excitation at the "
                f"{'current command' if meta['loop.excite'] == 'current' else 'velocity reference'}, "
                f"recorded as {meta['reference_channel']!r}"
            )
        periodic = self.test.periodic
        if periodic is not None and periodic.nonexcited is not None:
            out.append(
                "  non-excited lines (dB re excited output): "
                + ", ".join(f"{k} {val:.1f}" for k, val in periodic.levels_db().items())
            )
        if self.time_series is not None:
            rec = self.test.recording
            out.append(
                f"wrote {self.time_series}: {len(rec.channels)} channels × {len(rec)} samples at {rec.fs_hz:g} Hz"
            )
        return out


def measure_to_file(
    axis: Axis,
    *,
    out: str | Path,
    time_series: str | Path | None = None,
    axes_file: str | Path | None = None,
    model: Literal["two-inertia", "four-dof"] | None = None,
    hidden: Sequence[Effect | str] = (),
    excitation: Excitation = "random",
    amplitude_pct: float = 20.0,
    duration_s: float = 60.0,
    fs_hz: float = 2000.0,
    seed: int = 0,
    output: str = "motor-velocity",
    f_max_hz: float = 200.0,
    nperseg: int = 4096,
    period_samples: int = 4096,
    grid: Grid = "full",
    closed_loop: Controller | str | None = None,
    excite: Excite = "current",
    amplitude_rad_s: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> MeasureJob:
    """:func:`simulate_test`, its FRF written to *out* and its recording to *time_series*.

    *out* is FRF CSV, or UFF58 for ``.uff``/``.unv`` (:func:`~drivefreq.measure.write_frf`);
    *time_series* is ``.csv``, ``.npz``, ``.mat``, ``.uff`` or ``.unv``
    (:func:`~drivefreq.measure.write_recording`). Both output paths are
    checked before the simulation and before either is written
    (:func:`drivefreq._files.check_outputs`: the suffix of *time_series*,
    two different files, neither *axes_file* — the user's axes file the
    axis came from, an input).

    Raises
    ------
    ParameterError
        A bad option or output path.
    """
    check_outputs(
        {"out": out, "time_series": time_series}, inputs=[axes_file], suffixes={"time_series": RECORDING_SUFFIXES}
    )
    test = simulate_test(
        axis,
        model=model,
        hidden=hidden,
        excitation=excitation,
        amplitude_pct=amplitude_pct,
        duration_s=duration_s,
        fs_hz=fs_hz,
        seed=seed,
        output=output,
        f_max_hz=f_max_hz,
        nperseg=nperseg,
        period_samples=period_samples,
        grid=grid,
        closed_loop=closed_loop,
        excite=excite,
        amplitude_rad_s=amplitude_rad_s,
        progress=progress,
    )
    inputs = [axes_file] if axes_file is not None else []
    written = write_frf(test.frf, out, inputs=inputs)
    series = None if time_series is None else write_recording(test.recording, time_series, inputs=inputs)
    return MeasureJob(test=test, out=written, time_series=series)
