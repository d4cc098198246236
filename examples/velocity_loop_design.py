"""Velocity-loop design on the base axis: why a rigid model misleads.

Good, Sweet & Strobel (1985) stress that a control design on a rigid-body
drive model hides what the compliant harmonic drive does. This script shows
it with :mod:`drivefreq.design`:

1. Take the base axis (paper eq. 3): motor velocity per current ``Wm/Ic``
   (collocated), load velocity per current ``Wl/Ic`` (non-collocated), and
   the rigid-body approximation ``Kt/((Jm+Jl)s + Bm+Bl)`` (eq. 4 form) that a
   designer might start from.
2. Design a PI velocity controller on the rigid model for a chosen crossover
   frequency (default 5 Hz, integral corner a fifth of it; phase margin
   > 100° on the rigid model): :func:`drivefreq.design.gains_for_crossover`.
3. Close the loop on the motor velocity (tachometer, as in the paper's servo)
   and on the load (arm) velocity, with and without the resonance modelled,
   and print gain/phase margins (:func:`drivefreq.design.analyze_loop`, exact
   delay) and the least-damped closed-loop pole (python-control, with the
   delay as a Padé approximation: ``Controller.to_control``).
4. Let :func:`drivefreq.design.suggest_notch` put a notch at the torsional
   resonance and check the load loop again.

The servo delay (0.5 ms: a 2 kHz digital loop with one sample of
computation) is a chosen, plausible value, not the paper's. Run
``python examples/velocity_loop_design.py --help``.
"""

from __future__ import annotations

import argparse
import math
import sys

import control as ct
import numpy as np

import drivefreq as df
from drivefreq.design import TimeDelay, analyze_loop, gains_for_crossover, suggest_notch


def pi_controller(plant: ct.TransferFunction, crossover_hz: float, *, integral_ratio: float = 5.0):
    """PI ``Kp (1 + wi/s)`` with ``wi = 2π fc / integral_ratio`` and ``|C P(j 2π fc)| = 1``.

    The plant is a python-control transfer function; returns the PI as one too, and ``Kp``.
    """
    ti_s = integral_ratio / (2 * math.pi * crossover_hz)
    design = gains_for_crossover(df.Rational.from_control(plant), crossover_hz=crossover_hz, ti_s=ti_s)
    return design.controller.to_control(), design.pi.kp


#: Closed-loop poles above this frequency are left out of the damping check:
#: the Padé approximation of the delay adds fast poles that are not physical.
F_POLES_MAX_HZ = 100.0


def loop_summary(analysis, plant_tf: ct.TransferFunction) -> dict:
    """Margins of the loop and the least-damped closed-loop pole of ``L/(1+L)`` below 100 Hz."""
    poles = ct.feedback(analysis.controller.to_control() * plant_tf, 1).poles()
    oscillatory = [p for p in poles if p.imag > 1e-6 and abs(p) < 2 * math.pi * F_POLES_MAX_HZ]
    worst = min(oscillatory, key=lambda p: -p.real / abs(p)) if oscillatory else None
    return {
        "gm_db": analysis.gain_margin_db,
        "gm_hz": analysis.gain_margin_hz,
        "pm_deg": analysis.phase_margin_deg,
        "crossover_hz": analysis.crossover_hz,
        "stable": bool(np.all(poles.real < 0)),
        "zeta_min": -worst.real / abs(worst) if worst is not None else math.nan,
        "f_zeta_min_hz": abs(worst) / (2 * math.pi) if worst is not None else math.nan,
    }


