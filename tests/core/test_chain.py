"""The measurement chain (drivefreq.chain): closed forms, the header keys and their rules, the FRF's chain."""

import math

import numpy as np
import pytest

import drivefreq as df
from drivefreq import FRF, EstimatorStencil, LeakyIntegration, Lowpass, MeasurementChain, ParameterError
from drivefreq.chain import format_sensor_chain, parse_sensor_chain, window_taps

signal = pytest.importorskip("scipy.signal")

F = np.array([0.1, 0.2, 1.0, 10.0, 100.0, 400.0])
FULL = MeasurementChain(
    fs_hz=2000.0,
    command_hold="first-order",
    estimator="H1",
    window="hann",
    nperseg=4096,
    excitation_kind="random",
    excitation_band_hz=(0.0, 200.0),
    amplitude_pct=20.0,
    excitation_rms_a=2.0,
    current_limit_a=10.0,
    sensor_chain=(LeakyIntegration(f_hz=0.2), LeakyIntegration(f_hz=0.2), Lowpass(f_hz=400.0, order=4)),
)


def test_the_factor_is_the_hold_times_each_element_in_closed_form():
    s = 2j * np.pi * F
    leaky = s / (s + 2 * np.pi * 0.2)
    butter = signal.freqs(*signal.butter(4, 2 * np.pi * 400.0, analog=True), worN=2 * np.pi * F)[1]  # scipy's
    np.testing.assert_allclose(FULL.factor(F), np.sinc(F / 2000.0) ** 2 * leaky**2 * butter, rtol=1e-12)
    # a leaky integration is 45° ahead at its corner, 1/√2 in magnitude
    assert np.angle(LeakyIntegration(f_hz=0.2).factor(0.2), deg=True) == pytest.approx(45.0)
    assert abs(LeakyIntegration(f_hz=0.2).factor(0.2)) == pytest.approx(1 / math.sqrt(2))
    # the zero-order hold: the transform of a one-sample staircase step, (1 - e^{-sT})/(sT)
    zoh = MeasurementChain(fs_hz=1000.0, command_hold="zero-order")
    np.testing.assert_allclose(zoh.factor(F), (1 - np.exp(-s / 1000.0)) / (s / 1000.0), rtol=1e-12)
    assert np.all(MeasurementChain(command_hold="none").factor(F) == 1.0)
    assert np.all(MeasurementChain().factor(F) == 1.0)


def test_the_stencil_is_the_windows_taps_squared_for_a_windowed_h1_only():
    assert FULL.stencil() == EstimatorStencil.hann_h1(2000.0 / 4096)
    assert FULL.stencil(1.0) == EstimatorStencil.hann_h1(1.0)
    taps = window_taps("blackman")
    np.testing.assert_allclose(taps, [0.04, -0.25, 0.42, -0.25, 0.04])
    st = FULL.replace(window="blackman").stencil(2.0)
    assert st.offsets_hz == (-4.0, -2.0, 0.0, 2.0, 4.0)
    np.testing.assert_allclose(st.weights, taps**2 / np.sum(taps**2))
    for chain in (
        FULL.replace(window="boxcar"),
        FULL.replace(estimator="H2"),
        FULL.replace(estimator="periodic"),
        FULL.replace(nperseg=None),
        FULL.replace(fs_hz=None, command_hold=None),
        MeasurementChain(),
    ):
        assert chain.stencil() is None


def test_the_header_round_trips_and_reads_the_old_spellings():
    head = FULL.header()
    assert list(head) == [
        "fs_hz",
        "command_hold",
        "estimator",
        "window",
        "nperseg",
        "excitation.kind",
        "excitation.f_lo_hz",
        "excitation.f_hi_hz",
        "amplitude_pct",
        "excitation_rms_a",
        "current_limit_a",
        "sensor_chain",
    ]
    assert head["fs_hz"] == "2000" and head["sensor_chain"] == (
        "leaky-integration:f_hz=0.2;leaky-integration:f_hz=0.2;lowpass:f_hz=400,order=4"
    )
    chain, rest = MeasurementChain.from_header({**head, "source": "x"})
    assert chain == FULL and rest == {"source": "x"}
    old, _ = MeasurementChain.from_header(
        {
            "excitation_f_lo_hz": "1",
            "excitation_f_hi_hz": "50",
            "excitation.rms_a": "0.5",
            "excitation.current_limit_a": "3",
        }
    )
    assert (old.excitation_band_hz, old.excitation_rms_a, old.current_limit_a) == ((1.0, 50.0), 0.5, 3.0)
    assert MeasurementChain.from_header({"source": "x"}) == (None, {"source": "x"})
    assert parse_sensor_chain("none") == () and format_sensor_chain(()) == "none"


