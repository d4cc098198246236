"""The diagnosis loop on data with a hidden effect: compare, read, add, watch the error fall.

1. Make "measured" data: a simulated random-excitation test of the base
   axis whose truth plant hides a structural mode (a sway-like mode seen at
   the motor as an anti-resonance/resonance pair, here at 14 Hz — a chosen
   value near the paper's 14 Hz sway mode).
2. Compare the plain two-inertia model with it: χ² per line far above 1,
   a failing band near 14 Hz with the signature of an extra mode.
3. Read the diagnosis: the ranked suggestions, the top one a structural mode
   at about 14 Hz.
4. Add the suggested effect and refit: the error falls to the noise.

Run ``python examples/hidden_effect_walkthrough.py [--f-hz 14] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import sys

import drivefreq as df
from drivefreq.analysis import diagnose_fit, fit
from drivefreq.jobs import simulate_test
from drivefreq.models import StructuralMode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Hidden structural mode: compare, diagnose, add, refit.")
    parser.add_argument("--f-hz", type=float, default=14.0, help="frequency of the hidden mode, Hz (default 14)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated test (integer >= 0)")
    args = parser.parse_args(argv)

    axis = df.get_axis("base")
    hidden = StructuralMode(f_hz=args.f_hz, zeta=0.04, strength=0.1)
    test = simulate_test(axis, hidden=[hidden], amplitude_pct=20.0, duration_s=30.0, seed=args.seed, f_max_hz=50.0)
    frf = test.frf.between(0.5, 50.0)
    print(f"1. data: {frf!r}; hidden in the truth: {hidden.describe()}")

    plain = fit(frf, "two-inertia")
    st = plain.statistics
    print(
        f"2. two-inertia model: chi2 per line {st.chi2_per_line:.3g} (within noise up to "
        f"{st.chi2_threshold:.3g}), RMS {st.rms_db:.3g} dB / {st.rms_deg:.3g} deg"
    )

    diagnosis = diagnose_fit(plain)
    for band in diagnosis.bands:
        print(f"   failing band {band.f_lo_hz:.3g}-{band.f_hi_hz:.3g} Hz: {band.signature}")
    print(f"3. {diagnosis.message}")
    for rank, s in enumerate(diagnosis.candidates, start=1):
        mark = "suggested" if s.earns_place else "not suggested"
        print(
            f"   {rank}. {s.effect:<17} {s.description:<44} chi2/line {s.chi2_before:.3g} -> "
            f"{s.chi2_after:.3g}  ({mark})"
        )
    if not diagnosis.suggestions:
        print("   nothing earns its place; stopping")
        return 1
    top = diagnosis.suggestions[0]
    print(f"   why: {top.explanation}")

    refined = top.fit
    st2 = refined.statistics
    print(
        f"4. {refined.structure}: chi2 per line {st.chi2_per_line:.3g} -> {st2.chi2_per_line:.3g}, RMS "
        f"{st.rms_db:.3g} -> {st2.rms_db:.3g} dB{'  (within noise)' if st2.within_noise else ''}"
    )
    for name, p in refined.parameters.items():
        if name.startswith(top.effect):
            std = "" if p.std is None else f" +- {p.std:.2g}"
            print(f"   {name} = {p.value:.4g}{std} {p.unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
