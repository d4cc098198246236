"""FRF CSV format version 1 and recording files: round trips, every rule, and fuzzing."""

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivefreq import FRF, DataError, ParameterError
from drivefreq.measure import Recording, format_frf, parse_frf, read_frf, read_recording, write_frf, write_recording

ROOT = Path(__file__).resolve().parents[2]

GOOD = """# format: drivefreq-frf 1
# input: current
# output: motor-velocity
# n_averages: 127
# amplitude_pct: 20
f_hz,re,im,coherence
0.9765625,23.85,-8.004,0.992
1.953125,22.1,-12.5,0.995
"""


def _write(tmp_path, text, name="f.csv"):
    p = tmp_path / name
    p.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return p


def test_the_readme_example_reads(tmp_path):
    frf = read_frf(_write(tmp_path, GOOD))
    assert (frf.input, frf.output, frf.n_averages, frf.amplitude_pct) == ("current", "motor-velocity", 127, 20.0)
    np.testing.assert_array_equal(frf.h, [23.85 - 8.004j, 22.1 - 12.5j])
    np.testing.assert_array_equal(frf.coherence, [0.992, 0.995])
    assert dict(frf.metadata) == {} and frf.chain.header() == {"amplitude_pct": "20"}


def test_the_readme_documents_the_format_block_verbatim():
    readme = (ROOT / "docs" / "file-formats.md").read_text(encoding="utf-8")
    block = (
        "# format: drivefreq-frf 1\n"
        "# input: current            (current [A] | torque [N·m] | load-torque | wrist-force [N] | base-angle [rad])\n"
        "# output: motor-velocity    (motor-|load-|base- × velocity|angle|acceleration; wrist-acceleration; …)\n"
        "# n_averages: 127           (optional; needed to turn coherence into an uncertainty)\n"
        "# amplitude_pct: 20         (optional; excitation level in % of the current limit)\n"
        "f_hz,re,im,coherence\n"
        "0.9765625,23.85,-8.004,0.992\n"
    )
    assert block in readme


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@st.composite
def frfs(draw):
    n = draw(st.integers(1, 12))
    f = np.cumsum(draw(st.lists(st.floats(1e-6, 1e6), min_size=n, max_size=n)))
    f = np.unique(f)
    n = f.size
    re_ = draw(st.lists(finite, min_size=n, max_size=n))
    im_ = draw(st.lists(finite, min_size=n, max_size=n))
    coh = draw(st.none() | st.lists(st.floats(0, 1), min_size=n, max_size=n))
    std = draw(st.none() | st.lists(st.floats(0, 1e300), min_size=n, max_size=n))
    meta = draw(
        st.dictionaries(
            st.from_regex(r"[a-z][a-z0-9_.-]{0,8}", fullmatch=True).filter(
                lambda k: k not in ("format", "input", "output", "n_averages", "amplitude_pct")
            ),
            st.from_regex(r"[!-~]([ -~]{0,10}[!-~])?", fullmatch=True),
            max_size=3,
        )
    )
    return FRF(
        f_hz=f,
        h=np.array(re_) + 1j * np.array(im_),
        input=draw(st.sampled_from(["current", "wrist-force"])),
        output=draw(st.sampled_from(["motor-velocity", "load-angle", "wrist-acceleration"])),
        coherence=coh,
        std=std,
        n_averages=draw(st.none() | st.integers(1, 10**6)),
        metadata=meta,
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frf=frfs())
def test_write_then_read_gives_identical_values(frf, tmp_path_factory):
    path = write_frf(frf, tmp_path_factory.mktemp("rt") / "x.csv")
    back = read_frf(path)
    np.testing.assert_array_equal(back.f_hz, frf.f_hz)
    np.testing.assert_array_equal(back.h, frf.h)
    for name in ("coherence", "std"):
        a, b = getattr(back, name), getattr(frf, name)
        assert (a is None) == (b is None)
        if a is not None:
            np.testing.assert_array_equal(a, b)
    assert (back.input, back.output, back.n_averages) == (frf.input, frf.output, frf.n_averages)
    assert dict(back.metadata) == dict(frf.metadata)


def _bad(body_lines):
    return "\n".join(body_lines) + "\n"


HEAD = ["# format: drivefreq-frf 1", "# input: current", "# output: motor-velocity"]