@pytest.mark.parametrize(
    "entries,match",
    [
        ({"command_hold": "zoh", "fs_hz": "1"}, r"command_hold='zoh' must be one of none, zero-order, first-order"),
        (
            {"command_hold": "first-order"},
            r"command_hold='first-order' needs fs_hz, the sample rate of the held command",
        ),
        ({"fs_hz": "0"}, r"fs_hz='0' must be a finite number > 0"),
        ({"fs_hz": "1_000"}, r"fs_hz='1_000' is not a number"),
        ({"amplitude_pct": "-1"}, r"amplitude_pct='-1' must be a finite number >= 0"),
        ({"excitation_rms_a": "0"}, r"excitation_rms_a='0' must be a finite number > 0"),
        ({"estimator": "H3"}, r"estimator='H3' must be one of H1, H2, Hv, periodic, three-channel, stepped-sine"),
        ({"window": "kaiser"}, r"window='kaiser' must be one of hann, hamming, blackman, boxcar"),
        ({"nperseg": "4096.0"}, r"nperseg='4096.0' must be an integer >= 2"),
        ({"excitation.kind": "noise"}, r"excitation.kind='noise' must be one of random, multisine"),
        ({"excitation.f_lo_hz": "1"}, r"excitation.f_lo_hz needs excitation.f_hi_hz: the excitation band has two ends"),
        ({"excitation_f_hi_hz": "1"}, r"excitation_f_hi_hz needs excitation.f_lo_hz"),
        (
            {"excitation.f_lo_hz": "5", "excitation.f_hi_hz": "5"},
            r"the excitation band excitation.f_lo_hz=5.0 … "
            r"excitation.f_hi_hz=5.0 Hz is empty; it needs lo < hi",
        ),
        (
            {"excitation_f_lo_hz": "1", "excitation.f_lo_hz": "1", "excitation.f_hi_hz": "2"},
            r"excitation.f_lo_hz and excitation_f_lo_hz are the same header entry; give it once",
        ),
        ({"excitation_f_lo_hz": "x", "excitation_f_hi_hz": "2"}, r"excitation_f_lo_hz='x' is not a number"),
        (
            {"sensor_chain": "integrator:f_hz=1"},
            r"sensor_chain element 'integrator:f_hz=1': 'integrator' is not one of "
            r"leaky-integration, lowpass",
        ),
        ({"sensor_chain": "lowpass:f_hz=1,order=2.5"}, r"order='2.5' is not an integer"),
        ({"sensor_chain": "lowpass:f_hz=one"}, r"f_hz='one' is not a number"),
        ({"sensor_chain": "lowpass:order=2"}, r"sensor_chain element 'lowpass:order=2' needs f_hz"),
        ({"sensor_chain": "lowpass:f_hz=1,f_hz=2"}, r"'f_hz=2' must be one of f_hz=…, order=…, each once"),
        (
            {"sensor_chain": "leaky-integration:f_hz=0"},
            r"sensor_chain element 'leaky-integration:f_hz=0': f_hz=0.0 must "
            r"be finite and > 0 Hz",
        ),
    ],
)
def test_every_rule_of_the_header_is_one_error_naming_the_key(entries, match):
    with pytest.raises(ParameterError, match=match):
        MeasurementChain.from_header(entries)


def test_the_chains_own_rules():
    with pytest.raises(ParameterError, match=r"excitation_band_hz=5 must be a pair \(lo, hi\) in Hz"):
        MeasurementChain(excitation_band_hz=5)
    with pytest.raises(ParameterError, match=r"sensor_chain must hold LeakyIntegration or Lowpass elements, got str"):
        MeasurementChain(sensor_chain=("lowpass",))
    with pytest.raises(ParameterError, match=r"order=0 must be an integer >= 1"):
        Lowpass(f_hz=10.0, order=0)
    with pytest.raises(ParameterError, match=r"chain must be a MeasurementChain or None, got dict"):
        FRF(f_hz=[1.0], h=[1.0], chain={"fs_hz": 1.0})


