"""Linear systems: the package's one core for linear responses and exact sampled-data simulation.

python-control imports matplotlib when it is imported, so drivefreq keeps its
own small numerical core and converts to python-control objects only when a
caller asks for one (``to_control()``).

- :class:`Rational` — a SISO transfer function ``num(s)/den(s)``.
- :func:`ss_response` — frequency response of a state-space model (the one
  implementation; models, the rig and the fit use it).
- :func:`output_row` — which native output serves a requested quantity
  (``motor-angle`` from ``motor-velocity``) and with which derivative.
- :class:`SingleInputSS`, :func:`rational_ss`, :func:`series`,
  :func:`with_derivative` — single-input state-space systems for the
  simulated test rig; :func:`simulate_foh` samples their outputs exactly for
  a first-order-hold command, :func:`hold_factor` is that hold's factor on
  an FRF; :func:`simulate_recurrence` runs the sampled recurrence itself
  (also for a discrete system built from these pieces, as the rig's
  closed velocity loop is) and :func:`split_delay` splits a delay into
  whole samples and a fraction as they do.
- :class:`Mode` and :func:`modes_from_poles` — natural frequency, damping
  ratio or time constant of poles.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from . import quantities
from .errors import ParameterError

__all__ = [
    "Rational",
    "Mode",
    "ss_response",
    "ss_to_rational",
    "modes_from_poles",
    "pole_of",
    "poly_from_roots",
    "output_row",
    "available_outputs",
    "SingleInputSS",
    "rational_ss",
    "series",
    "with_derivative",
    "discretize_foh",
    "simulate_foh",
    "simulate_recurrence",
    "split_delay",
    "hold_factor",
]


def _trim(p: np.ndarray) -> np.ndarray:
    """Drop leading exact-zero coefficients; keep at least one."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return np.zeros(1)
    return p[nz[0] :].copy()


def poly_from_roots(roots: Any, gain: float = 1.0) -> np.ndarray:
    """Real polynomial ``gain * prod(s - r)`` (complex roots must come in conjugate pairs)."""
    c = np.poly(np.asarray(roots, dtype=complex)) if np.size(roots) else np.ones(1)
    return gain * np.real(c)


