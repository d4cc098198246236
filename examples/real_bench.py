"""A real two-inertia bench: FRF from the recording, fit, diagnose, report.

The data: a motor coupled to a load through a flexible coupling, measured by
Thomas Beauduin at KU Leuven (2014), distributed with the FdiTools
repository (MIT licence) — ``MultisineTypeA.mat``, shipped in
``examples/data/twomass-kuleuven`` (see its README and LICENSE). Excitation: a
Schroeder-phase multisine on the q-axis current reference, every line 11–250
Hz, 2500-sample periods at 2500 Hz, 20 periods (the first is transient).

1. Read the recording and estimate the FRFs per period (the first period
   dropped): motor angle and load angle (``-theta_my``, opposite sign
   convention) per current reference, turned into velocities.
2. Compare the two-inertia model with them and let the model ladder refine it.
3. Write the comparison report.

A missing ``--data`` file is an error (exit 2, one line naming it).
Run ``python examples/real_bench.py [--data FILE] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data" / "twomass-kuleuven" / "MultisineTypeA.mat"
#: Samples per multisine period (the file's ``nrofs``), from the data README.
PERIOD_SAMPLES = 2500


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="FRF, fit, diagnosis and report of the KU Leuven bench.")
    parser.add_argument("--data", type=Path, default=DATA, help="the MultisineTypeA.mat recording")
    parser.add_argument("--out", type=Path, default=Path("real_bench.html"), help="report file (HTML)")
    args = parser.parse_args(argv)
    if not args.data.is_file():
        print(f"real_bench.py: error: --data {args.data}: no such recording file", file=sys.stderr)
        return 2

    from drivefreq.jobs import compare
    from drivefreq.measure import frf_from_recording, read_recording
    from drivefreq.report import write_compare_report

    rec = read_recording(args.data)
    print(f"1. {rec!r}")
    frfs = []
    for channel, quantity, velocity in (
        ("theta_mx", "motor-angle", "motor-velocity"),
        ("-theta_my", "load-angle", "load-velocity"),
    ):
        est = frf_from_recording(
            rec,
            input="iq_refx",
            output=channel,
            input_quantity="current",
            output_quantity=quantity,
            period_samples=PERIOD_SAMPLES,
            drop_periods=1,
        )
        frf = est.frf.to_output(velocity)
        frf = frf.replace(metadata={**frf.metadata, "file": str(args.data), "label": f"bench, {velocity}"})
        frfs.append(frf)
        print(f"   {frf!r}")
    for line in est.quality.lines():  # spikes and dropouts found in the recording's channels
        print(f"   quality: {line}")

    comparison = compare(frfs, "two-inertia", refine=True)
    for step in comparison.ladder.steps:
        st = step.fit.statistics
        print(f"2. {step.model:<48} chi2/line {st.chi2_per_line:10.4g}  RMS {st.rms_db:.3g} dB / {st.rms_deg:.3g} deg")
    for band in comparison.diagnosis.bands:
        print(f"   failing band {band.f_lo_hz:.4g}-{band.f_hi_hz:.4g} Hz: {band.signature}")
    print(f"   {comparison.diagnosis.message}")
    for note in dict.fromkeys(n for n in comparison.notes if "nonlinear distortion" in n):
        print(f"   {note}")
    modes = [m for m in comparison.fit.base.modes() if m.f_hz]
    anti = comparison.fit.base.antiresonance() if hasattr(comparison.fit.base, "antiresonance") else None
    print(
        "   fitted: "
        + ", ".join(f"{m.name} {m.f_hz:.1f} Hz (zeta {m.zeta:.3f})" for m in modes)
        + (f", anti-resonance {anti.f_hz:.1f} Hz (zeta {anti.zeta:.3f})" if anti else "")
    )

    path = write_compare_report(
        comparison, args.out, input_files=[args.data], command=f"examples/real_bench.py --data {args.data}"
    )
    print(f"3. report -> {path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
