"""The fast numerics behind the simulated test: Box–Muller noise, the batched band-limited inverse FFT,
reused scratch arrays, the finite-value test, segment means, and scheduling-independent sensor noise."""

import math

import numpy as np
import pytest
from scipy import stats

import drivefreq as df
from drivefreq import ParameterError
from drivefreq.measure import Rig, Tachometer, random_noise, welch_frf
from drivefreq.measure import _arrays, _gauss, _lti, _spectra, _threads, rig, signals

FS = 2000.0
BASE = df.get_axis("base").model


# ------------------------------------------------------------ Box–Muller
def _normal(n, seed=3):
    out = np.empty(n, np.float32)
    _gauss.fill_standard_normal(np.random.default_rng(seed), out)
    return out.astype(float)


def test_box_muller_samples_are_standard_normal():
    z = _normal(1 << 18)
    n = z.size
    assert abs(z.mean()) < 5 / math.sqrt(n)
    assert abs(z.var() - 1.0) < 5 * math.sqrt(2 / n)
    assert np.mean(z**4) / np.mean(z**2) ** 2 == pytest.approx(3.0, abs=5 * math.sqrt(24 / n))
    assert stats.kstest(z, "norm").pvalue > 1e-3          # a wrong law (e.g. variance 2) gives p ~ 0
    assert np.max(np.abs(z)) <= math.sqrt(48 * math.log(2)) + 1e-6   # the documented tail cut


def test_box_muller_halves_are_independent_and_white():
    z = _normal(1 << 18, seed=8)
    h = z.size // 2
    a, b = z[:h], z[h:]                      # the cosine and sine halves of the same pairs
    tol = 5 / math.sqrt(h)
    assert abs(np.corrcoef(a, b)[0, 1]) < tol
    assert abs(np.corrcoef(a**2, b**2)[0, 1]) < tol
    assert abs(np.corrcoef(z[:-1], z[1:])[0, 1]) < 5 / math.sqrt(z.size)   # no lag-1 correlation


@pytest.mark.parametrize("n", [1, 2, 7, 1001])
def test_box_muller_fills_any_length_and_is_seeded(n):
    a, b, c = _normal(n, seed=1), _normal(n, seed=1), _normal(n, seed=2)
    assert np.all(np.isfinite(a)) and np.array_equal(a, b)
    assert n == 1 or not np.array_equal(a, c)


