"""Fuzz tests of every reader: whatever the bytes, only drivefreq's own error type escapes (issue 18).

Each reader gets valid files mutated (bytes inserted, deleted, replaced,
duplicated, flipped, the file cut) with tokens chosen to hit its rules —
separators, line ends (CR alone), byte-order marks, NaN and infinity
words, huge numbers, Unicode digits, NUL bytes — and, for the structured
formats, documents or arrays of every kind built from scratch. A reader
may accept the result or raise a :class:`~drivefreq.errors.DrivefreqError`;
any other exception (and, with ``filterwarnings = error``, any warning)
fails the test. The budget is fixed (``max_examples``, derandomized), so
the suite takes the same few seconds every run.
"""

from __future__ import annotations

import io
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import drivefreq as df
from drivefreq.errors import DrivefreqError
from drivefreq.measure import format_frf, format_magphase, parse_frf, parse_magphase

BUDGET = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
TOKENS = [
    b",",
    b";",
    b"\t",
    b"\n",
    b"\r",
    b"\r\n",
    b"#",
    b"# ",
    b":",
    b" ",
    b"\xef\xbb\xbf",
    b"\x00",
    b"\xff\xfe",
    b"nan",
    b"NaN",
    b"inf",
    b"-inf",
    b"1e309",
    b"1e-320",
    b"-0",
    b"0",
    b"1",
    b".",
    b"e",
    b"E+",
    b"-",
    b"_",
    "٢٣".encode(),
    "２".encode(),
    "\u00a0".encode(),
    b"9" * 400,
    b"1" * 50,
    b'"',
    b"[",
    b"]",
    b"{",
    b"}",
    b"=",
    b"    -1\n",
    b"\\",
    b"\x80",
]
_TMP = tempfile.TemporaryDirectory(prefix="drivefreq-fuzz-")


def _frf(coherence: bool = True) -> df.FRF:
    f = np.linspace(1.0, 50.0, 6)
    h = df.get_axis("base").model.frequency_response(f, output="motor-velocity", input="current").h
    return df.FRF(
        f_hz=f,
        h=h,
        std=0.03 * np.abs(h),
        coherence=np.full(6, 0.9) if coherence else None,
        n_averages=12,
        input="current",
        output="motor-velocity",
        metadata={"source": "fuzz"},
    )


def _recording() -> df.Recording:
    t = np.arange(64) / 100.0
    return df.Recording(
        channels={"i_cmd": np.sin(7 * t), "tach": np.cos(5 * t)},
        fs_hz=100.0,
        quantities={"i_cmd": "current", "tach": "motor-velocity"},
        metadata={"seed": "1"},
    )


def _bytes_of(writer, suffix: str, obj) -> bytes:
    path = Path(_TMP.name) / f"seed{suffix}"
    writer(obj, path)
    return path.read_bytes()


SEEDS = {
    "frf": format_frf(_frf()).encode(),
    "magphase": format_magphase(_frf()).encode(),
    ".csv": _bytes_of(df.write_recording, ".csv", _recording()),
    ".npz": _bytes_of(df.write_recording, ".npz", _recording()),
    ".mat": _bytes_of(df.write_recording, ".mat", _recording()),
    ".uff": _bytes_of(df.write_frf, ".uff", _frf(coherence=False)),
    "uff-recording": _bytes_of(df.write_recording, ".uff", _recording()),
    ".toml": b'[axes.gx]\nmodel = "two-inertia"\ncurrent_limit_a = 5\ninertia_motor = 2.0e-3\n'
    b"inertia_load = 1.5e-3\ndamping_motor = 0.02\ndamping_load = 0.0\nstiffness = 3.0\n"
    b'shaft_damping = 0.01\ntorque_constant = 0.9\ndescription = "gantry"\n',
}
SEEDS[".json"] = json.dumps(
    {
        "axes": {
            "gx": {
                "model": "two-inertia",
                "current_limit_a": 5,
                "inertia_motor": 2e-3,
                "inertia_load": 1.5e-3,
                "damping_motor": 0.02,
                "damping_load": 0.0,
                "stiffness": 3.0,
                "shaft_damping": 0.01,
                "torque_constant": 0.9,
            }
        }
    },
    indent=1,
).encode()


@st.composite
def mutated(draw: st.DrawFn, seed: bytes) -> bytes:
    """*seed* with 1-8 random edits (module docstring)."""
    data = bytearray(seed)
    for _ in range(draw(st.integers(1, 8))):
        op = draw(st.sampled_from(["insert", "delete", "replace", "cut", "duplicate", "flip"]))
        pos = draw(st.integers(0, len(data)))
        token = draw(st.sampled_from(TOKENS) | st.binary(min_size=1, max_size=6))
        if op == "insert":
            data[pos:pos] = token
        elif op == "delete":
            del data[pos : pos + draw(st.integers(1, 40))]
        elif op == "replace":
            data[pos : pos + len(token)] = token
        elif op == "cut":
            del data[pos:]
        elif op == "duplicate":
            n = draw(st.integers(1, 200))
            data[pos:pos] = data[pos : pos + n] * draw(st.integers(1, 5))
        elif data:
            i = min(pos, len(data) - 1)
            data[i] ^= 1 << draw(st.integers(0, 7))
    return bytes(data)


