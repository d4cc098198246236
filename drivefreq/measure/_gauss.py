"""Standard normal samples in float32 by the Box–Muller transform (private).

numpy's ziggurat (``Generator.standard_normal``) costs about 10 ns a sample
on the 2-core target machine; sensor noise and the random excitation's
spectrum need millions of samples per test, and float32 precision is all
they need. The Box–Muller transform turns two independent uniforms
``u₁, u₂`` into two independent standard normal values

    z₁ = √(−2 ln(1 − u₁)) · cos 2πu₂,    z₂ = √(−2 ln(1 − u₁)) · sin 2πu₂

(G. E. P. Box and M. E. Muller, Ann. Math. Statist. 29 (1958) 610–611),
exact in distribution; numpy's vectorised float32 ``log1p``, ``cos`` and
``sin`` make it about three times faster than the ziggurat here.

Precision: the float32 uniforms ``u₁`` are multiples of 2⁻²⁴, so
``|z| ≤ √(48 ln 2) ≈ 5.77``: the tails beyond 5.77σ (probability 8e-9, one
sample in 10⁸) are cut. That is far beyond what a sensor-noise or
excitation model resolves.
"""

from __future__ import annotations

import numpy as np

from . import _threads
from ._arrays import scratch

__all__: list[str] = []

_TWO_PI = np.float32(2.0 * np.pi)
#: Pairs per part of the transform shared between two threads (smaller records: one part).
_PART = 1 << 16


def fill_standard_normal(gen: np.random.Generator, out: np.ndarray) -> None:
    """Fill the 1-D float32 array *out* with independent standard normal samples drawn from *gen*.

    The first ``⌈n/2⌉`` samples are the cosine halves of the Box–Muller
    pairs, the rest the sine halves (module docstring).
    """
    n = out.size
    half = n - n // 2
    with scratch((2, half), np.float32) as u:
        gen.random(dtype=np.float32, out=u)          # the draws, in order, from the one generator

        def transform(a: int, b: int) -> None:
            r = u[0, a:b]
            np.negative(r, out=r)
            np.log1p(r, out=r)               # ln(1 - u₁) <= 0, finite: 1 - u₁ >= 2⁻²⁴
            r *= np.float32(-2.0)
            np.sqrt(r, out=r)
            theta = u[1, a:b]
            theta *= _TWO_PI
            np.cos(theta, out=out[a:b])
            out[a:b] *= r
            b2 = min(b, n - half)            # the sine half is one shorter for odd n
            if b2 > a:
                np.sin(theta[:b2 - a], out=out[half + a:half + b2])
                out[half + a:half + b2] *= r[:b2 - a]

        _threads.share_ranges(half, transform, min_part=_PART)   # elementwise: same values on any thread
