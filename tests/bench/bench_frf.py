"""Benchmark: a simulated FRF test of the base axis, ours against python-control + scipy.

The job (issue 3): base axis, band-limited random excitation (0–200 Hz, 20 %
of the current limit RMS), 2^20 samples at 2 kHz, tachometer noise
(0.05 rad/s RMS), H1 and coherence with 4096-sample Hann segments, 50 %
overlap.

- ours: ``random_noise`` → ``Rig(...).run`` (exact first-order-hold
  simulation by compiled recurrences) → ``welch_frf``.
- baseline, same job: numpy white noise through a Butterworth filter
  (``scipy.signal.sosfilt``), ``control.forced_response`` (also a
  first-order hold), the same noise, ``scipy.signal.csd`` / ``welch`` for
  H1 and coherence.

Both are checked to compute the same thing (our simulation on the baseline's
command against ``forced_response``; our estimator on the baseline's data
against scipy's) before timing. Memory: a 2^24-sample job runs in a child
process; its peak resident set size (``resource.getrusage``) and the peak of
traced allocations (``tracemalloc``) are printed.

Timing: after one warm-up run of ours, ``ROUNDS`` rounds of one baseline
run followed by ``REPEATS_OURS`` runs of ours; medians over all rounds.

Run: ``python tests/bench/bench_frf.py``. The last line is
``RESULT frf ours_s=<median> baseline_s=<median> ratio=<baseline/ours>``.
"""

from __future__ import annotations

import os
import platform
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

FS_HZ = 2000.0
N_SAMPLES = 2**20
NPERSEG = 4096
F_MAX_HZ = 200.0
AMPLITUDE_PCT = 20.0
TACH_NOISE = 0.05
#: Rounds of (one baseline run, then REPEATS_OURS runs of ours): the two are interleaved so that both
#: see the same machine (a shared VM drifts by 20-30 % within minutes) and ours is not timed only in
#: the state the same-job checks leave (measured: about 20 % slower directly after them).
ROUNDS = 3
REPEATS_OURS = 3


def ours(n_samples: int = N_SAMPLES, seed: int = 1):
    import drivefreq as df
    from drivefreq import measure as m

    axis = df.get_axis("base")
    exc = m.random_noise(fs_hz=FS_HZ, n_samples=n_samples, f_hi_hz=F_MAX_HZ, amplitude_pct=AMPLITUDE_PCT,
                         current_limit_a=axis.current_limit_a, rng=seed)
    rec = m.Rig(plant=axis.model, sensors=(m.Tachometer(noise_rad_s=TACH_NOISE),)).run(exc, rng=seed + 1)
    return m.welch_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS_HZ, nperseg=NPERSEG)


def _baseline_command(rng: np.random.Generator, n: int, limit_a: float) -> np.ndarray:
    import scipy.signal as ss

    sos = ss.butter(8, F_MAX_HZ, fs=FS_HZ, output="sos")
    u = ss.sosfilt(sos, rng.standard_normal(n))
    return u * (AMPLITUDE_PCT / 100 * limit_a / np.std(u))


def baseline(seed: int = 1):
    import control
    import scipy.signal as ss

    import drivefreq as df

    axis = df.get_axis("base")
    rng = np.random.default_rng(seed)
    u = _baseline_command(rng, N_SAMPLES, axis.current_limit_a)
    sys_ = control.ss(*axis.model.matrices)[0, 0]
    t = np.arange(N_SAMPLES) / FS_HZ
    y = control.forced_response(sys_, t, u).outputs + TACH_NOISE * rng.standard_normal(N_SAMPLES)
    f, pxy = ss.csd(u, y, fs=FS_HZ, nperseg=NPERSEG)
    _, pxx = ss.welch(u, fs=FS_HZ, nperseg=NPERSEG)
    _, pyy = ss.welch(y, fs=FS_HZ, nperseg=NPERSEG)
    return f, pxy / pxx, np.abs(pxy) ** 2 / (pxx * pyy)


