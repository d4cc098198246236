"""Fixed-step time-domain simulation of the nonlinear drive, exact at sticking, batched.

The scheme
----------
A Moreau-type "drift–kick–drift" step (the time-stepping method of
nonsmooth mechanics) with the friction law treated implicitly. With
``h = dt/2``::

    Δθ½  = Δθ + h (ωm − ωl)                       drift to the midpoint
    T_k  = spring(Δθ½);  i = sat(i_c(t + h))        forces at the midpoint
    pm   = (Jm − h(Bm+c)) ωm + dt (Kt i − T_k + c ω̃l)      ω̃ = 1.5 ω − 0.5 ω_prev
    ωm'  = 0                                    if |pm| <= dt·Fs        (stick)
         = (pm − dt·F(|ωm|)·sgn pm) / (Jm + h(Bm+c))  otherwise        (slip)
    (the same for the load with pl = (Jl − h(Bl+c)) ωl + dt (T_k + c ω̃m))
    Δθ'  = Δθ½ + h (ωm' − ωl')                    drift to the end

- The Coulomb term is the exact solution of the implicit step for the
  set-valued law (friction anywhere in ``[−Fs, Fs]`` at rest): a body sticks
  when the impulse of the other forces over the step is within the static
  friction, and then its velocity is *exactly* zero. No smoothing (no
  ``tanh``), no chattering, and the friction impulse always opposes the new
  velocity, so friction never adds energy. Breakaway happens at ``Fs``.
- The Stribeck part of the kinetic friction ``F(|v|)`` is lagged one step.
- Viscous damping and the diagonal part of ``c`` are trapezoidal (implicit,
  second order); the coupling part of ``c`` uses the other inertia's
  velocity extrapolated to the midpoint, ``1.5 ω − 0.5 ω_prev`` (second order).
- Spring and forcing are evaluated at the midpoint (Störmer–Verlet, second
  order, no energy drift); the current command is the exact first-order-hold
  value at the midpoint.
- Servo: the PI integrator is a "position" drifted like ``Δθ``; the
  proportional term uses the extrapolated midpoint velocity
  ``1.5 ωm − 0.5 ωm_prev`` (second order).

Away from stick–slip events the step is second order; at events first order
(an event is resolved to one step). The smooth dynamics are slow compared with
the step (``ω·dt <= 0.02`` for the 60–90 rad/s drive modes at ``dt = 2e-4``).

Sampled commands (:func:`simulate_records`) follow the test rig's
convention: the command is the first-order hold of its samples, ramping from
0 at ``t = −1/fs`` (where the state is the initial one) to the first sample;
the internal step is ``1/(fs·m)`` with the smallest ``m`` keeping it at or
below the drive's ``max_step_s``.

Batching
--------
Every operation is elementwise across cases, so many cases advance together
as numpy arrays and a case gives the same numbers alone as inside any batch.
A single record runs the *same* step function on Python floats (faster than
numpy for one case); the tests check both paths agree to 1e-12.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["simulate_records", "DwellSettings", "sine_dwell_batch"]


class _NumpyOps:
    exp = staticmethod(np.exp)
    abs = staticmethod(np.abs)

    @staticmethod
    def clip(x: Any, bound: Any) -> Any:
        return np.minimum(np.maximum(x, -bound), bound)

    @staticmethod
    def kick(p: Any, threshold: Any, kinetic: Any, inv_mass: Any) -> Any:
        return np.where(np.abs(p) > threshold, (p - np.copysign(kinetic, p)) * inv_mass, 0.0)


class _ScalarOps:
    exp = staticmethod(math.exp)
    abs = staticmethod(abs)

    @staticmethod
    def clip(x: float, bound: float) -> float:
        return min(max(x, -bound), bound)

    @staticmethod
    def kick(p: float, threshold: float, kinetic: float, inv_mass: float) -> float:
        return (p - math.copysign(kinetic, p)) * inv_mass if abs(p) > threshold else 0.0


class _Consts:
    """Per-step constants of a model at step ``dt`` (a float or a per-case array)."""

    def __init__(self, model: Any, dt: Any) -> None:
        d = model.drive
        self.closed = bool(model.closed_loop)
        self.dt = dt
        self.h = 0.5 * dt
        c = d.shaft_damping
        self.cdt = c * dt
        self.ktdt = d.torque_constant * dt
        for side, inertia, fr in (("m", d.inertia_motor, d.friction_motor), ("l", d.inertia_load, d.friction_load)):
            a = self.h * (fr.viscous_damping + c)
            setattr(self, f"j{side}", inertia - a)
            setattr(self, f"inv{side}", 1.0 / (inertia + a))
            setattr(self, f"thr{side}", dt * fr.breakaway_torque)
            setattr(self, f"kin{side}", dt * fr.coulomb_torque)
            if fr.has_stribeck:
                setattr(self, f"sd{side}", dt * (fr.breakaway_torque - fr.coulomb_torque))
                setattr(self, f"iv{side}", 1.0 / fr.stribeck_velocity)
            else:
                setattr(self, f"sd{side}", None)
        kind, p1, p2, p3 = d.spring._spec()
        self.cubic = kind == "cubic"
        if self.cubic:
            self.k1, self.k3 = p1, p2
        else:
            self.k2, self.dk, self.xb = p2, p1 - p2, p3
        self.limit = None if d.limiter is None else d.limiter.limit
        self.slope = 1.0 if d.limiter is None else d.limiter.slope
        if self.closed:
            self.kp, self.ki = model.proportional_gain, model.integral_gain

    def current(self, o: Any, u: Any, r: Any, wm: Any, z: Any) -> Any:
        """Current after the limiter at a sample instant."""
        i = u + self.kp * (r - wm) + self.ki * z if self.closed else u
        return i if self.limit is None else self.slope * o.clip(i, self.limit)


def _step(k: _Consts, o: Any, x: Any, wm: Any, wl: Any, z: Any, wmp: Any, wlp: Any, u: Any, r0: Any, rm: Any,
          r1: Any) -> tuple[Any, Any, Any, Any, Any]:
    """One drift–kick–drift step; returns ``(Δθ, ωm, ωl, z, i_mid)`` at the end of the step.

    ``wmp``, ``wlp`` are the velocities one step earlier (for the midpoint extrapolation).
    """
    h = k.h
    wme = 1.5 * wm - 0.5 * wmp
    wle = 1.5 * wl - 0.5 * wlp
    xh = x + h * (wm - wl)
    if k.cubic:
        tau = xh * (k.k1 + k.k3 * (xh * xh))
    else:
        tau = k.k2 * xh + k.dk * o.clip(xh, k.xb)
    if k.closed:
        zh = z + h * (r0 - wm)
        i = u + k.kp * (rm - wme) + k.ki * zh
    else:
        zh = z
        i = u
    if k.limit is not None:
        i = k.slope * o.clip(i, k.limit)
    dtau = k.dt * tau
    kin = k.kinm if k.sdm is None else k.kinm + k.sdm * o.exp(-o.abs(wm) * k.ivm)
    wm1 = o.kick(k.jm * wm + k.ktdt * i + (k.cdt * wle - dtau), k.thrm, kin, k.invm)
    kin = k.kinl if k.sdl is None else k.kinl + k.sdl * o.exp(-o.abs(wl) * k.ivl)
    wl1 = o.kick(k.jl * wl + (dtau + k.cdt * wme), k.thrl, kin, k.invl)
    x1 = xh + h * (wm1 - wl1)
    z1 = zh + h * (r1 - wm1) if k.closed else z
    return x1, wm1, wl1, z1, i


def _initial(initial: dict[str, float] | None, closed: bool) -> tuple[float, float, float, float]:
    allowed = ("motor-velocity", "load-velocity", "shaft-twist") + (("integrator",) if closed else ())
    vals = dict.fromkeys(allowed, 0.0)
    for key, value in (initial or {}).items():
        if key not in allowed:
            raise ParameterError(f"initial[{key!r}] is not a state; use {', '.join(allowed)}")
        vals[key] = v.real_scalar(f"initial[{key!r}]", value)
    return vals["motor-velocity"], vals["load-velocity"], vals["shaft-twist"], vals["integrator"] if closed else 0.0


def _command(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be an array of numbers") from None
    if arr.ndim not in (1, 2) or arr.shape[-1] < 2:
        raise ParameterError(f"{name} must have shape (n,) or (n_records, n) with n >= 2, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite (found NaN or inf)")
    return arr


def simulate_records(model: Any, current_a: Any, *, fs_hz: float, velocity_command: Any = None,
                     initial: dict[str, float] | None = None, max_step_s: float | None = None) -> dict[str, np.ndarray]:
    """Simulate sampled commands (first-order hold) on a drive or servo; see their ``simulate``."""
    u = _command("current_a", current_a)
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    step = model.drive.max_step_s if max_step_s is None else v.positive("max_step_s", max_step_s, unit="s")
    closed = bool(model.closed_loop)
    if velocity_command is not None:
        if not closed:
            raise ParameterError("velocity_command needs a VelocityServo; the open-loop drive has no velocity loop")
        r = _command("velocity_command", velocity_command)
        if r.shape != u.shape:
            raise ParameterError(f"velocity_command has shape {r.shape} but current_a has {u.shape}; they must match")
    else:
        r = np.zeros_like(u)
    m = max(1, math.ceil(1.0 / (fs * step) - 1e-9))
    dt = 1.0 / (fs * m)
    wm0, wl0, x0, z0 = _initial(initial, closed)
    k = _Consts(model, dt)
    # the rig's convention: the command ramps from 0 at t = -1/fs (state `initial` there) to its first sample
    pad = np.zeros(u.shape[:-1] + (1,))
    u, r = np.concatenate([pad, u], axis=-1), np.concatenate([pad, r], axis=-1)
    if u.ndim == 1:
        cols = _run_scalar(k, u.tolist(), r.tolist(), m, wm0, wl0, x0, z0)
        out = [np.array(c[1:]) for c in cols]
    else:
        out = [c[:, 1:] for c in _run_numpy(k, u, r, m, wm0, wl0, x0, z0)]
    return dict(zip(model.outputs, out))


def _run_scalar(k: _Consts, u: list[float], r: list[float], m: int, wm: float, wl: float, x: float,
                z: float) -> tuple[list[float], ...]:
    o = _ScalarOps
    n = len(u)
    wms, wls, xs, cur = [0.0] * n, [0.0] * n, [0.0] * n, [0.0] * n
    wmp, wlp = wm, wl
    fr = [(j / m, (j + 0.5) / m, (j + 1) / m) for j in range(m)]
    for s in range(n):
        wms[s], wls[s], xs[s] = wm, wl, x
        cur[s] = k.current(o, u[s], r[s], wm, z)
        if s == n - 1:
            break
        u0, du, q0, dq = u[s], u[s + 1] - u[s], r[s], r[s + 1] - r[s]
        for fa, fm, fb in fr:
            x, wm1, wl1, z, _ = _step(k, o, x, wm, wl, z, wmp, wlp, u0 + fm * du, q0 + fa * dq, q0 + fm * dq,
                                      q0 + fb * dq)
            wmp, wm, wlp, wl = wm, wm1, wl, wl1
    return wms, wls, xs, cur


def _run_numpy(k: _Consts, u: np.ndarray, r: np.ndarray, m: int, wm0: float, wl0: float, x0: float,
               z0: float) -> list[np.ndarray]:
    o = _NumpyOps
    n_rec, n = u.shape
    wm, wl, x, z = (np.full(n_rec, val) for val in (wm0, wl0, x0, z0))
    wmp, wlp = wm.copy(), wl.copy()
    out = [np.empty((n_rec, n)) for _ in range(4)]
    fr = [(j / m, (j + 0.5) / m, (j + 1) / m) for j in range(m)]
    for s in range(n):
        out[0][:, s], out[1][:, s], out[2][:, s] = wm, wl, x
        out[3][:, s] = k.current(o, u[:, s], r[:, s], wm, z)
        if s == n - 1:
            break
        u0, du, q0, dq = u[:, s], u[:, s + 1] - u[:, s], r[:, s], r[:, s + 1] - r[:, s]
        for fa, fm, fb in fr:
            x, wm1, wl1, z, _ = _step(k, o, x, wm, wl, z, wmp, wlp, u0 + fm * du, q0 + fa * dq, q0 + fm * dq,
                                      q0 + fb * dq)
            wmp, wm, wlp, wl = wm, wm1, wl, wl1
    return out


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
                raise ParameterError(f"measure_steps={m} cannot hold min_measure_periods={self.min_measure_periods} "
                                     f"periods of min_steps_per_period={self.min_steps_per_period} steps")
            fit = ok[t * ok / m <= self.step_s * (1 + 1e-12)]
            p = fit.max() if fit.size else ok.min()
            if t * p / m > self.max_step_s * (1 + 1e-12):
                raise ParameterError(f"f_hz={f:g} is too low for measure_steps={m}: {p} periods need a step of "
                                     f"{t * p / m:.3g} s > max_step_s={self.max_step_s:g} s; raise measure_steps")
            periods[i] = p
        n = m // periods
        dt = 1.0 / (f_hz * n)
        settle = np.maximum(np.ceil(self.settle_s / dt - 1e-9), self.min_settle_periods * n).astype(np.int64)
        return n, dt, settle


def sine_dwell_batch(model: Any, f_hz: np.ndarray, amplitude: np.ndarray, *, input: str, output: str,
                     initial: dict[str, np.ndarray] | None, settings: DwellSettings,
                     progress: Any = None) -> dict[str, np.ndarray]:
    """Simulate sine dwells for all cases together; first harmonic, mean and distortion of ``output``.

    ``initial`` holds complex amplitudes (``Im(X e^{jωt})`` convention) of
    ``motor-velocity``, ``load-velocity``, ``shaft-twist`` and, for the servo,
    ``integrator``; the state at t = 0 is their imaginary part. ``progress``,
    if given, is called with the completed fraction about a hundred times.
    """
    o = _NumpyOps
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
    use_r = input == "velocity-command"
    two_pi_n = 2.0 * np.pi / n_per
    stop = settle + m
    first = int(settle.min())
    which = {"motor-velocity": 1, "load-velocity": 2, "shaft-twist": 0}[output]
    # accumulators: [sum y, sum y cos, sum y sin, sum y²] of the output, and of the motor velocity
    acc = np.zeros((2 if which != 1 else 1, 4, n_cases))
    r0 = np.zeros(n_cases)
    zero = np.zeros(n_cases)
    n_total = int(stop.max())
    tick = max(1, n_total // 100)
    for n in range(n_total):
        if progress is not None and n % tick == 0:
            progress(n / n_total)
        jn = np.remainder(n, n_per)
        drive = amplitude * np.sin((jn + 0.5) * two_pi_n)
        if use_r:
            r1 = amplitude * np.sin((jn + 1) * two_pi_n)
            x, wm1, wl1, z, _ = _step(k, o, x, wm, wl, z, wmp, wlp, zero, r0, drive, r1)
            r0 = r1
        else:
            x, wm1, wl1, z, _ = _step(k, o, x, wm, wl, z, wmp, wlp, drive, zero, zero, zero)
        wmp, wm, wlp, wl = wm, wm1, wl, wl1
        if n + 1 >= first:
            inside = (n + 1 >= settle) & (n + 1 < stop)
            ph = (jn + 1) * two_pi_n
            c, s = np.cos(ph), np.sin(ph)
            for a, y in zip(acc, ((x, wm, wl)[which], wm)):
                yw = np.where(inside, y, 0.0)
                a[0] += yw
                a[1] += yw * c
                a[2] += yw * s
                a[3] += yw * y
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
    return {"h1": h1[0], "mean": mean, "thd": thd_all, "thd_output": thd[0], "dt": dt, "steps_per_period": n_per, "settle_steps": settle}
