"""Axis presets and user parameter files."""

import json

import numpy as np
import pytest

from drivefreq import AXES, DataError, FirstOrderAxis, ParameterError, TwoInertiaDrive, get_axis, load_axes


def test_presets_cover_the_papers_axes():
    assert set(AXES) == {"base", "upper-arm", "forearm", "wrist-bend", "wrist-twist"}
    for name in ("base", "upper-arm", "forearm"):
        m = AXES[name].model
        assert isinstance(m, TwoInertiaDrive)
        tors = m.mode("torsional")
        # paper summary (B): 6.5-13 Hz without servo, damping ratios below 0.3
        assert 6.5 <= tors.f_hz <= 13.0 and tors.zeta < 0.3, name
    for name in ("wrist-bend", "wrist-twist"):
        assert isinstance(AXES[name].model, FirstOrderAxis)


def test_wrist_twist_pole_is_papers_74_4_rad_s():
    m = AXES["wrist-twist"].model
    f = m.factored("motor-velocity", "current")
    np.testing.assert_allclose(f.den_real, [74.4], rtol=1e-9)
    assert m.modes()[0].tau_s == pytest.approx(1 / 74.4)


def test_torque_limit_is_kt_times_current_limit():
    a = AXES["base"]
    assert a.torque_limit_nm == pytest.approx(a.model.torque_constant * a.current_limit_a)


def test_unknown_axis_lists_the_known_ones():
    with pytest.raises(ParameterError, match=r"axis='elbow' is not known; use one of base, upper-arm"):
        get_axis("elbow")


TOML = """
[axes.gantry-x]
model = "two-inertia"
description = "gantry x"
current_limit_a = 12
Jm = 2.0e-3
inertia_load = 1.5e-3
damping_motor = 0.02
damping_load = 0.0
k = 3.0
shaft_damping = 0.01
Kt = 0.9

[axes.spindle]
model = "first-order"
inertia_motor = 1e-4
inertia_load = 0
damping_motor = 1e-3
damping_load = 0
torque_constant = 0.2
"""


def test_toml_and_json_parameter_files_define_axes(tmp_path):
    p = tmp_path / "axes.toml"
    p.write_text(TOML)
    axes = load_axes(p)
    g = axes["gantry-x"]
    assert g.current_limit_a == 12.0 and g.description == "gantry x"
    assert g.model.inertia_motor == 2e-3 and g.model.stiffness == 3.0 and g.model.torque_constant == 0.9
    assert isinstance(axes["spindle"].model, FirstOrderAxis)
    assert get_axis("gantry-x", axes) is g
    j = tmp_path / "axes.json"
    j.write_text(
        json.dumps(
            {
                "axes": {
                    "gx": {
                        "model": "two-inertia",
                        "inertia_motor": 2e-3,
                        "inertia_load": 1.5e-3,
                        "damping_motor": 0.02,
                        "damping_load": 0.0,
                        "stiffness": 3.0,
                        "shaft_damping": 0.01,
                        "torque_constant": 0.9,
                    }
                }
            }
        )
    )
    gx = load_axes(j)["gx"]
    np.testing.assert_allclose(gx.model.response([1.0, 10.0]), g.model.response([1.0, 10.0]))


BASE = dict(
    model="two-inertia",
    inertia_motor=2e-3,
    inertia_load=1.5e-3,
    damping_motor=0.02,
    damping_load=0.0,
    stiffness=3.0,
    shaft_damping=0.01,
    torque_constant=0.9,
)


@pytest.mark.parametrize(
    "doc,match",
    [
        ({"axes": {"a": {**BASE, "stifness": 3.0}}}, r"axes.a.stifness is not a parameter of model 'two-inertia'"),
        (
            {"axes": {"a": {k: v for k, v in BASE.items() if k != "stiffness"}}},
            r"axes.a: missing parameter\(s\) stiffness",
        ),
        ({"axes": {"a": {**BASE, "stiffness": -1.0}}}, r"axes.a: stiffness=-1.0 must be finite and > 0"),
        ({"axes": {"a": {**BASE, "stiffness": "stiff"}}}, r"axes.a.stiffness='stiff' must be a number"),
        ({"axes": {"a": {**BASE, "k": 3.0}}}, r"axes.a.k sets 'stiffness', which is already set"),
        ({"axes": {"a": {**BASE, "model": "rigid"}}}, r"axes.a.model='rigid' is not a model"),
        ({"axes": {"a": {k: v for k, v in BASE.items() if k != "model"}}}, r"axes.a.model is missing"),
        ({"axes": {"a": {**BASE, "current_limit_a": 0}}}, r"axes.a.current_limit_a=0 must be a number > 0"),
        ({"axes": {"a": {**BASE, "description": 3}}}, r"axes.a.description must be a string"),
        ({"axes": {"a": 3}}, r"axes.a must be a table of parameters"),
        ({"axes": {"base": BASE}}, r"axes.base reuses the name of a built-in preset"),
        ({"axes": {}}, r"'axes' must be a non-empty table"),
        ({"axis": {}}, r"expected a top-level 'axes' table"),
        ({"axes": {"a": BASE}, "extra": 1}, r"unknown top-level key 'extra'"),
    ],
)
def test_bad_parameter_files_name_the_key(tmp_path, doc, match):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(DataError, match=match):
        load_axes(p)
    with pytest.raises(DataError, match=str(p).replace("\\", "\\\\")):
        load_axes(p)


def test_unreadable_parameter_files(tmp_path):
    with pytest.raises(DataError, match=r"no such parameter file"):
        load_axes(tmp_path / "missing.toml")
    with pytest.raises(DataError, match=r"is a directory"):
        load_axes(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text("[axes.a\nmodel = 1")
    with pytest.raises(DataError, match=r"bad.toml: invalid TOML: .*line 1"):
        load_axes(bad)
    badj = tmp_path / "bad.json"
    badj.write_text('{"axes":\n {"a": }}')
    with pytest.raises(DataError, match=r"bad.json line 2: invalid JSON"):
        load_axes(badj)
    other = tmp_path / "axes.yaml"
    other.write_text("axes: {}")
    with pytest.raises(DataError, match=r"must end in .toml or .json"):
        load_axes(other)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(DataError, match=r"not UTF-8 text"):
        load_axes(binary)