@dataclass(frozen=True, eq=False)
class Rational:
    """A SISO transfer function ``num(s) / den(s)``.

    Coefficients are real, highest power of ``s`` first (numpy ``polyval``
    order). The object is immutable.

    Examples
    --------
    >>> g = Rational([1.0], [1.0, 2.0])      # 1/(s+2)
    >>> g.dc_gain
    0.5
    >>> g.poles
    array([-2.+0.j])
    """

    num: np.ndarray
    den: np.ndarray

    def __post_init__(self) -> None:
        num = _trim(v.frozen_array("num", np.atleast_1d(np.asarray(self.num, dtype=float))))
        den = _trim(v.frozen_array("den", np.atleast_1d(np.asarray(self.den, dtype=float))))
        if not np.any(den):
            raise ParameterError("den must not be the zero polynomial")
        # normalize so that den is monic; keeps products well scaled
        lead = den[0]
        num, den = num / lead, den / lead
        num.setflags(write=False)
        den.setflags(write=False)
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)

    @classmethod
    def unchecked(cls, num: np.ndarray, den: np.ndarray) -> Rational:
        """Construct from float coefficients that are known finite, with a nonzero leading ``den``.

        For the inner loops of the fit (models whose validated parameters
        give the polynomials): the same object as ``Rational(num, den)`` for
        such input, without the validation.
        """
        obj = object.__new__(cls)
        lead = den[0]
        num = num / lead
        den = den / lead
        num.setflags(write=False)
        den.setflags(write=False)
        object.__setattr__(obj, "num", num)
        object.__setattr__(obj, "den", den)
        return obj

    def __call__(self, s: Any) -> np.ndarray:
        """Evaluate at complex ``s`` (array or scalar)."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def response(self, f_hz: Any) -> np.ndarray:
        """Complex response at ``s = j 2π f_hz``."""
        return self(2j * np.pi * np.asarray(f_hz, dtype=float))

    def __mul__(self, other: Rational) -> Rational:
        if not isinstance(other, Rational):
            return NotImplemented
        return Rational(np.polymul(self.num, other.num), np.polymul(self.den, other.den))

    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.den).astype(complex) if self.den.size > 1 else np.zeros(0, complex)

    @property
    def zeros(self) -> np.ndarray:
        return np.roots(self.num).astype(complex) if self.num.size > 1 and np.any(self.num) else np.zeros(0, complex)

    @property
    def dc_gain(self) -> float:
        """Value at ``s = 0``; ``inf`` (signed) for a pole at the origin."""
        d0, n0 = self.den[-1], self.num[-1]
        if d0 == 0:
            if n0 == 0:
                # cancel common factors of s
                num, den = self.num, self.den
                while num.size > 1 and den.size > 1 and num[-1] == 0 and den[-1] == 0:
                    num, den = num[:-1], den[:-1]
                return Rational(num, den).dc_gain
            return float(np.copysign(np.inf, n0 / self.den[np.flatnonzero(self.den)[-1]]))
        return float(n0 / d0)

    def to_control(self, *, input: str | None = None, output: str | None = None) -> Any:
        """A :class:`control.TransferFunction` (imports python-control)."""
        import control

        kw: dict[str, Any] = {}
        if input is not None:
            kw["inputs"] = [input]
        if output is not None:
            kw["outputs"] = [output]
        return control.tf(self.num.tolist(), self.den.tolist(), **kw)

    def minreal(self, *, tol: float = 1e-7) -> Rational:
        """Cancel pole/zero pairs closer than ``tol`` relative to their magnitude."""
        zeros = list(self.zeros)
        poles = list(self.poles)
        kept_z = []
        for z in zeros:
            dist = [abs(z - p) for p in poles]
            if dist and min(dist) <= tol * max(abs(z), 1.0):
                poles.pop(int(np.argmin(dist)))
            else:
                kept_z.append(z)
        if len(kept_z) == len(zeros):
            return self
        gain = self.num[0]  # den is monic
        return Rational(poly_from_roots(kept_z, gain), poly_from_roots(poles))

    @classmethod
    def from_control(cls, sys: Any) -> Rational:
        """From a SISO python-control ``TransferFunction`` (or ``StateSpace``)."""
        import control

        tf = control.tf(sys)
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise ParameterError(f"expected a SISO system, got {tf.noutputs} outputs × {tf.ninputs} inputs")
        if not tf.isctime():
            raise ParameterError("expected a continuous-time system (dt=0)")
        return cls(np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float))


def ss_to_rational(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> Rational:
    """SISO transfer function of ``(A, b, c, d)`` with b a column and c a row.

    Uses ``c (sI-A)^-1 b = [det(sI - A + b c) - det(sI - A)] / det(sI - A)``,
    which needs no python-control or scipy. Common roots are not cancelled;
    call :meth:`Rational.minreal` for that.
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float).reshape(-1, 1)
    c = np.asarray(c, float).reshape(1, -1)
    d0 = float(np.asarray(d, float).reshape(()))
    n = a.shape[0]
    if n == 0:
        return Rational(np.array([d0]), np.ones(1))
    den = np.real(np.poly(a))
    num = np.real(np.poly(a - b @ c)) - den
    num[0] = 0.0  # both polynomials are monic
    # The leading numerator coefficients are the Markov parameters c A^k b
    # (combined with den); zero those that vanish, so roundoff does not create
    # spurious zeros at 1e16 rad/s.
    ak_b = b.copy()
    for k in range(n - 1):
        markov = (c @ ak_b).item()
        scale = np.linalg.norm(c) * np.linalg.norm(ak_b) + 1e-300
        if abs(markov) > 1e-11 * scale:
            break
        num[k + 1] = 0.0
        ak_b = a @ ak_b
    return Rational(num + d0 * den, den)


