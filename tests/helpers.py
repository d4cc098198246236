"""Helpers shared by the test modules (plain functions and paths; fixtures are in conftest.py)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: The repository's root (the folder with pyproject.toml).
ROOT = Path(__file__).resolve().parents[1]
#: The real KU Leuven two-mass recording shipped with the repository (examples/data).
KULEUVEN_MAT = ROOT / "examples" / "data" / "twomass-kuleuven" / "MultisineTypeA.mat"
#: Small reference files of the tests (tests/data/README.md says where each came from).
TEST_DATA = ROOT / "tests" / "data"


def noisy_frf(
    model: Any,
    f_hz: np.ndarray,
    *,
    output: str = "motor-velocity",
    input: str = "current",
    rel: float = 0.03,
    seed: int = 0,
    effects: Sequence[Any] = (),
    metadata: dict[str, str] | None = None,
) -> Any:
    """The model's exact response (with linear *effects*) plus circular complex Gaussian noise.

    The noise has the known standard uncertainty ``std = rel·|h|`` (``E|e|² = std²``), which the
    returned FRF carries, so every statistical claim about a fit to it has an exact oracle.
    """
    from drivefreq import FRF
    from drivefreq.models.effects import WithEffects

    rng = np.random.default_rng(seed)
    m = WithEffects(model=model, effects=tuple(effects)) if effects else model
    h = m.frequency_response(f_hz, output=output, input=input).h
    std = rel * np.abs(h)
    e = (rng.normal(size=f_hz.size) + 1j * rng.normal(size=f_hz.size)) / np.sqrt(2)
    return FRF(f_hz=f_hz, h=h + std * e, std=std, input=input, output=output, metadata=metadata or {})
