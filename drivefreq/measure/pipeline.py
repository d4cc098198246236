"""Whole jobs: a simulated test of an axis, and an FRF from a recording.

These are what ``drivefreq measure`` and ``drivefreq frf`` run; the CLI only
parses options and prints.

Default sensors of :func:`simulate_test` (chosen, not from the paper; they
give coherence close to 1 away from anti-resonances at 20 % excitation on the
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

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from .. import quantities
from ..errors import DataError, ParameterError
from ..frf import FRF
from ..models.effects import Effect, format_effect
from .estimate import Estimator, Window, welch_frf
from .excitation import Excitation
from .periodic import PeriodicFRF, periodic_frf
from .quality import QualityReport
from .recording import Recording
from .rig import Rig
from .sensors import Accelerometer, CurrentSensor, Tachometer
from .signals import impact, multisine, periodic_chirp, random_noise

__all__ = ["SimulatedTest", "simulate_test", "RecordingFRF", "frf_from_recording", "resolve_quantity",
           "default_sensors"]

ExcitationKind = Literal["random", "multisine", "chirp", "impact"]

#: Width of the simulated hammer pulse, s (chosen: a hard tip, flat spectrum well past 200 Hz).
IMPACT_WIDTH_S = 0.002


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulatedTest:
    """Result of :func:`simulate_test`.

    Attributes
    ----------
    excitation : Excitation
    recording : Recording
    frf : FRF
        The estimate (commanded current → the chosen sensor).
    periodic : PeriodicFRF or None
        The full periodic result (multisine, chirp), with distortion levels.
    """

    excitation: Excitation
    recording: Recording
    frf: FRF
    periodic: PeriodicFRF | None


@dataclass(frozen=True, kw_only=True, eq=False)
class RecordingFRF:
    """Result of :func:`frf_from_recording`.

    Attributes
    ----------
    frf : FRF
        The estimate; metadata has the source, the channels, the method
        settings and the spike and dropout counts of the two channels used.
    quality : QualityReport
        Spikes and dropouts of every channel of the recording (checked
        against the periodic pattern for a periodic estimate).
    periodic : PeriodicFRF or None
        The full periodic result, for a periodic estimate.
    """

    frf: FRF
    quality: QualityReport
    periodic: PeriodicFRF | None


def default_sensors(axis: Any, *, structure: str) -> tuple[Any, ...]:
    """The rig's default sensors (module docstring) for an axis and model structure."""
    accel = (Accelerometer(location="wrist", record="acceleration", noise=0.05) if structure == "four-dof"
             else Accelerometer(location="load", record="angle", noise=0.5))
    return (CurrentSensor(noise_a=0.002 * axis.current_limit_a), Tachometer(noise_rad_s=0.05), accel)


def _plant(axis: Any, model: str | None) -> Any:
    if model is None or model == axis.model.structure:
        return axis.model
    if model == "two-inertia":
        raise ParameterError(f"axis {axis.name!r} is a {axis.model.structure} axis; model='two-inertia' needs a "
                             "resonant axis")
    if model == "four-dof":
        from ..models import four_dof_for_axis

        return four_dof_for_axis(axis.name)
    raise ParameterError(f"model={model!r} must be 'two-inertia' or 'four-dof'")


