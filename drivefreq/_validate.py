"""Small validation helpers shared by the data objects (private).

Each helper returns the cleaned value or raises :class:`ParameterError` with a
message that names the parameter, its value and the rule, e.g.
``stiffness=-3.0 must be finite and > 0 N·m/rad``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from .errors import ParameterError

__all__: list[str] = []


def _fmt_unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def real_scalar(name: str, value: Any, *, unit: str = "") -> float:
    """Return *value* as a finite Python float or raise ParameterError."""
    if isinstance(value, bool):
        raise ParameterError(f"{name}={value!r} must be a real number{_fmt_unit(unit)}, not a bool", parameter=name)
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float range (10**400)
        raise ParameterError(
            f"{name}={quote(value, 40)[1:-1]} must be finite{_fmt_unit(unit)}", parameter=name
        ) from None
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r} must be a real number{_fmt_unit(unit)}", parameter=name) from None
    if not math.isfinite(x):
        raise ParameterError(f"{name}={x!r} must be finite{_fmt_unit(unit)}", parameter=name)
    return x


def positive(name: str, value: Any, *, unit: str = "") -> float:
    """A finite float > 0."""
    x = real_scalar(name, value, unit=unit)
    if not x > 0.0:
        raise ParameterError(f"{name}={x!r} must be finite and > 0{_fmt_unit(unit)}", parameter=name)
    return x


def nonnegative(name: str, value: Any, *, unit: str = "") -> float:
    """A finite float >= 0."""
    x = real_scalar(name, value, unit=unit)
    if not x >= 0.0:
        raise ParameterError(f"{name}={x!r} must be finite and >= 0{_fmt_unit(unit)}", parameter=name)
    return x


def in_range(
    name: str, value: Any, lo: float, hi: float, *, unit: str = "", lo_open: bool = False, hi_open: bool = False
) -> float:
    """A finite float in the interval [lo, hi] (ends open on request)."""
    x = real_scalar(name, value, unit=unit)
    ok_lo = x > lo if lo_open else x >= lo
    ok_hi = x < hi if hi_open else x <= hi
    if not (ok_lo and ok_hi):
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise ParameterError(f"{name}={x!r} must lie in {left}{lo:g}, {hi:g}{right}{_fmt_unit(unit)}", parameter=name)
    return x


def positive_int(name: str, value: Any, *, minimum: int = 1) -> int:
    """An integer >= minimum (bools rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name}={value!r} must be an integer >= {minimum}", parameter=name)
    if value < minimum:
        raise ParameterError(f"{name}={value!r} must be an integer >= {minimum}", parameter=name)
    return int(value)


#: Smallest and largest magnitude of a nonzero physical parameter in SI units (axes files, held values).
SI_MIN, SI_MAX = 1e-12, 1e12


def si_value(name: str, value: Any, *, unit: str = "") -> float:
    """A finite float that is 0 or of magnitude within [:data:`SI_MIN`, :data:`SI_MAX`].

    The range of every physical parameter of a drive in SI units: wide
    enough for any robot axis (a motor inertia of 1e-7 kg·m², a stiffness of
    1e8 N·m/rad), narrow enough that the model's polynomials and poles stay
    computable in double precision (``1e308`` or ``5e-324`` do not).
    """
    x = real_scalar(name, value, unit=unit)
    if x != 0.0 and not SI_MIN <= abs(x) <= SI_MAX:
        raise ParameterError(
            f"{name}={x!r} is outside the physical range: a nonzero value must have a magnitude "
            f"within [{SI_MIN:g}, {SI_MAX:g}]{_fmt_unit(unit)}",
            parameter=name,
        )
    return x


#: Most samples a simulated record may have (rate × duration): about 70 minutes at 2 kHz, ~70 MB a channel.
MAX_SAMPLES = 2**23
#: Most points (frequencies × amplitudes) of a describing-function map (``drivefreq sidf``): by sine-dwell
#: simulation about 30 s (1.5 ms a point measured on the 2-core test machine), by harmonic balance about 2 s.
MAX_MAP_POINTS = 40_000


def at_most(name: str, value: float, limit: float, *, what: str) -> None:
    """Refuse an option whose *value* (a size it implies, e.g. samples) exceeds *limit*; *what* names the size."""
    if not value <= limit:
        shown = str(limit) if isinstance(limit, int) else f"{limit:.6g}"
        raise ParameterError(f"{what} = {value:.6g} is more than the limit of {shown}; ask for less", parameter=name)


