"""The paper's factored transfer-function notation ``K(a)[z,w]``.

Good, Sweet & Strobel (1985, eq. 2) write transfer functions as products of
normalized factors::

    K(a)[z,w]  =  K · (s/a + 1) · ((s/w)² + 2z(s/w) + 1)

so that ``K`` is the DC gain of the factored part. A transfer function is one
such product, optionally divided by another: the base axis of eq. 3 is
``26.7[0.10,44.7]/((20.7)[0.29,60.1])``.

Grammar (whitespace and ``*`` between factors are ignored)::

    tf      := product [ "/" product ]
    product := [number] factor*
    factor  := "(" number ")"              real factor      (s/a + 1)
             | "[" number "," number "]"   quadratic factor (s/w)² + 2z(s/w) + 1
             | "s" [ "^" integer ]         power of s (integrator in a denominator)
             | "(" product ")"             grouping

``a`` and ``w`` are in **rad/s**, as in the paper (this notation is the one
place where drivefreq shows angular frequencies, because it is the paper's).
A negative ``a`` is a right-half-plane root; ``z`` may be negative or >= 1.

:func:`parse` turns text into a :class:`FactoredTF`; :func:`factor` turns any
transfer function into one; :meth:`FactoredTF.format` (or
:func:`format_factored`) writes the text. Factors are written in ascending
order of ``a`` or ``w``; with ``digits=None`` numbers are written with full
precision, so ``parse(f.format(digits=None))`` reproduces ``f`` exactly.
Roots of a polynomial that are real are written as real factors, so a
quadratic with ``z >= 1`` comes back as two real factors.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from .errors import ParameterError
from .lti import Rational

__all__ = ["FactoredTF", "parse", "factor", "format_factored"]

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


@dataclass(frozen=True, kw_only=True, eq=False)
class FactoredTF:
    """A transfer function in the paper's factored form.

    ``H(s) = gain · s^s_power · Π(s/a+1) Π[(s/w)²+2z s/w+1] / (Π(s/a+1) Π[...])``

    Attributes
    ----------
    gain : float
        ``K``: the DC gain of the factored part (of ``H(s)/s^s_power``).
    s_power : int
        Net power of ``s``: ``-1`` for one integrator, ``+1`` for a
        differentiator.
    num_real, den_real : tuple of float
        ``a`` of each real factor, rad/s.
    num_quad, den_quad : tuple of (float, float)
        ``(z, w)`` of each quadratic factor: damping ratio and natural
        frequency in rad/s.
    """

    gain: float
    s_power: int = 0
    num_real: tuple[float, ...] = ()
    num_quad: tuple[tuple[float, float], ...] = ()
    den_real: tuple[float, ...] = ()
    den_quad: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "gain", v.real_scalar("gain", self.gain))
        if isinstance(self.s_power, bool) or not isinstance(self.s_power, (int, np.integer)):
            raise ParameterError(f"s_power={self.s_power!r} must be an integer")
        object.__setattr__(self, "s_power", int(self.s_power))
        for side in ("num", "den"):
            reals = tuple(v.real_scalar(f"{side}_real", a) for a in getattr(self, f"{side}_real"))
            for a in reals:
                if a == 0:
                    raise ParameterError(f"{side}_real contains a=0; a root at the origin is written as a power of s")
            quads = []
            for pair in getattr(self, f"{side}_quad"):
                if len(pair) != 2:
                    raise ParameterError(f"{side}_quad entries must be (z, w) pairs, got {pair!r}")
                z = v.real_scalar(f"{side}_quad z", pair[0])
                w = v.positive(f"{side}_quad w", pair[1], unit="rad/s")
                quads.append((z, w))
            object.__setattr__(self, f"{side}_real", tuple(sorted(reals, key=abs)))
            object.__setattr__(self, f"{side}_quad", tuple(sorted(quads, key=lambda q: q[1])))

    # ---------------------------------------------------------- conversion
    def rational(self) -> Rational:
        """The transfer function as polynomials (:class:`~drivefreq.lti.Rational`)."""
        num: np.ndarray = np.array([self.gain])
        den: np.ndarray = np.ones(1)
        for a in self.num_real:
            num = np.polymul(num, [1.0 / a, 1.0])
        for z, w in self.num_quad:
            num = np.polymul(num, [1.0 / w**2, 2.0 * z / w, 1.0])
        for a in self.den_real:
            den = np.polymul(den, [1.0 / a, 1.0])
        for z, w in self.den_quad:
            den = np.polymul(den, [1.0 / w**2, 2.0 * z / w, 1.0])
        if self.s_power > 0:
            num = np.polymul(num, np.concatenate(([1.0], np.zeros(self.s_power))))
        elif self.s_power < 0:
            den = np.polymul(den, np.concatenate(([1.0], np.zeros(-self.s_power))))
        return Rational(num, den)

    def to_control(self) -> Any:
        """A :class:`control.TransferFunction` (imports python-control)."""
        return self.rational().to_control()

    def __call__(self, s: Any) -> np.ndarray:
        return self.rational()(s)

    def format(self, *, digits: int | None = 3) -> str:
        """Text in the paper's notation; ``digits`` significant digits (None: full precision)."""
        fmt = _number_formatter(digits)
        num = _format_product(fmt, self.gain, max(self.s_power, 0), self.num_real, self.num_quad, lead=True)
        den_power = max(-self.s_power, 0)
        n_parts = (1 if den_power else 0) + len(self.den_real) + len(self.den_quad)
        if n_parts == 0:
            return num
        den = _format_product(fmt, 1.0, den_power, self.den_real, self.den_quad, lead=False)
        return f"{num}/{den}" if n_parts == 1 else f"{num}/({den})"

    def __str__(self) -> str:
        return self.format()


