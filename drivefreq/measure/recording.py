"""Time-series recordings: named channels sampled at one rate.

A :class:`Recording` is what a test rig (real or :class:`~drivefreq.measure.Rig`)
produces and what the FRF estimators consume. Channels are selected by name;
a leading minus flips the sign (``"-theta_my"``), for sensors mounted with
the opposite sign convention.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .. import _validate as v
from .. import quantities
from .._pickle import reduce_through_init
from ..errors import DataError, ParameterError

__all__ = ["Recording"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Recording:
    """Channels sampled at ``fs_hz``.

    Parameters
    ----------
    channels : mapping of str to array_like
        Channel name → samples (1-D, all of the same length, >= 2 samples).
        Missing samples (dropouts) may be NaN; they are reported by
        :meth:`quality` and rejected by the estimators, never filled in.
    fs_hz : float
        Sample rate in Hz.
    quantities : mapping of str to str, optional
        Channel name → quantity name (``"tach": "motor-velocity"``) where known.
    metadata : mapping of str to str, optional
        Provenance (source file, seed, excitation, ...).
    source : str
        Where the data came from (a file name, or ``"simulated"``); used in messages.

    Raises
    ------
    ParameterError
        No channels, unequal lengths, a channel name that is empty, has a
        comma or starts with ``-``, infinite samples, or an unknown quantity.
    """

    channels: Mapping[str, np.ndarray]
    fs_hz: float
    quantities: Mapping[str, str] = field(default_factory=dict)
    metadata: Mapping[str, str] = field(default_factory=dict)
    source: str = ""

    __reduce__ = reduce_through_init  # picklable although it holds read-only mappings

    def __post_init__(self) -> None:
        if not isinstance(self.channels, Mapping) or not self.channels:
            raise ParameterError("channels must be a non-empty mapping of name to samples")
        out: dict[str, np.ndarray] = {}
        length = None
        for name, data in self.channels.items():
            if (
                not isinstance(name, str)
                or not name.strip()
                or name != name.strip()
                or "," in name
                or name.startswith("-")
            ):
                raise ParameterError(
                    f"channel name {name!r} must be non-empty, without commas, surrounding "
                    "spaces or a leading '-' (which means 'flip the sign')"
                )
            arr = v.frozen_array(f"channel {name!r}", data, allow_nan=True)
            if length is None:
                length = arr.size
            elif arr.size != length:
                raise ParameterError(f"channel {name!r} has {arr.size} samples, the others {length}")
            out[name] = arr
        if length is None or length < 2:  # None: no channel (refused above)
            raise ParameterError(f"a recording needs at least 2 samples, got {length}")
        object.__setattr__(self, "channels", MappingProxyType(out))
        object.__setattr__(self, "fs_hz", v.positive("fs_hz", self.fs_hz, unit="Hz"))
        qty: dict[str, str] = {}
        for name, q in dict(self.quantities or {}).items():
            if name not in out:
                raise ParameterError(f"quantities names channel {name!r}, which is not in the recording")
            qty[name] = self.check_quantity(q, channel=name)
        object.__setattr__(self, "quantities", MappingProxyType(qty))
        object.__setattr__(self, "metadata", v.frozen_mapping(self.metadata))
        object.__setattr__(self, "source", str(self.source))

    @staticmethod
    def check_quantity(q: object, *, channel: str = "") -> str:
        """*q* if it is an input or output quantity name, else ParameterError."""
        if isinstance(q, str) and q in quantities.INPUTS:
            return q
        return quantities.check_output(q, what=f"quantity of channel {channel!r}" if channel else "quantity")

    # ----------------------------------------------------------------- views
    def __len__(self) -> int:
        return int(next(iter(self.channels.values())).size)

    def __repr__(self) -> str:
        src = f", source={self.source!r}" if self.source else ""
        return (
            f"Recording({len(self.channels)} channels × {len(self)} samples at {self.fs_hz:g} Hz: "
            f"{', '.join(self.channels)}{src})"
        )

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names in order."""
        return tuple(self.channels)

    @property
    def duration_s(self) -> float:
        """``n / fs_hz`` in s."""
        return len(self) / self.fs_hz

    @property
    def t_s(self) -> np.ndarray:
        """Sample times ``k / fs_hz`` in s, starting at 0."""
        return np.arange(len(self)) / self.fs_hz

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""

    @staticmethod
    def split_sign(spec: str) -> tuple[str, float]:
        """``("theta", -1.0)`` for ``"-theta"``, ``("theta", 1.0)`` for ``"theta"``."""
        if not isinstance(spec, str) or not spec.strip():
            raise ParameterError(f"channel={spec!r} must be a channel name, optionally with a leading '-'")
        spec = spec.strip()
        if spec.startswith("-"):
            return spec[1:].strip(), -1.0
        return spec, 1.0

    def channel(self, spec: str) -> np.ndarray:
        """Samples of channel *spec*; ``"-name"`` returns the negated samples.

        Raises
        ------
        DataError
            If there is no such channel (the message lists the channels).
        """
        name, sign = self.split_sign(spec)
        if name not in self.channels:
            why = self.metadata.get("ignored_variables.reasons")  # a file's variables that are no channels
            raise DataError(
                f"{self._where()}no channel {name!r}; the recording has {', '.join(self.channels)}"
                + (f"; not channels: {why}" if why else "")
            )
        data = self.channels[name]
        return data if sign > 0 else -data

    def quantity(self, spec: str) -> str | None:
        """The quantity recorded by channel *spec* (sign ignored), if known."""
        name, _ = self.split_sign(spec)
        self.channel(name)
        return self.quantities.get(name)

    def select(self, start: int = 0, stop: int | None = None) -> Recording:
        """Samples ``start:stop`` of every channel as a new recording (an explicit trim)."""
        n = len(self)
        stop = n if stop is None else stop
        if not (
            isinstance(start, (int, np.integer)) and isinstance(stop, (int, np.integer)) and 0 <= start < stop <= n
        ):
            raise ParameterError(f"select({start!r}, {stop!r}) must satisfy 0 <= start < stop <= {n}")
        meta = dict(self.metadata)
        meta["selected_samples"] = f"{start}:{stop}"
        return dataclasses.replace(self, channels={k: a[start:stop] for k, a in self.channels.items()}, metadata=meta)

    def quality(
        self,
        channels: Any = None,
        *,
        period_samples: int | None = None,
        skip_periods: int = 0,
        spike_threshold: float = 10.0,
        min_held_samples: int = 10,
    ) -> Any:
        """Spikes and dropouts of the channels (all by default); see :func:`check_quality`."""
        from .quality import check_quality

        names = self.names if channels is None else [self.split_sign(c)[0] for c in channels]
        return check_quality(
            {n: self.channel(n) for n in names},
            fs_hz=self.fs_hz,
            period_samples=period_samples,
            skip_periods=skip_periods,
            spike_threshold=spike_threshold,
            min_held_samples=min_held_samples,
        )
