#!/usr/bin/env python3
"""Diagnosis campaign (issue 13): grade ``drivefreq compare`` on FRFs it was not built with.

Each case is a truth drawn across issue 13's space — a two-inertia drive
(Good, Sweet & Strobel 1985, eq. 2, motor side; Jl/Jm 0.2–5, torsional
3–150 Hz, ζ 0.005–0.2, some motor viscous damping) with one hidden effect
(none, structural mode, time delay, current-loop lag, Coulomb friction,
stiffening spring, backlash, current limit) — and a test of it: random or
multisine excitation, 1–3 levels, motor velocity, load acceleration or load
angle through a sensor chain, sensor noise a few % of the output's RMS,
Hann-windowed H1 with coherence or the per-period average, FRF CSV v1 files
written by a writer of this script, with or without uncertainty columns and
with or without the measurement-chain header keys.

Nothing here shares code with drivefreq: the drive's equations are written
out below, twice (the closed-form responses of eq. 2 for the truth FRF, and
the state equations for the simulation).

- Linear cases: the state equations (effects in the current path, the
  drive, the sensor chain) are discretized exactly — first-order hold on a
  grid 8× finer than the sample rate for a band-limited continuous command
  (``command_hold: none``), or zero-order hold at the sample rate with the
  delay's fractional part integrated exactly (``command_hold: zero-order``)
  — and run from their periodic steady state (the excitation is periodic
  over the record or the multisine period) by first-order recurrences in
  Schur coordinates (``scipy.signal.lfilter``).
- Nonlinear cases (friction, stiffening spring, backlash): fixed-step RK4 of
  the continuous equations with the nonlinearity (Coulomb friction regularized
  as ``Tc·tanh(ω/v_s)`` with ``v_s`` below 2 % of the motor velocity's RMS;
  backlash as a dead zone of the shaft's spring, the shaft damper always
  acting), the sensor chain applied to the simulated motion by its
  frequency response; current limit: the linear path driven by the clipped
  command. The FRF's input is always the commanded current.
- The truth FRF: eq. 2's closed form times the effect, the sensor chain and
  the hold (zero-order: the exact alias sum).

Every case is identifiable in principle at the lines written, checked here
with a fit of this script's own: for a linear effect the 2σ relative
uncertainty (Fisher matrix at the truth, all base parameters free) of its
frequency or delay is at most 2.5 %, the drive without the effect misses the
data by Σ|Δ/σ|² ≥ max(25, n) and the nearest wrong reading (delay ↔ lag,
the structural pair swapped with the drive's own) by ≥ max(25, n/2); for a
nonlinear effect at several levels one linear drive for all levels misses
the measured FRFs by ≥ max(25, n/2) against one drive per level. Cases that
fail are drawn again. Where the data cannot tell — a nonlinear effect at one
level, backlash against a stiffening spring — the right answer names the
ambiguity (``ambiguities`` of the JSON, with a ``next_test``).

Scoring (``drivefreq compare FILES --json --fix torque_constant=<Kt>``, plus
``--ladder`` on versions where the ladder is not the default):

- top1: cases with an effect whose final model holds exactly the hidden
  effect, or, where the data cannot tell, whose ``ambiguities`` name the
  truth with a ``next_test`` and whose model adds nothing outside that set.
- false_alarm: "none" cases whose final model adds anything or is not
  within noise (a failed run counts as a failure in both).
- param_in_5pct: correctly identified cases whose frequencies (``f_hz``,
  ``fc_hz``) and delays (``delay_s``) are all within 5 %.
- z = (fit − truth)/std over the parameters with a std of correctly
  identified linear cases ("none" included; ``damping_load`` left out: its
  truth, 0, sits on the search bound, where an estimate is not Gaussian).
- chi2_ratio: median over linear-truth cases of the engine's χ² per line
  over this script's χ² per line of the truth FRF on the same lines and σ
  (std column, else coherence and n_averages as the file format defines;
  files without uncertainty columns have no σ to compare on and are skipped).

Today's main refuses ``command_hold`` values other than its own ``first-order``
(exit 2, "command_hold='none' is not known"); such a case counts as failed, and
the engine is run a second time on copies of the files without that key, whose
figures are printed before the final line ("figures without refused keys").
Files are 40–160 lines each (20–48 in the subset); an engine run longer than
``--timeout-s`` (300 s) is a failed case.

Run: ``python tests/bench/campaign_diagnose.py --cases 300 --seed 1 --work DIR``.
The last line is ``RESULT campaign cases= top1= false_alarm= param_in_5pct=
z_median= z_within2= chi2_ratio=``. ``--write-subset DIR`` writes the seeded
20-case subset of ``tests/analysis/test_campaign_subset.py``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import linalg, optimize, signal

KINDS = (
    "none",
    "structural-mode",
    "time-delay",
    "current-loop-lag",
    "coulomb-friction",
    "stiffening-spring",
    "backlash",
    "current-limit",
)
LINEAR_KINDS = KINDS[:4]
NONLINEAR_KINDS = KINDS[4:]
#: Issue 13's targets: name -> (comparison, bound).
TARGETS = {
    "top1": (">=", 0.95),
    "false_alarm": ("<=", 0.02),
    "param_in_5pct": (">=", 0.95),
    "z_median": ("abs<=", 0.5),
    "z_within2": (">=", 0.90),
    "chi2_ratio": ("<=", 1.25),
}
#: Oversampling of the band-limited command (command_hold none).
OVERSAMPLE = 8
#: The engine's rule for usable lines (README, drivefreq.analysis.stats): σ/|ĥ| at most this.
MAX_RELATIVE_STD = 0.25
#: Base parameters compared in z (engine name -> truth key); damping_load is left out (truth on its bound).
BASE_NAMES = {
    "inertia_motor": "Jm",
    "inertia_load": "Jl",
    "damping_motor": "Bm",
    "stiffness": "k",
    "shaft_damping": "c",
}
EFFECT_NAMES = {
    "structural-mode": ("f_hz", "zeta", "strength"),
    "time-delay": ("delay_s",),
    "current-loop-lag": ("fc_hz",),
}
#: Key parameters of param_in_5pct.
KEY_PARAM = {"structural-mode": "f_hz", "time-delay": "delay_s", "current-loop-lag": "fc_hz"}
FS_CHOICES = (
    250.0,
    400.0,
    500.0,
    800.0,
    1000.0,
    1250.0,
    2000.0,
    2500.0,
    4000.0,
    5000.0,
    8000.0,
    10000.0,
    16000.0,
    20000.0,
    32000.0,
)
NPERSEG_CHOICES = (1024, 2048, 4096, 8192, 16384)
#: Lines per file (normal cases; the subset's are fewer, to keep its test short).
LINES = {"full": (40, 160), "subset": (20, 48)}


# ============================================================ closed-form truth (eq. 2)
def drive_response(d: dict, s: np.ndarray, output: str) -> np.ndarray:
    """Current → output of the two-inertia drive, paper eq. 2 written out (motor side)."""
    jm, jl, bm, bl, k, c, kt = (d[x] for x in ("Jm", "Jl", "Bm", "Bl", "k", "c", "Kt"))
    den = (
        jm * jl * s**3
        + (jm * (bl + c) + jl * (bm + c)) * s**2
        + (k * (jm + jl) + bm * bl + c * (bm + bl)) * s
        + k * (bm + bl)
    )
    if output == "motor-velocity":
        return kt * (jl * s**2 + (bl + c) * s + k) / den
    if output == "twist":
        return kt * (jl * s + bl) / den
    wl = kt * (c * s + k) / den
    if output == "load-acceleration":
        return s * wl
    if output == "load-angle":
        return wl / s
    raise ValueError(output)


def effect_factor(effects: list, s: np.ndarray) -> np.ndarray:
    """Product of the linear effects' factors in the current path (delays included)."""
    out = np.ones_like(s)
    for e in effects:
        if e["kind"] == "structural-mode":
            wr = 2 * np.pi * e["f_hz"]
            wa = wr / math.sqrt(1.0 + e["strength"])
            z = e["zeta"]
            out = out * ((s / wa) ** 2 + 2 * z * s / wa + 1) / ((s / wr) ** 2 + 2 * z * s / wr + 1)
        elif e["kind"] == "current-loop-lag":
            out = out / (1 + s / (2 * np.pi * e["fc_hz"]))
        elif e["kind"] == "time-delay":
            out = out * np.exp(-s * e["delay_s"])
    return out


def butterworth_poles(f_hz: float, order: int) -> np.ndarray:
    """Poles of the analog Butterworth low-pass, ``ωc exp(jπ(2k+N-1)/(2N))``, k = 1..N."""
    k = np.arange(1, order + 1)
    return 2 * np.pi * f_hz * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))


def chain_factor(chain: list, s: np.ndarray, *, from_acceleration: bool = False) -> np.ndarray:
    """The sensor chain's factor; with *from_acceleration* relative to the load acceleration (leaky: 1/(s+a))."""
    out = np.ones_like(s)
    for el in chain:
        w = 2 * np.pi * el["f_hz"]
        if el["type"] == "leaky-integration":
            out = out * ((1.0 if from_acceleration else s) / (s + w))
        else:
            p = butterworth_poles(el["f_hz"], el["order"])
            out = out * np.prod(-p[:, None] / (s[None, :] - p[:, None]), axis=0)
    return out


def _effects_of(truth: dict) -> list:
    """The linear effects in the current path (the self-checks add a second one under ``extra_effects``)."""
    e = truth.get("effect")
    return ([e] if e and e["kind"] in LINEAR_KINDS else []) + list(truth.get("extra_effects", []))


def continuous_response(
    truth: dict, f_hz: np.ndarray, *, effects: list | None = None, drive: dict | None = None
) -> np.ndarray:
    """Plant, effects and sensor chain at *f_hz*, continuous time (no hold)."""
    t = truth["test"]
    s = 2j * np.pi * np.asarray(f_hz, float)
    eff = _effects_of(truth) if effects is None else effects
    d = drive or truth["drive"]
    if t["output"] == "load-angle":  # accelerometer and two leaky integrators: a_l Π 1/(s+a), finite at 0 Hz
        return (
            drive_response(d, s, "load-acceleration")
            * effect_factor(eff, s)
            * chain_factor(t["chain"], s, from_acceleration=True)
        )
    return drive_response(d, s, t["output"]) * effect_factor(eff, s) * chain_factor(t["chain"], s)


