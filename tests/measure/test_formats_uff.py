"""Universal File Format dataset 58/58b: round trips, pyuff's own examples, the code table, malformed files, fuzzing."""

import re
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from drivefreq import FRF, DataError, DrivefreqError, ParameterError, get_axis, quantities
from drivefreq.measure import (
    Recording,
    _uff_scan,
    format_uff_frf,
    format_uff_recording,
    frf_from_recording,
    read_frf,
    read_recording,
    read_uff_frf,
    write_frf,
    write_recording,
    write_uff_frf,
    write_uff_recording,
)
from drivefreq.measure import _uff_codes as codes

# ASCII UFF58 stores abscissa values as E13.5: 6 significant digits, so the rounding error is at most half a
# unit of the 6th digit, 5e-6 relative (the mantissa is >= 1). Ordinates are E20.11: 12 significant digits,
# 5e-12 relative. Binary 58b stores float64: exact.
ABSCISSA_RTOL = 5e-6
ORDINATE_RTOL = 5e-12

ALL_OUTPUTS = [
    f"{loc}-{kind}"
    for loc, fam in quantities.OUTPUT_LOCATIONS.items()
    for kind in (
        ("angle", "velocity", "acceleration") if fam == "rotational" else ("displacement", "velocity", "acceleration")
    )
] + ["shaft-twist", "current"]


def _frf(*, n=7, input="current", output="motor-velocity", coherence=True, std=True, seed=0):
    rng = np.random.default_rng(seed)
    f = np.arange(1, n + 1) * 0.9765625
    h = 26.7 * (1 + 1j * f / 44.7) / (1j * f * (1 + 1j * f / 20.5)) + rng.normal(size=n) * 0.01
    return FRF(
        f_hz=f,
        h=h,
        input=input,
        output=output,
        coherence=rng.uniform(0.5, 1.0, n) if coherence else None,
        std=np.abs(h) * rng.uniform(0.01, 0.1, n) if std else None,
        n_averages=31,
        metadata={"amplitude_pct": "20"},
    )


def _write(tmp_path, content, name="f.uff"):
    p = tmp_path / name
    p.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    return p


def _pyuff_write(path, datasets, mode="add"):
    """pyuff's own writer (pyuff 2.5.8 leaves one file handle of a binary dataset to the garbage collector)."""
    import pyuff

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)
        pyuff.UFF(str(path)).write_sets(datasets, mode=mode)
    return path


def _assert_ascii_close(back, frf):
    np.testing.assert_allclose(back.f_hz, frf.f_hz, rtol=ABSCISSA_RTOL, atol=0)
    np.testing.assert_allclose(back.h.real, frf.h.real, rtol=ORDINATE_RTOL, atol=0)
    np.testing.assert_allclose(back.h.imag, frf.h.imag, rtol=ORDINATE_RTOL, atol=0)


# ------------------------------------------------------------ round trips
def test_ascii_round_trip_keeps_values_to_the_formats_digits(tmp_path):
    frf = _frf()
    back = read_frf(write_frf(frf, tmp_path / "f.uff"))
    _assert_ascii_close(back, frf)
    np.testing.assert_allclose(back.coherence, frf.coherence, rtol=ORDINATE_RTOL, atol=0)
    np.testing.assert_allclose(back.std, frf.std, rtol=ORDINATE_RTOL, atol=0)
    assert (back.input, back.output, back.n_averages, back.amplitude_pct) == ("current", "motor-velocity", 31, 20.0)
    assert back.metadata["uff.record"] == "1"
    # the frequencies are those E13.5 prints: exactly float(f"{f:.5e}")
    np.testing.assert_array_equal(back.f_hz, [float(f"{x:.5e}") for x in frf.f_hz])


def test_crlf_line_ends_read_the_same(tmp_path):
    crlf = read_frf(_write(tmp_path, BASE.replace("\n", "\r\n"), "crlf.uff"))
    lf = read_frf(_write(tmp_path, BASE, "lf.uff"))
    for name in ("f_hz", "h", "coherence"):
        np.testing.assert_array_equal(getattr(crlf, name), getattr(lf, name))
    rec = read_recording(_write(tmp_path, REC.replace("\n", "\r\n"), "crlf.unv"))
    np.testing.assert_array_equal(rec.channels["a"], np.arange(6.0))


def test_binary_58b_round_trip_is_exact(tmp_path):
    frf = _frf()
    back = read_uff_frf(write_uff_frf(frf, tmp_path / "f.uff", binary=True))
    for name in ("f_hz", "h", "coherence", "std"):
        np.testing.assert_array_equal(getattr(back, name), getattr(frf, name))
    assert back.n_averages == 31


def test_binary_58b_header_gives_the_true_byte_count(tmp_path):
    # pyuff 2.5.8 writes n_values*8; the spec's field 6 is the number of bytes after the 11 ASCII lines
    raw = format_uff_frf(_frf(n=5, coherence=False, std=False), binary=True)
    lines = raw.splitlines(True)
    assert lines[1].startswith(b"    58b")
    payload = b"".join(lines[13:])
    assert payload.endswith(b"    -1\n")
    assert int(lines[1][31:43]) == len(payload) - len(b"    -1\n") == 5 * 3 * 8  # f, re, im per line


def test_the_chain_the_analysis_reads_survives_and_a_fit_is_unchanged(tmp_path):
    from drivefreq import fit
    from drivefreq.jobs.measure import simulate_test

    frf = simulate_test(get_axis("base"), duration_s=4.0, seed=3).frf
    assert frf.chain.command_hold == "first-order" and frf.chain.current_limit_a == 10.0
    back = read_frf(write_uff_frf(frf, tmp_path / "m.uff", binary=True))
    assert back.chain == frf.chain and back.n_averages == frf.n_averages

    # binary 58b holds the values exactly, so the fit is the one of the FRF itself, the first-order hold of the
    # rig's command included; without the hold the same values fit differently
    def values(result):
        return {k: (p.value, p.std) for k, p in result.parameters.items()}

    assert values(fit(back)) == values(fit(frf))
    unheld = back.replace(chain=back.chain.replace(command_hold=None))
    assert values(fit(unheld))["inertia_load"] != values(fit(frf))["inertia_load"]


