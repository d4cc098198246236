"""Benchmark: the nonlinear package's hot paths, the code as it was on main and ours, in one process.

The baseline is the code of commit ``BASELINE_REV`` (main before the
nonlinear package got its one describing-function core), read from git and
loaded under private module names, so both run side by side on the same
inputs:

- ``sim``: the default measurement's nonlinear simulation
  (:data:`drivefreq.jobs.defaults.DEFAULT_TEST`: the base axis's nonlinear
  drive, band-limited white current at 5 % and 20 % RMS, 30 s each at
  2 kHz), one ``simulate`` per level as the rig calls it; the outputs must be
  identical.
- ``dwell``: the sine dwell of the default describing-function map
  (:data:`drivefreq.jobs.defaults.DEFAULT_DESCRIBING`, the servo, 4 × 30
  cases) from the same harmonic-balance start.
- ``ridf``: the random-input equivalent drives of the fit's nonlinear
  candidates (``coulomb-friction``, ``stiffening-spring``, ``current-limit``,
  ``backlash`` and the three together) at 5, 10 and 20 % RMS, called as the
  fit's residual calls it (levels given per call), ``--calls`` times each.
- ``diagnose``: the diagnosis of ``tests/analysis/test_nonlinear_effects.py``'s
  two cases (three levels each) with the engine calling the old
  equivalent-drive solver, then ours.

Each timing is the best of ``--repeat`` runs, old and new alternating, in
CPU seconds of this process (``time.process_time``: all of it is
single-threaded, so on an idle machine that is the wall time; on a shared
one the wall time measures the other jobs too). Run
from a git checkout: ``python tests/bench/bench_nonlinear.py``. The last line
is ``RESULT nonlinear sim_old_s=… sim_new_s=… ridf_old_s=… ridf_new_s=…
dwell_old_s=… dwell_new_s=… diagnose_old_s=… diagnose_new_s=…``.
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

import drivefreq.analysis.nonlinear as nl_fit
from drivefreq import AXES, FRF
from drivefreq.analysis import diagnose
from drivefreq.jobs.defaults import DEFAULT_DESCRIBING, DEFAULT_TEST
from drivefreq.measure import random_noise
from drivefreq.nonlinear import DwellSettings, describing_function_map, get_nonlinear_axis, input_amplitudes
from drivefreq.nonlinear.balance import solve_balance

BASELINE_REV = "c7025af855ac7bc128bcf2dbc1af8c6fa90758c8"
ROOT = Path(__file__).resolve().parents[2]


def _baseline(path: str) -> types.ModuleType:
    """The module at *path* as of BASELINE_REV, loaded as a sibling of today's (relative imports resolve)."""
    try:
        src = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{BASELINE_REV}:{path}"], capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SystemExit(f"cannot read {path} at {BASELINE_REV} from git ({exc}); run from a git checkout") from None
    package, name = path[:-3].replace("/", ".").rsplit(".", 1)
    module = types.ModuleType(f"{package}._baseline_{name}")
    module.__package__ = package
    sys.modules[module.__name__] = module
    exec(compile(src, f"{BASELINE_REV[:7]}:{path}", "exec"), module.__dict__)
    return module


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def bench_sim(old_sim, repeat: int) -> tuple[float, float]:
    drive = get_nonlinear_axis("base").drive
    t = DEFAULT_TEST
    fs, n = float(t["fs_hz"]), int(round(t["duration_s"] * t["fs_hz"]))
    rng = np.random.default_rng(0)
    cmds = [
        random_noise(
            fs_hz=fs,
            n_samples=n,
            f_lo_hz=t["f_lo_hz"],
            f_hi_hz=t["f_hi_hz"],
            rng=rng,
            amplitude_pct=pct,
            current_limit_a=drive.current_limit_a,
        ).values
        for pct in t["levels_pct"]
    ]
    olds, news = [], []
    for _ in range(repeat):
        olds.append(_best(lambda: [old_sim.simulate_records(drive, c, fs_hz=fs) for c in cmds], 1))
        news.append(_best(lambda: [drive.simulate(c, fs_hz=fs) for c in cmds], 1))
    (old_s, old), (new_s, new) = min(olds, key=lambda r: r[0]), min(news, key=lambda r: r[0])
    same = all(np.array_equal(a[k], b[k]) for a, b in zip(old, new) for k in a)
    print(
        f"sim: {len(cmds)} levels x {n} samples at {fs:g} Hz: old {old_s:.3f} s, new {new_s:.3f} s "
        f"({old_s / new_s:.1f}x); outputs identical: {same}"
    )
    return old_s, new_s


