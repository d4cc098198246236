"""Exact sampled simulation of a linear system driven by a sampled command (private).

The hold
--------
The command samples ``u[k]`` at ``t_k = k/fs`` are joined by straight lines
(first-order hold, FOH). Before the first sample the command ramps from 0 at
``t = -1/fs``; the system is at rest until then. For this continuous command
the sampled outputs are exact up to rounding: each step is integrated with
the matrix exponential of an augmented matrix that carries the input ramp,
so nothing is approximated between samples. In particular no half-sample
delay appears (a zero-order hold would add ``exp(-jω/(2 fs))``, a fake
0.25 ms delay at 2 kHz). The FRF of the sampled data is the system's
``G(jω)`` times the hold's ``sinc²(f/fs)`` (real, no phase), −0.018 dB at
50 Hz for fs = 2 kHz.

Delays
------
A delay ``τ = (m + α)/fs`` (integer ``m``, ``0 <= α < 1``) is exact too. The
integer part shifts the command by ``m`` samples. The delayed command
``u(t - τ)`` is still piecewise linear, but its corners fall at the fraction
``α`` inside each step; the step is therefore integrated in two exact
pieces, ``[0, αT]`` and ``[αT, T]``, which makes the update depend on three
command samples instead of two::

    x[k+1] = Φ x[k] + g₋ w[k-1] + g₀ w[k] + g₊ w[k+1],   w[k] = u[k-m]
    y[k]   = C x[k] + D (α w[k-1] + (1-α) w[k])

Recurrence
----------
The recurrence is run by compiled filters, never a Python loop over
samples: in modal coordinates ``Φ = V Λ V⁻¹`` each real pole or complex pole
pair becomes one real first- or second-order section, and each output is
the sum of its sections, each computed by ``scipy.signal.lfilter`` (parallel
form) over the record in chunks, the filter states carried over from chunk
to chunk. Memory stays proportional to the record, not to the number of
states. Long vectors are never handed to BLAS (``einsum`` instead): a threaded BLAS call leaves worker
threads spinning for a while, which on a 2-core machine halves the speed of
everything that follows. When ``V`` is ill-conditioned (repeated or nearly repeated poles, e.g. a
double integrator or two equal leaky integrators), a complex Schur form ``Φ = Z T Zᴴ`` is used instead and the
triangular recurrence is solved state by state (back substitution), each
state again by ``lfilter``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ._arrays import record

__all__: list[str] = []

#: Samples per chunk of the compiled recurrence: ``lfilter``'s copy of a read-only input and its output stay
#: in cache (2^15-2^16 are fastest on the 2-core VM; whole 2^20-sample records are about 25 % slower).
_CHUNK = 1 << 16
#: Above this condition number of the eigenvector matrix, the Schur route is used. The parallel form
#: loses about cond² × 1e-16 near repeated poles (the accelerometer's two equal leaky integrators reach
#: cond ≈ 7e6, and 4e-5 error); below 1e5 the loss is negligible (the four-DOF model has 4e3).
_MAX_COND = 1e5
#: Largest order for which the sections of an output are merged into one filter (see ``_combine``).
_MAX_COMBINED_ORDER = 4


@dataclass(frozen=True, eq=False)
class SS:
    """A continuous single-input state-space system ``ẋ = A x + b u, y = C x + d u``.

    ``a`` (n, n), ``b`` (n,), ``c`` (p, n), ``d`` (p,); ``n`` may be 0.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    def __post_init__(self) -> None:
        a = np.array(self.a, dtype=float).reshape(np.shape(self.a) if np.size(self.a) else (0, 0))
        n = a.shape[0]
        if a.ndim != 2 or a.shape != (n, n):
            raise ParameterError(f"A must be square, got shape {a.shape}")
        b = np.array(self.b, dtype=float).reshape(n)
        c = np.array(self.c, dtype=float).reshape(-1, n) if n else np.zeros((np.size(self.d), 0))
        d = np.array(self.d, dtype=float).reshape(c.shape[0])
        for name, m in (("A", a), ("B", b), ("C", c), ("D", d)):
            if not np.all(np.isfinite(m)):
                raise ParameterError(f"the state-space matrix {name} has non-finite entries")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "d", d)

    @property
    def n_states(self) -> int:
        return int(self.a.shape[0])

    @property
    def n_outputs(self) -> int:
        return int(self.c.shape[0])

    def response(self, f_hz: np.ndarray) -> np.ndarray:
        """``C (sI-A)⁻¹ b + d`` at ``s = j2πf``, shape (p, n_f)."""
        s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, float))
        n = self.n_states
        if n == 0:
            return np.repeat(self.d[:, None].astype(complex), s.size, axis=1)
        m = s[:, None, None] * np.eye(n) - self.a[None]
        x = np.linalg.solve(m, np.broadcast_to(self.b[:, None], (s.size, n, 1)))[..., 0]
        return self.c @ x.T + self.d[:, None]


