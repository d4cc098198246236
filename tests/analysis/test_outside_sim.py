"""The outside simulator of the issue-13 tests (outside_sim.py) against closed forms and solve_ivp.

If the simulator were wrong, the diagnosis tests built on it would grade the
diagnosis against a wrong truth; these checks pin it to the continuous
equations independently of drivefreq.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from tests.analysis.outside_sim import BASE, Drive, frf_of, rk4, simulate_linear, simulate_nonlinear


def closed_form(d: Drive, f_hz: np.ndarray) -> np.ndarray:
    """Current → motor velocity of eq. 2 (motor side) times the modes' factors, written out once more."""
    s = 2j * np.pi * f_hz
    den = (
        d.Jm * d.Jl * s**3
        + (d.Jm * (d.Bl + d.c) + d.Jl * (d.Bm + d.c)) * s**2
        + (d.k * (d.Jm + d.Jl) + d.Bm * d.Bl + d.c * (d.Bm + d.Bl)) * s
        + d.k * (d.Bm + d.Bl)
    )
    h = d.Kt * (d.Jl * s**2 + (d.Bl + d.c) * s + d.k) / den
    for f, z, st in d.modes:
        wr = 2 * math.pi * f
        wa = wr / math.sqrt(1 + st)
        h = h * ((s / wa) ** 2 + 2 * z * s / wa + 1) / ((s / wr) ** 2 + 2 * z * s / wr + 1)
    return h * np.exp(-s * d.delay_s)


def _mean_z2(frf, truth):
    z = (frf.h - truth) / frf.uncertainty()
    return float(np.mean(np.abs(z) ** 2)), float(np.max(np.abs(z)))


def test_the_linear_simulator_reproduces_the_closed_form_within_its_noise():
    d = Drive(**BASE, modes=[(14.6, 0.05, 0.3)], delay_s=1e-3)
    u, y = simulate_linear(d, fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.05, seed=3)
    # 4096-sample segments: the Hann window's smoothing of the lightest pair stays well inside the noise
    frf = frf_of(u, y, fs_hz=1000.0, nperseg=4096, f_lo_hz=0.5, f_hi_hz=100.0)
    m2, worst = _mean_z2(frf, closed_form(d, frf.f_hz))
    # E|z|² = 1 for a right simulator; over ~400 lines its spread is ±0.1, the coherence-based σ ±10 %
    assert 0.75 < m2 < 1.3 and worst < 5.0


def test_rk4_without_its_nonlinearity_is_the_linear_drive():
    d = Drive(**BASE)
    u, y = simulate_nonlinear(d, fs_hz=500.0, duration_s=30.0, f_max_hz=50.0, noise_rel=0.05, seed=4)
    frf = frf_of(u, y, fs_hz=500.0, nperseg=2048, f_lo_hz=0.5, f_hi_hz=45.0)
    m2, worst = _mean_z2(frf, closed_form(d, frf.f_hz))
    assert 0.7 < m2 < 1.35 and worst < 5.0  # about 180 lines: as above, a little wider


@pytest.mark.parametrize("over", [dict(Tc=0.05), dict(k3=200.0), dict(gap=0.01)], ids=["friction", "spring", "gap"])
def test_rk4_agrees_with_solve_ivp_on_the_nonlinear_equations(over):
    d = Drive(**BASE, **over, v_s=0.02)
    h = 2.5e-4
    t = np.arange(4001) * (h / 2)  # half steps of 1 s
    cmd = 0.8 * np.sin(2 * np.pi * 3.0 * t) + 0.4 * np.sin(2 * np.pi * 17.0 * t)
    wm, _, _ = rk4(d, cmd.tolist(), h)

    def spring(x):
        if d.gap:
            return d.k * np.sign(x) * max(abs(x) - d.gap, 0.0)
        return d.k * x + d.k3 * x**3

    def rhs(time, s):
        w1, w2, x = s
        i = 0.8 * np.sin(2 * np.pi * 3.0 * time) + 0.4 * np.sin(2 * np.pi * 17.0 * time)
        ts = spring(x) + d.c * (w1 - w2)
        return [(d.Kt * i - d.Bm * w1 - ts - d.Tc * math.tanh(w1 / d.v_s)) / d.Jm, (ts - d.Bl * w2) / d.Jl, w1 - w2]

    ref = integrate.solve_ivp(
        rhs, (0.0, 1.0), [0.0, 0.0, 0.0], t_eval=t[::2][:-1], rtol=1e-9, atol=1e-12, max_step=1e-3
    )
    # RK4's global error at ωh ≤ 0.02 is ~(ωh)⁴, far below 1e-4 of the motion; the friction's tanh has the
    # slope Tc/(v_s Jm), h·λ ≈ 0.6 through each reversal, where RK4 errs by ~(hλ)⁵/120 a step: 1e-3
    assert np.max(np.abs(wm - ref.y[0])) < 1e-3 * np.max(np.abs(ref.y[0]))
