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
(``cont2discrete(..., method="foh")``), run pole by pole (``lfilter``, fast
and well conditioned) — on a grid 8× finer than the
sample rate, driven by band-limited Gaussian current noise made periodic
over the record (so the record is the periodic steady state: one pass of the
record first, then the record), and sampled; H1 and coherence by
``scipy.signal``'s Welch estimates (Hann, half overlap). Nonlinear tests (Coulomb friction
``Tc tanh(ωm/v_s)``, a cubic spring, a dead zone): fixed-step RK4 of the
equations above — the diagnosis campaign's integrator
(``tests/bench/campaign_diagnose.py``), checked against
``scipy.integrate.solve_ivp`` in ``test_outside_sim.py`` — with the
continuous command known at every half step.
Only numpy and scipy are used; the results are drivefreq FRF objects (a
data container) with the metadata a test file would carry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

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
    Tc: float = 0.0  # Coulomb friction torque at the motor, N·m
    k3: float = 0.0  # cubic spring coefficient, N·m/rad³
    gap: float = 0.0  # backlash half-width, rad
    modes: list = field(default_factory=list)  # (f_hz, zeta, strength[, zeta_anti]) pairs in the current path
    delay_s: float = 0.0
    lag_hz: float = 0.0  # current-loop bandwidth of a first-order lag 1/(s/(2π lag_hz) + 1); 0: none
    v_s: float | None = None  # Coulomb friction's tanh width, rad/s; default 2 h Tc/Jm (RK4 stays stable)


#: The base axis of the paper (reference.md): Jm, Jl, k, c, Bm, Kt.
BASE = dict(Jm=0.985e-3, Jl=1.0e-3, Bm=0.0369, k=1.998, c=0.009, Kt=0.985)


def _drive_ss(d: Drive, output: str):
    a = np.array(
        [
            [-(d.Bm + d.c) / d.Jm, d.c / d.Jm, -d.k / d.Jm],
            [d.c / d.Jl, -(d.Bl + d.c) / d.Jl, d.k / d.Jl],
            [1.0, -1.0, 0.0],
        ]
    )
    b = np.array([[d.Kt / d.Jm], [0.0], [0.0]])
    rows = {"motor-velocity": [1.0, 0.0, 0.0], "load-velocity": [0.0, 1.0, 0.0]}
    c = np.array([rows[output]]) if output in rows else a[1:2].copy()  # load-acceleration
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
    for f_hz, zeta, strength, *anti in d.modes:
        wr = 2 * math.pi * f_hz
        wa = wr / math.sqrt(1 + strength)
        za = anti[0] if anti else zeta  # the anti-resonance's damping (default the resonance's)
        block = signal.tf2ss([1 / wa**2, 2 * za / wa, 1.0], [1 / wr**2, 2 * zeta / wr, 1.0])
        block = tuple(np.atleast_2d(m) for m in block)
        sys = block if sys is None else _series(sys, block)
    if d.lag_hz > 0:
        block = tuple(np.atleast_2d(m) for m in signal.tf2ss([1.0], [1 / (2 * math.pi * d.lag_hz), 1.0]))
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


def periodic_response(abcd, x: np.ndarray, dt: float) -> np.ndarray:
    """The steady-state response of a continuous system to an input periodic over *x* (linear between samples).

    The exact discretization (``cont2discrete``, first-order hold) run in the discrete system's modal
    coordinates, one first-order recurrence (``lfilter``) a pole: well conditioned whatever the spread
    of the system's scales. A first pass of the record gives the state the second one starts from.
    """
    ad, bd, cd, dd, _ = signal.cont2discrete(abcd, dt, method="foh")
    lam, vec = np.linalg.eig(ad)
    b_modal = np.linalg.solve(vec, bd[:, 0])
    c_modal = cd[0] @ vec
    y = np.full(x.size, float(dd[0, 0])) * x
    for lam_i, b_i, c_i in zip(lam, b_modal, c_modal):
        _, zf = signal.lfilter([0.0, b_i], [1.0, -lam_i], x, zi=[0.0])  # a first pass of the record ...
        w, _ = signal.lfilter([0.0, b_i], [1.0, -lam_i], x, zi=zf)  # ... then the record from there
        y = y + (c_i * w).real
    return y