# ------------------------------------------ batched band-limited inverse FFT
@pytest.mark.parametrize("n, k_lo, k_hi, d", [
    (1 << 20, 1, 104857, 4),        # the benchmark's band: 0–200 Hz at 2 kHz
    (1 << 16, 1, 2047, 16),
    (120000, 3, 3000, 16),          # not a power of two
    (4096, 10, 300, 4),
    (1000, 1, 499, 1),              # up to Nyquist: one long transform
    (96, 1, 5, 8),
    (10007, 1, 40, 1),              # a prime length
    (4000, 1, 200, 8),              # fewer than 4096 rows per phase: one interleaving pass
])
def test_band_signal_equals_numpys_irfft_scaled(n, k_lo, k_hi, d):
    rng = np.random.default_rng(n)
    count = k_hi - k_lo + 1
    re, im = rng.standard_normal((2, count)).astype(np.float32)
    spec = np.zeros(n // 2 + 1, complex)
    spec[k_lo:k_hi + 1] = re + 1j * im
    ref = np.fft.irfft(spec, n)
    ref *= 0.7 / np.sqrt(np.mean(ref**2))
    x = signals._band_signal(re, im, k_lo, n, 0.7)
    assert x.dtype == np.float64 and x.base is None
    assert np.max(np.abs(x - ref)) <= 1e-6 * np.max(np.abs(ref))     # float32 arithmetic
    assert np.sqrt(np.mean(x**2)) == pytest.approx(0.7, rel=1e-13)    # the scaling is exact
    # the factor the decimation uses (checked, so each case exercises the path it names)
    assert next((f for f in (16, 8, 4, 2) if n % f == 0 and k_hi < n // (2 * f)), 1) == d


def test_random_noise_rms_is_exact_and_band_is_clean_on_the_decimated_path():
    exc = random_noise(fs_hz=FS, n_samples=1 << 16, f_hi_hz=200.0, amplitude_a=2.5, rng=4)
    assert exc.rms == pytest.approx(2.5, rel=1e-12)
    spec = np.abs(np.fft.rfft(exc.values)) ** 2
    f = np.fft.rfftfreq(exc.values.size, 1 / FS)
    assert spec[f > 200.0 + 1e-9].sum() <= 1e-12 * spec.sum()


# ---------------------------------------------------------------- scratch
def test_scratch_arrays_are_reused_by_shape_and_capped(monkeypatch):
    monkeypatch.setattr(_arrays, "_scratch_free", [])
    with _arrays.scratch((100,), np.float32) as a:
        pass
    with _arrays.scratch((100,), np.float32) as b, _arrays.scratch((100,), np.float32) as c:
        assert b is a and c is not a          # a free one is reused; one in use is not handed out twice
    with _arrays.scratch((100,), np.float64) as d:
        assert d is not a and d.dtype == np.float64
    monkeypatch.setattr(_arrays, "_SCRATCH_BYTES", 1000)
    with _arrays.scratch((200,), np.float32):            # 800 bytes
        pass
    assert sum(x.nbytes for x in _arrays._scratch_free) <= 1000


def test_scratch_is_returned_after_an_error(monkeypatch):
    monkeypatch.setattr(_arrays, "_scratch_free", [])
    with pytest.raises(RuntimeError):
        with _arrays.scratch((5,), float) as a:
            raise RuntimeError("boom")
    with _arrays.scratch((5,), float) as b:
        assert b is a


# ----------------------------------------------------------------- records
N_REC = 1 << 17                                  # 1 MB: the smallest record that is kept


def test_a_record_is_reused_only_when_nothing_else_refers_to_it(monkeypatch):
    monkeypatch.setattr(_arrays, "_records", [])
    a = _arrays.record(N_REC)
    assert a.flags.writeable and a.base is None and a.dtype == np.float64 and a.shape == (N_REC,)
    assert _arrays.record(N_REC) is not a        # a is held here
    ident = id(a)
    view = a[10:20]
    a.setflags(write=False)                       # as a finished record is
    del a
    b = _arrays.record(N_REC)
    assert id(b) != ident                         # a view of it lives
    del view
    c = _arrays.record(N_REC)
    assert id(c) == ident and c.flags.writeable   # now it comes back, writeable again
    d = _arrays.record(N_REC + 1)                 # another size: a new array
    assert d is not b and d is not c
    # small arrays are never kept
    assert _arrays.record(1000) is not _arrays.record(1000)


def test_a_reused_record_does_not_inherit_the_finiteness_proof_of_its_old_contents(monkeypatch):
    monkeypatch.setattr(_arrays, "_records", [])
    a = _arrays.record(N_REC)
    a[:] = 1.0
    _arrays.owned(a, finite=True)                 # proved, and never adopted
    ident = id(a)
    del a
    b = _arrays.record(N_REC)
    assert id(b) == ident
    b[:] = 0.0
    b[5] = np.nan
    _arrays.owned(b)                              # no proof for the new contents
    with pytest.raises(ParameterError, match=r"x\[5\]=nan must be finite"):
        _arrays.adopt("x", b)


def test_kept_records_are_capped(monkeypatch):
    monkeypatch.setattr(_arrays, "_records", [])
    monkeypatch.setattr(_arrays, "_RECORD_BYTES", 8 * 8 * N_REC)       # room for 8 records of 1 MB
    held = [_arrays.record(N_REC) for _ in range(10)]
    assert len(_arrays._records) == 8 and all(any(r is h for h in held) for r in _arrays._records)
    assert _arrays.record(2 * N_REC) is not None and len(_arrays._records) == 8   # no room: not kept
    del held[:2]                                  # two kept ones become free ...
    _arrays.record(2 * N_REC)                     # ... and give way to a record of another size
    assert sum(r.nbytes for r in _arrays._records) <= _arrays._RECORD_BYTES
    assert any(r.size == 2 * N_REC for r in _arrays._records) and len(_arrays._records) == 7
    assert _arrays.record(3 * N_REC) is not None and len(_arrays._records) == 7   # over a quarter: never kept
    monkeypatch.setattr(_arrays, "_FREE_REFS", None)        # no reference counts to trust: never kept
    _arrays._records.clear()
    assert _arrays.record(N_REC) is not None and _arrays._records == []


# ----------------------------------------------------------- finite test
def test_surely_finite_and_its_fallback():
    assert _arrays.surely_finite(np.arange(10.0))
    assert not _arrays.surely_finite(np.array([1.0, np.nan]))
    assert not _arrays.surely_finite(np.array([1.0, -np.inf]))
    huge = np.array([1e308, 1e308])
    assert not _arrays.surely_finite(huge)               # the sum overflows: proves nothing ...
    assert np.array_equal(_arrays.adopt("x", huge), huge)   # ... and the value-by-value test accepts it
    with pytest.raises(ParameterError, match=r"x\[1\]=inf"):
        _arrays.adopt("x", [1.0, np.inf])
    assert np.isnan(_arrays.adopt("x", [1.0, np.nan], allow_nan=True)[1])
    with pytest.raises(df.DataError, match="first at sample 2"):
        welch_frf(np.r_[1.0, 2.0, np.nan, np.zeros(61)], np.zeros(64), fs_hz=FS, nperseg=16)


# --------------------------------------------------------- segment means
@pytest.mark.parametrize("nper, step", [(64, 32), (64, 16), (64, 64), (64, 24), (60, 7)])
def test_segment_means_equal_direct_means(monkeypatch, nper, step):
    monkeypatch.setattr(_spectra, "_BLOCK_SAMPLES", 4 * nper)       # several blocks, on both threads
    rng = np.random.default_rng(1)
    u, y = rng.standard_normal(1000) + 3.0, rng.standard_normal(1000) - 1.0
    k = (u.size - nper) // step + 1
    w = np.hanning(nper)
    *_, means = _spectra.averaged_spectra(u, y, w, step=step, n_segments=k, detrend="mean")
    for x, mu in zip((u, y), means):
        direct = np.lib.stride_tricks.sliding_window_view(x, nper)[::step][:k].mean(axis=1)
        assert np.allclose(mu, direct, rtol=0, atol=1e-13)
    assert _spectra.averaged_spectra(u, y, w, step=step, n_segments=k, detrend="none")[3] is None


# ----------------------------------------- simulation paths and sensor noise
def test_chunked_recurrences_give_the_whole_records_values(monkeypatch):
    exc = random_noise(fs_hz=FS, n_samples=50000, f_hi_hz=300.0, amplitude_a=1.0, rng=2)
    a, b, c, d = BASE.matrices
    sys = _lti.SS(a, b[:, 0], c, d[:, 0])
    monkeypatch.setattr(_lti, "_CHUNK", 1 << 30)
    whole = _lti.simulate(sys, exc.values, fs_hz=FS)
    monkeypatch.setattr(_lti, "_CHUNK", 4096)
    calls = []
    chunked = _lti.simulate(sys, exc.values, fs_hz=FS, progress=lambda i, n: calls.append(i))
    assert calls == [min(50000, k * 4096) for k in range(1, math.ceil(50000 / 4096) + 1)]
    # the filter states are carried exactly: the same recurrence, the same values
    for y1, y2 in zip(whole, chunked):
        assert np.array_equal(y1, y2)
    # and both are scipy's recurrence of the same system over the whole record
    (bb, aa), = _lti._plan(sys.a.tobytes(), sys.b.tobytes(), sys.c.tobytes(), sys.c.shape, FS, 0.0)[1][0]
    from scipy.signal import lfilter
    assert np.array_equal(whole[0], lfilter(bb, aa, exc.values))


@pytest.mark.parametrize("route", ["modal", "schur", "static"])
def test_simulate_writes_every_sample_of_its_uninitialised_outputs(monkeypatch, route):
    # outputs come from _arrays.record, uninitialised (old values when reused): poison them
    monkeypatch.setattr(_lti, "record", lambda n: np.full(n, np.nan))
    monkeypatch.setattr(_lti, "_CHUNK", 1000)
    T = 1 / FS
    t = np.arange(5000) / FS
    u = np.ones(5000)
    if route == "schur":      # a double integrator (repeated poles): the triangular route adds into its outputs
        sys = _lti.SS(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([0.0, 1.0]), np.eye(2), np.zeros(2))
        assert _lti._plan(sys.a.tobytes(), sys.b.tobytes(), sys.c.tobytes(), sys.c.shape, FS, 0.0)[0] == "schur"
        pos, vel = _lti.simulate(sys, u, fs_hz=FS)
        # the command ramps from 0 at t = -1/fs to 1 at t = 0 (first-order hold), then stays at 1
        assert np.allclose(vel, t + T / 2, rtol=1e-10, atol=0)
        assert np.allclose(pos, t**2 / 2 + T * t / 2 + T**2 / 6, rtol=1e-10, atol=0)
    elif route == "modal":    # a leaky integrator 1/(s + 10): the parallel form
        sys = _lti.SS(np.array([[-10.0]]), np.array([1.0]), np.array([[1.0], [0.0]]), np.zeros(2))
        y, zero = _lti.simulate(sys, u, fs_hz=FS)
        tail = y[int(FS):]                    # after 1 s: the step response, ramp start aside
        assert np.allclose(tail, (1 - np.exp(-10 * (t[int(FS):] + T / 2))) / 10, rtol=1e-5, atol=0)
        assert np.all(np.isfinite(y)) and np.array_equal(zero, np.zeros(5000))
    else:                     # no states: only the direct term
        (y,) = _lti.simulate(_lti.SS(np.zeros((0, 0)), np.zeros(0), np.zeros((1, 0)), np.array([2.0])), u,
                             fs_hz=FS)
        assert np.array_equal(y, 2 * u)


class _Deferred:
    """An executor whose tasks run only when their result is asked for (after this thread's own work)."""

    def submit(self, fn, *args):
        class Future:
            def cancel(self):
                return False                            # "already running": the caller waits for it
            def result(self):
                return fn(*args)
        return Future()


def test_sensor_noise_does_not_depend_on_which_thread_draws_it(monkeypatch):
    exc = random_noise(fs_hz=FS, n_samples=3 * rig._NOISE_PIECE + 123, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    r = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.1),))
    threaded = r.run(exc, rng=9).channel("tach")
    monkeypatch.setattr(_threads, "pool", lambda: _Deferred())   # every task done by the calling thread
    serial = r.run(exc, rng=9).channel("tach")
    assert np.array_equal(threaded, serial)
    assert not np.array_equal(threaded, r.run(exc, rng=10).channel("tach"))


def test_sensor_noise_is_white_with_its_standard_deviation_across_pieces():
    n = 4 * rig._NOISE_PIECE
    exc = random_noise(fs_hz=FS, n_samples=n, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    clean = Rig(plant=BASE, sensors=(Tachometer(),)).run(exc, rng=1).channel("tach")
    noisy = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=1).channel("tach")
    e = noisy - clean
    assert e.std() == pytest.approx(0.05, rel=5 * math.sqrt(0.5 / n))
    pieces = e.reshape(4, -1)
    for i in range(3):                                   # independent streams, not one stream repeated
        assert abs(np.corrcoef(pieces[i], pieces[i + 1])[0, 1]) < 5 / math.sqrt(pieces.shape[1])
    psd = np.abs(np.fft.rfft(e.reshape(-1, 1024), axis=1)) ** 2
    low, high = psd[:, 1:256].mean(), psd[:, 256:512].mean()
    assert low / high == pytest.approx(1.0, abs=0.05)    # flat: white


def _tach_rms_in_child(queue):
    exc = random_noise(fs_hz=FS, n_samples=1 << 16, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    rec = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=1)
    frf = welch_frf(rec.channel("i_cmd"), rec.channel("tach"), fs_hz=FS, nperseg=4096)
    queue.put((float(np.sqrt(np.mean(rec.channel("tach") ** 2))), complex(frf.h[10])))


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="needs fork")
def test_the_worker_threads_work_in_a_forked_child():
    import multiprocessing

    _tach_rms_in_child(multiprocessing.Queue())          # the parent has the pool now
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_tach_rms_in_child, args=(queue,))
    child.start()
    child.join(timeout=60)
    if child.is_alive():
        child.kill()
    assert child.exitcode == 0, "the child hung or failed (a pool copied from the parent never runs tasks)"
    expected = queue.get(timeout=5)
    here = multiprocessing.Queue()
    _tach_rms_in_child(here)
    assert expected == here.get(timeout=5)


