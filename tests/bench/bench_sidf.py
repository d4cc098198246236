"""Benchmark: SIDF map of the base-axis nonlinear drive, ours vs scipy.integrate.solve_ivp.

Job (issue 4): the open-loop base-axis nonlinear drive, G(jω; a) on 40
log-spaced frequencies 1–100 Hz × 6 amplitudes (3–100 % of the current limit)
by sine-dwell simulation, accurate to 1 dB / 5°.

- ours: :func:`drivefreq.nonlinear.describing_function_map` with
  ``method="simulate"`` (all 240 cases batched, exact stick–slip steps).
- baseline: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, atol 1e-9) of the
  same drive with the Coulomb friction smoothed as ``Fc·tanh(v/1e-3)`` (so an
  ODE solver can run it at all), one case at a time, same initial state (our
  harmonic-balance start), same settle and measurement windows, first
  harmonic from the dense output at our sample instants. Timed on a sample of
  cases spread over the grid and scaled to the 240 cases.
- accuracy: ours against a refined run of ours (step ÷4, measurement steps
  ×4, settle 1 s and at least 2 periods), printed over the whole grid and
  where the distortion is below 5 %.
- harmonic balance: 200 frequencies × 10 amplitudes.

Run: ``python tests/bench/bench_sidf.py [--baseline-cases N]``. The last two
lines are ``RESULT sidf-simulate ours_s=… baseline_s=… ratio=…`` (ratio per
case, baseline/ours) and ``RESULT sidf-balance ours_s=…``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from scipy.integrate import solve_ivp

from drivefreq.nonlinear import DwellSettings, describing_function_map, get_nonlinear_axis, input_amplitudes
from drivefreq.nonlinear.balance import solve_balance

F_HZ = np.logspace(0.0, 2.0, 40)
AMPLITUDES_PCT = [3.0, 10.0, 20.0, 30.0, 50.0, 100.0]
SMOOTHING = 1e-3  # rad/s, the tanh velocity scale of the baseline


def _baseline_case(
    drive, f_hz: float, amp: float, init: dict, settle_s: float, measure_s: float, n_samples: int
) -> tuple[complex, float]:
    """One sine dwell by RK45; returns (G, seconds)."""
    jm, jl, kt, c = drive.inertia_motor, drive.inertia_load, drive.torque_constant, drive.shaft_damping
    fm, fl, spring, lim = drive.friction_motor, drive.friction_load, drive.spring, drive.limiter.limit
    omega = 2 * np.pi * f_hz

    def rhs(t, y):
        x, wm, wl = y
        i = min(max(amp * np.sin(omega * t), -lim), lim)
        tau = spring.linear_stiffness * x + spring.cubic_stiffness * x**3 + c * (wm - wl)
        tm = fm.viscous_damping * wm + fm.coulomb_torque * np.tanh(wm / SMOOTHING)
        tl = fl.viscous_damping * wl + fl.coulomb_torque * np.tanh(wl / SMOOTHING)
        return [wm - wl, (kt * i - tm - tau) / jm, (tau - tl) / jl]

    y0 = [np.imag(init["shaft-twist"]), np.imag(init["motor-velocity"]), np.imag(init["load-velocity"])]
    t_meas = settle_s + np.arange(n_samples) * (measure_s / n_samples)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, settle_s + measure_s), y0, method="RK45", rtol=1e-6, atol=1e-9, t_eval=t_meas)
    elapsed = time.perf_counter() - t0
    wm = sol.y[1]
    ph = omega * t_meas
    h1 = (2.0 / n_samples) * (np.sum(wm * np.sin(ph)) + 1j * np.sum(wm * np.cos(ph)))
    return h1 / amp, elapsed


def _compare(a, b, mask=None) -> tuple[float, float]:
    ddb = np.abs(20 * np.log10(np.abs(a.g) / np.abs(b.g)))
    dph = np.abs(np.degrees(np.angle(a.g / b.g)))
    if mask is not None:
        ddb, dph = ddb[mask], dph[mask]
    return float(np.nanmax(ddb)), float(np.nanmax(dph))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-cases", type=int, default=12, help="cases timed with solve_ivp (>= 6)")
    args = parser.parse_args()
    n_base = max(6, args.baseline_cases)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpu, "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    drive = get_nonlinear_axis("base").drive
    settings = DwellSettings()
    n_cases = F_HZ.size * len(AMPLITUDES_PCT)

    describing_function_map(drive, F_HZ[:4], AMPLITUDES_PCT[:2], method="simulate")  # warm-up (imports)
    t0 = time.perf_counter()
    ours = describing_function_map(drive, F_HZ, AMPLITUDES_PCT, method="simulate", settings=settings)
    ours_s = time.perf_counter() - t0
    print(f"ours: {n_cases} cases in {ours_s:.3f} s ({1e3 * ours_s / n_cases:.2f} ms per case)")

    refined = DwellSettings(
        step_s=settings.step_s / 4,
        max_step_s=settings.max_step_s / 4,
        measure_steps=4 * settings.measure_steps,
        settle_s=1.0,
        min_settle_periods=2,
    )
    t0 = time.perf_counter()
    ref = describing_function_map(drive, F_HZ, AMPLITUDES_PCT, method="simulate", settings=refined)
    print(f"refined reference (step/4, settle 1 s): {time.perf_counter() - t0:.1f} s")
    low = ref.thd < 0.05
    db_all, deg_all = _compare(ours, ref)
    db_low, deg_low = _compare(ours, ref, low)
    print(
        f"accuracy vs refined: max {db_all:.3f} dB / {deg_all:.3f} deg over all cases; "
        f"{db_low:.3f} dB / {deg_low:.3f} deg where distortion < 5 % ({int(low.sum())} cases); "
        f"target 1 dB / 5 deg: {'met' if db_all <= 1 and deg_all <= 5 else 'NOT met'}"
    )

    # baseline on a sample spread over the grid
    amps = input_amplitudes(drive, AMPLITUDES_PCT)
    picks = [(int(round(j)), i % len(AMPLITUDES_PCT)) for i, j in enumerate(np.linspace(0, F_HZ.size - 1, n_base))]
    n_per, dt, settle = settings.plan(F_HZ)
    base_times, diffs = [], []
    for j, i in picks:
        f, a = F_HZ[j], amps[i]
        sol = solve_balance(drive, [f], [a])
        init = {
            "motor-velocity": sol.motor_velocity[0],
            "load-velocity": sol.load_velocity[0],
            "shaft-twist": sol.shaft_twist[0],
        }
        g, secs = _baseline_case(
            drive, f, a, init, settle[j] * dt[j], settings.measure_steps * dt[j], settings.measure_steps
        )
        base_times.append(secs)
        gd = ours.g[i, j]
        diffs.append((20 * np.log10(abs(g) / abs(gd)), np.degrees(np.angle(g / gd))))
        print(
            f"  baseline case f={f:7.3f} Hz a={AMPLITUDES_PCT[i]:5.1f} %: {secs:7.2f} s; "
            f"tanh-smoothed minus ours {diffs[-1][0]:+.3f} dB {diffs[-1][1]:+.2f} deg "
            f"(distortion {100 * ours.thd[i, j]:.1f} %)"
        )
    per_case_base = float(np.mean(base_times))
    baseline_s = per_case_base * n_cases
    ratio = per_case_base / (ours_s / n_cases)
    print(
        f"baseline: {per_case_base:.2f} s per case (mean of {len(base_times)}), scaled to {n_cases} cases "
        f"{baseline_s:.1f} s; per-case ratio {ratio:.0f}x (target >= 50x); whole map {ours_s:.2f} s "
        f"(target < 5 s)"
    )

    fb = np.logspace(0.0, 2.0, 200)
    amps10 = np.linspace(3.0, 100.0, 10)
    describing_function_map(drive, fb[:5], amps10[:2])  # warm-up
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        describing_function_map(drive, fb, amps10)
        times.append(time.perf_counter() - t0)
    bal_s = float(np.median(times))
    print(
        f"balance: 200 x 10 map, median of 3 runs {bal_s:.3f} s (runs {', '.join(f'{t:.3f}' for t in times)}; "
        "target < 0.5 s)"
    )
    print(f"RESULT sidf-simulate ours_s={ours_s:.3f} baseline_s={baseline_s:.1f} ratio={ratio:.0f}")
    print(f"RESULT sidf-balance ours_s={bal_s:.4f}")


if __name__ == "__main__":
    main()