def simulate_linear(
    d: Drive,
    *,
    output="motor-velocity",
    fs_hz=1000.0,
    duration_s=60.0,
    f_max_hz=120.0,
    rms_a=1.0,
    noise_rel=0.02,
    seed=0,
):
    """(command, output) sampled at fs: lsim on the 8× grid from the periodic steady state, output noise added."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    fine = band_noise(rng, n * OVERSAMPLE, fs_hz * OVERSAMPLE, f_max_hz, rms_a)
    shift = int(round(d.delay_s * fs_hz * OVERSAMPLE))
    plant_in = np.roll(fine, shift)  # the delay, a whole number of fine samples
    y = periodic_response(linear_system(d, output), plant_in, 1.0 / (fs_hz * OVERSAMPLE))[::OVERSAMPLE]
    y = y + rng.normal(0.0, noise_rel * y.std(), y.size)
    return fine[::OVERSAMPLE], y


def rk4(d: Drive, cmd: np.ndarray, h: float, state=(0.0, 0.0, 0.0)):
    """Fixed-step RK4 of the equations above (the diagnosis campaign's integrator, ``rk4_drive``).

    *cmd* is the current at every half step (2n + 1 values). Returns (ωm, load acceleration) at
    each step start and the final state.
    """
    from tests.bench.campaign_diagnose import rk4_drive

    kind = "backlash" if d.gap > 0 else "stiffening-spring"
    # the friction's slope Tc/(v_s Jm) times h must stay inside RK4's stability region (|hλ| < 2.78): 2 h Tc/Jm
    v_s = d.v_s if d.v_s is not None else max(2 * h * d.Tc / d.Jm, 1e-12)
    prm = dict(
        Jm=d.Jm, Jl=d.Jl, Bm=d.Bm, Bl=d.Bl, c=d.c, Kt=d.Kt, k=d.k, kind=kind, k3=d.k3, gap=d.gap, Tc=d.Tc, vs=v_s
    )
    return rk4_drive(prm, list(cmd), h=h, n_steps=(len(cmd) - 1) // 2, state=state)


def multisine(rng, n: int, fs_hz: float, f_max_hz: float, rms: float, odd_odd: bool = False) -> np.ndarray:
    """A random-phase multisine: every line 0 < f ≤ f_max of an n-sample period at equal amplitude.

    With *odd_odd* only the lines k = 1, 5, 9, … (k mod 4 = 1): the odd lines 3, 7, … and the even
    lines are left free, where only noise and nonlinear distortion show.
    """
    spec = np.zeros(n // 2 + 1, complex)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    band = (f > 0) & (f <= f_max_hz)
    if odd_odd:
        band &= np.arange(f.size) % 4 == 1
    spec[band] = np.exp(2j * np.pi * rng.uniform(size=band.sum()))
    x = np.fft.irfft(spec, n)
    return x * (rms / x.std())


def simulate_nonlinear(
    d: Drive,
    *,
    output="motor-velocity",
    fs_hz=500.0,
    duration_s=30.0,
    f_max_hz=50.0,
    rms_a=1.0,
    noise_rel=0.02,
    seed=0,
    substeps=8,
    period_samples=None,
    odd_odd=False,
):
    """(command, output) of the nonlinear drive: RK4 at ``substeps`` steps a sample, from the periodic past.

    The command is band-limited noise periodic over the record or, with ``period_samples``, a
    random-phase multisine of that period repeated over the record; it is known at every half step
    (the continuous command, not a hold). One pass of the record settles the drive, the second is kept.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    m = 2 * substeps
    if period_samples is None:
        fine = band_noise(rng, n * m, fs_hz * m, f_max_hz, rms_a)
    else:
        n = n // period_samples * period_samples
        fine = np.tile(
            multisine(rng, period_samples * m, fs_hz * m, f_max_hz, rms_a, odd_odd=odd_odd), n // period_samples
        )
    cmd = np.concatenate([fine, fine, fine[:1]]).tolist()  # two passes, the second one recorded
    wm, al, _ = rk4(d, cmd, 1.0 / (fs_hz * substeps))
    y = (wm if output == "motor-velocity" else al)[n * substeps :: substeps]
    y = y + rng.normal(0.0, noise_rel * y.std(), y.size)
    return fine[::m], y


def periodic_frf_of(u, y, *, fs_hz, period_samples, f_lo_hz, f_hi_hz, output="motor-velocity", metadata=None):
    """Per-period DFT average at the excited lines f_lo..f_hi, std from the spread between the periods."""
    from drivefreq import FRF

    p = u.size // period_samples
    f = np.fft.rfftfreq(period_samples, 1 / fs_hz)
    keep = (f >= f_lo_hz) & (f <= f_hi_hz)
    uu = np.fft.rfft(u[: p * period_samples].reshape(p, period_samples), axis=1)[:, keep]
    yy = np.fft.rfft(y[: p * period_samples].reshape(p, period_samples), axis=1)[:, keep]
    hp = yy / uu
    h = hp.mean(axis=0)
    std = np.sqrt(np.sum(np.abs(hp - h) ** 2, axis=0) / (p - 1) / p)
    return FRF(f_hz=f[keep], h=h, std=std, input="current", output=output, metadata=dict(metadata or {}))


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
    return FRF(
        f_hz=f, h=h, coherence=coh, n_averages=n_avg, input="current", output=output, metadata=dict(metadata or {})
    )


@dataclass
class FourDof:
    """The four-DOF drive + forearm (paper Fig. 4), base-axis numbers; ``q = (θm, θb, x, θ)``.

    From ``T = ½Jm θ̇m² + ½J_b θ̇b² + ½M(ẋ + c θ̇)² + ½M r² θ̇²``,
    ``V = ½k(θm − Nθb)² + ½k_x x² + ½k_z(θ − θb)²`` and the dissipation
    ``½c_s(θ̇m − Nθ̇b)² + ½c_x ẋ² + ½c_z(θ̇ − θ̇b)² + ½Bm θ̇m²`` (reference.md §3–4),
    the current acting on θm through Kt.
    """

    Jm: float = 0.985e-3
    J_base: float = 7.421344  # kg·m², base side (the load inertia 1e-3 at the motor, less the forearm's)
    M: float = 6.0
    r: float = 0.424
    c_cm: float = 0.5
    k: float = 1.998
    c_s: float = 0.009
    Bm: float = 0.0369
    N: float = 100.0
    k_x: float = 49344.768
    c_x: float = 54.960576
    k_z: float = 46464.0
    c_z: float = 55.968
    Kt: float = 0.985

    def matrices(self):
        """Mass, damping, the spring strains ``e = S q`` and their stiffnesses (``V = ½ eᵀ diag(k) e``)."""
        mass = np.diag([self.Jm, self.J_base, 0.0, 0.0])
        mass[2:, 2:] = [[self.M, self.M * self.c_cm], [self.M * self.c_cm, self.M * (self.c_cm**2 + self.r**2)]]
        strain = np.array([[1.0, -self.N, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 1.0]])
        damp = strain.T @ np.diag([self.c_s, self.c_x, self.c_z]) @ strain
        damp[0, 0] += self.Bm
        return mass, damp, strain, np.diag([self.k, self.k_x, self.k_z])

    def state_space(self):
        """(A, B, C, D): states (q̇, e) — the rigid-body angle, which no output sees, left out — current in,
        motor velocity out: ``M q̈ = −C q̇ − Sᵀ K e + Kt i``, ``ė = S q̇``."""
        mass, damp, strain, stiff = self.matrices()
        inv = np.linalg.inv(mass)
        a = np.block([[-inv @ damp, -inv @ strain.T @ stiff], [strain, np.zeros((3, 3))]])
        b = np.r_[inv @ np.array([self.Kt, 0.0, 0.0, 0.0]), np.zeros(3)][:, None]
        c = np.zeros((1, 7))
        c[0, 0] = 1.0
        return a, b, c, np.zeros((1, 1))

    def modes_hz(self) -> dict[str, float]:
        """``|p|/2π`` of the oscillatory poles above the torsional one: sway, then yaw (their order here)."""
        poles = np.linalg.eigvals(self.state_space()[0])
        f = sorted({round(abs(p) / (2 * math.pi), 9) for p in poles if p.imag > 1e-6})
        return {"sway": f[1], "yaw": f[2]}


def simulate_four_dof(m: FourDof, *, fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.02, seed=0):
    """(command, motor velocity) of the four-DOF model, as :func:`simulate_linear` does for the drive."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    fine = band_noise(rng, n * OVERSAMPLE, fs_hz * OVERSAMPLE, f_max_hz, 1.0)
    y = periodic_response(m.state_space(), fine, 1.0 / (fs_hz * OVERSAMPLE))[::OVERSAMPLE]
    return fine[::OVERSAMPLE], y + rng.normal(0.0, noise_rel * y.std(), y.size)
