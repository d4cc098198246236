"""A test simulator that shares no code with drivefreq's rig, models or fit (issue 13's acceptance).

The drive's continuous equations are written out here (Good, Sweet & Strobel
1985, eq. 2, motor side; states ωm, ωl, Δθ):

    Jm ω̇m = Kt i − Bm ωm − k Δθ − c (ωm − ωl) − T_f(ωm)
    Jl ω̇l = −Bl ωl + k Δθ + c (ωm − ωl)
    Δθ̇   = ωm − ωl

Linear tests: the current path's extra blocks (a structural mode's pair
``[(s/ωa)² + 2ζ s/ωa + 1]/[(s/ωr)² + 2ζ s/ωr + 1]``, a delay) and the drive
are simulated as ``scipy.signal.lsim`` does — the exact discretization of
the continuous state equations for an input linear between samples
(``cont2discrete(..., method="foh")``), run as second-order sections
(``sosfilt``, fast and well conditioned) — on a grid 8× finer than the
sample rate, driven by band-limited Gaussian current noise made periodic
over the record (so the record is the periodic steady state: one pass of the
record first, then the record), and sampled; H1 and coherence by
``scipy.signal``'s Welch estimates (Hann, half overlap). Nonlinear tests (Coulomb friction
``Tc tanh(ωm/v_s)``, a cubic spring, a dead zone): ``scipy.integrate.solve_ivp``
(RK45) of the equations above with the command interpolated linearly on the
fine grid. Only numpy and scipy are used; the results are drivefreq FRF
objects (a data container) with the metadata a test file would carry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate, signal

#: Oversampling of the continuous command (the hold of the sampled command is then sinc²(f/(8 fs)) ≈ 1).
OVERSAMPLE = 8


@dataclass
class Drive:
    """Two-inertia drive parameters (SI, motor side)."""

    Jm: float
    Jl: float
    Bm: float
    k: float
    c: float
    Kt: float
    Bl: float = 0.0
    Tc: float = 0.0          # Coulomb friction torque at the motor, N·m
    k3: float = 0.0          # cubic spring coefficient, N·m/rad³
    gap: float = 0.0         # backlash half-width, rad
    modes: list = field(default_factory=list)    # (f_hz, zeta, strength) pairs in the current path
    delay_s: float = 0.0


#: The base axis of the paper (reference.md): Jm, Jl, k, c, Bm, Kt.
BASE = dict(Jm=0.985e-3, Jl=1.0e-3, Bm=0.0369, k=1.998, c=0.009, Kt=0.985)


def _drive_ss(d: Drive, output: str):
    a = np.array([[-(d.Bm + d.c) / d.Jm, d.c / d.Jm, -d.k / d.Jm],
                  [d.c / d.Jl, -(d.Bl + d.c) / d.Jl, d.k / d.Jl],
                  [1.0, -1.0, 0.0]])
    b = np.array([[d.Kt / d.Jm], [0.0], [0.0]])
    rows = {"motor-velocity": [1.0, 0.0, 0.0], "load-velocity": [0.0, 1.0, 0.0]}
    c = np.array([rows[output]]) if output in rows else a[1:2].copy()   # load-acceleration
    return a, b, c, np.zeros((1, 1))


def _series(first, second):
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
    return a, np.vstack([b1, b2 @ d1]), np.hstack([d2 @ c1, c2]), d2 @ d1


def linear_system(d: Drive, output: str):
    """(A, B, C, D) from the current command to the output: the modes' blocks, then the drive (no delay)."""
    sys = None
    for f_hz, zeta, strength in d.modes:
        wr = 2 * math.pi * f_hz
        wa = wr / math.sqrt(1 + strength)
        block = signal.tf2ss([1 / wa**2, 2 * zeta / wa, 1.0], [1 / wr**2, 2 * zeta / wr, 1.0])
        block = tuple(np.atleast_2d(m) for m in block)
        sys = block if sys is None else _series(sys, block)
    drive = _drive_ss(d, output)
    return drive if sys is None else _series(sys, drive)


