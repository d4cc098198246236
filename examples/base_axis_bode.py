"""The library calls behind the main job, ``drivefreq bode --axis base``.

Each step is one call into drivefreq; the report at the end is the same
kind of file the command writes (``drivefreq-base.html``).

1. The axis and its model (paper eq. 3), in the paper's notation.
2. A simulated random-excitation test of the *nonlinear* base drive
   (hardening spring, Coulomb friction, current limiter) at two levels:
   the "measurement".
3. The comparison: fit the two-inertia model (its torque constant and gear
   ratio held at the axis's, as the job does), find where it fails, rank
   the effects that would help (the top one is the next rung of the ladder,
   the model the comparison ends at).
4. The loop design on that model: margins, the suggested notch, the gains,
   the next steps.
5. The describing functions of the velocity servo (paper Fig. 9) and the
   structural models (sway/yaw, four-DOF).
6. The report: build it from those result objects and write it atomically.

Every number is the job's own: the same calls with the same defaults, so
the Coulomb friction printed in step 3 is the one of the report and of the
README (``tests/jobs/test_bode.py`` checks all three).

Run ``python examples/base_axis_bode.py [--out FILE] [--seed N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import drivefreq as df


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="The main job's library calls, step by step.")
    parser.add_argument("--out", type=Path, default=Path("base_axis_bode.html"), help="report file (HTML)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the simulated test (integer >= 0)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()

    # 1. the axis and its model
    axis = df.get_axis("base")
    model = axis.model
    print(f"1. axis {axis.name}: Wm/Ic = {model.factored('motor-velocity', 'current')}  (a, w in rad/s)")
    print(f"   torsional mode {model.mode('torsional').f_hz:.2f} Hz, zeta {model.mode('torsional').zeta:.2f}")

    # 2. the simulated test of the nonlinear drive (drivefreq.measure + drivefreq.nonlinear)
    from drivefreq.jobs import default_describing, default_measurement

    frfs, note = default_measurement(axis, seed=args.seed)
    for frf in frfs:
        print(
            f"2. {frf!r} at {frf.amplitude_pct:g} % RMS, median coherence "
            f"{float(sorted(frf.coherence)[len(frf) // 2]):.3f}"
        )

    # 3. the comparison (drivefreq.analysis), as the job calls it
    from drivefreq.jobs import compare_model
    from drivefreq.report.section_analysis import final_rung

    comparison = compare_model(frfs, axis.model)  # fit, failing bands, ranked suggestions
    for step in comparison.ladder.steps:
        st = step.fit.statistics
        print(
            f"3. {step.model:<44} chi2/line {st.chi2_per_line:8.3g}  RMS {st.rms_db:.3g} dB"
            f"  {'within noise' if st.within_noise else ''}"
        )
    print(f"   {comparison.diagnosis.message}")
    for s in comparison.diagnosis.suggestions:
        print(f"   suggested: {s.effect:<18} {s.description}: chi2/line {s.chi2_before:.3g} -> {s.chi2_after:.3g}")
    desc, fit, _ = final_rung(comparison.ladder)
    friction = fit.parameters.get("coulomb-friction.torque_nm")
    if friction is not None:
        print(f"   the comparison ends at {desc}: Coulomb friction {friction.value:.3g} N·m at the motor")

    # 4. the loop design on that model (drivefreq.design through the job's defaults)
    from drivefreq.jobs import next_steps
    from drivefreq.jobs.bode_parts import loop_section
    from drivefreq.jobs.loop import failing_lines

    design = loop_section(fit.model, f"the fitted {desc} model", next_steps(comparison.ladder, (desc, fit)))
    for row in design.context["margins"].rows:
        print(f"4. {row[0]:<26} GM {row[1]} dB at {row[2]} Hz, PM {row[3]}° at {row[4]} Hz, Ms {row[5]} dB")

    # 5. describing functions of the servo (sine dwell) and the structural models
    dfmap, drive, description = default_describing(axis)
    print(
        f"5. G(jw; a) at {', '.join(f'{a:g}' for a in dfmap.amplitudes_pct)} % of the current limit, "
        f"{len(dfmap.f_hz)} frequencies {dfmap.f_hz[0]:.3g}-{dfmap.f_hz[-1]:.3g} Hz"
    )
    four_dof = df.base_four_dof()
    print("   four-DOF modes: " + ", ".join(f"{m.name} {m.f_hz:.3g} Hz" for m in four_dof.modes() if m.f_hz))

    # 6. the report
    from drivefreq.report import build_report, render_html, write_html

    report = build_report(
        axis,
        measurements=frfs,
        ladder=comparison.ladder,
        failing_lines=failing_lines(comparison.ladder.steps[0].fit),
        describing=dfmap,
        nonlinear_drive=drive,
        nonlinear_description=description,
        sway_yaw=df.FOREARM_SWAY_YAW,
        four_dof=four_dof,
        prebuilt=[design],
        seed=args.seed,
        notes=[note],
        command="examples/base_axis_bode.py",
    )
    path = write_html(args.out, render_html(report))
    print(
        f"6. {len(report.sections)} sections, {len(report.figures)} figures -> {path} "
        f"({path.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
