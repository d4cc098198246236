"""Velocity-loop design from a fitted model or a measured FRF.

- Controllers (:mod:`~drivefreq.design.controllers`): :class:`VelocityPI`,
  :class:`Notch`, the current loop's :class:`CurrentLoopLag` and the servo's
  :class:`TimeDelay`, in series as a :class:`Controller`.
- :func:`analyze_loop` (:mod:`~drivefreq.design.loop`): open loop, S, T,
  gain and phase margins with their frequencies, Ms and the velocity
  bandwidth, as a :class:`LoopAnalysis`.
- :func:`suggest_notch` (:mod:`~drivefreq.design.notch`): a notch at the
  identified resonance with the margins before and after.
- :func:`gains_for_phase_margin`, :func:`gains_for_crossover`
  (:mod:`~drivefreq.design.gains`): PI gains for a phase margin at a
  crossover or bandwidth.

Importing it does not import python-control (only ``to_control()`` does).
"""

from .controllers import PADE_ORDER, Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI
from .gains import GainDesign, gains_for_crossover, gains_for_phase_margin
from .loop import Crossing, LoopAnalysis, analyze_loop
from .notch import NOTCH_RULE, NotchSuggestion, find_resonance, suggest_notch

__all__ = [
    "VelocityPI",
    "Notch",
    "CurrentLoopLag",
    "TimeDelay",
    "Controller",
    "PADE_ORDER",
    "analyze_loop",
    "LoopAnalysis",
    "Crossing",
    "suggest_notch",
    "find_resonance",
    "NotchSuggestion",
    "NOTCH_RULE",
    "gains_for_phase_margin",
    "gains_for_crossover",
    "GainDesign",
]
