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

Batching and the loop
---------------------
The scheme is written once (:func:`_advance`), as a Python loop over steps
whose body is plain arithmetic on the state, so the same code runs on
Python floats (one record: a CPython float operation costs about a tenth of
a numpy call on a small array) and on numpy arrays, one element per case (a
batch: a 2-D command of many records, or the cases of a sine-dwell map,
:mod:`.dwell`). The only functions
it calls (``copysign``, ``exp``, ``clip``) come from :data:`_FLOATS` or
:data:`_ARRAYS`, and the friction kick is arithmetic, ``(|p| > thr) ·
copysign(|p| − kin, p)/(J + h(B + c))``, so every operation is elementwise
across cases: a case gives the same numbers alone as inside any batch (the
tests check both paths agree to 1e-12). What does not depend on the state
is computed for the whole record before the loop with numpy: the command at
every step's midpoint (the first-order hold), and for the open-loop drive
the current after the limiter; the current output is computed after it from
the recorded states. A body at rest may come out as ``-0.0``: exactly zero.

The loop stays in Python because each step depends on the previous one
through the nonsmooth friction law; scipy's compiled integrators
(``solve_ivp``, ``odeint``) call a Python right-hand side per evaluation and
need the friction smoothed (see ``tests/bench/bench_sidf.py`` for that
baseline).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..errors import ParameterError

__all__ = ["simulate_records"]


def _clip_float(x: float, bound: float) -> float:
    return bound if x > bound else (-bound if x < -bound else x)


def _clip_array(x: Any, bound: Any) -> Any:
    return np.minimum(np.maximum(x, -bound), bound)


@dataclass(frozen=True)
class _Ops:
    """The elementwise functions of the scheme, for Python floats or for numpy arrays."""

    copysign: Callable[[Any, Any], Any]
    exp: Callable[[Any], Any]
    clip: Callable[[Any, Any], Any]


_FLOATS = _Ops(copysign=math.copysign, exp=math.exp, clip=_clip_float)
_ARRAYS = _Ops(copysign=np.copysign, exp=np.exp, clip=_clip_array)

#: Records from which a 2-D command runs as one numpy batch; fewer run one by one on floats, which is
#: faster (one step: about 0.6 µs per record on floats, about 16 µs for a numpy batch of a few; the
#: crossover measured at 25–35 records for the base axis's drive and servo)
_MIN_BATCH = 32


class _Consts:
    """Per-step constants of a model at step ``dt`` (a float or a per-case array)."""

    # per side, m (motor) and l (load), set by __init__: floats, or per-case arrays like dt; sd and iv
    # are None without a Stribeck term
    jm: Any
    invm: Any
    drym: Any
    thrm: Any
    kinm: Any
    sdm: Any | None
    ivm: Any | None
    jl: Any
    invl: Any
    dryl: Any
    thrl: Any
    kinl: Any
    sdl: Any | None
    ivl: Any | None
    k1: float
    k3: float
    k2: float
    dk: float
    xb: float
    kp: Any
    ki: Any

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
            setattr(self, f"dry{side}", fr.breakaway_torque > 0)
            if fr.has_stribeck:
                setattr(self, f"sd{side}", dt * (fr.breakaway_torque - fr.coulomb_torque))
                setattr(self, f"iv{side}", 1.0 / fr.stribeck_velocity)
            else:
                setattr(self, f"sd{side}", None)
                setattr(self, f"iv{side}", None)
        kind, p1, p2, p3 = d.spring._spec()
        self.cubic = kind == "cubic"
        self.k1, self.k3 = (p1, p2) if self.cubic else (0.0, 0.0)
        self.k2, self.dk, self.xb = (0.0, 0.0, 0.0) if self.cubic else (p2, p1 - p2, p3)
        self.limit = None if d.limiter is None else d.limiter.limit
        self.slope = 1.0 if d.limiter is None else d.limiter.slope
        self.kp, self.ki = (model.proportional_gain, model.integral_gain) if self.closed else (0.0, 0.0)

    def limited(self, i: np.ndarray) -> np.ndarray:
        """The current after the limiter for a demand ``i`` (whole arrays, numpy)."""
        return i if self.limit is None else self.slope * _clip_array(i, self.limit)