def _only_own_errors(read, *args, **kwargs) -> None:
    try:
        read(*args, **kwargs)
    except DrivefreqError:
        pass


def _file(content: bytes, suffix: str) -> Path:
    path = Path(_TMP.name) / f"input{suffix}"
    path.write_bytes(content)
    return path


# ------------------------------------------------------------------- FRFs
@BUDGET
@given(content=mutated(SEEDS["frf"]))
def test_frf_csv_reader_raises_only_drivefreq_errors(content):
    _only_own_errors(parse_frf, content, where="f.csv")
    _only_own_errors(df.read_frf, _file(content, ".csv"))


@BUDGET
@given(content=mutated(SEEDS["magphase"]))
def test_magnitude_phase_reader_raises_only_drivefreq_errors(content):
    _only_own_errors(parse_magphase, content, input_quantity="current", output_quantity="motor-velocity", where="m.csv")


@BUDGET
@given(content=mutated(SEEDS[".uff"]))
def test_uff_frf_reader_raises_only_drivefreq_errors(content):
    _only_own_errors(df.read_frf, _file(content, ".uff"))


# ------------------------------------------------------------- recordings
@BUDGET
@given(content=mutated(SEEDS[".csv"]))
def test_recording_csv_reader_raises_only_drivefreq_errors(content):
    _only_own_errors(df.read_recording, _file(content, ".csv"))


@pytest.mark.parametrize(
    "read,suffix",
    [(df.read_recording, ".npz"), (df.read_recording, ".mat"), (df.load_axes, ".toml"), (df.load_axes, ".json")],
)
@BUDGET
@given(data=st.data())
def test_binary_recording_and_axes_file_readers_raise_only_drivefreq_errors_on_damaged_files(read, suffix, data):
    content = data.draw(mutated(SEEDS[suffix]))
    _only_own_errors(read, _file(content, suffix))


@BUDGET
@given(content=mutated(SEEDS["uff-recording"]))
def test_recording_uff_reader_raises_only_drivefreq_errors(content):
    _only_own_errors(df.read_recording, _file(content, ".uff"))


_DTYPES = ["<f8", "<f4", "<i2", "|u1", "|b1", "<c16", "<U3", "|S2", "<M8[s]"]


@st.composite
def arrays(draw: st.DrawFn) -> np.ndarray:
    dtype = np.dtype(draw(st.sampled_from(_DTYPES)))
    shape = tuple(draw(st.lists(st.integers(0, 9), max_size=3)))
    n = int(np.prod(shape))
    raw = draw(st.binary(min_size=n * dtype.itemsize, max_size=n * dtype.itemsize))
    return np.frombuffer(raw, dtype=dtype).reshape(shape).copy()


_NAMES = st.sampled_from(["i_cmd", "tach", "t_s", "fs_hz", "fs", "drivefreq_metadata", "-neg", "x", "y2"])
_META = st.one_of(
    st.text(max_size=30),
    st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True) | st.text(max_size=5),
        lambda kids: st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=5), kids, max_size=3),
        max_leaves=12,
    ).map(json.dumps),
)


@BUDGET
@given(variables=st.dictionaries(_NAMES, arrays(), max_size=6), meta=_META, fs=st.floats(allow_nan=True))
def test_recording_npz_reader_raises_only_drivefreq_errors_on_any_variables(variables, meta, fs):
    buf = io.BytesIO()
    extra = {"drivefreq_metadata": np.array(meta)} if "drivefreq_metadata" not in variables else {}
    np.savez(buf, **{"fs_hz": np.float64(fs), **variables, **extra})
    _only_own_errors(df.read_recording, _file(buf.getvalue(), ".npz"))


@BUDGET
@given(
    variables=st.dictionaries(
        st.sampled_from(["i_cmd", "tach", "t_s", "fs", "x"]),
        arrays().filter(lambda a: a.dtype.kind in "fiubcU"),
        max_size=5,
    ),
    fs=st.floats(allow_nan=True),
)
def test_recording_mat_reader_raises_only_drivefreq_errors_on_any_variables(variables, fs):
    from scipy.io import savemat

    buf = io.BytesIO()
    savemat(buf, {"fs_hz": fs, **variables}, do_compression=bool(len(variables) % 2))
    _only_own_errors(df.read_recording, _file(buf.getvalue(), ".mat"))


# -------------------------------------------------------------- axes files
_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(min_value=-(10**30), max_value=10**30) | st.floats() | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=30,
)


@BUDGET
@given(
    doc=st.one_of(
        _JSON,
        st.fixed_dictionaries({"axes": _JSON}),
        st.fixed_dictionaries({"axes": st.dictionaries(st.text(max_size=8), _JSON, max_size=3)}),
        st.fixed_dictionaries(
            {
                "axes": st.fixed_dictionaries(
                    {
                        "gx": st.dictionaries(
                            st.sampled_from(
                                [
                                    "model",
                                    "stiffness",
                                    "k",
                                    "Jm",
                                    "inertia_motor",
                                    "current_limit_a",
                                    "description",
                                    "gear_ratio",
                                ]
                            ),
                            _JSON,
                            max_size=8,
                        )
                    }
                )
            }
        ),
    )
)
def test_axes_file_reader_raises_only_drivefreq_errors_on_any_document(doc):
    _only_own_errors(df.load_axes, _file(json.dumps(doc).encode(), ".json"))