@pytest.mark.parametrize("detrend", ["none", "mean", "linear"])
@pytest.mark.parametrize("where", [0, 37, 74])           # in the first segment, in the middle, in the unused tail
def test_welch_finds_a_bad_sample_wherever_it_is(detrend, where):
    rng = np.random.default_rng(0)
    u, y = rng.standard_normal(76), rng.standard_normal(76)     # nperseg 16, step 8: samples 72..75 unused
    y[where] = np.inf
    with pytest.raises(df.DataError, match=f"y has 1 missing or non-finite samples \\(first at sample {where}\\)"):
        welch_frf(u, y, fs_hz=FS, nperseg=16, detrend=detrend)


def test_welch_falls_back_to_the_value_by_value_test(monkeypatch):
    rng = np.random.default_rng(0)
    u, y = rng.standard_normal(4096), rng.standard_normal(4096)
    ref = welch_frf(u, y, fs_hz=FS, nperseg=256)
    from drivefreq.measure import estimate
    monkeypatch.setattr(estimate, "surely_finite", lambda x: False)   # as if every sum had overflowed
    frf = welch_frf(u, y, fs_hz=FS, nperseg=256)
    assert np.array_equal(frf.h, ref.h)
    y[100] = np.nan
    with pytest.raises(df.DataError, match="first at sample 100"):
        welch_frf(u, y, fs_hz=FS, nperseg=256)


