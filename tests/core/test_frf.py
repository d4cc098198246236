"""The FRF data object: validation, conversions, uncertainty, python-control."""

import numpy as np
import pytest

from drivefreq import AXES, FRF, ParameterError


def frf(**over):
    kw = dict(f_hz=[1.0, 2.0, 4.0], h=[1 + 1j, 2 - 1j, 0.5j], input="current", output="motor-velocity")
    kw.update(over)
    return FRF(**kw)


def test_arrays_are_read_only_copies():
    f = np.array([1.0, 2.0, 4.0])
    x = frf(f_hz=f)
    f[0] = 99.0
    assert x.f_hz[0] == 1.0
    with pytest.raises(ValueError):
        x.h[0] = 0
    with pytest.raises(TypeError):
        x.metadata["source"] = "x"  # type: ignore[index]


def test_output_conversions_multiply_by_powers_of_j_omega():
    x = frf(std=[0.1, 0.2, 0.3])
    s = 2j * np.pi * x.f_hz
    ang = x.to_output("motor-angle")
    np.testing.assert_allclose(ang.h, x.h / s, rtol=1e-15)
    np.testing.assert_allclose(ang.std, x.std / np.abs(s), rtol=1e-15)
    acc = x.to_output("motor-acceleration")
    np.testing.assert_allclose(acc.h, x.h * s, rtol=1e-15)
    np.testing.assert_allclose(acc.to_output("motor-velocity").h, x.h, rtol=1e-14)
    assert ang.unit == "rad/A" and acc.unit == "rad/s²/A"


def test_uncertainty_from_coherence_and_averages_follows_bendat_piersol():
    coh = np.array([0.99, 0.9, 0.5])
    x = frf(coherence=coh, n_averages=50)
    eps = np.sqrt(1 - coh) / (np.sqrt(coh) * np.sqrt(2 * 50))  # B&P eq. 9.73, magnitude and phase
    np.testing.assert_allclose(x.uncertainty(), np.abs(x.h) * np.sqrt(2) * eps, rtol=1e-12)
    assert frf().uncertainty() is None
    assert frf(coherence=coh).uncertainty() is None
    np.testing.assert_allclose(frf(std=[1.0, 2.0, 3.0], coherence=coh, n_averages=5).uncertainty(), [1, 2, 3])
    assert np.isinf(frf(coherence=[0.0, 0.5, 1.0], n_averages=4).uncertainty()[0])


def test_between_selects_lines_and_keeps_columns():
    x = frf(coherence=[0.9, 0.8, 0.7], std=[1.0, 2.0, 3.0])
    y = x.between(1.5, 4.0)
    np.testing.assert_array_equal(y.f_hz, [2.0, 4.0])
    np.testing.assert_array_equal(y.coherence, [0.8, 0.7])
    np.testing.assert_array_equal(y.std, [2.0, 3.0])


def test_magnitude_and_unwrapped_phase():
    f = np.linspace(1, 100, 400)
    h = np.exp(-2j * np.pi * f * 0.02)  # 20 ms delay: phase -360° * f * 0.02, unwrapped
    x = FRF(f_hz=f, h=h)
    np.testing.assert_allclose(x.mag_db, 0.0, atol=1e-12)
    np.testing.assert_allclose(x.phase_deg, -360 * f * 0.02, rtol=1e-9)


def test_to_control_and_from_lti_round_trip():
    drive = AXES["base"].model
    f = np.logspace(0, 2, 30)
    x = drive.frequency_response(f, output="motor-velocity")
    frd = x.to_control()
    np.testing.assert_allclose(frd.omega, 2 * np.pi * f)
    np.testing.assert_allclose(np.squeeze(frd.frdata), x.h, rtol=1e-12)
    y = FRF.from_lti(drive.state_space(), f, input="current", output="load-velocity", output_index=1)
    np.testing.assert_allclose(y.h, drive.frequency_response(f, output="load-velocity").h, rtol=1e-10)


def test_amplitude_pct_from_metadata_moves_into_the_chain():
    f = frf(metadata={"amplitude_pct": "20", "source": "x"})
    assert f.amplitude_pct == 20.0 and f.chain.amplitude_pct == 20.0 and dict(f.metadata) == {"source": "x"}
    assert frf().amplitude_pct is None and frf().chain is None
    from drivefreq import ParameterError

    with pytest.raises(ParameterError, match=r"amplitude_pct='lots' is not a number"):
        frf(metadata={"amplitude_pct": "lots"})
    with pytest.raises(ParameterError, match=r"amplitude_pct='-3' must be a finite number >= 0"):
        frf(metadata={"amplitude_pct": "-3"})


@pytest.mark.parametrize(
    "over,match",
    [
        (dict(f_hz=[1.0, 1.0, 2.0]), r"f_hz\[1\]=1.0 is not greater than the previous 1.0"),
        (dict(f_hz=[-1.0, 1.0, 2.0]), r"f_hz\[0\]=-1.0 must be >= 0 Hz"),
        (dict(f_hz=[1.0, np.nan, 2.0]), r"f_hz\[1\]=nan must be finite"),
        (dict(h=[1.0, 2.0]), r"h has shape \(2,\) but f_hz has shape \(3,\)"),
        (dict(h=[[1.0, 2.0, 3.0]]), r"h must be 1-dimensional"),
        (dict(coherence=[0.5, 1.2, 0.1]), r"coherence\[1\]=1.2 must lie in \[0, 1\]"),
        (dict(coherence=[0.5]), r"coherence has shape"),
        (dict(std=[1.0, -1.0, 0.0]), r"std\[1\]=-1.0 must be >= 0"),
        (dict(std=[1.0]), r"std has shape"),
        (dict(n_averages=0), r"n_averages=0 must be an integer >= 1"),
        (dict(input="voltage"), r"input='voltage' is not a known input quantity"),
        (dict(output="speed"), r"output='speed' is not a known output quantity"),
        (dict(metadata=[("a", "b")]), r"metadata must be a mapping"),
        (dict(metadata={"": "b"}), r"metadata key '' must be a non-empty string"),
        (dict(f_hz=[]), r"f_hz must not be empty"),
    ],
)
def test_invalid_frf_is_rejected(over, match):
    with pytest.raises(ParameterError, match=match):
        frf(**over)


def test_conversion_errors():
    with pytest.raises(ParameterError, match=r"only angle, velocity and acceleration of the same location"):
        frf().to_output("load-angle")
    with pytest.raises(ParameterError, match=r"has a line at 0 Hz"):
        frf(f_hz=[0.0, 1.0, 2.0]).to_output("motor-angle")
    with pytest.raises(ParameterError, match=r"no line of this FRF"):
        frf().between(10, 20)
    with pytest.raises(ParameterError, match=r"f_hi_hz=1.0 must be >= f_lo_hz=2.0"):
        frf().between(2, 1)


def test_frf_pickles_to_an_equal_frozen_copy():
    import pickle

    x = frf(coherence=[0.9, 0.8, 0.7], std=[1.0, 2.0, 3.0], n_averages=4, metadata={"source": "rig"})
    y = pickle.loads(pickle.dumps(x))
    for name in ("f_hz", "h", "coherence", "std"):
        np.testing.assert_array_equal(getattr(y, name), getattr(x, name))
        assert not getattr(y, name).flags.writeable
    assert y.n_averages == 4 and dict(y.metadata) == {"source": "rig"}
    with pytest.raises(TypeError):
        y.metadata["source"] = "x"  # type: ignore[index]