def quote(text: Any, limit: int = 80) -> str:
    """``repr`` of at most *limit* characters of ``str(text)``, a cut marked ``…``: for messages that quote input."""
    try:
        s = str(text)
    except ValueError:  # an integer of more digits than Python prints
        s = f"<an integer of {int(text).bit_length()} bits>"
    return repr(s if len(s) <= limit else s[:limit] + "…")


def band_hz(lo_name: str, lo: Any, hi_name: str, hi: Any, *, zero_ok: bool) -> tuple[float | None, float | None]:
    """A frequency band ``lo < hi`` in Hz, either end optional (None): finite, > 0 (>= 0 with *zero_ok*)."""
    for name, value in ((lo_name, lo), (hi_name, hi)):
        if value is not None and not (
            isinstance(value, (int, float, np.number))
            and not isinstance(value, bool)
            and math.isfinite(value)
            and (value >= 0 if zero_ok else value > 0)
        ):
            raise ParameterError(
                f"{name}={value!r} must be a finite frequency {'>=' if zero_ok else '>'} 0 Hz", parameter=name
            )
    if lo is not None and hi is not None and not lo < hi:
        raise ParameterError(f"{lo_name}={lo:g} must be less than {hi_name}={hi:g}", parameter=lo_name)
    return (None if lo is None else float(lo)), (None if hi is None else float(hi))


def frozen_array(
    name: str, value: Any, *, dtype: type = float, ndim: int = 1, allow_empty: bool = False, allow_nan: bool = False
) -> np.ndarray:
    """A read-only, C-contiguous array of *value* with finite entries (or NaN, with *allow_nan*).

    A copy, unless *value* already is such an array and owns its memory (a
    read-only array that nobody writes to, such as another data object's or
    a long record the package just made): that one is taken as it is.
    """
    if (
        isinstance(value, np.ndarray)
        and value.dtype == dtype
        and value.ndim == ndim
        and value.base is None
        and not value.flags.writeable
        and value.flags.c_contiguous
    ):
        arr = value
    else:
        try:
            arr = np.array(value, dtype=dtype, copy=True, order="C")
        except (TypeError, ValueError):
            raise ParameterError(f"{name} must be an array of {dtype.__name__} values", parameter=name) from None
    if arr.ndim != ndim:
        raise ParameterError(f"{name} must be {ndim}-dimensional, got shape {arr.shape}", parameter=name)
    if not allow_empty and arr.size == 0:
        raise ParameterError(f"{name} must not be empty", parameter=name)
    if np.isinf(arr).any() if allow_nan else not np.isfinite(arr).all():
        bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
        i = int(np.flatnonzero(bad.ravel())[0])
        raise ParameterError(f"{name}[{i}]={arr.ravel()[i].item()!r} must be finite", parameter=name)
    arr.setflags(write=False)
    return arr


def frequencies_hz(name: str, value: Any) -> np.ndarray:
    """A read-only 1-D array of finite frequencies >= 0 Hz (scalars accepted)."""
    arr = frozen_array(name, np.atleast_1d(np.asarray(value, dtype=float)) if _is_numeric(value) else value)
    if np.any(arr < 0):
        bad = int(np.flatnonzero(arr < 0)[0])
        raise ParameterError(f"{name}[{bad}]={float(arr[bad])!r} must be >= 0 Hz", parameter=name)
    return arr


def _is_numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def choice(name: str, value: Any, options: tuple[str, ...] | list[str]) -> str:
    """One of a fixed set of strings."""
    if value not in options:
        raise ParameterError(f"{name}={value!r} must be one of {', '.join(map(repr, options))}", parameter=name)
    return value


def frozen_mapping(value: Mapping[str, Any] | None) -> Mapping[str, str]:
    """A read-only ``str → str`` copy of the metadata *value* (None: empty); values are turned into strings."""
    if value is None:
        return MappingProxyType({})
    if not isinstance(value, Mapping):
        raise ParameterError(f"metadata must be a mapping of str to str, got {type(value).__name__}")
    out: dict[str, str] = {}
    for key, val in value.items():
        if not isinstance(key, str) or not key:
            raise ParameterError(f"metadata key {key!r} must be a non-empty string")
        out[key] = str(val)
    return MappingProxyType(out)
