"""FRFs without uncertainty (issue 13, symptom 6): compared on a noise estimated from the FRF itself, and said so.

On the main of before this change, `drivefreq compare x.csv` and `drivefreq bode --axis base --data x.csv` on an
`f_hz,re,im` file stopped with "no uncertainty; the comparison needs std, or coherence with n_averages" (exit 2).
"""

import json
from pathlib import Path

import numpy as np
import pytest

import drivefreq as df
from drivefreq import FRF, DataError, MeasurementChain
from drivefreq.analysis import fit
from drivefreq.measure import Rig, Tachometer, run_test, write_frf
from drivefreq.models import TimeDelay


@pytest.fixture(scope="module")
def delayed():
    """A simulated test of the base axis with a hidden 1.5 ms delay (drivefreq's own rig; the fit's data)."""
    axis = df.get_axis("base")
    rig = Rig(plant=axis.model, hidden=(TimeDelay(delay_s=0.0015),), sensors=(Tachometer(noise_rad_s=0.05),))
    return run_test(rig, current_limit_a=10.0, seed=5, duration_s=60.0, f_max_hz=100.0).frf.between(0.4, 100.0)


def _bare(frf):
    """f_hz, re, im and the measurement chain (what a file states about the test), no std, no coherence."""
    return FRF(f_hz=frf.f_hz, h=frf.h, input=frf.input, output=frf.output, chain=frf.chain)


def test_the_source_of_the_noise_is_stated_and_the_weakest_counts(delayed):
    fixed = {"torque_constant": 0.985}
    with_std = fit(delayed, "two-inertia", effects=["time-delay"], fixed=fixed).statistics
    coh = fit(delayed.replace(std=None), "two-inertia", effects=["time-delay"], fixed=fixed).statistics
    est = fit(_bare(delayed), "two-inertia", effects=["time-delay"], fixed=fixed)
    assert (with_std.noise_source, coh.noise_source, est.statistics.noise_source) == ("std", "coherence", "estimated")
    both = fit([delayed, _bare(delayed)], "two-inertia", effects=["time-delay"], fixed=fixed).statistics
    assert both.noise_source == "estimated" and [ln.noise_source for ln in both.lines] == ["std", "estimated"]
    # the delay from the estimated noise: the truth within 3 of its standard errors, and that error close to
    # the one from the estimate's own std (the noise estimate is that good)
    p = est.parameters["time-delay.delay_s"]
    ref = fit(delayed, "two-inertia", effects=["time-delay"], fixed=fixed).parameters["time-delay.delay_s"]
    assert abs(p.value - 0.0015) < 3 * p.std and 0.7 < p.std / ref.std < 1.4
    # the model is right: within noise on the estimated noise as on the estimate's own (whose B&P std is some
    # 10 % high at a coherence of 0.9999, χ² 0.79 here)
    assert est.statistics.within_noise and with_std.within_noise
    assert 0.8 < est.statistics.chi2_per_line < 1.3


def test_an_frf_too_short_for_a_noise_estimate_says_why():
    short = FRF(f_hz=np.arange(1.0, 9.0), h=np.ones(8, complex), metadata={"source": "s.csv"})
    with pytest.raises(
        DataError,
        match=r"FRF 0 \(s.csv\): no uncertainty \(neither std nor coherence with "
        r"n_averages\), and the FRF has 8 lines; estimating its noise from the FRF "
        r"itself needs at least 11",
    ):
        fit(short, "two-inertia")


def test_compare_and_bode_take_a_file_of_f_re_im_and_say_the_noise_is_estimated(delayed, run_cli, tmp_path):
    # the test's command hold stated (without it a hold's droop is missing physics: a current-loop lag), no
    # estimator, no std, no coherence: the values are f_hz, re, im
    hold = MeasurementChain(fs_hz=delayed.chain.fs_hz, command_hold=delayed.chain.command_hold)
    path = write_frf(_bare(delayed).replace(chain=hold), tmp_path / "x.csv")
    assert "f_hz,re,im" in path.read_text().splitlines()
    code, out, err = run_cli("compare", path, "--json", "--fix", "torque_constant=0.985")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["error"]["noise_source"] == "estimated"
    assert doc["model"] == "two-inertia+time-delay"  # the ladder (default) added the delay
    assert doc["parameters"]["time-delay.delay_s"]["value"] == pytest.approx(0.0015, rel=0.05)
    code, out, _ = run_cli("compare", path, "--fix", "torque_constant=0.985")
    assert code == 0 and "noise: the noise is estimated from the FRF itself" in out
    code, out, err = run_cli("bode", "--axis", "base", "--data", path, "--out", tmp_path / "r.html")
    assert code == 0, err
    html = (tmp_path / "r.html").read_text(encoding="utf-8")
    assert "estimated from the FRF itself" in html and "χ² rests on that estimate" in html


@pytest.mark.parametrize(
    ("files", "kt"),
    [
        (("c0094_L1.csv", "c0094_L2.csv"), 0.9945366613136123),  # 12.3 Hz, ζ 0.023: 1.8 lines wide, 2 levels
        (("c0282_L1.csv",), 0.10311525452579046),  # 4.03 Hz, ζ 0.077: 3.2 lines wide, one level
        (
            ("c0164_L1.csv",),
            0.669606541401452,
        ),  # 3.38 Hz, ζ 0.026: 1.45 lines wide, one level; needs the law's coefficient
    ],
)
def test_a_linear_drive_without_uncertainty_columns_is_within_noise_at_its_sharp_resonance(files, kt):
    # tests/data/none-estimated-noise: "none" cases c0094 and c0282 of tests/bench/campaign_diagnose.py (its
    # own simulator of the continuous equations and its own Welch H1 writer; load acceleration, random
    # excitation, f_hz,re,im only). Before the leakage term of the noise estimate and the F thresholds of
    # its bands, all three were false alarms: χ² per line 1.88, 2.05 and 1.51, a band flagged at the resonance
    from drivefreq import read_frf
    from drivefreq.jobs import compare

    data = [read_frf(Path(__file__).parents[1] / "data" / "none-estimated-noise" / name) for name in files]
    c = compare(data, "two-inertia", fixed={"torque_constant": kt})
    assert c.fit.statistics.noise_source == "estimated"
    assert c.fit.statistics.within_noise and c.fit.effects == ()
    one_level = [a for a in c.ladder.ambiguities if "one excitation level" in a.reason]
    assert bool(one_level) == (len(files) == 1)