def bench_dwell(old_sim, repeat: int) -> tuple[float, float]:
    servo = get_nonlinear_axis("base").servo
    d = DEFAULT_DESCRIBING
    f = np.asarray(d["f_hz"])
    amp = input_amplitudes(servo, d["amplitudes_pct"])
    ff, aa = (x.ravel() for x in np.meshgrid(f, amp))
    sol = solve_balance(servo, ff, aa, input="velocity-command")
    init = {
        "motor-velocity": sol.motor_velocity,
        "load-velocity": sol.load_velocity,
        "shaft-twist": sol.shaft_twist,
        "integrator": (aa - sol.motor_velocity) / (2j * np.pi * ff),
    }
    kw = dict(
        input="velocity-command", output="motor-velocity", initial=init, settings=DwellSettings.for_frequencies(f)
    )
    olds, news = [], []
    for _ in range(repeat):
        olds.append(_best(lambda: old_sim.sine_dwell_batch(servo, ff, aa, **kw), 1))
        news.append(_best(lambda: describing_function_map(servo, f, d["amplitudes_pct"], method="simulate"), 1))
    (old_s, old), (new_s, new) = min(olds, key=lambda r: r[0]), min(news, key=lambda r: r[0])
    g_old = (old["h1"] / aa).reshape(new.g.shape)
    dev = np.max(np.abs(new.g - g_old) / np.abs(g_old))
    print(
        f"dwell: {ff.size} cases: old {old_s:.3f} s (dwell only), new {new_s:.3f} s (whole map: balance start "
        f"and dwell; {old_s / new_s:.1f}x); max relative difference of G {dev:.1e}"
    )
    return old_s, new_s


def _cases(old_fit):
    base = AXES["base"].model
    soft = dataclasses.replace(base, damping_motor=0.5 * base.damping_motor)
    wide = dataclasses.replace(base, stiffness=1.5 * base.stiffness)
    specs = [
        ("coulomb-friction", base, [("CoulombFriction", {"torque_nm": 0.1})]),
        ("stiffening-spring", base, [("StiffeningSpring", {"cubic_stiffness": 2.0})]),
        ("current-limit", base, [("CurrentLimit", {"limit_a": 3.0})]),
        ("backlash", wide, [("Backlash", {"half_width_rad": 0.03})]),
        (
            "all three",
            soft,
            [
                ("CoulombFriction", {"torque_nm": 0.12}),
                ("StiffeningSpring", {"cubic_stiffness": 0.8}),
                ("CurrentLimit", {"limit_a": 6.0}),
            ],
        ),
    ]
    for name, b, effects in specs:
        yield (
            name,
            b,
            tuple(getattr(nl_fit, cls)(**kw) for cls, kw in effects),
            tuple(getattr(old_fit, cls)(**kw) for cls, kw in effects),
        )


def bench_ridf(old_fit, calls: int, repeat: int) -> tuple[float, float]:
    limit = AXES["base"].current_limit_a
    new_levels = [nl_fit.ExcitationLevel(rms_a=p / 100 * limit, band_hz=(0.0, 50.0)) for p in (5.0, 10.0, 20.0)]
    old_levels = [old_fit.ExcitationLevel(rms_a=p / 100 * limit, band_hz=(0.0, 50.0)) for p in (5.0, 10.0, 20.0)]
    old_total = new_total = 0.0
    for name, base, new_eff, old_eff in _cases(old_fit):
        old_s = new_s = float("inf")
        for _ in range(repeat):
            old_s = min(
                old_s,
                _best(
                    lambda: [
                        old_fit.equivalent_models(base, old_eff, old_levels)  # noqa: B023
                        for _ in range(calls)
                    ],
                    1,
                )[0],
            )
            new_s = min(
                new_s,
                _best(
                    lambda: [
                        nl_fit.equivalent_models(base, new_eff, new_levels)  # noqa: B023
                        for _ in range(calls)
                    ],
                    1,
                )[0],
            )
        old_m = old_fit.equivalent_models(base, old_eff, old_levels)[0]
        new_m = nl_fit.equivalent_models(base, new_eff, new_levels)
        dev = max(
            abs(getattr(a, k) / getattr(b, k) - 1)
            for a, b in zip(new_m, old_m)
            for k in ("damping_motor", "stiffness", "torque_constant")
        )
        print(
            f"ridf {name:17s}: old {1e3 * old_s / calls:.3f} ms, new {1e3 * new_s / calls:.3f} ms per call "
            f"(3 levels; {old_s / new_s:.2f}x); max relative difference of Bm, k, Kt {dev:.1e}"
        )
        old_total += old_s
        new_total += new_s
    return old_total, new_total


