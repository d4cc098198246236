"""Validation helpers: each rule and its message."""

import numpy as np
import pytest

from drivefreq import DrivefreqError, ParameterError
from drivefreq import _validate as v


def test_accepted_values_are_returned_cleaned():
    assert v.positive("k", np.float32(2.0)) == 2.0 and isinstance(v.positive("k", 2), float)
    assert v.in_range("z", 0.5, 0, 1) == 0.5
    assert v.positive_int("n", np.int64(3)) == 3
    assert v.choice("m", "a", ("a", "b")) == "a"
    np.testing.assert_array_equal(v.frequencies_hz("f_hz", 5.0), [5.0])


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: v.real_scalar("x", None), r"x=None must be a real number"),
        (lambda: v.positive("k", 0.0, unit="N·m/rad"), r"k=0.0 must be finite and > 0 N·m/rad"),
        (lambda: v.nonnegative("b", -1.0), r"b=-1.0 must be finite and >= 0"),
        (lambda: v.in_range("z", 1.0, 0.0, 1.0, hi_open=True), r"z=1.0 must lie in \[0, 1\)"),
        (lambda: v.in_range("z", 0.0, 0.0, 1.0, lo_open=True), r"z=0.0 must lie in \(0, 1\]"),
        (lambda: v.positive_int("n", 2.5), r"n=2.5 must be an integer >= 1"),
        (lambda: v.positive_int("n", True), r"n=True must be an integer >= 1"),
        (lambda: v.positive_int("n", 1, minimum=2), r"n=1 must be an integer >= 2"),
        (lambda: v.frozen_array("a", ["x", "y"]), r"a must be an array of float values"),
        (lambda: v.frozen_array("a", [[1.0]]), r"a must be 1-dimensional, got shape \(1, 1\)"),
        (lambda: v.frozen_array("a", [1.0, np.inf]), r"a\[1\]=inf must be finite"),
        (lambda: v.frequencies_hz("f_hz", [1.0, -2.0]), r"f_hz\[1\]=-2.0 must be >= 0 Hz"),
        (lambda: v.choice("m", "c", ("a", "b")), r"m='c' must be one of 'a', 'b'"),
    ],
)
def test_each_rule_has_a_message_naming_value_and_rule(call, match):
    with pytest.raises(ParameterError, match=match):
        call()


def test_missing_templates_are_a_clear_error(tmp_path, monkeypatch):
    from drivefreq import _resources

    monkeypatch.setattr(_resources, "__file__", str(tmp_path / "pkg" / "_resources.py"))
    with pytest.raises(DrivefreqError, match="the report templates are missing"):
        _resources.templates_dir()
    monkeypatch.undo()
    with pytest.raises(DrivefreqError, match="template 'nope.j2' is missing"):
        _resources.read_template("nope.j2")
