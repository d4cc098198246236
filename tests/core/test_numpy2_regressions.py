"""Fixes made in the shared core while building the structural models."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import ParameterError
from drivefreq._validate import frequencies_hz, frozen_array
from drivefreq.lti import ss_response, ss_to_rational


def test_ss_to_rational_matches_state_space_response_for_a_mimo_slice():
    # ss_to_rational used float() on a 1×1 array, which numpy >= 2.x rejects
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 5)) - 3 * np.eye(5)
    b = rng.normal(size=(5, 2))
    c = rng.normal(size=(3, 5))
    s = 1j * np.linspace(0.1, 20.0, 50)
    h = ss_response(a, b, c, np.zeros((3, 2)), s)
    for i in range(3):
        for j in range(2):
            g = ss_to_rational(a, b[:, j], c[i, :], 0.0)
            np.testing.assert_allclose(g(s), h[i, j], rtol=1e-9)  # well-conditioned 5-state system


def test_validation_messages_show_plain_numbers():
    # numpy 2 scalars repr as np.float64(...); messages must show the value
    with pytest.raises(ParameterError, match=r"^f_hz\[1\]=-2.0 must be >= 0 Hz$"):
        frequencies_hz("f_hz", [1.0, -2.0])
    with pytest.raises(ParameterError, match=r"^h\[0\]=nan must be finite$"):
        frozen_array("h", [np.nan, 1.0])
