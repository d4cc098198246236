"""Light linear-system building blocks that do not need python-control.

python-control imports matplotlib when it is imported, so drivefreq keeps its
own small numerical core and converts to python-control objects only when a
caller asks for one (``to_control()``).

- :class:`Rational` — a SISO transfer function ``num(s)/den(s)``.
- :func:`ss_response` — frequency response of a state-space model.
- :class:`Mode` and :func:`modes_from_poles` — natural frequency, damping
  ratio or time constant of poles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from .errors import ParameterError

__all__ = ["Rational", "Mode", "ss_response", "ss_to_rational", "modes_from_poles", "pole_of", "poly_from_roots"]


def _trim(p: np.ndarray) -> np.ndarray:
    """Drop leading exact-zero coefficients; keep at least one."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    if nz.size == 0:
        return np.zeros(1)
    return p[nz[0]:].copy()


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
    def _trusted(cls, num: np.ndarray, den: np.ndarray) -> Rational:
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
    d = float(np.asarray(d, float).reshape(()))
    n = a.shape[0]
    if n == 0:
        return Rational(np.array([d]), np.ones(1))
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
    return Rational(num + d * den, den)


def ss_response(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, s: Any) -> np.ndarray:
    """Frequency response ``C (sI - A)^-1 B + D`` at each complex ``s``.

    Returns an array of shape ``(n_outputs, n_inputs, len(s))``.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    n = a.shape[0]
    m = s[:, None, None] * np.eye(n)[None, :, :] - a[None, :, :]
    x = np.linalg.solve(m, np.broadcast_to(b, (s.size,) + b.shape))
    out = np.einsum("ij,fjk->ikf", c, x)
    return out + d[:, :, None]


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


def modes_from_poles(poles: Sequence[complex], *, tol: float = 1e-9) -> list[Mode]:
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
