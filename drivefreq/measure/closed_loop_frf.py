"""FRFs of a closed-loop test: the plant with the excitation as the reference, and the loop's S and T.

In closed loop the current ``u`` and the velocity ``y`` both carry the
sensor noise the controller feeds back, so ``u`` is correlated with the
noise on ``y`` and the H1 estimate ``S_uy/S_uu`` is biased (towards
``-1/K`` where the noise dominates). The excitation ``r`` is not: it is the
drive's own digital signal, independent of the noise. With ``r`` as the
reference (the three-channel or joint input-output method; Wellstead,
*Automatica* 17, 1981, 55–69; Forssell & Ljung, *Automatica* 35, 1999,
1215–1241)::

    Ĝ = S_ry / S_ru          (cross spectra S_ab = E[A* B], as in :mod:`.estimate`)

estimates the FRF from ``u`` to ``y`` consistently: ``S_ry = G S_ru`` because
the noise is uncorrelated with ``r``, whatever loop produced ``u``.

Uncertainty
-----------
To first order in the noise, with ``v = y - G u`` the part of ``y`` the
relation ``y = G u`` does not explain (noise only: the ``r``-driven parts
cancel) and ``n_d`` the equivalent number of independent segments
(:func:`~drivefreq.measure.equivalent_averages`)::

    Ĝ - G = Σ R* V / Σ R* U,      E|Ĝ - G|² = S_rr S_vv / (n_d |S_ru|²),
    S_vv  = S_yy + |G|² S_uu - 2 Re(G S_yu)

the delta-method variance of a ratio of two cross spectra with correlated
input and output noise (Pintelon & Schoukens, *System Identification: A
Frequency Domain Approach*, 2nd ed., 2012, ch. 2, the errors-in-variables
FRF with a reference; Bendat & Piersol, *Random Data*, 4th ed., 2010, §9.2
for the single-input case). In coherences (``c_ab = S_ab/√(S_aa S_bb)``,
``γ²_ab = |c_ab|²``) it reads::

    E|Ĝ - G|² / |G|² = [1 + γ²_ry/γ²_ru - 2 Re(c_ry c_yu / c_ru)] / (n_d γ²_ry)

which for an open-loop record (``u = r``) is Bendat & Piersol's
``(1 - γ²)/(n_d γ²)`` of H1 (eq. 9.73), the same number :func:`~drivefreq.measure.welch_frf`
gives (tested). The window's leakage bias is added as for the Welch
estimates (:mod:`.estimate`), applied to ``Ĝ``. The FRF's ``coherence`` is
the *equivalent* coherence ``|Ĝ|²/(|Ĝ|² + n_d σ²)`` of that random error
``σ``, the value for which Bendat & Piersol's formula gives it back
(:meth:`~drivefreq.FRF.uncertainty`), so the file format's coherence →
uncertainty route stays honest.

The per-period variant (periodic ``r``) is the per-period estimator on ``u``
and ``y`` (:func:`~drivefreq.measure.periodic_frf`: ``Ȳ/Ū`` at the lines ``r``
excites, which equals ``Σ R* Y / Σ R* U`` for an exactly periodic ``r``,
with the variance from the spread of the periods, covariance of ``U`` and
``Y`` included: Pintelon & Schoukens 2012, ch. 2).

Loop functions
--------------
``L = C·P`` (negative feedback, :mod:`drivefreq.design`),
``S = 1/(1 + L)``, ``T = L/(1 + L) = 1 - S``. From the same records
(:func:`loop_frfs`, the H1 estimate from ``r``, unbiased as ``r`` is noise
free):

- excitation at the current command: ``S = S_ru/S_rr`` with ``u`` the
  current command the excitation was added to (``u = r + c``,
  ``c = -T r + …``), and ``T = 1 - S``;
- excitation at the velocity reference: ``T = S_ry/S_rr`` with ``y`` the
  fed-back velocity, and ``S = 1 - T`` (the velocity error per reference).

Both share the estimate's uncertainty.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from .. import quantities
from ..chain import MeasurementChain
from ..errors import DataError, ParameterError
from ..frf import FRF
from ._spectra import averaged_spectra
from .estimate import Detrend, Window, _pair, _segments, _with_leakage, equivalent_averages
from .periodic import PeriodicFRF, periodic_frf

__all__ = ["three_channel_frf", "three_channel_periodic_frf", "loop_frfs", "LoopFRFs"]

#: Largest deviation of a period of the reference from its first used period, relative to its peak, for the
#: per-period estimate (the reference is a drive's digital signal; 1e-9 leaves room for files written with 12
#: significant digits).
PERIODIC_TOLERANCE = 1e-9
#: Default floor of the reference's power, dB below its strongest line, of the lines the Welch estimate reports
#: (chosen as periodic_frf's detection of excited lines: far below any line a designer excites, far above the
#: leakage of a Hann window 4 lines outside a band, -50 dB).
MIN_REFERENCE_DB = -40.0


def three_channel_frf(
    r: Any,
    u: Any,
    y: Any,
    *,
    fs_hz: float,
    nperseg: int,
    noverlap: int | None = None,
    window: Window = "hann",
    detrend: Detrend = "mean",
    input: str = "current",
    output: str = "motor-velocity",
    f_lo_hz: float | None = None,
    f_hi_hz: float | None = None,
    min_reference_db: float = MIN_REFERENCE_DB,
    metadata: Mapping[str, str] | None = None,
    chain: MeasurementChain | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> FRF:
    """Welch three-channel estimate ``S_ry/S_ru`` of the FRF ``u → y`` with reference *r* (module docstring).

    Parameters
    ----------
    r, u, y : array_like, shape (n,)
        The excitation (reference), the input (e.g. current command or
        measured current, A) and the output (SI units).
    fs_hz, nperseg, noverlap, window, detrend, f_lo_hz, f_hi_hz, metadata, progress
        As for :func:`~drivefreq.measure.welch_frf` (progress counts the
        three cross spectra's segments).
    input, output : str
        Quantity names of the FRF ``u → y``.
    min_reference_db : float
        Lines where the reference's power is more than this many dB below
        its strongest line (in the band) are not reported (< 0; default
        :data:`MIN_REFERENCE_DB`). Where the excitation has no power the
        ratio tends to the relation of the fed-back noise, ``u = -K y``, i.e.
        to ``-1/K`` (the inverse controller), not to the plant, and the
        uncertainty above does not show it (the residual ``y - Ĝ u`` vanishes
        there): the lines are left out and counted in the metadata
        (``unreported_lines``).
    chain : MeasurementChain, optional
        The caller's part of the measurement chain (the hold, the excitation,
        the sensor chain).

    Returns
    -------
    FRF
        ``h``, the equivalent ``coherence``, ``std``, ``n_averages = floor(n_d)``;
        the chain (*chain*, with ``estimator = "three-channel"``, the window,
        ``nperseg`` and ``fs_hz``), metadata ``loop: closed``.

    Raises
    ------
    ParameterError
        Bad sizes or options (the rules of :func:`~drivefreq.measure.welch_frf`).
    DataError
        Missing samples, no reference power at a reported line, or a
        reference uncorrelated with the input there.
    """
    fs = v.positive("fs_hz", fs_hz, unit="Hz")
    v.choice("detrend", detrend, ("none", "mean", "linear"))
    r, u = _pair(r, u, names=("r", "u"))
    _, y = _pair(r, y, names=("r", "y"))
    w, nper, nover, step, k_seg, unused, f_all, keep = _segments(
        r.size, fs, nperseg=nperseg, noverlap=noverlap, window=window, detrend=detrend, f_lo_hz=f_lo_hz, f_hi_hz=f_hi_hz
    )

    def part(i: int) -> Callable[[int, int], None] | None:
        return None if progress is None else (lambda done, _: progress(i * k_seg + done, 3 * k_seg))

    kw = {"step": step, "n_segments": k_seg, "detrend": detrend}
    srr, suu, sru = averaged_spectra(r, u, w, progress=part(0), **kw)
    _, syy, sry = averaged_spectra(r, y, w, progress=part(1), **kw)
    _, _, suy = averaged_spectra(u, y, w, progress=part(2), **kw)
    floor = v.real_scalar("min_reference_db", min_reference_db, unit="dB")
    if floor >= 0:
        raise ParameterError(f"min_reference_db={floor!r} must be < 0 dB", parameter="min_reference_db")
    excited = keep & (srr >= np.max(srr[keep]) * 10 ** (floor / 10))
    sel = np.flatnonzero(excited)
    for bad, what in (
        (srr[sel] <= 0, "the reference has no power"),
        (sru[sel] == 0, "the reference and the input are uncorrelated"),
    ):
        if np.any(bad):
            raise DataError(
                f"{what} at f={f_all[sel[np.flatnonzero(bad)[0]]]:g} Hz, so the three-channel FRF is "
                "undefined there; restrict the band with f_lo_hz/f_hi_hz"
            )
    n_d = equivalent_averages(w, k_seg, step)
    with np.errstate(divide="ignore", invalid="ignore"):  # lines outside the band may have no power
        h = sry / sru
        mag2 = h.real**2 + h.imag**2
        svv = np.maximum(syy + mag2 * suu - 2.0 * np.real(h * np.conj(suy)), 0.0)
        var = srr * svv / (n_d * (sru.real**2 + sru.imag**2))
        coh = mag2 / (mag2 + n_d * var)
        # a ratio of smoothed spectra, not a smoothed FRF (no stencil): the smoothing bias goes into std
        std = _with_leakage(h, np.sqrt(var), window)
    h, std, coh = h[sel], std[sel], np.where(np.isfinite(coh[sel]), coh[sel], 0.0)
    meta = {
        "method": "welch",
        "loop": "closed",
        "noverlap": str(nover),
        "n_segments": str(k_seg),
        "n_equivalent": f"{n_d:.6g}",
        "unused_samples": str(unused),
        "detrend": detrend,
        "coherence_kind": "equivalent",
        "min_reference_db": repr(floor),
        "unreported_lines": str(int(np.count_nonzero(keep)) - sel.size),
    }
    meta.update(metadata or {})
    own = (chain or MeasurementChain()).replace(fs_hz=fs, estimator="three-channel", window=window, nperseg=nper)
    return FRF(
        f_hz=f_all[sel],
        h=h,
        input=input,
        output=output,
        coherence=np.clip(coh, 0.0, 1.0),
        std=std,
        n_averages=max(1, math.floor(n_d)),
        metadata=meta,
        chain=own,
    )


def three_channel_periodic_frf(
    r: Any,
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
    """Per-period three-channel estimate of the FRF ``u → y`` for a periodic reference *r* (module docstring).

    The lines are those *r* excites (*excited_lines*, or detected from *r*
    with *min_input_db* as :func:`~drivefreq.measure.periodic_frf` does);
    the estimate is :func:`~drivefreq.measure.periodic_frf` of *u* and *y*
    at them.

    Raises
    ------
    DataError
        A reference that is not periodic with *period_samples* (to
        :data:`PERIODIC_TOLERANCE` of its peak), missing samples, or what
        :func:`~drivefreq.measure.periodic_frf` refuses.
    ParameterError
        Bad options (those of :func:`~drivefreq.measure.periodic_frf`).
    """
    r, u = _pair(r, u, names=("r", "u"))
    _, y = _pair(r, y, names=("r", "y"))
    # the lines r excites, by periodic_frf's own rules (and checks of the options)
    ref = periodic_frf(
        r,
        r,
        fs_hz=fs_hz,
        period_samples=period_samples,
        drop_periods=drop_periods,
        excited_lines=excited_lines,
        min_input_db=min_input_db,
        input="current",
        output="current",
    )
    p = int(period_samples)
    periods = r[int(drop_periods) * p :].reshape(-1, p)
    deviation = np.max(np.abs(periods - periods[0]), axis=1)
    peak = float(np.max(np.abs(periods[0])))
    if np.any(deviation > PERIODIC_TOLERANCE * peak):
        k = int(np.flatnonzero(deviation > PERIODIC_TOLERANCE * peak)[0])
        raise DataError(
            f"the reference is not periodic with period_samples={p}: period {k + int(drop_periods)} "
            f"differs from period {int(drop_periods)} by {deviation[k]:.3g} (peak {peak:.3g}); the "
            "per-period three-channel estimate needs an exactly periodic reference (use the Welch "
            "estimate)",
            parameter="period_samples",
        )
    lines = np.rint(ref.frf.f_hz * p / float(fs_hz)).astype(np.int64)
    meta = {"loop": "closed", **(metadata or {})}
    res = periodic_frf(
        u,
        y,
        fs_hz=fs_hz,
        period_samples=p,
        drop_periods=drop_periods,
        excited_lines=lines,
        input=input,
        output=output,
        metadata=meta,
        chain=chain,
    )
    return dataclasses.replace(
        res, frf=res.frf.replace(chain=(res.frf.chain or MeasurementChain()).replace(estimator="three-channel"))
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopFRFs:
    """The loop's sensitivity and complementary sensitivity from a closed-loop test (:func:`loop_frfs`).

    Attributes
    ----------
    sensitivity : FRF
        ``S = 1/(1 + L)``.
    complementary : FRF
        ``T = L/(1 + L) = 1 - S``.
    excite : {"current", "reference"}
        Where the excitation entered.
    """

    sensitivity: FRF
    complementary: FRF
    excite: str


def loop_frfs(h_rx: FRF, *, excite: Literal["current", "reference"]) -> LoopFRFs:
    """S and T from the H1 estimate *h_rx* from the excitation to the loop signal it drives (module docstring).

    Parameters
    ----------
    h_rx : FRF
        For ``excite="current"`` the FRF excitation → current command
        (``current → current``), which is ``S``; for ``"reference"`` the FRF
        velocity reference → fed-back velocity (``velocity-command →`` a
        rotational velocity), which is ``T``. Welch
        (:func:`~drivefreq.measure.welch_frf`) or per-period.
    excite : {"current", "reference"}

    Returns
    -------
    LoopFRFs
        Both with ``h_rx``'s uncertainty, coherence and lines; the metadata
        says which function each is (``loop_function``).

    Raises
    ------
    ParameterError
        An unknown *excite*, or *h_rx* between the wrong quantities for it.
    """
    v.choice("excite", excite, ("current", "reference"))
    if not isinstance(h_rx, FRF):
        raise ParameterError(f"h_rx must be an FRF, got {type(h_rx).__name__}")
    if excite == "current":
        ok = h_rx.input == "current" and h_rx.output == "current"
        need = "excitation at the current command → current command (current → current)"
    else:
        ok = h_rx.input == "velocity-command" and quantities.unit(h_rx.output) == "rad/s"
        need = "velocity reference → fed-back velocity (velocity-command → a rotational velocity)"
    if not ok:
        raise ParameterError(
            f"for excite={excite!r} the loop functions need the FRF {need}, got {h_rx.input} → {h_rx.output}"
        )
    direct, other = ("sensitivity", "complementary") if excite == "current" else ("complementary", "sensitivity")
    base = {**h_rx.metadata, "loop": "closed", "loop.excite": excite}
    first = h_rx.replace(metadata={**base, "loop_function": direct})
    second = h_rx.replace(h=1.0 - h_rx.h, metadata={**base, "loop_function": other})
    found = {direct: first, other: second}
    return LoopFRFs(sensitivity=found["sensitivity"], complementary=found["complementary"], excite=excite)