def _number_formatter(digits: int | None):
    if digits is None:
        return repr
    v.positive_int("digits", digits)
    return lambda x: f"{x:.{digits}g}"


def _format_product(fmt, gain: float, s_power: int, reals, quads, *, lead: bool) -> str:
    parts: list[str] = []
    if lead:
        parts.append(fmt(float(gain)))
    if s_power:
        parts.append("s" if s_power == 1 else f"s^{s_power}")
    # Sort by the value as written (then real before quadratic), so that
    # formatting the parse of a formatted string gives the same string.
    items = [((abs(float(fmt(float(a)))), 0), f"({fmt(float(a))})") for a in reals] + [
        ((float(fmt(float(w))), 1), f"[{fmt(float(z))},{fmt(float(w))}]") for z, w in quads
    ]
    items.sort(key=lambda t: t[0])
    parts += [text for _, text in items]
    return "".join(parts)


def format_factored(sys: Any, *, digits: int | None = 3) -> str:
    """Write a transfer function in the paper's notation.

    Parameters
    ----------
    sys : Rational, FactoredTF, control.TransferFunction, control.StateSpace or (num, den)
        A SISO continuous-time system.
    digits : int or None
        Significant digits of every number; None for full precision.

    Examples
    --------
    >>> format_factored(([1.0], [1.0, 2.0]))   # 1/(s+2)
    '0.5/(2)'
    """
    return factor(sys).format(digits=digits)


def _as_rational(sys: Any) -> Rational:
    if isinstance(sys, Rational):
        return sys
    if isinstance(sys, FactoredTF):
        return sys.rational()
    if isinstance(sys, tuple) and len(sys) == 2:
        return Rational(np.asarray(sys[0], float), np.asarray(sys[1], float))
    if hasattr(sys, "ninputs") and hasattr(sys, "noutputs"):
        return Rational.from_control(sys)
    raise ParameterError(
        f"cannot read a transfer function from {type(sys).__name__}; "
        "pass a Rational, a (num, den) pair or a python-control system"
    )


def _split_roots(roots: np.ndarray, tol: float) -> tuple[int, list[float], list[tuple[float, float]]]:
    n0 = 0
    reals: list[float] = []
    quads: list[tuple[float, float]] = []
    for r in roots:
        w = abs(r)
        if w <= tol:
            n0 += 1
        elif abs(r.imag) <= 1e-7 * w:  # a real root (double roots split by ~sqrt(eps))
            reals.append(-float(r.real))
        elif r.imag > 0:
            quads.append((-float(r.real) / w, float(w)))
    return n0, reals, quads


def factor(sys: Any, *, tol: float = 1e-10) -> FactoredTF:
    """Factor a SISO transfer function into the paper's form.

    Roots with ``|r| <= tol`` (rad/s) count as roots at the origin; complex
    roots become ``[z, w]`` factors, real roots ``(a)`` factors.

    Raises
    ------
    ParameterError
        If the system is not SISO or has a zero numerator.
    """
    g = _as_rational(sys)
    if not np.any(g.num):
        raise ParameterError("cannot factor a transfer function whose numerator is zero")
    zn = np.roots(g.num) if g.num.size > 1 else np.zeros(0, complex)
    pd = np.roots(g.den) if g.den.size > 1 else np.zeros(0, complex)
    n0_num, num_real, num_quad = _split_roots(np.asarray(zn, complex), tol)
    n0_den, den_real, den_quad = _split_roots(np.asarray(pd, complex), tol)
    gain = g.num[0] / g.den[0]
    gain *= math.prod(num_real) * math.prod(w * w for _, w in num_quad)
    gain /= math.prod(den_real) * math.prod(w * w for _, w in den_quad)
    return FactoredTF(
        gain=float(gain),
        s_power=n0_num - n0_den,
        num_real=tuple(num_real),
        num_quad=tuple(num_quad),
        den_real=tuple(den_real),
        den_quad=tuple(den_quad),
    )


