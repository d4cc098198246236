"""How far a model is from measured FRFs, in units of the measurement noise.

Definitions (one measured FRF ``ĥ`` with standard uncertainty ``σ`` per line,
``σ² = E|ĥ - h|²``, see :class:`~drivefreq.FRF`; model response ``h_m``):

per-line errors
    ``err_db = 20 log10(|h_m| / |ĥ|)`` and ``err_deg = arg(h_m / ĥ)`` in
    degrees (principal value), the *normalized error* ``z = (h_m - ĥ) / σ``
    (complex; for a right model and circular Gaussian noise ``E|z|² = 1``).
χ² and χ² per line
    ``χ² = 2 Σ |z|²`` is a sum of ``2n`` unit-variance real terms (real and
    imaginary part of each line carry ``σ²/2``). A least-squares fit of ``p``
    identifiable real parameters removes ``p`` of the ``2n`` degrees of
    freedom, so ``dof = 2n - p`` and
    ``chi2_per_line = χ² / dof = Σ|z|² / (n - p/2)``, which is ≈ 1 (± √(2/dof))
    for a right model on honest data.
plain errors
    ``rms_db``, ``rms_deg`` (root mean square over the lines) and
    ``fit_pct = 100 (1 - ‖h_m - ĥ‖₂ / ‖ĥ‖₂)`` (the normalized root-mean-square
    fit of the complex response, 100 % when the model is exact).
used lines
    Lines above 0 Hz with a finite, positive ``σ`` of at most a quarter of
    ``|ĥ|`` (``σ/|ĥ| <= MAX_RELATIVE_STD = 0.25``, chosen). The fit works
    on ``log ĥ`` with the first-order uncertainty ``σ/|ĥ|``, which holds only
    while the noise is small against the signal; a noise-dominated line —
    typically an H1 estimate where the excitation has no power, whose
    ``|ĥ|`` is then anything — would enter with a meaningless log-residual.
    For an estimate from ``n_d`` averages at a line with no true coherence,
    ``σ/|ĥ| <= 0.25`` needs an estimated coherence above ``1/(1 + n_d/16)``
    (0.21 for ``n_d = 59``), which such a line reaches with negligible
    probability. Lines left out carry no usable magnitude or phase; they are
    left out of the fit and of these statistics and counted in
    ``n_excluded``. A line with ``σ = 0`` is an error: it cannot be
    weighted.
within noise
    ``chi2_per_line <= (1 + noise_tolerance) · χ²_{1-α}(dof) / dof`` with
    ``α = 0.01`` *and* no failing band (:func:`flagged_ranges`).
    ``noise_tolerance`` (default 0.25, chosen) allows for the uncertainty of
    ``σ`` itself: an uncertainty derived from coherence with a few tens of
    averages is an estimate whose square is easily 10–25 % off.
the noise σ
    ``std`` if the FRF has it (``noise_source = "std"``); else from
    ``coherence`` and ``n_averages`` (:meth:`~drivefreq.FRF.uncertainty`,
    ``"coherence"``); else estimated from the FRF itself
    (:func:`drivefreq.measure.estimate_noise`, ``"estimated"``): χ² then
    rests on that estimate, and every output says so. The statistics of
    several FRFs take the weakest source (estimated < coherence < std).
within distortion
    Where an FRF carries ``std_distortion`` (the stochastic nonlinear
    distortion ``σ_d`` measured beside the noise, :mod:`drivefreq.measure.distortion`),
    the same statistics with ``σ² + σ_d²`` in place of ``σ²``
    (``chi2_per_line_distortion``, ``within_distortion``; FRFs without it
    count with ``σ_d = 0``). A linear model that is within distortion but not
    within noise misses the data by what the nonlinear distortion explains.

The failing-band test (:func:`flagged_ranges`) runs windows of ``w = 1, 2,
4, …`` consecutive lines over ``z``; under the noise-only hypothesis
``S = 2 Σ_window |z|²`` is χ² with ``2w`` degrees of freedom. A window is
significant when ``S > (1 + noise_tolerance) · χ²_{1-α/M}(2w)``, where ``M``
is the number of windows tested (Bonferroni correction, family-wise
``α = 0.01`` per FRF), so honest data produce a false band in fewer than 1 %
of FRFs. The union of significant windows, trimmed to lines with
``|z| >= 1`` at its ends, gives the bands. Where σ is itself an estimate with ``ν`` degrees of
freedom (:func:`noise_dof`: ``ν = 38`` for the noise estimated from the FRF,
the pool of residuals it rests on; ``2(n - 1)`` for a std or coherence
from ``n`` averages or periods), ``S/2w`` is F-distributed with
``(2w, ν)`` degrees of freedom where the window shares one ``σ̂``, and the
window's threshold is ``(1 + noise_tolerance) · 2w · F_{1-α/M}(2w, ν)``:
what keeps the family-wise α with the estimate's own spread (a single line
needs ``|z|²`` 1.4 times the χ² threshold at ``ν = 38`` and 2.6 times at
``ν = 14``, eight periods). Where each line has its own ``σ̂`` (averages,
periods), the sum over a wider window spreads less than that, so the test
is conservative there.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import DataError
from ..frf import FRF
from ..measure import estimate_noise
from ..measure.noise import NOISE_DOF

__all__ = [
    "MAX_RELATIVE_STD",
    "LineErrors",
    "ErrorStatistics",
    "usable_lines",
    "line_noise",
    "line_errors",
    "error_statistics",
    "flagged_ranges",
    "noise_dof",
    "NOISE_TOLERANCE",
    "ALPHA",
    "NOISE_SOURCES",
]

#: Largest relative uncertainty σ/|ĥ| of a line used in the comparison (chosen, see module docstring).
MAX_RELATIVE_STD = 0.25
#: Default relative allowance for the uncertainty of the noise estimate (chosen, see module docstring).
NOISE_TOLERANCE = 0.25
#: Family-wise false-alarm probability of the within-noise and failing-band tests.
ALPHA = 0.01
_GAP = 3  # lines: bands closer than this are one band (chosen)
#: Where σ comes from, weakest first (module docstring).
NOISE_SOURCES = ("estimated", "coherence", "std")
_ESTIMATED: weakref.WeakKeyDictionary[FRF, np.ndarray] = weakref.WeakKeyDictionary()


def _name(frf: FRF, index: int) -> str:
    src = frf.metadata.get("source") or frf.metadata.get("file")
    return f"FRF {index}" + (f" ({src})" if src else "")


def line_noise(frf: FRF, index: int = 0) -> tuple[np.ndarray, str]:
    """(σ at every line, its source: ``"std"``, ``"coherence"`` or ``"estimated"``) of a measured FRF.

    Raises
    ------
    DataError
        If the FRF has no uncertainty and its noise cannot be estimated from it either (too few lines).
    """
    std = frf.uncertainty()
    if std is not None:
        return np.asarray(std, float), ("std" if frf.std is not None else "coherence")
    if frf not in _ESTIMATED:  # an FRF is immutable: its estimate is kept while it lives
        try:
            _ESTIMATED[frf] = estimate_noise(frf)
        except DataError as exc:
            raise DataError(
                f"{_name(frf, index)}: no uncertainty (neither std nor coherence with n_averages), and {exc}"
            ) from None
    return _ESTIMATED[frf], "estimated"


def usable_lines(frf: FRF, index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(mask of used lines, σ at every line) of a measured FRF (σ from :func:`line_noise`).

    Raises
    ------
    DataError
        If the FRF has no uncertainty that can be used (:func:`line_noise`), a line has ``σ = 0``, or no
        line is usable.
    """
    std, _ = line_noise(frf, index)
    zero = np.flatnonzero(std == 0)
    if zero.size:
        i = int(zero[0])
        raise DataError(
            f"{_name(frf, index)} line {i} (f_hz={frf.f_hz[i]:g}): std=0; a line without uncertainty cannot be weighted"
        )
    mag = np.abs(frf.h)
    with np.errstate(invalid="ignore"):
        mask = np.isfinite(std) & (std <= MAX_RELATIVE_STD * mag) & (frf.f_hz > 0)
    if not np.any(mask):
        raise DataError(
            f"{_name(frf, index)}: no line has its signal clearly above the noise (std <= {MAX_RELATIVE_STD:g}·|h|)"
        )
    return mask, std