def _advance(
    k: _Consts, o: _Ops, state: tuple[Any, ...], cmd: tuple[Any, ...], m: int, out: tuple[Any, ...]
) -> tuple[Any, ...]:
    """Run the drift–kick–drift steps (module notes), recording the state every ``m`` steps.

    ``state`` is ``(Δθ, ωm, ωl, z, ωm_prev, ωl_prev)`` (floats, or arrays
    with one element per case). ``cmd`` is ``(u, r0, rm, r1)``, one entry
    per step: ``u`` the current at the step's midpoint — for the open-loop
    drive already through the limiter, for the servo the injected current —
    and, for the servo, the velocity reference at the step's start, midpoint
    and end. ``out`` is ``(Δθ, ωm, ωl, z)``, each with ``n`` rows (list
    items or array rows): row ``s`` gets the state before step ``s·m``, the
    last one after the last step, so ``(n − 1)·m`` steps are run; ``Δθ``, and
    ``ωl`` with ``z``, may be None (not recorded). Returns the final state.
    """
    copysign, exp, clip = o.copysign, o.exp, o.clip
    h, dt, ktdt, cdt = k.h, k.dt, k.ktdt, k.cdt
    jm, invm, drym, thrm, kinm, sdm, ivm = k.jm, k.invm, k.drym, k.thrm, k.kinm, k.sdm, k.ivm
    jl, invl, dryl, thrl, kinl, sdl, ivl = k.jl, k.invl, k.dryl, k.thrl, k.kinl, k.sdl, k.ivl
    cubic, k1, k3, k2, dk, xb = k.cubic, k.k1, k.k3, k.k2, k.dk, k.xb
    closed, kp, ki, limit, slope = k.closed, k.kp, k.ki, k.limit, k.slope
    u, r0, rm, r1 = cmd
    x, wm, wl, z, wmp, wlp = state
    xs, wms, wls, zs = out
    last = len(wms) - 1
    for s in range(last + 1):
        if xs is not None:
            xs[s] = x
        if wls is not None:
            wls[s], zs[s] = wl, z
        wms[s] = wm
        if s == last:
            break
        for j in range(s * m, s * m + m):
            wme = 1.5 * wm - 0.5 * wmp  # velocities extrapolated to the midpoint
            wle = 1.5 * wl - 0.5 * wlp
            xh = x + h * (wm - wl)  # drift
            if cubic:
                tau = xh * (k1 + k3 * (xh * xh))
            else:
                tau = k2 * xh + dk * clip(xh, xb)
            if closed:
                zh = z + h * (r0[j] - wm)
                i = u[j] + kp * (rm[j] - wme) + ki * zh
                if limit is not None:
                    i = slope * clip(i, limit)
            else:
                i = u[j]
            dtau = dt * tau
            # kick, friction implicit: a body sticks (exactly 0) unless the impulse of the other forces
            # exceeds the static friction; without dry friction that is p·inv, which the kick then is
            pm = jm * wm + ktdt * i + (cdt * wle - dtau)
            pl = jl * wl + (dtau + cdt * wme)
            km = kinm if sdm is None else kinm + sdm * exp(-abs(wm) * ivm)
            kl = kinl if sdl is None else kinl + sdl * exp(-abs(wl) * ivl)
            wm1 = (abs(pm) > thrm) * copysign(abs(pm) - km, pm) * invm if drym else pm * invm
            wl1 = (abs(pl) > thrl) * copysign(abs(pl) - kl, pl) * invl if dryl else pl * invl
            x = xh + h * (wm1 - wl1)  # drift
            if closed:
                z = zh + h * (r1[j] - wm1)
            wmp, wm, wlp, wl = wm, wm1, wl, wl1
    return x, wm, wl, z, wmp, wlp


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


def _hold(x: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """First-order hold of samples ``x`` (last axis) at fractions ``frac`` of every interval, flattened in time."""
    steps = x[..., :-1, None] + frac * np.diff(x, axis=-1)[..., None]
    return steps.reshape(x.shape[:-1] + (-1,))


def simulate_records(
    model: Any,
    current_a: Any,
    *,
    fs_hz: float,
    velocity_command: Any = None,
    initial: dict[str, float] | None = None,
    max_step_s: float | None = None,
) -> dict[str, np.ndarray]:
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
    j = np.arange(m)
    u_mid = _hold(u, (j + 0.5) / m)
    cmd = (
        (u_mid, _hold(r, j / m), _hold(r, (j + 0.5) / m), _hold(r, (j + 1.0) / m))
        if closed
        else (k.limited(u_mid), None, None, None)
    )
    n = u.shape[-1]
    if u.ndim == 2 and u.shape[0] >= _MIN_BATCH:
        n_rec = u.shape[0]
        out: tuple[Any, ...] = tuple(np.empty((n, n_rec)) for _ in range(4))
        state = tuple(np.full(n_rec, val) for val in (x0, wm0, wl0, z0, wm0, wl0))
        _advance(k, _ARRAYS, state, tuple(None if c is None else np.ascontiguousarray(c.T) for c in cmd), m, out)
        x, wm, wl, z = (np.ascontiguousarray(c.T) for c in out)
    else:
        rows = []
        for row in range(1 if u.ndim == 1 else u.shape[0]):
            out = tuple([0.0] * n for _ in range(4))
            _advance(
                k,
                _FLOATS,
                (x0, wm0, wl0, z0, wm0, wl0),
                tuple(None if c is None else (c if u.ndim == 1 else c[row]).tolist() for c in cmd),
                m,
                out,
            )
            rows.append(np.array(out))
        x, wm, wl, z = rows[0] if u.ndim == 1 else np.stack(rows, axis=1)
    current = k.limited(u + k.kp * (r - wm) + k.ki * z if closed else u)
    return dict(zip(model.outputs, (q[..., 1:] for q in (wm, wl, x, current))))
