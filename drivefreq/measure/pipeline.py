"""A simulated test on the rig, and an FRF from a recording: the measurements behind the jobs.

:func:`run_test` excites a :class:`~drivefreq.measure.Rig` with one of the
test signals, records it and estimates the FRF; :func:`frf_from_recording`
estimates the FRF between two channels of a :class:`Recording` and reports
the recording's spikes and dropouts. Which plant and sensors an axis's test
uses is the job's choice (:func:`drivefreq.jobs.simulate_test`).

A closed-loop test (a rig with a :class:`~drivefreq.measure.closed_loop.ClosedLoop`)
and a recording with a ``reference`` channel are estimated with the
excitation as the reference (:mod:`.closed_loop_frf`: the three-channel
FRF and, on request, the loop's S and T).

Each rule of a test's options is checked once, here or in the estimator it
belongs to (:func:`~drivefreq.measure.welch_frf`,
:func:`~drivefreq.measure.periodic_frf`); an estimator's error is prefixed
with the record it is about (the recording's file, or the simulated record's
length), so that it reads in the caller's terms.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Literal, NotRequired, TypedDict

import numpy as np

from .. import _validate as v
from .. import quantities
from ..chain import EXCITATION_KINDS, MeasurementChain, parse_sensor_chain
from ..errors import DataError, ParameterError
from ..frf import FRF
from ..models.effects import format_effect
from .closed_loop import excitation_point
from .closed_loop_frf import LoopFRFs, loop_frfs, three_channel_frf, three_channel_periodic_frf
from .estimate import Detrend, Estimator, Window, welch_frf
from .excitation import Excitation
from .periodic import PeriodicFRF, periodic_frf
from .quality import QualityReport
from .recording import Recording
from .rig import Rig
from .signals import impact, multisine, periodic_chirp, random_noise

__all__ = ["SimulatedTest", "run_test", "RecordingFRF", "frf_from_recording", "resolve_quantity", "recording_chain"]

ExcitationKind = Literal["random", "multisine", "chirp", "impact"]

#: Width of the simulated hammer pulse, s (chosen: a hard tip, flat spectrum well past 200 Hz).
IMPACT_WIDTH_S = 0.002


class _Level(TypedDict, total=False):
    """The level of a test signal (:mod:`.signals`): a percentage of the current limit, or an amplitude."""

    amplitude_a: float
    amplitude_pct: float
    current_limit_a: float
    quantity: str


class _PeriodicOptions(TypedDict):
    """The options :func:`periodic_frf` and :func:`three_channel_periodic_frf` share."""

    fs_hz: float
    period_samples: int
    drop_periods: int
    excited_lines: NotRequired[np.ndarray | None]


class _WelchOptions(TypedDict):
    """The options :func:`welch_frf` and :func:`three_channel_frf` share."""

    fs_hz: float
    nperseg: int
    noverlap: NotRequired[int | None]
    window: NotRequired[Window]
    detrend: NotRequired[Detrend]
    f_lo_hz: NotRequired[float | None]
    f_hi_hz: float | None


class _Quantities(TypedDict):
    """The input and output quantities of an estimate."""

    input: str
    output: str


@dataclass(frozen=True, kw_only=True, eq=False)
class SimulatedTest:
    """Result of :func:`run_test`.

    Attributes
    ----------
    excitation : Excitation
    recording : Recording
    frf : FRF
        The estimate (commanded current → the chosen sensor).
    periodic : PeriodicFRF or None
        The full periodic result (multisine, chirp), with distortion levels.
    loop : LoopFRFs or None
        A closed-loop test's sensitivity and complementary sensitivity.
    """

    excitation: Excitation
    recording: Recording
    frf: FRF
    periodic: PeriodicFRF | None
    loop: LoopFRFs | None = None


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
    loop : LoopFRFs or None
        The loop's S and T, when asked for (``loop_functions=True``).
    """

    frf: FRF
    quality: QualityReport
    periodic: PeriodicFRF | None
    loop: LoopFRFs | None = None


@contextmanager
def _about(record: str) -> Iterator[None]:
    """An estimator's error, prefixed with the *record* it is about."""
    try:
        yield
    except (ParameterError, DataError) as exc:
        raise exc.reworded(f"{record}: {exc}") from None


