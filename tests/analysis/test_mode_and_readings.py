"""A structural mode's own anti-resonance damping, and the two readings of a file that states no estimator.

Data from ``outside_sim.py`` (continuous equations, scipy's discretization,
its own Welch H1 and per-period estimates), nothing of drivefreq's rig.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivefreq import EstimatorStencil, ParameterError
from drivefreq.analysis import fit
from drivefreq.jobs import compare
from drivefreq.jobs.comparison import windowed_reading
from drivefreq.models.effects import StructuralMode
from tests.analysis.outside_sim import (
    BASE,
    Drive,
    frf_of,
    linear_system,
    multisine,
    periodic_frf_of,
    periodic_response,
    simulate_linear,
)

KT = BASE["Kt"]
#: the base axis (torsional 10.1 Hz) with a mode above it whose notch is less damped than its peak
MODE = (22.0, 0.05, 0.15, 0.02)


def _welch(nperseg=2048, seed=3, noise=0.02):
    d = Drive(**{**BASE, "modes": [MODE]})
    u, y = simulate_linear(d, fs_hz=1000.0, duration_s=120.0, f_max_hz=120.0, noise_rel=noise, seed=seed)
    return frf_of(u, y, fs_hz=1000.0, nperseg=nperseg, f_lo_hz=0.5, f_hi_hz=100.0)


def test_the_factor_is_the_pair_with_its_two_dampings():
    m = StructuralMode(f_hz=22.0, zeta=0.05, strength=0.15, zeta_anti=0.02)
    f = np.array([5.0, 20.0, 22.0, 40.0])
    s = 2j * math.pi * f
    wr, wa = 2 * math.pi * 22.0, 2 * math.pi * 22.0 / math.sqrt(1.15)
    closed = ((s / wa) ** 2 + 2 * 0.02 * s / wa + 1) / ((s / wr) ** 2 + 2 * 0.05 * s / wr + 1)
    np.testing.assert_allclose(m.factor(f), closed, rtol=1e-12)
    assert StructuralMode(f_hz=22.0, zeta=0.03).zeta_anti == 0.03  # default: the resonance's damping
    with pytest.raises(ParameterError, match=r"zeta_anti"):
        StructuralMode(f_hz=22.0, zeta_anti=1.5)


def test_a_notch_less_damped_than_its_peak_is_fitted_with_both_dampings():
    # a file that states the estimator: the window's smoothing is modelled, the two dampings come back
    frf = _welch()
    frf = frf.replace(metadata={"fs_hz": "1000", "nperseg": "2048", "window": "hann", "estimator": "H1"})
    one = fit(
        frf,
        "two-inertia",
        effects=["structural-mode:f_hz=22"],
        fixed={"torque_constant": KT, "structural-mode.zeta_anti": 0.05},
    )
    two = fit(frf, "two-inertia", effects=["structural-mode:f_hz=22"], fixed={"torque_constant": KT})
    # one shared damping cannot shape both the notch and the peak: far outside the noise; two can
    assert one.statistics.chi2_per_line > 3 and two.statistics.within_noise
    p = two.parameters
    for name, truth in (("f_hz", 22.0), ("zeta", 0.05), ("zeta_anti", 0.02)):
        est = p[f"structural-mode.{name}"]
        assert abs(est.value - truth) < 4 * est.std, (name, est)  # calibrated: within 4 standard errors


def test_a_welch_file_without_its_estimator_is_read_as_windowed():
    frf = _welch(nperseg=1024, seed=4, noise=0.01)
    assert frf.chain is None or frf.chain.estimator is None  # the file says nothing of it
    stencils = windowed_reading([frf])
    assert stencils == [EstimatorStencil.hann_h1(1000.0 / 1024)]
    c = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    (note,) = [n for n in c.notes if "do not state their estimator" in n]
    assert "the windowed reading is used" in note
    assert c.fit.structure == "two-inertia+structural-mode" and c.fit.statistics.within_noise


def test_an_exact_file_without_its_estimator_keeps_its_lines():
    # per-period DFTs of a periodic test: no leakage, no smoothing; the exact reading must win
    d = Drive(**{**BASE, "modes": [MODE]})
    fs, period = 1000.0, 1000  # 30 periods of a 1 s multisine, every line 1–100 Hz
    rng = np.random.default_rng(7)
    x = np.tile(multisine(rng, period * 8, fs * 8, 100.0, 1.0), 30)
    out = periodic_response(linear_system(d, "motor-velocity"), x, 1.0 / (fs * 8))[::8]
    out = out + rng.normal(0.0, 0.005 * out.std(), out.size)
    frf = periodic_frf_of(x[::8], out, fs_hz=fs, period_samples=period, f_lo_hz=1.0, f_hi_hz=100.0)
    assert windowed_reading([frf]) is not None  # DFT lines: both readings are tried
    c = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    (note,) = [n for n in c.notes if "do not state their estimator" in n]
    assert "the exact reading is used" in note
    f = c.fit.parameters["structural-mode.f_hz"]
    assert abs(f.value - 22.0) < 4 * f.std


def test_files_that_state_their_estimator_are_read_once():
    frf = _welch().replace(metadata={"fs_hz": "1000", "nperseg": "2048", "window": "hann", "estimator": "H1"})
    assert windowed_reading([frf]) is None