# ------------------------------------------------------------------ parser
class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0

    def error(self, what: str) -> ParameterError:
        shown = self.text if len(self.text) <= 80 else self.text[:77] + "..."
        return ParameterError(f"factored transfer function {shown!r}: {what} at position {self.pos}")

    def skip(self) -> None:
        while self.pos < len(self.text) and self.text[self.pos] in " \t*":
            self.pos += 1

    def peek(self) -> str:
        self.skip()
        return self.text[self.pos] if self.pos < len(self.text) else ""

    def expect(self, ch: str) -> None:
        if self.peek() != ch:
            found = repr(self.peek()) if self.peek() else "end of text"
            raise self.error(f"expected {ch!r}, found {found}")
        self.pos += 1

    def number(self) -> float:
        self.skip()
        m = _NUMBER.match(self.text, self.pos)
        if not m:
            found = repr(self.peek()) if self.peek() else "end of text"
            raise self.error(f"expected a number, found {found}")
        self.pos = m.end()
        return float(m.group())

    def at_number(self) -> bool:
        self.skip()
        return bool(_NUMBER.match(self.text, self.pos))

    def product(self) -> tuple[float, int, list[float], list[tuple[float, float]]]:
        gain, s_pow, reals, quads = 1.0, 0, [], []
        if self.at_number():
            gain = self.number()
        while True:
            ch = self.peek()
            if ch == "[":
                self.pos += 1
                z = self.number()
                self.expect(",")
                w = self.number()
                self.expect("]")
                if not w > 0:
                    raise self.error(f"natural frequency w={w!r} must be > 0 rad/s")
                quads.append((z, w))
            elif ch == "s":
                self.pos += 1
                power = 1
                if self.peek() == "^":
                    self.pos += 1
                    self.skip()
                    m = re.compile(r"\d+").match(self.text, self.pos)
                    if not m:
                        raise self.error("expected an integer power after '^'")
                    self.pos = m.end()
                    power = int(m.group())
                s_pow += power
            elif ch == "(":
                self.pos += 1
                start = self.pos
                if self.at_number():
                    a = self.number()
                    if self.peek() == ")":
                        self.pos += 1
                        if a == 0:
                            raise self.error("a real factor (0) is not allowed; write a root at the origin as s")
                        reals.append(a)
                        continue
                    self.pos = start
                g2, p2, r2, q2 = self.product()
                self.expect(")")
                gain *= g2
                s_pow += p2
                reals += r2
                quads += q2
            else:
                return gain, s_pow, reals, quads

    def parse(self) -> FactoredTF:
        if not self.text.strip():
            raise ParameterError("factored transfer function is empty")
        gn, pn, rn, qn = self.product()
        rd: list[float] = []
        qd: list[tuple[float, float]] = []
        gd, pd = 1.0, 0
        if self.peek() == "/":
            self.pos += 1
            if not self.peek():
                raise self.error("expected a denominator after '/'")
            gd, pd, rd, qd = self.product()
        if self.peek():
            raise self.error(f"unexpected {self.peek()!r}")
        if gd == 0:
            raise self.error("the denominator gain must not be zero")
        return FactoredTF(
            gain=gn / gd,
            s_power=pn - pd,
            num_real=tuple(rn),
            num_quad=tuple(qn),
            den_real=tuple(rd),
            den_quad=tuple(qd),
        )


def parse(text: str) -> FactoredTF:
    """Parse the paper's factored notation.

    Parameters
    ----------
    text : str
        For example ``"26.7[0.10,44.7]/((20.7)[0.29,60.1])"`` (paper eq. 3).

    Returns
    -------
    FactoredTF

    Raises
    ------
    ParameterError
        Naming the position and what was expected there.

    Examples
    --------
    >>> f = parse("26.7[0.10,44.7]/((20.7)[0.29,60.1])")
    >>> f.gain, f.den_real, f.den_quad
    (26.7, (20.7,), ((0.29, 60.1),))
    >>> round(float(f.rational().dc_gain), 6)
    26.7
    """
    if not isinstance(text, str):
        raise ParameterError(f"factored transfer function must be a string, got {type(text).__name__}")
    return _Parser(text).parse()
