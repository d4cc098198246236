"""The remaining error paths of the analysis: each raise with its message."""

import numpy as np
import pytest

from drivefreq import AXES, FRF, FitError, ParameterError
from drivefreq.analysis import fit, predict
from drivefreq.analysis._engine import optimize, prepare
from drivefreq.analysis._params import STRUCTURES, StructureInfo, make_layout
from drivefreq.analysis.fitting import starts_for
from drivefreq.analysis.nonlinear import CoulombFriction, ExcitationLevel, equivalent_models
from drivefreq.models import base_four_dof
from drivefreq.models.effects import split_effect_spec
from drivefreq.models.two_inertia import TwoInertiaDrive

BASE = AXES["base"].model
F = np.linspace(1.0, 40.0, 60)


def frf(model=BASE):
    h = model.frequency_response(F, output="motor-velocity").h
    return FRF(f_hz=F, h=h, std=0.01 * np.abs(h), metadata={"amplitude_pct": "10", "current_limit_a": "10"})


def test_a_start_value_of_a_positive_parameter_must_be_positive():
    with pytest.raises(ParameterError, match=r"start value stiffness=0.0 must be > 0"):
        make_layout("two-inertia", {**BASE.parameters(), "stiffness": 0.0}, [], {})


def test_predict_needs_the_measured_frf():
    with pytest.raises(ParameterError, match=r"frf must be the measured FRF whose lines and quantities to use, got"):
        predict(BASE, F)


def test_nonlinear_effects_need_the_two_inertia_structure():
    four = base_four_dof()
    with pytest.raises(ParameterError, match=r"nonlinear effects need the two-inertia model, not 'four-dof'"):
        fit(frf(four), "four-dof", effects=["coulomb-friction"])
    with pytest.raises(ParameterError, match=r"nonlinear effects need the two-inertia model, not 'four-dof'"):
        predict(four, frf(four), nonlinear=(CoulombFriction(torque_nm=0.1),))


def test_the_describing_function_iteration_reports_non_convergence():
    with pytest.raises(FitError, match=r"describing-function equivalent did not converge in 1 iterations"):
        equivalent_models(
            BASE, (CoulombFriction(torque_nm=0.5),), [ExcitationLevel(rms_a=0.5, band_hz=(0, 50))], max_iter=1
        )


def _broken(values):
    raise ParameterError("this model cannot be built")


def test_a_fit_where_the_model_never_evaluates_is_a_fit_error(monkeypatch):
    info = StructureInfo(name="broken", cls=TwoInertiaDrive, fitted=("stiffness",), build=_broken)
    monkeypatch.setitem(STRUCTURES, "broken", info)
    layout = make_layout("broken", BASE.parameters(), [], {})
    with pytest.raises(FitError, match=r"the broken fit did not converge from 1 starts: no start led to parameters"):
        optimize(layout, prepare([frf()]), [BASE.parameters()])


def test_a_structure_without_data_driven_starts_needs_a_model_object(monkeypatch):
    monkeypatch.setitem(STRUCTURES, "plain", StructureInfo(name="plain", cls=TwoInertiaDrive, fitted=("stiffness",)))
    with pytest.raises(ParameterError, match=r"no data-driven start for structure 'plain'; pass a model object"):
        starts_for("plain", [frf()], 1.0)


def test_an_effect_spec_needs_a_name():
    with pytest.raises(ParameterError, match=r"effect specification ':f_hz=3' has no name"):
        split_effect_spec(":f_hz=3")


def test_a_command_hold_must_be_known_and_have_its_sample_rate():
    good = frf()
    with pytest.raises(ParameterError, match=r"command_hold='zoh' must be one of none, zero-order, first-order"):
        good.replace(metadata={"command_hold": "zoh", "fs_hz": "1000"})
    with pytest.raises(ParameterError, match=r"fs_hz='fast' is not a number"):
        good.replace(metadata={"command_hold": "first-order", "fs_hz": "fast"})
    with pytest.raises(
        ParameterError,
        match=r"command_hold='first-order' needs fs_hz, the sample rate of the held "
        r"command",
    ):
        good.replace(metadata={"command_hold": "first-order"})


def test_the_first_order_hold_of_a_simulated_command_multiplies_the_model():
    from drivefreq.measure import hold_factor

    meta = {"command_hold": "first-order", "fs_hz": "200"}
    held = predict(BASE, frf().replace(metadata=meta))
    plain = predict(BASE, frf())
    # the oracle is the measurement package's own hold factor
    np.testing.assert_allclose(held.h, plain.h * hold_factor(F, 200.0), rtol=1e-13)