BAD_FILES = [
    ("", r"empty file"),
    ("\n\n", r"empty file"),
    (_bad(["f_hz,re,im", "1,2,3"]), r"line 1: expected '# format: drivefreq-frf 1'"),
    (_bad(["# format: drivefreq-frf 2"] + HEAD[1:] + ["f_hz,re,im", "1,2,3"]), r"line 1: format version '2'"),
    (_bad(["# format: something-else"]), r"line 1: format 'something-else' is not an FRF file"),
    (_bad(HEAD + ["# hello world", "f_hz,re,im", "1,2,3"]), r"line 4: '# hello world' is not a '# key: value'"),
    (_bad(HEAD + ["# note:", "f_hz,re,im", "1,2,3"]), r"line 4: header 'note' has an empty value"),
    (_bad(HEAD + ["# input: torque", "f_hz,re,im", "1,2,3"]), r"line 4: header 'input' appears twice"),
    (_bad(HEAD), r"no column line after the header"),
    (_bad(HEAD + ["", "f_hz,re,im", "1,2,3"]), r"line 4: blank line; the column line must follow"),
    (
        _bad(HEAD + ["f_hz,im,re", "1,2,3"]),
        r"line 4: columns 'f_hz,im,re' are not f_hz,re,im followed by any of coherence, std, std_distortion in that order",
    ),
    (_bad(HEAD[:2] + ["f_hz,re,im", "1,2,3"]), r"missing header line '# output: \.\.\.'"),
    (_bad(HEAD[:1] + ["# input: voltage", HEAD[2], "f_hz,re,im", "1,2,3"]), r"line 2: input='voltage' is not a known"),
    (_bad(HEAD[:2] + ["# output: motor-speed", "f_hz,re,im", "1,2,3"]), r"line 3: output='motor-speed' is not a"),
    (_bad(HEAD + ["# n_averages: 2.5", "f_hz,re,im", "1,2,3"]), r"line 4: n_averages='2.5' must be an integer"),
    (_bad(HEAD + ["# n_averages: 0", "f_hz,re,im", "1,2,3"]), r"line 4: n_averages='0' must be an integer >= 1"),
    (
        _bad(HEAD + ["# amplitude_pct: -3", "f_hz,re,im", "1,2,3"]),
        r"line 4: amplitude_pct='-3' must be a finite number >= 0",
    ),
    (_bad(HEAD + ["f_hz,re,im"]), r"no data rows after the column line \(line 4\)"),
    (_bad(HEAD + ["f_hz,re,im", "1,2"]), r"line 5: 2 fields, expected 3"),
    (_bad(HEAD + ["f_hz,re,im", "1,abc,3"]), r"line 5: re='abc' is not a number"),
    (_bad(HEAD + ["f_hz,re,im", "1,nan,3"]), r"line 5: re='nan' is not allowed; values must be finite"),
    (_bad(HEAD + ["f_hz,re,im", "1,2,inf"]), r"line 5: im='inf' is not allowed"),
    (_bad(HEAD + ["f_hz,re,im", "1,2,1e999"]), r"line 5: im='1e999' overflows"),
    (_bad(HEAD + ["f_hz,re,im", "-1,2,3"]), r"line 5: f_hz=-1.0 must be >= 0"),
    (_bad(HEAD + ["f_hz,re,im", "2,2,3", "2,2,3"]), r"line 6: f_hz=2.0 is not greater than the previous 2.0"),
    (_bad(HEAD + ["f_hz,re,im", "2,2,3", "1,2,3"]), r"line 6: f_hz=1.0 is not greater than the previous 2.0"),
    (_bad(HEAD + ["f_hz,re,im,coherence", "1,2,3,1.5"]), r"line 5: coherence=1.5 must lie in \[0, 1\]"),
    (_bad(HEAD + ["f_hz,re,im,std", "1,2,3,-0.1"]), r"line 5: std=-0.1 must be >= 0"),
    (_bad(HEAD + ["f_hz,re,im", "1,2,3", "", "2,2,3"]), r"line 6: blank line inside the data"),
    (_bad(HEAD + ["f_hz,re,im", "1,2,3", "# late: x"]), r"line 6: header lines must come before"),
    (b"# format: drivefreq-frf 1\n# input: \xff\n", r"line 2: not UTF-8 text"),
    # binary files given where CSV text is expected are named, not decoded
    (b"PK\x03\x04\x14\x00\x00\x00", r": a zip archive \(a NumPy \.npz file\?\), not CSV text; an FRF file is"),
    (b"MATLAB 5.0 MAT-file, Platform: posix", r": a MATLAB \.mat file, not CSV text"),
    (b"\x93NUMPY\x01\x00", r": a NumPy \.npy file, not CSV text"),
    (b"\x89HDF\r\n\x1a\n\x00", r": an HDF5 file \(a MATLAB v7\.3 \.mat file\?\), not CSV text"),
]