def test_a_chain_longer_than_three_id_lines_continues_in_the_companion_records(tmp_path):
    from drivefreq import LeakyIntegration, Lowpass, MeasurementChain

    chain = MeasurementChain(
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
        sensor_chain=(LeakyIntegration(f_hz=0.2),) * 2 + (Lowpass(f_hz=400.0, order=4),),
    )
    with_std = _frf(n=5, coherence=True, std=True).replace(chain=chain)
    text = format_uff_frf(with_std).decode()
    # the sensor chain is cut after an element (the line ends with ';') and continued on the next line
    assert "sensor_chain: leaky-integration:f_hz=0.2;" + " " * 18 + "\nleaky-integration:f_hz=0.2;lowpass" in text
    assert read_frf(_write(tmp_path, text, "c.uff")).chain == chain
    alone = with_std.replace(coherence=None, std=None)
    with pytest.raises(
        ParameterError,
        match=r"n_averages and the measurement chain \(n_averages, fs_hz, .*, "
        r"sensor_chain\) of this FRF need 5 ID lines; the 1 record\(s\) have 3 "
        r"\(ID lines 3–5 each\); write FRF CSV",
    ):
        format_uff_frf(alone)
    # a key given twice across the FRF and its companions is refused
    head, tail = text.split("std: motor-velocity / current", 1)
    doubled = head + "std: motor-velocity / current" + tail.replace("\nNONE       ", "\nfs_hz: 2000", 1)
    with pytest.raises(
        DataError,
        match=r"c2\.uff record 3 \(line \d+\): ID line 3 of a drivefreq record must be "
        r"'NONE' or 'key: value' pairs separated by '; ', each key once",
    ):
        read_frf(_write(tmp_path, doubled, "c2.uff"))


def test_a_recordings_metadata_survives_so_its_frf_is_unchanged(tmp_path):
    from drivefreq.jobs.measure import simulate_test
    from drivefreq.measure.uff_io import KEPT_RECORDING_METADATA

    rec = simulate_test(get_axis("base"), output="load-angle", duration_s=4.0, seed=3).recording
    back = read_recording(write_uff_recording(rec, tmp_path / "r.uff", binary=True))
    kept = {k: v for k, v in rec.metadata.items() if k in KEPT_RECORDING_METADATA or k.startswith("sensor_chain.")}
    assert {"command_hold", "sensor_chain.accel"} <= set(kept) and {k: back.metadata[k] for k in kept} == kept
    for output in ("tach", "accel"):
        a = frf_from_recording(rec, input="i_cmd", output=output, nperseg=2048).frf
        b = frf_from_recording(back, input="i_cmd", output=output, nperseg=2048).frf
        np.testing.assert_array_equal(b.h, a.h)
        assert b.chain == a.chain and a.chain.command_hold == "first-order"
    assert len(b.chain.sensor_chain) == 2
    # records that disagree on the recording's metadata are refused
    # the recording's metadata is written once, spread over the records; records that repeat a key must agree
    text = format_uff_recording(
        Recording(channels={"a": [0.0, 1.0], "b": [1.0, 0.0]}, fs_hz=1.0, metadata={"command_hold": "first-order"})
    ).decode()
    second = text.index("\nb" + " " * 79)
    text = text[:second] + text[second:].replace("\nNONE" + " " * 20, "\ncommand_hold: zero-order", 1)
    path = _write(tmp_path, text, "d.uff")
    with pytest.raises(
        DataError,
        match=r"d\.uff record 2 \(line 16\): ID lines give command_hold='zero-order', an "
        r"earlier record 'first-order'; the records of one recording must agree",
    ):
        read_recording(path)


def test_metadata_that_does_not_fit_the_id_lines_is_refused():
    long = Recording(channels={"a": [0.0, 1.0]}, fs_hz=1.0, metadata={"command_channel": "x" * 80})
    with pytest.raises(ParameterError, match=r"metadata 'command_channel: xxxx.*is longer than a UFF ID line"):
        format_uff_recording(long)
    semi = Recording(channels={"a": [0.0, 1.0]}, fs_hz=1.0, metadata={"command_channel": "1; 2"})
    with pytest.raises(ParameterError, match=r"metadata command_channel='1; 2' must not contain '; ' or end with ';'"):
        format_uff_recording(semi)
    many = Recording(
        channels={"a": [0.0, 1.0]},
        fs_hz=1.0,
        metadata={k: "9" * 60 for k in ("command_hold", "current_limit_a", "excitation.rms_a", "command_channel")},
    )
    with pytest.raises(
        ParameterError,
        match=r"the recording's metadata \(excitation.rms_a, current_limit_a, "
        r"command_channel, command_hold\) and the channels' sensor chains need 4 "
        r"ID lines; the 1 record\(s\) have 3",
    ):
        format_uff_recording(many)


def test_every_quantity_pair_round_trips(tmp_path):
    # the writer's codes map back to the same quantities for every input and every output
    for inp in quantities.INPUTS:
        for out in ALL_OUTPUTS:
            frf = _frf(n=3, input=inp, output=out, coherence=False, std=False)
            back = read_uff_frf(write_uff_frf(frf, tmp_path / "q.uff"))
            assert (back.input, back.output) == (inp, out)


@st.composite
def _frfs(draw):
    n = draw(st.integers(2, 20))
    steps = draw(st.lists(st.floats(1e-3, 1e3), min_size=n, max_size=n))
    f = np.cumsum(steps) * draw(st.floats(1e-3, 1e3))
    f = np.unique(np.array([float(f"{x:.5e}") for x in f]))  # frequencies ASCII keeps apart
    assume(f.size >= 2)  # a UFF58 FRF has 2 lines or more
    values = st.floats(-1e300, 1e300, allow_nan=False).filter(lambda x: x == 0 or abs(x) > 1e-300)
    re_ = draw(st.lists(values, min_size=f.size, max_size=f.size))
    im_ = draw(st.lists(values, min_size=f.size, max_size=f.size))
    coh = draw(st.none() | st.lists(st.floats(0, 1), min_size=f.size, max_size=f.size))
    return FRF(
        f_hz=f,
        h=np.array(re_) + 1j * np.array(im_),
        coherence=coh,
        input=draw(st.sampled_from(list(quantities.INPUTS))),
        output=draw(st.sampled_from(ALL_OUTPUTS)),
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frf=_frfs(), binary=st.booleans())
def test_write_then_read_is_exact_to_the_formats_precision(tmp_path, frf, binary):
    back = read_uff_frf(write_uff_frf(frf, tmp_path / "h.uff", binary=binary))
    if binary:
        np.testing.assert_array_equal(back.h, frf.h)
        np.testing.assert_array_equal(back.f_hz, frf.f_hz)
    else:
        _assert_ascii_close(back, frf)
    assert (back.input, back.output) == (frf.input, frf.output)


