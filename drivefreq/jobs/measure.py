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
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .. import _validate as v
from .._files import check_output_path
from ..errors import ParameterError
from ..measure import Accelerometer, CurrentSensor, Rig, SimulatedTest, Tachometer, run_test, write_frf
from ..measure import write_recording
from ..models import Axis
from ..models.effects import Effect
from .axes import axis_model, linear_effects
from .frf import frf_summary

__all__ = ["default_sensors", "simulate_test", "MeasureJob", "measure_to_file"]

Excitation = Literal["random", "multisine", "chirp", "impact"]
Grid = Literal["full", "odd", "odd-odd"]


def default_sensors(axis: Axis, *, structure: str) -> tuple[Any, ...]:
    """The rig's default sensors (module docstring) for *axis* and the truth model's *structure*."""
    accel = (Accelerometer(location="wrist", record="acceleration", noise=0.05) if structure == "four-dof"
             else Accelerometer(location="load", record="angle", noise=0.5))
    return (CurrentSensor(noise_a=0.002 * axis.current_limit_a), Tachometer(noise_rad_s=0.05), accel)


def simulate_test(axis: Axis, *, model: Literal["two-inertia", "four-dof"] | None = None,
                  hidden: Sequence[Effect | str] = (), excitation: Excitation = "random",
                  amplitude_pct: float = 20.0, duration_s: float = 60.0, fs_hz: float = 2000.0, seed: int = 0,
                  output: str = "motor-velocity", f_max_hz: float = 200.0, nperseg: int = 4096,
                  period_samples: int = 4096, grid: Grid = "full",
                  progress: Callable[[int, int], None] | None = None) -> SimulatedTest:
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
        the accelerometer's quantity (module docstring).
    progress : callable, optional
        ``progress(done, total)`` of the simulation.

    Returns
    -------
    SimulatedTest
    """
    effects = linear_effects("hidden", hidden)
    if model is not None:
        v.choice("model", model, ("two-inertia", "four-dof"))
    plant = axis_model(axis, model)
    rig = Rig(plant=plant, sensors=default_sensors(axis, structure=plant.structure), hidden=effects)
    return run_test(rig, current_limit_a=axis.current_limit_a, excitation=excitation, amplitude_pct=amplitude_pct,
                    duration_s=duration_s, fs_hz=fs_hz, seed=seed, output=output, f_max_hz=f_max_hz,
                    nperseg=nperseg, period_samples=period_samples, grid=grid,
                    metadata={"axis": axis.name, "model": plant.structure}, progress=progress)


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
        periodic = self.test.periodic
        if periodic is not None and periodic.nonexcited is not None:
            out.append("  non-excited lines (dB re excited output): "
                       + ", ".join(f"{k} {val:.1f}" for k, val in periodic.levels_db().items()))
        if self.time_series is not None:
            rec = self.test.recording
            out.append(f"wrote {self.time_series}: {len(rec.channels)} channels × {len(rec)} samples at "
                       f"{rec.fs_hz:g} Hz")
        return out


def measure_to_file(axis: Axis, *, out: str | Path, time_series: str | Path | None = None,
                    model: Literal["two-inertia", "four-dof"] | None = None, hidden: Sequence[Effect | str] = (),
                    excitation: Excitation = "random", amplitude_pct: float = 20.0, duration_s: float = 60.0,
                    fs_hz: float = 2000.0, seed: int = 0, output: str = "motor-velocity", f_max_hz: float = 200.0,
                    nperseg: int = 4096, period_samples: int = 4096, grid: Grid = "full",
                    progress: Callable[[int, int], None] | None = None) -> MeasureJob:
    """:func:`simulate_test`, its FRF written to *out* (FRF CSV) and its recording to *time_series*.

    The output paths are checked before the simulation (*time_series*:
    ``.csv``, ``.npz`` or ``.mat``, another file than *out*).

    Raises
    ------
    ParameterError
        A bad option or output path.
    """
    check_output_path(out)
    if time_series is not None:
        check_output_path(time_series, inputs=[out])
        if Path(os.path.abspath(time_series)) == Path(os.path.abspath(out)):
            raise ParameterError(f"time_series={str(time_series)!r} is the same file as out={str(out)!r}; give "
                                 "two file names", parameter="time_series")
    test = simulate_test(axis, model=model, hidden=hidden, excitation=excitation, amplitude_pct=amplitude_pct,
                         duration_s=duration_s, fs_hz=fs_hz, seed=seed, output=output, f_max_hz=f_max_hz,
                         nperseg=nperseg, period_samples=period_samples, grid=grid, progress=progress)
    written = write_frf(test.frf, out)
    series = None if time_series is None else write_recording(test.recording, time_series)
    return MeasureJob(test=test, out=written, time_series=series)
