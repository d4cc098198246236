"""The exception hierarchy of drivefreq.

Every error drivefreq raises on purpose is a :class:`DrivefreqError`, so a
caller (and the command-line interface) can tell a rejected input from a bug.

::

    DrivefreqError(Exception)
    ├── ParameterError(DrivefreqError, ValueError)   bad value, shape or range
    ├── DataError(DrivefreqError, ValueError)        malformed or inconsistent data
    └── FitError(DrivefreqError, RuntimeError)       a computation did not converge

Messages name the thing, the value and the rule, for example
``stiffness=-3.0 must be finite and > 0 N·m/rad`` or
``frf.csv line 17: f_hz=12.0 is not greater than the previous 12.5``.
"""

__all__ = ["DrivefreqError", "ParameterError", "DataError", "FitError"]


class DrivefreqError(Exception):
    """Base class of every error raised deliberately by drivefreq."""


class ParameterError(DrivefreqError, ValueError):
    """A parameter has a bad value, shape or range."""


class DataError(DrivefreqError, ValueError):
    """Input data (a file, a recording, an FRF) is malformed or inconsistent."""


class FitError(DrivefreqError, RuntimeError):
    """A numerical procedure (fit, iteration) did not converge."""
