"""Physical models of robot drives, one module per model.

- :class:`TwoInertiaDrive` — motor + compliant harmonic drive + load (paper eq. 2).
- :class:`FirstOrderAxis` — the non-resonant axis (eq. 4).
- :class:`SwayYaw`, :class:`SwayYawNondimensional` — the forearm sway/yaw
  sub-system (eq. 6–7), with the sheet's :data:`FOREARM_SWAY_YAW`.
- :class:`FourDofDrive` — motor, base, forearm sway and yaw (Fig. 4), with the
  base-axis preset :func:`base_four_dof`.
- Axis presets (:data:`AXES`, :func:`get_axis`) and user axes from files
  (:func:`load_axes`).
- The drive's velocity controller (:mod:`.controllers`): :class:`VelocityPI`,
  :class:`Notch` and :class:`Controller` (with the current-loop lag and the
  delay of :mod:`.effects`), closed around a plant by the test rig and
  designed by :mod:`drivefreq.design`.
"""

from .controllers import CONTROLLER_KEYS, PADE_ORDER, Controller, Notch, VelocityPI, parse_controller
from .effects import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects, parse_effect
from .first_order import FirstOrderAxis
from .four_dof import FOUR_DOF_AXES, FourDofDrive, base_four_dof, four_dof_for_axis
from .presets import AXES, Axis, get_axis, load_axes
from .sway_yaw import FOREARM_SWAY_YAW, SWAY_YAW_SYMBOLS, SwayYaw, SwayYawNondimensional
from .two_inertia import PAPER_SYMBOLS, TwoInertiaDrive

__all__ = [
    "TwoInertiaDrive",
    "FirstOrderAxis",
    "PAPER_SYMBOLS",
    "Axis",
    "AXES",
    "get_axis",
    "load_axes",
    "StructuralMode",
    "TimeDelay",
    "CurrentLoopLag",
    "WithEffects",
    "parse_effect",
    "SwayYaw",
    "SwayYawNondimensional",
    "FOREARM_SWAY_YAW",
    "SWAY_YAW_SYMBOLS",
    "FourDofDrive",
    "base_four_dof",
    "four_dof_for_axis",
    "FOUR_DOF_AXES",
    "VelocityPI",
    "Notch",
    "Controller",
    "PADE_ORDER",
    "parse_controller",
    "CONTROLLER_KEYS",
]
