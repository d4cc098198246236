"""The simulated test rig: drive a plant with an excitation, record sensor channels.

Plants
------
- any drivefreq linear model (a :class:`~drivefreq.models._base.LinearModel`:
  ``matrices`` = (A, B, C, D), ``inputs``, ``outputs``), also wrapped in
  :class:`~drivefreq.models.WithEffects`;
- any continuous python-control LTI system (its signal labels must be
  quantity names, or name the outputs with ``plant_outputs``);
- any :class:`TimeDomainPlant` (the nonlinear drive of the describing-function
  work plugs in here).

With ``loop=`` (a :class:`~drivefreq.measure.closed_loop.ClosedLoop`) the
rig runs a closed-loop test of a linear plant: the drive's velocity
controller closed around it, the excitation added at the current command or
the velocity reference (:mod:`drivefreq.measure.closed_loop`).

Linear plants are simulated exactly for the command's first-order hold, with
hidden effects, sensor dynamics and the anti-alias filter composed in
continuous time (:func:`drivefreq.lti.simulate_foh`). A time delay is exact:
integer-sample shift plus an exact fractional part.

Hidden effects (``hidden=``, the linear effects of
:mod:`drivefreq.models.effects`) go into the *truth* plant's current path,
so users can make data with a known answer. The measured current sees the
delay and the current-loop lag (it is the motor's current), not a
structural mode.

The time-domain plant protocol
------------------------------
::

    class TimeDomainPlant(Protocol):
        outputs: tuple[str, ...]     # quantity names it produces, e.g. ("motor-velocity", "current")
        def simulate(self, current_a: np.ndarray, *, fs_hz: float) -> dict[str, np.ndarray]: ...

``simulate`` receives the current command sampled at ``fs_hz`` and returns,
for each name in ``outputs``, an array of the same length sampled at the
same instants. The command is the piecewise-linear (first-order-hold)
interpolation of the samples, ramping from 0 at ``t = -1/fs_hz``; the plant
is at rest before that (the convention of the linear simulation, so linear
and nonlinear results agree). A ``current`` output, if present, is used as
the measured current (e.g. after a current limiter). For such plants, hidden
effects filter the command before ``simulate`` and the sensor filters act
on the returned samples, both through the same hold (exact at the samples
only for piecewise-linear signals; the error is that of the hold, e.g.
−0.02 dB at 50 Hz for fs = 2 kHz).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .. import _validate as v
from .. import lti, quantities
from ..chain import Lowpass, SensorElement, format_sensor_chain
from ..errors import ParameterError
from ..frf import FRF
from ..models.effects import Effect, format_effect
from .closed_loop import ClosedLoop
from .excitation import Excitation, as_generator
from .plants import _adapt, _chain_to, _current_path, _CurrentPath, _identity, _Linear, butterworth
from .recording import Recording
from .sensors import Accelerometer, CurrentSensor, Sensor, Tachometer, _name

__all__ = ["TimeDomainPlant", "Rig"]


@runtime_checkable
class TimeDomainPlant(Protocol):
    """A plant simulated in the time domain (module docstring for the contract)."""

    outputs: tuple[str, ...]

    def simulate(self, current_a: np.ndarray, *, fs_hz: float) -> dict[str, np.ndarray]:
        """Outputs (quantity name → samples, same length) for the FOH command *current_a*."""
        ...


@dataclass(frozen=True, kw_only=True, eq=False)
class Rig:
    """A test rig around a plant.

    Parameters
    ----------
    plant : LinearModel, WithEffects, control.LTI or TimeDomainPlant
        The truth plant (module docstring).
    sensors : tuple of CurrentSensor, Tachometer, Accelerometer
        The recorded channels besides the command (default: a noise-free
        tachometer). Names must be unique.
    hidden : tuple of Effect
        Linear effects added to the truth plant's current path.
    input : str
        The plant input the command drives (default ``current``; hidden
        effects need ``current``).
    command_name : str
        Channel name of the recorded command (default ``i_cmd``).
    anti_alias_hz : float, optional
        Corner of an analog Butterworth anti-alias filter on every sensor
        channel (not on the digital command), below ``fs/2``.
    anti_alias_order : int
        Its order (default 4).
    plant_outputs : tuple of str, optional
        Quantity names of a python-control system's outputs.
    loop : ClosedLoop, optional
        The drive's velocity loop, closed around a linear plant for a
        closed-loop test (:mod:`drivefreq.measure.closed_loop`); None: open loop.
    """

    plant: Any
    sensors: tuple[Sensor, ...] = field(default_factory=lambda: (Tachometer(),))
    hidden: tuple[Effect, ...] = ()
    input: str = "current"
    command_name: str = "i_cmd"
    anti_alias_hz: float | None = None
    anti_alias_order: int = 4
    plant_outputs: tuple[str, ...] | None = None
    loop: ClosedLoop | None = None
    # derived in __post_init__
    _target: _Linear | TimeDomainPlant = field(init=False, repr=False)
    _path: _CurrentPath = field(init=False, repr=False)
    _effects: tuple[Effect, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        quantities.check_input(self.input)
        _name(self.command_name)
        sensors = tuple(self.sensors)
        for s in sensors:
            if not isinstance(s, (CurrentSensor, Tachometer, Accelerometer)):
                raise ParameterError(
                    f"sensors must be CurrentSensor, Tachometer or Accelerometer, got {type(s).__name__}"
                )
        names = [self.command_name] + [s.name for s in sensors]
        if len(set(names)) != len(names):
            raise ParameterError(f"channel names must be unique, got {names}")
        hidden = tuple(self.hidden)
        for e in hidden:
            if not isinstance(e, Effect):
                raise ParameterError(f"hidden must hold Effect objects, got {type(e).__name__}")
        target, effects = _adapt(self.plant, self.input, self.plant_outputs)
        if (effects or hidden) and self.input != "current":
            raise ParameterError(f"hidden effects sit in the current path; input={self.input!r} cannot take them")
        if self.anti_alias_hz is not None:
            butterworth(self.anti_alias_order, self.anti_alias_hz)
        object.__setattr__(self, "sensors", sensors)
        object.__setattr__(self, "hidden", hidden)
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_path", _current_path(effects + hidden))
        object.__setattr__(self, "_effects", effects + hidden)
        if self.loop is not None:
            if not isinstance(self.loop, ClosedLoop):
                raise ParameterError(
                    f"loop must be a ClosedLoop or None, got {type(self.loop).__name__}", parameter="loop"
                )
            self.loop.check(self)

    # ------------------------------------------------------------ structure
    @property
    def is_linear(self) -> bool:
        """True for linear plants (exact simulation, :meth:`response` available)."""
        return isinstance(self._target, _Linear)

    def _sensor(self, name: str) -> Sensor:
        for s in self.sensors:
            if s.name == name:
                return s
        raise ParameterError(f"no sensor {name!r}; the rig has {', '.join(s.name for s in self.sensors)}")

    def _aa(self) -> lti.SingleInputSS | None:
        if self.anti_alias_hz is None:
            return None
        return lti.rational_ss(*butterworth(self.anti_alias_order, self.anti_alias_hz))

    def sensor_chain(self, sensor: str) -> tuple[SensorElement, ...]:
        """The dynamics between the plant's quantity and the channel *sensor*: the sensor's own (the
        accelerometer's leaky integrations), then the anti-alias filter."""
        aa = () if self.anti_alias_hz is None else (Lowpass(f_hz=self.anti_alias_hz, order=self.anti_alias_order),)
        return self._sensor(sensor).chain() + aa

    @property
    def _linear(self) -> _Linear:
        """The linear plant (the callers run on linear plants only, :attr:`is_linear`)."""
        assert isinstance(self._target, _Linear), "a linear plant (the caller checks is_linear)"
        return self._target

    def _row(self, quantity: str) -> lti.SingleInputSS:
        """The plant's response from the command to *quantity* (a native output or a derivative of one)."""
        lin = self._linear
        i, n = lti.output_row(lin.names, quantity, owner=f"{lin.structure} plant")
        row = lti.SingleInputSS(lin.core.a, lin.core.b, lin.core.c[i : i + 1], lin.core.d[i : i + 1])
        return lti.with_derivative(row, n, what=f"output {quantity!r}")

    def _signal_system(self, sensor: Sensor) -> lti.SingleInputSS:
        """Continuous system from the command to the sensor's noise-free reading (linear plants)."""
        path: _CurrentPath = self._path
        lin = self._linear
        if isinstance(sensor, CurrentSensor):
            if "current" in lin.names:
                sig = _chain_to([path.prefilter], self._row("current"))
            else:
                sig = path.lag or _identity()
        elif isinstance(sensor, Tachometer):
            sig = _chain_to([path.prefilter], self._row("motor-velocity"))
        else:
            acc = self._row(f"{sensor.location}-acceleration")
            sig = _chain_to([path.prefilter, acc], lti.rational_ss(*sensor.integrator()))
        aa = self._aa()
        return sig if aa is None else lti.series(sig, aa)

    def response(self, f_hz: Any, *, sensor: str) -> FRF:
        """Noise-free continuous response from the command to a sensor's reading.

        Includes hidden effects, the delay, the sensor's dynamics (leaky
        integrators) and the anti-alias filter (:meth:`sensor_chain`), not the
        hold's ``sinc²(f/fs)``; in closed loop also the controller's
        current-loop lag and delay, which lie between the current command and
        the plant (what the three-channel estimate from the command
        measures). Linear plants only.
        """
        if not self.is_linear:
            raise ParameterError("response() needs a linear plant; a time-domain plant has no transfer function")
        s = self._sensor(sensor)
        f = v.frequencies_hz("f_hz", f_hz)
        h = self._signal_system(s).response(f)[0] * np.exp(-2j * np.pi * f * self._path.delay_s)
        if self.loop is not None:
            c = self.loop.controller
            h = h * c.filters_response(f) / np.prod([n.response(f) for n in c.notches], axis=0)
        return FRF(f_hz=f, h=h, input=self.input, output=s.quantity, metadata={"source": f"rig:{self._structure()}"})

    def _structure(self) -> str:
        base = self._target.structure if isinstance(self._target, _Linear) else type(self._target).__name__
        return "+".join([base] + [e.name for e in self._effects])

    # ------------------------------------------------------------ simulation
    def run(
        self,
        excitation: Excitation,
        *,
        rng: np.random.Generator | int,
        progress: Callable[[int, int], None] | None = None,
    ) -> Recording:
        """Drive the plant with *excitation* and record the command and every sensor.

        Parameters
        ----------
        excitation : Excitation
            The command (its ``quantity`` must be the rig's ``input``); in
            closed loop the excitation (quantity ``current`` or
            ``velocity-command``, as the loop's excitation point says).
        rng : numpy.random.Generator or int
            Source of the sensor noise (drawn sensor by sensor, in order; ``_draw_noise``).
        progress : callable, optional
            Called as ``progress(done, total)`` (samples simulated over all sensors).

        Returns
        -------
        Recording
            Channels ``command_name`` and one per sensor, with quantities and
            metadata (plant, hidden effects, excitation design, seed, the
            command's hold, each sensor's chain as ``sensor_chain.<channel>``);
            in closed loop also the excitation (``loop.reference_name``), and
            the loop in the metadata.
        """
        if not isinstance(excitation, Excitation):
            raise ParameterError(f"excitation must be an Excitation, got {type(excitation).__name__}")
        wanted = self.input if self.loop is None else self.loop.excitation_quantity
        if excitation.quantity != wanted:
            where = "the rig's input is" if self.loop is None else f"the loop excites {self.loop.excite!r}:"
            raise ParameterError(f"the excitation drives {excitation.quantity!r} but {where} {wanted!r}")
        gen = as_generator(rng)
        fs = excitation.fs_hz
        if self.anti_alias_hz is not None and self.anti_alias_hz >= fs / 2:
            raise ParameterError(f"anti_alias_hz={self.anti_alias_hz!r} must be below fs/2={fs / 2!r} Hz")
        cmd = excitation.values
        noise = self._draw_noise(gen, cmd.size)
        total = max(1, len(self.sensors)) * cmd.size
        if self.loop is not None:
            total = cmd.size * ((2 if self.loop.feedback in noise else 1) + len(self.sensors))  # as simulate()
            signals = self.loop.simulate(self, cmd, noise.get(self.loop.feedback), fs_hz=fs, progress=progress)
            channels = {self.loop.reference_name: cmd, self.command_name: signals[self.command_name]}
            qty = {self.loop.reference_name: self.loop.excitation_quantity, self.command_name: "current"}
        else:
            signals = (
                self._simulate_linear(cmd, fs, progress) if self.is_linear else self._simulate_time_domain(cmd, fs)
            )
            channels = {self.command_name: cmd}
            qty = {self.command_name: self.input}
        for s in self.sensors:
            reading = s.finish(signals[s.name], noise.get(s.name), fs_hz=fs)
            reading.setflags(write=False)  # a new array of the rig's own: the Recording keeps it, no copy
            channels[s.name] = reading
            qty[s.name] = s.quantity
        if progress is not None:
            progress(total, total)
        meta = {f"excitation.{k}": val for k, val in excitation.metadata.items()}
        if excitation.quantity == "current" and self.loop is None:  # the current the plant sees: its RMS
            meta.setdefault("excitation.rms_a", repr(excitation.rms))  # (the design's, where it has one)
        else:
            meta.pop("excitation.rms_a", None)  # a velocity command's RMS, or not the plant's current
        meta.update(
            {
                "excitation": excitation.kind,
                "plant": self._structure(),
                "source": "simulated",
                # the rig drives the plant with the piecewise-linear interpolation of the command
                # samples (in closed loop too): an FRF from this channel carries the hold's sinc² (hold_factor)
                "command_channel": self.command_name,
                "command_hold": "first-order",
            }
        )
        for sensor in self.sensors:
            elements = self.sensor_chain(sensor.name)
            if elements:
                meta[f"sensor_chain.{sensor.name}"] = format_sensor_chain(elements)
        if self.loop is not None:
            meta.update(
                {
                    "controller": self.loop.controller.describe(),
                    "loop.excite": self.loop.excite,
                    "reference_channel": self.loop.reference_name,
                    "feedback_channel": self.loop.feedback,
                }
            )
        if self._effects:
            meta["hidden"] = "; ".join(format_effect(e) for e in self._effects)
        if isinstance(rng, (int, np.integer)):
            meta["seed"] = str(int(rng))
        return Recording(channels=channels, fs_hz=fs, quantities=qty, metadata=meta, source="simulated")

    def _simulate_linear(
        self, cmd: np.ndarray, fs: float, progress: Callable[[int, int], None] | None
    ) -> dict[str, np.ndarray]:
        out = {}
        n, total = cmd.size, len(self.sensors) * cmd.size
        for k, s in enumerate(self.sensors):
            out[s.name] = lti.simulate_foh(
                self._signal_system(s),
                cmd,
                fs_hz=fs,
                delay_s=self._path.delay_s,
                progress=None if progress is None else _offset(progress, k * n, total),
            )[0]
        return out

    def _simulate_time_domain(self, cmd: np.ndarray, fs: float) -> dict[str, np.ndarray]:
        plant = self._target
        assert not isinstance(plant, _Linear), "a time-domain plant (the caller checks is_linear)"
        path: _CurrentPath = self._path
        drive = cmd
        if path.prefilter is not None or path.delay_s:
            drive = lti.simulate_foh(path.prefilter or _identity(), cmd, fs_hz=fs, delay_s=path.delay_s)[0]
        raw = plant.simulate(drive, fs_hz=fs)
        produced = {}
        for name in plant.outputs:
            arr = np.array(raw.get(name) if isinstance(raw, dict) else None, dtype=float)
            if arr.shape != cmd.shape or not np.all(np.isfinite(arr)):
                raise ParameterError(
                    f"{type(plant).__name__}.simulate() must return a finite array of "
                    f"{cmd.size} samples for output {name!r}"
                )
            produced[name] = arr
        aa = self._aa()
        out = {}
        for s in self.sensors:
            if isinstance(s, CurrentSensor):
                if "current" in produced:
                    x = produced["current"]
                else:
                    x = lti.simulate_foh(path.lag or _identity(), cmd, fs_hz=fs, delay_s=path.delay_s)[0]
            elif isinstance(s, Tachometer):
                if "motor-velocity" not in produced:
                    raise ParameterError(
                        f"the tachometer needs 'motor-velocity'; the plant gives {', '.join(produced)}"
                    )
                x = produced["motor-velocity"]
            else:
                x = self._accel_from_samples(s, produced, fs)
            out[s.name] = x.copy() if aa is None else lti.simulate_foh(aa, x, fs_hz=fs)[0]
        return out

    @staticmethod
    def _accel_from_samples(s: Accelerometer, produced: dict[str, np.ndarray], fs: float) -> np.ndarray:
        num, den = s.integrator()
        m = s.integrations
        for order in (2, 1, 0):
            name = quantities.with_order(f"{s.location}-acceleration", order)
            if name in produced and 2 - order <= m:
                num_k = np.r_[num, np.zeros(2 - order)]  # times s^(2-order)
                return lti.simulate_foh(lti.rational_ss(num_k, den), produced[name], fs_hz=fs)[0]
        raise ParameterError(
            f"the accelerometer at {s.location!r} recording {s.record!r} needs "
            f"{s.location}-acceleration (or the velocity/angle it integrates from); the plant "
            f"gives {', '.join(produced)}"
        )

    def _draw_noise(self, gen: np.random.Generator, n: int) -> dict[str, np.ndarray]:
        """The white noise of each noisy sensor (standard deviation ``noise_sd``), drawn from *gen* sensor by
        sensor, in order; float32, as a noise sample needs no more."""
        out = {}
        for s in self.sensors:
            if s.noise_sd > 0:
                white = gen.standard_normal(n, dtype=np.float32)
                white *= np.float32(s.noise_sd)
                out[s.name] = white
        return out


def _offset(progress: Callable[[int, int], None], start: int, total: int) -> Callable[[int, int], None]:
    """*progress* of one part of a run: *start* of *total* samples are done before the part starts."""
    return lambda done, _: progress(start + done, total)
