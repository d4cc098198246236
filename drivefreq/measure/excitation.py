"""The excitation data object and what the signal generators share.

Every generator of :mod:`drivefreq.measure.signals` returns an
:class:`Excitation`: the command samples (in the SI unit of the input
quantity, amperes for ``current``), the sample rate, and what an estimator
needs to know (period length and excited lines of a periodic signal, the
impact interval, the steps of a stepped sine).

Amplitude conventions and seeding: :mod:`drivefreq.measure.signals`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from .. import quantities
from .._pickle import reduce_through_init
from ..errors import ParameterError

__all__ = ["Excitation", "SineStep", "as_generator"]

Kind = Literal["random", "multisine", "chirp", "stepped-sine", "impact"]


@dataclass(frozen=True, kw_only=True, eq=False)
class SineStep:
    """One step of a stepped sine: frequency and where it sits in the record.

    Attributes
    ----------
    f_hz : float
        Frequency of the step in Hz.
    start : int
        First sample of the step.
    settle_samples : int
        Samples left for the transient to decay (not analysed).
    measure_samples : int
        Samples analysed after the settling.
    """

    f_hz: float
    start: int
    settle_samples: int
    measure_samples: int


@dataclass(frozen=True, kw_only=True, eq=False)
class Excitation:
    """A sampled command signal and its design.

    Attributes
    ----------
    kind : {"random", "multisine", "chirp", "stepped-sine", "impact"}
    values : ndarray, shape (n,)
        Command samples, SI unit of ``quantity`` (A for current); read-only.
    fs_hz : float
        Sample rate in Hz.
    quantity : str
        Input quantity the signal drives (default ``current``).
    period_samples : int or None
        Samples per period of a periodic signal (multisine, chirp).
    excited_lines : ndarray of int or None
        DFT lines (per period, ``f = k fs / period_samples``) that carry
        power, for multisines and chirps.
    segment_samples : int or None
        Samples between two impacts (one analysis segment each).
    steps : tuple of SineStep or None
        The steps of a stepped sine.
    metadata : mapping of str to str
        ``amplitude_a``, ``amplitude_pct``, band, seed, ...
    """

    kind: Kind
    values: np.ndarray
    fs_hz: float
    quantity: str = "current"
    period_samples: int | None = None
    excited_lines: np.ndarray | None = None
    segment_samples: int | None = None
    steps: tuple[SineStep, ...] | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)

    __reduce__ = reduce_through_init  # picklable although it holds read-only mappings

    def __post_init__(self) -> None:
        v.choice("kind", self.kind, ("random", "multisine", "chirp", "stepped-sine", "impact"))
        object.__setattr__(self, "values", v.frozen_array("values", self.values))
        object.__setattr__(self, "fs_hz", v.positive("fs_hz", self.fs_hz, unit="Hz"))
        object.__setattr__(self, "quantity", quantities.check_input(self.quantity, what="quantity"))
        if self.period_samples is not None:
            p = v.positive_int("period_samples", self.period_samples, minimum=2)
            if self.values.size % p:
                raise ParameterError(
                    f"values has {self.values.size} samples, not a whole number of periods of period_samples={p}"
                )
            object.__setattr__(self, "period_samples", p)
        if self.excited_lines is not None:
            lines = np.array(self.excited_lines, dtype=np.int64)
            lines.setflags(write=False)
            object.__setattr__(self, "excited_lines", lines)
        if self.segment_samples is not None:
            object.__setattr__(self, "segment_samples", v.positive_int("segment_samples", self.segment_samples))
        if self.steps is not None:
            object.__setattr__(self, "steps", tuple(self.steps))
        object.__setattr__(self, "metadata", v.frozen_mapping(self.metadata))

    def __len__(self) -> int:
        return int(self.values.size)

    @property
    def t_s(self) -> np.ndarray:
        """Sample times ``k / fs_hz`` in s."""
        return np.arange(self.values.size) / self.fs_hz

    @property
    def duration_s(self) -> float:
        """Record length ``n / fs_hz`` in s."""
        return self.values.size / self.fs_hz

    @property
    def rms(self) -> float:
        """RMS value of the samples (unit of ``quantity``)."""
        return float(np.sqrt(np.mean(self.values**2)))

    @property
    def peak(self) -> float:
        """Largest absolute sample (unit of ``quantity``)."""
        return float(np.max(np.abs(self.values)))

    @property
    def n_periods(self) -> int | None:
        """Number of periods of a periodic signal, else None."""
        return None if self.period_samples is None else self.values.size // self.period_samples

    @property
    def excited_f_hz(self) -> np.ndarray | None:
        """Frequencies of ``excited_lines`` in Hz, or None."""
        if self.excited_lines is None or self.period_samples is None:
            return None
        return self.excited_lines * (self.fs_hz / self.period_samples)


# ------------------------------------------------------------------ helpers
def as_generator(rng: Any, *, what: str = "rng") -> np.random.Generator:
    """A :class:`numpy.random.Generator` from a Generator or an int seed."""
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ParameterError(f"{what}={rng!r} must be a numpy.random.Generator or an int seed >= 0")


def level(
    amplitude_a: float | None, amplitude_pct: float | None, current_limit_a: float | None, quantity: str
) -> tuple[float, dict[str, str]]:
    """The amplitude in SI units and the metadata that records it."""
    if (amplitude_a is None) == (amplitude_pct is None):
        raise ParameterError("give exactly one of amplitude_a and amplitude_pct")
    if amplitude_a is not None:
        a = v.positive("amplitude_a", amplitude_a, unit=quantities.unit(quantity))
        meta = {"amplitude_a": repr(a)}
        if current_limit_a is not None and quantity == "current":
            limit = v.positive("current_limit_a", current_limit_a, unit="A")
            meta.update(amplitude_pct=repr(100.0 * a / limit), current_limit_a=repr(limit))
        return a, meta
    if quantity != "current":
        raise ParameterError(
            f"amplitude_pct is a percentage of the current limit; quantity={quantity!r} needs amplitude_a"
        )
    if current_limit_a is None:
        raise ParameterError("amplitude_pct needs current_limit_a (the axis's current limit in A)")
    pct = v.positive("amplitude_pct", amplitude_pct, unit="%")
    limit = v.positive("current_limit_a", current_limit_a, unit="A")
    a = pct / 100.0 * limit
    return a, {"amplitude_a": repr(a), "amplitude_pct": repr(pct), "current_limit_a": repr(limit)}


def band(f_lo_hz: float, f_hi_hz: float, fs_hz: float) -> tuple[float, float]:
    lo = v.nonnegative("f_lo_hz", f_lo_hz, unit="Hz")
    hi = v.positive("f_hi_hz", f_hi_hz, unit="Hz")
    if hi <= lo:
        raise ParameterError(f"f_hi_hz={hi!r} must be > f_lo_hz={lo!r}")
    if hi >= fs_hz / 2:
        raise ParameterError(f"f_hi_hz={hi!r} must be below the Nyquist frequency fs_hz/2={fs_hz / 2!r} Hz")
    return lo, hi


def dft_lines(lo: float, hi: float, fs_hz: float, n: int, grid: str) -> np.ndarray:
    """DFT lines k (of an n-sample period) with lo <= k fs/n <= hi on the chosen grid."""
    df = fs_hz / n
    k = np.arange(max(1, math.ceil(lo / df - 1e-9)), math.floor(hi / df + 1e-9) + 1)
    if grid == "odd":
        k = k[k % 2 == 1]
    elif grid == "odd-odd":
        k = k[k % 4 == 1]
    if k.size == 0:
        raise ParameterError(
            f"no DFT line of the {grid} grid (spacing {df:g} Hz) lies in [{lo:g}, {hi:g}] Hz; "
            "widen the band or lengthen the period"
        )
    return k
