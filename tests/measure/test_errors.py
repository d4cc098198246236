"""The remaining rejections of drivefreq.measure, each with its message (one test per rule)."""

import struct
import zlib
from dataclasses import dataclass

import numpy as np
import pytest

import drivefreq as df
from drivefreq import DataError, ParameterError
from drivefreq.measure import (
    CurrentSensor,
    Excitation,
    Recording,
    Rig,
    Tachometer,
    _matcheck,
    read_recording,
    write_recording,
)
from drivefreq.measure.pipeline import resolve_quantity
from drivefreq.models.effects import Effect

control = pytest.importorskip("control")
BASE = df.get_axis("base").model


def test_arrays_must_be_one_dimensional_nonempty_floats():
    with pytest.raises(ParameterError, match="must be an array of float values"):
        Recording(channels={"a": ["x", "y"]}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="must be 1-dimensional"):
        Recording(channels={"a": np.ones((2, 2))}, fs_hz=1.0)
    with pytest.raises(ParameterError, match="must not be empty"):
        Excitation(kind="random", values=[], fs_hz=1.0)


def test_channel_spec_must_be_a_name():
    with pytest.raises(ParameterError, match="must be a channel name"):
        Recording.split_sign("  ")


def test_quality_report_lookup_of_an_unknown_channel():
    rep = Recording(channels={"a": [1.0, 2.0, 3.0]}, fs_hz=1.0).quality()
    with pytest.raises(KeyError):
        rep["b"]


def test_input_quantity_is_checked():
    rec = Recording(channels={"a": [1.0, 2.0]}, fs_hz=1.0)
    assert resolve_quantity(rec, "a", "torque", role="input") == "torque"
    with pytest.raises(ParameterError, match="input_quantity='volt'"):
        resolve_quantity(rec, "a", "volt", role="input")


@dataclass(frozen=True, kw_only=True, eq=False)
class _Backlash(Effect):
    gap: float = 0.1
    name = "backlash"


def test_effects_without_rational_form_are_refused():
    with pytest.raises(ParameterError, match="effect 'backlash' has no rational form"):
        Rig(plant=BASE, hidden=(_Backlash(),))


def test_python_control_systems_need_named_inputs_and_matching_outputs():
    two_in = control.ss(
        np.array([[-1.0]]), np.array([[1.0, 1.0]]), np.array([[1.0]]), np.zeros((1, 2)), outputs=["motor-velocity"]
    )
    with pytest.raises(ParameterError, match="name one 'current'"):
        Rig(plant=two_in)
    with pytest.raises(ParameterError, match="plant_outputs names 2 outputs, the system has 1"):
        Rig(plant=control.tf([1.0], [1.0, 1.0]), plant_outputs=("motor-velocity", "load-velocity"))


def test_a_plant_current_output_is_the_measured_current():
    # a linear plant that models its own current (here: a first-order current loop)
    a = np.array([[-100.0, 0.0], [1.0, -2.0]])
    sys_ = control.ss(
        a,
        np.array([[100.0], [0.0]]),
        np.eye(2),
        np.zeros((2, 1)),
        inputs=["current"],
        outputs=["current", "motor-velocity"],
    )
    exc = Excitation(kind="random", values=np.ones(400), fs_hz=1000.0)
    rec = Rig(plant=sys_, sensors=(CurrentSensor(),)).run(exc, rng=0)
    np.testing.assert_allclose(rec.channel("i_meas")[-1], 1.0, rtol=1e-9)  # settled
    assert rec.channel("i_meas")[5] < 0.5  # lags the command

    class _Limited:
        outputs = ("motor-velocity", "current")

        def simulate(self, current_a, *, fs_hz):
            i = np.clip(current_a, -0.5, 0.5)
            return {"motor-velocity": 2.0 * i, "current": i}

    rec = Rig(plant=_Limited(), sensors=(CurrentSensor(), Tachometer())).run(exc, rng=0)
    np.testing.assert_allclose(rec.channel("i_meas"), 0.5)


def test_recording_files_reject_bad_names_and_metadata(tmp_path):
    p = tmp_path / "r.npz"
    np.savez(p, **{" a": np.arange(3.0)}, fs=np.array(1.0))
    with pytest.raises(DataError, match=r"r\.npz: channel name ' a' must be non-empty"):
        read_recording(p)
    np.savez(p, **{"-x": np.arange(3.0)}, fs=np.array(1.0))
    with pytest.raises(DataError, match="channel name '-x' must not start with '-'"):
        read_recording(p)
    csv = tmp_path / "r.csv"
    csv.write_text("# quantity.t_s: current\nt_s,a\n0,1\n1,2\n")
    with pytest.raises(DataError, match="t_s holds time stamps; it has no quantity"):
        read_recording(csv)
    with pytest.raises(ParameterError, match="needs a Recording"):
        write_recording("x", tmp_path / "w.csv")
    rec = Recording(channels={"a": [1.0, 2.0]}, fs_hz=1.0, metadata={"format": "x"})
    with pytest.raises(ParameterError, match="metadata key 'format' is reserved"):
        write_recording(rec, tmp_path / "w.csv")


# ------------------------------------------------ MAT structure check, rule by rule
def _el(mtype: int, payload: bytes) -> bytes:
    return struct.pack("<II", mtype, len(payload)) + payload + b"\0" * ((-len(payload)) % 8)


