"""PI gains for a phase margin: design, then measure the loop with python-control (round trip)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drivefreq import FRF, Rational
from drivefreq.design import CurrentLoopLag, Notch, TimeDelay, gains_for_crossover, gains_for_phase_margin
from drivefreq.design.gains import BANDWIDTH_SEARCH
from drivefreq.errors import FitError, ParameterError

control = pytest.importorskip("control")

#: Padé order of the delay in python-control's loop (phase error < 1e-7 rad up to ωτ = 5, see test_loop).
ORACLE_PADE = 8


def _ct_loop(design, plant_tf):
    return design.controller.to_control(pade_order=ORACLE_PADE) * plant_tf


def _plants(base):
    """(name, plant for drivefreq, output, its python-control transfer function)."""
    return [
        ("rigid", base.rigid(), "motor-velocity", base.rigid().transfer_function("motor-velocity", "current")),
        ("motor", base, "motor-velocity", base.transfer_function("motor-velocity", "current")),
        ("load", base, "load-velocity", base.transfer_function("load-velocity", "current")),
    ]


@pytest.mark.parametrize("name", ["rigid", "motor", "load"])
@pytest.mark.parametrize(("pm", "fc"), [(45.0, 4.0), (60.0, 5.0), (80.0, 3.0)])
def test_gains_for_a_phase_margin_round_trip_through_python_control(base, name, pm, fc):
    _, plant, output, tf = next(p for p in _plants(base) if p[0] == name)
    d = gains_for_phase_margin(
        plant,
        phase_margin_deg=pm,
        crossover_hz=fc,
        output=output,
        delay=TimeDelay(delay_s=5e-4),
        current_loop=CurrentLoopLag(fc_hz=400.0),
    )
    _gm, pm_ct, _wcg, wcp = control.margin(_ct_loop(d, tf))
    assert pm_ct == pytest.approx(pm, abs=0.5)  # the tolerance; here exact to ~1e-7
    assert wcp / (2 * math.pi) == pytest.approx(fc, rel=0.005)
    assert d.analysis.phase_margin_deg == pytest.approx(pm, abs=1e-6)
    assert "phase margin" in d.target and d.pi is d.controller.pi


def test_gains_with_the_suggested_notch_reach_the_phase_margin_on_the_load_loop(base):
    tors = base.mode("torsional")
    notch = Notch.from_damping(tors.f_hz, zeta_zero=tors.zeta, zeta_pole=1.0)
    d = gains_for_phase_margin(
        base,
        phase_margin_deg=55.0,
        crossover_hz=6.0,
        output="load-velocity",
        notches=notch,
        delay=TimeDelay(delay_s=5e-4),
    )
    _gm, pm_ct, _wcg, wcp = control.margin(_ct_loop(d, base.transfer_function("load-velocity", "current")))
    assert pm_ct == pytest.approx(55.0, abs=0.5) and wcp / (2 * math.pi) == pytest.approx(6.0, rel=0.005)
    assert d.controller.notches == (notch,)


def test_gains_from_a_dense_frf_round_trip_through_python_control(base):
    measured = base.frequency_response(np.logspace(-1, 3.3, 1721), output="motor-velocity")
    d = gains_for_phase_margin(measured, phase_margin_deg=60.0, crossover_hz=5.0, delay=TimeDelay(delay_s=5e-4))
    _gm, pm_ct, _wcg, wcp = control.margin(_ct_loop(d, base.transfer_function("motor-velocity", "current")))
    # the FRF is interpolated at 5 Hz between lines 0.58 % apart: well within 0.5° and 0.5 %
    assert pm_ct == pytest.approx(60.0, abs=0.5) and wcp / (2 * math.pi) == pytest.approx(5.0, rel=0.005)


def test_gains_for_a_bandwidth_give_it_with_the_phase_margin(base):
    calls = []
    d = gains_for_phase_margin(
        base,
        phase_margin_deg=60.0,
        bandwidth_hz=8.0,
        output="load-velocity",
        delay=TimeDelay(delay_s=5e-4),
        progress=lambda k, n: calls.append((k, n)),
    )
    assert calls == [(k, BANDWIDTH_SEARCH[2]) for k in range(1, BANDWIDTH_SEARCH[2] + 1)]
    loop = _ct_loop(d, base.transfer_function("load-velocity", "current"))
    assert control.margin(loop)[1] == pytest.approx(60.0, abs=0.5)
    # python-control's bandwidth of T (first 3 dB drop below its DC gain of 1): the target, to brentq's tolerance
    assert control.bandwidth(control.feedback(loop, 1)) / (2 * math.pi) == pytest.approx(8.0, rel=1e-4)
    assert "bandwidth of 8 Hz" in d.target
    doc = json.loads(json.dumps(d.as_dict(), allow_nan=False))
    assert doc["controller"]["pi"]["kp"] == pytest.approx(d.pi.kp) and doc["loop"]["bandwidth_hz"] == pytest.approx(8.0)


def test_gains_for_a_crossover_put_it_there(base):
    d = gains_for_crossover(base.rigid(), crossover_hz=5.0, ti_s=5.0 / (2 * math.pi * 5.0))
    _gm, _pm, _wcg, wcp = control.margin(_ct_loop(d, base.rigid().transfer_function("motor-velocity", "current")))
    assert wcp / (2 * math.pi) == pytest.approx(5.0, rel=1e-6)
    # the example's Kp (its table prints 0.07213 A·s/rad with the 0.5 ms delay, which shifts it by 0.003 %)
    assert d.pi.kp == pytest.approx(0.07213, rel=1e-3)
    p_only = gains_for_crossover(base.rigid(), crossover_hz=5.0)
    assert p_only.pi.integral_gain == 0.0 and p_only.target == "crossover 5 Hz, P only"


def test_a_phase_margin_that_needs_lead_is_an_error_saying_what_a_pi_reaches(base):
    with pytest.raises(
        FitError,
        match=r"phase margin 60° at 20 Hz cannot be reached with a PI: the plant and "
        r"filters have phase -214.9° there, so the best a PI gives is a phase margin "
        r"of -34.9",
    ):
        gains_for_phase_margin(
            base, phase_margin_deg=60.0, crossover_hz=20.0, output="load-velocity", delay=TimeDelay(delay_s=5e-4)
        )


def test_a_phase_margin_below_what_a_pi_can_lose_is_an_error(base):
    with pytest.raises(
        FitError,
        match=r"would need more than 90° of phase lag from the PI; the least phase margin "
        r"a PI gives there is 88.1°",
    ):
        gains_for_phase_margin(base.rigid(), phase_margin_deg=1.0, crossover_hz=0.1)


def test_a_resonance_above_0_db_with_a_negative_gain_margin_is_an_error():
    wr = 2 * math.pi * 20.0
    plant = Rational([100 * wr**2], np.polymul([1.0, 2 * math.pi * 2.0], [1.0, 2 * 0.01 * wr, wr**2]))
    with pytest.raises(FitError, match=r"give the loop a gain margin <= 0 \(-18.1 dB at 19.96 Hz\): unstable"):
        gains_for_phase_margin(plant, phase_margin_deg=60.0, crossover_hz=5.0)


def test_a_worse_crossover_elsewhere_is_an_error_listing_the_crossings():
    # collocated structural mode (anti-resonance 15 Hz, resonance 20 Hz, ζ 0.02) behind an integrator and a
    # 10 ms delay: the resonance peak crosses 0 dB with a smaller phase margin than the 60° asked at 5 Hz
    wr, wa = 2 * math.pi * 20.0, 2 * math.pi * 15.0
    plant = Rational(
        np.polymul([100.0], [1 / wa**2, 0.04 / wa, 1.0]), np.polymul([1.0, 0.0], [1 / wr**2, 0.04 / wr, 1.0])
    )
    with pytest.raises(
        FitError,
        match=r"put \|L\| = 1 at 5 Hz, but the loop's worst crossover is elsewhere — it "
        r"crosses 0 dB at 5 Hz \(PM 60°\), 18.52 Hz",
    ):
        gains_for_phase_margin(plant, phase_margin_deg=60.0, crossover_hz=5.0, delay=TimeDelay(delay_s=0.01))


def test_an_unreachable_bandwidth_is_an_error_naming_the_search(base):
    with pytest.raises(
        FitError,
        match=r"no crossover between 50 and 2000 Hz gives a bandwidth of 1000 Hz with a "
        r"phase margin of 60°",
    ):
        gains_for_phase_margin(
            base, phase_margin_deg=60.0, bandwidth_hz=1000.0, output="load-velocity", delay=TimeDelay(delay_s=5e-4)
        )


def test_bad_gain_requests_are_rejected(base):
    with pytest.raises(ParameterError, match=r"give crossover_hz or bandwidth_hz \(one of them\)"):
        gains_for_phase_margin(base, phase_margin_deg=60.0)
    with pytest.raises(ParameterError, match=r"give crossover_hz or bandwidth_hz \(one of them\)"):
        gains_for_phase_margin(base, phase_margin_deg=60.0, crossover_hz=5.0, bandwidth_hz=8.0)
    with pytest.raises(ParameterError, match=r"phase_margin_deg=180.0 must lie in \(0, 180\) °"):
        gains_for_phase_margin(base, phase_margin_deg=180.0, crossover_hz=5.0)
    with pytest.raises(ParameterError, match=r"crossover_hz=-5.0 must be finite and > 0 Hz"):
        gains_for_crossover(base, crossover_hz=-5.0)
    with pytest.raises(ParameterError, match=r"bandwidth_hz=0.0 must be finite and > 0 Hz"):
        gains_for_phase_margin(base, phase_margin_deg=60.0, bandwidth_hz=0.0)


def test_a_crossover_outside_the_measured_lines_is_rejected(base):
    measured = base.frequency_response(np.logspace(0, 2, 201), output="motor-velocity")
    with pytest.raises(ParameterError, match=r"frequency 0.5 Hz lies outside the measured lines 1–100 Hz"):
        gains_for_crossover(measured, crossover_hz=0.5)


def test_a_plant_without_response_at_the_crossover_is_rejected():
    zero = FRF(f_hz=[1.0, 5.0, 10.0], h=[1.0, 0.0, 1.0], input="current", output="motor-velocity")
    with pytest.raises(ParameterError, match=r"the plant's response is 0 at crossover_hz=5: no gain makes \|L\| = 1"):
        gains_for_crossover(zero, crossover_hz=5.0)
