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

A message names a parameter as the caller spelt it, ``name=value``
(``nperseg=5000 is longer than the record``), or — a snake_case name —
bare (``drop_periods=1 needs period_samples``). That is what lets a front
end that offers the parameters under other names report the rule once,
in its own terms: the command line rewrites ``fs_hz=0.0 must be …`` as
``--fs-hz=0.0 must be …`` (:func:`drivefreq.cli.main`), so no rule has to be
written again where the option is parsed. :attr:`DrivefreqError.parameter`
names the parameter at fault, when one is, for programs.
"""

import copy
from typing import Self

__all__ = ["DrivefreqError", "ParameterError", "DataError", "FitError"]


class DrivefreqError(Exception):
    """Base class of every error raised deliberately by drivefreq.

    Parameters
    ----------
    message : str
        One line: the thing, the value and the rule.
    parameter : str, optional
        The name of the parameter at fault (machine-readable), when the error
        is about one: always for a :class:`ParameterError` of a validated
        parameter; for a :class:`DataError` when the data disagree with a
        parameter (a record that is not a whole number of ``period_samples``).
    """

    def __init__(self, message: str = "", *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter

    def reworded(self, message: str) -> Self:
        """The same error (type, :attr:`parameter`) with another *message*, e.g. with context added."""
        new = copy.copy(self)
        new.args = (message,)
        return new


class ParameterError(DrivefreqError, ValueError):
    """A parameter has a bad value, shape or range."""


class DataError(DrivefreqError, ValueError):
    """Input data (a file, a recording, an FRF) is malformed or inconsistent."""


class FitError(DrivefreqError, RuntimeError):
    """A numerical procedure (fit, iteration) did not converge."""