def simulate_test(axis: Any, *, model: Literal["two-inertia", "four-dof"] | None = None,
                  hidden: Sequence[Effect] = (), excitation: ExcitationKind = "random",
                  amplitude_pct: float = 20.0, duration_s: float = 60.0, fs_hz: float = 2000.0, seed: int = 0,
                  output: str = "motor-velocity", f_max_hz: float = 200.0, nperseg: int = 4096,
                  period_samples: int = 4096, grid: Literal["full", "odd", "odd-odd"] = "full",
                  progress: Callable[[int, int], None] | None = None) -> SimulatedTest:
    """Simulate a frequency-response test of *axis* and estimate its FRF.

    Parameters
    ----------
    axis : Axis
        The axis (its model and current limit).
    model : {"two-inertia", "four-dof"}, optional
        The truth model; default the axis's own.
    hidden : sequence of Effect
        Effects hidden in the truth plant.
    excitation : {"random", "multisine", "chirp", "impact"}
        Random: Welch H1 with ``nperseg``-sample Hann segments. Multisine
        (full grid, random phases) and periodic chirp: the per-period
        estimator with periods of ``period_samples``, the first period
        dropped (transient). Impact: current pulses of 2 ms every
        ``nperseg`` samples, H1 with boxcar segments, one impact each.
    amplitude_pct : float
        Excitation level, % of the axis's current limit (RMS for random,
        peak otherwise).
    duration_s : float
        Record length in s (``round(duration_s·fs_hz)`` samples; periodic
        signals use the whole periods that fit, at least 3).
    fs_hz : float
        Sample rate in Hz.
    seed : int
        Seeds both the excitation and the sensor noise.
    output : str
        ``motor-velocity`` (tachometer), ``current`` (measured current) or
        the accelerometer's quantity.
    f_max_hz : float
        Upper edge of the excitation band (below ``fs_hz/2``).
    nperseg, period_samples : int
        Segment length (random, impact) and period length (multisine, chirp).
    grid : {"full", "odd", "odd-odd"}
        Excited lines of the multisine.
    progress : callable, optional
        ``progress(done, total)`` of the simulation.

    Returns
    -------
    SimulatedTest
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    n = int(round(v.positive("duration_s", duration_s, unit="s") * fs))
    v.choice("excitation", excitation, ("random", "multisine", "chirp", "impact"))
    plant = _plant(axis, model)
    structure = getattr(plant, "structure", "")
    rig = Rig(plant=plant, sensors=default_sensors(axis, structure=structure), hidden=tuple(hidden))
    sensor = next((s for s in rig.sensors if s.quantity == output), None)
    if sensor is None:
        raise ParameterError(f"output={output!r} is not measured; the rig records "
                             f"{', '.join(s.quantity for s in rig.sensors)}")
    level = {"amplitude_pct": amplitude_pct, "current_limit_a": axis.current_limit_a}
    seeds = np.random.SeedSequence(int(seed)).spawn(2)
    rng_exc, rng_noise = (np.random.default_rng(s) for s in seeds)
    f_lo = fs / (period_samples if excitation in ("multisine", "chirp") else nperseg)
    if excitation == "random":
        if v.positive_int("nperseg", nperseg, minimum=8) > n:      # before the simulation, not after it
            raise ParameterError(f"nperseg={nperseg} > the record's {n} samples (duration_s={duration_s!r} at "
                                 f"fs_hz={fs:g}); drivefreq does not pad: choose a shorter segment")
        exc = random_noise(fs_hz=fs, n_samples=n, f_lo_hz=0.0, f_hi_hz=f_max_hz, rng=rng_exc, **level)
    elif excitation == "impact":
        count = n // v.positive_int("nperseg", nperseg, minimum=8)
        if count < 2:
            raise ParameterError(f"duration_s={duration_s!r} holds {count} impact intervals of nperseg={nperseg}; "
                                 "at least 2 are needed")
        exc = impact(fs_hz=fs, n_impacts=count, interval_samples=nperseg, width_s=IMPACT_WIDTH_S, **level)
    else:
        p = v.positive_int("period_samples", period_samples, minimum=8)
        reps = n // p
        if reps < 3:
            raise ParameterError(f"duration_s={duration_s!r} holds {reps} periods of period_samples={p}; at least "
                                 "3 are needed (one is dropped as transient)")
        if excitation == "multisine":
            exc = multisine(fs_hz=fs, period_samples=p, n_periods=reps, f_lo_hz=f_lo, f_hi_hz=f_max_hz,
                            grid=grid, rng=rng_exc, **level)
        else:
            exc = periodic_chirp(fs_hz=fs, period_samples=p, n_periods=reps, f_lo_hz=f_lo, f_hi_hz=f_max_hz,
                                 **level)
    rec = rig.run(exc, rng=rng_noise, progress=progress)
    meta = {"source": "simulated", "axis": axis.name, "model": structure, "excitation": excitation,
            "amplitude_pct": repr(float(amplitude_pct)), "seed": str(int(seed)), "fs_hz": repr(fs),
            "duration_s": repr(exc.duration_s), "sensor": sensor.name,
            # what a comparison with a model needs to know about the test (drivefreq.analysis):
            # the level in amperes, the excitation band, and the rig's first-order hold of the command
            "current_limit_a": repr(float(axis.current_limit_a)), "command_hold": "first-order"}
    if excitation == "random":
        meta.update(excitation_f_lo_hz="0.0", excitation_f_hi_hz=repr(float(f_max_hz)))
    if rig.hidden:
        meta["hidden"] = ";".join(format_effect(e) for e in rig.hidden)
    periodic = None
    u, y = rec.channel(rig.command_name), rec.channel(sensor.name)
    if excitation in ("multisine", "chirp"):
        periodic = periodic_frf(u, y, fs_hz=fs, period_samples=exc.period_samples, drop_periods=1,
                                excited_lines=exc.excited_lines if excitation == "multisine" else None,
                                output=sensor.quantity, metadata=meta)
        frf = periodic.frf
    elif excitation == "impact":
        frf = welch_frf(u, y, fs_hz=fs, nperseg=nperseg, noverlap=0, window="boxcar", detrend="none",
                        f_lo_hz=fs / nperseg, f_hi_hz=f_max_hz, output=sensor.quantity, metadata=meta)
    else:
        frf = welch_frf(u, y, fs_hz=fs, nperseg=nperseg, f_hi_hz=f_max_hz, output=sensor.quantity, metadata=meta)
    return SimulatedTest(excitation=exc, recording=rec, frf=frf, periodic=periodic)


def resolve_quantity(rec: Recording, channel: str, given: str | None, *, role: Literal["input", "output"]) -> str:
    """The quantity of *channel*: *given* (a full name, or for outputs a kind), else the recording's.

    A bare kind ``angle|velocity|acceleration`` takes the location of the
    quantity the recording states for the channel, else ``motor``.
    """
    known = rec.quantity(channel)
    if given is None:
        if known is not None:
            return known
        if role == "input":
            return "current"
        raise DataError(f"{rec.source or 'the recording'}: channel {channel!r} has no stated quantity; say what it "
                        "records (output_quantity / --output-quantity angle|velocity|acceleration or e.g. load-angle)")
    if role == "input":
        return quantities.check_input(given, what="input_quantity")
    if given in ("angle", "velocity", "acceleration", "displacement"):
        loc = quantities.location(known) if known is not None and known not in quantities.INPUTS else None
        base = f"{loc or 'motor'}-acceleration"
        order = {"angle": 0, "displacement": 0, "velocity": 1, "acceleration": 2}[given]
        return quantities.with_order(base, order)
    return quantities.check_output(given, what="output_quantity")


def frf_from_recording(rec: Recording, *, input: str, output: str, input_quantity: str | None = None,
                       output_quantity: str | None = None, period_samples: int | None = None,
                       drop_periods: int = 0, nperseg: int = 4096, noverlap: int | None = None,
                       estimator: Estimator = "H1", window: Window = "hann",
                       f_lo_hz: float | None = None, f_hi_hz: float | None = None,
                       progress: Callable[[int, int], None] | None = None) -> RecordingFRF:
    """FRF between two channels of a recording, with the recording's quality report.

    Periodic estimator when ``period_samples`` is given (``drop_periods``
    dropped), else Welch (``nperseg``, ``noverlap``, ``window``,
    ``estimator``). Channel names may carry a leading ``-`` (sign flip).
    ``f_lo_hz``/``f_hi_hz`` limit the lines of ``frf`` to a band (default:
    all lines; the periodic result keeps all its lines).

    Returns
    -------
    RecordingFRF
    """
    q_in = resolve_quantity(rec, input, input_quantity, role="input")
    q_out = resolve_quantity(rec, output, output_quantity, role="output")
    report = rec.quality(period_samples=period_samples, skip_periods=drop_periods)
    meta = {"source": rec.source or "recording", "input_channel": input, "output_channel": output}
    for key in ("amplitude_pct", "excitation.amplitude_pct"):
        if key in rec.metadata:
            meta["amplitude_pct"] = rec.metadata[key]
    # what a comparison needs to know about a simulated test (drivefreq.analysis): the excitation's
    # level and band, and — for an FRF from the rig's command channel — its first-order hold
    for key in ("excitation.rms_a", "excitation.f_lo_hz", "excitation.f_hi_hz", "current_limit_a"):
        if key in rec.metadata:
            meta[key] = rec.metadata[key]
    cmd = rec.metadata.get("command_channel")
    if cmd is not None and Recording.split_sign(input)[0] == cmd and "command_hold" in rec.metadata:
        meta.update(command_hold=rec.metadata["command_hold"], fs_hz=repr(float(rec.fs_hz)))
    for role, spec in (("input", input), ("output", output)):
        cq = report[Recording.split_sign(spec)[0]]
        meta[f"quality.{role}"] = (f"{cq.spikes.size} spikes, {cq.missing.size} missing, "
                                   f"{cq.n_held_samples} held")
    u, y = rec.channel(input), rec.channel(output)
    if period_samples is not None:
        res = periodic_frf(u, y, fs_hz=rec.fs_hz, period_samples=period_samples, drop_periods=drop_periods,
                           input=q_in, output=q_out, metadata=meta)
        frf = res.frf
        if f_lo_hz is not None or f_hi_hz is not None:
            frf = frf.between(0.0 if f_lo_hz is None else f_lo_hz, frf.f_hz[-1] if f_hi_hz is None else f_hi_hz)
        return RecordingFRF(frf=frf, quality=report, periodic=res)
    frf = welch_frf(u, y, fs_hz=rec.fs_hz, nperseg=nperseg, noverlap=noverlap, window=window,
                    estimator=estimator, input=q_in, output=q_out, f_lo_hz=f_lo_hz, f_hi_hz=f_hi_hz,
                    metadata=meta, progress=progress)
    return RecordingFRF(frf=frf, quality=report, periodic=None)
