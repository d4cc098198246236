"""drivefreq — frequency-domain analysis of robot servo drives.

Physical models (Good, Sweet & Strobel 1985) as transfer functions, measured
frequency responses, describing functions, and the comparison of the two.

Importing drivefreq does not import matplotlib, click or python-control; the
python-control objects are built when asked for (``to_control()``,
``state_space()``, ``transfer_function()``).
"""

from ._version import __version__
from .errors import DataError, DrivefreqError, FitError, ParameterError
from .chain import EstimatorStencil, LeakyIntegration, Lowpass, MeasurementChain
from .frf import FRF
from .lti import Mode, Rational
from .models import AXES, Axis, FirstOrderAxis, TwoInertiaDrive, get_axis, load_axes
from .models import FOREARM_SWAY_YAW, FourDofDrive, SwayYaw, SwayYawNondimensional, base_four_dof
from .notation import FactoredTF, factor, format_factored, parse
from .measure import (Excitation, Recording, Rig, TimeDomainPlant, frf_from_recording, periodic_frf, read_frf,
                      read_recording, welch_frf, write_frf, write_recording)
from .analysis import Diagnosis, FitResult, Ladder, diagnose, fit, ladder
from .nonlinear import (DescribingFunctionMap, EquivalentLinear, NonlinearDrive, VelocityServo,
                        describing_function_map, equivalent_linear, get_nonlinear_axis)
from .jobs import Comparison, compare, simulate_test

__all__ = [
    "__version__",
    "DrivefreqError",
    "ParameterError",
    "DataError",
    "FitError",
    "FRF",
    "MeasurementChain",
    "LeakyIntegration",
    "Lowpass",
    "EstimatorStencil",
    "Mode",
    "Rational",
    "TwoInertiaDrive",
    "FirstOrderAxis",
    "Axis",
    "AXES",
    "get_axis",
    "load_axes",
    "SwayYaw",
    "SwayYawNondimensional",
    "FOREARM_SWAY_YAW",
    "FourDofDrive",
    "base_four_dof",
    "Excitation",
    "Rig",
    "TimeDomainPlant",
    "Recording",
    "welch_frf",
    "periodic_frf",
    "simulate_test",
    "frf_from_recording",
    "read_frf",
    "write_frf",
    "read_recording",
    "write_recording",
    "FactoredTF",
    "parse",
    "factor",
    "format_factored",
    "NonlinearDrive",
    "VelocityServo",
    "get_nonlinear_axis",
    "describing_function_map",
    "DescribingFunctionMap",
    "equivalent_linear",
    "EquivalentLinear",
    "fit",
    "diagnose",
    "ladder",
    "compare",
    "FitResult",
    "Diagnosis",
    "Ladder",
    "Comparison",
]