def _num(x: float, width: int, decimals: int) -> str:
    return f"{'—':>{width}}" if math.isnan(x) else f"{x:>{width}.{decimals}f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="PI velocity loop (+ notch) on the base axis, margins with and without the resonance modelled."
    )
    parser.add_argument(
        "--crossover-hz",
        type=float,
        default=5.0,
        help="crossover frequency of the PI design on the rigid model, Hz (default 5)",
    )
    parser.add_argument("--delay-s", type=float, default=0.5e-3, help="servo delay in s (default 0.0005)")
    args = parser.parse_args(argv)

    drive = df.get_axis("base").model
    rigid = drive.rigid()
    tors = drive.mode("torsional")

    print("base axis (Good, Sweet & Strobel 1985, eq. 3)")
    print(f"  Wm/Ic = {drive.factored('motor-velocity', 'current')}")
    print(f"  Wl/Ic = {drive.factored('load-velocity', 'current')}")
    print(f"  rigid = {rigid.factored('motor-velocity', 'current')}")
    print(
        f"  torsional mode {tors.f_hz:.2f} Hz, zeta {tors.zeta:.3f}; anti-resonance {drive.antiresonance().f_hz:.2f} Hz"
    )

    ti_s = 5.0 / (2 * math.pi * args.crossover_hz)
    design = gains_for_crossover(
        rigid, crossover_hz=args.crossover_hz, ti_s=ti_s, delay=TimeDelay(delay_s=args.delay_s)
    )
    controller = design.controller
    print(
        f"\nPI designed on the rigid model: crossover {args.crossover_hz:g} Hz, Kp = {design.pi.kp:.4g} A/(rad/s), "
        f"integral corner {design.pi.corner_hz:g} Hz, servo delay {args.delay_s * 1e3:g} ms"
    )
    notched = suggest_notch(drive, controller, output="load-velocity")
    cases = [
        ("motor loop, rigid model", analyze_loop(rigid, controller), rigid, "motor-velocity"),
        ("motor loop, two-inertia model", analyze_loop(drive, controller), drive, "motor-velocity"),
        ("load loop, rigid model", analyze_loop(rigid, controller), rigid, "motor-velocity"),
        ("load loop, two-inertia model", notched.before, drive, "load-velocity"),
        ("load loop, two-inertia + notch", notched.after, drive, "load-velocity"),
    ]
    print(f"\n(min ζ: least-damped closed-loop pole below {F_POLES_MAX_HZ:g} Hz; — when there is none)")
    print(f"{'loop':<34}{'GM (dB)':>9}{'at (Hz)':>9}{'PM (°)':>9}{'fc (Hz)':>9}{'stable':>8}{'min ζ':>8}{'at (Hz)':>9}")
    results = {}
    for name, analysis, model, output in cases:
        r = loop_summary(analysis, model.transfer_function(output, "current"))
        results[name] = r
        print(
            f"{name:<34}{r['gm_db']:>9.1f}{r['gm_hz']:>9.1f}{r['pm_deg']:>9.1f}{r['crossover_hz']:>9.1f}"
            f"{'yes' if r['stable'] else 'NO':>8}{_num(r['zeta_min'], 8, 3)}{_num(r['f_zeta_min_hz'], 9, 1)}"
        )

    rigid_load = results["load loop, rigid model"]
    real_load = results["load loop, two-inertia model"]
    after = results["load loop, two-inertia + notch"]
    n = notched.notch
    print("\nWhat this shows")
    print(
        f"- On the rigid model the load loop has {rigid_load['gm_db']:.0f} dB gain margin and "
        f"{rigid_load['pm_deg']:.0f}° phase margin."
    )
    print(
        f"- With the torsional resonance modelled, the same controller leaves "
        f"{real_load['gm_db']:.1f} dB gain margin at {real_load['gm_hz']:.1f} Hz and a closed-loop pole with "
        f"ζ = {real_load['zeta_min']:.3f}: the rigid model hid the problem "
        f"({'unstable' if not real_load['stable'] else 'barely stable'})."
    )
    motor = results["motor loop, two-inertia model"]
    print(
        f"- The motor (collocated) loop keeps its margins ({motor['gm_db']:.0f} dB, {motor['pm_deg']:.0f}°), "
        f"yet it has a closed-loop pole with ζ = {motor['zeta_min']:.2f} at {motor['f_zeta_min_hz']:.1f} Hz "
        "that the rigid model does not have: the arm rings while the motor looks calm, and the crossover "
        f"moves from {results['motor loop, rigid model']['crossover_hz']:.1f} to "
        f"{motor['crossover_hz']:.1f} Hz."
    )
    print(
        f"- The suggested notch at {n.f_hz:.2f} Hz (zero damping {n.zeta_zero:.2f} = the mode's, pole damping "
        f"{n.zeta_pole:.1f}; width {n.width_hz:.1f} Hz, depth {n.depth_db:.1f} dB) brings the load loop back to "
        f"{after['gm_db']:.1f} dB / {after['pm_deg']:.0f}°; the notch cancels the mode, which then keeps its "
        f"open-loop damping ζ = {after['zeta_min']:.2f}."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