def run_test(
    rig: Rig,
    *,
    current_limit_a: float,
    excitation: ExcitationKind = "random",
    amplitude_pct: float = 20.0,
    duration_s: float = 60.0,
    fs_hz: float = 2000.0,
    seed: int = 0,
    output: str = "motor-velocity",
    f_max_hz: float = 200.0,
    nperseg: int = 4096,
    period_samples: int = 4096,
    grid: Literal["full", "odd", "odd-odd"] = "full",
    amplitude_rad_s: float | None = None,
    metadata: Mapping[str, str] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimulatedTest:
    """Excite *rig* with a test signal, record it and estimate the FRF commanded current → *output*.

    Parameters
    ----------
    rig : Rig
        The plant, its hidden effects and its sensors; with a ``loop``, a
        closed-loop test (the FRF is then the three-channel estimate with the
        excitation as the reference, :func:`~drivefreq.measure.three_channel_frf`,
        and :attr:`SimulatedTest.loop` holds S and T).
    current_limit_a : float
        The drive's current limit, A (the excitation level is a percentage of it).
    excitation : {"random", "multisine", "chirp", "impact"}
        Random: Welch H1 with ``nperseg``-sample Hann segments. Multisine
        (random phases) and periodic chirp: the per-period estimator with
        periods of ``period_samples``, the first period dropped (transient).
        Impact: current pulses of 2 ms every ``nperseg`` samples, H1 with
        boxcar segments, one impact each.
    amplitude_pct : float
        Excitation level, % of the current limit (RMS for random, peak otherwise).
    duration_s : float
        Record length in s (``round(duration_s·fs_hz)`` samples; periodic
        signals use the whole periods that fit, at least 3).
    fs_hz : float
        Sample rate in Hz.
    seed : int
        Seeds both the excitation and the sensor noise (integer >= 0).
    output : str
        The quantity of one of the rig's sensors.
    f_max_hz : float
        Upper edge of the excitation band, between 0 and ``fs_hz/2``.
    nperseg, period_samples : int
        Segment length (random, impact; >= 8) and period length (multisine,
        chirp; >= 8); both are checked whatever the excitation.
    grid : {"full", "odd", "odd-odd"}
        Excited lines of the multisine.
    amplitude_rad_s : float, optional
        Level of an excitation at the velocity reference of a closed loop
        (``loop.excite="reference"``), rad/s (RMS for random, peak
        otherwise); required there (``amplitude_pct`` is then not used), and
        only there.
    metadata : mapping, optional
        Provenance added after ``source`` (e.g. the axis and model names).
    progress : callable, optional
        ``progress(done, total)`` of the simulation.

    Returns
    -------
    SimulatedTest

    Raises
    ------
    ParameterError
        A bad option; an output the rig does not measure; a record too short
        for 2 impacts or 3 periods (checked before the simulation) or for one
        Welch segment; ``amplitude_rad_s`` missing for, or given without, an
        excitation at the velocity reference.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    n = int(round(v.positive("duration_s", duration_s, unit="s") * fs))
    v.positive("amplitude_pct", amplitude_pct, unit="%")
    if isinstance(f_max_hz, bool) or not (isinstance(f_max_hz, (int, float, np.number)) and 0 < f_max_hz < fs / 2):
        raise ParameterError(
            f"f_max_hz={f_max_hz!r} must be a finite frequency between 0 and fs_hz/2 = {fs / 2:g} Hz (Nyquist)",
            parameter="f_max_hz",
        )
    nper = v.positive_int("nperseg", nperseg, minimum=8)
    p = v.positive_int("period_samples", period_samples, minimum=8)
    v.positive_int("seed", seed, minimum=0)
    v.choice("excitation", excitation, ("random", "multisine", "chirp", "impact"))
    sensor = next((s for s in rig.sensors if s.quantity == output), None)
    if sensor is None:
        raise ParameterError(
            f"output={output!r} is not measured; the rig records {', '.join(s.quantity for s in rig.sensors)}",
            parameter="output",
        )
    loop = rig.loop
    at_reference = loop is not None and loop.excite == "reference"
    if at_reference and amplitude_rad_s is None:
        raise ParameterError(
            "an excitation at the velocity reference needs amplitude_rad_s (its level in rad/s; "
            "amplitude_pct is a percentage of the current limit)",
            parameter="amplitude_rad_s",
        )
    if amplitude_rad_s is not None and not at_reference:
        raise ParameterError(
            f"amplitude_rad_s={amplitude_rad_s!r} is the level of an excitation at the velocity "
            "reference of a closed loop; this test excites the current (amplitude_pct)",
            parameter="amplitude_rad_s",
        )
    record = f"duration_s={duration_s:g} at fs_hz={fs:g} is {n} samples"
    level: _Level
    if at_reference:
        level = {
            "amplitude_a": v.positive("amplitude_rad_s", amplitude_rad_s, unit="rad/s"),
            "quantity": "velocity-command",
        }
    else:
        level = {"amplitude_pct": amplitude_pct, "current_limit_a": current_limit_a}
    seeds = np.random.SeedSequence(int(seed)).spawn(2)
    rng_exc, rng_noise = (np.random.default_rng(s) for s in seeds)
    if excitation == "random":
        exc = random_noise(fs_hz=fs, n_samples=n, f_lo_hz=0.0, f_hi_hz=f_max_hz, rng=rng_exc, **level)
    elif excitation == "impact":
        count = n // nper
        if count < 2:
            raise ParameterError(
                f"{record}: {count} impact interval(s) of nperseg={nper}; at least 2 are needed", parameter="duration_s"
            )
        exc = impact(fs_hz=fs, n_impacts=count, interval_samples=nper, width_s=IMPACT_WIDTH_S, **level)
    else:
        reps = n // p
        if reps < 3:
            raise ParameterError(
                f"{record}: {reps} period(s) of period_samples={p}; at least 3 are needed (the "
                "first is dropped as transient)",
                parameter="duration_s",
            )
        if excitation == "multisine":
            exc = multisine(
                fs_hz=fs,
                period_samples=p,
                n_periods=reps,
                f_lo_hz=fs / p,
                f_hi_hz=f_max_hz,
                grid=grid,
                rng=rng_exc,
                **level,
            )
        else:
            exc = periodic_chirp(fs_hz=fs, period_samples=p, n_periods=reps, f_lo_hz=fs / p, f_hi_hz=f_max_hz, **level)
    rec = rig.run(exc, rng=rng_noise, progress=progress)
    meta = {
        "source": "simulated",
        **(metadata or {}),
        "excitation": excitation,
        **({"amplitude_rad_s": repr(float(amplitude_rad_s))} if amplitude_rad_s is not None else {}),
        "seed": str(int(seed)),
        "duration_s": repr(exc.duration_s),
        "sensor": sensor.name,
    }
    if rig.hidden:
        meta["hidden"] = ";".join(format_effect(e) for e in rig.hidden)
    if loop is not None:
        meta.update(
            {
                "controller": loop.controller.describe(),
                "loop.excite": loop.excite,
                "reference_channel": loop.reference_name,
            }
        )
    # what a comparison with a model needs to know about the test (drivefreq.analysis): the rig's first-order
    # hold of the command, the excitation's level and band, the current limit, the sensor's chain
    chain = recording_chain(rec, rig.command_name, sensor.name)
    chain = (chain or MeasurementChain()).replace(current_limit_a=float(current_limit_a))
    periodic = None
    u, y = rec.channel(rig.command_name), rec.channel(sensor.name)
    r = None if loop is None else rec.channel(loop.reference_name)
    periodic_kw: _PeriodicOptions = {
        "fs_hz": fs,
        "period_samples": p,
        "drop_periods": 1,
        "excited_lines": exc.excited_lines if excitation == "multisine" else None,
    }
    welch_kw: _WelchOptions = (
        {
            "fs_hz": fs,
            "nperseg": nper,
            "noverlap": 0,
            "window": "boxcar",
            "detrend": "none",
            "f_lo_hz": fs / nper,
            "f_hi_hz": f_max_hz,
        }
        if excitation == "impact"
        else {"fs_hz": fs, "nperseg": nper, "f_hi_hz": f_max_hz}
    )
    with _about(record):
        if excitation in ("multisine", "chirp"):
            periodic = (
                periodic_frf(u, y, output=sensor.quantity, metadata=meta, chain=chain, **periodic_kw)
                if r is None
                else three_channel_periodic_frf(
                    r, u, y, output=sensor.quantity, metadata=meta, chain=chain, **periodic_kw
                )
            )
            frf = periodic.frf
        elif r is None:
            frf = welch_frf(u, y, output=sensor.quantity, metadata=meta, chain=chain, **welch_kw)
        else:
            frf = three_channel_frf(r, u, y, output=sensor.quantity, metadata=meta, chain=chain, **welch_kw)
        functions = None
        if loop is not None:
            x = u if loop.excite == "current" else rec.channel(loop.feedback)
            q: _Quantities = {
                "input": loop.excitation_quantity,
                "output": "current" if loop.excite == "current" else "motor-velocity",
            }
            # T̂ = T·sinc² and Ŝ = 1 - T̂: no first-order hold of a command to model (closed_loop_frf), no sensor
            # chain of the command's (the excitation's level and band: the test's)
            loop_chain = chain.replace(command_hold=None, sensor_chain=())
            h_rx = (
                periodic_frf(r, x, **q, **periodic_kw, chain=loop_chain).frf
                if excitation in ("multisine", "chirp")
                else welch_frf(r, x, **q, **welch_kw, chain=loop_chain)
            )
            functions = loop_frfs(h_rx.replace(metadata={**meta, **h_rx.metadata}), excite=loop.excite)
    return SimulatedTest(excitation=exc, recording=rec, frf=frf, periodic=periodic, loop=functions)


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
        raise DataError(
            f"{rec.source or 'the recording'}: channel {channel!r} has no stated quantity; say what it "
            "records (output_quantity / --output-quantity angle|velocity|acceleration or e.g. load-angle)"
        )
    if role == "input":
        return quantities.check_input(given, what="input_quantity")
    if given in ("angle", "velocity", "acceleration", "displacement"):
        loc = quantities.location(known) if known is not None and known not in quantities.INPUTS else None
        base = f"{loc or 'motor'}-acceleration"
        order = {"angle": 0, "displacement": 0, "velocity": 1, "acceleration": 2}[given]
        return quantities.with_order(base, order)
    return quantities.check_output(given, what="output_quantity")


def frf_from_recording(
    rec: Recording,
    *,
    input: str,
    output: str,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    reference: str | None = None,
    reference_quantity: str | None = None,
    loop_functions: bool = False,
    period_samples: int | None = None,
    drop_periods: int = 0,
    nperseg: int = 4096,
    noverlap: int | None = None,
    estimator: Estimator = "H1",
    window: Window = "hann",
    f_lo_hz: float | None = None,
    f_hi_hz: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RecordingFRF:
    """FRF between two channels of a recording, with the recording's quality report.

    Periodic estimator when ``period_samples`` is given (``drop_periods``
    dropped), else Welch (``nperseg``, ``noverlap``, ``window``,
    ``estimator``). Channel names may carry a leading ``-`` (sign flip).
    ``f_lo_hz``/``f_hi_hz`` limit the lines of ``frf`` to a band (default:
    all lines; the periodic result keeps all its lines).

    With a ``reference`` channel (the excitation of a closed-loop test) the
    FRF is the three-channel estimate ``S_ry/S_ru``
    (:func:`~drivefreq.measure.three_channel_frf`, per-period:
    :func:`~drivefreq.measure.three_channel_periodic_frf`), unbiased by the
    noise the loop feeds back; its metadata names the reference and says
    ``loop: closed``. ``loop_functions=True`` adds the loop's S and T
    (:func:`~drivefreq.measure.loop_frfs`): where the excitation entered is
    the reference's quantity (``reference_quantity``, else the recording's):
    ``current`` — then *input* must be the current command it was added to —
    or ``velocity-command`` — then *output* must be the fed-back velocity.

    Returns
    -------
    RecordingFRF

    Raises
    ------
    ParameterError
        A band that is not ``0 <= f_lo_hz < f_hi_hz``, ``drop_periods``
        without ``period_samples``, an estimator other than H1 or
        ``loop_functions`` without a reference, a reference quantity that is
        no excitation point, a channel that is not the loop signal S or T
        needs (as the recording names it), and the estimator's own rules
        (prefixed with the recording's source).
    DataError
        An unknown channel or a channel without a stated quantity (the
        reference's, for the loop functions); a missing sample in a channel
        used (named with its first sample); a record that is not a whole
        number of periods.
    """
    q_in = resolve_quantity(rec, input, input_quantity, role="input")
    q_out = resolve_quantity(rec, output, output_quantity, role="output")
    v.band_hz("f_lo_hz", f_lo_hz, "f_hi_hz", f_hi_hz, zero_ok=True)
    if drop_periods and period_samples is None:
        raise ParameterError(
            f"drop_periods={drop_periods!r} needs period_samples: it drops whole periods of the "
            "periodic estimator (Welch uses every segment)",
            parameter="drop_periods",
        )
    if reference is None:
        for name, given in (("loop_functions", loop_functions), ("reference_quantity", reference_quantity)):
            if given:
                raise ParameterError(
                    f"{name}={given!r} needs a reference channel (the excitation of a closed-loop test)", parameter=name
                )
    elif estimator != "H1":
        raise ParameterError(
            f"estimator={estimator!r}: with a reference channel the FRF is the three-channel "
            "estimate S_ry/S_ru, which replaces H1, H2 and Hv",
            parameter="estimator",
        )
    excite = (
        None
        if reference is None
        else excitation_point(
            rec, reference=reference, given=reference_quantity, loop_signal=(input, output) if loop_functions else None
        )
    )
    meta = {"source": rec.source or "recording", "input_channel": input, "output_channel": output}
    if reference is not None:
        meta.update({"reference_channel": reference, "loop": "closed", **({"loop.excite": excite} if excite else {})})
        if "controller" in rec.metadata:
            meta["controller"] = rec.metadata["controller"]
    chain = recording_chain(rec, input, output)
    # the spike and dropout counts are filled in after the estimate (whose checks of the options come
    # first); their keys hold their place in the metadata
    roles = {"input": input, "output": output, **({"reference": reference} if reference is not None else {})}
    counts = {f"quality.{role}": "" for role in roles}
    u, y = rec.channel(input), rec.channel(output)
    r = None if reference is None else rec.channel(reference)
    for role, spec in roles.items():
        gaps = np.flatnonzero(np.isnan(rec.channel(spec)))  # dropouts stay in a recording; an estimate needs none
        if gaps.size:
            raise DataError(
                f"{rec.source or 'the recording'}: channel {spec!r} (the {role}) has {gaps.size} missing "
                f"sample{'s' if gaps.size != 1 else ''} (NaN), first at sample {int(gaps[0])} "
                f"(t = {gaps[0] / rec.fs_hz:.6g} s); an FRF needs a complete record: cut it "
                "(Recording.select) or repair it",
                parameter=role,
            )
    res, functions = None, None
    periodic_kw: _PeriodicOptions | None = (
        None
        if period_samples is None
        else {"fs_hz": rec.fs_hz, "period_samples": period_samples, "drop_periods": drop_periods}
    )
    welch_kw: _WelchOptions = {
        "fs_hz": rec.fs_hz,
        "nperseg": nperseg,
        "noverlap": noverlap,
        "window": window,
        "f_lo_hz": f_lo_hz,
        "f_hi_hz": f_hi_hz,
    }
    with _about(rec.source or "the recording"):
        if periodic_kw is not None:
            res = (
                periodic_frf(u, y, input=q_in, output=q_out, metadata={**meta, **counts}, chain=chain, **periodic_kw)
                if r is None
                else three_channel_periodic_frf(
                    r, u, y, input=q_in, output=q_out, metadata={**meta, **counts}, chain=chain, **periodic_kw
                )
            )
            frf = res.frf
        elif r is None:
            frf = welch_frf(
                u,
                y,
                estimator=estimator,
                input=q_in,
                output=q_out,
                metadata={**meta, **counts},
                chain=chain,
                progress=progress,
                **welch_kw,
            )
        else:
            frf = three_channel_frf(
                r,
                u,
                y,
                input=q_in,
                output=q_out,
                metadata={**meta, **counts},
                chain=chain,
                progress=progress,
                **welch_kw,
            )
        if r is not None and excite is not None and loop_functions:
            x, q_x = (u, "current") if excite == "current" else (y, q_out)
            q: _Quantities = {"input": "current" if excite == "current" else "velocity-command", "output": q_x}
            # S and T from the reference: no hold of the command to model, no sensor chain of its own
            loop_chain = None if chain is None else chain.replace(command_hold=None, sensor_chain=())
            h_rx = (
                periodic_frf(r, x, **q, **periodic_kw, chain=loop_chain).frf
                if periodic_kw is not None
                else welch_frf(r, x, **q, **welch_kw, chain=loop_chain)
            )
            plain = {k: val for k, val in meta.items() if k not in ("input_channel", "output_channel")}
            functions = loop_frfs(h_rx.replace(metadata={**plain, **h_rx.metadata}), excite=excite)
    report = rec.quality(period_samples=period_samples, skip_periods=drop_periods)
    for role, spec in roles.items():
        cq = report[Recording.split_sign(spec)[0]]
        counts[f"quality.{role}"] = f"{cq.spikes.size} spikes, {cq.missing.size} missing, {cq.n_held_samples} held"
    frf = frf.replace(metadata={**frf.metadata, **counts})
    if res is None:
        return RecordingFRF(frf=frf, quality=report, periodic=None, loop=functions)
    res = replace(res, frf=frf)
    if f_lo_hz is not None or f_hi_hz is not None:
        frf = frf.between(0.0 if f_lo_hz is None else f_lo_hz, frf.f_hz[-1] if f_hi_hz is None else f_hi_hz)
        if functions is not None:
            lo, hi = frf.f_hz[0], frf.f_hz[-1]
            functions = LoopFRFs(
                sensitivity=functions.sensitivity.between(lo, hi),
                complementary=functions.complementary.between(lo, hi),
                excite=functions.excite,
            )
    return RecordingFRF(frf=frf, quality=report, periodic=res, loop=functions)


#: Recording metadata → the chain's header key (:func:`recording_chain`); the first key present wins.
_RECORDING_KEYS = (
    ("amplitude_pct", ("amplitude_pct", "excitation.amplitude_pct")),
    ("excitation_rms_a", ("excitation.rms_a",)),
    ("excitation.f_lo_hz", ("excitation.f_lo_hz",)),
    ("excitation.f_hi_hz", ("excitation.f_hi_hz",)),
    ("current_limit_a", ("current_limit_a", "excitation.current_limit_a")),
)


def recording_chain(rec: Recording, input: str, output: str) -> MeasurementChain | None:
    """The measurement chain an FRF between two channels of *rec* inherits from the recording's metadata.

    - the excitation's level and band (``amplitude_pct`` or ``excitation.amplitude_pct``,
      ``excitation.rms_a``, ``excitation.f_lo_hz``/``f_hi_hz``, ``current_limit_a`` or
      ``excitation.current_limit_a``) and its kind (``excitation.kind``, or ``excitation`` when that is an
      excitation kind), as the rig writes them;
    - the hold of the command (``command_hold``, with the recording's sample rate) when *input* is the
      command channel (``command_channel``);
    - the sensor chain: the output channel's (``sensor_chain.<channel>``), less the elements the input
      channel shares with it (a common anti-alias filter cancels); an input channel with dynamics of its
      own leaves the sensor chain unknown (empty).

    Raises
    ------
    DataError
        A value that breaks the chain's rule, naming the recording and the key.
    """
    m = rec.metadata
    head: dict[str, str] = {}
    for key, names in _RECORDING_KEYS:
        found = next((n for n in names if n in m), None)
        if found is not None:
            head[key] = m[found]
    kind = m.get("excitation.kind", m.get("excitation"))
    if kind is not None and (kind in EXCITATION_KINDS or "excitation.kind" in m):
        head["excitation.kind"] = kind
    name_in, name_out = Recording.split_sign(input)[0], Recording.split_sign(output)[0]
    if m.get("command_channel") == name_in and "command_hold" in m:
        head.update(command_hold=m["command_hold"], fs_hz=repr(float(rec.fs_hz)))
    where = rec.source or "the recording"
    try:
        chain, _ = MeasurementChain.from_header(head)
        own = {n: parse_sensor_chain(m[f"sensor_chain.{n}"]) for n in (name_in, name_out) if f"sensor_chain.{n}" in m}
    except ParameterError as exc:
        raise DataError(f"{where}: metadata {exc}") from None
    out_chain, in_chain = list(own.get(name_out, ())), list(own.get(name_in, ())) if name_in != name_out else []
    for e in list(in_chain):
        if e in out_chain:
            out_chain.remove(e)
            in_chain.remove(e)
    if not out_chain and not in_chain:
        return chain
    if in_chain:
        return chain  # the input's own dynamics do not cancel: the sensor chain stays unknown
    return (chain or MeasurementChain()).replace(sensor_chain=tuple(out_chain))