@pytest.mark.parametrize("text,rule", BAD_FILES)
def test_every_broken_rule_names_file_line_and_rule(tmp_path, text, rule):
    path = _write(tmp_path, text)
    with pytest.raises(DataError, match=re.escape(str(path)) + r".*" + rule):
        read_frf(path)


def test_missing_and_directory_files_are_data_errors(tmp_path):
    with pytest.raises(DataError, match="no such FRF file"):
        read_frf(tmp_path / "nope.csv")
    with pytest.raises(DataError, match="is a directory"):
        read_frf(tmp_path)


def test_crlf_files_and_trailing_blank_lines_read():
    frf = parse_frf(GOOD.replace("\n", "\r\n") + "\r\n\r\n")
    assert len(frf) == 2


def test_writer_refuses_metadata_that_would_not_read_back():
    frf = FRF(f_hz=[1.0], h=[1.0], metadata={"note": "two\nlines"})
    with pytest.raises(ParameterError, match="single line"):
        format_frf(frf)
    with pytest.raises(ParameterError, match="letters, digits"):
        format_frf(FRF(f_hz=[1.0], h=[1.0], metadata={"bad key": "x"}))
    with pytest.raises(ParameterError, match="reserved"):
        format_frf(FRF(f_hz=[1.0], h=[1.0], metadata={"input": "x"}))
    with pytest.raises(ParameterError, match="needs an FRF"):
        format_frf("not an frf")


# ---------------------------------------------------------------- recordings
def _recording():
    rng = np.random.default_rng(0)
    chans = {"i_cmd": rng.standard_normal(50), "tach": rng.standard_normal(50) * 10}
    chans["tach"][7] = np.nan
    return Recording(
        channels=chans,
        fs_hz=2500.0,
        quantities={"i_cmd": "current", "tach": "motor-velocity"},
        metadata={"seed": "3"},
        source="test",
    )


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".mat"])
def test_recordings_round_trip_in_every_format(tmp_path, suffix):
    rec = _recording()
    back = read_recording(write_recording(rec, tmp_path / f"r{suffix}"))
    assert back.names == rec.names and back.fs_hz == rec.fs_hz
    for name in rec.names:
        np.testing.assert_array_equal(back.channels[name], rec.channels[name])  # NaN dropouts kept
    assert dict(back.quantities) == dict(rec.quantities)
    assert back.metadata["seed"] == "3"


def test_csv_recording_with_time_column_and_dropouts(tmp_path):
    text = "t_s,a,b\n0,1,2\n0.001,,3\n0.002,nan,4\n0.003,4,5\n"
    rec = read_recording(_write(tmp_path, text))
    assert rec.fs_hz == pytest.approx(1000.0)
    np.testing.assert_array_equal(np.isnan(rec.channel("a")), [False, True, True, False])
    np.testing.assert_array_equal(rec.channel("-b"), [-2, -3, -4, -5])
    q = rec.quality()
    assert q["a"].missing.tolist() == [1, 2]


def test_csv_recording_needs_a_sample_rate(tmp_path):
    with pytest.raises(DataError, match="no sample rate"):
        read_recording(_write(tmp_path, "a,b\n1,2\n3,4\n"))
    rec = read_recording(_write(tmp_path, "a,b\n1,2\n3,4\n"), fs_hz=100.0)
    assert rec.fs_hz == 100.0


def test_sample_rates_must_agree(tmp_path):
    with pytest.raises(DataError, match="must agree within 0.1 %"):
        read_recording(_write(tmp_path, "t_s,a\n0,1\n0.01,2\n0.02,3\n"), fs_hz=50.0)


