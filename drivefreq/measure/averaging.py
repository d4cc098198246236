"""Band averaging: an FRF of many lines as fewer log-spaced bands, each with its standard uncertainty.

A comparison's time grows with the number of lines it fits (docs/limits.md);
a very long FRF (a million lines of a long record) carries far more lines
than a model with a handful of parameters needs. :func:`band_average`
combines the lines of each log-spaced band into one:

- the inverse-variance weighted mean ``h̄ = Σ wᵢ hᵢ / Σ wᵢ``, ``wᵢ = 1/σᵢ²``
  with ``σᵢ`` the lines' standard uncertainty (:meth:`~drivefreq.FRF.uncertainty`:
  ``std``, or from coherence and ``n_averages``), at the frequency
  ``f̄ = Σ wᵢ fᵢ / Σ wᵢ``;
- its standard uncertainty ``σ̄ = (Σ wᵢ)^(-1/2)``, exact for independent
  errors (the lines of a Welch or per-period estimate are independent to a
  good approximation);
- the coherence (shown, not used when ``std`` is given) as the weighted mean.

A line with ``σᵢ = 0`` (exact data) makes its band the plain mean of such
lines with ``σ̄ = 0``; a line without a finite uncertainty (zero coherence)
carries no weight, and a band of such lines only is left out. A line at
0 Hz stays a band of its own. With bands much narrower than the response's
features (4000 bands over three decades are 0.17 % wide, against the
several-percent half-power width of a lightly damped resonance) the change
of ``h`` across a band is close to linear, and the weighted mean of a
linear change is its value at ``f̄``: the averaging adds no bias to first
order. The measurement chain is kept: its hold, sensors and levels hold
for every band, and the estimator's window smoothing is taken at the
original line spacing (``fs_hz/nperseg``) around each band's frequency,
which is what the averaged lines carry.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as v
from ..errors import ParameterError
from ..frf import FRF

__all__ = ["band_average"]


def band_average(frf: FRF, *, n_bands: int) -> FRF:
    """*frf* averaged into at most *n_bands* log-spaced bands (module docstring).

    Parameters
    ----------
    frf : FRF
        With an uncertainty (``std``, or ``coherence`` and ``n_averages``).
    n_bands : int
        Bands between the first positive and the last frequency (>= 1); empty
        bands are left out, so the result may have fewer lines.

    Returns
    -------
    FRF
        With ``std``, the mean coherence if *frf* has one, ``n_averages`` and
        metadata as *frf*, and metadata ``band_average`` saying what was done.

    Raises
    ------
    ParameterError
        If *frf* has no uncertainty, or *n_bands* is not an integer >= 1.
    """
    n_bands = v.positive_int("n_bands", n_bands)
    sigma = frf.uncertainty()
    if sigma is None:
        raise ParameterError(
            "band_average needs an FRF with an uncertainty (std, or coherence with n_averages)", parameter="frf"
        )
    f, h = frf.f_hz, frf.h
    positive = f > 0
    band = np.zeros(f.size, dtype=np.int64)  # band 0: the line at 0 Hz, if any
    if np.any(positive):
        lo, hi = float(f[positive][0]), float(f[-1])
        edges = np.geomspace(lo, hi, n_bands + 1) if hi > lo else np.array([lo, np.inf])
        band[positive] = 1 + np.clip(np.searchsorted(edges, f[positive], side="right") - 1, 0, edges.size - 2)
    usable = np.isfinite(sigma)
    exact = usable & (sigma == 0)
    size = int(band[-1]) + 1
    has_exact = np.bincount(band[exact], minlength=size) > 0
    with np.errstate(divide="ignore"):
        weight = np.where(has_exact[band], exact, np.where(usable, 1.0 / sigma**2, 0.0))
    total = np.bincount(band, weight, minlength=size)
    keep = total > 0
    total = total[keep]

    def mean(x: np.ndarray) -> np.ndarray:
        return np.bincount(band, weight * x, minlength=size)[keep] / total

    std = np.where(has_exact[keep], 0.0, 1.0 / np.sqrt(total))
    coherence = None if frf.coherence is None else np.clip(mean(frf.coherence), 0.0, 1.0)
    n_lines = int(np.count_nonzero(keep))
    meta = {**frf.metadata, "band_average": f"{f.size} lines averaged into {n_lines} log-spaced bands"}
    return FRF(
        f_hz=mean(f),
        h=mean(h.real) + 1j * mean(h.imag),
        input=frf.input,
        output=frf.output,
        coherence=coherence,
        std=std,
        n_averages=frf.n_averages,
        metadata=meta,
        chain=frf.chain,
    )
