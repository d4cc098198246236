"""The per-period FRF estimator for periodic excitation (multisine, periodic chirp).

With an integer number of periods ``R`` of a periodic command, each period
``r`` gives spectra ``U_r(k)``, ``Y_r(k)`` at the DFT lines ``k`` of one
period (no window, no leakage). The estimate and its uncertainty come from
the mean and the spread over the periods (Pintelon & Schoukens, *System
Identification: A Frequency Domain Approach*, 2nd ed., 2012, §2.4 and §7.2)::

    Ū = mean_r U_r,  Ȳ = mean_r Y_r,  Ĥ = Ȳ / Ū
    σ²_Y = Σ_r |Y_r - Ȳ|² / (R-1)    (and σ²_U, σ_YU alike)
    var Ĥ ≈ (σ²_Y + |Ĥ|² σ²_U - 2 Re(conj(Ĥ) σ_YU)) / (R |Ū|²)

so the noise variance is measured, not modelled. Spectra are amplitude
spectra ``2 |DFT| / P`` (the amplitude of the sinusoid at the line). The
first periods hold the start-up transient: drop them (``drop_periods``).

At lines that are *not* excited the output holds only noise and nonlinear
distortion. An odd-odd multisine (lines ``k = 1, 5, 9, …``) leaves the odd
lines ``3, 7, …`` and the even lines free: a level there above the noise
floor (``σ_Y/√R``) reveals odd resp. even nonlinear distortion
(Pintelon & Schoukens 2012, §3.4). Their level gives the FRF's
``std_distortion`` at the excited lines (:mod:`drivefreq.measure.distortion`),
and the metadata ``nonlinear_distortion`` says whether the data allowed it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..chain import MeasurementChain
from ..errors import DataError, ParameterError
from ..frf import FRF
from .distortion import distortion_std
from .estimate import _pair

__all__ = ["PeriodicFRF", "LineLevels", "periodic_frf"]


@dataclass(frozen=True, kw_only=True, eq=False)
class LineLevels:
    """Output levels at lines that carry no excitation.

    Attributes
    ----------
    f_hz : ndarray
        Line frequencies in Hz.
    odd : ndarray of bool
        True for odd line numbers ``k`` (odd distortion), False for even.
    level : ndarray
        Amplitude ``|Ȳ|`` of the period-averaged output (unit of the output).
    noise : ndarray
        Its standard deviation ``σ_Y/√R`` from the spread over periods.
    """

    f_hz: np.ndarray
    odd: np.ndarray
    level: np.ndarray
    noise: np.ndarray


@dataclass(frozen=True, kw_only=True, eq=False)
class PeriodicFRF:
    """Result of :func:`periodic_frf`.

    Attributes
    ----------
    frf : FRF
        Estimate at the excited lines, with ``std`` from the spread,
        ``coherence`` over periods and ``n_averages`` = periods used.
    n_periods : int
        Periods used.
    dropped_periods : int
        Periods dropped at the start.
    output_level, output_noise : ndarray
        ``|Ȳ|`` and ``σ_Y/√R`` at the excited lines (output unit).
    nonexcited : LineLevels or None
        Levels at the free lines between the lowest and highest excited
        line (None when every line in the band is excited).
    """

    frf: FRF
    n_periods: int
    dropped_periods: int
    output_level: np.ndarray
    output_noise: np.ndarray
    nonexcited: LineLevels | None

    def levels_db(self) -> dict[str, float]:
        """Mean power at the free odd and even lines and the noise floor, in dB re the excited output.

        Keys ``odd``, ``even`` (nonlinear distortion plus noise) and ``noise``
        (the mean of ``output_noise²``). A key is missing when there are no
        such lines.
        """
        ref = float(np.mean(self.output_level**2))
        out = {"noise": 10 * math.log10(max(float(np.mean(self.output_noise**2)), 1e-300) / ref)}
        ne = self.nonexcited
        if ne is not None:
            for key, sel in (("odd", ne.odd), ("even", ~ne.odd)):
                if np.any(sel):
                    out[key] = 10 * math.log10(max(float(np.mean(ne.level[sel] ** 2)), 1e-300) / ref)
        return out


def periodic_frf(
    u: Any,
    y: Any,
    *,
    fs_hz: float,
    period_samples: int,
    drop_periods: int = 0,
    excited_lines: Any = None,
    min_input_db: float = -40.0,
    input: str = "current",
    output: str = "motor-velocity",
    metadata: Mapping[str, str] | None = None,
    chain: MeasurementChain | None = None,
) -> PeriodicFRF:
    """Per-period FRF estimate of a periodically excited record (module docstring).

    Parameters
    ----------
    u, y : array_like, shape (n,)
        Input and output samples; ``n`` must be a whole number of periods.
    fs_hz : float
        Sample rate in Hz.
    period_samples : int
        Samples per period ``P``; lines are ``k fs_hz / P``.
    drop_periods : int
        Periods dropped at the start (transient); at least 2 must remain.
    excited_lines : array_like of int, optional
        Line numbers ``k`` to estimate at (``Excitation.excited_lines``).
        Default: the lines where the input amplitude is within
        ``min_input_db`` dB of its largest line.
    min_input_db : float
        Threshold of that detection, < 0 (default −40 dB, a choice: far
        above the numerical floor of an exactly periodic command, far below
        any line a designer excites on purpose).
    input, output : str
        Quantity names.
    metadata : mapping, optional
        Provenance added to the FRF's metadata.
    chain : MeasurementChain, optional
        The caller's part of the measurement chain; ``fs_hz``, ``estimator =
        "periodic"``, ``window = "boxcar"`` (whole periods) and ``nperseg``
        (the period) are filled in.

    Returns
    -------
    PeriodicFRF

    Raises
    ------
    DataError
        The record is not a whole number of periods, has missing samples,
        or the input has no power at a requested line.
    ParameterError
        Bad options, fewer than 2 periods left, lines out of range.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    u, y = _pair(u, y)
    p = v.positive_int("period_samples", period_samples, minimum=4)
    if isinstance(drop_periods, bool) or not isinstance(drop_periods, (int, np.integer)) or drop_periods < 0:
        raise ParameterError(f"drop_periods={drop_periods!r} must be an integer >= 0", parameter="drop_periods")
    if p > u.size:
        raise ParameterError(
            f"period_samples={p} is longer than the record ({u.size} samples)", parameter="period_samples"
        )
    if u.size % p:
        raise DataError(
            f"the record has {u.size} samples = {u.size / p:.6g} periods of period_samples={p}; the "
            "periodic estimator needs whole periods: check period_samples (the excitation's period), "
            f"or cut the record to {u.size // p * p} samples (Recording.select(0, {u.size // p * p}))",
            parameter="period_samples",
        )
    total = u.size // p
    r = total - int(drop_periods)
    if r < 2:
        raise ParameterError(
            f"the record holds {total} periods of period_samples={p}; drop_periods={drop_periods} "
            f"leaves {r}, and at least 2 are needed to measure the noise from the spread between "
            "periods",
            parameter="drop_periods",
        )
    start = int(drop_periods) * p
    scale = 2.0 / p
    uk = np.fft.rfft(u[start:].reshape(r, p), axis=1) * scale
    yk = np.fft.rfft(y[start:].reshape(r, p), axis=1) * scale
    ubar, ybar = uk.mean(axis=0), yk.mean(axis=0)
    n_lines = p // 2 + 1
    if excited_lines is None:
        mag = np.abs(ubar)
        mag[0] = 0.0
        thr = v.real_scalar("min_input_db", min_input_db, unit="dB")
        if thr >= 0:
            raise ParameterError(f"min_input_db={thr!r} must be < 0 dB")
        lines = np.flatnonzero(mag >= mag.max() * 10 ** (thr / 20)) if mag.max() > 0 else np.zeros(0, int)
        if lines.size == 0:
            raise DataError("the input has no power at any line; is it the excitation channel?")
    else:
        lines = np.unique(np.asarray(excited_lines, dtype=np.int64))
        if lines.size == 0 or lines[0] < 1 or lines[-1] >= n_lines:
            raise ParameterError(f"excited_lines must be line numbers in [1, {n_lines - 1}]")
        floor = 1e-12 * float(np.max(np.abs(ubar[1:]))) if n_lines > 1 else 0.0
        weak = np.abs(ubar[lines]) <= floor  # rounding level of the largest line
        if np.any(weak):
            bad = int(lines[np.flatnonzero(weak)[0]])
            raise DataError(
                f"the input has no power at line {bad} ({bad * fs / p:g} Hz): below 1e-12 of its largest line"
            )
    du, dy = uk - ubar, yk - ybar
    var_u = np.sum(np.abs(du) ** 2, axis=0) / (r - 1)
    var_y = np.sum(np.abs(dy) ** 2, axis=0) / (r - 1)
    cov_yu = np.sum(dy * du.conj(), axis=0) / (r - 1)
    h = ybar[lines] / ubar[lines]
    var_h = (var_y[lines] + np.abs(h) ** 2 * var_u[lines] - 2 * np.real(np.conj(h) * cov_yu[lines])) / (
        r * np.abs(ubar[lines]) ** 2
    )
    std = np.sqrt(np.maximum(var_h, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        num = np.abs(np.sum(uk[:, lines].conj() * yk[:, lines], axis=0)) ** 2
        den = np.sum(np.abs(uk[:, lines]) ** 2, axis=0) * np.sum(np.abs(yk[:, lines]) ** 2, axis=0)
        coh = np.clip(np.where(den > 0, num / den, 0.0), 0.0, 1.0)
    f_lines = np.arange(n_lines) * (fs / p)
    meta = {
        "method": "periodic",
        "period_samples": str(p),
        "n_periods": str(r),
        "dropped_periods": str(int(drop_periods)),
    }
    meta.update(metadata or {})
    own = (chain or MeasurementChain()).replace(fs_hz=fs, estimator="periodic", window="boxcar", nperseg=p)
    free = np.setdiff1d(np.arange(lines[0], lines[-1] + 1), lines)
    nonexc = None
    std_d = None
    if free.size:
        nonexc = LineLevels(
            f_hz=f_lines[free], odd=(free % 2 == 1), level=np.abs(ybar[free]), noise=np.sqrt(var_y[free] / r)
        )
        std_d = distortion_std(lines, ubar[lines], free, nonexc.level, nonexc.noise)
    meta["nonlinear_distortion"] = (
        "measured at the free lines between the excited ones (std_distortion)"
        if std_d is not None
        else "not measurable from these data: no free line between the excited ones of their kind (one realization "
        "of a full multisine); a multisine with lines left out, or several realizations, would tell"
    )
    frf = FRF(
        f_hz=f_lines[lines],
        h=h,
        input=input,
        output=output,
        coherence=coh,
        std=std,
        n_averages=r,
        std_distortion=std_d,
        metadata=meta,
        chain=own,
    )
    return PeriodicFRF(
        frf=frf,
        n_periods=r,
        dropped_periods=int(drop_periods),
        output_level=np.abs(ybar[lines]),
        output_noise=np.sqrt(var_y[lines] / r),
        nonexcited=nonexc,
    )