def truth_frf(
    truth: dict, f_hz: np.ndarray, *, exact_hold: bool = True, effects: list | None = None, drive: dict | None = None
) -> np.ndarray:
    """The FRF the test measures at *f_hz*: continuous response and the command hold.

    ``none``: the first-order hold of the 8×-oversampled command, ``sinc²(f/(8 fs))``
    (< 2e-4 in band). ``zero-order``: the exact alias sum
    ``Σ_k H(f + k fs) (1 - e^{-j2πfT}) / (j2π(f + k fs)T)`` (|k| ≤ 64), or with
    ``exact_hold=False`` only its k = 0 term (used by the identifiability fits).
    """
    t = truth["test"]
    f = np.asarray(f_hz, float)
    if t["hold"] == "none":
        hold = np.sinc(f / (t["oversample"] * t["fs_hz"])) ** 2
        return continuous_response(truth, f, effects=effects, drive=drive) * hold
    per = 1.0 / t["fs_hz"]
    num = 1.0 - np.exp(-2j * np.pi * f * per)
    ks = np.arange(-64, 65) if exact_hold else np.zeros(1)
    total = np.zeros(f.shape, complex)
    for k in ks:
        fk = f + k * t["fs_hz"]
        hold = np.divide(num, 2j * np.pi * fk * per, out=np.full(f.shape, 1.0 + 0j), where=fk != 0)
        total += continuous_response(truth, fk, effects=effects, drive=drive) * hold
    return total


# ============================================================ state equations and exact discretization
def _series(first: tuple, second: tuple) -> tuple:
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    return a, b, c, d2 @ d1


def _tf_ss(num, den) -> tuple:
    a, b, c, d = signal.tf2ss(num, den)
    return np.atleast_2d(a), np.atleast_2d(b), np.atleast_2d(c), np.atleast_2d(d)


def state_space(truth: dict, *, mechanics: bool = False) -> tuple:
    """(A, B, C, D) from the commanded current to the recorded output (delay left out).

    States: effect filter, then ωm, ωl, Δθ with
    ``Jm ω̇m = Kt i − Bm ωm − k Δθ − c (ωm − ωl)``, ``Jl ω̇l = −Bl ωl + k Δθ + c (ωm − ωl)``,
    ``Δθ̇ = ωm − ωl``, then the sensor chain. With *mechanics* only the drive to
    its raw output (motor velocity or load acceleration).
    """
    d = truth["drive"]
    t = truth["test"]
    jm, jl, bm, bl, k, c, kt = (d[x] for x in ("Jm", "Jl", "Bm", "Bl", "k", "c", "Kt"))
    a = np.array([[-(bm + c) / jm, c / jm, -k / jm], [c / jl, -(bl + c) / jl, k / jl], [1.0, -1.0, 0.0]])
    b = np.array([[kt / jm], [0.0], [0.0]])
    cm = np.array([[1.0, 0.0, 0.0]]) if t["output"] == "motor-velocity" else a[1:2].copy()
    sys_ = (a, b, cm, np.zeros((1, 1)))
    for e in _effects_of(truth):
        if e["kind"] == "structural-mode":
            wr = 2 * np.pi * e["f_hz"]
            wa = wr / math.sqrt(1.0 + e["strength"])
            z = e["zeta"]
            sys_ = _series(_tf_ss([1 / wa**2, 2 * z / wa, 1.0], [1 / wr**2, 2 * z / wr, 1.0]), sys_)
        elif e["kind"] == "current-loop-lag":
            wc = 2 * np.pi * e["fc_hz"]
            sys_ = _series(_tf_ss([wc], [1.0, wc]), sys_)
    if mechanics:
        return sys_
    for el in t["chain"]:
        w = 2 * np.pi * el["f_hz"]
        if el["type"] == "leaky-integration":
            # an integrator with drift removal on the acceleration (load angle) — the s/(s+a) of the chain
            sys_ = _series(sys_, _tf_ss([1.0], [1.0, w]))
        else:
            z_, p_, k_ = signal.butter(el["order"], w, analog=True, output="zpk")
            sys_ = _series(sys_, tuple(np.atleast_2d(m) for m in signal.zpk2ss(z_, p_, k_)))
    return sys_


def _integral(a: np.ndarray, b: np.ndarray, tau: float) -> tuple:
    """(e^{Aτ}, ∫_0^τ e^{Aσ} dσ B) by Van Loan's block exponential."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a * tau
    big[:n, n:] = b * tau
    e = linalg.expm(big)
    return e[:n, :n], e[:n, n:]


def _recurrence(phi: np.ndarray, c: np.ndarray, chunks, x0: np.ndarray, *, keep_every: int = 1):
    """``x[n+1] = Φ x[n] + w[n]``, ``y[n] = c x[n]`` with *w* given in chunks (states × L).

    In Schur coordinates ``Φ = Q T Qᴴ`` (T upper triangular) each coordinate is
    a first-order recurrence driven by the ones below it: one ``lfilter`` per
    state, exact to rounding, also for repeated poles. Returns the output at
    every *keep_every*-th sample and the final state.
    """
    tmat, q = linalg.schur(phi, output="complex")
    lam = np.diag(tmat).copy()
    qh = q.conj().T
    cq = (c @ q).ravel()
    z = qh @ x0.astype(complex)
    n = lam.size
    out = []
    for w in chunks:
        v = qh @ w
        size = v.shape[1]
        xi = np.empty((n, size), complex)
        z_next = np.empty(n, complex)
        for i in range(n - 1, -1, -1):
            f = v[i] + (tmat[i, i + 1 :] @ xi[i + 1 :] if i < n - 1 else 0.0)
            drive = np.empty(size, complex)
            drive[0] = 0.0
            drive[1:] = f[:-1]
            xi[i] = signal.lfilter([1.0], [1.0, -lam[i]], drive, zi=np.array([z[i]]))[0]
            z_next[i] = lam[i] * xi[i, -1] + f[-1]
        z = z_next
        out.append((cq @ xi[:, ::keep_every]).real)
    return np.concatenate(out), (q @ z).real


def _chunks_of(forcing, n_total: int, size: int):
    for start in range(0, n_total, size):
        yield forcing(start, min(start + size, n_total))


def simulate_linear(truth: dict, u_plant: np.ndarray, *, n_period: int, n_periods: int = 1) -> np.ndarray:
    """Periodic steady-state output at the sample rate for a plant input periodic over *n_period* samples.

    ``hold none``: *u_plant* is the (delayed) command on the 8×-fine grid, first-order hold.
    ``hold zero-order``: *u_plant* is the command at the sample rate; the delay's whole
    samples are a shift, its fraction is integrated exactly (two input matrices).
    """
    t = truth["test"]
    a, b, c, d = state_space(truth)
    delay = next((e["delay_s"] for e in _effects_of(truth) if e["kind"] == "time-delay"), 0.0)
    nx = a.shape[0]
    if t["hold"] == "none":
        m = t["oversample"]
        dt = 1.0 / (t["fs_hz"] * m)
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), dt, method="foh")
        bd = bd[:, 0]

        def forcing(lo, hi):
            return np.outer(bd, u_plant[np.arange(lo, hi) % u_plant.size])

        per, keep, direct = n_period * m, m, float(dd[0, 0])
        step_u = u_plant
    else:
        if abs(d[0, 0]) > 0:
            raise AssertionError("zero-order hold simulation needs a strictly proper plant")
        per_s = 1.0 / t["fs_hz"]
        whole = int(math.floor(delay / per_s + 1e-12))
        frac = delay - whole * per_s
        ad, g_b = _integral(a, b, per_s - frac)
        e_b, g_eps = _integral(a, b, frac)
        g_a = (ad @ g_eps)[:, 0] if frac > 0 else np.zeros(nx)
        ad = e_b @ ad if frac > 0 else ad
        g_b = g_b[:, 0]
        cd = c
        u_a = np.roll(u_plant, whole + 1)
        u_b = np.roll(u_plant, whole)

        def forcing(lo, hi):
            idx = np.arange(lo, hi) % u_plant.size
            return np.outer(g_a, u_a[idx]) + np.outer(g_b, u_b[idx])

        per, keep, direct = n_period, 1, 0.0
        step_u = None
    size = keep * 16384
    # pass 1: one period from rest gives the state after it; the periodic state solves (I - Φ^N) x0 = x_N
    _, x_n = _recurrence(ad, cd, _chunks_of(forcing, per, size), np.zeros(nx), keep_every=keep)
    phi_n = linalg.expm(a * (per / (t["fs_hz"] * (t["oversample"] if t["hold"] == "none" else 1))))
    x0 = np.linalg.solve(np.eye(nx) - phi_n, x_n)
    y, _ = _recurrence(ad, cd, _chunks_of(forcing, per * n_periods, size), x0, keep_every=keep)
    if direct and step_u is not None:
        y = y + direct * step_u[np.arange(0, per * n_periods, keep) % step_u.size]
    return y


# ============================================================ nonlinear simulation (RK4)
def _spring_function(kind: str, k: float, k3: float, gap: float):
    if kind == "stiffening-spring":
        return lambda x: k * x + k3 * x * x * x
    if kind == "backlash":
        return lambda x: k * (x - gap) if x > gap else (k * (x + gap) if x < -gap else 0.0)
    return lambda x: k * x


def rk4_drive(
    prm: dict, u: list, *, h: float, n_steps: int, zoh_substeps: int = 0, state: tuple = (0.0, 0.0, 0.0)
) -> tuple:
    """Fixed-step RK4 of the drive's equations with the nonlinearity of *prm*.

    ``Jm ω̇m = Kt i − Bm ωm − T_s(Δθ) − c(ωm − ωl) − Tc tanh(ωm/v_s)``,
    ``Jl ω̇l = −Bl ωl + T_s(Δθ) + c(ωm − ωl)``, ``Δθ̇ = ωm − ωl``; ``T_s`` the spring
    (linear, cubic or dead-zone). *u*: the current at every half step (band-limited
    command, ``2 n_steps + 1`` values) or, with *zoh_substeps*, one value per sample
    held for that many steps. Returns (ωm, ω̇l) at every step start and the final state.
    """
    jm, jl, bm, bl, c, kt = (prm[x] for x in ("Jm", "Jl", "Bm", "Bl", "c", "Kt"))
    tc, vs = prm.get("Tc", 0.0), prm.get("vs", 1.0)
    spring = _spring_function(prm.get("kind", ""), prm["k"], prm.get("k3", 0.0), prm.get("gap", 0.0))
    tanh = math.tanh
    ijm, ijl = 1.0 / jm, 1.0 / jl

    def deriv(wm, wl, x, i):
        ts = spring(x) + c * (wm - wl)
        return (kt * i - bm * wm - ts - tc * tanh(wm / vs)) * ijm, (ts - bl * wl) * ijl, wm - wl

    wm, wl, x = state
    hh, h6 = 0.5 * h, h / 6.0
    out_wm = [0.0] * n_steps
    out_al = [0.0] * n_steps
    for j in range(n_steps):
        if zoh_substeps:
            i0 = i1 = i2 = u[j // zoh_substeps]
        else:
            i0, i1, i2 = u[2 * j], u[2 * j + 1], u[2 * j + 2]
        a1, b1, c1 = deriv(wm, wl, x, i0)
        out_wm[j] = wm
        out_al[j] = b1
        a2, b2, c2 = deriv(wm + hh * a1, wl + hh * b1, x + hh * c1, i1)
        a3, b3, c3 = deriv(wm + hh * a2, wl + hh * b2, x + hh * c2, i1)
        a4, b4, c4 = deriv(wm + h * a3, wl + h * b3, x + h * c3, i2)
        wm += h6 * (a1 + 2 * a2 + 2 * a3 + a4)
        wl += h6 * (b1 + 2 * b2 + 2 * b3 + b4)
        x += h6 * (c1 + 2 * c2 + 2 * c3 + c4)
    return np.array(out_wm), np.array(out_al), (wm, wl, x)


def _apply_chain(truth: dict, raw: np.ndarray, rate_hz: float) -> np.ndarray:
    """The sensor chain on a simulated motion signal by its frequency response (FFT over the record)."""
    t = truth["test"]
    f = np.fft.rfftfreq(raw.size, 1.0 / rate_hz)
    s = 2j * np.pi * f
    resp = chain_factor(t["chain"], s, from_acceleration=t["output"] == "load-angle")
    return np.fft.irfft(np.fft.rfft(raw) * resp, raw.size)


# ============================================================ excitation and estimation
def _band_spectrum(rng, n_fine: int, rate_hz: float, lo: float, hi: float) -> np.ndarray:
    f = np.fft.rfftfreq(n_fine, 1.0 / rate_hz)
    spec = np.zeros(f.size, complex)
    band = (f > 0) & (f >= lo) & (f <= hi)
    spec[band] = rng.normal(size=band.sum()) + 1j * rng.normal(size=band.sum())
    return spec


def _synth(spec: np.ndarray, n_fine: int, rate_hz: float, delay_s: float = 0.0) -> np.ndarray:
    f = np.fft.rfftfreq(n_fine, 1.0 / rate_hz)
    return np.fft.irfft(spec * np.exp(-2j * np.pi * f * delay_s), n_fine)


def welch_equivalent(window: np.ndarray, n_segments: int, step: int) -> float:
    """Welch's (1967) equivalent number of independent averages of overlapping segments."""
    energy = float(window @ window)
    total = 0.0
    for j in range(1, n_segments):
        shift = j * step
        if shift >= window.size:
            break
        rho = float(window[:-shift] @ window[shift:]) / energy
        total += (1 - j / n_segments) * rho**2
    return n_segments / (1 + 2 * total)


