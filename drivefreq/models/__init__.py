"""Physical models of robot drives, one module per model.

- :class:`TwoInertiaDrive` — motor + compliant harmonic drive + load (paper eq. 2).
- :class:`FirstOrderAxis` — the non-resonant axis (eq. 4).
- Axis presets (:data:`AXES`, :func:`get_axis`) and user axes from files
  (:func:`load_axes`).
"""

from .first_order import FirstOrderAxis
from .effects import CurrentLoopLag, StructuralMode, TimeDelay, WithEffects, parse_effect
from .presets import AXES, Axis, get_axis, load_axes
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
]
