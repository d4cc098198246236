"""Fixtures of the loop-design tests: the base axis and the velocity PI of examples/velocity_loop_design.py."""

from __future__ import annotations

import math

import pytest

import drivefreq as df
from drivefreq.design import Controller, TimeDelay, VelocityPI

#: The PI of the example, designed on the rigid model for a 5 Hz crossover with
#: the integral corner at 1 Hz (ti = 5/(2π·5 Hz)): Kp = 0.07213 A·s/rad.
EXAMPLE_KP = 0.07213
EXAMPLE_TI_S = 5.0 / (2 * math.pi * 5.0)


@pytest.fixture(scope="session")
def base():
    """The base axis two-inertia model (paper eq. 3)."""
    return df.get_axis("base").model


@pytest.fixture(scope="session")
def example_pi():
    return VelocityPI(kp=EXAMPLE_KP, ti_s=EXAMPLE_TI_S)


@pytest.fixture(scope="session")
def example_controller(example_pi):
    """The example's PI with its 0.5 ms servo delay."""
    return Controller(pi=example_pi, delay=TimeDelay(delay_s=0.5e-3))