def test_a_finiteness_proof_is_used_once_and_only_for_its_array():
    # a (deliberately false) proof is trusted by the first adopt of that very array, and only by it
    y = _arrays.owned(np.array([1.0, np.inf]), finite=True)
    assert _arrays.adopt("y", y) is y
    with pytest.raises(ParameterError, match=r"y\[1\]=inf must be finite"):
        _arrays.adopt("y", y)                          # the proof was used up
    z = _arrays.owned(np.array([1.0, np.inf]), finite=True)
    with pytest.raises(ParameterError, match="must be finite"):
        _arrays.adopt("z", z.copy())                   # a copy is another array: no proof
    del z
    w = _arrays.owned(np.array([np.nan, 1.0]))         # may reuse z's id; the weak reference tells
    assert not _arrays._proved_finite(w)
    assert not _arrays._proofs or all(r() is not None for r in _arrays._proofs.values())


# ------------------------------------------------------------ shared tasks
def test_shared_tasks_return_results_in_task_order_from_both_threads():
    import threading
    import time

    names = [None] * 40

    def task(i):
        names[i] = threading.current_thread().name
        time.sleep(0.001)                               # long enough for the worker to take some
        return i * i

    assert _threads.share(40, task) == [i * i for i in range(40)]
    assert len(set(names)) == 2                         # this thread and one worker both worked
    assert _threads.share(0, task) == [] and _threads.share(1, task) == [0]


