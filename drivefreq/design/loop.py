"""Velocity-loop analysis: open loop, sensitivities, margins, peak sensitivity and bandwidth.

The loop is ``L = C·P`` with the controller ``C`` (velocity error → current,
:class:`~drivefreq.design.Controller`) and the plant ``P`` (current → a
velocity, rad/s per A), negative feedback. From ``L`` on a frequency grid:
``S = 1/(1+L)``, ``T = L/(1+L)`` (so ``S + T = 1``), and

- every gain crossover (``|L| = 1``) with its phase margin
  ``PM = mod(∠L, 360°) - 180°`` and every phase crossover (``∠L = -180° + k·360°``)
  with its gain margin ``GM = -20 log10 |L|`` dB; the worst — smallest
  ``|PM|`` and smallest ``|GM|`` in dB, python-control's choice in
  ``stability_margins`` — are the loop's margins (``GM = inf`` without a
  phase crossover, ``PM = inf`` without a gain crossover);
- ``Ms = max |S|`` and its frequency (``1/Ms`` is the distance of the
  Nyquist curve from -1);
- the velocity bandwidth: the lowest frequency where ``|T|`` falls through
  -3 dB (``10^(-3/20) = 0.708``; python-control's ``bandwidth`` convention,
  0.01 dB above the half-power point ``1/√2``).

The plant is a model — anything with ``frequency_response(f_hz, output=,
input=)`` returning an FRF, such as a fitted ``FitResult.model`` — a
:class:`~drivefreq.Rational` (the velocity per current as polynomials), or a
measured :class:`~drivefreq.FRF` (``current`` → a rotational velocity).

- Models and rationals: a dense grid (default :data:`DEFAULT_F_HZ`, 200 lines
  per decade from 0.01 Hz to 10 kHz); each crossing is bracketed on the grid
  and then found on the model itself (``scipy.optimize.brentq`` in ``ln f``),
  the peak of ``|S|`` by a bounded scalar search. Crossings that the grid
  does not resolve (two within one grid step) or that lie outside it are
  missed.
- Measurements: the FRF's own lines; crossings by linear interpolation of
  ``ln|L|`` and of the unwrapped phase in ``ln f``. Where the lines are too
  sparse for that interpolation to locate a crossing within
  :data:`F_TOL_REL` in frequency, :data:`GM_TOL_DB` or :data:`PM_TOL_DEG`
  (error estimated from the curvature of the neighbouring lines,
  :mod:`drivefreq.design._crossings`), or a margin lies outside the measured
  band, the result carries a warning saying so; likewise for the peak of
  ``|S|`` when a parabola through the three highest lines peaks more than
  :data:`GM_TOL_DB` above the highest line or a neighbour of the highest
  line lies more than :data:`PEAK_DROP_DB` below it.

Margins do not prove stability by themselves: for an open-loop stable plant
with a single gain crossover and positive margins the closed loop is stable
(Nyquist); otherwise count encirclements. A phase crossover with a negative
gain margin is reported as a warning even when another crossing is the
"worst" one.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import optimize

from ..errors import ParameterError
from . import _crossings as cr
from ._plant import DEFAULT_F_HZ, Plant
from .controllers import Controller

__all__ = ["Crossing", "LoopAnalysis", "analyze_loop", "DEFAULT_F_HZ", "F_TOL_REL", "GM_TOL_DB", "PM_TOL_DEG"]

#: Tolerances of a crossing located between measured lines (the accuracy the
#: margins are tested to against python-control, issue 16): 0.5 % in
#: frequency, 0.1 dB of gain margin, 0.5° of phase margin.
F_TOL_REL = 0.005
GM_TOL_DB = 0.1
PM_TOL_DEG = 0.5
#: A peak of |S| whose neighbouring lines are more than this below it is
#: narrower than two line spacings: the highest line may lie far below the
#: true peak, whatever a parabola through three lines says.
PEAK_DROP_DB = 1.0
_MINUS_3_DB = -3.0 / 20.0 * math.log(10.0)  # ln|T| at -3 dB (python-control's bandwidth convention)


@dataclass(frozen=True, kw_only=True, eq=False)
class Crossing:
    """One crossing of the open loop.

    Attributes
    ----------
    f_hz : float
        Frequency in Hz.
    margin : float
        At a gain crossover the phase margin in degrees; at a phase
        crossover the gain margin in dB.
    """

    f_hz: float
    margin: float


@dataclass(frozen=True, kw_only=True, eq=False)
class LoopAnalysis:
    """The velocity loop of one plant and controller (:func:`analyze_loop`).

    Attributes
    ----------
    plant_kind : str
        ``model``, ``transfer function`` or ``measurement``.
    plant_label : str
        What the plant was, in words.
    output : str
        The fed-back velocity (``motor-velocity``, ``load-velocity``).
    controller : Controller
    f_hz : ndarray
        Frequencies of the curves, Hz (the model grid or the FRF's lines).
    open_loop, sensitivity, complementary : ndarray of complex
        ``L``, ``S = 1/(1+L)``, ``T = L/(1+L)`` at ``f_hz``.
    gain_crossovers, phase_crossovers : tuple of Crossing
        All crossings found, by frequency (phase margins in degrees; gain
        margins in dB).
    gain_margin_db, gain_margin_hz : float
        The worst gain margin and its phase-crossover frequency (``inf``/``nan``
        without a phase crossover).
    phase_margin_deg, crossover_hz : float
        The worst phase margin and its gain-crossover frequency (``inf``/``nan``
        without a gain crossover).
    ms, ms_hz : float
        Peak of ``|S|`` (linear) and its frequency.
    bandwidth_hz : float
        Lowest frequency with ``|T| = -3 dB`` (``nan`` if ``|T|`` never falls
        through -3 dB on the grid).
    warnings : tuple of str
        Why a number may be inaccurate or incomplete (sparse lines, a band too narrow).
    """

    plant_kind: str
    plant_label: str
    output: str
    controller: Controller
    f_hz: np.ndarray
    open_loop: np.ndarray
    sensitivity: np.ndarray
    complementary: np.ndarray
    gain_crossovers: tuple[Crossing, ...]
    phase_crossovers: tuple[Crossing, ...]
    gain_margin_db: float
    gain_margin_hz: float
    phase_margin_deg: float
    crossover_hz: float
    ms: float
    ms_hz: float
    bandwidth_hz: float
    warnings: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("f_hz", "open_loop", "sensitivity", "complementary"):
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def ms_db(self) -> float:
        """``20 log10 Ms``."""
        return 20.0 * math.log10(self.ms)

    @property
    def open_loop_phase_deg(self) -> np.ndarray:
        """Unwrapped phase of L in degrees (the branch on which the crossings were counted)."""
        return np.degrees(np.unwrap(np.angle(self.open_loop)))

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no curves); ``None`` stands for an infinite margin or an absent frequency."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "plant": self.plant_label,
            "output": self.output,
            "controller": self.controller.as_dict(),
            "gain_margin_db": num(self.gain_margin_db),
            "gain_margin_hz": num(self.gain_margin_hz),
            "phase_margin_deg": num(self.phase_margin_deg),
            "crossover_hz": num(self.crossover_hz),
            "ms": num(self.ms),
            "ms_db": num(self.ms_db),
            "ms_hz": num(self.ms_hz),
            "bandwidth_hz": num(self.bandwidth_hz),
            "gain_crossovers": [{"f_hz": c.f_hz, "phase_margin_deg": c.margin} for c in self.gain_crossovers],
            "phase_crossovers": [{"f_hz": c.f_hz, "gain_margin_db": c.margin} for c in self.phase_crossovers],
            "warnings": list(self.warnings),
        }


def _phase_margin_deg(phase_deg: float) -> float:
    """python-control's phase margin ``mod(∠L, 360°) - 180°`` of a phase in degrees."""
    return float(np.remainder(phase_deg, 360.0) - 180.0)


def _refine(fn: Callable[[float], float], lo: float, hi: float, guess: float) -> float:
    """Root of *fn* in ``[lo, hi]`` by brentq; *guess* (the interpolated one) if the ends do not bracket it."""
    a, b = fn(lo), fn(hi)
    if a == 0.0:
        return lo
    if b == 0.0:
        return hi
    if a * b > 0:
        return guess
    return float(optimize.brentq(fn, lo, hi, xtol=1e-12))


def _worst(crossings: list[Crossing]) -> tuple[float, float]:
    if not crossings:
        return math.inf, math.nan
    c = min(crossings, key=lambda c: abs(c.margin))
    return c.margin, c.f_hz


def analyze_loop(
    plant: Any, controller: Controller, *, output: str = "motor-velocity", f_hz: Any = None
) -> LoopAnalysis:
    """Open loop, S, T, margins, Ms and bandwidth of the velocity loop around *plant*.

    Parameters
    ----------
    plant : model, Rational or FRF
        A model (``frequency_response(f_hz, output=, input=)``, e.g.
        ``fit(...).model``), a :class:`~drivefreq.Rational` velocity per
        current, or a measured FRF from ``current`` to a velocity (rad/s per A).
    controller : Controller
        PI, notches, current-loop lag, delay.
    output : str
        For a model: the fed-back velocity, ``motor-velocity`` (default) or
        ``load-velocity``. Ignored for an FRF (its own output) and a Rational.
    f_hz : array_like, optional
        For a model or Rational: the grid (> 0 Hz, increasing, >= 3 lines);
        default :data:`DEFAULT_F_HZ`. Not allowed with an FRF.

    Returns
    -------
    LoopAnalysis

    Raises
    ------
    ParameterError
        If the plant is of another kind, not current → velocity, the grid is
        invalid or given with an FRF, the controller is not a Controller, or
        the grid holds 0 Hz with an integrating PI.

    Examples
    --------
    >>> import drivefreq as df
    >>> from drivefreq.design import Controller, VelocityPI, analyze_loop
    >>> loop = analyze_loop(df.get_axis("base").model, Controller(pi=VelocityPI(kp=0.072, ti_s=0.16)))
    >>> round(loop.phase_margin_deg, 1), round(loop.crossover_hz, 2)
    (108.3, 4.03)
    """
    if not isinstance(controller, Controller):
        raise ParameterError(f"controller must be a drivefreq.design.Controller, got {type(controller).__name__}")
    p = Plant(plant, output=output)
    f = p.grid(f_hz)
    with np.errstate(divide="ignore", invalid="ignore"):
        loop = controller.response(f) * p.response(f)
        s = 1.0 / (1.0 + loop)
        t = loop / (1.0 + loop)
        x = np.log(f)
        mag = np.log(np.abs(loop))
        log_t = np.log(np.abs(t))
    phase = np.unwrap(np.angle(loop))
    warnings: list[str] = []

    def exact(xr: float) -> complex:
        fr = np.array([math.exp(xr)])
        return complex(controller.response(fr)[0] * p.response(fr)[0])

    gains: list[Crossing] = []
    for r in cr.crossings(x, mag):
        if p.exact is not None:
            xr = _refine(lambda z: math.log(abs(exact(z))), x[r.i], x[r.i + 1], r.x)
            gains.append(Crossing(f_hz=math.exp(xr), margin=_phase_margin_deg(math.degrees(cmath.phase(exact(xr))))))
        else:
            ph = cr.interpolate(phase, r)
            gains.append(Crossing(f_hz=math.exp(r.x), margin=_phase_margin_deg(math.degrees(ph))))
            _check_lines(
                warnings,
                "gain crossover",
                f,
                r,
                x,
                mag,
                phase,
                scale=180 / math.pi,
                tol=PM_TOL_DEG,
                what="phase margin",
                unit="°",
            )
    phases: list[Crossing] = []
    for r in cr.phase_crossings(x, phase):
        if p.exact is not None:
            # ∠(-L) is zero where L is real and negative, continuous there
            xr = _refine(lambda z: float(np.angle(-exact(z))), x[r.i], x[r.i + 1], r.x)
            phases.append(Crossing(f_hz=math.exp(xr), margin=-20.0 * math.log10(abs(exact(xr)))))
        else:
            gm = -20.0 / math.log(10.0) * cr.interpolate(mag, r)
            phases.append(Crossing(f_hz=math.exp(r.x), margin=gm))
            _check_lines(
                warnings,
                "phase crossover",
                f,
                r,
                x,
                phase,
                mag,
                scale=20 / math.log(10),
                tol=GM_TOL_DB,
                what="gain margin",
                unit=" dB",
            )
    gm, gm_hz = _worst(phases)
    pm, pm_hz = _worst(gains)
    ms, ms_hz = _peak_sensitivity(p, exact, x, s, warnings)
    bandwidth = _bandwidth(p, exact, x, log_t, f, warnings)
    _check_band(warnings, p, f, mag, phases)
    _check_signs(warnings, phases)
    return LoopAnalysis(
        plant_kind=p.kind,
        plant_label=p.label,
        output=p.output,
        controller=controller,
        f_hz=f,
        open_loop=loop,
        sensitivity=s,
        complementary=t,
        gain_crossovers=tuple(gains),
        phase_crossovers=tuple(phases),
        gain_margin_db=gm,
        gain_margin_hz=gm_hz,
        phase_margin_deg=pm,
        crossover_hz=pm_hz,
        ms=ms,
        ms_hz=ms_hz,
        bandwidth_hz=bandwidth,
        warnings=tuple(warnings),
    )


def _check_lines(
    warnings: list[str],
    name: str,
    f: np.ndarray,
    r: cr.Root,
    x: np.ndarray,
    y: np.ndarray,
    u: np.ndarray,
    *,
    scale: float,
    tol: float,
    what: str,
    unit: str,
) -> None:
    """Warn when linear interpolation between two lines cannot place a crossing within the tolerances."""
    df_rel = cr.location_error(x, y, r)
    du = cr.value_error(x, y, u, r) * scale
    where = f"{name} at {math.exp(r.x):.4g} Hz (between lines {f[r.i]:.4g} and {f[r.i + 1]:.4g} Hz)"
    if np.isnan(df_rel) or np.isnan(du):
        warnings.append(f"{where}: too few lines around it to estimate the interpolation error")
    elif df_rel > F_TOL_REL or du > tol:
        warnings.append(
            f"{where}: the lines are too sparse to locate it within {F_TOL_REL:.1%} and {tol:g}{unit} "
            f"(estimated error {df_rel:.1%} in frequency, {du:.2g}{unit} in {what}); measure "
            "with denser lines there"
        )


def _peak_sensitivity(
    p: Plant, exact: Callable[[float], complex], x: np.ndarray, s: np.ndarray, warnings: list[str]
) -> tuple[float, float]:
    mag_s = np.abs(s)
    i = int(np.argmax(mag_s))
    if i in (0, x.size - 1):
        warnings.append(
            f"peak sensitivity: |S| is largest at the {'bottom' if i == 0 else 'top'} of the band, "
            f"{math.exp(x[i]):.4g} Hz; Ms may be larger outside it"
        )
    if p.exact is None:
        ms_db = 20.0 * np.log10(mag_s)
        above = cr.parabolic_peak(x, ms_db, i) - ms_db[i]
        drop = max(ms_db[i] - ms_db[j] for j in (i - 1, i + 1) if 0 <= j < x.size)
        if above > GM_TOL_DB or drop > PEAK_DROP_DB:
            warnings.append(
                f"peak sensitivity at {math.exp(x[i]):.4g} Hz: the lines are too sparse to resolve the "
                f"peak within {GM_TOL_DB:g} dB (a parabola through the three lines peaks {above:.2g} dB "
                f"higher; the neighbouring lines are up to {drop:.2g} dB lower)"
            )
        return float(mag_s[i]), float(math.exp(x[i]))
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]
    res = optimize.minimize_scalar(
        lambda z: -abs(1.0 / (1.0 + exact(z))), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    )
    if -res.fun > mag_s[i]:
        return float(-res.fun), float(math.exp(res.x))
    return float(mag_s[i]), float(math.exp(x[i]))


