"""Benchmark: the diagnosis with every candidate, ours against the engine before issue 14.

Job (issue 14): :func:`drivefreq.analysis.diagnose` of a two-inertia model on
two FRFs (current → motor velocity) at two excitation levels (metadata
``amplitude_pct`` and ``current_limit_a``, so the four nonlinear candidates
are tried beside the three linear ones), with 2000 and with 8000 lines each.

- data: the base axis's drive (paper eq. 3) with a hidden structural mode at
  23 Hz (ζ 0.03, strength 0.15), written here from eq. 2 and the mode's
  factor (no drivefreq model code), plus circular complex Gaussian noise of a
  known relative standard uncertainty (2 %), seeded.
- ours: the engine as it is (analytic Jacobians, the covariance from them,
  BLAS on one thread inside the fit, the candidates over the cores).
- baseline: the same diagnosis inside ``_engine.reference_engine()``: the
  same residual through ``scipy.optimize.least_squares`` with ``jac="2-point"``,
  the covariance from central differences of the residual, the candidates one
  after another, BLAS as configured — the engine before issue 14, on today's
  residual (which is itself faster than that engine's, so the ratio is a
  lower bound).
- printed: both times (wall; the process's CPU time over all its threads;
  the load average), ours once more with the candidates one after another
  (``workers=1``: what the threads give), both diagnoses' suggestions, and the largest
  difference of any fitted parameter (base fit and every candidate) in units
  of the baseline's σ. Both paths are warmed up on a small problem first.

Run: ``python tests/bench/bench_diagnose.py [--repeat N] [--lines 8000 2000]``.
The last lines are ``RESULT diagnose lines=N ours_s=… baseline_s=… ratio=…``,
8000 lines before 2000. Other work on the machine changes the times: repeat
and report ranges.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

import numpy as np

from drivefreq import FRF
from drivefreq.analysis import diagnose
from drivefreq.analysis._engine import reference_engine

# the base axis (paper eq. 3), motor side
JM, JL, BM, BL, K, C, KT = 0.985e-3, 1e-3, 36.9e-3, 0.0, 1.998, 9e-3, 0.985
MODE_HZ, MODE_ZETA, MODE_STRENGTH = 23.0, 0.03, 0.15
REL_STD = 0.02
LIMIT_A = 10.0
LEVELS_PCT = (10.0, 40.0)
F_MAX_HZ = 500.0


def truth(f_hz: np.ndarray) -> np.ndarray:
    """Wm/Ic of eq. 2 times the structural mode's anti-resonance/resonance pair."""
    s = 2j * np.pi * f_hz
    den = (
        JM * JL * s**3
        + (JM * (BL + C) + JL * (BM + C)) * s**2
        + (K * (JM + JL) + BM * BL + C * (BM + BL)) * s
        + K * (BM + BL)
    )
    drive = KT * (JL * s**2 + (BL + C) * s + K) / den
    wr = 2 * np.pi * MODE_HZ
    wa = wr / math.sqrt(1 + MODE_STRENGTH)
    mode = ((s / wa) ** 2 + 2 * MODE_ZETA * s / wa + 1) / ((s / wr) ** 2 + 2 * MODE_ZETA * s / wr + 1)
    return drive * mode


def frfs(n_lines: int, seed: int = 0) -> list[FRF]:
    f = np.arange(1, n_lines + 1) * (F_MAX_HZ / n_lines)
    h0 = truth(f)
    std = REL_STD * np.abs(h0)
    rng = np.random.default_rng(seed)
    out = []
    for pct in LEVELS_PCT:
        e = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / math.sqrt(2)
        out.append(
            FRF(
                f_hz=f,
                h=h0 + std * e,
                std=std,
                input="current",
                output="motor-velocity",
                metadata={
                    "amplitude_pct": repr(pct),
                    "current_limit_a": repr(LIMIT_A),
                    "excitation_f_lo_hz": "0",
                    "excitation_f_hi_hz": repr(F_MAX_HZ),
                },
            )
        )
    return out


def _fits(diag):
    yield "base", diag.fit
    for c in diag.candidates:
        yield c.effect, c.fit


def max_sigma_difference(ours, base) -> tuple[float, str]:
    """Largest |ours − baseline| / σ_baseline over every parameter of the base fit and each candidate."""
    worst, where = 0.0, ""
    theirs = dict(_fits(base))
    for name, fit in _fits(ours):
        other = theirs.get(name)
        if other is None:
            return math.inf, f"{name} missing from the baseline"
        for p, est in fit.parameters.items():
            ref = other.parameters[p]
            if ref.std is None or est.fixed:
                continue
            d = abs(est.value - ref.value) / ref.std
            if d > worst:
                worst, where = d, f"{name}: {p}"
    return worst, where


def suggestions(diag) -> list[str]:
    return [f"{s.effect} ({s.description}, χ² {s.chi2_before:.3g} → {s.chi2_after:.3g})" for s in diag.suggestions]


def timed(fn):
    """(wall seconds, CPU seconds of the process (all threads), load average, result)."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, os.getloadavg()[0], out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of ours per size (the fastest is reported)")
    parser.add_argument("--lines", type=int, nargs="+", default=[8000, 2000])
    args = parser.parse_args()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, python "
        f"{platform.python_version()}"
    )
    # warm-up of both paths on a small problem: imports and first calls are not the job
    small = frfs(200)
    diagnose(small, "two-inertia")
    _reference(small)
    results = []
    for n in args.lines:
        data = frfs(n)
        runs = []
        for _ in range(args.repeat):
            wall, cpu, load, ours = timed(lambda data=data: diagnose(data, "two-inertia"))
            runs.append((wall, cpu, load))
        serial = timed(lambda data=data: diagnose(data, "two-inertia", workers=1))
        t_base, c_base, l_base, base = timed(lambda data=data: _reference(data))
        diff, where = max_sigma_difference(ours, base)
        same = [s.effect for s in ours.suggestions] == [s.effect for s in base.suggestions]
        print(f"\n{n} lines × 2 FRFs")
        print("  ours:     " + ", ".join(f"{w:.2f} s (cpu {c:.2f} s, load {ld:.1f})" for w, c, ld in runs))
        print(f"  ours, workers=1: {serial[0]:.2f} s (cpu {serial[1]:.2f} s, load {serial[2]:.1f})")
        print(f"  baseline: {t_base:.2f} s (cpu {c_base:.2f} s, load {l_base:.1f})")
        print(f"  ours:     {ours.message}")
        print(f"            suggestions: {suggestions(ours)}")
        print(f"  baseline: {base.message}")
        print(f"            suggestions: {suggestions(base)}")
        print(f"  same suggestions: {same}; largest parameter difference {diff:.3g} σ ({where})")
        results.append((n, min(w for w, _, _ in runs), t_base))
    print()
    for n, t, tb in results:
        print(f"RESULT diagnose lines={n} ours_s={t:.3f} baseline_s={tb:.3f} ratio={tb / t:.1f}")


def _reference(data):
    with reference_engine():
        return diagnose(data, "two-inertia")


if __name__ == "__main__":
    main()