def ss_response(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, s: Any) -> np.ndarray:
    """Frequency response ``C (sI - A)^-1 B + D`` at each complex ``s``.

    Returns an array of shape ``(n_outputs, n_inputs, len(s))``.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    n = a.shape[0]
    if n == 0:
        return np.repeat(np.asarray(d, dtype=complex)[:, :, None], s.size, axis=2)
    m = s[:, None, None] * np.eye(n)[None, :, :] - a[None, :, :]
    x = np.linalg.solve(m, np.broadcast_to(b, (s.size,) + b.shape))
    out = np.einsum("ij,fjk->ikf", c, x)
    return out + d[:, :, None]


def available_outputs(outputs: Sequence[str]) -> tuple[str, ...]:
    """Native *outputs* plus the angle/velocity/acceleration relatives :func:`output_row` serves."""
    names: list[str] = []
    for name in outputs:
        if quantities.derivative_order(name) is None:
            names.append(name)
        else:
            names += [quantities.with_order(name, k) for k in (0, 1, 2)]
    return tuple(dict.fromkeys(names))


def output_row(outputs: Sequence[str], output: str, *, owner: str) -> tuple[int, int]:
    """``(row, order)``: *output* is the ``order``-th time derivative of native output ``outputs[row]``.

    A native output serves itself (order 0); otherwise the first native
    output at the same location (``motor-velocity`` for ``motor-angle``, order
    -1). *owner* names the system in the error (``two-inertia model``).

    Raises
    ------
    ParameterError
        *output* is no quantity name, or no native output serves it.
    """
    outputs = tuple(outputs)
    if output in outputs:
        return outputs.index(output), 0
    quantities.check_output(output)
    loc, order_out = quantities.location(output), quantities.derivative_order(output)
    if loc is not None and order_out is not None:
        for i, name in enumerate(outputs):
            order = quantities.derivative_order(name)
            if quantities.location(name) == loc and order is not None:
                return i, order_out - order
    raise ParameterError(
        f"output={output!r} is not an output of the {owner}; use one of {', '.join(available_outputs(outputs))}"
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class Mode:
    """One mode (a real pole or a complex pole pair).

    Attributes
    ----------
    name : str
        ``rigid-body``, ``torsional``, ``sway``, ``yaw``, ``first-order``, …
    pole : complex
        The pole in rad/s (upper half plane for a pair).
    f_hz : float or None
        Natural frequency ``|p| / 2π`` in Hz of an oscillatory (or paired
        overdamped) mode; None for a single real pole.
    zeta : float or None
        Damping ratio ``-Re(p)/|p|``; None for a single real pole.
    tau_s : float or None
        Time constant ``-1/p`` in s of a real pole; None for a pair.
    shape : tuple of float, optional
        Mode shape (model-specific coordinates, documented by the model).
    """

    name: str
    pole: complex
    f_hz: float | None = None
    zeta: float | None = None
    tau_s: float | None = None
    shape: tuple[float, ...] | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready ``{"name", "f_hz", "zeta", "tau_s"}``."""
        return {"name": self.name, "f_hz": self.f_hz, "zeta": self.zeta, "tau_s": self.tau_s}


def pole_of(f_hz: float, zeta: float) -> complex:
    """Upper-half-plane pole of a mode with natural frequency f_hz and damping ratio zeta."""
    w = 2 * np.pi * f_hz
    return complex(-zeta * w, w * np.sqrt(max(0.0, 1 - zeta**2)))


