"""Hidden effects in rig-made measurements, and the real two-mass bench.

The simulated test rig (drivefreq.measure) drives a truth plant that has an
effect the starting model lacks, with band-limited random current and a
noisy tachometer; the FRF is the Welch H1 estimate with its coherence-based
std. The diagnosis must rank the hidden effect first, recover its
parameter (frequency within 5 %, delay within 10 %, damping within 30 %),
and after adding it χ² per line must be below 1.5 and have fallen at least
3×. A control case with nothing hidden must produce no suggestion.

Rig settings (chosen): 2 kHz sampling, 2^17 samples (65 s), 4096-sample
segments (0.49 Hz lines, 63 averages), tachometer noise 0.2 rad/s RMS,
excitation 0–60 Hz at 10 % RMS of the current limit, FRF 0.5–50 Hz; the
0.49 Hz lines resolve the lightly damped hidden mode (half-power width
1.1 Hz). The FRFs say that the rig held its command first-order, as
``drivefreq measure`` does, so the comparison includes that sinc²(f/fs).
"""

import pytest

from drivefreq import AXES
from drivefreq.analysis import diagnose
from drivefreq.analysis.nonlinear import equivalent_model, excitation_level
from drivefreq.measure import Rig, Tachometer, frf_from_recording, random_noise, read_recording, welch_frf
from drivefreq.models.effects import CurrentLoopLag, StructuralMode, TimeDelay
from drivefreq.nonlinear import CubicSpring, Friction, NonlinearDrive, equivalent_linear
from tests.helpers import KULEUVEN_MAT

FS, N, NPERSEG, TACH = 2000.0, 2**17, 4096, 0.2
BENCH = KULEUVEN_MAT


def rig_frf(plant, axis, *, hidden=(), pct=10.0, seed=0, noise=TACH):
    rig = Rig(plant=plant, sensors=(Tachometer(noise_rad_s=noise),), hidden=tuple(hidden))
    ex = random_noise(
        fs_hz=FS, n_samples=N, f_hi_hz=60.0, amplitude_pct=pct, current_limit_a=AXES[axis].current_limit_a, rng=seed
    )
    rec = rig.run(ex, rng=seed + 1)
    meta = {
        "amplitude_pct": repr(pct),
        "current_limit_a": repr(AXES[axis].current_limit_a),
        "excitation_f_lo_hz": "0",
        "excitation_f_hi_hz": "60",
        "command_hold": "first-order",
    }
    return welch_frf(
        rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, nperseg=NPERSEG, f_lo_hz=0.5, f_hi_hz=50.0, metadata=meta
    )


def kt(axis):
    return {"torque_constant": AXES[axis].model.torque_constant}


LINEAR = [
    ("base", StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1), {"f_hz": 0.05, "zeta": 0.30}),
    ("base", TimeDelay(delay_s=2e-3), {"delay_s": 0.10}),
    ("base", CurrentLoopLag(fc_hz=60.0), {"fc_hz": 0.05}),
    ("forearm", StructuralMode(f_hz=22.0, zeta=0.03, strength=0.15), {"f_hz": 0.05, "zeta": 0.30}),
    ("upper-arm", TimeDelay(delay_s=1.5e-3), {"delay_s": 0.10}),
]


@pytest.mark.parametrize("axis,hidden,tols", LINEAR, ids=[f"{a}-{h.name}" for a, h, _ in LINEAR])
def test_a_hidden_linear_effect_is_found_in_a_rig_measurement(axis, hidden, tols):
    frf = rig_frf(AXES[axis].model, axis, hidden=[hidden], seed=10)
    d = diagnose(frf, "two-inertia", fixed=kt(axis))
    top = d.suggestions[0]
    assert top.effect == hidden.name
    for name, tol in tols.items():
        assert top.parameters[name] == pytest.approx(getattr(hidden, name), rel=tol), name
    assert top.chi2_after < 1.5
    assert top.chi2_before >= 3 * top.chi2_after


@pytest.mark.parametrize("axis", ["base", "forearm"])
def test_nothing_is_suggested_for_a_rig_measurement_with_nothing_hidden(axis):
    d = diagnose(rig_frf(AXES[axis].model, axis, seed=20), "two-inertia", fixed=kt(axis))
    assert d.suggestions == () and d.within_noise
    assert 0.7 < d.fit.statistics.chi2_per_line < 1.3


def _nonlinear_base(*, coulomb_nm=0.0, viscous=None, k3=0.0):
    lin = AXES["base"].model
    return NonlinearDrive(
        inertia_motor=lin.inertia_motor,
        inertia_load=lin.inertia_load,
        torque_constant=lin.torque_constant,
        spring=CubicSpring(linear_stiffness=lin.stiffness, cubic_stiffness=k3),
        shaft_damping=lin.shaft_damping,
        friction_motor=Friction(
            viscous_damping=lin.damping_motor if viscous is None else viscous, coulomb_torque=coulomb_nm
        ),
    )


LEVELS = (5.0, 10.0, 20.0)  # % RMS of the 10 A limit (chosen: the friction's equivalent damping varies 2×)