def bench_diagnose(old_fit, repeat: int) -> tuple[float, float]:
    base = AXES["base"].model
    limit = AXES["base"].current_limit_a
    f = np.linspace(0.5, 50.0, 100)
    rng = np.random.default_rng(3)
    frf_sets = []
    for _, truth, effects, _ in _cases(old_fit):
        if len(effects) != 1 or type(effects[0]).__name__ not in ("CurrentLimit", "Backlash"):
            continue
        pcts = (10.0, 20.0, 40.0) if isinstance(effects[0], nl_fit.CurrentLimit) else (5.0, 10.0, 20.0)
        levels = [nl_fit.ExcitationLevel(rms_a=p / 100 * limit, band_hz=(0.0, 50.0)) for p in pcts]
        frfs = []
        for p, m in zip(pcts, nl_fit.equivalent_models(truth, effects, levels)):
            h = m.frequency_response(f, output="motor-velocity").h
            std = 0.02 * np.abs(h)
            noise = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / np.sqrt(2)
            frfs.append(
                FRF(
                    f_hz=f,
                    h=h + std * noise,
                    std=std,
                    metadata={
                        "amplitude_pct": repr(p),
                        "current_limit_a": repr(limit),
                        "excitation_f_lo_hz": "0",
                        "excitation_f_hi_hz": "50",
                    },
                )
            )
        frf_sets.append(frfs)
    fixed = {"torque_constant": base.torque_constant}
    ours = nl_fit.equivalent_models

    def run() -> list:
        return [diagnose(frfs, "two-inertia", fixed=fixed).suggestions[0] for frfs in frf_sets]

    def old_solver(b, effects, levels, **kw):  # the engine's call, answered by the baseline solver
        old_effects = tuple(getattr(old_fit, type(e).__name__)(**{k: getattr(e, k) for k in e.units}) for e in effects)
        old_levels = [old_fit.ExcitationLevel(rms_a=lv.rms_a, band_hz=lv.band_hz) for lv in levels]
        return old_fit.equivalent_models(b, old_effects, old_levels, **kw)[0]

    old_s = new_s = float("inf")
    for _ in range(repeat):
        nl_fit.equivalent_models = old_solver
        try:
            t_old, old_top = _best(run, 1)
        finally:
            nl_fit.equivalent_models = ours
        t_new, new_top = _best(run, 1)
        old_s, new_s = min(old_s, t_old), min(new_s, t_new)
    for a, b in zip(old_top, new_top):
        print(f"diagnose: suggestion {b.effect} (old {a.effect}); parameters old {a.parameters}, new {b.parameters}")
    print(
        f"diagnose: {len(frf_sets)} diagnoses (3 levels each): old {old_s:.2f} s, new {new_s:.2f} s "
        f"({old_s / new_s:.2f}x)"
    )
    return old_s, new_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs of each timing (best reported)")
    parser.add_argument("--calls", type=int, default=200, help="equivalent-drive calls per ridf case")
    args = parser.parse_args()
    old_sim = _baseline("drivefreq/nonlinear/simulate.py")
    old_fit = _baseline("drivefreq/analysis/nonlinear.py")
    sim = bench_sim(old_sim, args.repeat)
    dwell = bench_dwell(old_sim, args.repeat)
    ridf = bench_ridf(old_fit, args.calls, args.repeat)
    diag = bench_diagnose(old_fit, args.repeat)
    print(
        f"RESULT nonlinear sim_old_s={sim[0]:.3f} sim_new_s={sim[1]:.3f} ridf_old_s={ridf[0]:.3f} "
        f"ridf_new_s={ridf[1]:.3f} dwell_old_s={dwell[0]:.3f} dwell_new_s={dwell[1]:.3f} "
        f"diagnose_old_s={diag[0]:.2f} diagnose_new_s={diag[1]:.2f}"
    )


if __name__ == "__main__":
    main()
