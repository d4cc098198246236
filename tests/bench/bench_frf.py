"""Benchmark: a simulated FRF test of the base axis; ours against the same job written plainly, the kernel
limit and python-control, in one run.

The job (issue 3): base axis, band-limited random excitation (0–200 Hz, 20 %
of the current limit RMS), 2^20 samples at 2 kHz, tachometer noise
(0.05 rad/s RMS), H1 and coherence with 4096-sample Hann segments, 50 %
overlap.

- ours: ``random_noise`` → ``Rig(...).run`` (exact first-order-hold
  simulation by ``lfilter``) → ``welch_frf`` (which also gives the
  uncertainty and the leakage bias, which the others do not).
- plain (issue 15): the same job written plainly by a competent user: white
  noise through a Butterworth filter (``scipy.signal.sosfilt``), the plant
  discretized for a first-order hold (``cont2discrete(method="foh")``,
  ``ss2tf``) and run by ``lfilter``, the same noise, ``csd`` / ``welch`` for
  H1 and ``coherence``.
- kernels (issue 15): the limit of this job's irreducible work: one
  ``lfilter`` pass of the plant over the record and one FFT pass over the
  Welch segments of both channels (``scipy.fft.rfft``), nothing else.
- control: the same as plain with ``control.forced_response`` (also a
  first-order hold, a Python loop) for the simulation.

All compute the same thing: our simulation against ``forced_response`` and
against the plain ``lfilter``, our estimator on the baseline's data against
scipy's, before timing. Memory: a 2^24-sample job runs in a child process;
its peak resident set size (``resource.getrusage``) and the peak of traced
allocations (``tracemalloc``) are printed.

Timing: after one warm-up run of each, ``ROUNDS`` rounds of one control run
followed by ``REPEATS`` runs each of plain, kernels and ours; medians over
all rounds, and the ratios per round (the shared host drifts).

Run: ``python tests/bench/bench_frf.py``. The last line is
``RESULT frf ours_s= plain_s= kernels_s= control_s= ratio_plain=<plain/ours> ratio_kernels=<ours/kernels>``.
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
#: Rounds of (one control run, then REPEATS runs each of plain, kernels and ours): interleaved so that
#: all see the same machine (a shared VM drifts by 20-30 % within minutes).
ROUNDS = 3
REPEATS = 3


def ours(n_samples: int = N_SAMPLES, seed: int = 1):
    import drivefreq as df
    from drivefreq import measure as m

    axis = df.get_axis("base")
    exc = m.random_noise(
        fs_hz=FS_HZ,
        n_samples=n_samples,
        f_hi_hz=F_MAX_HZ,
        amplitude_pct=AMPLITUDE_PCT,
        current_limit_a=axis.current_limit_a,
        rng=seed,
    )
    rec = m.Rig(plant=axis.model, sensors=(m.Tachometer(noise_rad_s=TACH_NOISE),)).run(exc, rng=seed + 1)
    return m.welch_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS_HZ, nperseg=NPERSEG)


def _baseline_command(rng: np.random.Generator, n: int, limit_a: float) -> np.ndarray:
    import scipy.signal as ss

    sos = ss.butter(8, F_MAX_HZ, fs=FS_HZ, output="sos")
    u = ss.sosfilt(sos, rng.standard_normal(n))
    return u * (AMPLITUDE_PCT / 100 * limit_a / np.std(u))


def _plain_filter(model) -> tuple[np.ndarray, np.ndarray]:
    """``(b, a)`` of the plant (current → motor velocity) discretized for a first-order hold."""
    import scipy.signal as ss

    a, b, c, d = model.matrices
    num, den = ss.ss2tf(*ss.cont2discrete((a, b[:, :1], c[:1], d[:1, :1]), 1 / FS_HZ, method="foh")[:4])
    return num[0], den


def plain(seed: int = 1):
    """The job as a competent user writes it with scipy."""
    import scipy.signal as ss

    import drivefreq as df

    axis = df.get_axis("base")
    rng = np.random.default_rng(seed)
    u = _baseline_command(rng, N_SAMPLES, axis.current_limit_a)
    y = ss.lfilter(*_plain_filter(axis.model), u) + TACH_NOISE * rng.standard_normal(N_SAMPLES)
    f, pxy = ss.csd(u, y, fs=FS_HZ, nperseg=NPERSEG)
    _, pxx = ss.welch(u, fs=FS_HZ, nperseg=NPERSEG)
    _, coh = ss.coherence(u, y, fs=FS_HZ, nperseg=NPERSEG)
    return f, pxy / pxx, coh


def kernel_inputs(seed: int = 1):
    import drivefreq as df

    return np.random.default_rng(seed).standard_normal(N_SAMPLES), _plain_filter(df.get_axis("base").model)


def kernels(u: np.ndarray, plant: tuple[np.ndarray, np.ndarray]):
    """One lfilter pass over the record, one FFT pass over the Welch segments of both channels."""
    import scipy.signal as ss
    from scipy.fft import rfft

    y = ss.lfilter(*plant, u)
    return [rfft(np.lib.stride_tricks.sliding_window_view(x, NPERSEG)[:: NPERSEG // 2], axis=1) for x in (u, y)]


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
    from drivefreq import lti
    from drivefreq import measure as m

    axis = df.get_axis("base")
    rng = np.random.default_rng(5)
    n = 20000
    u = _baseline_command(rng, n, axis.current_limit_a)
    u[0] = 0.0  # forced_response starts at rest with u(0) = u[0]; ours ramps from 0 before t = 0
    a, b, c, d = axis.model.matrices
    y_ref = control.forced_response(control.ss(a, b, c, d)[0, 0], np.arange(n) / FS_HZ, u).outputs
    y = lti.simulate_foh(lti.SingleInputSS(a, b[:, 0], c[:1], d[:1, 0]), u, fs_hz=FS_HZ)[0]
    sim_err = float(np.max(np.abs(y - y_ref)) / np.max(np.abs(y_ref)))
    # lfilter from rest is the same hold: the command ramps from u[-1] = 0
    plain_err = float(np.max(np.abs(y - ss.lfilter(*_plain_filter(axis.model), u))) / np.max(np.abs(y)))
    y_noisy = y + TACH_NOISE * rng.standard_normal(n)
    frf = m.welch_frf(u, y_noisy, fs_hz=FS_HZ, nperseg=NPERSEG, f_hi_hz=F_MAX_HZ)
    f, pxy = ss.csd(u, y_noisy, fs=FS_HZ, nperseg=NPERSEG)
    _, pxx = ss.welch(u, fs=FS_HZ, nperseg=NPERSEG)
    _, pyy = ss.welch(y_noisy, fs=FS_HZ, nperseg=NPERSEG)
    k = np.searchsorted(f, frf.f_hz)
    h_err = float(np.max(np.abs(frf.h - (pxy / pxx)[k]) / np.abs(frf.h)))
    coh_err = float(np.max(np.abs(frf.coherence - (np.abs(pxy) ** 2 / (pxx * pyy))[k])))
    _, coh_plain = ss.coherence(u, y_noisy, fs=FS_HZ, nperseg=NPERSEG)
    coh_err = max(coh_err, float(np.max(np.abs(frf.coherence - coh_plain[k]))))
    print(
        f"same job: simulation vs control.forced_response max rel diff {sim_err:.2e}, vs lfilter of the "
        f"foh-discretized plant {plain_err:.2e}; H1 vs scipy csd/welch max rel diff {h_err:.2e} "
        f"(0–{F_MAX_HZ:g} Hz); coherence vs pxy/pxx/pyy and scipy.signal.coherence max diff {coh_err:.2e}"
    )
    assert sim_err < 1e-9 and plain_err < 1e-9 and h_err < 1e-9 and coh_err < 1e-9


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
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return (
        f"{cpu}, {os.cpu_count()} cores, load average {load} (1, 5, 15 min), Python "
        f"{platform.python_version()}, numpy {np.__version__}"
    )


def main() -> None:
    import control  # noqa: F401  - import costs are not part of the job
    import scipy.signal  # noqa: F401

    same_job_checks()
    inputs = kernel_inputs()
    jobs = {"plain": plain, "kernels": lambda: kernels(*inputs), "ours": ours}
    for fn in jobs.values():
        fn()  # warm-up (first-call costs)
    times: dict[str, list[float]] = {"control": [], **{name: [] for name in jobs}}
    for _ in range(ROUNDS):
        times["control"] += timed(baseline, 1)
        for name, fn in jobs.items():
            times[name] += timed(fn, REPEATS)
    med = {name: statistics.median(t) for name, t in times.items()}
    for name, t in times.items():
        print(f"{name + ':':9} {', '.join(f'{x:.4f}' for x in t)} s  (median {med[name]:.4f} s)")

    def per_round(name: str) -> list[float]:
        return [statistics.median(times[name][r * REPEATS : (r + 1) * REPEATS]) for r in range(ROUNDS)]

    ours_r, plain_r, kern_r = per_round("ours"), per_round("plain"), per_round("kernels")
    print(
        "per round (the host drifts): plain/ours "
        + ", ".join(f"{p / o:.2f}" for p, o in zip(plain_r, ours_r))
        + "; ours/kernels "
        + ", ".join(f"{o / k:.2f}" for o, k in zip(ours_r, kern_r))
        + "; control/ours "
        + ", ".join(f"{c / o:.0f}" for c, o in zip(times["control"], ours_r))
    )
    rss_mb, traced_mb = memory()
    print(
        f"memory, 2^24-sample job (ours, fresh process): peak RSS {rss_mb:.0f} MB, "
        f"peak traced allocations {traced_mb:.0f} MB (limit 1536 MB)"
    )
    print(f"machine: {machine()}")
    print(
        f"RESULT frf ours_s={med['ours']:.4f} plain_s={med['plain']:.4f} kernels_s={med['kernels']:.4f} "
        f"control_s={med['control']:.3f} ratio_plain={med['plain'] / med['ours']:.2f} "
        f"ratio_kernels={med['ours'] / med['kernels']:.2f}"
    )


if __name__ == "__main__":
    if "--memory-child" in sys.argv:
        memory_child()
    else:
        main()