def band_noise(rng, n: int, fs_hz: float, f_max_hz: float, rms: float) -> np.ndarray:
    """Gaussian noise with a flat spectrum 0 < f ≤ f_max, periodic over n samples, scaled to *rms*."""
    spec = np.zeros(n // 2 + 1, complex)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    band = (f > 0) & (f <= f_max_hz)
    spec[band] = rng.normal(size=band.sum()) + 1j * rng.normal(size=band.sum())
    x = np.fft.irfft(spec, n)
    return x * (rms / x.std())


def simulate_linear(d: Drive, *, output="motor-velocity", fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0,
                    rms_a=1.0, noise_rel=0.02, seed=0):
    """(command, output) sampled at fs: lsim on the 8× grid from the periodic steady state, output noise added."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    fine = band_noise(rng, n * OVERSAMPLE, fs_hz * OVERSAMPLE, f_max_hz, rms_a)
    shift = int(round(d.delay_s * fs_hz * OVERSAMPLE))
    plant_in = np.roll(fine, shift)                          # the delay, a whole number of fine samples
    a, b, c, dd = linear_system(d, output)
    ad, bd, cd, ddd, _ = signal.cont2discrete((a, b, c, dd), 1.0 / (fs_hz * OVERSAMPLE), method="foh")
    sos = signal.zpk2sos(*signal.ss2zpk(ad, bd, cd, ddd))
    _, state = signal.sosfilt(sos, plant_in, zi=np.zeros((sos.shape[0], 2)))   # a first pass of the record ...
    y, _ = signal.sosfilt(sos, plant_in, zi=state)                             # ... then the record from there
    y = y[::OVERSAMPLE]
    y = y + rng.normal(0.0, noise_rel * y.std(), y.size)
    return fine[::OVERSAMPLE], y


def simulate_nonlinear(d: Drive, *, output="motor-velocity", fs_hz=1000.0, duration_s=30.0, f_max_hz=60.0,
                       rms_a=1.0, noise_rel=0.02, seed=0, settle_s=2.0):
    """(command, output) of the nonlinear drive by solve_ivp (RK45), the command linear on the 8× grid."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    n_settle = int(round(settle_s * fs_hz))
    fine = band_noise(rng, n * OVERSAMPLE, fs_hz * OVERSAMPLE, f_max_hz, rms_a)
    fine = np.concatenate([fine[-n_settle * OVERSAMPLE:], fine])          # the periodic past, to settle
    t = np.arange(fine.size) / (fs_hz * OVERSAMPLE)
    v_s = 1e-3 * max(d.Kt * rms_a / (d.Jm + d.Jl) / (2 * math.pi * 5.0), 1e-9)   # tanh width: 0.1 % of a typical speed

    def spring(x):
        if d.gap > 0:
            return d.k * (np.sign(x) * np.maximum(np.abs(x) - d.gap, 0.0))
        return d.k * x + d.k3 * x**3

    def rhs(time, s):
        wm, wl, x = s
        i = np.interp(time, t, fine)
        ts = spring(x) + d.c * (wm - wl)
        return [(d.Kt * i - d.Bm * wm - ts - d.Tc * math.tanh(wm / v_s)) / d.Jm, (ts - d.Bl * wl) / d.Jl, wm - wl]

    t_out = np.arange(n_settle + n) / fs_hz
    sol = integrate.solve_ivp(rhs, (0.0, t_out[-1]), [0.0, 0.0, 0.0], t_eval=t_out, max_step=0.25 / fs_hz,
                              rtol=1e-7, atol=1e-10)
    wm, wl, x = sol.y
    if output == "motor-velocity":
        y = wm
    else:   # load acceleration from the load equation
        y = (spring(x) + d.c * (wm - wl) - d.Bl * wl) / d.Jl
    y = y[n_settle:]
    y = y + rng.normal(0.0, noise_rel * y.std(), y.size)
    return fine[n_settle * OVERSAMPLE::OVERSAMPLE], y


def h1(u: np.ndarray, y: np.ndarray, fs_hz: float, nperseg: int, f_lo_hz: float, f_hi_hz: float):
    """Welch H1 and coherence (Hann, half overlap) at lines f_lo..f_hi, and the number of segments."""
    kw = dict(fs=fs_hz, window="hann", nperseg=nperseg, noverlap=nperseg // 2)
    f, pxy = signal.csd(u, y, **kw)
    _, pxx = signal.welch(u, **kw)
    _, pyy = signal.welch(y, **kw)
    keep = (f >= f_lo_hz) & (f <= f_hi_hz)
    coh = np.clip(np.abs(pxy) ** 2 / (pxx * pyy), 0.0, 1.0)
    n_seg = (u.size - nperseg) // (nperseg // 2) + 1
    return f[keep], (pxy / pxx)[keep], coh[keep], n_seg


def frf_of(u, y, *, fs_hz, nperseg=2048, f_lo_hz=0.5, f_hi_hz=100.0, output="motor-velocity", metadata=None):
    """A drivefreq FRF of the H1 estimate with coherence and n_averages (the Welch-equivalent count, floored)."""
    from drivefreq import FRF

    f, h, coh, n_seg = h1(u, y, fs_hz, nperseg, f_lo_hz, f_hi_hz)
    # Welch (1967): half-overlapped Hann segments (correlation 1/6) are worth n/(1 + 2(1 − 1/n)/36) averages
    n_avg = int(n_seg / (1 + 2 * (1 - 1 / n_seg) * (1 / 6) ** 2))
    return FRF(f_hz=f, h=h, coherence=coh, n_averages=n_avg, input="current", output=output,
               metadata=dict(metadata or {}))
