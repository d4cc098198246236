"""Sine-dwell simulation of many (frequency, amplitude) cases at once: first harmonic and distortion.

Each case is a steady sinusoidal input simulated by the scheme of
:mod:`.simulate` (all cases advance together as numpy arrays, one element
per case, each with its own step), settled, then measured over a whole
number of periods of whole steps so that the discrete Fourier sums are
exact for every harmonic below half the steps per period. The sine and the
Fourier sums are computed with numpy for blocks of steps; only the steps
run in the scheme's loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from .simulate import _ARRAYS, _advance, _Consts

__all__ = ["DwellSettings", "sine_dwell_batch"]


@dataclass(frozen=True, kw_only=True)
class DwellSettings:
    """How a sine-dwell case is simulated (all cases of a map use the same rule).

    Each case measures over exactly ``P`` periods in ``measure_steps`` steps
    (``P`` a divisor of ``measure_steps``, so a period is a whole number
    ``N = measure_steps/P`` of steps and the discrete Fourier sums are exact
    for every harmonic below ``N/2``). ``P`` is the largest divisor giving a
    step ``T·P/measure_steps <= step_s`` with ``N >= min_steps_per_period``
    (at least ``min_measure_periods``). Before the window the case settles
    for ``max(settle_s, min_settle_periods·T)`` (rounded up to whole steps),
    starting from the harmonic-balance solution (so only the mismatch between
    the describing-function solution and the true orbit has to decay).

    Parameters
    ----------
    measure_steps : int
        Steps in the measurement window (default 3600 = 2⁴·3²·5², many divisors).
    step_s : float
        Target step, s (default 2e-4: ``ω·dt <= 0.02`` for the 60–90 rad/s
        drive modes; the base-axis map is then within 0.1 dB / 0.3° of a run
        with an 8 times smaller step, see ``tests/bench/bench_sidf.py``).
    max_step_s : float
        Largest step accepted at low frequencies, s (default 1e-3).
    min_steps_per_period : int
        Default 100.
    min_measure_periods : int
        Default 2.
    settle_s : float
        Default 0.4 s (about twice the slowest open-loop time constant at large
        amplitude, ``(Jm+Jl)/Bm_viscous`` = 0.22 s for the base axis).
    min_settle_periods : int
        Default 1.
    """

    measure_steps: int = 3600
    step_s: float = 2e-4
    max_step_s: float = 1e-3
    min_steps_per_period: int = 100
    min_measure_periods: int = 2
    settle_s: float = 0.4
    min_settle_periods: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "measure_steps", v.positive_int("measure_steps", self.measure_steps, minimum=16))
        for name in ("step_s", "max_step_s"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit="s"))
        object.__setattr__(self, "settle_s", v.nonnegative("settle_s", self.settle_s, unit="s"))
        for name in ("min_steps_per_period", "min_measure_periods", "min_settle_periods"):
            minimum = 0 if name == "min_settle_periods" else (8 if name == "min_steps_per_period" else 1)
            object.__setattr__(self, name, v.positive_int(name, getattr(self, name), minimum=minimum))
        if self.max_step_s < self.step_s:
            raise ParameterError(f"max_step_s={self.max_step_s!r} must be >= step_s={self.step_s!r} s")

    @classmethod
    def for_frequencies(cls, f_hz: Any) -> DwellSettings:
        """The defaults, with ``measure_steps`` raised (in multiples of 3600) until the lowest frequency fits."""
        base = cls()
        f_min = float(np.min(f_hz))
        need = base.min_measure_periods / (f_min * base.max_step_s)
        return cls(measure_steps=base.measure_steps * max(1, math.ceil(need / base.measure_steps - 1e-12)))

    def plan(self, f_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per case: steps per period ``N``, step ``dt`` (s) and settle steps ``S``."""
        m = self.measure_steps
        divisors = np.array([d for d in range(1, m + 1) if m % d == 0])
        periods = np.empty(f_hz.shape, dtype=np.int64)
        for i, f in enumerate(f_hz):
            t = 1.0 / f
            ok = divisors[(divisors >= self.min_measure_periods) & (m // divisors >= self.min_steps_per_period)]
            if ok.size == 0:
                raise ParameterError(
                    f"measure_steps={m} cannot hold min_measure_periods={self.min_measure_periods} "
                    f"periods of min_steps_per_period={self.min_steps_per_period} steps"
                )
            fit = ok[t * ok / m <= self.step_s * (1 + 1e-12)]
            p = fit.max() if fit.size else ok.min()
            if t * p / m > self.max_step_s * (1 + 1e-12):
                raise ParameterError(
                    f"f_hz={f:g} is too low for measure_steps={m}: {p} periods need a step of "
                    f"{t * p / m:.3g} s > max_step_s={self.max_step_s:g} s; raise measure_steps"
                )
            periods[i] = p
        n = m // periods
        dt = 1.0 / (f_hz * n)
        settle = np.maximum(np.ceil(self.settle_s / dt - 1e-9), self.min_settle_periods * n).astype(np.int64)
        return n, dt, settle


def sine_dwell_batch(
    model: Any,
    f_hz: np.ndarray,
    amplitude: np.ndarray,
    *,
    input: str,
    output: str,
    initial: dict[str, np.ndarray] | None,
    settings: DwellSettings,
    progress: Any = None,
) -> dict[str, np.ndarray]:
    """Simulate sine dwells for all cases together; first harmonic, mean and distortion of ``output``.

    ``initial`` holds complex amplitudes (``Im(X e^{jωt})`` convention) of
    ``motor-velocity``, ``load-velocity``, ``shaft-twist`` and, for the servo,
    ``integrator``; the state at t = 0 is their imaginary part. ``progress``,
    if given, is called with the completed fraction about a hundred times.
    """
    n_per, dt, settle = settings.plan(f_hz)
    m = settings.measure_steps
    k = _Consts(model, dt)
    n_cases = f_hz.size
    omega = 2.0 * np.pi * f_hz
    if initial is None:
        wm, wl, x, z, wmp, wlp = (np.zeros(n_cases) for _ in range(6))
    else:
        wm, wl, x = (np.imag(initial[key]) for key in ("motor-velocity", "load-velocity", "shaft-twist"))
        z = np.imag(initial["integrator"]) if model.closed_loop else np.zeros(n_cases)
        back = np.exp(-1j * omega * dt)
        wmp, wlp = np.imag(initial["motor-velocity"] * back), np.imag(initial["load-velocity"] * back)
    state = (x, wm, wl, z, wmp, wlp)
    use_r = input == "velocity-command"
    two_pi_n = 2.0 * np.pi / n_per
    stop = settle + m
    first = int(settle.min())
    which = {"motor-velocity": 1, "load-velocity": 2, "shaft-twist": 0}[output]
    # accumulators: [sum y, sum y cos, sum y sin, sum y²] of the output, and of the motor velocity
    acc = np.zeros((2 if which != 1 else 1, 4, n_cases))
    n_total = int(stop.max())
    # blocks of steps: the sine and the accumulation are whole-block numpy, the steps run in _advance
    block = max(1, min(math.ceil(n_total / 100), (1 << 20) // n_cases))
    r_end = np.zeros(n_cases)
    for n0 in range(0, n_total, block):
        if progress is not None:
            progress(n0 / n_total)
        steps = np.arange(n0, min(n0 + block, n_total))[:, None]
        jn = np.remainder(steps, n_per)
        mid = amplitude * np.sin((jn + 0.5) * two_pi_n)
        cmd: tuple[Any, ...]  # (u, r0, rm, r1) of simulate._advance
        if use_r:
            r1 = amplitude * np.sin((jn + 1) * two_pi_n)
            cmd = (np.zeros_like(mid), np.vstack([r_end, r1[:-1]]), mid, r1)
            r_end = r1[-1]
        elif k.closed:
            cmd = (mid, np.zeros_like(mid), np.zeros_like(mid), np.zeros_like(mid))
        else:
            cmd = (k.limited(mid), None, None, None)
        rows = (steps.size + 1, n_cases)  # record ωm, and the output (ωl comes with z)
        out: tuple[Any, ...] = (
            np.empty(rows) if which == 0 else None,
            np.empty(rows),
            np.empty(rows) if which == 2 else None,
            np.empty(rows) if which == 2 else None,
        )
        state = _advance(k, _ARRAYS, state, cmd, 1, out)
        if steps[-1, 0] + 1 < first:
            continue
        inside = (steps + 1 >= settle) & (steps + 1 < stop)
        ph = (jn + 1) * two_pi_n
        c, sn = np.cos(ph), np.sin(ph)
        for a, y in zip(acc, (out[which][1:], out[1][1:])):
            yw = np.where(inside, y, 0.0)
            a += (yw.sum(axis=0), (yw * c).sum(axis=0), (yw * sn).sum(axis=0), (yw * y).sum(axis=0))
    if progress is not None:
        progress(1.0)
    h1, thd = [], []
    for a in acc:
        mean = a[0] / m
        h = (2.0 / m) * (a[2] + 1j * a[1])
        p1 = 0.5 * np.abs(h) ** 2
        rest = np.maximum(a[3] / m - mean**2 - p1, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            thd.append(np.where(p1 > 0, np.sqrt(rest / np.where(p1 > 0, p1, 1.0)), np.nan))
        h1.append(h)
    # distortion: the larger of the output's and the motor velocity's (the signal at the friction
    # and in the servo loop; a filtered output such as the load velocity can look clean while the
    # describing-function hypothesis fails at the motor)
    thd_all = np.fmax(thd[0], thd[-1]) if len(thd) > 1 else thd[0]
    mean = acc[0][0] / m
    return {
        "h1": h1[0],
        "mean": mean,
        "thd": thd_all,
        "thd_output": thd[0],
        "dt": dt,
        "steps_per_period": n_per,
        "settle_steps": settle,
    }