def test_recordings_round_trip_through_read_recording(tmp_path):
    rng = np.random.default_rng(1)
    q = {
        "iq": "current",
        "tach": "motor-velocity",
        "acc": "wrist-acceleration",
        "cmd": "velocity-command",
        "tq": "load-torque",
        "base": "base-angle",
    }
    rec = Recording(
        channels={**{k: rng.normal(size=101) for k in q}, "other": rng.normal(size=101)}, fs_hz=2500.0, quantities=q
    )
    for suffix, binary in ((".uff", False), (".unv", True)):
        path = tmp_path / f"r{suffix}"
        write_uff_recording(rec, path, binary=binary)
        back = read_recording(path)
        assert back.names == rec.names and dict(back.quantities) == q
        assert back.fs_hz == pytest.approx(2500.0, rel=ABSCISSA_RTOL)  # 1/fs is an E13.5 header field
        for name in rec.names:
            if binary:
                np.testing.assert_array_equal(back.channels[name], rec.channels[name])
            else:
                np.testing.assert_allclose(back.channels[name], rec.channels[name], rtol=ORDINATE_RTOL)
    # write_recording picks the format by suffix
    assert read_recording(write_recording(rec, tmp_path / "w.uff")).names == rec.names


def test_frf_estimated_from_a_uff_recording_equals_the_one_from_its_csv(tmp_path):
    rng = np.random.default_rng(2)
    u = rng.normal(size=8192)
    y = np.convolve(u, [0.5, 0.3, 0.1])[: u.size] + 0.01 * rng.normal(size=u.size)
    rec = Recording(channels={"iq": u, "tach": y}, fs_hz=1000.0, quantities={"iq": "current", "tach": "motor-velocity"})
    a = frf_from_recording(
        read_recording(write_recording(rec, tmp_path / "r.uff")), input="iq", output="tach", nperseg=1024
    ).frf
    b = frf_from_recording(
        read_recording(write_recording(rec, tmp_path / "r.csv")), input="iq", output="tach", nperseg=1024
    ).frf
    # same samples to 12 digits; the rate to 6 digits (1/1000 is exact in E13.5, so the lines are equal)
    np.testing.assert_array_equal(a.f_hz, b.f_hz)
    np.testing.assert_allclose(a.h, b.h, rtol=1e-9)


def test_cli_frf_reads_a_uff_recording(tmp_path, run_cli):
    rng = np.random.default_rng(3)
    u = rng.normal(size=4096)
    rec = Recording(channels={"iq": u, "tach": 2.0 * u}, fs_hz=1000.0)
    path = write_recording(rec, tmp_path / "r.uff")
    code, _, err = run_cli(
        "frf",
        path,
        "--input",
        "iq",
        "--output",
        "tach",
        "--output-quantity",
        "velocity",
        "--nperseg",
        "512",
        "--out",
        tmp_path / "x.csv",
    )
    assert code == 0, err
    frf = read_frf(tmp_path / "x.csv")
    np.testing.assert_allclose(frf.h, 2.0, rtol=1e-9)  # y = 2u exactly: H1 = 2 at every line


# ------------------------------------------------------- pyuff's own examples
def _pyuff_test_58_datasets():
    """The records of pyuff's tests/test_58.py::test_write_read_58 (three accelerance FRFs, one binary)."""
    import pyuff

    sets = []
    frequency = np.arange(10)
    np.random.seed(0)
    for i, binary in enumerate([0, 1, 0]):
        acceleration_complex = np.random.normal(size=len(frequency)) + 1j * np.random.normal(size=len(frequency))
        sets.append(
            pyuff.prepare_58(
                binary=binary,
                func_type=4,
                rsp_node=1,
                rsp_dir=1,
                ref_dir=1,
                ref_node=i + 1,
                data=acceleration_complex,
                x=frequency,
                id1="id1",
                rsp_ent_name="TestCase",
                ref_ent_name="TestCase",
                abscissa_spacing=1,
                abscissa_spec_data_type=18,
                ordinate_spec_data_type=12,
                orddenom_spec_data_type=13,
            )
        )
    return sets


def test_pyuffs_own_test_file_reads(tmp_path):
    sets = _pyuff_test_58_datasets()
    expected = [s["data"].copy() for s in sets]
    path = _pyuff_write(tmp_path / "measurement.uff", sets)
    with pytest.raises(DataError, match=r"3 FRFs \(records 1, 2, 3\); say which one to read \(record=N\)"):
        read_frf(path)
    with pytest.raises(
        DataError,
        match=r"record 2 \(line 20\): the response \(data type 12 \(acceleration\), "
        r"direction \+1, entity 'TestCase'\) does not say .* give output_quantity",
    ):
        read_frf(path, record=2)
    for record in (1, 2, 3):
        frf = read_frf(path, record=record, output_quantity="wrist-acceleration")
        assert (frf.input, frf.output) == ("wrist-force", "wrist-acceleration")  # 13, translational
        np.testing.assert_array_equal(frf.f_hz, np.arange(10.0))  # even spacing 0, 1: exact
        if record == 2:  # binary
            np.testing.assert_array_equal(frf.h, expected[1])
        else:
            np.testing.assert_allclose(frf.h.real, expected[record - 1].real, rtol=ORDINATE_RTOL)
            np.testing.assert_allclose(frf.h.imag, expected[record - 1].imag, rtol=ORDINATE_RTOL)
        assert frf.metadata["uff.reference"] == f"TestCase node {record} direction +1"