@pytest.mark.parametrize(
    "text,rule",
    [
        ("", r"empty file"),
        ("t_s,a\n0,1\n0.001,2\n0.0035,3\n", r"line 3: t_s=0.001 is 0.429 sample periods off.*not uniformly sampled"),
        ("t_s,a\n0,1\n,2\n", r"line 3: t_s has missing time stamps"),
        ("t_s,a\n0,1\n0,2\n", r"t_s must increase"),
        ("a,a\n1,2\n", r"line 1: channel name 'a' appears twice"),
        ("a,-b\n1,2\n", r"line 1: channel name '-b' must be non-empty text"),
        ("a,b\n1,2\n3\n", r"line 3: 1 fields, expected 2"),
        ("a,b\n1,x\n", r"line 2: b='x' is not a number"),
        ("a,b\n1,inf\n", r"line 2: b='inf' is not allowed"),
        ("# fs_hz: -3\na\n1\n2\n", r"line 1: fs_hz='-3' must be > 0"),
        ("# format: other 1\na\n1\n2\n", r"line 1: format 'other 1' is not supported"),
        ("# quantity.a: speed\na\n1\n2\n", r"line 1: quantity=.*'speed' is not a known"),
        ("# quantity.c: current\na\n1\n2\n", r"header 'quantity.c' names no channel"),
        ("# fs_hz: 10\n", r"line 2: expected a row of channel names"),
        ("a\n1\n", r"at least 2 data rows"),
        ("t_s\n0\n1\n", r"no channels besides t_s"),
        (b"PK\x03\x04\x14\x00", r": a zip archive .*not CSV text; give the file its own suffix \(\.npz or \.mat\)"),
    ],
)
def test_csv_recording_errors_name_file_line_and_rule(tmp_path, text, rule):
    path = _write(tmp_path, text)
    with pytest.raises(DataError, match=re.escape(str(path)) + r".*" + rule):
        read_recording(path)


def test_unknown_suffix_and_broken_binaries_are_data_errors(tmp_path):
    with pytest.raises(DataError, match="must end in .csv, .npz or .mat"):
        read_recording(_write(tmp_path, "a\n1\n", "r.txt"))
    with pytest.raises(DataError, match="not an .npz file"):
        read_recording(_write(tmp_path, b"garbage", "r.npz"))
    with pytest.raises(DataError, match="not a readable .npz file"):
        read_recording(_write(tmp_path, b"PK\x03\x04garbage", "r.npz"))
    with pytest.raises(DataError, match="not a MATLAB v5/v6/v7"):
        read_recording(_write(tmp_path, b"garbage", "r.mat"))
    with pytest.raises(DataError, match="v7.3"):
        read_recording(_write(tmp_path, b"MATLAB 7.3 MAT-file" + b" " * 200, "r.mat"))
    with pytest.raises(DataError, match="no endian indicator"):
        read_recording(_write(tmp_path, b"MATLAB 5.0 MAT-file".ljust(128, b" ") + b"\x01" * 40, "r.mat"))
    # structurally sound, but the first matrix claims 3 values and holds 1: scipy's own error
    import struct

    raw = bytearray(write_recording(_recording(), tmp_path / "ok.mat").read_bytes())
    dims = 128 + 8 + 16 + 8  # the first matrix's dimensions (after its flags)
    assert struct.unpack("<ii", raw[dims : dims + 8]) == (1, 1)
    raw[dims : dims + 4] = struct.pack("<i", 3)
    with pytest.raises(DataError, match="not a readable .mat file"):
        read_recording(_write(tmp_path, bytes(raw), "r.mat"))


def test_npz_channels_are_the_longest_vectors_and_fs_comes_from_a_scalar(tmp_path):
    p = tmp_path / "r.npz"
    np.savez(p, fs=np.array(100.0), x=np.arange(10.0), y=np.ones((10, 1)), short=np.arange(3.0), m=np.eye(3))
    rec = read_recording(p)
    assert rec.names == ("x", "y") and rec.fs_hz == 100.0
    assert rec.metadata["ignored_variables"] == "m,short"
    np.savez(p, x=np.arange(10.0), fs_hz=np.array(-1.0))
    with pytest.raises(DataError, match="must be a sample rate > 0"):
        read_recording(p)
    np.savez(p, m=np.eye(3))
    with pytest.raises(DataError, match="no numeric vector"):
        read_recording(p)


