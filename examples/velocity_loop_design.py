"""Velocity-loop design on the base axis: why a rigid model misleads.

Good, Sweet & Strobel (1985) stress that a control design on a rigid-body
drive model hides what the compliant harmonic drive does. This script shows
it with python-control:

1. Take the base axis (paper eq. 3) as python-control transfer functions:
   motor velocity per current ``Wm/Ic`` (collocated), load velocity per
   current ``Wl/Ic`` (non-collocated), and the rigid-body approximation
   ``Kt/((Jm+Jl)s + Bm+Bl)`` (eq. 4 form) that a designer might start from.
2. Design a PI velocity controller on the rigid model for a chosen
   crossover frequency (default 5 Hz, phase margin > 100° on the rigid model).
3. Close the loop on the motor velocity (tachometer, as in the paper's servo)
   and on the load (arm) velocity, with and without the resonance modelled,
   and print gain/phase margins and the least-damped closed-loop pole.
4. Add a notch at the torsional resonance and check the load loop again.

The servo delay (0.5 ms: a 2 kHz digital loop with one sample of
computation, as a 3rd-order Padé approximation) is a chosen, plausible value,
not the paper's. Run ``python examples/velocity_loop_design.py --help``.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

import control as ct
import drivefreq as df


def pi_controller(plant: ct.TransferFunction, crossover_hz: float, *, integral_ratio: float = 5.0):
    """PI ``Kp (1 + wi/s)`` with ``wi = 2π fc / integral_ratio`` and ``|C P(j 2π fc)| = 1``."""
    wc = 2 * math.pi * crossover_hz
    shape = ct.tf([1.0, wc / integral_ratio], [1.0, 0.0])
    kp = 1.0 / abs(complex((shape * plant)(1j * wc)))
    return kp * shape, kp


def notch(f_hz: float, zeta_zero: float, zeta_pole: float) -> ct.TransferFunction:
    """``((s/w)² + 2 ζz s/w + 1) / ((s/w)² + 2 ζp s/w + 1)`` at ``w = 2π f_hz``."""
    w = 2 * math.pi * f_hz
    return ct.tf([1 / w**2, 2 * zeta_zero / w, 1.0], [1 / w**2, 2 * zeta_pole / w, 1.0])


#: Closed-loop poles above this frequency are left out of the damping check:
#: the Padé approximation of the delay adds fast poles that are not physical.
F_POLES_MAX_HZ = 100.0


def loop_summary(loop: ct.TransferFunction) -> dict:
    """Margins of the open loop and the least-damped closed-loop pole of ``L/(1+L)`` below 100 Hz."""
    gm, pm, wg, wp = ct.margin(loop)
    poles = ct.feedback(loop, 1).poles()
    oscillatory = [p for p in poles if p.imag > 1e-6 and abs(p) < 2 * math.pi * F_POLES_MAX_HZ]
    worst = min(oscillatory, key=lambda p: -p.real / abs(p)) if oscillatory else None
    return {
        "gm_db": 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else math.inf,
        "gm_hz": wg / (2 * math.pi) if np.isfinite(wg) else math.nan,
        "pm_deg": pm,
        "crossover_hz": wp / (2 * math.pi) if np.isfinite(wp) else math.nan,
        "stable": bool(np.all(poles.real < 0)),
        "zeta_min": -worst.real / abs(worst) if worst is not None else math.nan,
        "f_zeta_min_hz": abs(worst) / (2 * math.pi) if worst is not None else math.nan,
    }


def _num(x: float, width: int, decimals: int) -> str:
    return f"{'—':>{width}}" if math.isnan(x) else f"{x:>{width}.{decimals}f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="PI velocity loop (+ notch) on the base axis, "
                                                 "margins with and without the resonance modelled.")
    parser.add_argument("--crossover-hz", type=float, default=5.0,
                        help="crossover frequency of the PI design on the rigid model, Hz (default 5)")
    parser.add_argument("--delay-s", type=float, default=0.5e-3,
                        help="servo delay in s, Padé-approximated (default 0.0005)")
    args = parser.parse_args(argv)

    drive = df.get_axis("base").model
    wm_ic = drive.transfer_function("motor-velocity", "current")      # collocated
    wl_ic = drive.transfer_function("load-velocity", "current")       # non-collocated
    rigid = drive.rigid().transfer_function("motor-velocity", "current")
    delay = ct.tf(*ct.pade(args.delay_s, 3))
    tors = drive.mode("torsional")

    print("base axis (Good, Sweet & Strobel 1985, eq. 3)")
    print(f"  Wm/Ic = {drive.factored('motor-velocity', 'current')}")
    print(f"  Wl/Ic = {drive.factored('load-velocity', 'current')}")
    print(f"  rigid = {drive.rigid().factored('motor-velocity', 'current')}")
    print(f"  torsional mode {tors.f_hz:.2f} Hz, zeta {tors.zeta:.3f}; "
          f"anti-resonance {drive.antiresonance().f_hz:.2f} Hz")

    controller, kp = pi_controller(rigid * delay, args.crossover_hz)
    print(f"\nPI designed on the rigid model: crossover {args.crossover_hz:g} Hz, Kp = {kp:.4g} A/(rad/s), "
          f"integral corner {args.crossover_hz / 5:g} Hz, servo delay {args.delay_s * 1e3:g} ms")
    wn_notch = notch(tors.f_hz, tors.zeta, 1.0)
    cases = [
        ("motor loop, rigid model", controller * rigid * delay),
        ("motor loop, two-inertia model", controller * wm_ic * delay),
        ("load loop, rigid model", controller * rigid * delay),
        ("load loop, two-inertia model", controller * wl_ic * delay),
        ("load loop, two-inertia + notch", controller * wn_notch * wl_ic * delay),
    ]
    print(f"\n(min ζ: least-damped closed-loop pole below {F_POLES_MAX_HZ:g} Hz; — when there is none)")
    print(f"{'loop':<34}{'GM (dB)':>9}{'at (Hz)':>9}{'PM (°)':>9}{'fc (Hz)':>9}{'stable':>8}"
          f"{'min ζ':>8}{'at (Hz)':>9}")
    results = {}
    for name, loop in cases:
        r = loop_summary(loop)
        results[name] = r
        print(f"{name:<34}{r['gm_db']:>9.1f}{r['gm_hz']:>9.1f}{r['pm_deg']:>9.1f}{r['crossover_hz']:>9.1f}"
              f"{'yes' if r['stable'] else 'NO':>8}{_num(r['zeta_min'], 8, 3)}{_num(r['f_zeta_min_hz'], 9, 1)}")

    rigid_load = results["load loop, rigid model"]
    real_load = results["load loop, two-inertia model"]
    notched = results["load loop, two-inertia + notch"]
    print("\nWhat this shows")
    print(f"- On the rigid model the load loop has {rigid_load['gm_db']:.0f} dB gain margin and "
          f"{rigid_load['pm_deg']:.0f}° phase margin.")
    print(f"- With the torsional resonance modelled, the same controller leaves "
          f"{real_load['gm_db']:.1f} dB gain margin at {real_load['gm_hz']:.1f} Hz and a closed-loop pole with "
          f"ζ = {real_load['zeta_min']:.3f}: the rigid model hid the problem "
          f"({'unstable' if not real_load['stable'] else 'barely stable'}).")
    motor = results["motor loop, two-inertia model"]
    print(f"- The motor (collocated) loop keeps its margins ({motor['gm_db']:.0f} dB, {motor['pm_deg']:.0f}°), "
          f"yet it has a closed-loop pole with ζ = {motor['zeta_min']:.2f} at {motor['f_zeta_min_hz']:.1f} Hz "
          "that the rigid model does not have: the arm rings while the motor looks calm, and the crossover "
          f"moves from {results['motor loop, rigid model']['crossover_hz']:.1f} to "
          f"{motor['crossover_hz']:.1f} Hz.")
    print(f"- A notch at {tors.f_hz:.2f} Hz (zero damping {tors.zeta:.2f} = the mode's, pole damping 1.0) brings "
          f"the load loop back to {notched['gm_db']:.1f} dB / {notched['pm_deg']:.0f}°; the notch cancels the "
          f"mode, which then keeps its open-loop damping ζ = {notched['zeta_min']:.2f}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