def test_a_failing_shared_task_stops_the_rest_and_is_raised():
    done = []

    def task(i):
        if i == 3:
            raise ValueError("task 3")
        done.append(i)
        return i

    with pytest.raises(ValueError, match="task 3"):
        _threads.share(1000, task)
    assert len(done) < 999                              # the tasks after the failure were dropped


def test_a_failure_while_the_worker_draws_noise_is_raised_and_the_draw_abandoned(monkeypatch):
    exc = random_noise(fs_hz=FS, n_samples=1 << 18, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    r = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.1),))

    def broken(*args, **kwargs):
        raise RuntimeError("simulation failed")

    monkeypatch.setattr(Rig, "_simulate_linear", broken)
    with pytest.raises(RuntimeError, match="simulation failed"):
        r.run(exc, rng=1)


def test_recurrence_plans_are_reused_only_for_the_same_system():
    _lti._plan.cache_clear()
    u = random_noise(fs_hz=FS, n_samples=4096, f_hi_hz=300.0, amplitude_a=1.0, rng=1).values
    a, b, c, d = BASE.matrices
    first = _lti.SS(a, b[:, 0], c[:1], d[:1, 0])
    second = _lti.SS(a, b[:, 0], 2.0 * c[:1], d[:1, 0])        # same dynamics, another output
    y1 = _lti.simulate(first, u, fs_hz=FS)[0]
    assert np.array_equal(_lti.simulate(first, u, fs_hz=FS)[0], y1)
    assert _lti._plan.cache_info().hits == 1
    y2 = _lti.simulate(second, u, fs_hz=FS)[0]
    assert np.allclose(y2, 2.0 * y1, rtol=1e-12, atol=0)
    y3 = _lti.simulate(first, u, fs_hz=FS, delay_s=0.3 / FS)[0]  # a fractional delay: another plan
    assert not np.allclose(y3, y1)
    assert _lti._plan.cache_info().misses == 3