def _matrix(cls: int, dims=(1, 1), parts=(), *, name=b"x", flags=0) -> bytes:
    body = _el(6, struct.pack("<II", cls | (flags << 8), 0)) + _el(5, struct.pack(f"<{len(dims)}i", *dims))
    body += _el(1, name) + b"".join(parts)
    return _el(14, body)


def _file(*elements: bytes) -> bytes:
    return b"MATLAB 5.0 MAT-file, test".ljust(124, b" ") + b"\x00\x01IM" + b"".join(elements)


DOUBLE = _el(9, struct.pack("<d", 1.0))

MAT_CASES = [
    (b"MATLAB 5.0 MAT-file", "shorter than its 128-byte header"),
    (_file(_matrix(6, parts=[DOUBLE]))[:126] + b"XX", "no endian indicator"),
    (_file(_matrix(6, parts=[DOUBLE]))[:-4], "claims"),
    (_file(b"\x0e\x00\x00\x00"), "truncated element tag"),
    (_file(struct.pack("<I", (8 << 16) | 9) + b"\0" * 4), "bad small element"),
    (_file(_el(9, struct.pack("<d", 1.0))), "is not a matrix"),
    (_file(_el(15, b"not zlib at all")), "does not decompress"),
    (_file(_el(14, _el(6, b"\0" * 8) + _el(15, b"x"))), "compressed element inside a matrix"),
    (_file(_el(14, _el(9, b"\0" * 8))), "does not start with its array flags"),
    (_file(_matrix(40, parts=[DOUBLE])), "unknown class 40"),
    (_file(_el(14, _el(6, struct.pack("<II", 6, 0)) + _el(9, b"\0" * 8))), "no valid dimensions and name"),
    (_file(_matrix(6, dims=(-1, 1), parts=[DOUBLE])), "negative dimension -1"),
    (_file(_matrix(6, dims=(1000, 1000), parts=[DOUBLE])), "claims 1000000 elements"),
    (_file(_matrix(6, parts=[DOUBLE, DOUBLE])), "needs 1 numeric data part"),
    (_file(_matrix(6, parts=[DOUBLE], flags=0x08)), "needs 2 numeric data part"),
    (_file(_matrix(5, dims=(3, 3), parts=[DOUBLE])), "sparse"),
    (_file(_matrix(3, parts=[])), "has no class name"),
    (_file(_matrix(2, parts=[DOUBLE])), "has no field names"),
    (_file(_matrix(2, parts=[_el(5, struct.pack("<i", 0)), _el(1, b"ab")])), "bad field name length 0"),
    (_file(_matrix(1, dims=(1, 2), parts=[_matrix(6, parts=[DOUBLE])])), "needs 2 nested matrices, has 1"),
]


@pytest.mark.parametrize("raw,rule", MAT_CASES)
def test_mat_structure_check_names_the_rule(raw, rule):
    with pytest.raises(DataError, match=rule):
        _matcheck.check_mat_v5(raw, "t.mat")


def test_mat_structure_check_accepts_what_scipy_writes(tmp_path):
    from scipy.io import savemat

    for compress in (False, True):
        savemat(
            tmp_path / "s.mat",
            {
                "a": np.arange(5.0),
                "c": np.array([1.0, "ab"], dtype=object),
                "t": "text",
                "s": {"x": 1.0, "y": "z"},
                "z": np.array([1 + 2j]),
            },
            do_compression=compress,
        )
        _matcheck.check_mat_v5((tmp_path / "s.mat").read_bytes(), "s.mat")
    # a minimal hand-made file passes as well (the cases above differ from it in one rule each)
    _matcheck.check_mat_v5(_file(_matrix(6, parts=[DOUBLE])), "t.mat")


def test_mat_structure_check_limits_inflation_and_depth(monkeypatch):
    monkeypatch.setattr(_matcheck, "MAX_INFLATED_BYTES", 10)
    with pytest.raises(DataError, match="inflates beyond 10 bytes"):
        _matcheck.check_mat_v5(_file(_el(15, zlib.compress(_matrix(6, parts=[DOUBLE])))), "t.mat")
    monkeypatch.setattr(_matcheck, "_MAX_DEPTH", 1)
    nested = _matrix(1, dims=(1, 1), parts=[_matrix(1, dims=(1, 1), parts=[_matrix(6, parts=[DOUBLE])])])
    with pytest.raises(DataError, match="nested deeper than 1"):
        _matcheck.check_mat_v5(_file(nested), "t.mat")


def test_mat_structure_check_details():
    ok = _matrix(6, parts=[DOUBLE])
    _matcheck.check_mat_v5(_file(ok, b"\0" * 16), "t.mat")  # zero padding at the end
    _matcheck.check_mat_v5(_file(_el(14, b"")), "t.mat")  # an empty matrix element
    fields = [_el(5, struct.pack("<i", 4)), _el(1, b"ab\0\0"), _matrix(6, parts=[DOUBLE])]
    _matcheck.check_mat_v5(_file(_matrix(3, parts=[_el(1, b"cls")] + fields)), "t.mat")  # an object
    inner = _el(15, zlib.compress(ok))
    with pytest.raises(DataError, match="compressed element inside a matrix"):
        _matcheck.check_mat_v5(_file(_el(15, zlib.compress(inner))), "t.mat")
