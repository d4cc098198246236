"""Issue 13, symptoms 3 and 4: the measurement chain in the comparison (each failed on the main before it).

3. A load-angle test of the base axis with nothing hidden: the accelerometer's two 0.2 Hz leaky integrators
   are in the test and now in the comparison (before: χ² per line 1.31 "not within noise", a phase band at
   0.49–4.9 Hz and a "structural mode at 0.369 Hz, ζ 0.95" suggested). The main job on wrist-bend, a test of its
   own linear model, showed the same (χ² per line 8.75, load-angle phase off by up to 48°).
4. A hidden mode at ζ 0.04 measured with the default 4096-sample Hann segments: the window's smoothing is now
   in the comparison (before: ζ 0.0446/0.0458/0.0453/0.0453, 2.9–3.6σ high, called "within noise").
"""

import json

import numpy as np
import pytest

import drivefreq as df
from drivefreq.analysis import fit
from drivefreq.analysis._engine import NO_STENCIL
from drivefreq.jobs import simulate_test
from drivefreq.jobs.comparison import compare_model
from drivefreq.jobs.defaults import default_measurement
from drivefreq.models import StructuralMode


def test_a_load_angle_test_with_nothing_hidden_is_within_noise(run_cli, tmp_path):
    la = tmp_path / "la.csv"
    code, _, err = run_cli("measure", "--axis", "base", "--output", "load-angle", "--out", la)
    assert code == 0, err
    frf = df.read_frf(la)
    assert frf.chain.sensor_chain == (df.LeakyIntegration(f_hz=0.2),) * 2
    code, out, err = run_cli("compare", la, "--fix", "torque_constant=0.985", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["error"]["within_noise"] and doc["suggestions"] == [] and doc["failing_bands"] == []
    # without the sensor chain the same numbers fail at low frequency (the leaky integrators' phase lead)
    bare = tmp_path / "bare.csv"
    df.write_frf(frf.replace(chain=frf.chain.replace(sensor_chain=())), bare)
    code, out, _ = run_cli("compare", bare, "--fix", "torque_constant=0.985", "--json")
    assert code == 0 and not json.loads(out)["error"]["within_noise"]


def test_the_main_jobs_test_of_wrist_bend_fits_its_own_model_within_noise():
    axis = df.get_axis("wrist-bend")
    frfs, _ = default_measurement(axis, seed=0)
    assert {f.output for f in frfs} == {"motor-velocity", "load-angle"}
    st = compare_model(frfs, axis.model).fit.statistics
    assert st.within_noise
    for ln in st.lines:
        # the load-angle phase was off by up to 48° (the leaky integrators); now within a few degrees at the
        # noisiest lowest lines and 1° RMS
        assert np.sqrt(np.mean(ln.err_deg**2)) < 1.0 and np.max(np.abs(ln.err_deg)) < 10.0


def _zeta(seed, stencil=None):
    axis = df.get_axis("base")
    test = simulate_test(
        axis,
        hidden=[StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)],
        amplitude_pct=20.0,
        duration_s=30.0,
        seed=seed,
        f_max_hz=50.0,
    )
    r = fit(test.frf.between(0.5, 50.0), "two-inertia", effects=["structural-mode:f_hz=14"], stencil=stencil)
    return r.parameters["structural-mode.zeta"]


@pytest.mark.parametrize("seed", range(4))
def test_a_hidden_modes_damping_is_recovered_within_two_standard_errors(seed):
    z = _zeta(seed)
    assert abs(z.value - 0.04) < 2 * z.std


def test_without_the_windows_smoothing_the_damping_is_biased_high():
    # the control: the same data compared line by line (NO_STENCIL) put ζ above 2σ in most seeds
    high = [(z.value - 0.04) / z.std for z in (_zeta(seed, NO_STENCIL) for seed in range(4))]
    assert sum(d > 2 for d in high) >= 3 and min(high) > 1


def test_a_zero_order_held_test_is_compared_with_the_hold_s_aliases(monkeypatch):
    # The sampled response of the drive behind a zero-order hold, from scipy's exact 'zoh' discretization of
    # the continuous state equations (tests/analysis/outside_sim.py), evaluated on the unit circle: the alias
    # sum itself, nothing of drivefreq. Lines to fs/8, 0.3 % noise: the aliases are up to 5 % there.
    from scipy import signal

    import drivefreq.analysis._engine as engine
    from drivefreq import FRF, MeasurementChain
    from tests.analysis.outside_sim import BASE, Drive, linear_system

    fs = 1000.0
    ad, bd, cd, dd, _ = signal.cont2discrete(linear_system(Drive(**BASE), "motor-velocity"), 1 / fs, method="zoh")
    f = np.arange(1.0, 125.0, 0.5)
    z = np.exp(2j * np.pi * f / fs)
    exact = np.array([(cd @ np.linalg.solve(zk * np.eye(3) - ad, bd) + dd)[0, 0] for zk in z])
    rng = np.random.default_rng(2)
    std = 0.003 * np.abs(exact)
    h = exact + std * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)) / np.sqrt(2)
    chain = MeasurementChain(fs_hz=fs, command_hold="zero-order", estimator="periodic")
    frf = FRF(f_hz=f, h=h, std=std, input="current", output="motor-velocity", chain=chain)
    r = fit([frf], "two-inertia", fixed={"torque_constant": BASE["Kt"]})
    assert r.statistics.within_noise
    for name, truth in (("inertia_motor", BASE["Jm"]), ("stiffness", BASE["k"])):
        p = r.parameters[name]
        assert abs(p.value - truth) < 3 * p.std, name
    # the fit's prediction of the test (the report's curves) carries the aliases too: within 0.3 % of the
    # exact sampled response (the fitted parameters' own error), where the hold's factor alone misses by 5 %
    assert np.max(np.abs(r.predict(frf).h / exact - 1)) < 3e-3
    monkeypatch.setattr(engine, "HOLD_ALIASES", 0)  # the hold's factor alone: the aliases miss by up to 5 %
    assert not fit([frf], "two-inertia", fixed={"torque_constant": BASE["Kt"]}).statistics.within_noise