def test_writer_rejects_names_the_formats_cannot_hold(tmp_path):
    rec = Recording(channels={"fs": [1.0, 2.0]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="reserved in recording files"):
        write_recording(rec, tmp_path / "r.csv")
    rec = Recording(channels={"2x": [1.0, 2.0]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="not a MATLAB variable name"):
        write_recording(rec, tmp_path / "r.mat")
    with pytest.raises(ParameterError, match="not '.txt'"):
        write_recording(rec, tmp_path / "r.txt")


def test_recording_rules():
    with pytest.raises(ParameterError, match="non-empty mapping"):
        Recording(channels={}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="leading '-'"):
        Recording(channels={"-a": [1.0, 2.0]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="has 3 samples, the others 2"):
        Recording(channels={"a": [1.0, 2.0], "b": [1.0, 2.0, 3.0]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="at least 2 samples"):
        Recording(channels={"a": [1.0]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="must be finite"):
        Recording(channels={"a": [1.0, np.inf]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="not in the recording"):
        Recording(channels={"a": [1.0, 2.0]}, fs_hz=1.0, quantities={"b": "current"})
    rec = Recording(channels={"a": [1.0, 2.0, 3.0]}, fs_hz=1.0)
    with pytest.raises(DataError, match="no channel 'z'; the recording has a"):
        rec.channel("z")
    with pytest.raises(ParameterError, match="must satisfy 0 <= start < stop <= 3"):
        rec.select(2, 2)
    np.testing.assert_array_equal(rec.select(1).channel("a"), [2.0, 3.0])


# -------------------------------------------------------------------- fuzzing
_SUFFIXES = [".csv", ".npz", ".mat"]


@settings(
    max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
)
@given(data=st.one_of(st.binary(max_size=600), st.text(max_size=600).map(lambda s: s.encode("utf-8", "replace"))))
def test_readers_raise_only_data_errors_on_arbitrary_bytes(tmp_path, data):
    for reader, name in [(read_frf, "f.csv")] + [(read_recording, "r" + s) for s in _SUFFIXES]:
        path = tmp_path / name
        path.write_bytes(data)
        try:
            reader(path)
        except DataError:
            pass


_PIECES = st.sampled_from(
    [
        "# format: drivefreq-frf 1",
        "# input: current",
        "# output: motor-velocity",
        "# n_averages: 3",
        "# fs_hz: 10",
        "t_s,a,b",
        "f_hz,re,im",
        "f_hz,re,im,coherence,std",
        "1,2,3",
        "0,1e-3,2",
        "2,3,4,0.5,1",
        "nan,,",
        "# quantity.a: current",
        "a,b",
        "",
        ",",
    ]
)


@settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(lines=st.lists(st.one_of(_PIECES, st.text(max_size=20)), max_size=12))
def test_readers_raise_only_data_errors_on_almost_valid_text(tmp_path, lines):
    data = "\n".join(lines).encode("utf-8")
    for reader, name in ((read_frf, "f.csv"), (read_recording, "r.csv")):
        path = tmp_path / name
        path.write_bytes(data)
        try:
            reader(path)
        except DataError:
            pass


@settings(max_examples=60, deadline=3000, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, 4000), flip=st.integers(0, 4000), byte=st.integers(0, 255))
def test_readers_raise_only_data_errors_on_damaged_binaries(tmp_path, cut, flip, byte):
    rec = _recording()
    for suffix in (".npz", ".mat"):
        good = write_recording(rec, tmp_path / f"good{suffix}").read_bytes()
        bad = bytearray(good[: max(cut, 1)])
        if bad:
            bad[flip % len(bad)] = byte
        path = tmp_path / f"bad{suffix}"
        path.write_bytes(bytes(bad))
        try:
            read_recording(path)
        except DataError:
            pass


def _first_matrix_data_tag(raw: bytes) -> int:
    """Byte offset of the data part's tag in the first matrix of an uncompressed little-endian MAT file."""
    import struct

    pos = 128 + 8  # inside the first miMATRIX element
    for _ in range(3):  # flags, dimensions, name
        word, count = struct.unpack("<II", raw[pos : pos + 8])
        pos += 8 if word >> 16 else 8 + (count + 7) // 8 * 8
    return pos


@pytest.mark.parametrize("bad_type", [147, 44297, 0])
def test_damaged_mat_tags_are_data_errors_not_crashes(tmp_path, bad_type):
    # scipy.io.loadmat dies with a segmentation fault on these (found by the fuzz test above)
    import struct

    raw = bytearray(write_recording(_recording(), tmp_path / "r.mat").read_bytes())
    pos = _first_matrix_data_tag(bytes(raw))
    raw[pos : pos + 4] = struct.pack("<I", bad_type)
    (tmp_path / "bad.mat").write_bytes(bytes(raw))
    with pytest.raises(DataError, match=r"bad\.mat.*(unknown data type|needs 1 numeric data part)"):
        read_recording(tmp_path / "bad.mat")


def test_complex_flag_without_imaginary_part_is_a_data_error(tmp_path):
    import struct

    raw = bytearray(write_recording(_recording(), tmp_path / "r.mat").read_bytes())
    flags = 128 + 8 + 8  # the first matrix's array-flags word
    word = struct.unpack("<I", raw[flags : flags + 4])[0] | 0x0800
    raw[flags : flags + 4] = struct.pack("<I", word)
    (tmp_path / "bad.mat").write_bytes(bytes(raw))
    with pytest.raises(DataError, match="needs 2 numeric data part"):
        read_recording(tmp_path / "bad.mat")
