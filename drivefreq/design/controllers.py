"""The velocity controller of a drive, as the loop design uses it (re-exported from :mod:`drivefreq.models.controllers`).

:class:`VelocityPI`, :class:`Notch`, the current loop's :class:`CurrentLoopLag`
and the servo's :class:`TimeDelay`, in series as a :class:`Controller` (the
loop ``L = C·P``, negative feedback). They are defined with the models
because the simulated test rig closes the same velocity loop around a plant
(:mod:`drivefreq.measure.closed_loop`); the definitions, conventions and
units are in :mod:`drivefreq.models.controllers`.

Examples
--------
>>> c = Controller(pi=VelocityPI(kp=0.1, ti_s=0.1), notches=(Notch(f_hz=20.0, width_hz=10.0, depth_db=-12.0),))
>>> round(float(abs(c.response(20.0)[0]) / abs(c.pi.response(20.0)[0])), 4)    # the notch's depth, -12 dB
0.2512
"""

from ..models.controllers import PADE_ORDER, Controller, CurrentLoopLag, Notch, TimeDelay, VelocityPI

__all__ = ["VelocityPI", "Notch", "Controller", "CurrentLoopLag", "TimeDelay", "PADE_ORDER"]