def test_pyuffs_tutorial_accelerance_and_a_time_history_read(tmp_path):
    import pyuff

    # the tutorial's accelerance (docs/source/showcase.rst), mode="overwrite" as there, here on synthetic data
    f = np.arange(0, 1001.0)
    acc = -((2 * np.pi * f) ** 2) / (1e4 - (2 * np.pi * f) ** 2 + 20j * np.pi * f)
    path = _pyuff_write(
        tmp_path / "acc.uff",
        [
            pyuff.prepare_58(
                func_type=4,
                rsp_node=1,
                rsp_dir=1,
                ref_node=1,
                ref_dir=1,
                data=acc,
                x=f,
                id1="Accelerance",
                rsp_ent_name="wrist",
                ref_ent_name="wrist",
                abscissa_spacing=1,
                abscissa_spec_data_type=18,
                ordinate_spec_data_type=12,
                orddenom_spec_data_type=13,
            )
        ],
        mode="overwrite",
    )
    frf = read_frf(path)  # entity 'wrist' and +X: wrist-acceleration per wrist-force
    assert (frf.input, frf.output, len(frf)) == ("wrist-force", "wrist-acceleration", 1001)
    np.testing.assert_allclose(frf.h.real, acc.real, rtol=ORDINATE_RTOL)
    # a time history as pyuff writes one (function type 1, even spacing), two channels named in ID line 1
    t = np.arange(500) / 1000.0
    path = _pyuff_write(
        tmp_path / "t.uff",
        [
            pyuff.prepare_58(
                func_type=1,
                rsp_node=k,
                rsp_dir=3,
                ref_node=0,
                ref_dir=0,
                data=np.sin(2 * np.pi * 5 * k * t),
                x=t,
                id1=f"acc{k}",
                binary=k - 1,
                abscissa_spacing=1,
                abscissa_spec_data_type=17,
                ordinate_spec_data_type=12,
                orddenom_spec_data_type=0,
            )
            for k in (1, 2)
        ],
        mode="add",
    )
    rec = read_recording(path)
    assert rec.names == ("acc1", "acc2") and rec.fs_hz == pytest.approx(1000.0, rel=ABSCISSA_RTOL)
    assert dict(rec.quantities) == {}  # acceleration, but no drivefreq location in the entity name
    np.testing.assert_array_equal(rec.channels["acc2"], np.sin(2 * np.pi * 10 * t))  # the binary one


# ------------------------------------------------------------- the code table
E = codes.End


@pytest.mark.parametrize(
    "end,given,expected",
    [
        (E(data_type=11, direction=4, entity="motor", label="rad/s"), None, "motor-velocity"),
        (E(data_type=12, direction=-6, entity="LOAD", label="NONE"), None, "load-acceleration"),
        (E(data_type=8, direction=0, entity="base", label=""), None, "base-angle"),
        (E(data_type=8, direction=2, entity="sway", label="m"), None, "sway-displacement"),
        (E(data_type=8, direction=5, entity="twist", label="rad"), None, "shaft-twist"),
        (E(data_type=1, direction=0, entity="NONE", label="A"), None, "current"),
        (E(data_type=12, direction=3, entity="beam", label="m/s2"), "station-acceleration", "station-acceleration"),
        (E(data_type=0, direction=0, entity="NONE", label="NONE"), "yaw-velocity", "yaw-velocity"),
    ],
)
def test_response_codes_map_to_outputs(end, given, expected):
    assert codes.response_quantity(end, given, "f") == expected


@pytest.mark.parametrize(
    "end,given,expected",
    [
        (E(data_type=1, direction=0, entity="motor", label="A"), None, "current"),
        (E(data_type=0, direction=0, entity="NONE", label="A"), None, "current"),
        (E(data_type=13, direction=4, entity="motor", label="N*m"), None, "torque"),
        (E(data_type=13, direction=6, entity="load", label="Nm"), None, "load-torque"),
        (E(data_type=13, direction=0, entity="wrist", label="N"), None, "wrist-force"),
        (E(data_type=13, direction=-2, entity="beam", label="N"), None, "wrist-force"),
        (E(data_type=13, direction=4, entity="beam", label="N m"), "torque", "torque"),
        (E(data_type=8, direction=4, entity="base", label="rad"), None, "base-angle"),
        (E(data_type=11, direction=0, entity="command", label="rad/s"), None, "velocity-command"),
        (E(data_type=0, direction=0, entity="NONE", label="NONE"), "torque", "torque"),
    ],
)
def test_reference_codes_map_to_inputs(end, given, expected):
    assert codes.reference_quantity(end, given, "f") == expected


@pytest.mark.parametrize(
    "role,end,given,rule",
    [
        (
            "response",
            E(data_type=13, direction=1, entity="x", label=""),
            None,
            r"f: the response has data type 13 \(excitation force\).*drivefreq outputs are displacement \(8\)",
        ),
        (
            "response",
            E(data_type=11, direction=1, entity="motor", label=""),
            None,
            r"does not say which drivefreq quantity it is; give output_quantity \(e\.g\. wrist-velocity\)",
        ),
        (
            "response",
            E(data_type=11, direction=4, entity="motor", label=""),
            "load-velocity",
            r"output_quantity='load-velocity' disagrees with the file, whose response is motor-velocity",
        ),
        (
            "response",
            E(data_type=12, direction=1, entity="beam", label=""),
            "wrist-velocity",
            r"output_quantity='wrist-velocity' does not fit the file's response",
        ),
        (
            "response",
            E(data_type=11, direction=9, entity="motor", label=""),
            None,
            r"direction 9 is not a UFF direction \(rule: -6 … 6\)",
        ),
        (
            "reference",
            E(data_type=12, direction=1, entity="x", label=""),
            None,
            r"the reference has data type 12 \(acceleration\).*drivefreq inputs are excitation force",
        ),
        ("reference", E(data_type=8, direction=1, entity="base", label=""), None, r"the reference has data type 8"),
        (
            "reference",
            E(data_type=13, direction=4, entity="beam", label=""),
            None,
            r"give input_quantity \(e\.g\. torque or load-torque\)",
        ),
        (
            "reference",
            E(data_type=13, direction=4, entity="beam", label=""),
            "wrist-force",
            r"input_quantity='wrist-force' does not fit the file's reference",
        ),
        (
            "reference",
            E(data_type=1, direction=0, entity="motor", label="A"),
            "torque",
            r"input_quantity='torque' disagrees with the file, whose reference is current",
        ),
    ],
)
def test_codes_that_are_no_drivefreq_quantity_are_refused(role, end, given, rule):
    fn = codes.response_quantity if role == "response" else codes.reference_quantity
    with pytest.raises(DataError, match=rule):
        fn(end, given, "f")


def test_channel_quantities_and_units_labels():
    assert codes.channel_quantity(E(data_type=13, direction=4, entity="motor", label=""), "f") == "torque"
    assert codes.channel_quantity(E(data_type=13, direction=1, entity="x", label=""), "f") == "wrist-force"
    assert codes.channel_quantity(E(data_type=13, direction=4, entity="x", label=""), "f") is None
    assert codes.channel_quantity(E(data_type=5, direction=0, entity="x", label="K"), "f") is None
    codes.check_label(
        E(data_type=12, direction=1, entity="wrist", label="m/s^2/N"),
        "wrist-acceleration",
        "f",
        "response",
        ratio_of="m/s²/N",
    )
    codes.check_label(E(data_type=13, direction=4, entity="motor", label="N.m"), "torque", "f", "reference")
    with pytest.raises(
        DataError,
        match=r"f: the response's units label 'g' is not m/s² or m/s²/N, the SI unit of "
        r"wrist-acceleration; drivefreq reads SI values only",
    ):
        codes.check_label(
            E(data_type=12, direction=1, entity="wrist", label="g"),
            "wrist-acceleration",
            "f",
            "response",
            ratio_of="m/s²/N",
        )