def same_job_checks() -> None:
    """Our pieces compute what the baseline's compute (printed, and asserted)."""
    import control
    import scipy.signal as ss

    import drivefreq as df
    from drivefreq import measure as m
    from drivefreq.measure import _lti

    axis = df.get_axis("base")
    rng = np.random.default_rng(5)
    n = 20000
    u = _baseline_command(rng, n, axis.current_limit_a)
    u[0] = 0.0    # forced_response starts at rest with u(0) = u[0]; ours ramps from 0 before t = 0
    a, b, c, d = axis.model.matrices
    y_ref = control.forced_response(control.ss(a, b, c, d)[0, 0], np.arange(n) / FS_HZ, u).outputs
    y = _lti.simulate(_lti.SS(a, b[:, 0], c[:1], d[:1, 0]), u, fs_hz=FS_HZ)[0]
    sim_err = float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))
    y_noisy = y + TACH_NOISE * rng.standard_normal(n)
    frf = m.welch_frf(u, y_noisy, fs_hz=FS_HZ, nperseg=NPERSEG, f_hi_hz=F_MAX_HZ)
    f, pxy = ss.csd(u, y_noisy, fs=FS_HZ, nperseg=NPERSEG)
    _, pxx = ss.welch(u, fs=FS_HZ, nperseg=NPERSEG)
    _, pyy = ss.welch(y_noisy, fs=FS_HZ, nperseg=NPERSEG)
    k = np.searchsorted(f, frf.f_hz)
    h_err = float(np.max(np.abs(frf.h - (pxy / pxx)[k]) / np.abs(frf.h)))
    coh_err = float(np.max(np.abs(frf.coherence - (np.abs(pxy) ** 2 / (pxx * pyy))[k])))
    print(f"same job: simulation vs control.forced_response max rel diff {sim_err:.2e}; "
          f"H1 vs scipy csd/welch max rel diff {h_err:.2e} (0–{F_MAX_HZ:g} Hz); coherence max diff {coh_err:.2e}")
    assert sim_err < 1e-9 and h_err < 1e-9 and coh_err < 1e-9


def timed(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def memory_child() -> None:
    """Run in a child: the 2^24-sample job, then print the traced peak."""
    import tracemalloc

    tracemalloc.start()
    frf = ours(n_samples=2**24)
    _, peak = tracemalloc.get_traced_memory()
    print(f"{peak / 2**20:.1f} {len(frf)}")


def memory() -> tuple[float, float]:
    """(peak RSS MB, traced peak MB) of the 2^24-sample job in a fresh process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = subprocess.run([sys.executable, __file__, "--memory-child"], check=True, capture_output=True, text=True)
    rss_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    traced_mb = float(out.stdout.split()[0])
    return max(rss_kb, before) / 1024.0, traced_mb


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            names = [ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def main() -> None:
    import control  # noqa: F401  - import costs are not part of the job
    import scipy.signal  # noqa: F401

    same_job_checks()
    ours()                                   # warm-up (first-call costs)
    t_ours: list[float] = []
    t_base: list[float] = []
    for _ in range(ROUNDS):
        t_base += timed(baseline, 1)
        t_ours += timed(ours, REPEATS_OURS)
    med_ours, med_base = statistics.median(t_ours), statistics.median(t_base)
    print(f"ours:     {', '.join(f'{t:.4f}' for t in t_ours)} s  (median {med_ours:.4f} s)")
    print(f"baseline: {', '.join(f'{t:.3f}' for t in t_base)} s  (median {med_base:.3f} s)")
    per_round = [t_base[r] / statistics.median(t_ours[r * REPEATS_OURS:(r + 1) * REPEATS_OURS])
                 for r in range(ROUNDS)]
    print(f"ratio per round (the host drifts): {', '.join(f'{x:.0f}' for x in per_round)}")
    rss_mb, traced_mb = memory()
    print(f"memory, 2^24-sample job (ours, fresh process): peak RSS {rss_mb:.0f} MB, "
          f"peak traced allocations {traced_mb:.0f} MB (limit 1536 MB)")
    print(f"machine: {machine()}")
    print(f"RESULT frf ours_s={med_ours:.4f} baseline_s={med_base:.3f} ratio={med_base / med_ours:.1f}")


if __name__ == "__main__":
    if "--memory-child" in sys.argv:
        memory_child()
    else:
        main()
