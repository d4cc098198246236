"""A structural mode's own anti-resonance damping, and the two readings of a file that states no estimator.

Data from ``outside_sim.py`` (continuous equations, scipy's discretization,
its own Welch H1 and per-period estimates), nothing of drivefreq's rig.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivefreq import EstimatorStencil, ParameterError, read_frf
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
from tests.helpers import TEST_DATA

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


def test_a_lag_seen_at_the_load_is_found():
    # load acceleration per current with Kt held: the fit cannot separate every inertia from the stiffness
    # (no standard error for them), yet the lag's bandwidth is placed
    d = Drive(**{**BASE, "lag_hz": 25.0})
    u, y = simulate_linear(
        d, output="load-acceleration", fs_hz=1000.0, duration_s=60.0, f_max_hz=120.0, noise_rel=0.02, seed=8
    )
    frf = frf_of(u, y, fs_hz=1000.0, nperseg=2048, f_lo_hz=1.0, f_hi_hz=100.0, output="load-acceleration")
    frf = frf.replace(metadata={"fs_hz": "1000", "nperseg": "2048", "window": "hann", "estimator": "H1"})
    c = compare([frf], "two-inertia", fixed={"torque_constant": KT})
    assert c.fit.structure == "two-inertia+current-loop-lag", (c.fit.structure, c.ladder.not_identifiable)
    fc = c.fit.parameters["current-loop-lag.fc_hz"].value
    assert fc == pytest.approx(25.0, rel=0.05)


def test_a_lag_whose_bandwidth_shares_the_structures_open_direction_is_still_found():
    # tests/data/lag-load-side/lag.csv: case c0173 of tests/bench/campaign_diagnose.py (its own simulator of the
    # continuous equations; a periodic estimate of load acceleration through a 4th-order low-pass; hidden: a
    # current-loop lag at 34.79 Hz, torsional 19.8 Hz, ζ 0.011, Kt 0.1227). The bandwidth shares the
    # undetermined inertia/stiffness direction, so it has no standard error; before the rule of
    # identifiable._base_undetermined the lag was "not identifiable" and nothing was suggested (χ² 2e5)
    c = compare(
        [read_frf(TEST_DATA / "lag-load-side" / "lag.csv")],
        "two-inertia",
        fixed={"torque_constant": 0.12271832185847895},
    )
    assert c.fit.structure == "two-inertia+current-loop-lag" and c.fit.statistics.within_noise
    assert c.fit.parameters["current-loop-lag.fc_hz"].value == pytest.approx(34.79, rel=0.01)


def test_on_a_load_side_output_the_weaker_mode_reading_is_kept_and_the_motor_side_named():
    # tests/data/mode-load-side: case c0035 of tests/bench/campaign_diagnose.py (its own simulator and writer):
    # load acceleration, a structural mode at 19.14 Hz (strength 0.063) in the current path of a drive whose
    # torsional resonance is at 59.8 Hz. The drive at 19.1 Hz with a mode of strength 9.3 (anti-resonance at the
    # structure's, resonance at the drive's) has the same poles and zeros; before, the ladder's reread took
    # that reading (the drive at the lowest pair, as on the motor side) and reported the mode at 59.6 Hz
    c = compare(
        [read_frf(p) for p in sorted((TEST_DATA / "mode-load-side").glob("*.csv"))],
        "two-inertia",
        fixed={"torque_constant": 1.2091742830288092},
    )
    assert c.fit.structure == "two-inertia+structural-mode" and c.fit.statistics.within_noise
    assert c.fit.parameters["structural-mode.f_hz"].value == pytest.approx(19.14, rel=0.02)
    assert any("motor-side" in a.next_test for a in c.ladder.ambiguities)


def test_on_a_load_side_output_a_mode_fitted_above_the_drive_is_reread_too():
    # tests/data/mode-above-load-side: case c0012 of the campaign (its own simulator and writer): load angle
    # through two leaky integrators, two levels; a structural mode at 41.05 Hz (strength 0.271) in the current
    # path of a drive whose torsional resonance is at 120.0 Hz. The ladder ended with the drive at 41 Hz and a
    # mode of strength 9.1 at 119.9 Hz; the reread exchanged only modes below the drive's resonance, so the
    # weaker-mode reading was never tried and the mode was reported at 119.9 ± 0.35 Hz (224 σ from the truth)
    c = compare(
        [read_frf(p) for p in sorted((TEST_DATA / "mode-above-load-side").glob("*.csv"))],
        "two-inertia",
        fixed={"torque_constant": 1.8392312850139356},
    )
    assert c.fit.structure == "two-inertia+structural-mode" and c.fit.statistics.within_noise
    f = c.fit.parameters["structural-mode.f_hz"]
    assert f.value == pytest.approx(41.05, rel=0.05)
    assert any("motor-side" in a.next_test for a in c.ladder.ambiguities)
    # both readings fit: the mode's frequency holds only within its reading, and the note gives the other's;
    # the notch's damping, which both readings place alike, keeps its standard error
    assert f.std is None and "the other gives 119.9" in f.note
    assert c.fit.parameters["structural-mode.zeta_anti"].std is not None


def test_where_two_readings_fit_the_parameters_they_place_apart_have_no_standard_error():
    # tests/data/two-readings-motor-side: case c0295 of the campaign: motor velocity, a periodic estimate
    # without uncertainty columns (noise estimated from the FRF); a drive at 116.0 Hz (ζ 0.148) with a
    # structural mode at 88.2 Hz (strength 0.062). Both readings of the two pairs fit within the threshold and
    # the lower is taken as the drive's: the truth is the other reading. Its parameters were reported with
    # standard errors of that reading alone (inertia_motor 0.001858 ± 1.1e-6 against the truth's 0.000895:
    # 857 σ). Each now has none, and its note gives the other reading's value, which is the truth's
    c = compare(
        [read_frf(TEST_DATA / "two-readings-motor-side" / "c0295_L1.csv")],
        "two-inertia",
        fixed={"torque_constant": 0.27591634923100966},
    )
    assert c.fit.structure == "two-inertia+structural-mode"
    assert any("load-side" in a.next_test for a in c.ladder.ambiguities)
    truth = {"inertia_motor": 0.000895, "inertia_load": 0.001088, "stiffness": 261.0, "structural-mode.f_hz": 88.25}
    for name, want in truth.items():
        q = c.fit.parameters[name]
        assert q.std is None, name
        other = float(q.note.rsplit(" ", 1)[-1])
        assert other == pytest.approx(want, rel=0.05), (name, q.note)
