"""Nonlinear drive elements, the nonlinear drive of the paper's Fig. 8, and its describing functions.

- Elements with their sinusoidal- and Gaussian-input describing functions:
  :class:`Saturation` (current limiter), :class:`Friction` (viscous +
  Coulomb, optional Stribeck), :class:`CubicSpring` and
  :class:`PiecewiseLinearSpring` (hardening harmonic drive),
  :class:`Backlash`; numerical references :func:`first_harmonic_gain`,
  :func:`gaussian_gain`.
- :class:`NonlinearDrive` (open loop) and :class:`VelocityServo` (PI velocity
  loop around it), both time-domain plants for the test rig
  (``simulate(current_a, fs_hz=...)``); the base-axis preset
  :func:`get_nonlinear_axis`.
- ``G(jω; a)`` maps by harmonic balance or sine-dwell simulation:
  :func:`describing_function_map` → :class:`DescribingFunctionMap`.
- Random-excitation equivalent linear drives: :func:`equivalent_linear` →
  :class:`EquivalentLinear` at one level; :func:`equivalent_gains` →
  :class:`EquivalentGains` at all levels of a :class:`RandomExcitation` at
  once (the fit's inner loop).
"""

from .balance import BalanceSolution, solve_balance
from .compliance import Backlash, CubicSpring, PiecewiseLinearSpring
from .describing import DescribingFunctionMap, describing_function_map, input_amplitudes
from .drive import PLANT_OUTPUTS, NonlinearDrive, VelocityServo
from .dwell import DwellSettings
from .elements import Friction, Saturation
from .equivalent import EquivalentGains, EquivalentLinear, RandomExcitation, equivalent_gains, equivalent_linear
from .numerical import first_harmonic_gain, gaussian_gain
from .presets import NOMINAL_BAND_HZ, NOMINAL_RMS_PCT, NONLINEAR_AXIS_NAMES, NonlinearAxis, get_nonlinear_axis

__all__ = [
    "Saturation",
    "Friction",
    "CubicSpring",
    "PiecewiseLinearSpring",
    "Backlash",
    "first_harmonic_gain",
    "gaussian_gain",
    "NonlinearDrive",
    "VelocityServo",
    "PLANT_OUTPUTS",
    "NonlinearAxis",
    "get_nonlinear_axis",
    "NONLINEAR_AXIS_NAMES",
    "NOMINAL_RMS_PCT",
    "NOMINAL_BAND_HZ",
    "DescribingFunctionMap",
    "describing_function_map",
    "input_amplitudes",
    "DwellSettings",
    "BalanceSolution",
    "solve_balance",
    "EquivalentLinear",
    "equivalent_linear",
    "RandomExcitation",
    "EquivalentGains",
    "equivalent_gains",
]