def h1_estimate(u: np.ndarray, y: np.ndarray, fs_hz: float, nperseg: int) -> dict:
    """Welch H1, coherence and the random error ``|H| sqrt((1-γ²)/(γ² n_d))`` (Hann, 50 % overlap)."""
    nover = nperseg // 2
    f, pxy = signal.csd(u, y, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=nover)
    _, pxx = signal.welch(u, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=nover)
    _, pyy = signal.welch(y, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=nover)
    h = pxy / pxx
    coh = np.clip(np.abs(pxy) ** 2 / (pxx * pyy), 0.0, 1.0)
    k_seg = (u.size - nperseg) // (nperseg - nover) + 1
    nd = welch_equivalent(signal.get_window("hann", nperseg), k_seg, nperseg - nover)
    std = np.abs(h) * np.sqrt((1 - coh) / (np.maximum(coh, 1e-300) * nd))
    return {"f": f, "h": h, "coherence": coh, "std": std, "n_avg": int(math.floor(nd))}


def periodic_estimate(u: np.ndarray, y: np.ndarray, n_period: int, bins: np.ndarray) -> dict:
    """Per-period DFT average at the excited *bins*, std from the spread between periods."""
    p = u.size // n_period
    uu = np.fft.rfft(u[: p * n_period].reshape(p, n_period), axis=1)[:, bins]
    yy = np.fft.rfft(y[: p * n_period].reshape(p, n_period), axis=1)[:, bins]
    um = uu.mean(axis=0)
    hp = yy / um
    h = hp.mean(axis=0)
    std = np.sqrt(np.sum(np.abs(hp - h) ** 2, axis=0) / (p - 1) / p)
    return {"h": h, "std": std, "n_avg": p}


# ============================================================ drawing a case
def _lu(rng, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(math.log(lo), math.log(hi))))


def _resonances(truth: dict) -> list:
    """(f_hz, ζ) of every lightly damped pole and zero pair the output shows (drive and structural mode)."""
    d = truth["drive"]
    jm, jl, bm, bl, k, c = (d[x] for x in ("Jm", "Jl", "Bm", "Bl", "k", "c"))
    den = [jm * jl, jm * (bl + c) + jl * (bm + c), k * (jm + jl) + bm * bl + c * (bm + bl), k * (bm + bl)]
    roots = list(np.roots(den))
    if truth["test"]["output"] == "motor-velocity":
        roots += list(np.roots([jl, bl + c, k]))
    for e in _effects_of(truth):
        if e["kind"] == "structural-mode":
            wr = 2 * np.pi * e["f_hz"]
            for w in (wr, wr / math.sqrt(1 + e["strength"])):
                roots.append(complex(-e["zeta"] * w, w * math.sqrt(1 - e["zeta"] ** 2)))
    out = []
    for r in roots:
        if r.imag > 1e-9 * abs(r):
            out.append((abs(r) / (2 * np.pi), -r.real / abs(r)))
    return out


def _rms_of(truth: dict, output: str, rms_a: float, band: tuple) -> float:
    """RMS of a drive response to a flat band of current noise (linear, closed form)."""
    f = np.geomspace(max(band[0], 1e-3), band[1], 4000)
    g = drive_response(truth["drive"], 2j * np.pi * f, output)
    return float(rms_a * np.sqrt(np.trapezoid(np.abs(g) ** 2, f) / (band[1] - band[0])))


def draw_case(rng, kind: str, mode: str, nth: int, force: dict) -> dict | None:
    """One truth and test design (no simulation), or None when the draw has no valid test."""
    jm = _lu(rng, 2e-5, 1e-2)
    jl = jm * _lu(rng, 0.2, 5.0)
    ft = _lu(rng, 3.0, 150.0)
    zt = _lu(rng, 0.005 if mode == "full" else 0.03, 0.2)
    jred = jm * jl / (jm + jl)
    wt = 2 * np.pi * ft
    fb = ft * _lu(rng, 0.02, 0.3)
    drive = {
        "Jm": jm,
        "Jl": jl,
        "Bm": 2 * np.pi * fb * (jm + jl),
        "Bl": 0.0,
        "k": wt**2 * jred,
        "c": 2 * zt * wt * jred,
        "Kt": _lu(rng, 0.05, 2.0),
        "f_t_hz": ft,
        "zeta_t": zt,
    }
    ilim = _lu(rng, 1.0, 30.0)
    effect = None
    if kind == "structural-mode":
        near = nth % 3 == 0
        if near:
            ratio = rng.uniform(0.65, 1.35)
        else:
            ratio = _lu(rng, 0.3, 0.65) if rng.uniform() < 0.35 else _lu(rng, 1.35, 5.0)
        effect = {
            "kind": kind,
            "f_hz": ft * ratio,
            "zeta": _lu(rng, 0.01, 0.1),
            "strength": _lu(rng, 0.05, 1.0),
            "near_torsional": bool(near),
        }
    elif kind == "time-delay":
        effect = {"kind": kind, "delay_s": _lu(rng, 5e-5, 3e-3)}
    elif kind in NONLINEAR_KINDS:
        effect = {"kind": kind}
    output = force.get("output") or str(
        rng.choice(["motor-velocity", "motor-velocity", "load-acceleration", "load-angle"])
    )
    if "coherence" in force.get("columns", ""):
        force = dict(force, excitation="random")  # only the Welch estimate has a coherence
    test = {
        "output": output,
        "chain": [],
        "oversample": OVERSAMPLE,
        "excitation": force.get("excitation")
        or str(rng.choice(["random", "random", "random", "multisine", "multisine"])),
        "hold": force.get("hold") or str(rng.choice(["none", "none", "zero-order"])),
        "noise_pct": float(rng.uniform(1.0, 5.0)),
    }
    truth = {"kind": kind, "drive": drive, "current_limit_a": ilim, "effect": effect, "test": test}
    # band: the modes inside with room, the delay's phase visible
    top = max([ft] + ([effect["f_hz"]] if kind == "structural-mode" else []))
    f_hi = top * (rng.uniform(2.0, 4.0) if mode == "full" else rng.uniform(1.6, 2.4))
    if kind == "time-delay":
        f_hi = max(f_hi, rng.uniform(0.015, 0.04) / effect["delay_s"])
    if kind == "current-loop-lag":
        effect = {"kind": kind, "fc_hz": f_hi * _lu(rng, 0.4, 2.0)}
        truth["effect"] = effect
    res = _resonances(truth)
    f_lo = min(f for f, _ in res) * rng.uniform(0.15, 0.5)
    df_max = min(2 * z * f for f, z in res) * rng.uniform(0.4, 1.5)
    grid = "full" if test["excitation"] == "random" else str(rng.choice(["full", "full", "odd"]))
    thin = 2 if grid == "odd" else 1
    lo_n, hi_n = LINES[mode]
    pairs = [
        (fs, n)
        for fs in FS_CHOICES
        for n in NPERSEG_CHOICES
        if fs >= 8 * f_hi and fs / n <= df_max and lo_n <= (f_hi - f_lo) * n / fs / thin <= hi_n
    ]
    if not pairs:
        return None
    fs, nper = pairs[int(rng.integers(len(pairs)))]
    df = fs / nper
    test.update(fs_hz=fs, nperseg=nper, grid=grid, f_lo_hz=max(f_lo, 2 * df), f_hi_hz=f_hi)
    if test["excitation"] == "random":
        test.update(
            n_segments=int(rng.integers(16, 49 if kind in NONLINEAR_KINDS else 81)),
            exc_f_lo_hz=0.0,
            exc_f_hi_hz=f_hi + 10 * df,
        )
    else:
        test.update(n_periods=int(rng.integers(6, 13 if kind in NONLINEAR_KINDS else 21)))
    # sensor chain
    if output == "load-angle":
        f1 = min(_lu(rng, 0.05, 0.5), test["f_lo_hz"] / 3)
        f2 = f1 if rng.uniform() < 0.5 else min(_lu(rng, 0.05, 0.5), test["f_lo_hz"] / 3)
        test["chain"] += [
            {"type": "leaky-integration", "f_hz": round(f1, 4)},
            {"type": "leaky-integration", "f_hz": round(f2, 4)},
        ]
    lowpass = rng.uniform() < {"motor-velocity": 0.4, "load-acceleration": 0.6, "load-angle": 0.3}[output]
    if force.get("lowpass", lowpass):
        test["chain"].append(
            {
                "type": "lowpass",
                "f_hz": round(min(f_hi * _lu(rng, 2.0, 8.0), 0.45 * fs), 3),
                "order": int(rng.choice([2, 3, 4])),
            }
        )
    # levels
    nl = kind in NONLINEAR_KINDS
    n_lv = force.get("levels") or int(rng.choice([1, 2, 3], p=[0.25, 0.35, 0.4] if nl else [0.6, 0.25, 0.15]))
    band = (test.get("exc_f_lo_hz", test["f_lo_hz"]), test.get("exc_f_hi_hz", f_hi))
    if not nl:
        levels = sorted({round(float(x), 1) for x in rng.uniform(3.0, 60.0, n_lv)})
    else:
        if kind == "coulomb-friction":
            fp = rng.uniform(2.0, 30.0)
            lo, hi = fp * rng.uniform(1.3, 2.5), min(100.0, fp * rng.uniform(5.0, 15.0))
        elif kind == "current-limit":
            lp = rng.uniform(50.0, 150.0)
            hi = lp * rng.uniform(0.55, 1.0)
            lo = hi / rng.uniform(3.0, 6.0)
        else:
            lo = _lu(rng, 3.0, 15.0)
            hi = min(90.0, lo * rng.uniform(3.0, 8.0))
        if hi / lo < 2.0:
            return None
        three = [float(v) for v in np.round(np.geomspace(lo, hi, 3), 2)]
        levels = three if n_lv == 3 else ([three[0], three[2]] if n_lv == 2 else [three[int(rng.integers(3))]])
        kt = drive["Kt"]
        theta_lim = kt * ilim / drive["k"]
        if kind == "coulomb-friction":
            effect["Tc"] = fp / 100 * kt * ilim
            effect["torque_pct"] = fp
            s_v = _rms_of(truth, "motor-velocity", three[0] / 100 * ilim, band)
            effect["sigma_v_low"] = s_v
        elif kind == "current-limit":
            effect["limit_a"] = lp / 100 * ilim
            effect["limit_pct"] = lp
        elif kind == "stiffening-spring":
            s_x = _rms_of(truth, "twist", three[2] / 100 * ilim, band)
            k3 = rng.uniform(0.08, 0.5) * drive["k"] / (3 * s_x**2)
            effect["k3"] = k3
            effect["stiffening_pct"] = 100 * k3 * theta_lim**2 / drive["k"]
        else:
            s_x = _rms_of(truth, "twist", three[0] / 100 * ilim, band)
            gap = s_x * rng.uniform(0.15, 0.6)
            effect["gap"] = gap
            effect["half_width_pct"] = 100 * gap / theta_lim
    test["levels_pct"] = levels
    # the file style
    cols = (
        (["coherence", "std", "coherence+std", "none"], [0.3, 0.25, 0.2, 0.25])
        if test["excitation"] == "random"
        else (["std", "none"], [0.7, 0.3])
    )
    style = {
        "columns": force.get("columns") or str(rng.choice(cols[0], p=cols[1])),
        "metadata": "foreign" if rng.uniform() < 0.3 else "full",
        "limit_known": bool(rng.uniform() < 0.5),
    }
    style["metadata"] = force.get("metadata", style["metadata"])
    if style["metadata"] == "foreign" and (test["chain"] or test["hold"] != "none"):
        style["metadata"] = "full"  # the chain or the hold must be stated: without them the case is not identifiable
    truth["style"] = style
    truth["expect"] = _expectation(truth)
    return truth