def modes_from_poles(poles: Sequence[complex] | np.ndarray, *, tol: float = 1e-9) -> list[Mode]:
    """Split poles into real poles and complex pairs, sorted by frequency.

    Real poles become modes with ``tau_s``; pairs (``Im p > 0`` kept) get
    ``f_hz`` and ``zeta``. Names are left as ``"real"`` / ``"oscillatory"``
    for the caller to assign.
    """
    out: list[Mode] = []
    for p in poles:
        p = complex(p)
        w = abs(p)
        if abs(p.imag) <= tol * max(w, 1.0):
            tau = np.inf if p.real == 0 else -1.0 / p.real
            out.append(Mode(name="real", pole=complex(p.real, 0.0), tau_s=float(tau)))
        elif p.imag > 0:
            out.append(Mode(name="oscillatory", pole=p, f_hz=w / (2 * np.pi), zeta=-p.real / w))
    out.sort(key=lambda m: abs(m.pole))
    return out


# ------------------------------------------------------------ single-input state space
@dataclass(frozen=True, eq=False)
class SingleInputSS:
    """A continuous single-input system ``ẋ = A x + b u, y = C x + d u`` (the rig's signal paths).

    ``a`` (n, n), ``b`` (n,), ``c`` (p, n), ``d`` (p,); ``n`` may be 0.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray

    def __post_init__(self) -> None:
        a: np.ndarray = np.array(self.a, dtype=float).reshape(np.shape(self.a) if np.size(self.a) else (0, 0))
        n = a.shape[0]
        if a.ndim != 2 or a.shape != (n, n):
            raise ParameterError(f"A must be square, got shape {a.shape}")
        b = np.array(self.b, dtype=float).reshape(n)
        c = np.array(self.c, dtype=float).reshape(-1, n) if n else np.zeros((np.size(self.d), 0))
        d = np.array(self.d, dtype=float).reshape(c.shape[0])
        for name, m in (("A", a), ("B", b), ("C", c), ("D", d)):
            if not np.all(np.isfinite(m)):
                raise ParameterError(f"the state-space matrix {name} has non-finite entries")
        for name, m in (("a", a), ("b", b), ("c", c), ("d", d)):
            object.__setattr__(self, name, m)

    @property
    def n_states(self) -> int:
        return int(self.a.shape[0])

    @property
    def n_outputs(self) -> int:
        return int(self.c.shape[0])

    def response(self, f_hz: Any) -> np.ndarray:
        """``C (sI-A)⁻¹ b + d`` at ``s = j2πf`` (:func:`ss_response`), shape (p, n_f)."""
        s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, float))
        return ss_response(self.a, self.b[:, None], self.c, self.d[:, None], s)[:, 0, :]


def rational_ss(num: Any, den: Any) -> SingleInputSS:
    """A proper rational ``num(s)/den(s)`` (highest power first) in controllable canonical form."""
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    if den.size == 0:
        raise ParameterError("the denominator must not be the zero polynomial")
    if num.size > den.size:
        raise ParameterError(
            f"the transfer function is improper (numerator degree {num.size - 1} > "
            f"denominator degree {den.size - 1}); it cannot be simulated"
        )
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    num = np.r_[np.zeros(den.size - max(num.size, 1)), num] if num.size else np.zeros(den.size)
    rest = num[1:] - num[0] * den[1:]  # strictly proper remainder, length n
    a = np.zeros((n, n))
    b = np.zeros(n)
    if n:
        a[0, :] = -den[1:]
        a[1:, :-1] = np.eye(n - 1)
        b[0] = 1.0
    return SingleInputSS(a, b, rest.reshape(1, n), np.array([num[0]]))


def series(first: SingleInputSS, second: SingleInputSS) -> SingleInputSS:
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
    return SingleInputSS(a, b, c, second.d * first.d[0])


def with_derivative(sys: SingleInputSS, order: int, *, what: str) -> SingleInputSS:
    """The *order*-th time derivative (order >= 0) of each output.

    A derivative ``C A^k x`` exists exactly when the feedthrough it would need
    vanishes (``d = 0``, ``C A^j b = 0`` for ``j < order-1``).
    """
    if order < 0:
        raise ParameterError(
            f"{what} would need the integral of a plant output; record a velocity or acceleration instead"
        )
    c, d = sys.c, sys.d
    for _ in range(order):
        if np.any(np.abs(d) > 0):
            raise ParameterError(
                f"{what} needs the time derivative of the command (the channel has "
                "direct feedthrough); it cannot be simulated from a sampled command"
            )
        c, d = c @ sys.a, c @ sys.b
    return SingleInputSS(sys.a, sys.b, c, d)


# ------------------------------------------------------------ exact sampled-data simulation
#: Samples per chunk of the triangular route (bounds its memory; progress is reported per chunk).
_CHUNK = 1 << 16
#: Above this condition number of the eigenvector matrix, the triangular (Schur) route is used. The
#: parallel form loses about cond² × 1e-16 near repeated poles (the accelerometer's two equal leaky
#: integrators reach cond ≈ 7e6, and 4e-5 error); below 1e5 the loss is negligible (four-DOF: 4e3).
_MAX_COND = 1e5
#: Largest order for which the sections of an output are merged into one filter (``_combine``).
_MAX_COMBINED_ORDER = 4


def _ramp_integrals(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(e^{Ah}, Γ0, Γ1)`` with ``Γ0 = ∫₀ʰ e^{Aσ} b dσ`` and ``Γ1 = ∫₀ʰ e^{A(h-s)} b s ds``.

    ``scipy.linalg.expm`` on one BLAS thread: scipy's OpenBLAS hands even the
    solve of a 7×7 Padé step to a second thread, whose wake-up on a busy
    2-core machine took 8–27 ms against 10 µs on one thread, and which then
    spin-waits on the other core (measured; issue 14 puts small dense algebra
    on one thread).
    """
    from scipy.linalg import expm
    from threadpoolctl import threadpool_limits

    n = a.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a
    m[:n, n] = b
    m[n, n + 1] = 1.0
    with threadpool_limits(limits=1, user_api="blas"):
        e = expm(m * h)
    return e[:n, :n], e[:n, n], e[:n, n + 1]


