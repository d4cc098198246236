"""drivefreq — frequency-domain analysis of robot servo drives.

Physical models (Good, Sweet & Strobel 1985) as transfer functions, measured
frequency responses, describing functions, and the comparison of the two.

Importing drivefreq loads only its version and errors; each name below is
imported on first use, and none imports matplotlib, click or python-control
(the python-control objects are built when asked for: ``to_control()``,
``state_space()``, ``transfer_function()``).
"""

from ._version import __version__
from .errors import DataError, DrivefreqError, FitError, ParameterError

#: Where each name of the facade is defined; imported on first use (PEP 562), so that ``import drivefreq``
#: — and the command line's first step, which installs its interrupt handlers (``drivefreq.__main__``) —
#: loads only the version and the errors.
_SOURCES = {
    ".chain": ("EstimatorStencil", "LeakyIntegration", "Lowpass", "MeasurementChain"),
    ".frf": ("FRF",),
    ".lti": ("Mode", "Rational"),
    ".models": (
        "AXES",
        "Axis",
        "FirstOrderAxis",
        "TwoInertiaDrive",
        "get_axis",
        "load_axes",
        "FOREARM_SWAY_YAW",
        "FourDofDrive",
        "SwayYaw",
        "SwayYawNondimensional",
        "base_four_dof",
    ),
    ".notation": ("FactoredTF", "factor", "format_factored", "parse"),
    ".measure": (
        "Excitation",
        "Recording",
        "Rig",
        "TimeDomainPlant",
        "frf_from_recording",
        "periodic_frf",
        "read_frf",
        "read_recording",
        "welch_frf",
        "write_frf",
        "write_recording",
    ),
    ".analysis": ("Diagnosis", "FitResult", "Ladder", "diagnose", "fit", "ladder"),
    ".nonlinear": (
        "DescribingFunctionMap",
        "EquivalentLinear",
        "NonlinearDrive",
        "VelocityServo",
        "describing_function_map",
        "equivalent_linear",
        "get_nonlinear_axis",
    ),
    ".jobs": ("Comparison", "compare", "simulate_test"),
}
_SOURCE_OF = {name: module for module, names in _SOURCES.items() for name in names}


def __getattr__(name: str):  # noqa: ANN202 - PEP 562
    import importlib

    module = _SOURCE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module, __name__), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):
        try:  # a subpackage not imported yet: drivefreq.measure, ...
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