def _expectation(truth: dict) -> dict:
    kind = truth["kind"]
    e = truth["effect"] or {}
    nl = kind in NONLINEAR_KINDS
    n_lv = len(truth["test"]["levels_pct"])
    exp = {
        "effects": [] if kind == "none" else [kind],
        "ambiguity_ok": bool(nl and (n_lv == 1 or kind in ("backlash", "stiffening-spring"))),
        "key": {},
        "nonlinear": {},
    }
    if kind in KEY_PARAM:
        exp["key"] = {f"{kind}.{KEY_PARAM[kind]}": e[KEY_PARAM[kind]]}
    if nl:
        absolute = truth["style"]["metadata"] == "full" and truth["style"]["limit_known"]
        rel, key, name = {
            "coulomb-friction": ("torque_pct", "Tc", "torque_nm"),
            "stiffening-spring": ("stiffening_pct", "k3", "cubic_stiffness"),
            "backlash": ("half_width_pct", "gap", "half_width_rad"),
            "current-limit": ("limit_pct", "limit_a", "limit_a"),
        }[kind]
        exp["nonlinear"] = {f"{kind}.{name}": e[key]} if absolute else {f"{kind}.{rel}": e[rel]}
    return exp


# ============================================================ identifiability (this script's own fit)
_BASE_FREE = ("Jm", "Jl", "Bm", "k", "c")


def _hypothesis_h(truth: dict, f: np.ndarray, base: dict, effects: list) -> np.ndarray:
    return truth_frf(truth, f, exact_hold=False, effects=effects, drive=base)


def _pack(base: dict, effects: list) -> tuple:
    names, x = [], []
    for n in _BASE_FREE:
        names.append(("base", n))
        x.append(math.log(base[n]))
    for i, e in enumerate(effects):
        for n in {
            "structural-mode": ("f_hz", "zeta", "strength"),
            "time-delay": ("delay_s",),
            "current-loop-lag": ("fc_hz",),
        }[e["kind"]]:
            names.append((i, n))
            x.append(math.log(e[n]))
    return names, np.array(x)


def _unpack(names: list, x: np.ndarray, base: dict, effects: list) -> tuple:
    b = dict(base)
    eff = [dict(e) for e in effects]
    for (where, n), v in zip(names, np.clip(x, -700.0, 700.0)):  # a wild step of the fit stays finite
        if where == "base":
            b[n] = math.exp(v)
        else:
            eff[where][n] = math.exp(v)
    return b, eff


def _residual(truth, f, target, sigma, names, base, effects):
    def fun(x):
        b, eff = _unpack(names, x, base, effects)
        r = (_hypothesis_h(truth, f, b, eff) - target) / sigma
        return np.concatenate([r.real, r.imag])

    return fun


def best_misfit(truth: dict, f, target, sigma, base: dict, effects: list, *, starts: int = 3) -> float:
    """Smallest Σ|Δ/σ|² of a hypothesis (base drive + *effects*, Kt held) over a few starts."""
    names, x0 = _pack(base, effects)
    fun = _residual(truth, f, target, sigma, names, base, effects)
    best = math.inf
    rng = np.random.default_rng(0)
    for j in range(starts):
        start = x0 if j == 0 else x0 + rng.normal(0.0, 0.3, x0.size)
        try:
            with np.errstate(all="ignore"):
                sol = optimize.least_squares(fun, start, method="lm", max_nfev=400 * x0.size)
        except (ValueError, OverflowError, np.linalg.LinAlgError):
            continue
        if not np.all(np.isfinite(sol.fun)):
            continue
        best = min(best, float(np.sum(sol.fun**2)))
    return best


def fisher_relative_std(truth: dict, f, sigma) -> float:
    """1σ relative uncertainty of the effect's key parameter (Fisher matrix at the truth, base parameters free)."""
    base = truth["drive"]
    effects = _effects_of(truth)
    names, x0 = _pack(base, effects)
    fun = _residual(truth, f, truth_frf(truth, f, exact_hold=False), sigma, names, base, effects)
    jac = np.empty((2 * len(f), x0.size))
    for i in range(x0.size):
        dx = np.zeros_like(x0)
        dx[i] = 1e-6
        jac[:, i] = (fun(x0 + dx) - fun(x0 - dx)) / 2e-6
    cov = np.linalg.pinv(2 * jac.T @ jac)
    key = names.index((0, KEY_PARAM[truth["kind"]]))
    return float(math.sqrt(max(cov[key, key], 0.0)))


