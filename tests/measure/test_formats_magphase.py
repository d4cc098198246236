"""Magnitude/phase CSV (drive-tool exports): accepted headers, conversion, round trip, dispatch, errors, fuzzing."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivefreq import FRF, DataError, DrivefreqError, ParameterError
from drivefreq.measure import format_magphase, frf_io, parse_magphase, read_frf, write_frf, write_magphase

Q = {"input_quantity": "current", "output_quantity": "motor-velocity"}
# rows (f, 20 log10|h|, phase): 1 → 1; 10j; -0.5 (|h| = 1/2 is -6.020599913279624 dB)
ROWS_DEG = [("1", "0", "0"), ("2", "20", "90"), ("3", "-6.020599913279624", "180")]
EXPECTED_H = np.array([1.0, 10.0j, -0.5])
# 10**(x/20) and exp(j·deg) each carry a few ulps of rounding: 1e-14 relative is ample and far below any
# rounding a tool's export would add
RTOL = 1e-14


def _write(tmp_path, text, name="m.csv"):
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return p


def _csv(header, rows=ROWS_DEG, sep=","):
    return "\n".join([header] + [sep.join(r) for r in rows]) + "\n"


@pytest.mark.parametrize(
    "header,sep",
    [
        ("f_hz,mag_db,phase_deg", ","),
        ("Frequency [Hz],Magnitude [dB],Phase [deg]", ","),
        ("Frequency [Hz];Magnitude [dB];Phase [deg]", ";"),
        ("freq (Hz)\tgain (dB)\tphase (degrees)", "\t"),
        ('"Frequency [Hz]","Magnitude [dB]","Phase [°]"', ","),
        ("FREQUENCY_HZ,AMPLITUDE_DB,PHI_DEG", ","),
        ("F [hz], amp [db] , arg [degree]", ","),
    ],
)
def test_accepted_header_spellings_read_the_same_values(tmp_path, header, sep):
    frf = read_frf(_write(tmp_path, _csv(header, sep=sep)), **Q)
    np.testing.assert_array_equal(frf.f_hz, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(frf.h, EXPECTED_H, rtol=RTOL, atol=RTOL)
    assert (frf.input, frf.output, frf.coherence) == ("current", "motor-velocity", None)


def test_columns_in_any_order_radians_linear_magnitude_and_coherence(tmp_path):
    text = _csv(
        "Phase [rad],Coherence [-],Frequency [Hz],Magnitude [rad/s/A]",
        [(repr(np.pi / 2), "0.5", "1", "2"), ("-3.141592653589793", "1", "2", "0.25")],
    )
    frf = read_frf(_write(tmp_path, text), **Q)
    np.testing.assert_allclose(frf.h, [2j, -0.25], rtol=RTOL, atol=RTOL)
    np.testing.assert_array_equal(frf.coherence, [0.5, 1.0])
    # the linear unit is compared in the writer's spellings: (rad/s)/A, rad/s/A
    assert len(read_frf(_write(tmp_path, _csv("f_hz,mag [(rad/s)/A],phase_deg", [("1", "1", "0")])), **Q)) == 1
    wrist = read_frf(
        _write(tmp_path, _csv("f_hz,mag [m/s^2/N],phase_deg,coh", [("1", "3", "0", "0.9")])),
        input_quantity="wrist-force",
        output_quantity="wrist-acceleration",
    )
    assert wrist.unit == "m/s²/N" and wrist.h[0] == 3.0


def test_write_then_read_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    f = np.sort(rng.uniform(0, 500, 40))
    h = rng.normal(size=40) * np.exp(rng.uniform(-5, 5, 40)) + 1j * rng.normal(size=40)
    frf = FRF(f_hz=f, h=h, coherence=rng.uniform(0, 1, 40), input="torque", output="load-angle")
    back = read_frf(write_magphase(frf, tmp_path / "x.csv"), input_quantity="torque", output_quantity="load-angle")
    np.testing.assert_array_equal(back.f_hz, frf.f_hz)  # repr: exact
    np.testing.assert_array_equal(back.coherence, frf.coherence)
    np.testing.assert_allclose(back.h, frf.h, rtol=RTOL)
    assert (tmp_path / "x.csv").read_text().splitlines()[0] == "f_hz,mag_db,phase_deg,coherence"


@settings(max_examples=60, deadline=None)
@given(
    mag=st.lists(st.floats(1e-200, 1e200), min_size=1, max_size=10),
    phase=st.lists(st.floats(-np.pi, np.pi), min_size=10, max_size=10),
)
def test_round_trip_keeps_values_to_rounding(mag, phase):
    h = np.array(mag) * np.exp(1j * np.array(phase[: len(mag)]))
    frf = FRF(f_hz=np.arange(len(mag), dtype=float), h=h)
    back = parse_magphase(format_magphase(frf), **Q)
    # 20 log10 and back: |h| carries ≈ |log(|h|)|·eps ≤ 460·2.2e-16 = 1e-13 relative; the phase a few ulps
    np.testing.assert_allclose(back.h, frf.h, rtol=2e-13)


def test_parser_names_its_own_layout_for_an_empty_text():
    with pytest.raises(
        DataError,
        match=r"<text>: empty file; a magnitude/phase CSV starts with its column header, "
        r"e\.g\. 'f_hz,mag_db,phase_deg'",
    ):
        parse_magphase("", **Q)


def test_writer_refuses_what_the_layout_cannot_hold(tmp_path):
    with pytest.raises(ParameterError, match=r"h is 0 at f_hz=2\.0; its magnitude has no dB value"):
        format_magphase(FRF(f_hz=[1.0, 2.0], h=[1.0, 0.0]))
    with pytest.raises(ParameterError, match=r"format_magphase needs an FRF, got list"):
        format_magphase([1, 2])
    with pytest.raises(ParameterError, match=r"output .* is a directory"):
        write_magphase(FRF(f_hz=[1.0], h=[1.0]), tmp_path)


# ---------------------------------------------------------------- dispatch
V1 = "# format: drivefreq-frf 1\n# input: current\n# output: motor-velocity\nf_hz,re,im\n1,2,3\n"


def test_the_two_csv_layouts_are_told_apart_by_the_first_line(tmp_path):
    v1 = _write(tmp_path, V1, "v1.csv")
    assert read_frf(v1).h[0] == 2 + 3j
    assert read_frf(v1, **Q).h[0] == 2 + 3j
    with pytest.raises(
        ParameterError,
        match=r"input_quantity='torque' disagrees with .*v1\.csv, whose header states "
        r"input current",
    ) as info:
        read_frf(v1, input_quantity="torque")
    assert info.value.parameter == "input_quantity"
    mp = _write(tmp_path, _csv("f_hz,mag_db,phase_deg"), "mp.csv")
    with pytest.raises(
        ParameterError,
        match=r"mp\.csv: a magnitude/phase CSV does not say what was measured; give "
        r"input_quantity and output_quantity",
    ) as info:
        read_frf(mp)
    assert info.value.parameter == "input_quantity"
    with pytest.raises(ParameterError, match=r"output_quantity='speed' is not a known output quantity"):
        read_frf(mp, input_quantity="current", output_quantity="speed")
    with pytest.raises(ParameterError, match=r"record=1 selects a record of a universal file \(\.uff, \.unv\)"):
        read_frf(mp, record=1, **Q)
    # write_frf by suffix: .csv is version 1, which keeps everything
    frf = read_frf(mp, **Q)
    assert (tmp_path / "v.csv").exists() is False
    assert read_frf(write_frf(frf, tmp_path / "v.csv")).metadata["source"].endswith("mp.csv")


def test_size_cap(tmp_path, monkeypatch):
    monkeypatch.setattr(frf_io, "MAX_FRF_BYTES", 10)
    with pytest.raises(DataError, match=r"m\.csv: \d+ bytes; FRF files may have at most 10 bytes"):
        read_frf(_write(tmp_path, _csv("f_hz,mag_db,phase_deg")), **Q)


# ----------------------------------------------------------------- errors
BAD = [
    ("", r": empty file; an FRF file starts with '# format: drivefreq-frf 1'"),
    ("\n\n", r": empty file"),
    ("f_hz,mag_db,phase_deg\n", r": no data rows after the column header \(line 1\)"),
    (
        _csv("f_hz,re,im"),
        r" line 1: expected '# format: drivefreq-frf 1' \(FRF CSV version 1\) or a magnitude/phase "
        r"header .*; column 're' is no frequency, magnitude, phase or coherence",
    ),
    ("# exported by DriveTool\n" + _csv("f_hz,mag_db,phase_deg"), r" line 1: expected '# format: drivefreq-frf 1'"),
    (_csv("Frequency,Magnitude [dB],Phase [deg]"), r" line 1: column 'Frequency': the frequency must be in Hz"),
    (
        _csv("Frequency [kHz],Magnitude [dB],Phase [deg]"),
        r" line 1: column 'Frequency \[kHz\]': the frequency must "
        r"be in Hz",
    ),
    (_csv("f_hz,mag_db,phase"), r" line 1: column 'phase': the phase must state deg or rad"),
    (_csv("f_hz,mag,phase_deg"), r" line 1: column 'mag': the magnitude must state dB or its linear SI unit"),
    (
        _csv("f_hz,mag [mm/s/A],phase_deg"),
        r" line 1: magnitude unit 'mm/s/A' is not rad/s/A, the SI unit of "
        r"motor-velocity per current",
    ),
    (
        _csv("f_hz,mag_db,phase_deg,coherence [%]", [("1", "0", "0", "50")]),
        r" line 1: column 'coherence \[%\]': the "
        r"coherence has no unit",
    ),
    (_csv("f_hz,mag_db,mag_db,phase_deg"), r" line 1: two magnitude columns; each column appears once"),
    (_csv("f_hz,mag_db", [("1", "0")]), r" line 1: no phase column; the header needs frequency, magnitude and phase"),
    (_csv("f_hz,mag_db,phase_deg,γ²"), r" line 1: expected .*; column 'γ²' is no frequency"),
    (_csv("f_hz,mag_db,phase_deg", [("1", "abc", "0")]), r" line 2: magnitude='abc' is not a number"),
    (_csv("f_hz,mag_db,phase_deg", [("1", "٢٣", "0")]), r" line 2: magnitude='٢٣' is not an ASCII decimal number"),
    (_csv("f_hz;mag_db;phase_deg", [("1", "1,5", "0")], sep=";"), r" line 2: magnitude='1,5' is not a number"),
    (
        _csv("f_hz,mag_db,phase_deg", [("1", "nan", "0")]),
        r" line 2: magnitude='nan' is not allowed; values must be "
        r"finite",
    ),
    (_csv("f_hz,mag_db,phase_deg", [("1", "0", "-inf")]), r" line 2: phase='-inf' is not allowed"),
    (_csv("f_hz,mag_db,phase_deg", [("1", "0", "1e999")]), r" line 2: phase='1e999' overflows"),
    (
        _csv("f_hz,mag_db,phase_deg", [("2", "0", "0"), ("2", "0", "0")]),
        r" line 3: frequency=2\.0 is not greater "
        r"than the previous 2\.0",
    ),
    (_csv("f_hz,mag_db,phase_deg", [("-1", "0", "0")]), r" line 2: frequency=-1\.0 must be >= 0"),
    (
        _csv("f_hz,mag [rad/s/A],phase_deg", [("1", "-2", "0")]),
        r" line 2: magnitude=-2\.0 must be >= 0 \(a linear "
        r"magnitude\)",
    ),
    (_csv("f_hz,mag_db,phase_deg,coh", [("1", "0", "0", "1.5")]), r" line 2: coherence=1\.5 must lie in \[0, 1\]"),
    (
        _csv("f_hz,mag_db,phase_deg", [("1", "0", "0"), ("", "", ""), ("2", "0", "0")]),
        r" line 3: frequency='' is not a number",
    ),
    (_csv("f_hz,mag_db,phase_deg").replace("2,20,90\n", "\n"), r" line 3: blank line inside the data"),
    (
        _csv("f_hz,mag_db,phase_deg", [("1", "0")]),
        r" line 2: 2 fields, expected 3 \(frequency, magnitude, phase; "
        r"delimiter ','\)",
    ),
    (_csv("f_hz,mag_db,phase_deg", [("1", "7000", "0")]), r" line 2: magnitude 7000\.0 dB overflows"),
    (_csv("f_hz,mag_db,phase_deg", [("1", "x" * 2**20, "0")]), r" line 2: magnitude='x{40}' is not a number"),
    (b"PK\x03\x04\x14\x00\x00\x00", r": a zip archive \(a NumPy \.npz file\?\), not CSV text; an FRF file is"),
    (b"f_hz,mag_db,phase_deg\n1,\xff,0\n", r" line 2: not UTF-8 text"),
]


@pytest.mark.parametrize("text,rule", BAD)
def test_every_broken_rule_names_file_line_and_rule(tmp_path, text, rule):
    path = _write(tmp_path, text)
    with pytest.raises(DataError, match=re.escape(str(path)) + rule) as info:
        read_frf(path, **Q)
    assert "\n" not in str(info.value) and len(str(info.value)) < 400


# ---------------------------------------------------------------- fuzzing
_PIECES = st.sampled_from(
    [
        "f_hz,mag_db,phase_deg",
        "Frequency [Hz];Magnitude [dB];Phase [deg];Coherence",
        "1,2,3",
        "1;2;3;0.5",
        "-1,0,0",
        "1e999,0,0",
        "nan",
        "",
        "1,2",
        "٢,1,1",
        ",,",
        "#",
    ]
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lines=st.lists(_PIECES | st.text(max_size=20), max_size=10) | st.binary(max_size=300))
def test_only_drivefreq_errors_escape_the_magphase_reader(tmp_path, lines):
    content = lines if isinstance(lines, bytes) else "\n".join(lines).encode("utf-8", "surrogatepass")
    path = _write(tmp_path, content)
    for options in (Q, {}):
        try:
            read_frf(path, **options)
        except DrivefreqError as exc:
            assert "\n" not in str(exc)
