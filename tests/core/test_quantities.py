"""The input/output vocabulary and units."""

import pytest

from drivefreq import ParameterError
from drivefreq import quantities as q


def test_units_of_inputs_and_outputs():
    assert q.unit("current") == "A"
    assert q.unit("wrist-force") == "N"
    assert q.unit("motor-angle") == "rad"
    assert q.unit("load-acceleration") == "rad/s²"
    assert q.unit("wrist-velocity") == "m/s"
    assert q.unit("shaft-twist") == "rad"
    assert q.frf_unit("motor-velocity", "current") == "rad/s/A"


def test_derivative_orders_and_relatives():
    assert q.derivative_order("base-velocity") == 1
    assert q.derivative_order("motor-angle") == 0
    assert q.derivative_order("wrist-acceleration") == 2
    assert q.derivative_order("shaft-twist") is None
    assert q.with_order("yaw-velocity", 0) == "yaw-angle"
    assert q.with_order("sway-displacement", 1) == "sway-velocity"
    assert q.location("load-angle") == "load"


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: q.check_input("voltage"), r"input='voltage' is not a known input quantity"),
        (lambda: q.check_output("motor-speed"), r"output='motor-speed' is not a known output quantity"),
        (lambda: q.check_output("wrist-angle"), r"not a known output quantity"),
        (lambda: q.with_order("current", 0), r"has no angle/velocity/acceleration family"),
        (lambda: q.with_order("motor-angle", 3), r"order=3 must be 0"),
        (lambda: q.unit("torque-ish"), r"not a known output quantity"),
    ],
)
def test_unknown_quantities_are_rejected(call, match):
    with pytest.raises(ParameterError, match=match):
        call()