def test_chain_entries_in_an_frfs_metadata_move_into_its_chain():
    # the way before the chain existed keeps working: FRF(metadata={...}) and replace(metadata=...)
    frf = FRF(
        f_hz=[1.0, 2.0],
        h=[1, 2],
        metadata={"amplitude_pct": "20", "command_hold": "first-order", "fs_hz": "400", "source": "x"},
    )
    assert frf.chain == MeasurementChain(amplitude_pct=20.0, command_hold="first-order", fs_hz=400.0)
    assert dict(frf.metadata) == {"source": "x"} and frf.amplitude_pct == 20.0
    more = frf.replace(metadata={**frf.metadata, "current_limit_a": "10"})
    assert more.chain.current_limit_a == 10.0 and more.chain.fs_hz == 400.0
    assert frf.entries() == {"fs_hz": "400", "command_hold": "first-order", "amplitude_pct": "20", "source": "x"}
    # selections and conversions keep the chain and std_distortion
    sel = FRF(f_hz=[1.0, 2.0, 3.0], h=[1, 2, 3], std_distortion=[0.1, 0.2, 0.3], chain=FULL).between(2.0, 3.0)
    assert sel.chain == FULL and np.array_equal(sel.std_distortion, [0.2, 0.3])
    angle = FRF(f_hz=[1.0], h=[1.0], std_distortion=[0.5], output="motor-velocity").to_output("motor-angle")
    assert angle.std_distortion[0] == pytest.approx(0.5 / (2 * np.pi))


def test_std_distortion_has_the_rules_of_std():
    with pytest.raises(ParameterError, match=r"std_distortion\[1\]=-0.1 must be >= 0"):
        FRF(f_hz=[1.0, 2.0], h=[1, 2], std_distortion=[0.1, -0.1])
    with pytest.raises(ParameterError, match=r"std_distortion has shape \(1,\) but f_hz has shape \(2,\)"):
        FRF(f_hz=[1.0, 2.0], h=[1, 2], std_distortion=[0.1])


def test_an_frf_with_chain_and_std_distortion_round_trips_exactly_through_frf_csv(tmp_path):
    rng = np.random.default_rng(2)
    f = np.arange(1, 40) * 0.48828125
    frf = FRF(
        f_hz=f,
        h=rng.normal(size=f.size) + 1j * rng.normal(size=f.size),
        std=rng.uniform(0.1, 1, f.size),
        std_distortion=rng.uniform(0, 1, f.size) * np.pi,
        coherence=rng.uniform(0, 1, f.size),
        n_averages=7,
        chain=FULL,
        metadata={"source": "test", "seed": "2"},
    )
    back = df.read_frf(df.write_frf(frf, tmp_path / "c.csv"))
    assert back.chain == frf.chain and dict(back.metadata) == dict(frf.metadata)
    for name in ("f_hz", "h", "std", "std_distortion", "coherence"):
        assert np.array_equal(getattr(back, name), getattr(frf, name))
    lines = (tmp_path / "c.csv").read_text().splitlines()
    assert lines[4:6] == ["# fs_hz: 2000", "# command_hold: first-order"]
    assert "f_hz,re,im,coherence,std,std_distortion" in lines
    # std_distortion without std is a layout of its own
    only = frf.replace(std=None, coherence=None)
    assert np.array_equal(df.read_frf(df.write_frf(only, tmp_path / "d.csv")).std_distortion, frf.std_distortion)


def test_a_bad_chain_entry_in_a_file_names_the_file_line_and_rule(tmp_path):
    head = ["# format: drivefreq-frf 1", "# input: current", "# output: motor-velocity", "# fs_hz: 1000"]
    for extra, match in (
        (
            ["# command_hold: zoh"],
            r"b.csv line 5: command_hold='zoh' must be one of none, "
            r"zero-order, first-order",
        ),
        (["# excitation_f_hi_hz: 5"], r"b.csv line 5: excitation_f_hi_hz needs excitation.f_lo_hz"),
        (
            ["# excitation.f_lo_hz: 9", "# excitation.f_hi_hz: 5"],
            r"b.csv line 5: the excitation band excitation.f_lo_hz=9.0 … excitation.f_hi_hz=5.0 Hz is "
            r"empty",
        ),
        (
            ["# sensor_chain: lowpass:f_hz=1;lowpass"],
            r"b.csv line 5: sensor_chain element 'lowpass' "
            r"needs f_hz",
        ),
    ):
        (tmp_path / "b.csv").write_text("\n".join(head + extra + ["f_hz,re,im", "1,2,3"]) + "\n")
        with pytest.raises(df.DataError, match=match):
            df.read_frf(tmp_path / "b.csv")
    (tmp_path / "b.csv").write_text(
        "\n".join(
            [
                "# format: drivefreq-frf 1",
                "# input: current",
                "# output: motor-velocity",
                "# command_hold: first-order",
                "f_hz,re,im",
                "1,2,3",
            ]
        )
        + "\n"
    )
    with pytest.raises(df.DataError, match=r"b.csv line 4: command_hold='first-order' needs fs_hz"):
        df.read_frf(tmp_path / "b.csv")