@dataclass(frozen=True, kw_only=True, eq=False)
class LineErrors:
    """Per-line errors of a model against one measured FRF (used lines only).

    Attributes
    ----------
    index : int
        Position of the FRF in the compared list.
    output, input : str
        Quantities of the FRF.
    amplitude_pct : float or None
        Excitation level of the FRF (metadata), in % of the current limit.
    f_hz : ndarray
        Frequencies of the used lines, Hz.
    err_db, err_deg : ndarray
        ``20 log10|h_m/ĥ|`` in dB and ``arg(h_m/ĥ)`` in degrees.
    z : ndarray of complex
        Normalized error ``(h_m - ĥ)/σ``.
    n_excluded : int
        Lines left out (noise floor, see module docstring).
    noise_source : {"std", "coherence", "estimated"}
        Where σ comes from (module docstring).
    z_distortion : ndarray of complex or None
        ``(h_m - ĥ)/sqrt(σ² + σ_d²)`` where the FRF carries ``std_distortion``, else None.
    noise_dof : float
        Degrees of freedom of each line's ``σ²`` as an estimate: ``inf`` where
        it is taken as known, else :func:`noise_dof` (module docstring).
    """

    index: int
    output: str
    input: str
    amplitude_pct: float | None
    f_hz: np.ndarray
    err_db: np.ndarray
    err_deg: np.ndarray
    z: np.ndarray
    n_excluded: int
    noise_source: str = "std"
    z_distortion: np.ndarray | None = None
    noise_dof: float = math.inf

    def flagged(
        self, *, noise_tolerance: float = NOISE_TOLERANCE, alpha: float = ALPHA, distortion: bool = False
    ) -> list[tuple[int, int]]:
        """:func:`flagged_ranges` of ``z`` (or of :attr:`z_with_distortion` where asked), with ``noise_dof``."""
        z = self.z_with_distortion if distortion else self.z
        return flagged_ranges(z, noise_tolerance=noise_tolerance, alpha=alpha, noise_dof=self.noise_dof)

    @property
    def z_with_distortion(self) -> np.ndarray:
        """``z_distortion`` where the FRF carries ``std_distortion``, else ``z`` (``σ_d = 0``)."""
        return self.z if self.z_distortion is None else self.z_distortion

    @property
    def abs_z(self) -> np.ndarray:
        """``|z|``: the error in units of the standard uncertainty."""
        return np.abs(self.z)

    @property
    def chi2(self) -> float:
        """This FRF's χ², ``2 Σ|z|²`` (unit-variance real and imaginary parts, as :func:`error_statistics`)."""
        return 2.0 * float(np.sum(np.abs(self.z) ** 2))