def rational_ss(num: np.ndarray, den: np.ndarray) -> SS:
    """A proper rational ``num(s)/den(s)`` (highest power first) in controllable canonical form."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    if den.size == 0:
        raise ParameterError("the denominator must not be the zero polynomial")
    if num.size > den.size:
        raise ParameterError(f"the transfer function is improper (numerator degree {num.size - 1} > "
                             f"denominator degree {den.size - 1}); it cannot be simulated")
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    num = np.r_[np.zeros(den.size - max(num.size, 1)), num] if num.size else np.zeros(den.size)
    d = num[0]
    rest = num[1:] - d * den[1:]                  # strictly proper remainder, length n
    a = np.zeros((n, n))
    if n:
        a[0, :] = -den[1:]
        a[1:, :-1] = np.eye(n - 1)
    b = np.zeros(n)
    if n:
        b[0] = 1.0
    return SS(a, b, rest.reshape(1, n), np.array([d]))


def series(first: SS, second: SS) -> SS:
    """``second ∘ first``: the single output of *first* drives *second* (p outputs)."""
    if first.n_outputs != 1:
        raise ParameterError("series(): the first system must have one output")
    n1, n2 = first.n_states, second.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = first.a
    a[n1:, :n1] = np.outer(second.b, first.c[0])
    a[n1:, n1:] = second.a
    b = np.r_[first.b, second.b * first.d[0]]
    c = np.hstack([np.outer(second.d, first.c[0]), second.c])
    d = second.d * first.d[0]
    return SS(a, b, c, d)


def with_derivative(sys: SS, order: int, *, what: str) -> SS:
    """The *order*-th time derivative (order >= 0) of each output.

    A derivative ``C A^k x`` exists exactly when the feedthrough it would need
    vanishes (``d = 0``, ``C A^j b = 0`` for ``j < order-1``).
    """
    if order < 0:
        raise ParameterError(f"{what} would need the integral of a plant output; record a velocity or "
                             "acceleration instead")
    c, d = sys.c, sys.d
    for _ in range(order):
        if np.any(np.abs(d) > 0):
            raise ParameterError(f"{what} needs the time derivative of the command (the channel has "
                                 "direct feedthrough); it cannot be simulated from a sampled command")
        c, d = c @ sys.a, c @ sys.b
    return SS(sys.a, sys.b, c, d)


# ------------------------------------------------------------ discretization
#: Padé [13/13] coefficients and the norm bound θ13 of Higham (2005), Table 2.3 / eq. (2.4).
_PADE13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
           129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
           40840800.0, 960960.0, 16380.0, 182.0, 1.0)
_THETA13 = 5.371920351148152


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a Padé [13/13] approximant.

    N. J. Higham, "The scaling and squaring method for the matrix exponential
    revisited", SIAM J. Matrix Anal. Appl. 26 (2005) 1179–1193, Algorithm 2.3
    (always degree 13, which costs a few extra products for small norms).
    Written with numpy's ``matmul``/``solve`` because ``scipy.linalg.expm``
    wakes OpenBLAS worker threads that then spin for about 50 ms, taking the
    second core from the recurrences that follow.
    """
    a = np.asarray(a, dtype=float)
    norm = float(np.max(np.sum(np.abs(a), axis=0))) if a.size else 0.0
    squarings = max(0, int(np.ceil(np.log2(norm / _THETA13)))) if norm > _THETA13 else 0
    a = a / 2.0**squarings
    c = _PADE13
    ident = np.eye(a.shape[0])
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a2 @ a4
    u = a @ (a6 @ (c[13] * a6 + c[11] * a4 + c[9] * a2) + c[7] * a6 + c[5] * a4 + c[3] * a2 + c[1] * ident)
    v = a6 @ (c[12] * a6 + c[10] * a4 + c[8] * a2) + c[6] * a6 + c[4] * a4 + c[2] * a2 + c[0] * ident
    r = np.linalg.solve(v - u, v + u)
    for _ in range(squarings):
        r = r @ r
    return r