def test_hidden_coulomb_friction_is_found_from_three_levels():
    viscous = 0.5 * AXES["base"].model.damping_motor
    plant = _nonlinear_base(coulomb_nm=0.1, viscous=viscous)
    frfs = [rig_frf(plant, "base", pct=p, seed=30 + k, noise=0.5) for k, p in enumerate(LEVELS)]
    d = diagnose(frfs, "two-inertia", fixed=kt("base"))
    assert any(b.signature.startswith("gain changes with excitation level") for b in d.bands)
    top = d.suggestions[0]
    assert top.effect == "coulomb-friction"
    assert top.parameters["torque_nm"] == pytest.approx(0.1, rel=0.30)
    assert top.fit.parameters["damping_motor"].value == pytest.approx(viscous, rel=0.30)
    assert top.chi2_after < 1.5 and top.chi2_before >= 3 * top.chi2_after


def test_hidden_stiffening_spring_is_found_from_three_levels():
    plant = _nonlinear_base(k3=2.0)
    frfs = [rig_frf(plant, "base", pct=p, seed=40 + k, noise=0.5) for k, p in enumerate(LEVELS)]
    d = diagnose(frfs, "two-inertia", fixed=kt("base"))
    moving = [b.signature for b in d.bands if b.signature.startswith("resonance moves with excitation level")]
    assert moving
    # the signature locates the moving resonance at the torsional mode (9.6 Hz), not at the band's edge
    import re

    near = [float(re.search(r"near ([0-9.]+) Hz", s).group(1)) for s in moving]
    assert all(7.0 <= f <= 14.0 for f in near), moving
    top = d.suggestions[0]
    assert top.effect == "stiffening-spring"
    assert top.parameters["cubic_stiffness"] == pytest.approx(2.0, rel=0.30)
    # the torsional frequency the fitted model gives at each level matches the truth's RIDF equivalent within 5 %
    for frf in frfs:
        lv = excitation_level(frf)
        truth = equivalent_linear(plant, lv.rms_a, band_hz=lv.band_hz).model.mode("torsional").f_hz
        model = equivalent_model(top.fit.base, tuple(top.fit.effects), lv)
        assert model.mode("torsional").f_hz == pytest.approx(truth, rel=0.05)
    assert top.chi2_after < 1.5 and top.chi2_before >= 3 * top.chi2_after


def test_a_linear_drive_at_three_levels_shows_no_nonlinearity():
    frfs = [rig_frf(AXES["base"].model, "base", pct=p, seed=50 + k) for k, p in enumerate(LEVELS)]
    d = diagnose(frfs, "two-inertia", fixed=kt("base"))
    assert d.within_noise and d.suggestions == ()


def test_the_real_two_mass_bench_misses_a_delay_and_the_error_falls():
    rec = read_recording(BENCH)
    frf = frf_from_recording(
        rec, input="iq_refx", output="theta_mx", output_quantity="angle", period_samples=2500, drop_periods=1
    ).frf
    d = diagnose(frf, "two-inertia")
    base = d.fit
    # the bare two-inertia model is far from this very precise measurement (std ≈ 0.3–2 % of |h|)
    assert base.statistics.chi2_per_line > 100 and not d.within_noise
    ar, tors = base.base.antiresonance().f_hz, base.base.mode("torsional").f_hz
    assert 50.0 < ar < 57.0 and 73.0 < tors < 80.0  # the README's "low 50s" and "high 70s"
    top = d.suggestions[0]
    assert top.effect == "time-delay"
    # a digital current loop at 2.5 kHz: a delay of one to a few samples (0.4 ms each)
    assert 0.2e-3 < top.parameters["delay_s"] < 1.5e-3
    assert top.chi2_after < base.statistics.chi2_per_line / 10
    assert top.fit.statistics.rms_deg < base.statistics.rms_deg / 3


def test_lines_outside_the_excitation_band_do_not_spoil_the_diagnosis():
    # the library path a user takes: a random test excited to 200 Hz, a Welch H1 over all lines up to
    # Nyquist (1 kHz), through frf_from_recording (which carries the rig's command hold); above the band
    # the estimate is noise — those lines must be left out, and the hidden delay found within noise
    from drivefreq.measure import Rig, Tachometer, frf_from_recording, random_noise

    axis = AXES["base"]
    exc = random_noise(
        fs_hz=2000.0, n_samples=2**17, f_hi_hz=200.0, amplitude_pct=20.0, current_limit_a=axis.current_limit_a, rng=1
    )
    rig = Rig(plant=axis.model, hidden=(TimeDelay(delay_s=0.002),), sensors=(Tachometer(noise_rad_s=0.05),))
    frf = frf_from_recording(rig.run(exc, rng=2), input="i_cmd", output="tach", nperseg=4096).frf
    assert frf.f_hz[-1] == 1000.0 and frf.chain.command_hold == "first-order"
    d = diagnose(frf, "two-inertia", fixed=kt("base"))
    assert d.fit.statistics.n_excluded > 0.7 * len(frf) * 0.8  # most lines above 200 Hz are left out
    top = d.suggestions[0]
    assert top.effect == "time-delay" and top.parameters["delay_s"] == pytest.approx(0.002, rel=0.02)
    assert top.chi2_after < 1.5