def discretize_foh(sys: SingleInputSS, *, fs_hz: float, alpha: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``Φ`` and the input taps ``[g₊, g₀, g₋]`` (n, 3) of the exact first-order-hold update.

    ``x[k+1] = Φ x[k] + g₋ w[k-1] + g₀ w[k] + g₊ w[k+1]`` for the command
    delayed by the fraction ``alpha`` of a sample (:func:`simulate_foh`).
    """
    t = 1.0 / fs_hz
    a, b = sys.a, sys.b
    if alpha == 0.0:
        phi, g0, g1 = _ramp_integrals(a, b, t)
        return phi, np.column_stack([g1 / t, g0 - g1 / t, np.zeros(sys.n_states)])
    h1, h2 = alpha * t, (1.0 - alpha) * t
    e1, p1, q1 = _ramp_integrals(a, b, h1)
    e2, p2, q2 = _ramp_integrals(a, b, h2)
    p1, q1 = e2 @ p1, e2 @ q1 / h1  # first piece, carried to the end of the step
    q2 = q2 / h2
    g_minus = alpha * (p1 - q1)
    g_zero = (1.0 - alpha) * (p1 - q1) + (q1 + p2 - q2) + alpha * q2
    g_plus = (1.0 - alpha) * q2
    return e2 @ e1, np.column_stack([g_plus, g_zero, g_minus])


def simulate_foh(
    sys: SingleInputSS,
    u: Any,
    *,
    fs_hz: float,
    delay_s: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
) -> list[np.ndarray]:
    """Sampled outputs of *sys* driven by the first-order hold of the samples *u*, exact up to rounding.

    The command samples ``u[k]`` at ``t_k = k/fs`` are joined by straight
    lines; before the first sample the command ramps from 0 at ``t = -1/fs``
    and the system is at rest until then. Each step is integrated with the
    matrix exponential of an augmented matrix that carries the input ramp,
    so nothing is approximated between samples and no half-sample delay
    appears (a zero-order hold would add ``exp(-jω/(2 fs))``). The FRF of
    the sampled data is ``G(jω)`` times :func:`hold_factor`.

    A delay ``τ = (m + α)/fs`` is exact too: the command is shifted by ``m``
    samples, and each step is integrated in the two pieces ``[0, αT]`` and
    ``[αT, T]`` on either side of the delayed command's corner::

        x[k+1] = Φ x[k] + g₋ w[k-1] + g₀ w[k] + g₊ w[k+1],   w[k] = u[k-m]
        y[k]   = C x[k] + D (α w[k-1] + (1-α) w[k])

    The recurrence runs in ``scipy.signal.lfilter``: in modal coordinates
    ``Φ = V Λ V⁻¹`` each real pole or complex pair is a real first- or
    second-order section and each output the sum of its sections (merged
    into one filter where that is exact to 1e-10, ``_combine``), each one
    pass over the record. When ``V`` is ill-conditioned (repeated poles: a
    double integrator, two equal leaky integrators), the complex Schur form
    ``Φ = Z T Zᴴ`` is solved state by state instead, in chunks of ``_CHUNK``
    samples with the filter states carried over (memory bounded by the
    chunk). *progress* is called as ``progress(done, total)`` after each
    chunk, or once at the end.

    Returns one array per output.
    """
    u = np.asarray(u, dtype=float)
    n = u.size
    m, alpha = split_delay(delay_s, fs_hz)
    w = u if m == 0 else np.r_[np.zeros(min(m, n)), u[: max(0, n - m)]]
    if sys.n_states:
        phi, taps = discretize_foh(sys, fs_hz=fs_hz, alpha=alpha)
        y = simulate_recurrence(phi, taps, sys.c, w, progress=progress)
    else:
        y = [np.zeros(n) for _ in range(sys.n_outputs)]
    if progress is not None:
        progress(n, n)
    if np.any(sys.d):
        held = (1.0 - alpha) * w
        if alpha:
            held[1:] += alpha * w[:-1]
        for out, d in zip(y, sys.d):
            out += d * held
    return y


def split_delay(delay_s: float, fs_hz: float) -> tuple[int, float]:
    """``(m, α)`` with ``delay_s = (m + α)/fs_hz``, ``m`` whole samples and ``0 <= α < 1`` (to 1e-9 of a sample)."""
    steps = delay_s * fs_hz
    m = int(np.floor(steps + 1e-9))
    alpha = float(steps - m)
    return m, (0.0 if alpha < 1e-9 else alpha)


def simulate_recurrence(
    phi: np.ndarray, taps: np.ndarray, c: np.ndarray, w: Any, *, progress: Callable[[int, int], None] | None = None
) -> list[np.ndarray]:
    """The outputs ``C x[k]`` of ``x[k+1] = Φ x[k] + g₋ w[k-1] + g₀ w[k] + g₊ w[k+1]``, at rest before ``w``.

    *taps* is ``[g₊, g₀, g₋]`` (n, 3) as :func:`discretize_foh` gives it
    (``x[0] = g₊ w[0]``; a causal system has ``g₊ = 0``), *c* the output rows
    (p, n). The recurrence runs in ``scipy.signal.lfilter``, in the modal or
    the triangular form (:func:`simulate_foh`, which calls it); *progress* as
    there. Returns one array per output.
    """
    w = np.asarray(w, dtype=float)
    lam, vec = np.linalg.eig(phi)
    if np.linalg.cond(vec) <= _MAX_COND:
        return [_parallel(_combine(secs), w) for secs in _sections(lam, vec, taps, c)]
    return _run_schur(phi, taps, c, w, progress)


def _sections(lam: np.ndarray, vec: np.ndarray, taps: np.ndarray, c: np.ndarray) -> list[list[tuple]]:
    """Per output, the real parallel sections ``(b, a)`` of the modal form."""
    h = np.linalg.solve(vec, taps.astype(complex))  # (n, 3) taps in modal coordinates
    cv = c @ vec  # (p, n)
    out: list[list[tuple]] = [[] for _ in range(c.shape[0])]
    for i, li in enumerate(lam):
        real = abs(li.imag) <= 1e-13 * max(1.0, abs(li))
        if not real and li.imag < 0:
            continue  # the conjugate partner carries it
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

    A recurrence of low order costs about as much as one of order 1
    (memory-bound), so one merged filter saves passes over the record. The
    merged polynomials are used only up to order ``_MAX_COMBINED_ORDER`` and
    when their response on the unit circle (and at the poles' angles) equals
    the parallel form's to 1e-10 of its peak.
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
        num[: term.size] += term
    q = np.exp(-1j * np.linspace(0.0, np.pi, 257))
    q = np.concatenate([q, np.exp(-1j * np.angle(np.concatenate([np.roots(aa[::-1]) for _, aa in secs])))])
    par = sum(np.polyval(bb[::-1], q) / np.polyval(aa[::-1], q) for bb, aa in secs)
    comb = np.polyval(num[::-1], q) / np.polyval(den[::-1], q)
    if np.max(np.abs(comb - par)) <= 1e-10 * np.max(np.abs(par)):
        return [(num, den)]
    return secs


def _parallel(sections: list[tuple], w: np.ndarray) -> np.ndarray:
    """The sum of the parallel sections' outputs, each one ``lfilter`` pass over the record."""
    from scipy.signal import lfilter

    (b0, a0), *rest = sections
    y = lfilter(b0, a0, w)
    for bb, aa in rest:
        y += lfilter(bb, aa, w)
    return y


def _run_schur(
    phi: np.ndarray, taps: np.ndarray, c: np.ndarray, w: np.ndarray, progress: Callable[[int, int], None] | None
) -> list[np.ndarray]:
    """The outputs of the triangular recurrence in ``Zᴴx``, by back substitution state by state, chunk by chunk."""
    from scipy.linalg import schur
    from scipy.signal import lfilter

    tri, z = schur(phi, output="complex")
    h = z.conj().T @ taps.astype(complex)  # (n, 3)
    cz = c @ z  # (p, n)
    n_states = tri.shape[0]
    zi_in = [np.zeros(2, complex) for _ in range(n_states)]
    zi_cp = [np.zeros(1, complex) for _ in range(n_states)]
    n = w.size
    y = [np.empty(n) for _ in range(c.shape[0])]
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        chunk = w[start:stop].astype(complex)
        s = np.zeros((n_states, stop - start), complex)
        for i in range(n_states - 1, -1, -1):
            den = np.array([1.0, -tri[i, i]])
            part, zi_in[i] = lfilter(h[i], den, chunk, zi=zi_in[i])
            if i < n_states - 1:
                coupling = np.einsum("j,jk->k", tri[i, i + 1 :], s[i + 1 :])  # einsum: no threaded BLAS
                cp, zi_cp[i] = lfilter(np.array([0.0, 1.0]), den, coupling, zi=zi_cp[i])
                part = part + cp
            s[i] = part
        block = np.einsum("oj,jk->ok", cz, s).real
        for o, out in enumerate(y):
            out[start:stop] = block[o]
        if progress is not None and stop < n:
            progress(stop, n)
    return y


def hold_factor(f_hz: Any, fs_hz: float) -> np.ndarray:
    """``sinc²(f/fs)``: the first-order hold's (real) factor on the FRF of simulated sampled data.

    The sampled response to a command is exact for the command's
    piecewise-linear interpolation (:func:`simulate_foh`); relative to the
    continuous ``G(jω)`` the sampled FRF is ``G(jω) · sinc²(f/fs)`` (plus
    aliases, negligible for a band-limited command): no phase, −0.018 dB at
    50 Hz for fs = 2 kHz.
    """
    return np.sinc(v.frequencies_hz("f_hz", f_hz) / v.positive("fs_hz", fs_hz, unit="Hz")) ** 2