def _ramp_integrals(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(e^{Ah}, Γ0, Γ1)`` with ``Γ0 = ∫₀ʰ e^{Aσ} b dσ`` and ``Γ1 = ∫₀ʰ e^{A(h-s)} b s ds``."""
    n = a.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a
    m[:n, n] = b
    m[n, n + 1] = 1.0
    e = expm(m * h)
    return e[:n, :n], e[:n, n], e[:n, n + 1]


def discretize(sys: SS, *, fs_hz: float, alpha: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``Φ`` and the input taps ``[g₊, g₀, g₋]`` (n, 3) of the exact FOH update (module docstring)."""
    t = 1.0 / fs_hz
    a, b = sys.a, sys.b
    n = sys.n_states
    if alpha == 0.0:
        phi, g0, g1 = _ramp_integrals(a, b, t)
        return phi, np.column_stack([g1 / t, g0 - g1 / t, np.zeros(n)])
    h1, h2 = alpha * t, (1.0 - alpha) * t
    e1, p1, q1 = _ramp_integrals(a, b, h1)
    e2, p2, q2 = _ramp_integrals(a, b, h2)
    p1, q1 = e2 @ p1, e2 @ q1 / h1          # first piece, carried to the end of the step
    q2 = q2 / h2
    g_minus = alpha * (p1 - q1)
    g_zero = (1.0 - alpha) * (p1 - q1) + (q1 + p2 - q2) + alpha * q2
    g_plus = (1.0 - alpha) * q2
    return e2 @ e1, np.column_stack([g_plus, g_zero, g_minus])


# ---------------------------------------------------------------- simulation
def simulate(sys: SS, u: np.ndarray, *, fs_hz: float, delay_s: float = 0.0,
             progress: Callable[[int, int], None] | None = None) -> list[np.ndarray]:
    """Sampled outputs of *sys* for the FOH command *u* (module docstring), one new array per output."""
    from scipy.signal import lfilter

    u = np.ascontiguousarray(u, dtype=float)
    n_samples = u.size
    steps = delay_s * fs_hz
    m = int(np.floor(steps + 1e-9))
    alpha = float(steps - m)
    if alpha < 1e-9:
        alpha = 0.0
    if m == 0:
        w = u
    else:
        w = np.zeros(n_samples)
        if m < n_samples:
            w[m:] = u[:n_samples - m]
    y = [record(n_samples) for _ in range(sys.n_outputs)]
    plan = _plan(sys.a.tobytes(), sys.b.tobytes(), sys.c.tobytes(), sys.c.shape, float(fs_hz), alpha) \
        if sys.n_states else None
    if plan is not None and plan[0] == "modal":
        _run_modal(lfilter, plan[1], w, y, progress)       # writes every sample
    else:
        for out in y:                                      # the other routes add into their outputs
            out[:] = 0.0
        if plan is not None:
            _run_schur(lfilter, plan[1], plan[2], sys.c, w, y, progress)
        elif progress is not None:
            progress(n_samples, n_samples)
    if np.any(sys.d):
        held = (1.0 - alpha) * w
        if alpha:
            held[1:] += alpha * w[:-1]
        for o in range(sys.n_outputs):
            if sys.d[o]:
                y[o] += sys.d[o] * held
    return y


def _sections(lam: np.ndarray, vec: np.ndarray, taps: np.ndarray, c: np.ndarray) -> list[list[tuple]]:
    """Per output, the real parallel sections ``(b, a)`` of the modal form."""
    h = np.linalg.solve(vec, taps.astype(complex))          # (n, 3) taps in modal coordinates
    cv = c @ vec                                            # (p, n)
    out: list[list[tuple]] = [[] for _ in range(c.shape[0])]
    for i, li in enumerate(lam):
        if li.imag < 0 and abs(li.imag) > 1e-13 * max(1.0, abs(li)):
            continue                                        # the conjugate partner carries it
        real = abs(li.imag) <= 1e-13 * max(1.0, abs(li))
        for o in range(c.shape[0]):
            g = cv[o, i] * h[i]
            if real:
                out[o].append((g.real, np.array([1.0, -li.real])))
            else:
                lc = np.conj(li)
                num = np.array([g[0], g[1] - lc * g[0], g[2] - lc * g[1], -lc * g[2]])
                out[o].append((2.0 * num.real, np.array([1.0, -2.0 * li.real, abs(li) ** 2])))
    return out


def _combine(secs: list[tuple]) -> list[tuple]:
    """The parallel sections of one output as a single filter, when that is safe; else unchanged.

    One recurrence of order n costs about as much as one of order 1 or 2
    (memory-bound), so combining saves time for low orders. The combined
    polynomials are used only when the order is at most
    ``_MAX_COMBINED_ORDER`` and their response on the unit circle equals the
    parallel form's to 1e-10 (relative to its peak); otherwise the parallel
    form is kept.
    """
    order = sum(len(aa) - 1 for _, aa in secs)
    if len(secs) < 2 or order > _MAX_COMBINED_ORDER:
        return secs
    den = np.ones(1)
    for _, aa in secs:
        den = np.convolve(den, aa)
    num = np.zeros(max(len(bb) + order - len(aa) + 1 for bb, aa in secs))
    for i, (bb, _) in enumerate(secs):
        rest = np.ones(1)
        for j, (_, aj) in enumerate(secs):
            if j != i:
                rest = np.convolve(rest, aj)
        term = np.convolve(bb, rest)
        num[:term.size] += term
    q = np.exp(-1j * np.linspace(0.0, np.pi, 257))
    q = np.concatenate([q, np.exp(-1j * np.angle(np.concatenate([np.roots(aa[::-1]) for _, aa in secs])))])
    par = sum(np.polyval(bb[::-1], q) / np.polyval(aa[::-1], q) for bb, aa in secs)
    comb = np.polyval(num[::-1], q) / np.polyval(den[::-1], q)
    if np.max(np.abs(comb - par)) <= 1e-10 * np.max(np.abs(par)):
        return [(num, den)]
    return secs


@functools.lru_cache(maxsize=32)
def _plan(a: bytes, b: bytes, c: bytes, c_shape: tuple[int, int], fs_hz: float, alpha: float) -> tuple:
    """How to run a system's recurrence: ``("modal", sections)`` or ``("schur", Φ, taps)``.

    Kept for the last few systems (keyed by their matrices, the sample rate
    and the fractional delay): discretizing, the eigendecomposition and the
    checked merging of sections cost about a millisecond, as much as
    filtering 2^17 samples, and the same rig runs test after test.
    """
    n = c_shape[1]
    sys = SS(np.frombuffer(a).reshape(n, n), np.frombuffer(b), np.frombuffer(c).reshape(c_shape),
             np.zeros(c_shape[0]))
    phi, taps = discretize(sys, fs_hz=fs_hz, alpha=alpha)
    lam, vec = np.linalg.eig(phi)
    if np.linalg.cond(vec) <= _MAX_COND:
        sections = tuple(tuple(_combine(secs)) for secs in _sections(lam, vec, taps, sys.c))
        for secs in sections:
            for bb, aa in secs:
                bb.setflags(write=False)
                aa.setflags(write=False)
        return ("modal", sections)
    phi.setflags(write=False)
    taps.setflags(write=False)
    return ("schur", phi, taps)


def _run_modal(lfilter, sections, w, y, progress) -> None:
    """Write the modal recurrences' outputs into the (uninitialised) arrays *y*, chunk by chunk.

    Each section runs over chunks of ``_CHUNK`` samples with its filter
    state carried from chunk to chunk (the same recurrence, the same values
    as one call over the whole record); the first section of an output
    writes the chunk, the others add to it. Chunks keep ``lfilter``'s own
    copy of a read-only input, and its output, small and in cache; the
    record arrays are reused between tests (``_arrays.record``).
    """
    n = w.size
    states = [[np.zeros(max(len(bb), len(aa)) - 1) for bb, aa in secs] for secs in sections]
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        chunk = w[start:stop]
        for o, secs in enumerate(sections):
            acc = y[o][start:stop]
            for s, (bb, aa) in enumerate(secs):
                part, states[o][s] = lfilter(bb, aa, chunk, zi=states[o][s])
                if s == 0:
                    acc[:] = part
                else:
                    acc += part
        if progress is not None:
            progress(stop, n)


def _run_schur(lfilter, phi, taps, c, w, y, progress) -> None:
    from scipy.linalg import schur

    tri, z = schur(phi, output="complex")
    h = z.conj().T @ taps.astype(complex)                   # (n, 3)
    cz = c @ z                                              # (p, n)
    n_states = tri.shape[0]
    zi_in = [np.zeros(2, complex) for _ in range(n_states)]
    zi_cp = [np.zeros(1, complex) for _ in range(n_states)]
    n = w.size
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        chunk = w[start:stop].astype(complex)
        s = np.zeros((n_states, stop - start), complex)
        for i in range(n_states - 1, -1, -1):
            den = np.array([1.0, -tri[i, i]])
            part, zi_in[i] = lfilter(h[i], den, chunk, zi=zi_in[i])
            if i < n_states - 1:
                coupling = np.einsum("j,jk->k", tri[i, i + 1:], s[i + 1:])
                cp, zi_cp[i] = lfilter(np.array([0.0, 1.0]), den, coupling, zi=zi_cp[i])
                part = part + cp
            s[i] = part
        block = np.einsum("oj,jk->ok", cz, s).real
        for o in range(len(y)):
            y[o][start:stop] += block[o]
        if progress is not None:
            progress(stop, n)
