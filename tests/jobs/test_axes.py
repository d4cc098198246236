"""jobs.axes: the one place that maps an axis and a structure name to a model."""

from __future__ import annotations

import numpy as np
import pytest

import drivefreq as df
from drivefreq.errors import ParameterError
from drivefreq.jobs import axis_lines, axis_model, linear_effects, resolve_axis
from drivefreq.jobs.axes import nonlinear_model, nonlinear_preset, structural_models
from drivefreq.models import FOREARM_SWAY_YAW, TimeDelay, base_four_dof

BASE = df.get_axis("base")


def test_the_axis_own_structure_is_its_model():
    assert axis_model(BASE) is BASE.model
    assert axis_model(BASE, "two-inertia") is BASE.model


def test_first_order_of_a_resonant_axis_is_the_rigid_body_of_eq_4():
    # closed form: Kt / ((Jm + Jl)·s + Bm + Bl), the inertias and dampings of eq. 2 lumped
    m = BASE.model
    f = np.array([0.3, 3.0, 30.0])
    s = 2j * np.pi * f
    expected = m.torque_constant / ((m.inertia_motor + m.inertia_load) * s + m.damping_motor + m.damping_load)
    got = axis_model(BASE, "first-order").frequency_response(f, output="motor-velocity").h
    np.testing.assert_allclose(got, expected, rtol=1e-12)  # the same rational function: roundoff only


def test_four_dof_and_sway_yaw_are_the_base_presets():
    assert axis_model(BASE, "four-dof").parameters() == base_four_dof().parameters()
    assert axis_model(BASE, "sway-yaw").parameters() == base_four_dof().forearm.parameters()


def test_a_structure_an_axis_does_not_have_is_an_error_naming_the_parameter():
    with pytest.raises(
        ParameterError,
        match="model='two-inertia' does not fit axis 'wrist-twist', a first-order axis: it needs a resonant axis",
    ) as info:
        axis_model(df.get_axis("wrist-twist"), "two-inertia")
    assert info.value.parameter == "model"
    with pytest.raises(ParameterError, match="model='three-inertia' must be one of 'two-inertia'"):
        axis_model(BASE, "three-inertia")
    with pytest.raises(ParameterError, match="axis 'upper-arm' has no four-DOF/sway-yaw preset"):
        axis_model(df.get_axis("upper-arm"), "sway-yaw")


def test_structural_models_and_nonlinear_preset_exist_for_the_base_axis_only():
    sway_yaw, four_dof = structural_models(BASE)
    assert sway_yaw is FOREARM_SWAY_YAW and four_dof.parameters() == base_four_dof().parameters()
    assert structural_models(df.get_axis("forearm")) == (None, None)
    assert nonlinear_preset(BASE).name == "base" and nonlinear_preset(df.get_axis("wrist-bend")) is None
    assert nonlinear_model("base") is nonlinear_preset(BASE).drive
    assert nonlinear_model("base", closed_loop=True) is nonlinear_preset(BASE).servo
    with pytest.raises(ParameterError, match=r"axis='wrist-bend' \(an axis preset\) has no nonlinear preset"):
        nonlinear_model("wrist-bend")


def test_user_axes_join_the_presets(tmp_path):
    path = tmp_path / "axes.toml"
    path.write_text(
        '[axes.spindle]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
        "damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n"
    )
    assert resolve_axis("spindle", axes_file=path).model.structure == "first-order"
    lines = axis_lines(path)
    assert [ln.split()[0] for ln in lines] == [*df.AXES, "spindle"]
    with pytest.raises(ParameterError, match="axis='spindle' is not known"):
        resolve_axis("spindle")


def test_effects_are_objects_or_specifications_and_a_bad_one_names_the_parameter():
    delay = TimeDelay(delay_s=0.001)
    got = linear_effects("hidden", [delay, "time-delay:delay_s=0.002"])
    assert got[0] is delay and got[1].delay_s == 0.002
    with pytest.raises(ParameterError, match=r"hidden='time-delay': effect 'time-delay' needs delay_s") as info:
        linear_effects("hidden", ["time-delay"])
    assert info.value.parameter == "hidden"