# ------------------------------------------------------------ malformed files
BASE_FRF = FRF(
    f_hz=[1.0, 2.0, 3.0, 4.0, 5.0],
    h=[1.5 + 0.5j, 1.0, 0.7 - 0.1j, 0.53 - 0.12j, 0.42 - 0.12j],
    coherence=[0.9, 0.95, 0.99, 0.5, 0.7],
    n_averages=31,
    input="current",
    output="motor-velocity",
)
BASE = format_uff_frf(BASE_FRF).decode("ascii")
BASE_LINES = BASE.split("\n")


def _line(k, old, new, text=BASE):
    """*text* with *old* replaced by *new* in line *k* (1-based)."""
    lines = text.split("\n")
    assert old in lines[k - 1], (k, lines[k - 1])
    lines[k - 1] = lines[k - 1].replace(old, new, 1)
    return "\n".join(lines)


def _drop(k, text=BASE):
    lines = text.split("\n")
    del lines[k - 1]
    return "\n".join(lines)


def _insert(k, new, text=BASE):
    lines = text.split("\n")
    lines.insert(k - 1, new)
    return "\n".join(lines)


def _units_164(code):
    import pyuff

    return {
        **pyuff.prepare_164(
            units_code=code,
            units_description="foot",
            temp_mode=1,
            length=0.3048,
            force=4.448,
            temp=1.0,
            temp_offset=459.67,
        ),
        "type": 164,
    }