def test_shares_inside_shares_do_not_deadlock_on_a_busy_pool():
    def inner(i):
        return sum(_threads.share(3, lambda j: i * 10 + j))

    assert _threads.share(8, inner) == [sum(i * 10 + j for j in range(3)) for i in range(8)]


@pytest.mark.parametrize("n", [3, 1 << 17, (1 << 18) + 1])
def test_box_muller_is_the_same_whichever_thread_transforms(monkeypatch, n):
    threaded = _normal(n, seed=5)
    monkeypatch.setattr(_threads, "pool", lambda: _Deferred())
    assert np.array_equal(_normal(n, seed=5), threaded)


def test_noisy_readings_carry_a_finiteness_proof_only_when_final(monkeypatch):
    from drivefreq.measure import CurrentSensor

    checked = []
    real = _arrays.surely_finite
    monkeypatch.setattr(_arrays, "surely_finite", lambda a: checked.append(a.size) or real(a))
    exc = random_noise(fs_hz=FS, n_samples=1 << 19, f_hi_hz=200.0, amplitude_a=1.0, rng=0)
    rec = Rig(plant=BASE, sensors=(Tachometer(noise_rad_s=0.05),)).run(exc, rng=1)
    assert (1 << 19) not in checked                      # the recording did not re-read the channel
    assert np.all(np.isfinite(rec.channel("tach")))
    checked.clear()
    Rig(plant=BASE, sensors=(CurrentSensor(noise_a=0.01, quantization_a=0.001),)).run(exc, rng=1)
    assert (1 << 19) in checked                          # quantized after the noise: tested as a whole