def predicted_sigma(truth: dict, f: np.ndarray, level_pct: float) -> np.ndarray:
    """Expected random error of the estimate at *f* (the test's noise, input spectrum and averages)."""
    t = truth["test"]
    fs = t["fs_hz"]
    rms_a = level_pct / 100 * truth["current_limit_a"]
    band = (t.get("exc_f_lo_hz", t["f_lo_hz"]), t.get("exc_f_hi_hz", t["f_hi_hz"]))
    if t["excitation"] == "random":  # the record's spectrum reaches down to 1/duration: integrate on a log grid
        fg = np.geomspace(max(band[0], 2.0 / (t["nperseg"] * (t["n_segments"] + 1) / fs)), band[1], 4000)
        ms = float(np.trapezoid(np.abs(truth_frf(truth, fg, exact_hold=False)) ** 2, fg)) / (band[1] - band[0])
    else:
        ms = float(np.mean(np.abs(truth_frf(truth, _lines(truth), exact_hold=False)) ** 2))
    rms_y = rms_a * math.sqrt(ms)
    var_n = (t["noise_pct"] / 100 * rms_y) ** 2
    if t["excitation"] == "random":
        nd = welch_equivalent(signal.get_window("hann", t["nperseg"]), t["n_segments"], t["nperseg"] // 2)
        s_u = rms_a**2 / (band[1] - band[0])
        leak = smoothed_truth(truth, f, exact_hold=False)[1]
        return np.sqrt((var_n / (fs / 2) / s_u + leak) / nd)
    n_exc = len(_multisine_bins(truth))
    amp = rms_a * math.sqrt(2.0 / n_exc)
    return np.full(f.shape, math.sqrt(4 * var_n / (t["n_periods"] * amp**2 * t["nperseg"])))


def _lines(truth: dict) -> np.ndarray:
    t = truth["test"]
    df = t["fs_hz"] / t["nperseg"]
    if t["excitation"] == "multisine":
        return _multisine_bins(truth) * df
    k = np.arange(int(math.ceil(t["f_lo_hz"] / df)), int(math.floor(t["f_hi_hz"] / df)) + 1)
    return k * df


def _multisine_bins(truth: dict) -> np.ndarray:
    t = truth["test"]
    df = t["fs_hz"] / t["nperseg"]
    k = np.arange(int(math.ceil(t["f_lo_hz"] / df)), int(math.floor(t["f_hi_hz"] / df)) + 1)
    return k[k % 2 == 1] if t["grid"] == "odd" else k


def smoothed_truth(truth: dict, f: np.ndarray, *, exact_hold: bool = True) -> tuple:
    """E[H1] of the Hann-windowed Welch estimate and its leakage variance (flat input spectrum).

    A windowed segment's output transform is ``∫ H(ν) U(ν) W(f-ν) dν``: the estimate is
    the truth smoothed by ``|W|²`` (a bias), and the spread of H under the window,
    ``∫ |H(ν) - E[H1]|² |W(f-ν)|² dν / ∫|W|²``, is leakage noise (per average, relative
    to the input's power). Integrated over ±24 bins, 1/16 bin apart.
    """
    t = truth["test"]
    n = t["nperseg"]
    pad = 16
    w = np.abs(np.fft.fft(signal.get_window("hann", n), pad * n)) ** 2
    u = np.arange(-24 * pad, 24 * pad + 1)
    kern = w[u % (pad * n)]
    kern = kern / kern.sum()
    grid = np.asarray(f, float)[:, None] + u[None, :] / pad * (t["fs_hz"] / n)
    h = truth_frf(truth, grid.ravel(), exact_hold=exact_hold).reshape(grid.shape)
    mean = h @ kern
    return mean, (np.abs(h - mean[:, None]) ** 2) @ kern


def window_bias(truth: dict, f: np.ndarray, sigma: np.ndarray) -> float:
    """Σ|E[H1] − H|²/σ² of the Hann-windowed H1 over the lines *f*."""
    h = truth_frf(truth, f, exact_hold=False)
    return float(np.sum(np.abs(smoothed_truth(truth, f, exact_hold=False)[0] - h) ** 2 / sigma**2))


def linear_checks(truth: dict) -> tuple:
    """(passed, figures) of the identifiability checks of a linear case, on the predicted σ."""
    f1 = _lines(truth)
    levels = truth["test"]["levels_pct"]
    f = np.concatenate([f1] * len(levels))
    sigma = np.tile(predicted_sigma(truth, f1, levels[0]), len(levels))  # the same at every level
    n = f.size
    info = {"n_lines": int(n)}
    if truth["test"]["excitation"] == "random":
        info["window_bias"] = window_bias(truth, f1, sigma[: f1.size]) * len(levels)
    kind = truth["kind"]
    if kind == "none":
        return True, info
    target = truth_frf(truth, f, exact_hold=False)
    info["fisher_rel_std"] = fisher_relative_std(truth, f, sigma)
    if info["fisher_rel_std"] > 0.0125:
        return False, info
    base = truth["drive"]
    info["misfit_without"] = best_misfit(truth, f, target, sigma, base, [])
    if info["misfit_without"] < max(25.0, n):
        return False, info
    e = truth["effect"]
    alternatives = []
    if kind == "time-delay":
        alternatives.append((base, [{"kind": "current-loop-lag", "fc_hz": 1 / (2 * np.pi * e["delay_s"])}]))
    elif kind == "current-loop-lag":
        alternatives.append((base, [{"kind": "time-delay", "delay_s": 1 / (2 * np.pi * e["fc_hz"])}]))
    elif truth["test"]["output"] == "motor-velocity":
        # the structural pair read as the drive's own, the drive's pair as a structural mode
        d = base
        jtot = d["Jm"] + d["Jl"]
        ws = 2 * np.pi * e["f_hz"]
        jl_new = jtot * e["strength"] / (1 + e["strength"])
        jm_new = jtot - jl_new
        jred = jm_new * jl_new / jtot
        swapped = dict(d, Jm=jm_new, Jl=jl_new, k=ws**2 * jred, c=2 * e["zeta"] * ws * jred)
        alternatives.append(
            (
                swapped,
                [{"kind": "structural-mode", "f_hz": d["f_t_hz"], "zeta": d["zeta_t"], "strength": d["Jl"] / d["Jm"]}],
            )
        )
    worst = min((best_misfit(truth, f, target, sigma, b, eff) for b, eff in alternatives), default=math.inf)
    info["misfit_alternative"] = worst
    return worst >= max(25.0, n / 2), info


def _fit_linear_levels(truth: dict, frfs: list) -> float:
    """Misfit of one linear drive for all levels minus one drive per level (measured FRFs, measured σ)."""
    base = truth["drive"]
    total_sep = 0.0
    for fr in frfs:
        total_sep += best_misfit(truth, fr["f"], fr["h"], fr["sigma"], base, [], starts=2)
    f = np.concatenate([fr["f"] for fr in frfs])
    h = np.concatenate([fr["h"] for fr in frfs])
    s = np.concatenate([fr["sigma"] for fr in frfs])
    joint = best_misfit(truth, f, h, s, base, [], starts=2)
    return joint - total_sep


# ============================================================ the test: simulate, estimate, write
def simulate_case(truth: dict, rng) -> list:
    """Simulate every level of the test; returns one estimate per level (f, h, sigma, columns)."""
    t = truth["test"]
    fs, nper = t["fs_hz"], t["nperseg"]
    kind = truth["kind"]
    ilim = truth["current_limit_a"]
    delay = next((e["delay_s"] for e in _effects_of(truth) if e["kind"] == "time-delay"), 0.0)
    out = []
    for lv in t["levels_pct"]:
        rms_a = lv / 100 * ilim
        if t["excitation"] == "random":
            n_rec = nper * (t["n_segments"] + 1) // 2
            n_period, n_periods = n_rec, 1
        else:
            n_period, n_periods = nper, t["n_periods"]
            n_rec = n_period * n_periods
        nonlinear_rk4 = kind in ("coulomb-friction", "stiffening-spring", "backlash")
        sub = _substeps(truth) if nonlinear_rk4 else 1
        m = (2 * sub if nonlinear_rk4 else t["oversample"]) if t["hold"] == "none" else 1
        n_fine = n_period * m
        if t["excitation"] == "random":
            spec = _band_spectrum(rng, n_fine, fs * m, t["exc_f_lo_hz"], t["exc_f_hi_hz"])
        else:
            bins = _multisine_bins(truth)
            spec = np.zeros(n_fine // 2 + 1, complex)
            spec[bins] = np.exp(2j * np.pi * rng.uniform(size=bins.size))
        cmd_fine = _synth(spec, n_fine, fs * m)
        scale = rms_a / float(np.std(cmd_fine))
        cmd_fine *= scale
        cmd = cmd_fine[::m]
        if kind in LINEAR_KINDS or kind == "current-limit":
            plant_in = _synth(spec, n_fine, fs * m, delay) * scale if delay and t["hold"] == "none" else cmd_fine
            if kind == "current-limit":
                lim = truth["effect"]["limit_a"]
                plant_in = np.clip(plant_in, -lim, lim)
            y = simulate_linear(truth, plant_in, n_period=n_period, n_periods=n_periods)
        else:
            y = _simulate_rk4(truth, cmd_fine, n_period, n_periods, sub)
        y = y + rng.normal(0.0, t["noise_pct"] / 100 * float(np.std(y)), y.size)
        u_rec = np.tile(cmd, n_periods)
        if t["excitation"] == "random":
            est = h1_estimate(u_rec, y, fs, nper)
            f_all = est["f"]
            keep = np.isin(np.round(f_all / (fs / nper)).astype(int), np.round(_lines(truth) / (fs / nper)).astype(int))
            out.append(
                {
                    "f": f_all[keep],
                    "h": est["h"][keep],
                    "coherence": est["coherence"][keep],
                    "std": est["std"][keep],
                    "n_avg": est["n_avg"],
                    "level_pct": lv,
                }
            )
        else:
            est = periodic_estimate(u_rec, y, n_period, _multisine_bins(truth))
            out.append(
                {
                    "f": _lines(truth),
                    "h": est["h"],
                    "coherence": None,
                    "std": est["std"],
                    "n_avg": est["n_avg"],
                    "level_pct": lv,
                }
            )
    return out


def _substeps(truth: dict) -> int:
    """RK4 steps per sample: ω h ≤ 0.3 at the top of the band (and the stiffened spring), friction's v_s small."""
    t = truth["test"]
    d = truth["drive"]
    e = truth["effect"]
    per = 1.0 / t["fs_hz"]
    w_max = 2 * np.pi * max(t["f_hi_hz"], d["f_t_hz"] * (2.5 if e["kind"] == "stiffening-spring" else 1.0))
    sub = max(2, int(math.ceil(w_max * per / 0.3)))
    if e["kind"] == "coulomb-friction":
        # v_s = 2 h Tc / Jm keeps RK4 stable in the sticking region; make it < 2 % of the motor velocity RMS
        need = 2 * per * e["Tc"] / (d["Jm"] * 0.02 * e["sigma_v_low"])
        sub = max(sub, int(math.ceil(need)))
    return min(sub, 64)


def _simulate_rk4(truth: dict, cmd_fine: np.ndarray, n_period: int, n_periods: int, sub: int) -> np.ndarray:
    t = truth["test"]
    d = truth["drive"]
    e = truth["effect"]
    fs = t["fs_hz"]
    h = 1.0 / (fs * sub)
    prm = dict(d, kind=e["kind"], k3=e.get("k3", 0.0), gap=e.get("gap", 0.0))
    if e["kind"] == "coulomb-friction":
        prm.update(Tc=e["Tc"], vs=2 * h * e["Tc"] / d["Jm"])
        e["v_s"] = prm["vs"]
    # settle: ten times the slowest time constant of the linear drive and the chain, the input's periodic past
    a, _, _, _ = state_space(truth)
    slow = 1.0 / min(abs(np.linalg.eigvals(a).real))
    pre = int(math.ceil(10 * slow * fs))
    if t["excitation"] == "multisine":
        pre = n_period * min(40, int(math.ceil(pre / n_period)))
    else:
        pre = min(pre, n_period)
    per_fine = cmd_fine.size  # one period of the command at the input rate (m per sample)
    m_in = per_fine // n_period
    tail = cmd_fine[per_fine - pre * m_in :] if pre % n_period else np.tile(cmd_fine, pre // n_period)
    u = np.concatenate([tail, np.tile(cmd_fine, n_periods)])
    steps = (pre + n_periods * n_period) * sub
    if t["hold"] == "none":
        wm, al, _ = rk4_drive(prm, np.append(u, cmd_fine[0]).tolist(), h=h, n_steps=steps)
    else:
        wm, al, _ = rk4_drive(prm, u.tolist(), h=h, n_steps=steps, zoh_substeps=sub)
    raw = wm if t["output"] == "motor-velocity" else al
    rec = _apply_chain(truth, raw, fs * sub)[::sub]
    return rec[pre:]


def _fmt(x: float) -> str:
    return f"{x:.12g}"


def write_frf_csv(
    path: Path,
    f: np.ndarray,
    h: np.ndarray,
    *,
    output: str,
    header: dict,
    coherence: np.ndarray | None = None,
    std: np.ndarray | None = None,
) -> None:
    """An FRF CSV v1 file (README "File formats"), written here rather than by drivefreq."""
    lines = ["# format: drivefreq-frf 1", "# input: current", f"# output: {output}"]
    lines += [f"# {k}: {v}" for k, v in header.items()]
    cols = (
        ["f_hz", "re", "im"] + (["coherence"] if coherence is not None else []) + (["std"] if std is not None else [])
    )
    lines.append(",".join(cols))
    for i in range(f.size):
        row = [_fmt(f[i]), _fmt(h[i].real), _fmt(h[i].imag)]
        if coherence is not None:
            row.append(_fmt(float(np.clip(coherence[i], 0.0, 1.0))))
        if std is not None:
            row.append(_fmt(max(float(std[i]), 1e-300)))
        lines.append(",".join(row))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_frf_csv(path: Path) -> dict:
    """This script's reader of its own files: header dict, columns."""
    head, rows, cols = {}, [], None
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            key, _, value = line[1:].partition(":")
            head[key.strip()] = value.strip()
        elif cols is None:
            cols = line.split(",")
        elif line.strip():
            rows.append([float(v) for v in line.split(",")])
    data = np.array(rows)
    col = {name: data[:, j] for j, name in enumerate(cols)}
    return {
        "head": head,
        "f": col["f_hz"],
        "h": col["re"] + 1j * col["im"],
        "coherence": col.get("coherence"),
        "std": col.get("std"),
    }


def _chain_text(chain: list) -> str:
    parts = []
    for el in chain:
        if el["type"] == "leaky-integration":
            parts.append(f"leaky-integration:f_hz={el['f_hz']:g}")
        else:
            parts.append(f"lowpass:f_hz={el['f_hz']:g},order={el['order']}")
    return ";".join(parts)


def write_case(truth: dict, estimates: list, folder: Path) -> list:
    t = truth["test"]
    st = truth["style"]
    files = []
    for j, est in enumerate(estimates):
        head = {}
        if st["columns"] in ("coherence", "coherence+std") or st["metadata"] == "full":
            head["n_averages"] = est["n_avg"]
        multi = len(estimates) > 1 or truth["kind"] in NONLINEAR_KINDS
        if st["metadata"] == "full" or multi:
            head["amplitude_pct"] = f"{est['level_pct']:g}"
        if st["metadata"] == "full":
            if st["limit_known"]:
                head["current_limit_a"] = _fmt(truth["current_limit_a"])
            head["fs_hz"] = f"{t['fs_hz']:g}"
            head["command_hold"] = t["hold"]
            head["estimator"] = "H1" if t["excitation"] == "random" else "periodic"
            head["window"] = "hann" if t["excitation"] == "random" else "boxcar"
            head["nperseg"] = t["nperseg"]
            head["excitation.kind"] = t["excitation"]
            lo = t.get("exc_f_lo_hz", float(est["f"][0]))
            hi = t.get("exc_f_hi_hz", float(est["f"][-1]))
            head["excitation.f_lo_hz"] = _fmt(lo)
            head["excitation.f_hi_hz"] = _fmt(hi)
            if t["chain"]:
                head["sensor_chain"] = _chain_text(t["chain"])
        head["source"] = f"campaign_diagnose.py {truth['id']}"
        cols = st["columns"]
        name = f"{truth['id']}_L{j + 1}.csv"
        write_frf_csv(
            folder / name,
            est["f"],
            est["h"],
            output=t["output"],
            header=head,
            coherence=est["coherence"] if "coherence" in cols else None,
            std=est["std"] if "std" in cols else None,
        )
        files.append(name)
    return files


def make_case(
    seed: int, index: int, kind: str, nth: int, folder: Path, *, mode: str = "full", force: dict | None = None
) -> dict:
    """Draw until identifiable, simulate, write the files and truth.json into *folder*; returns the truth."""
    force = force or {}
    for attempt in range(500):
        rng = np.random.default_rng([seed, index, attempt])
        truth = draw_case(rng, kind, mode, nth, force)
        if truth is None:
            continue
        truth.update(id=f"c{index:04d}", seed=seed, index=index, attempt=attempt, mode=mode)
        if kind in LINEAR_KINDS:
            ok, info = linear_checks(truth)
            truth["checks"] = info
            if not ok:
                continue
            if info.get("window_bias", 0.0) > max(2.0, 0.02 * info["n_lines"]):
                truth["style"]["metadata"] = "full"  # the estimator's smoothing shows: the file must say how
                truth["expect"] = _expectation(truth)
        else:
            truth["checks"] = {"n_lines": int(_lines(truth).size * len(truth["test"]["levels_pct"]))}
        estimates = simulate_case(truth, rng)
        for est in estimates:
            est["sigma"] = est["std"]
        if kind in NONLINEAR_KINDS and len(estimates) > 1:
            lr = _fit_linear_levels(truth, estimates)
            truth["checks"]["level_misfit"] = lr
            if lr < max(25.0, truth["checks"]["n_lines"] / 2):
                continue
        folder.mkdir(parents=True, exist_ok=True)
        truth["files"] = write_case(truth, estimates, folder)
        truth["truth_chi2"] = _truth_chi2_own(truth, estimates)
        (folder / "truth.json").write_text(json.dumps(truth, indent=1, default=float), encoding="utf-8")
        return truth
    raise RuntimeError(f"case {index} ({kind}): no identifiable draw in 500 attempts")


def _truth_chi2_own(truth: dict, estimates: list) -> float | None:
    """χ² per line of the truth FRF against the estimates with this script's σ (linear cases)."""
    if truth["kind"] not in LINEAR_KINDS:
        return None
    num, n = 0.0, 0
    for est in estimates:
        z = (est["h"] - truth_frf(truth, est["f"])) / est["sigma"]
        use = est["sigma"] <= MAX_RELATIVE_STD * np.abs(est["h"])
        num += float(np.sum(np.abs(z[use]) ** 2))
        n += int(use.sum())
    return num / n if n else None


# ============================================================ running the engine and scoring
def _engine_command() -> list:
    exe = shutil.which("drivefreq")
    return [exe] if exe else [sys.executable, "-m", "drivefreq"]


_LADDER_FLAG = None


def ladder_flag(help_text: str) -> list:
    """``--ladder`` where the ladder is not yet the default (as the practice check does)."""
    return ["--ladder"] if "--ladder" in help_text and "--no-ladder" not in help_text else []


def engine_args(truth: dict, folder: Path, help_text: str) -> list:
    files = [str(folder / name) for name in truth["files"]]
    return ["compare", *files, "--json", "--fix", f"torque_constant={truth['drive']['Kt']!r}", *ladder_flag(help_text)]


def _run_cli(args: list, timeout_s: float) -> dict:
    t0 = time.perf_counter()
    try:
        p = subprocess.run(_engine_command() + args, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"_error": f"timeout after {timeout_s:g} s", "_seconds": time.perf_counter() - t0}
    secs = time.perf_counter() - t0
    if p.returncode or not p.stdout.strip():
        last = (p.stderr.strip().splitlines() or [f"exit {p.returncode}"])[-1]
        return {"_error": f"exit {p.returncode}: {last[:200]}", "_seconds": secs}
    doc = json.loads(p.stdout)
    doc["_seconds"] = secs
    return doc


#: Header keys of the contract that today's main refuses (exit 2); the retry leaves them out.
REFUSED_KEYS = ("command_hold",)


def run_engine(truth: dict, folder: Path, timeout_s: float) -> dict:
    """The engine's JSON for the case's files; where it refuses a header key of the contract, also its
    answer on copies without that key (``_retry_without_refused_keys``, scored separately)."""
    global _LADDER_FLAG
    if _LADDER_FLAG is None:
        _LADDER_FLAG = subprocess.run(_engine_command() + ["compare", "--help"], capture_output=True, text=True).stdout
    doc = _run_cli(engine_args(truth, folder, _LADDER_FLAG), timeout_s)
    err = doc.get("_error", "")
    if err.startswith("exit 2") and any(k in err for k in REFUSED_KEYS):
        copy = folder / "without_refused_keys"
        copy.mkdir(exist_ok=True)
        for name in truth["files"]:
            text = (folder / name).read_text(encoding="utf-8").splitlines()
            kept = [ln for ln in text if not any(ln.startswith(f"# {k}:") for k in REFUSED_KEYS)]
            (copy / name).write_text("\n".join(kept) + "\n", encoding="utf-8")
        doc["_retry_without_refused_keys"] = _run_cli(engine_args(truth, copy, _LADDER_FLAG), timeout_s)
    return doc


def _found(doc: dict) -> list:
    parts = str(doc.get("model", "")).split("+")
    extra = [] if parts[0] in ("two-inertia", "") else [f"structure:{parts[0]}"]
    return extra + [p for p in parts[1:] if p]


def _value(doc: dict, name: str):
    p = (doc.get("parameters") or {}).get(name)
    if p is None:
        return None, None
    return (p.get("value"), p.get("std")) if isinstance(p, dict) else (p, None)


def truth_chi2(truth: dict, folder: Path) -> float | None:
    """χ² per line of the truth FRF on the files' lines and σ (std, else coherence with n_averages)."""
    num, n = 0.0, 0
    for name in truth["files"]:
        fr = read_frf_csv(folder / name)
        if fr["std"] is not None:
            sig = fr["std"]
        elif fr["coherence"] is not None and "n_averages" in fr["head"]:
            coh = fr["coherence"]
            with np.errstate(divide="ignore", invalid="ignore"):
                sig = np.where(
                    coh > 0, np.abs(fr["h"]) * np.sqrt((1 - coh) / (coh * int(fr["head"]["n_averages"]))), np.inf
                )
        else:
            return None
        use = (fr["f"] > 0) & np.isfinite(sig) & (sig > 0) & (sig <= MAX_RELATIVE_STD * np.abs(fr["h"]))
        z = (fr["h"][use] - truth_frf(truth, fr["f"][use])) / sig[use]
        num += float(np.sum(np.abs(z) ** 2))
        n += int(use.sum())
    return num / n if n else None


def score_case(truth: dict, doc: dict, folder: Path) -> dict:
    """The per-case verdicts of the campaign (see the module docstring)."""
    kind = truth["kind"]
    exp = truth["expect"]
    r = {
        "id": truth["id"],
        "kind": kind,
        "levels": len(truth["test"]["levels_pct"]),
        "seconds": doc.get("_seconds"),
        "error": doc.get("_error"),
    }
    if r["error"]:
        r.update(found="error", correct=False, false_alarm=kind == "none", within=False)
        return r
    found = _found(doc)
    within = bool((doc.get("error") or {}).get("within_noise"))
    r["within"] = within
    r["chi2"] = (doc.get("error") or {}).get("chi2_per_line")
    amb = [a for a in (doc.get("ambiguities") or []) if isinstance(a, dict)]
    r["ambiguities"] = [a.get("effects") for a in amb]
    exact = sorted(found) == sorted(exp["effects"])
    by_amb = False
    if exp["ambiguity_ok"] and not exact:
        for a in amb:
            names = set(a.get("effects") or [])
            if exp["effects"][0] in names and a.get("next_test") and set(found) <= names:
                by_amb = True
    if not found:
        r["found"] = "ambiguity" if by_amb else "none"
    elif len(found) == 1:
        r["found"] = found[0]
    else:
        r["found"] = "several"
    if kind == "none":
        r["false_alarm"] = bool(found) or not within
        r["correct"] = not r["false_alarm"]
    else:
        r["correct"] = exact or by_amb
        r["false_alarm"] = False
    # frequencies and delays within 5 %
    if r["correct"] and exp["key"]:
        ok = True
        for name, want in exp["key"].items():
            got, _ = _value(doc, name)
            ok = ok and got is not None and abs(got / want - 1) <= 0.05
            r["key_rel_error"] = None if got is None else got / want - 1
        r["param_ok"] = ok
    if exp["nonlinear"] and exact:
        for name, want in exp["nonlinear"].items():
            got, _ = _value(doc, name)
            r["nl_rel_error"] = None if got is None else got / want - 1
    # z of the linear cases' parameters
    if r["correct"] and kind in LINEAR_KINDS:
        zs = []
        for name, key in BASE_NAMES.items():
            got, std = _value(doc, name)
            if got is not None and std:
                zs.append((got - truth["drive"][key]) / std)
        e = truth["effect"] if kind in EFFECT_NAMES else None
        if e:
            for pn in EFFECT_NAMES[kind]:
                got, std = _value(doc, f"{kind}.{pn}")
                if got is not None and std:
                    zs.append((got - e[pn]) / std)
        r["z"] = zs
    if kind in LINEAR_KINDS and r["chi2"] is not None:
        tc = truth_chi2(truth, folder)
        r["truth_chi2"] = tc
        r["chi2_ratio"] = r["chi2"] / tc if tc else None
    return r


def summarize(results: list) -> dict:
    eff = [r for r in results if r["kind"] != "none"]
    none = [r for r in results if r["kind"] == "none"]
    keyed = [r for r in results if "param_ok" in r]
    zs = np.array([z for r in results for z in r.get("z", [])])
    ratios = [r["chi2_ratio"] for r in results if r.get("chi2_ratio") is not None]
    nan = float("nan")
    return {
        "cases": len(results),
        "top1": float(np.mean([r["correct"] for r in eff])) if eff else nan,
        "false_alarm": float(np.mean([r["false_alarm"] for r in none])) if none else nan,
        "param_in_5pct": float(np.mean([r["param_ok"] for r in keyed])) if keyed else nan,
        "z_median": float(np.median(zs)) if zs.size else nan,
        "z_within2": float(np.mean(np.abs(zs) <= 2)) if zs.size else nan,
        "chi2_ratio": float(np.median(ratios)) if ratios else nan,
        "n_z": int(zs.size),
        "n_keyed": len(keyed),
        "n_ratio": len(ratios),
    }


def meets_targets(summary: dict) -> dict:
    """Target name -> (value, met)."""
    out = {}
    for name, (op, bound) in TARGETS.items():
        v = summary[name]
        met = (v >= bound) if op == ">=" else (abs(v) <= bound if op == "abs<=" else v <= bound)
        out[name] = (v, bool(met) and not math.isnan(v))
    return out


def result_line(summary: dict) -> str:
    keys = ("cases", "top1", "false_alarm", "param_in_5pct", "z_median", "z_within2", "chi2_ratio")
    return "RESULT campaign " + " ".join(f"{k}={summary[k]}" if k == "cases" else f"{k}={summary[k]:.3g}" for k in keys)


def report(results: list) -> str:
    cols = ["none", *KINDS[1:], "ambiguity", "several", "error"]
    short = {
        "none": "none",
        "structural-mode": "struct",
        "time-delay": "delay",
        "current-loop-lag": "lag",
        "coulomb-friction": "fric",
        "stiffening-spring": "spring",
        "backlash": "backl",
        "current-limit": "limit",
        "ambiguity": "ambig",
        "several": "sev",
        "error": "err",
    }
    lines = [
        "confusion matrix (rows: hidden effect; columns: what the final model added; ok: scored correct)",
        f"{'truth':<18}" + "".join(f"{short[c]:>7}" for c in cols) + f"{'ok':>7}{'n':>5}",
    ]
    for kind in KINDS:
        rows = [r for r in results if r["kind"] == kind]
        if not rows:
            continue
        counts = [sum(1 for r in rows if r["found"] == c or (c == "several" and r["found"] not in cols)) for c in cols]
        lines.append(
            f"{kind:<18}" + "".join(f"{n:>7}" for n in counts) + f"{sum(r['correct'] for r in rows):>7}{len(rows):>5}"
        )
    lines.append("")
    lines.append(
        f"{'per kind':<18}{'n':>4}{'correct':>9}{'within':>8}{'f/τ 5%':>8}{'χ² med':>10}{'truth χ²':>10}"
        f"{'ratio':>10}{'1 level':>9}{'s/case':>8}"
    )
    for kind in KINDS:
        rows = [r for r in results if r["kind"] == kind]
        if not rows:
            continue
        keyed = [r["param_ok"] for r in rows if "param_ok" in r]
        chi = [r["chi2"] for r in rows if r.get("chi2") is not None]
        tch = [r["truth_chi2"] for r in rows if r.get("truth_chi2") is not None]
        rat = [r["chi2_ratio"] for r in rows if r.get("chi2_ratio") is not None]
        one = [r["correct"] for r in rows if r["levels"] == 1]
        secs = [r["seconds"] for r in rows if r.get("seconds")]

        def med(v):
            return f"{np.median(v):.3g}" if v else "–"

        lines.append(
            f"{kind:<18}{len(rows):>4}{np.mean([r['correct'] for r in rows]):>9.2f}"
            f"{np.mean([r.get('within', False) for r in rows]):>8.2f}"
            f"{(f'{np.mean(keyed):.2f}' if keyed else '–'):>8}{med(chi):>10}{med(tch):>10}{med(rat):>10}"
            f"{(f'{np.mean(one):.2f}/{len(one)}' if one else '–'):>9}{med(secs):>8}"
        )
    errors = [r for r in results if r.get("error")]
    if errors:
        lines.append("")
        lines.append(f"{len(errors)} failed runs, e.g. {errors[0]['id']}: {errors[0]['error']}")
    return "\n".join(lines)


# ============================================================ the campaign
def allocation(n_cases: int, seed: int, only: str | None) -> list:
    """Kinds of the cases: 'none' twice as often as each effect (false alarms need the count), shuffled."""
    if only:
        return [only] * n_cases
    weights = [2] + [1] * (len(KINDS) - 1)
    total = sum(weights)
    counts = [n_cases * w // total for w in weights]
    for i in range(n_cases - sum(counts)):
        counts[1 + i % (len(KINDS) - 1)] += 1
    kinds = [k for k, c in zip(KINDS, counts) for _ in range(c)]
    np.random.default_rng([seed, 999]).shuffle(kinds)
    return kinds


def _work_item(item: tuple) -> dict:
    seed, index, kind, nth, work, timeout_s, reuse = item
    folder = Path(work) / f"seed{seed}" / f"c{index:04d}_{kind}"
    tfile = folder / "truth.json"
    t0 = time.perf_counter()
    if tfile.exists():
        truth = json.loads(tfile.read_text(encoding="utf-8"))
    else:
        truth = make_case(seed, index, kind, nth, folder)
    gen_s = time.perf_counter() - t0
    rfile = folder / "result.json"
    if reuse and rfile.exists():
        doc = json.loads(rfile.read_text(encoding="utf-8"))
    else:
        doc = run_engine(truth, folder, timeout_s)
        rfile.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    r = score_case(truth, doc, folder)
    retry = doc.get("_retry_without_refused_keys")
    r["retry"] = score_case(truth, retry, folder) if retry else {k: v for k, v in r.items()}
    r["gen_seconds"] = gen_s
    return r


def self_checks() -> list:
    """The simulators against the closed form (z of the estimates) and RK4's energy; raises on failure."""
    lines = []
    base = {
        "Jm": 1.2e-3,
        "Jl": 2.0e-3,
        "Bm": 0.03,
        "Bl": 0.0,
        "k": 12.0,
        "c": 0.015,
        "Kt": 0.8,
        "f_t_hz": 20.1,
        "zeta_t": 0.02,
    }
    designs = [
        (
            "random, band-limited command, structural mode + lag in series, tach low-pass",
            {
                "excitation": "random",
                "hold": "none",
                "output": "motor-velocity",
                "chain": [{"type": "lowpass", "f_hz": 180.0, "order": 3}],
            },
            [
                {"kind": "structural-mode", "f_hz": 33.0, "zeta": 0.05, "strength": 0.3},
                {"kind": "current-loop-lag", "fc_hz": 60.0},
            ],
        ),
        (
            "random, zero-order hold, fractional delay, load angle through two leaky integrators",
            {
                "excitation": "random",
                "hold": "zero-order",
                "output": "load-angle",
                "chain": [{"type": "leaky-integration", "f_hz": 0.1}, {"type": "leaky-integration", "f_hz": 0.1}],
            },
            [{"kind": "time-delay", "delay_s": 0.00137}],
        ),
        (
            "multisine, band-limited command with delay, load acceleration, anti-alias low-pass",
            {
                "excitation": "multisine",
                "hold": "none",
                "output": "load-acceleration",
                "chain": [{"type": "lowpass", "f_hz": 150.0, "order": 4}],
            },
            [{"kind": "time-delay", "delay_s": 0.00042}],
        ),
    ]
    # zero-order hold up to fs/8, where the alias terms of the hold are several % (k = 0 alone: mean |z|² ≈ 20)
    designs.append(
        (
            "random, zero-order hold to fs/8, delay, tachometer",
            {
                "excitation": "random",
                "hold": "zero-order",
                "output": "motor-velocity",
                "chain": [],
                "f_hi_hz": 125.0,
                "exc_f_hi_hz": 135.0,
            },
            [{"kind": "time-delay", "delay_s": 0.00037}],
        )
    )
    rng = np.random.default_rng(12345)
    for label, test, effects in designs:
        truth = _check_truth(base, test, effects[0]["kind"])
        truth["effect"] = effects[0]
        truth["extra_effects"] = effects[1:]
        est = simulate_case(truth, rng)[0]
        lines.append(_z_check(label, truth, est))
    # RK4 path with the nonlinearity off (k3 = 0), motor velocity through a low-pass
    truth = _check_truth(
        base,
        {
            "excitation": "random",
            "hold": "none",
            "output": "motor-velocity",
            "chain": [{"type": "lowpass", "f_hz": 150.0, "order": 2}],
        },
        "stiffening-spring",
    )
    truth["effect"] = {"kind": "stiffening-spring", "k3": 0.0}
    est = simulate_case(truth, rng)[0]
    lines.append(_z_check("RK4 with the nonlinearity off, band-limited command, tach low-pass", truth, est))
    # energy: no damping, no input, 2e5 steps at ω h = 0.05; RK4 loses (ω h)^6/72 per step
    for label, k3 in (("linear spring", 0.0), ("stiffening spring", 2e4)):
        prm = dict(base, Bm=0.0, c=0.0, kind="stiffening-spring", k3=k3)
        h = 0.05 / (2 * np.pi * 20.1)
        x0 = (3.0, -1.0, 0.02)

        def energy(wm_, wl_, x_):
            return 0.5 * base["Jm"] * wm_**2 + 0.5 * base["Jl"] * wl_**2 + 0.5 * base["k"] * x_**2 + 0.25 * k3 * x_**4  # noqa: B023

        _, _, end = rk4_drive(prm, [0.0] * 200000, h=h, n_steps=200000, zoh_substeps=1, state=x0)
        drift = abs(energy(*end) / energy(*x0) - 1)
        # RK4 loses (ω h)^6/72 of the energy per step; bound it at the stiffest point of the motion,
        # x_max from ½k x² + ¼k3 x⁴ = E, with ω the free-free frequency there, times 2
        e0 = energy(*x0)
        x_max = (
            math.sqrt((-base["k"] + math.sqrt(base["k"] ** 2 + 4 * k3 * e0)) / k3)
            if k3
            else math.sqrt(2 * e0 / base["k"])
        )
        stiff = math.sqrt((base["k"] + 3 * k3 * x_max**2) / base["k"])
        bound = 2 * 200000 * (0.05 * stiff) ** 6 / 72
        if not drift <= bound:
            raise AssertionError(f"RK4 energy drift {drift:.3g} with the {label} exceeds {bound:.3g}")
        lines.append(f"check RK4 energy, {label}, undamped, 2e5 steps: relative drift {drift:.2g} (bound {bound:.2g})")
    return lines


def _check_truth(base: dict, test: dict, kind: str) -> dict:
    t = dict(
        test,
        oversample=OVERSAMPLE,
        fs_hz=1000.0,
        nperseg=4096,
        f_lo_hz=1.0,
        f_hi_hz=100.0,
        noise_pct=1.0,
        levels_pct=[20.0],
        grid="full",
    )
    if test["excitation"] == "random":
        t.update(n_segments=120, exc_f_lo_hz=0.0, exc_f_hi_hz=110.0)
    else:
        t.update(n_periods=30, f_lo_hz=0.5)
    t.update(test)
    return {"kind": kind, "drive": dict(base), "current_limit_a": 2.0, "effect": None, "test": t, "id": "check"}


def _z_check(label: str, truth: dict, est: dict) -> str:
    h_true = truth_frf(truth, est["f"])
    z = (est["h"] - h_true) / est["std"]
    good = (est["coherence"] > 0.5) if est["coherence"] is not None else np.ones(z.size, bool)
    if truth["test"]["excitation"] == "random":  # leave out lines where the window's smoothing exceeds 0.2σ
        good &= np.abs(smoothed_truth(truth, est["f"])[0] - h_true) <= 0.2 * est["std"]
    zz = z[good]
    m2 = float(np.mean(np.abs(zz) ** 2))
    # E|z|² = 1 for a right simulator and estimator; over ≥ 60 lines the mean's spread is ≲ 0.13 and σ
    # from an estimated coherence adds ≲ 10 %: 0.7–1.35, and no line beyond 5σ
    ok = zz.size >= 60 and 0.7 <= m2 <= 1.35 and float(np.max(np.abs(zz))) < 5.0
    msg = f"check {label}: {zz.size} lines, mean |z|² {m2:.3f}, max |z| {float(np.max(np.abs(zz))):.2f}"
    if not ok:
        raise AssertionError("simulator disagrees with the closed form: " + msg)
    return msg


def main(argv: list | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", type=Path, default=None, help="folder for the generated cases (default: a temp dir)")
    ap.add_argument("--only", choices=KINDS, default=None, help="run one effect kind")
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--timeout-s", type=float, default=300.0, help="per engine run; a timeout is a failed case")
    ap.add_argument("--reuse-results", action="store_true", help="score the engine results saved in --work")
    ap.add_argument("--skip-checks", action="store_true", help="leave out the simulator self-checks")
    ap.add_argument("--write-subset", type=Path, default=None, help="write the 20-case subset into DIR and stop")
    args = ap.parse_args(argv)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # the engine runs (subprocesses) share two cores
    t_start = time.perf_counter()
    work = args.work or Path(tempfile.mkdtemp(prefix="campaign-"))
    work.mkdir(parents=True, exist_ok=True)
    if not args.skip_checks:
        for line in self_checks():
            print(line, flush=True)
    if args.write_subset is not None:
        write_subset(args.write_subset, args.seed)
        return 0
    kinds = allocation(args.cases, args.seed, args.only)
    seen: dict = {}
    items = []
    for i, kind in enumerate(kinds):
        nth = seen.get(kind, 0)
        seen[kind] = nth + 1
        items.append((args.seed, i, kind, nth, str(work), args.timeout_s, args.reuse_results))
    results = []
    with multiprocessing.Pool(args.processes) as pool:
        for r in pool.imap_unordered(_work_item, items):
            results.append(r)
            q = r["retry"]
            print(
                f"{r['id']} {r['kind']:<18} found {r['found']:<18} {'ok ' if r['correct'] else 'BAD'} "
                f"(without refused keys: {q['found']} {'ok' if q['correct'] else 'BAD'}, χ² "
                f"{q.get('chi2') if q.get('chi2') is None else round(q['chi2'], 3)}) "
                f"[{len(results)}/{len(items)}, {(r.get('seconds') or 0) + (q.get('seconds') or 0):.0f} s]",
                flush=True,
            )
    results.sort(key=lambda r: r["id"])
    (work / f"results_seed{args.seed}.json").write_text(json.dumps(results, indent=1, default=float), encoding="utf-8")
    retried = [r["retry"] for r in results]
    n_retried = sum(1 for r in results if r.get("error") and "command_hold" in r["error"])
    if n_retried:
        print(
            f"--- the engine refused the header key(s) {', '.join(REFUSED_KEYS)} in {n_retried} cases; "
            "its answers on copies without them:"
        )
        print(report(retried))
        print(result_line(summarize(retried)).replace("RESULT campaign ", "figures without refused keys: "))
        print("--- as written (a refused file counts as a failed case):")
    summary = summarize(results)
    print(report(results))
    print(
        f"z over {summary['n_z']} parameters, param_in_5pct over {summary['n_keyed']} cases, chi2_ratio over "
        f"{summary['n_ratio']} cases (files without uncertainty columns have no σ to compare on); "
        f"cases in {work}; {time.perf_counter() - t_start:.0f} s"
    )
    print(result_line(summary))
    return 0


# ============================================================ the subset of the test suite
#: The subset: (kind, forced design) — every kind, "none" four times, a nonlinear effect at one level.
_PLAIN = {"output": "motor-velocity", "hold": "none", "lowpass": False, "metadata": "foreign"}
SUBSET = [
    ("none", dict(_PLAIN, columns="coherence")),
    ("none", {"hold": "zero-order", "columns": "std"}),
    ("none", {"output": "load-angle", "columns": "coherence+std"}),
    ("none", {"excitation": "multisine", "columns": "none"}),
    ("structural-mode", {"output": "motor-velocity", "columns": "coherence"}),
    ("structural-mode", {"output": "load-acceleration", "columns": "std"}),
    ("time-delay", dict(_PLAIN, columns="coherence+std")),
    ("time-delay", {"hold": "zero-order", "excitation": "multisine", "columns": "std"}),
    ("current-loop-lag", {"columns": "std"}),
    ("current-loop-lag", {"columns": "none"}),
    ("coulomb-friction", {"levels": 3, "columns": "coherence"}),
    ("coulomb-friction", {"levels": 1}),
    ("stiffening-spring", {"levels": 3, "columns": "std"}),
    ("stiffening-spring", {"levels": 2}),
    ("backlash", {"levels": 3, "columns": "coherence+std"}),
    ("backlash", {"levels": 1, "excitation": "multisine", "columns": "std"}),
    ("current-limit", {"levels": 3, "columns": "std"}),
    ("current-limit", {"levels": 2, "hold": "zero-order", "columns": "none"}),
    ("structural-mode", {"output": "motor-velocity", "excitation": "multisine", "columns": "std"}),
    ("time-delay", {"output": "load-acceleration", "columns": "coherence"}),
]


def write_subset(folder: Path, seed: int) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    truths = {}
    seen: dict = {}
    for i, (kind, force) in enumerate(SUBSET):
        nth = seen.get(kind, 0)
        seen[kind] = nth + 1
        with tempfile.TemporaryDirectory() as tmp:
            truth = make_case(seed, i, kind, nth, Path(tmp), mode="subset", force=force)
            for name in truth["files"]:
                shutil.copy(Path(tmp) / name, folder / name)
        truths[truth["id"]] = truth
        print(
            f"subset {truth['id']}: {kind}, {len(truth['files'])} file(s), {truth['checks']['n_lines']} lines",
            flush=True,
        )
    (folder / "truth.json").write_text(json.dumps(truths, indent=1, default=float), encoding="utf-8")
    (folder / "README.md").write_text(_subset_readme(truths, seed), encoding="utf-8")


def _subset_readme(truths: dict, seed: int) -> str:
    rows = []
    for cid, t in truths.items():
        d, e, ts = t["drive"], t["effect"] or {}, t["test"]
        hidden = t["kind"]
        if t["kind"] in KEY_PARAM:
            hidden += f" {KEY_PARAM[t['kind']]}={e[KEY_PARAM[t['kind']]]:.4g}"
        for key in ("torque_pct", "stiffening_pct", "half_width_pct", "limit_pct"):
            if key in e:
                hidden += f" {key}={e[key]:.3g}"
        rows.append(
            f"| {cid} | {hidden} | {d['f_t_hz']:.3g} Hz, ζ {d['zeta_t']:.3g}, Jl/Jm {d['Jl'] / d['Jm']:.2g} | "
            f"{ts['output']}{' (' + _chain_text(ts['chain']) + ')' if ts['chain'] else ''} | "
            f"{ts['excitation']}, hold {ts['hold']}, fs {ts['fs_hz']:g} Hz, nperseg {ts['nperseg']} | "
            f"{', '.join(f'{x:g}' for x in ts['levels_pct'])} | {t['style']['columns']}, "
            f"{t['style']['metadata']} header |"
        )
    return "\n".join(
        [
            "# Diagnosis campaign subset (issue 13)",
            "",
            "Generated by `tests/bench/campaign_diagnose.py` (not by drivefreq: its own simulator and FRF writer),",
            f"with `python tests/bench/campaign_diagnose.py --write-subset tests/data/campaign --seed {seed}`.",
            "The cases are drawn like the campaign's but with fewer lines (20–48 per file) so that",
            "`tests/analysis/test_campaign_subset.py` runs in about a minute. `truth.json` holds each case's",
            "truth (drive, hidden effect, test design, file style, expected answer); parameters are SI, motor",
            "side. Levels are `amplitude_pct` (excitation RMS in % of the current limit `current_limit_a` of",
            "truth.json, written into the files only where the style says the limit is known).",
            "",
            "| case | hidden | drive | output (sensor chain) | test | levels % | columns, header |",
            "|---|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    )


if __name__ == "__main__":
    sys.exit(main())