FRF_ONLY = "\n".join(BASE_LINES[:19]) + "\n"
COH = BASE_LINES.index("coherence: motor-velocity / current" + " " * 45) + 1  # line of the coherence's ID line 1
MALFORMED = [
    (BASE[: len(BASE) // 2], r": an odd number of '    -1' lines .*a dataset is not closed"),
    (BASE.replace("    -1\n", "", 1), r": an odd number of '    -1' lines"),
    ("", r": not a universal file: no '    -1' line opens a dataset"),
    ("just some text\n", r": not a universal file"),
    ("hello\n" + BASE, r" line 1: text outside a dataset \('hello'\)"),
    (BASE + "tail\n", r" line 37: text outside a dataset \('tail'\)"),
    (
        _line(2, "    58", "    59"),
        r": no FRF \(dataset 58 with function type 4\); the file has 1 × dataset 59, "
        r"1 × function type 6 \(coherence\)",
    ),
    (_line(2, "    58", "    5x"), r" line 2 \(record 1\): '    5x.*does not give a dataset number in columns 1–6"),
    (_line(2, "    58  ", "    58zz"), r" line 2 \(record 1\): .*only blanks or 'b' \(binary 58b\)"),
    (
        _line(8, "    4 ", "    2 "),
        r": no FRF .*the file has 1 × function type 2 \(auto spectrum\), "
        r"1 × function type 6",
    ),
    (_line(8, "    4 ", "    ٤ "), r" line 8 \(record 1\): function type '٤' in columns 1–5 is not an ASCII integer"),
    (
        _line(9, "0.00000e+00", "0.0000xe+00"),
        r" line 9 \(record 1\): abscissa minimum '0.0000xe\+00' .* not an "
        r"ASCII decimal number",
    ),
    (_line(9, "         5", "         6"), r" record 1 \(line 1\): record 7 announces 6 values, the data hold 5"),
    (_drop(18), r" record 1 \(line 1\): record 7 announces 5 values, the data hold 4"),
    (_line(14, "1.00000e+00", "        nan"), r" line 14 \(record 1\): .* is a non-finite value \(nan/inf\)"),
    (_line(15, "2.00000e+00", "       -inf"), r" line 15 \(record 1\): .* non-finite value"),
    (_insert(15, "x" * 2**20), r" line 15 \(record 1\): 1048576 characters; dataset 58 lines have at most 80"),
    (_insert(15, "1" * 2**20), r" line 15 \(record 1\): 1048576 characters"),
    (_line(14, "1.00000e+00", "1.00000e+0١"), r" line 14 \(record 1\): .* is not a row of ASCII decimal numbers"),
    (
        _line(14, "1.00000e+00", "1.0000.e+00"),
        r" record 1 \(line 1\): dataset 58 does not follow its fixed-column "
        r"layout",
    ),
    (
        _line(3, "motor-velocity / current", "caf\udce9").encode("utf-8", "surrogateescape"),
        r" line 3 \(record 1\): not UTF-8 text \(byte 4 of the line\)",
    ),
    (_line(3, "motor-velocity", "motor\x0cvelocity"), r" line 3 \(record 1\): a control character"),
    (_line(3, "motor-velocity / current", "x" * 81), r" line 3 \(record 1\): 13\d characters"),
    ("    -1\n    58\nNONE\n    -1\n", r" record 1 \(line 1\): 1 header lines; dataset 58 has 11"),
    (
        _line(9, "         6", "         4"),
        r" record 1 \(line 1\): FRF records must be complex \(ordinate data type "
        r"5 or 6\); this one has ordinate data type 4",
    ),
    (
        _line(10, "        18", "        17"),
        r" record 1 \(line 1\): the abscissa has data type 17; FRF records "
        r"need frequency \(18\) in Hz",
    ),
    (_line(10, "Hz   ", "rad/s"), r" record 1 \(line 1\): the abscissa's units label 'rad/s' is not Hz"),
    (_line(11, "        11", "        13"), r" record 1 \(line 1\): the response has data type 13 \(excitation"),
    (
        _line(11, "rad/s", "rpm  "),
        r" record 1 \(line 1\): the response's units label 'rpm' is not rad/s or rad/s/A, "
        r"the SI unit",
    ),
    (
        _line(12, "         1", "         0").replace(" A                   ", " NONE                ", 1),
        r" record 1 \(line 1\): the reference \(data type 0 \(unknown\), direction \+0, entity 'motor'\) "
        r"does not say .* give input_quantity",
    ),
    (
        _line(8, "     motor         1   4", "      beam         1   4"),
        r" record 1 \(line 1\): the response .*entity 'beam'\) does not say .* give output_quantity \(e\.g\. "
        r"motor-velocity\)",
    ),
    (_line(8, "   1   4", "   1   9"), r" record 1 \(line 1\): direction 9 is not a UFF direction"),
    (
        _line(COH + 11, "9.", "1.", _line(COH + 11, "e-01", "e+01")),
        r" record 2 \(line 20\): coherence value 1 = .* "
        r"must lie in \[0, 1\]",
    ),
    (
        _line(COH + 11, "  1.00000e+00", "  1.10000e+00"),
        r" record 2 \(line 20\): value 1 of the coherence of the FRF "
        r"in record 1 is at 1\.1 Hz, the FRF's at 1 Hz",
    ),
    (
        _drop(COH + 13, _line(COH + 6, "         5", "         4")),
        r" record 2 \(line 20\): the coherence of the FRF in "
        r"record 1 has 4 values, the FRF 5",
    ),
    (BASE + "\n".join(BASE_LINES[COH - 3 :]), r": records 2 and 3 are both the coherence of the FRF in record 1"),
    (
        _line(15, "  2.00000e+00", "  0.50000e+00", FRF_ONLY),
        r" record 1 \(line 1\): f_hz\[1\]=0\.5 is not greater than the previous 1\.0; frequencies must be "
        r"strictly increasing",
    ),
    (
        _line(5, "n_averages: 31", "n_averages: x1"),
        r" record 1 \(line 1\): ID line 3: n_averages='x1' must be an "
        r"integer >= 1",
    ),
    (
        _line(5, "n_averages: 31", "n_averages 31 "),
        r" record 1 \(line 1\): ID line 3 of a drivefreq record must be "
        r"'NONE' or 'key: value' pairs separated by '; ', each key once",
    ),
    (
        _line(6, "NONE                ", "source: elsewhere"),
        r" record 1 \(line 1\): ID line 4 .*\(not source or "
        r"uff\.\*\)",
    ),
    (
        _line(6, "NONE                    ", "fs_hz: 1; fs_hz: 2"),
        r" record 1 \(line 1\): ID line 4 of a drivefreq "
        r"record must be .* each key once",
    ),
    (
        _line(7, "NONE         ", "amplitude_pct: -2"),
        r" record 1 \(line 1\): amplitude_pct='-2' must be a finite number >= 0",
    ),
    (
        _line(7, "NONE          ", "amplitude_pct: 1e999"),
        r" record 1 \(line 1\): amplitude_pct='1e999' must be a finite number >= 0",
    ),
]


MALFORMED_IDS = [
    "truncated",
    "unopened",
    "empty",
    "no-tags",
    "text-before",
    "text-after",
    "dataset-59",
    "garbled-dataset-number",
    "junk-after-58",
    "function-type-2",
    "non-ascii-digit-header",
    "bad-real-header",
    "count-too-high",
    "data-line-missing",
    "nan",
    "inf",
    "1MB-junk-line",
    "1MB-digit-line",
    "non-ascii-digit-data",
    "bad-number-for-pyuff",
    "latin-1-id",
    "control-char",
    "long-id-line",
    "too-few-header-lines",
    "real-frf",
    "time-abscissa",
    "rad/s-abscissa",
    "force-response",
    "non-si-label",
    "unknown-reference",
    "unknown-entity",
    "bad-direction",
    "coherence>1",
    "coherence-frequencies",
    "coherence-length",
    "two-coherences",
    "decreasing-frequencies",
    "bad-n_averages",
    "bad-pair",
    "reserved-key",
    "duplicate-key",
    "bad-amplitude_pct",
    "infinite-amplitude_pct",
]


@pytest.mark.parametrize("content,rule", MALFORMED, ids=MALFORMED_IDS)
def test_malformed_files_give_one_error_naming_file_record_and_rule(tmp_path, content, rule):
    path = _write(tmp_path, content)
    with pytest.raises(DataError, match=re.escape(str(path)) + rule) as info:
        read_frf(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400


def test_units_other_than_si_are_refused(tmp_path):
    path = _pyuff_write(tmp_path / "u.uff", [_units_164(2)])
    path.write_bytes(path.read_bytes() + BASE.encode())
    with pytest.raises(
        DataError,
        match=r"u\.uff record 1 \(line 1\): dataset 164 declares units code 2 "
        r"\('foot'\); drivefreq reads SI \(units code 1\) only",
    ):
        read_frf(path)
    si = _pyuff_write(tmp_path / "si.uff", [_units_164(1)])
    si.write_bytes(si.read_bytes() + BASE.encode())
    assert read_frf(si).metadata["uff.record"] == "2"


def test_binary_values_that_are_not_finite_and_broken_payloads(tmp_path):
    raw = bytearray(format_uff_frf(_frf(n=5, coherence=False, std=False), binary=True))
    start = len(b"".join(bytes(raw).splitlines(True)[:13]))
    bad = raw.copy()
    bad[start + 8 : start + 16] = struct.pack("<d", np.nan)  # the first real part
    with pytest.raises(
        DataError,
        match=r"record 1 \(line 1\): value 1 \(abscissa 0\.9765625, ordinate "
        r"\(?nan.*is not finite",
    ):
        read_frf(_write(tmp_path, bytes(bad)))
    short = raw[: start + 20] + raw[start + 24 :]
    with pytest.raises(DataError, match=r"record 1 \(line 1\): record 7 announces 5 values, the data hold 4"):
        read_frf(_write(tmp_path, bytes(short)))


def test_an_unknown_ordinate_data_type_is_refused(tmp_path):
    # pyuff returns a binary record of ordinate data type 3 without values; the rule is checked first
    raw = format_uff_frf(_frf(n=5, coherence=False, std=False), binary=True)
    lines = raw.splitlines(True)
    assert lines[8].startswith(b"         6")
    lines[8] = b"         3" + lines[8][10:]
    with pytest.raises(
        DataError,
        match=r"record 1 \(line 1\): ordinate data type 3 \(record 7 field 1\) is not 2, 4 "
        r"\(real\) or 5, 6 \(complex\)",
    ):
        read_frf(_write(tmp_path, b"".join(lines)))


def test_record_selection_and_option_errors(tmp_path):
    path = write_frf(_frf(), tmp_path / "f.uff")
    with pytest.raises(ParameterError, match=r"record=3: .*f\.uff has no FRF there; its FRF records are 1") as info:
        read_frf(path, record=3)
    assert info.value.parameter == "record"
    with pytest.raises(ParameterError, match=r"record=True"):
        read_frf(path, record=True)
    with pytest.raises(
        DataError,
        match=r"output_quantity='load-velocity' disagrees with the file, whose response is "
        r"motor-velocity",
    ) as info:
        read_frf(path, output_quantity="load-velocity")
    assert info.value.parameter == "output_quantity"  # the CLI names its option
    with pytest.raises(ParameterError, match=r"output_quantity='speed' is not a known output quantity"):
        read_frf(path, output_quantity="speed")
    with pytest.raises(ParameterError, match=r"input_quantity='volts' is not a known input quantity"):
        read_frf(path, input_quantity="volts")
    assert read_frf(path, input_quantity="current", output_quantity="motor-velocity").output == "motor-velocity"


def test_size_cap_applies_to_files_and_endless_streams(tmp_path, monkeypatch):
    monkeypatch.setattr(_uff_scan, "MAX_UFF_BYTES", 100)
    path = write_frf(_frf(), tmp_path / "f.uff")
    with pytest.raises(DataError, match=r"f\.uff: \d+ bytes; UFF files may have at most 100 bytes"):
        read_frf(path)
    if Path("/dev/zero").exists():
        with pytest.raises(DataError, match=r"/dev/zero: more than 100 bytes; UFF files may have at most 100"):
            read_uff_frf("/dev/zero")
    with pytest.raises(DataError, match=r"no such UFF file"):
        read_frf(tmp_path / "missing.uff")


def test_an_unreadable_stream_is_a_data_error(tmp_path):
    import socket

    path = tmp_path / "s.uff"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(path))  # a socket: neither a regular file nor readable by open()
        with pytest.raises(DataError, match=r"s\.uff: cannot read \("):
            read_frf(path)


def test_pyuff_failures_are_translated(tmp_path, monkeypatch):
    import pyuff

    path = write_frf(_frf(), tmp_path / "f.uff")

    def broken(self):
        raise Exception("Error refreshing UFF file")  # pyuff's own bare exception

    monkeypatch.setattr(pyuff.UFF, "refresh", broken)
    with pytest.raises(DataError, match=r"f\.uff: not a readable universal file \(pyuff: Error refreshing"):
        read_frf(path)
    monkeypatch.undo()
    monkeypatch.setattr(pyuff.UFF, "get_n_sets", lambda self: 1)
    with pytest.raises(DataError, match=r"f\.uff: pyuff finds 1 datasets where the '    -1' lines give 3"):
        read_frf(path)
    monkeypatch.undo()

    def refuse(self, dsets, mode="add", force_double=True):
        raise Exception("Error writing data-set #58")

    monkeypatch.setattr(pyuff.UFF, "write_sets", refuse)
    with pytest.raises(ParameterError, match=r"pyuff could not write the datasets \(Error writing data-set #58\)"):
        format_uff_frf(_frf())


# ----------------------------------------------------------- time records
def _rec_text(**kw):
    rec = Recording(channels={"a": np.arange(6.0), "b": np.ones(6)}, fs_hz=10.0, quantities={"a": "current"})
    return format_uff_recording(rec, **kw).decode("ascii")


REC = _rec_text()


@pytest.mark.parametrize(
    "content,rule",
    [
        (
            BASE,
            r": no time record \(dataset 58 with function type 1\); the file has 1 × function type 4 \(FRF\), "
            r"1 × function type 6 \(coherence\); FRFs are read with read_frf",
        ),
        (
            _line(25, "         6", "         5", _line(31, "e+00   1.00000000000e+00", "e+00", REC)),
            r" record 2 \(line 17\): 5 samples from t = 0 s to 0\.4 s, record 1 has 6 from 0 s to 0\.5 s; all time records "
            r"of a recording must share their sampling",
        ),
        (
            _line(25, "1.00000e-01", "2.00000e-01", REC),
            r" record 2 \(line 17\): 6 samples from t = 0 s to 1 s, record 1 "
            r"has 6 from 0 s to 0\.5 s",
        ),
        (
            _line(9, "1.00000e-01", "0.00000e+00", REC),
            r" record 1 \(line 1\): abscissa increment 0\.0 s \(record 7 "
            r"field 5\) must be > 0",
        ),
        (
            _line(10, "        17", "        18", REC),
            r" record 1 \(line 1\): the abscissa has data type 18; time "
            r"response records need time \(17\) in s",
        ),
    ],
    ids=["frf-file", "lengths", "rates", "zero-increment", "frequency-abscissa"],
)
def test_malformed_time_records(tmp_path, content, rule):
    path = _write(tmp_path, content)
    with pytest.raises(DataError, match=re.escape(str(path)) + rule):
        read_recording(path)


def test_time_record_rules(tmp_path):
    import pyuff

    t = np.array([0.0, 0.1, 0.2, 0.35, 0.4])
    base = dict(
        func_type=1,
        rsp_node=1,
        rsp_dir=1,
        ref_node=0,
        ref_dir=0,
        abscissa_spec_data_type=17,
        ordinate_spec_data_type=0,
        orddenom_spec_data_type=0,
        binary=0,
    )
    uneven = _pyuff_write(
        tmp_path / "u.uff", [pyuff.prepare_58(**base, data=np.ones(5), x=t, id1="a", abscissa_spacing=0)]
    )
    with pytest.raises(
        DataError,
        match=r"u\.uff: sample 3: t_s=0\.35 is 0\.5 sample periods off "
        r"the uniform grid",
    ):
        read_recording(uneven)
    cplx = _pyuff_write(
        tmp_path / "c.uff", [pyuff.prepare_58(**base, data=np.ones(5) + 1j, x=t, id1="a", abscissa_spacing=1)]
    )
    with pytest.raises(
        DataError,
        match=r"c\.uff record 1 \(line 1\): time response records must be real "
        r"\(ordinate data type 2 or 4\); this one has ordinate data type 6",
    ):
        read_recording(cplx)
    twins = _pyuff_write(
        tmp_path / "n.uff",
        [pyuff.prepare_58(**base, data=np.ones(5), x=np.arange(5.0), id1="NONE", abscissa_spacing=1) for _ in range(2)],
    )
    with pytest.raises(DataError, match=r"n\.uff: records 1 and 2 are both channel 'node1\+X'"):
        read_recording(twins)
    named = _pyuff_write(
        tmp_path / "m.uff",
        [
            pyuff.prepare_58(
                **{**base, "rsp_dir": -d}, data=np.ones(5), x=np.arange(5.0), id1="NONE", abscissa_spacing=1
            )
            for d in (3, 6)
        ],
    )
    assert read_recording(named).names == ("node1-Z", "node1-RZ")
    labelled = _pyuff_write(
        tmp_path / "l.uff",
        [
            pyuff.prepare_58(
                **{**base, "ordinate_spec_data_type": 1},
                ordinate_axis_units_lab="mA",
                data=np.ones(5),
                x=np.arange(5.0),
                id1="iq",
                abscissa_spacing=1,
            )
        ],
    )
    rec = read_recording(labelled)  # general with a label that is no quantity: kept as a note
    assert rec.quantities == {} and rec.metadata["uff.unit.iq"] == "mA"
    wrong = _pyuff_write(
        tmp_path / "w.uff",
        [
            pyuff.prepare_58(
                **{**base, "ordinate_spec_data_type": 11, "rsp_dir": 4, "rsp_ent_name": "motor"},
                ordinate_axis_units_lab="rpm",
                data=np.ones(5),
                x=np.arange(5.0),
                id1="tach",
                abscissa_spacing=1,
            )
        ],
    )
    with pytest.raises(
        DataError,
        match=r"w\.uff record 1 \(line 1\): the channel's units label 'rpm' is not "
        r"rad/s, the SI unit of motor-velocity",
    ):
        read_recording(wrong)
    mixed = _pyuff_write(
        tmp_path / "x.uff",
        [
            pyuff.prepare_58(
                **{**base, "rsp_node": k}, data=np.ones(5), x=np.arange(5.0) / 10, id1=f"c{k}", abscissa_spacing=k
            )
            for k in (0, 1)
        ],
    )
    assert read_recording(mixed).fs_hz == pytest.approx(10.0, rel=ABSCISSA_RTOL)  # the same times, two spellings
    late = _pyuff_write(
        tmp_path / "y.uff",
        [
            pyuff.prepare_58(
                **{**base, "rsp_node": k},
                data=np.ones(5),
                x=np.arange(5.0) / 10 + 0.05 * k,
                id1=f"c{k}",
                abscissa_spacing=0,
            )
            for k in (0, 1)
        ],
    )
    with pytest.raises(
        DataError,
        match=r"y\.uff record 2 \(line 18\): 5 samples from t = 0\.05 s to 0\.45 s, record 1 "
        r"has 5 from 0 s to 0\.4 s",
    ):
        read_recording(late)
    one = _pyuff_write(
        tmp_path / "o.uff",
        [pyuff.prepare_58(**base, data=np.ones(2), x=np.array([0.0, 1.0]), id1="a", abscissa_spacing=0)],
    )
    assert read_recording(one).fs_hz == 1.0
    with pytest.raises(DataError, match=r"must end in \.csv, \.npz or \.mat \(or \.uff, \.unv: UFF58\)"):
        read_recording(_write(tmp_path, "x", "r.txt"))


# --------------------------------------------------------------- writers
def test_writers_refuse_what_the_format_cannot_hold(tmp_path):
    with pytest.raises(
        ParameterError,
        match=r"f_hz\[1\]=1\.0000001 and f_hz\[0\]=1\.0 are the same in ASCII UFF58's "
        r"6 significant digits \(E13\.5\); write binary 58b",
    ):
        format_uff_frf(FRF(f_hz=[1.0, 1.0000001], h=[1, 2]))
    assert len(format_uff_frf(FRF(f_hz=[1.0, 1.0000001], h=[1, 2]), binary=True)) > 0
    with pytest.raises(ParameterError, match=r"a UFF58 FRF needs at least 2 lines"):
        format_uff_frf(FRF(f_hz=[1.0], h=[1]))
    with pytest.raises(ParameterError, match=r"format_uff_frf needs an FRF, got str"):
        format_uff_frf("x")
    with pytest.raises(ParameterError, match=r"format_uff_recording needs a Recording, got FRF"):
        format_uff_recording(_frf())
    with pytest.raises(
        ParameterError,
        match=r"channel 'a' has missing samples \(first at sample 1\); UFF58 has no "
        r"marker for them",
    ):
        write_recording(Recording(channels={"a": [0.0, np.nan, 1.0]}, fs_hz=1.0), tmp_path / "r.uff")
    with pytest.raises(ParameterError, match=r"channel name 'NONE' must be printable, at most 80 characters"):
        format_uff_recording(Recording(channels={"NONE": [0.0, 1.0]}, fs_hz=1.0))
    with pytest.raises(ParameterError, match=r"output .* is a directory"):
        write_uff_frf(_frf(), tmp_path)
    assert not list(tmp_path.glob("*.uff"))


def test_a_binary_value_that_reads_as_the_delimiter_is_refused(tmp_path):
    # eight bytes that hold '    -1\n' make a finite double; in a binary payload pyuff would end the dataset there
    tag = struct.unpack("<d", b"    -1\n?")[0]
    assert np.isfinite(tag)
    frf = FRF(f_hz=[1.0, 2.0], h=[tag, 1.0])
    with pytest.raises(ParameterError, match=r"a binary value reads as the '    -1' dataset delimiter; write ASCII"):
        format_uff_frf(frf, binary=True)
    back = read_frf(write_frf(frf, tmp_path / "ascii.uff"))
    np.testing.assert_allclose(back.h.real, frf.h.real, rtol=ORDINATE_RTOL)


# --------------------------------------------------------------- fuzzing
ASCII_FILE = BASE.encode()
BINARY_FILE = format_uff_frf(_frf(n=5), binary=True)
TIME_FILE = REC.encode()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    source=st.sampled_from([ASCII_FILE, BINARY_FILE, TIME_FILE]),
    cut=st.none() | st.integers(0, 3000),
    at=st.integers(0, 3000),
    junk=st.binary(max_size=12) | st.sampled_from([b"nan", b"-1", b"    -1\n", b"58b"]),
    replace=st.booleans(),
)
def test_only_drivefreq_errors_escape_the_uff_readers(tmp_path, source, cut, at, junk, replace):
    data = bytearray(source if cut is None else source[:cut])
    at = min(at, len(data))
    data[at : at + (len(junk) if replace else 0)] = junk
    path = _write(tmp_path, bytes(data), "z.uff")
    for read in (read_frf, read_recording):
        try:
            read(path)
        except DrivefreqError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 500