def noise_dof(frf: FRF, source: str) -> float:
    """Degrees of freedom of a line's σ² as an estimate (module docstring).

    Estimated from the FRF itself: :data:`~drivefreq.measure.noise.NOISE_DOF`;
    a ``std`` or a coherence beside ``n_averages = n >= 2``: ``2(n - 1)``
    (the spread of ``n`` complex averages, or periods); otherwise taken as
    known (``inf``).
    """
    if source == "estimated":
        return float(NOISE_DOF)
    n = frf.n_averages
    return 2.0 * (n - 1) if n is not None and n >= 2 else math.inf


def line_errors(frf: FRF, h_model: np.ndarray, *, index: int = 0) -> LineErrors:
    """Per-line errors of the model response ``h_model`` (at every line of ``frf``)."""
    mask, std = usable_lines(frf, index)
    _, source = line_noise(frf, index)
    h = frf.h[mask]
    hm = np.asarray(h_model, complex)[mask]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = hm / h
        err_db = 20.0 * np.log10(np.abs(ratio))
    err_deg = np.degrees(np.angle(ratio))
    z = (hm - h) / std[mask]
    arrays = [np.ascontiguousarray(a) for a in (frf.f_hz[mask], err_db, err_deg, z)]
    if frf.std_distortion is not None:
        arrays.append(np.ascontiguousarray((hm - h) / np.hypot(std[mask], frf.std_distortion[mask])))
    for a in arrays:
        a.setflags(write=False)
    return LineErrors(
        index=index,
        output=frf.output,
        input=frf.input,
        amplitude_pct=frf.amplitude_pct,
        f_hz=arrays[0],
        err_db=arrays[1],
        err_deg=arrays[2],
        z=arrays[3],
        n_excluded=int(mask.size - mask.sum()),
        noise_source=source,
        z_distortion=arrays[4] if len(arrays) > 4 else None,
        noise_dof=noise_dof(frf, source),
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class ErrorStatistics:
    """Overall error of a model against one or more FRFs (definitions: module docstring).

    Attributes
    ----------
    chi2 : float
        ``2 Σ|z|²`` over all used lines.
    dof : float
        ``2 n_lines - n_params``.
    chi2_per_line : float
        ``chi2 / dof`` (≈ 1 for a right model on honest data).
    n_lines, n_params, n_excluded : int
        Used lines, identifiable fitted parameters, lines left out.
    rms_db, rms_deg, fit_pct : float
        Plain errors.
    chi2_threshold : float
        The largest ``chi2_per_line`` still called within noise.
    within_noise : bool
        ``chi2_per_line <= chi2_threshold`` and no failing band.
    lines : tuple of LineErrors
        Per FRF.
    noise_source : {"std", "coherence", "estimated"}
        Where σ comes from, the weakest over the FRFs (module docstring).
    chi2_per_line_distortion : float or None
        ``chi2_per_line`` with ``σ² + σ_d²`` (None: no FRF carries ``std_distortion``).
    within_distortion : bool or None
        ``chi2_per_line_distortion <= chi2_threshold`` and no failing band against ``σ² + σ_d²``.
    """

    chi2: float
    dof: float
    chi2_per_line: float
    n_lines: int
    n_params: int
    n_excluded: int
    rms_db: float
    rms_deg: float
    fit_pct: float
    chi2_threshold: float
    within_noise: bool
    lines: tuple[LineErrors, ...] = field(default=())
    noise_source: str = "std"
    chi2_per_line_distortion: float | None = None
    within_distortion: bool | None = None

    def summary(self) -> dict[str, float | bool | str | None]:
        """``{"chi2_per_line", "rms_db", "rms_deg", "fit_pct", "within_noise", "noise_source",
        "chi2_per_line_distortion", "within_distortion"}`` (JSON-ready)."""
        return {
            "chi2_per_line": self.chi2_per_line,
            "rms_db": self.rms_db,
            "rms_deg": self.rms_deg,
            "fit_pct": self.fit_pct,
            "within_noise": self.within_noise,
            "noise_source": self.noise_source,
            "chi2_per_line_distortion": self.chi2_per_line_distortion,
            "within_distortion": self.within_distortion,
        }


def _window_isf(q: float, dof: int, noise_dof: float) -> float:
    """Upper quantile of ``2 Σ|z|²`` over a window of ``dof/2`` lines: χ², or ``dof · F(dof, noise_dof)``."""
    if math.isinf(noise_dof):
        return chi2_isf(q, dof)
    from scipy.special import fdtri

    return dof * float(fdtri(dof, noise_dof, 1.0 - q))


def chi2_isf(q: float, dof: float) -> float:
    """Upper quantile ``x`` with ``P(χ²_dof > x) = q`` (scipy.special, imported lazily)."""
    from scipy.special import chdtri

    return float(chdtri(dof, q))


def flagged_ranges(
    z: np.ndarray, *, noise_tolerance: float = NOISE_TOLERANCE, alpha: float = ALPHA, noise_dof: float = math.inf
) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1]`` (inclusive) where ``z`` is significantly larger than noise.

    Running windows of 1, 2, 4, … lines (up to half the lines), smallest
    first; Bonferroni over all windows; with a finite ``noise_dof`` (σ²
    estimated with that many degrees of freedom) the F distribution's
    thresholds (module docstring). Lines already in a
    significant window count with their expectation (``2|z|² = 2``) in the
    larger windows, so one bad line does not make a wide band; each merged
    range is trimmed at both ends to lines with ``|z| >= 1``, and ranges
    separated by at most 3 lines are joined (a miss that crosses zero inside
    a band is one band).
    """
    e = 2.0 * np.abs(np.asarray(z)) ** 2
    n = e.size
    if n == 0:
        return []
    sizes = [1]
    while sizes[-1] * 2 <= max(1, n // 2):
        sizes.append(sizes[-1] * 2)
    m = sum(n - w + 1 for w in sizes)
    flag = np.zeros(n, bool)
    work = e.copy()
    for w in sizes:
        csum = np.concatenate([[0.0], np.cumsum(work)])
        s = csum[w:] - csum[:-w]
        thr = (1.0 + noise_tolerance) * _window_isf(alpha / m, 2 * w, noise_dof)
        for start in np.flatnonzero(s > thr):
            flag[start : start + w] = True
        work[flag] = 2.0
    ranges: list[tuple[int, int]] = []
    i = 0
    while i < n:
        if flag[i]:
            j = i
            while j + 1 < n and flag[j + 1]:
                j += 1
            lo, hi = i, j
            while lo < hi and e[lo] < 2.0:
                lo += 1
            while hi > lo and e[hi] < 2.0:
                hi -= 1
            if ranges and lo - ranges[-1][1] <= _GAP + 1:
                ranges[-1] = (ranges[-1][0], hi)
            else:
                ranges.append((lo, hi))
            i = j + 1
        else:
            i += 1
    return ranges


def error_statistics(
    lines: Sequence[LineErrors],
    h_model: Sequence[np.ndarray],
    frfs: Sequence[FRF],
    *,
    n_params: int,
    noise_tolerance: float = NOISE_TOLERANCE,
    alpha: float = ALPHA,
) -> ErrorStatistics:
    """Combine per-FRF line errors into :class:`ErrorStatistics`.

    ``h_model`` and ``frfs`` give the full responses for ``fit_pct``.
    """
    z = np.concatenate([ln.z for ln in lines])
    db = np.concatenate([ln.err_db for ln in lines])
    deg = np.concatenate([ln.err_deg for ln in lines])
    n = int(z.size)
    chi2 = float(2.0 * np.sum(np.abs(z) ** 2))
    dof = float(2 * n - n_params)
    if dof <= 0:
        raise DataError(f"{n} usable lines cannot constrain {n_params} parameters (need 2·lines > parameters)")
    per_line = chi2 / dof
    num = sum(float(np.sum(np.abs(hm - f.h) ** 2)) for hm, f in zip(h_model, frfs))
    den = sum(float(np.sum(np.abs(f.h) ** 2)) for f in frfs)
    fit_pct = 100.0 * (1.0 - math.sqrt(num / den)) if den > 0 else float("nan")
    threshold = (1.0 + noise_tolerance) * chi2_isf(alpha, dof) / dof
    bands = any(ln.flagged(noise_tolerance=noise_tolerance, alpha=alpha) for ln in lines)
    per_line_d = within_d = None
    if any(ln.z_distortion is not None for ln in lines):
        per_line_d = float(2.0 * sum(float(np.sum(np.abs(ln.z_with_distortion) ** 2)) for ln in lines)) / dof
        bands_d = any(ln.flagged(noise_tolerance=noise_tolerance, alpha=alpha, distortion=True) for ln in lines)
        within_d = bool(per_line_d <= threshold and not bands_d)
    source = min((ln.noise_source for ln in lines), key=NOISE_SOURCES.index)
    return ErrorStatistics(
        chi2=chi2,
        dof=dof,
        chi2_per_line=per_line,
        n_lines=n,
        n_params=int(n_params),
        n_excluded=sum(ln.n_excluded for ln in lines),
        rms_db=float(np.sqrt(np.mean(db**2))),
        rms_deg=float(np.sqrt(np.mean(deg**2))),
        fit_pct=fit_pct,
        chi2_threshold=threshold,
        within_noise=bool(per_line <= threshold and not bands),
        lines=tuple(lines),
        noise_source=source,
        chi2_per_line_distortion=per_line_d,
        within_distortion=within_d,
    )
