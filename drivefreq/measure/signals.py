"""Excitation signals: band-limited Gaussian random, multisine, periodic chirp, stepped sine, impact.

Each returns an :class:`~drivefreq.measure.excitation.Excitation`.

Amplitude
---------
Give exactly one of ``amplitude_a`` (in the unit of the input, A for
current) and ``amplitude_pct`` (percent of ``current_limit_a``, the servo
amplifier's limit, as in Good, Sweet & Strobel 1985, Fig. 9, where levels
are percent of the motor torque limit). For the Gaussian random signal the
amplitude is the **RMS** value (a Gaussian signal has no peak); for all
other signals it is the **peak** value of the samples.

Randomness
----------
Random signals take ``rng``: a :class:`numpy.random.Generator` or an int
seed (``numpy.random.default_rng(seed)``). Equal seeds give equal signals.
Chirp and stepped sine are deterministic; impacts use ``rng`` only for a
hit-to-hit amplitude spread.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from .excitation import Excitation, SineStep, as_generator, band, dft_lines, level

__all__ = ["random_noise", "multisine", "periodic_chirp", "stepped_sine", "impact"]


def random_noise(
    *,
    fs_hz: float,
    n_samples: int,
    f_hi_hz: float,
    f_lo_hz: float = 0.0,
    amplitude_a: float | None = None,
    amplitude_pct: float | None = None,
    current_limit_a: float | None = None,
    rng: np.random.Generator | int,
    quantity: str = "current",
) -> Excitation:
    """Band-limited Gaussian random noise with a flat spectrum in ``[f_lo_hz, f_hi_hz]``.

    The record's DFT gets independent complex Gaussian values on the lines
    inside the band and zeros elsewhere; the inverse FFT is a stationary
    Gaussian signal with exactly no power outside the band (unlike a filtered
    white noise, whose filter skirts leak). It is circular over the record,
    which a Welch analysis with many segments does not notice. The line
    values are float32 normal draws and the inverse FFT runs in float32 (a
    command needs no more); the samples are float64, scaled to the exact RMS.

    Parameters
    ----------
    fs_hz : float
        Sample rate in Hz.
    n_samples : int
        Record length, >= 16.
    f_hi_hz, f_lo_hz : float
        Band edges in Hz, ``0 <= f_lo_hz < f_hi_hz < fs_hz/2``.
    amplitude_a, amplitude_pct, current_limit_a : float
        Level (RMS; module docstring).
    rng : numpy.random.Generator or int
        Random source or seed.
    quantity : str
        Input quantity, default ``current``.

    Returns
    -------
    Excitation
        ``kind="random"``, RMS exactly the requested amplitude.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    n = v.positive_int("n_samples", n_samples, minimum=16)
    lo, hi = band(f_lo_hz, f_hi_hz, fs)
    amp, meta = level(amplitude_a, amplitude_pct, current_limit_a, quantity)
    gen = as_generator(rng)
    df = fs / n
    k_lo = max(1, math.ceil(lo / df - 1e-9))
    k_hi = min(n // 2, math.floor(hi / df + 1e-9))
    if k_hi < k_lo:
        raise ParameterError(f"no line of the {n}-sample record (spacing {df:g} Hz) lies in [{lo:g}, {hi:g}] Hz")
    from scipy.fft import irfft

    re, im = gen.standard_normal((2, k_hi - k_lo + 1), dtype=np.float32)
    spec = np.zeros(n // 2 + 1, np.complex64)
    spec[k_lo : k_hi + 1] = re + 1j * im
    x = irfft(spec, n)  # scipy.fft transforms complex64 in float32
    power = np.einsum("i,i->", x, x, dtype=float) / n
    values = np.multiply(x, amp / math.sqrt(power), dtype=float)
    values.setflags(write=False)  # a new array: the Excitation keeps it, no copy
    meta.update(f_lo_hz=repr(lo), f_hi_hz=repr(hi), rms_a=repr(amp))
    return Excitation(kind="random", values=values, fs_hz=fs, quantity=quantity, metadata=meta)


def multisine(
    *,
    fs_hz: float,
    period_samples: int,
    n_periods: int,
    f_lo_hz: float,
    f_hi_hz: float,
    grid: Literal["full", "odd", "odd-odd"] = "full",
    phases: Literal["random", "schroeder"] = "random",
    amplitude_a: float | None = None,
    amplitude_pct: float | None = None,
    current_limit_a: float | None = None,
    rng: np.random.Generator | int | None = None,
    quantity: str = "current",
) -> Excitation:
    """A periodic multisine with equal line amplitudes.

    Lines ``k fs/period_samples`` in ``[f_lo_hz, f_hi_hz]`` are excited:
    every line (``grid="full"``), the odd lines, or every second odd line
    (``grid="odd-odd"``: ``k = 1, 5, 9, …``), which leaves odd lines
    (``3, 7, …``) and even lines free to show odd and even nonlinear
    distortion (Pintelon & Schoukens, *System Identification: A Frequency
    Domain Approach*, 2nd ed., 2012, ch. 3). Phases are independent uniform
    (``"random"``, needs ``rng``) or Schroeder's low-crest-factor phases
    ``-π k(k-1)/K`` (deterministic).

    Parameters
    ----------
    fs_hz : float
        Sample rate in Hz.
    period_samples : int
        Samples per period (line spacing ``fs_hz/period_samples``).
    n_periods : int
        Number of periods in the record, >= 1.
    f_lo_hz, f_hi_hz : float
        Band edges in Hz.
    grid, phases : str
        See above.
    amplitude_a, amplitude_pct, current_limit_a : float
        Level: the **peak** of the samples (module docstring).
    rng : numpy.random.Generator or int, optional
        Needed for random phases.

    Returns
    -------
    Excitation
        ``kind="multisine"`` with ``period_samples`` and ``excited_lines``.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    p = v.positive_int("period_samples", period_samples, minimum=4)
    reps = v.positive_int("n_periods", n_periods)
    v.choice("grid", grid, ("full", "odd", "odd-odd"))
    v.choice("phases", phases, ("random", "schroeder"))
    lo, hi = band(f_lo_hz, f_hi_hz, fs)
    amp, meta = level(amplitude_a, amplitude_pct, current_limit_a, quantity)
    k = dft_lines(lo, hi, fs, p, grid)
    if phases == "random":
        if rng is None:
            raise ParameterError("phases='random' needs rng= (a numpy Generator or an int seed)")
        phi = as_generator(rng).uniform(0.0, 2 * np.pi, k.size)
    else:
        j = np.arange(1, k.size + 1)
        phi = -np.pi * j * (j - 1) / k.size
    spec = np.zeros(p // 2 + 1, complex)
    spec[k] = np.exp(1j * phi)
    one = np.fft.irfft(spec, p)
    one *= amp / np.max(np.abs(one))
    meta.update(f_lo_hz=repr(lo), f_hi_hz=repr(hi), grid=grid, phases=phases, lines=str(k.size))
    return Excitation(
        kind="multisine",
        values=np.tile(one, reps),
        fs_hz=fs,
        quantity=quantity,
        period_samples=p,
        excited_lines=k,
        metadata=meta,
    )


def periodic_chirp(
    *,
    fs_hz: float,
    period_samples: int,
    n_periods: int,
    f_lo_hz: float,
    f_hi_hz: float,
    amplitude_a: float | None = None,
    amplitude_pct: float | None = None,
    current_limit_a: float | None = None,
    quantity: str = "current",
) -> Excitation:
    """A linear sweep from ``f_lo_hz`` to ``f_hi_hz`` in each period, repeated.

    ``x(t) = A sin(2π (f_lo t + (f_hi - f_lo) t²/(2 T_p)))`` for one period
    ``T_p = period_samples/fs_hz``. Deterministic (no ``rng``). The excited
    lines are those of the swept band; a periodic estimator uses only lines
    with enough input power.

    Returns
    -------
    Excitation
        ``kind="chirp"`` with ``period_samples`` and ``excited_lines``; the
        amplitude is the peak.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    p = v.positive_int("period_samples", period_samples, minimum=4)
    reps = v.positive_int("n_periods", n_periods)
    lo, hi = band(f_lo_hz, f_hi_hz, fs)
    amp, meta = level(amplitude_a, amplitude_pct, current_limit_a, quantity)
    period_s = p / fs
    t = np.arange(p) / fs
    one = amp * np.sin(2 * np.pi * (lo * t + (hi - lo) * t**2 / (2 * period_s)))
    meta.update(f_lo_hz=repr(lo), f_hi_hz=repr(hi))
    return Excitation(
        kind="chirp",
        values=np.tile(one, reps),
        fs_hz=fs,
        quantity=quantity,
        period_samples=p,
        excited_lines=dft_lines(lo, hi, fs, p, "full"),
        metadata=meta,
    )


def stepped_sine(
    f_hz: Any,
    *,
    fs_hz: float,
    settle_s: float,
    measure_cycles: int = 10,
    min_measure_s: float = 0.0,
    amplitude_a: float | None = None,
    amplitude_pct: float | None = None,
    current_limit_a: float | None = None,
    quantity: str = "current",
) -> Excitation:
    """Sines at the frequencies *f_hz*, one after the other.

    Each step is ``settle_s`` of settling followed by a measured part of at
    least ``measure_cycles`` cycles and ``min_measure_s`` seconds. Every
    step starts at phase 0. Deterministic (no ``rng``); the amplitude is the
    peak. Analyse with :func:`drivefreq.measure.stepped_sine_frf`.

    Parameters
    ----------
    f_hz : array_like
        Step frequencies in Hz, > 0 and below ``fs_hz/2``.
    fs_hz : float
        Sample rate in Hz.
    settle_s : float
        Settling time per step in s, >= 0.
    measure_cycles : int
        Minimum number of analysed cycles per step.
    min_measure_s : float
        Minimum analysed time per step in s.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    freqs = v.frozen_array("f_hz", np.atleast_1d(np.asarray(f_hz, dtype=float)))
    if np.any(freqs <= 0) or np.any(freqs >= fs / 2):
        bad = freqs[(freqs <= 0) | (freqs >= fs / 2)][0]
        raise ParameterError(f"f_hz={bad!r} must lie in (0, fs_hz/2={fs / 2!r}) Hz")
    settle = v.nonnegative("settle_s", settle_s, unit="s")
    cycles = v.positive_int("measure_cycles", measure_cycles)
    min_meas = v.nonnegative("min_measure_s", min_measure_s, unit="s")
    amp, meta = level(amplitude_a, amplitude_pct, current_limit_a, quantity)
    pieces, steps, start = [], [], 0
    for f in freqs:
        n_settle = int(round(settle * fs))
        n_meas = max(int(math.ceil(cycles * fs / f)), int(math.ceil(min_meas * fs)), 4)
        t = np.arange(n_settle + n_meas) / fs
        pieces.append(amp * np.sin(2 * np.pi * f * t))
        steps.append(SineStep(f_hz=float(f), start=start, settle_samples=n_settle, measure_samples=n_meas))
        start += n_settle + n_meas
    meta.update(n_steps=str(freqs.size))
    return Excitation(
        kind="stepped-sine",
        values=np.concatenate(pieces),
        fs_hz=fs,
        quantity=quantity,
        steps=tuple(steps),
        metadata=meta,
    )


def impact(
    *,
    fs_hz: float,
    n_impacts: int,
    interval_samples: int,
    width_s: float,
    amplitude_a: float | None = None,
    amplitude_pct: float | None = None,
    current_limit_a: float | None = None,
    amplitude_spread: float = 0.0,
    rng: np.random.Generator | int | None = None,
    quantity: str = "current",
) -> Excitation:
    """Hammer-like pulses: half-sines of duration ``width_s``, one every ``interval_samples``.

    Each pulse starts 2 samples after the start of its interval, so a
    boxcar-windowed segment of ``interval_samples`` (``segment_samples``)
    holds one whole impact and its ring-down. A real hammer never hits
    twice alike: ``amplitude_spread`` > 0 scales each pulse by
    ``1 + amplitude_spread·N(0, 1)`` (needs ``rng``). The amplitude is the
    nominal peak. The pulse's spectrum falls to zero at ``1.5/width_s``;
    analyse well below it.

    Parameters
    ----------
    fs_hz : float
        Sample rate in Hz.
    n_impacts : int
        Number of pulses.
    interval_samples : int
        Samples from one pulse to the next.
    width_s : float
        Pulse duration in s, at least 2 samples and shorter than the interval.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    count = v.positive_int("n_impacts", n_impacts)
    interval = v.positive_int("interval_samples", interval_samples, minimum=8)
    width = v.positive("width_s", width_s, unit="s")
    n_width = width * fs
    if n_width < 2 or n_width > interval - 4:
        raise ParameterError(
            f"width_s={width!r} is {n_width:.3g} samples; it must span at least 2 samples and "
            f"end 2 samples before the next impact (interval_samples={interval})"
        )
    spread = v.nonnegative("amplitude_spread", amplitude_spread)
    amp, meta = level(amplitude_a, amplitude_pct, current_limit_a, quantity)
    gains = np.ones(count)
    if spread > 0:
        if rng is None:
            raise ParameterError("amplitude_spread > 0 needs rng= (a numpy Generator or an int seed)")
        gains = 1.0 + spread * as_generator(rng).standard_normal(count)
    tk = np.arange(interval) / fs - 2.0 / fs
    pulse = np.where((tk > 0) & (tk < width), np.sin(np.pi * np.clip(tk, 0, width) / width), 0.0)
    values = (gains[:, None] * (amp * pulse)[None, :]).ravel()
    meta.update(width_s=repr(width), interval_s=repr(interval / fs))
    return Excitation(
        kind="impact", values=values, fs_hz=fs, quantity=quantity, segment_samples=interval, metadata=meta
    )
