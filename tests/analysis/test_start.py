"""Starting values picked from the data: the peak finder under them.

:func:`drivefreq.analysis.start.peaks` is held against scipy.signal's
``find_peaks``/``peak_prominences`` (the same definition of a topographic
prominence; scipy is imported here only, drivefreq avoids its 0.5 s import)
on seeded random curves, smooth and rough.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks

from drivefreq.analysis.start import peaks


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("shape", ["noise", "walk", "curve"])
def test_peaks_match_scipy(seed, shape):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 3000))
    f = np.linspace(0.0, 1.0, n)
    x = {
        "noise": rng.normal(size=n),
        "walk": np.cumsum(rng.normal(size=n)),
        "curve": 6 * np.sin(17 * f) + 3 * np.sin(61 * f + 1) + 0.3 * rng.normal(size=n),
    }[shape]
    threshold = float(rng.uniform(0.2, 3.0))
    ours = peaks(x, prominence=threshold)
    # continuous random values: no plateaus, where scipy takes a flat top's middle and drivefreq its first sample
    theirs, props = find_peaks(x, prominence=threshold)
    order = np.lexsort((-theirs, -props["prominences"]))  # most prominent first, ties: the later first
    assert ours == theirs[order].tolist()


def test_peaks_of_flat_or_tiny_data_are_none():
    assert peaks(np.zeros(10), prominence=0.0) == []
    assert peaks(np.array([1.0, 2.0]), prominence=0.0) == []


def test_peak_at_a_plateau_is_its_first_sample():
    x = np.array([0.0, 1.0, 3.0, 3.0, 3.0, 1.0, 0.0, 2.0, 0.5])
    # the plateau 2..4 rises 3 over its lowest neighbour valley (0 on both sides); the peak at 7 rises 1.5
    assert peaks(x, prominence=1.0) == [2, 7]
