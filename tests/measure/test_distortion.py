"""The nonlinear distortion of a periodic FRF from its free lines, on records of an outside simulator.

The records come from ``tests/analysis/outside_sim.py`` (RK4 of the continuous drive equations with a
stiffening spring, an odd-odd random-phase multisine written there); drivefreq's part is only the
estimate (:func:`drivefreq.measure.periodic_frf`) and the comparison.
"""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import ParameterError
from drivefreq.analysis import fit
from drivefreq.measure import distortion_std, periodic_frf
from tests.analysis.outside_sim import BASE, Drive, simulate_nonlinear

FS, PERIOD = 500.0, 500  # 1 Hz lines


def _estimate(k3: float, odd_odd: bool = True, seed: int = 2):
    d = Drive(**{**BASE, "k3": k3})
    u, y = simulate_nonlinear(
        d,
        fs_hz=FS,
        duration_s=24.0,
        f_max_hz=60.0,
        rms_a=0.5,
        noise_rel=0.01,
        seed=seed,
        period_samples=PERIOD,
        odd_odd=odd_odd,
    )
    return periodic_frf(u, y, fs_hz=FS, period_samples=PERIOD, drop_periods=2)


def test_a_stiffening_spring_shows_as_distortion_and_a_linear_drive_does_not():
    lin, nl = _estimate(0.0).frf, _estimate(6.0).frf
    ratio = {
        name: float(np.mean(f.std_distortion**2) / np.mean(f.std**2)) for name, f in (("linear", lin), ("spring", nl))
    }
    # linear: only noise at the free lines; the estimate's mean is then about 0 ± a fraction of the noise
    assert ratio["linear"] < 0.5, ratio
    # the spring's odd distortion is far above the noise of 22 averaged periods
    assert ratio["spring"] > 10, ratio
    assert "measured at the free lines" in nl.metadata["nonlinear_distortion"]


def test_the_distortion_explains_the_best_linear_approximations_misfit():
    frf = _estimate(6.0).frf
    st = fit(frf, "two-inertia", fixed={"torque_constant": BASE["Kt"]}).statistics
    # a linear model cannot follow the distortion against the noise alone (χ² per line ≈ 500 here); against
    # noise and distortion nearly all of that misfit is explained (measured 3.7: the fast method's estimate
    # from one realization and the neighbouring free odd lines is rougher than several realizations' spread)
    assert st.chi2_per_line > 100 and not st.within_noise
    assert st.chi2_per_line_distortion < 0.02 * st.chi2_per_line


def test_a_full_multisine_cannot_tell_and_says_so():
    est = _estimate(6.0, odd_odd=False)
    assert est.frf.std_distortion is None
    assert est.frf.metadata["nonlinear_distortion"].startswith("not measurable from these data")


def test_the_estimate_follows_its_closed_form():
    lines = np.array([1, 5, 9])
    free = np.array([2, 3, 4, 6, 7, 8])
    level = np.array([9.0, 2.0, 9.0, 9.0, 3.0, 9.0])  # the even lines are ignored for odd excited lines
    noise = np.array([0.0, 1.0, 0.0, 0.0, 1.0, 0.0])
    u = np.array([2.0, 2.0, 1.0])
    sd = distortion_std(lines, u, free, level, noise, neighbours=1)
    # nearest free odd line: 3 for lines 1 and 5 (ties to the lower), 7 for line 9
    np.testing.assert_allclose(sd, [np.sqrt(4 - 1) / 2, np.sqrt(4 - 1) / 2, np.sqrt(9 - 1) / 1])
    sd2 = distortion_std(lines, u, free, level, noise, neighbours=2)
    np.testing.assert_allclose(sd2, np.sqrt((3 + 8) / 2) / u)
    assert distortion_std(lines, u, np.array([2, 4]), np.ones(2), np.zeros(2)) is None  # no odd free line
    with pytest.raises(ParameterError, match="neighbours"):
        distortion_std(lines, u, free, level, noise, neighbours=0)
