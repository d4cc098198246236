"""The real two-mass bench (KU Leuven), from the small FRF file in tests/data (always runs).

The file is the periodic-estimator FRF of ``MultisineTypeA.mat`` (provenance
in tests/data/README.md). One more checks, on the recording shipped in
examples/data, that the estimator still reproduces the file.
"""

import numpy as np

from drivefreq.analysis import diagnose
from drivefreq.measure import frf_from_recording, read_frf, read_recording
from tests.helpers import KULEUVEN_MAT, TEST_DATA

DATA = TEST_DATA / "twomass_motor_angle.csv"
MAT = KULEUVEN_MAT


def test_reference_frf_reads_with_its_provenance():
    frf = read_frf(DATA)
    assert (frf.input, frf.output, len(frf)) == ("current", "motor-angle", 240)
    np.testing.assert_array_equal(frf.f_hz, np.arange(11.0, 251.0))
    assert "a15dadc2e756" in frf.metadata["source"]
    # the file states its estimator (a per-period average: exact lines), so a comparison does not have to
    # guess between an exact and a Hann-windowed reading; before, it was written without the chain's keys
    assert (frf.chain.estimator, frf.chain.window, frf.chain.fs_hz) == ("periodic", "boxcar", 2500.0)
    # the data's README: a lightly damped anti-resonance in the low 50s and a resonance in the high 70s;
    # on the velocity (jω·angle) the dip and the peak are local extremes of |h|
    vel = np.abs(frf.to_output("motor-velocity").h)
    band = (frf.f_hz > 40) & (frf.f_hz < 100)
    f, m = frf.f_hz[band], vel[band]
    assert 50 <= f[np.argmin(m)] <= 57 and 73 <= f[np.argmax(m)] <= 80


def test_the_bench_misses_a_delay_of_about_one_and_a_half_samples():
    d = diagnose(read_frf(DATA), "two-inertia")
    base = d.fit
    assert not d.within_noise and base.statistics.chi2_per_line > 100
    assert 50 < base.base.antiresonance().f_hz < 57 and 73 < base.base.mode("torsional").f_hz < 80
    top = d.suggestions[0]
    assert top.effect == "time-delay"
    # 2.5 kHz digital current loop: a delay of one to a few samples (0.4 ms each)
    assert 0.2e-3 < top.parameters["delay_s"] < 1.5e-3
    assert top.chi2_after < base.statistics.chi2_per_line / 10


def test_the_estimator_still_reproduces_the_reference_file():
    ref = read_frf(DATA)
    got = frf_from_recording(
        read_recording(MAT),
        input="iq_refx",
        output="theta_mx",
        output_quantity="motor-angle",
        period_samples=2500,
        drop_periods=1,
    ).frf
    np.testing.assert_array_equal(got.f_hz, ref.f_hz)
    # the file holds repr-exact values of the same computation: equal to roundoff of a different BLAS path
    np.testing.assert_allclose(got.h, ref.h, rtol=1e-12)
    np.testing.assert_allclose(got.std, ref.std, rtol=1e-9)
