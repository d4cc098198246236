"""Fitting the structural models: four-DOF (drive + forearm) and the sway/yaw sub-system.

Synthetic FRFs from the models themselves plus circular Gaussian noise of
known std; the oracle is the truth's parameters and modes.
"""

import dataclasses

import numpy as np
import pytest

from drivefreq.analysis import diagnose, fit
from drivefreq.models import FOREARM_SWAY_YAW, base_four_dof
from tests.helpers import noisy_frf

F = np.linspace(1.0, 50.0, 120)


def synth(model, output, input="current", rel=0.01, seed=0):
    return noisy_frf(model, F, output=output, input=input, rel=rel, seed=seed)


def test_the_four_dof_model_fits_its_own_motor_frf_within_noise():
    truth = base_four_dof()
    r = fit([synth(truth, "motor-velocity", seed=1), synth(truth, "load-velocity", seed=2)], "four-dof")
    assert 0.8 < r.statistics.chi2_per_line < 1.25
    assert r.parameters["mass"].fixed and "forearm geometry" in r.parameters["mass"].note
    assert r.parameters["torque_constant"].value == truth.drive.torque_constant
    assert "start model's value" in r.scale_note
    fitted = {m.name: m.f_hz for m in r.base.modes() if m.f_hz}
    for m in truth.modes()[1:]:
        # the torsional mode dominates current → motor: within 1 %; sway and yaw show weakly: within 5 %
        tol = 0.01 if m.name == "torsional" else 0.05
        assert fitted[m.name] == pytest.approx(m.f_hz, rel=tol), m.name


def test_the_sway_yaw_subsystem_is_fitted_from_base_angle_frfs():
    arm = FOREARM_SWAY_YAW.dimensional(mass=6.0, length_wrist=1.0)
    truth = dataclasses.replace(
        arm, stiffness_lateral=1.3 * arm.stiffness_lateral, damping_torsional=0.8 * arm.damping_torsional
    )
    frfs = [synth(truth, "yaw-angle", "base-angle", seed=3), synth(truth, "wrist-displacement", "base-angle", seed=4)]
    r = fit(frfs, "sway-yaw")
    assert 0.8 < r.statistics.chi2_per_line < 1.25
    assert r.scale_note == ""  # no current input: no Kt scale to fix
    for name in ("stiffness_lateral", "stiffness_torsional", "damping_torsional", "offset_cm"):
        p = r.parameters[name]
        assert abs(p.value - getattr(truth, name)) < 4 * p.std, name
    assert r.parameters["mass"].fixed
    d = diagnose(frfs, "sway-yaw")
    assert d.within_noise and d.suggestions == ()