def _bandwidth(
    p: Plant, exact: Callable[[float], complex], x: np.ndarray, log_t: np.ndarray, f: np.ndarray, warnings: list[str]
) -> float:
    down = cr.crossings(x, log_t, _MINUS_3_DB, direction="down")
    if not down:
        where = "below" if log_t[0] <= _MINUS_3_DB else "above"
        warnings.append(f"bandwidth: |T| stays {where} -3 dB from {f[0]:.4g} to {f[-1]:.4g} Hz")
        return math.nan
    r = down[0]
    if p.exact is not None:

        def g(z: float) -> float:
            lv = exact(z)
            return math.log(abs(lv / (1.0 + lv))) - _MINUS_3_DB

        return math.exp(_refine(g, x[r.i], x[r.i + 1], r.x))
    err = cr.location_error(x, log_t, r)
    if not err <= F_TOL_REL:
        warnings.append(
            f"bandwidth at {math.exp(r.x):.4g} Hz (between lines {f[r.i]:.4g} and {f[r.i + 1]:.4g} Hz): "
            f"the lines are too sparse to locate it within {F_TOL_REL:.1%}"
        )
    return math.exp(r.x)


def _check_band(warnings: list[str], p: Plant, f: np.ndarray, mag: np.ndarray, phases: list[Crossing]) -> None:
    """Warn when a margin may lie outside the frequencies analysed."""
    band = f"{f[0]:.4g}–{f[-1]:.4g} Hz"
    if mag[-1] >= 0:
        warnings.append(
            f"|L| is still >= 1 at {f[-1]:.4g} Hz, the top of {band}: a gain crossover and its phase "
            "margin may lie above"
        )
    if p.lines is not None and not phases:
        warnings.append(
            f"no phase crossover within the measured lines ({band}): the gain margin is only known to be infinite there"
        )


def _check_signs(warnings: list[str], phases: list[Crossing]) -> None:
    """Warn about phase crossovers with |L| > 1: the worst-|margin| choice alone would hide them.

    There the Nyquist curve crosses the negative real axis left of -1; for an
    open-loop stable plant the closed loop is then unstable unless the
    crossings cancel (conditional stability). (A negative phase margin alone
    says less: python-control's ``mod(∠L, 360°) - 180°`` is negative for any
    phase in (0°, 180°), as near the resonance of a stable collocated loop.)
    """
    bad = [f"{c.margin:.3g} dB at {c.f_hz:.4g} Hz" for c in phases if c.margin < 0]
    if bad:
        warnings.append(
            f"negative gain margin ({'; '.join(bad)}): L crosses the negative real axis left of -1 there, "
            "so the closed loop is unstable unless it is only conditionally stable (count the "
            "encirclements of -1)"
        )
