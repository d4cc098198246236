"""`drivefreq model --model four-dof|sway-yaw` (text and JSON)."""

from __future__ import annotations

import json

import pytest

from drivefreq import FOREARM_SWAY_YAW, base_four_dof
from drivefreq.cli import main

SCHEMA_KEYS = {"axis", "model", "parameters", "transfer_functions", "modes"}


def run_json(capsys, *args):
    code = main(["model", *args, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err == ""
    return json.loads(out)


def test_four_dof_json_follows_the_schema(capsys):
    doc = run_json(capsys, "--axis", "base", "--model", "four-dof")
    assert set(doc) >= SCHEMA_KEYS
    assert doc["axis"] == "base" and doc["model"] == "four-dof"
    assert all(isinstance(v, float) for v in doc["parameters"].values())
    assert doc["parameters"] == pytest.approx(base_four_dof().parameters(), rel=1e-15)
    for key in ("wm/ic", "wl/ic", "aw/fw"):
        tf = doc["transfer_functions"][key]
        assert isinstance(tf["factored"], str) and isinstance(tf["dc_gain"], float)
    # DC gain of the collocated mobility: Kt/(Bm+Bl) = 26.7 (eq. 3)
    assert doc["transfer_functions"]["wm/ic"]["dc_gain"] == pytest.approx(26.7, rel=0.01)
    names = [m["name"] for m in doc["modes"]]
    assert names == ["rigid-body", "torsional", "sway", "yaw"]
    for m in doc["modes"]:
        assert {"name", "f_hz", "zeta", "tau_s", "shape"} <= set(m)
    expected = {m.name: m.f_hz for m in base_four_dof().modes()}
    assert {m["name"]: m["f_hz"] for m in doc["modes"][1:]} == pytest.approx(
        {k: expected[k] for k in ("torsional", "sway", "yaw")}, rel=1e-12
    )
    assert doc["modes"][0]["f_hz"] is None and doc["modes"][0]["tau_s"] > 0


def test_sway_yaw_json_has_paper_values(capsys):
    doc = run_json(capsys, "--axis", "base", "--model", "sway-yaw")
    assert set(doc) >= SCHEMA_KEYS
    assert doc["model"] == "sway-yaw"
    assert doc["nondimensional"] == pytest.approx(FOREARM_SWAY_YAW.symbols(), rel=1e-12)
    modes = {m["name"]: m for m in doc["modes"]}
    # the paper's 0.9 / 2.7 (see test_sway_yaw for the tolerance) and shapes +1.61 / -0.585
    assert modes["sway"]["f_nondimensional"] == pytest.approx(0.9, rel=2e-4)
    assert modes["yaw"]["f_nondimensional"] == pytest.approx(2.7, rel=2e-4)
    assert modes["sway"]["shape"][0] == pytest.approx(1.61, abs=0.005)
    assert modes["yaw"]["shape"][0] == pytest.approx(-0.585, abs=0.0005)
    assert doc["transfer_functions"]["yaw/thb"]["dc_gain"] == pytest.approx(1.0, rel=1e-12)
    assert doc["transfer_functions"]["sway/thb"]["dc_gain"] == 0.0


@pytest.mark.parametrize("model", ["four-dof", "sway-yaw"])
def test_text_output_lists_parameters_transfer_functions_and_modes(capsys, model):
    code = main(["model", "--axis", "base", "--model", model])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    assert f"axis base: {model} model" in out
    assert "stiffness_torsional" in out and "sway " in out and "yaw " in out
    assert "shape (" in out
    if model == "four-dof":
        assert "torsional" in out and "wm/ic" in out and "(base held fixed)" in out
    else:
        assert "nondimensional" in out and "cbar 0.5" in out


@pytest.mark.parametrize("axis", ["upper-arm", "forearm", "wrist-bend"])
@pytest.mark.parametrize("model", ["four-dof", "sway-yaw"])
def test_axes_without_a_structural_preset_exit_2_with_one_line(capsys, axis, model):
    code = main(["model", "--axis", axis, "--model", model])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert f"axis '{axis}' has no four-DOF/sway-yaw preset; only base has one" in err


def test_user_axis_has_no_structural_preset(capsys, tmp_path):
    path = tmp_path / "axes.toml"
    path.write_text(
        "[axes.gantry]\nmodel = 'two-inertia'\ninertia_motor = 1e-3\ninertia_load = 1e-3\n"
        "damping_motor = 0.02\ndamping_load = 0.0\nstiffness = 2.0\nshaft_damping = 0.01\n"
        "torque_constant = 1.0\n",
        encoding="utf-8",
    )
    code = main(["model", "--axis", "gantry", "--model", "four-dof", "--axes-file", str(path)])
    _, err = capsys.readouterr()
    assert code == 2 and "axis 'gantry' has no four-DOF/sway-yaw preset" in err
