"""Fit the physical parameters of a drive model to measured FRFs.

Weighted complex least squares on the log-response: for every used line
(see :mod:`drivefreq.analysis.stats`) of every FRF the residual is
``log(h_m / ĥ) / σ_log`` with ``σ_log = σ/|ĥ|`` — the standard uncertainty of
``log ĥ`` to first order — split into its real part (log-magnitude) and its
imaginary part (phase), each scaled by √2 so that both are unit-variance
for a right model. Log-magnitude and phase errors weigh alike at every level
of the response, which is what a Bode plot shows.

- Positivity: inertias, stiffness and most effect parameters are fitted as
  logarithms; parameters that may physically be 0 (dampings, a delay) are
  fitted linearly with a bound at 0; bounds keep every parameter inside its
  physical range.
- Starts: picked from the data (:mod:`drivefreq.analysis.start`: DC gain /
  mass line, anti-resonance and resonance), several of them; each start runs
  a short trust-region fit (``scipy.optimize.least_squares``, ``trf``) and the
  best ones are polished to convergence.
- Joint fit: all FRFs (motor side, load side, several levels) share one
  parameter set.
- The measurement chain (:attr:`FRF.chain`, :class:`drivefreq.MeasurementChain`):
  the model is multiplied by what lies between the plant and the numbers —
  the command hold (the rig's first-order hold: ``sinc²(f/fs)``), the sensor
  chain (an accelerometer's leaky integrations, an anti-alias low-pass) —
  and smoothed over neighbouring frequencies as the FRF estimator smooths
  the true FRF (a Hann-windowed H1: weights 1/6, 2/3, 1/6 at
  ``-Δf, 0, +Δf``), whenever the chain says so (a windowed H1 with known
  ``fs_hz`` and ``nperseg``); ``stencil=`` overrides that
  (:class:`EstimatorStencil`, or ``NO_STENCIL`` to switch it off).
- The engine (:mod:`drivefreq.analysis._kernels`): residual and Jacobian as
  whole-array numpy, the derivatives analytic (closed-form drives and
  effects), through the resolvent (state-space structures) or by implicit
  differentiation (the RIDF equivalent of nonlinear effects); the optimizer
  and the covariance use that Jacobian, BLAS runs on one thread inside.
- The scale: from a current input, only ratios are identifiable — ``Kt`` and
  all inertias, dampings and the stiffness can be multiplied by the same
  number without changing any response. Unless the caller fixes a scale
  parameter (``fixed={"torque_constant": 0.985}`` or a known inertia), ``Kt``
  is held at its start value (1 N·m/A for a start from data: a
  normalization) and the result says so in :attr:`FitResult.scale_note`.
- Standard errors: from the Jacobian ``J`` of the unit-variance residuals at
  the optimum, ``cov = (JᵀJ)⁺ · max(1, χ² per line)`` (the pseudo-inverse on
  the identifiable subspace; the factor is the Birge ratio that widens the
  errors when the model does not fit within noise), first order in the
  parameters. Directions with a singular value below ``1e-6`` of the largest
  are not identifiable from these data: every parameter with a component in
  such a direction, or sitting on a bound, gets ``std = None``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from .._pickle import reduce_through_init
from ..errors import ParameterError
from ..frf import FRF
from ..models.effects import Effect, EffectInterface, StructuralMode, WithEffects
from . import start as _start
from ._engine import EstimatorStencil, _Data, _models, measured_response, optimize, prepare, responses, uncertainties
from ._params import Layout, make_layout, resolve_effect, structure_info
from .start import effect_starts
from .stats import NOISE_TOLERANCE, ErrorStatistics, error_statistics, line_errors

__all__ = ["ParameterEstimate", "FitResult", "EstimatorStencil", "fit", "predict"]


@dataclass(frozen=True, kw_only=True, eq=False)
class ParameterEstimate:
    """A fitted (or held) parameter.

    Attributes
    ----------
    value : float
        SI value (frequencies in Hz).
    std : float or None
        Standard error; None when the parameter is fixed, on a bound, or not
        identifiable from the data.
    unit : str
    fixed : bool
        Held at its value, not fitted.
    note : str
        Why ``std`` is None, or how it was fixed.
    """

    value: float
    std: float | None
    unit: str = ""
    fixed: bool = False
    note: str = ""

    def as_dict(self) -> dict[str, float | None]:
        return {"value": self.value, "std": self.std}


@dataclass(frozen=True, kw_only=True, eq=False)
class FitResult:
    """The outcome of :func:`fit`.

    Attributes
    ----------
    structure : str
        ``two-inertia``, ``two-inertia+structural-mode``, ...
    model : LinearModel or WithEffects
        The fitted model with its linear effects (at the reference level when
        nonlinear effects are present).
    base : LinearModel
        The fitted base model without effects.
    effects : tuple
        The fitted effect objects (linear and nonlinear), in the order added.
    parameters : mapping of str to ParameterEstimate
        Every parameter of the structure and its effects.
    correlation_names : tuple of str
        Parameters (with a std) that the correlation matrix covers.
    correlations : ndarray, shape (k, k)
        Correlation matrix of those parameters.
    statistics : ErrorStatistics
        Errors of the fitted model.
    scale_note : str
        How the unidentifiable scale was fixed (empty if no FRF has a
        current input).
    notes : tuple of str
        Further remarks (held parameters, bounds).
    frfs : tuple of FRF
        The measured FRFs.
    n_starts : int
        Number of starts tried.
    prepared : tuple
        The FRFs as the fit used them (lines, chain, stencil); refits reuse it.
    """

    structure: str
    model: Any
    base: Any
    effects: tuple[Any, ...]
    parameters: Mapping[str, ParameterEstimate]
    correlation_names: tuple[str, ...]
    correlations: np.ndarray
    statistics: ErrorStatistics
    scale_note: str
    notes: tuple[str, ...]
    frfs: tuple[FRF, ...]
    n_starts: int
    layout: Layout = field(repr=False)
    prepared: tuple[_Data, ...] = field(default=(), repr=False)

    __reduce__ = reduce_through_init  # picklable (the main job's second process draws from it)

    def __post_init__(self) -> None:
        # a copy rebuilt from its fields (unpickled) is read-only again, as fit() makes the original
        if not isinstance(self.parameters, MappingProxyType):
            object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        self.correlations.setflags(write=False)

    @property
    def n_params(self) -> int:
        """Number of identifiable fitted parameters (the rank of the Jacobian)."""
        return self.statistics.n_params

    @property
    def aic(self) -> float:
        """Akaike criterion ``χ² + 2p`` (Gaussian likelihood with known σ, constant dropped)."""
        return self.statistics.chi2 + 2.0 * self.n_params

    @property
    def bic(self) -> float:
        """Bayesian criterion ``χ² + p ln N``, ``N = 2·n_lines`` real observations."""
        return self.statistics.chi2 + self.n_params * math.log(2.0 * self.statistics.n_lines)

    def values(self) -> dict[str, float]:
        """Parameter name → value."""
        return {k: p.value for k, p in self.parameters.items()}

    @cached_property
    def _data_starts(self) -> list[dict[str, float]]:
        """The data's starts of this structure at this fit's Kt: every refit of this fit tries the same ones."""
        kt = self.parameters["torque_constant"].value if "torque_constant" in self.parameters else 1.0
        return _data_starts(self.layout.structure.name, self.frfs, kt)

    def predict(self, frf: FRF) -> FRF:
        """The fitted model's response for a measured FRF (its lines, quantities and level)."""
        return predict(self.model, frf, nonlinear=tuple(e for e in self.effects if not isinstance(e, Effect)))


def predict(model: Any, frf: FRF, *, nonlinear: Sequence[Any] = ()) -> FRF:
    """A model's response at the lines, quantities and excitation level of a measured FRF.

    What the FRF's test records of the model: through its measurement chain
    (hold, sensors), with a zero-order hold's aliases where the test has one
    — as the fit compares it — but without the estimator's smoothing.

    Parameters
    ----------
    model : LinearModel or WithEffects
        The model (with its linear effects).
    frf : FRF
        The measurement whose lines (``f_hz``), ``input``, ``output`` and
        level (for ``nonlinear``) to use. Lines at 0 Hz get ``h = 0``.
    nonlinear : sequence of NonlinearEffect
        Nonlinear effects, applied through their RIDF equivalent at the
        FRF's level (:mod:`drivefreq.analysis.nonlinear`).

    Raises
    ------
    ParameterError
        If ``frf`` is not an FRF, or nonlinear effects meet a model that is
        not a two-inertia drive.
    """
    if not isinstance(frf, FRF):
        raise ParameterError(
            f"frf must be the measured FRF whose lines and quantities to use, got {type(frf).__name__}"
        )
    base, linear = (model.model, tuple(model.effects)) if isinstance(model, WithEffects) else (model, ())
    keep = frf.f_hz > 0
    h = np.zeros(frf.f_hz.shape, complex)
    h[keep] = measured_response(_models(base, tuple(nonlinear), [frf])[0], linear, frf, frf.f_hz[keep])
    return FRF(
        f_hz=frf.f_hz,
        h=h,
        input=frf.input,
        output=frf.output,
        metadata={**frf.metadata, "source": "model"},
        chain=frf.chain,
    )


# ------------------------------------------------------------------ front end
def _scale(info: Any, fixed: dict[str, float], frfs: Sequence[FRF], kt: float) -> tuple[dict[str, float], str]:
    fixed = dict(fixed)
    if not any(f.input == "current" for f in frfs):
        return fixed, ""
    user = [n for n in info.scale_parameters if n in fixed and fixed[n] > 0]
    if user:
        return fixed, (
            f"scale fixed by the caller: {user[0]} = {fixed[user[0]]:.6g}; from a current input only "
            "ratios are identifiable, the other parameters are scaled accordingly"
        )
    name = info.default_scale
    fixed[name] = kt
    how = "a normalization" if kt == 1.0 else "the start model's value"
    return fixed, (
        f"scale not identifiable from a current input (Kt and the inertias scale together): "
        f"{name} held at {kt:.6g} ({how}); inertias, dampings and stiffness are relative to it "
        f"— pass a known {name} or inertia to get absolute values"
    )


def fit(
    frfs: Sequence[FRF] | FRF,
    model: Any = "two-inertia",
    *,
    effects: Sequence[Any] = (),
    fixed: Mapping[str, float] | None = None,
    fixed_reasons: Mapping[str, str] | None = None,
    noise_tolerance: float = NOISE_TOLERANCE,
    stencil: EstimatorStencil | Sequence[EstimatorStencil | None] | None = None,
) -> FitResult:
    """Fit a model structure (and effects) to measured FRFs.

    Parameters
    ----------
    frfs : FRF or sequence of FRF
        Measured FRFs with an uncertainty (``std``, or ``coherence`` with
        ``n_averages``). All are fitted jointly with shared parameters; each
        is compared as its own output quantity (an angle FRF as angle).
    model : str or model
        A structure name (``"two-inertia"``, ``"first-order"``, further ones
        as registered) — starts are picked from the data — or a model object
        whose parameters are the start (and whose ``torque_constant`` sets the
        scale unless ``fixed`` does).
    effects : sequence
        Effects to add: objects (their values are the start), classes, or
        specifications ``"NAME[:key=value,...]"`` (given keys are start
        values, missing ones are picked from the residual of the fit without
        effects).
    fixed : mapping of str to float, optional
        Parameters held at a value (``"torque_constant"``,
        ``"structural-mode.zeta"``, ...).
    fixed_reasons : mapping of str to str, optional
        Why a fixed parameter is held, as the result's note says it
        (default "fixed by the caller"; e.g. "from axis base").
    noise_tolerance : float
        See :mod:`drivefreq.analysis.stats`.
    stencil : EstimatorStencil or sequence, optional
        How the estimator smoothed each FRF (one for all, or one per FRF,
        None for none); default None: what each FRF's chain says
        (:meth:`drivefreq.MeasurementChain.stencil`).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Unknown structure, effect or parameter, or a stencil that is not one.
    DataError
        An FRF without uncertainty or with a line of zero uncertainty.
    FitError
        No start led to a finite fit.
    """
    data = prepare(frfs, stencil=stencil)
    if isinstance(model, str):
        info = structure_info(model)
        base_starts = None
        kt = info.default_kt
    else:
        info = structure_info(getattr(model, "structure", type(model).__name__))
        base_starts = [info.read(model)]
        kt = float(base_starts[0].get("torque_constant", 1.0))
    user_fixed = dict(fixed or {})
    fixed_all, note = _scale(info, user_fixed, [d.frf for d in data], float(user_fixed.get("torque_constant", kt)))
    told = dict(fixed_reasons or {})
    reasons = {
        n: (told.get(n, "fixed by the caller") if n in user_fixed else "scale: held to fix the unidentifiable scale")
        for n in fixed_all
    }
    if base_starts is None:
        base_starts = starts_for(info.name, [d.frf for d in data], fixed_all.get("torque_constant", kt))
    specs = [resolve_effect(e) for e in effects]
    base_fixed = {k: v for k, v in fixed_all.items() if "." not in k}
    layout = make_layout(info.name, base_starts[0], [], base_fixed, reasons)
    probe = layout.build(layout.values)[0]
    for d in data:
        try:
            probe.channel(d.frf.output, d.frf.input)
        except ParameterError as exc:
            raise ParameterError(f"FRF {d.index} ({d.frf.input} → {d.frf.output}): {exc}") from None
    base_fit = finish(layout, data, base_starts, note, noise_tolerance)
    if not specs:
        return base_fit
    return refit(base_fit, specs, data=data, fixed=fixed_all, reasons=reasons, noise_tolerance=noise_tolerance)


def starts_for(structure: str, frfs: Sequence[FRF], kt: float) -> list[dict[str, float]]:
    info = structure_info(structure)
    if info.starts is not None:
        return info.starts(frfs, kt)
    if structure == "two-inertia":
        return _start.two_inertia_starts(frfs, kt)
    if structure == "first-order":
        return _start.first_order_starts(frfs, kt)
    raise ParameterError(f"no data-driven start for structure {structure!r}; pass a model object as start")


def refit(
    previous: FitResult,
    specs: Sequence[tuple[type[EffectInterface], dict[str, float], str]],
    *,
    data: Sequence[_Data] | None = None,
    fixed: dict[str, float] | None = None,
    reasons: dict[str, str] | None = None,
    noise_tolerance: float = NOISE_TOLERANCE,
) -> FitResult:
    """Add effects to a fitted structure and fit everything again (starts from the previous fit).

    ``fixed`` defaults to what the previous fit held fixed; ``data`` to its FRFs.
    """
    if data is None:
        data = previous.prepared or prepare(previous.frfs)
    if fixed is None:
        fixed, reasons = previous.layout.fixed_values()
    if any(kind == "nonlinear" for _, _, kind in specs):
        if previous.layout.structure.name != "two-inertia":
            raise ParameterError(
                f"nonlinear effects need the two-inertia model, not {previous.layout.structure.name!r}"
            )
        specs = _level_specs(specs, [d.frf for d in data])
    prev_vals = previous.values()
    lines = previous.statistics.lines
    frfs = [d.frf for d in data]
    for cls, given, _ in specs:
        _check_start_in_band(cls, given, lines)
    per_effect = [
        effect_starts(cls, given, lines, frfs, prev_vals, previous.layout.structure.name) for cls, given, _ in specs
    ]
    # previous effects keep their fitted values; the new ones try their candidates one at a time
    n_prev = len(previous.layout.slots) - 1
    old_specs = [(s.effect, {n: prev_vals[s.full(n)] for n in s.names}, s.kind) for s in previous.layout.slots[1:]]
    all_specs = old_specs + [(cls, cands[0], kind) for (cls, _, kind), cands in zip(specs, per_effect)]
    layout = make_layout(
        previous.layout.structure.name,
        {n: prev_vals[n] for n in previous.layout.slots[0].names},
        all_specs,
        fixed,
        reasons,
    )
    nonlinear = any(kind == "nonlinear" for _, _, kind in all_specs)
    # with a nonlinear effect every start costs a random-input solve per evaluation, and the data's
    # starts are a linear drive's reading of the FRFs, which disagree between levels: the fitted base
    # (the compromise over the levels) and its dampings re-spread are the starts, the two best screened
    bases = _base_starts(previous, frfs, fixed)[: 2 if nonlinear else None]
    base_names = set(layout.slots[0].names)
    starts: list[dict[str, float]] = []
    forced = []
    width = max(len(c) for c in per_effect)
    for j, b in enumerate(bases):
        for k in range(width):
            s = {**prev_vals, **b}
            moves = False
            for slot, cands in zip(layout.slots[1 + n_prev :], per_effect):
                c = cands[min(k, len(cands) - 1)]
                s.update({slot.full(n): v for n, v in c.items() if n in slot.names})
                # an effect's start may also move base parameters it shares the physics with
                shared = {n: v for n, v in c.items() if n in base_names and n not in fixed}
                s.update(shared)
                moves = moves or bool(shared)
            if s in starts:
                continue
            if moves and j == 0:  # another reading of the data (a swap): fitted whatever its first cost
                forced.append(len(starts))
            starts.append(s)
    # the starts sit next to a fitted model: one polish, of bounded length, suffices
    return finish(
        layout,
        data,
        starts,
        previous.scale_note,
        noise_tolerance,
        screen=2 if nonlinear else 4,
        keep=1,
        polish=60,
        forced=forced,
    )


def without_effect(result: FitResult, index: int, *, noise_tolerance: float = NOISE_TOLERANCE) -> FitResult:
    """The fit refitted without its effect number ``index`` (0-based), from its own values.

    Without a structural mode of a two-inertia fit it is also refitted with
    the drive's own pair started at the removed mode's pair
    (:func:`~drivefreq.analysis.start.swap_starts`), the better of the two
    kept: the mode may have done the drive's job.

    What the caller fixed stays fixed (a fixed parameter of the removed
    effect goes with it); a second effect of the same kind takes the first
    one's name (``structural-mode#2`` becomes ``structural-mode``).

    Raises
    ------
    ParameterError
        ``index`` is not one of the fit's effects.
    """
    slots = result.layout.slots[1:]
    if not 0 <= index < len(slots):
        raise ParameterError(f"index={index!r} must be 0 … {len(slots) - 1}, one of the fit's effects")
    vals = result.values()
    fixed, reasons = result.layout.fixed_values()
    base = result.layout.slots[0]
    specs, kept_fixed = [], {n: v for n, v in fixed.items() if n in base.names}
    counts: dict[str, int] = {}
    for i, slot in enumerate(slots):
        if i == index:
            continue
        specs.append((slot.effect, {n: vals[slot.full(n)] for n in slot.names}, slot.kind))
        counts[slot.effect.name] = counts.get(slot.effect.name, 0) + 1
        prefix = slot.effect.name if counts[slot.effect.name] == 1 else f"{slot.effect.name}#{counts[slot.effect.name]}"
        kept_fixed.update({f"{prefix}.{n}": fixed[slot.full(n)] for n in slot.names if slot.full(n) in fixed})
    layout = make_layout(
        result.layout.structure.name,
        {n: vals[n] for n in base.names},
        specs,
        kept_fixed,
        {n: reasons.get(n, "fixed by the caller") for n in kept_fixed},
    )
    data = result.prepared or prepare(result.frfs)
    starts = [dict(layout.values)]
    # the other reading: the drive takes over the removed mode's pair (its own pair may have gone where the data
    # do not place it while the mode did its job); the caller's fixed values stay
    for swapped in _drive_at_mode(result, index):
        starts.append(
            {**layout.values, **{n: x for n, x in swapped.items() if n in base.names and n not in kept_fixed}}
        )
    return finish(
        layout,
        data,
        starts,
        result.scale_note,
        noise_tolerance,
        screen=len(starts),
        keep=1,
        polish=60,
        forced=tuple(range(1, len(starts))),
    )


def swapped_reading(result: FitResult, index: int, *, noise_tolerance: float = NOISE_TOLERANCE) -> FitResult | None:
    """The fit with the drive's own pair and that of structural mode ``index`` exchanged, or None.

    A two-inertia drive with a structural mode shows two
    anti-resonance/resonance pairs at the motor; with the mode's two
    dampings free either pair can be read as the drive's. The exchanged
    reading starts the drive at the mode's pair and the mode at the drive's
    former pair (:func:`~drivefreq.analysis.start.swap_starts`) and is
    fitted. None when the fit has no two-inertia base or effect ``index`` is
    not a structural mode (or the drive's pair cannot be read).
    """
    swapped = _drive_at_mode(result, index)
    if not swapped:
        return None
    slot = result.layout.slots[index + 1]
    base = result.layout.slots[0].names
    fixed, _ = result.layout.fixed_values()
    start = dict(result.layout.values)
    start.update({n: x for n, x in swapped[0].items() if n in base and n not in fixed})
    for n in ("f_hz", "zeta", "strength"):
        if slot.full(n) not in fixed:
            start[slot.full(n)] = swapped[0][n]
    if slot.full("zeta_anti") in start and slot.full("zeta_anti") not in fixed:
        start[slot.full("zeta_anti")] = swapped[0]["zeta"]
    data = result.prepared or prepare(result.frfs)
    return finish(result.layout, data, [start], result.scale_note, noise_tolerance, screen=1, keep=1, polish=200)


def with_rival_reading(result: FitResult, rival: FitResult) -> FitResult:
    """A copy of ``result`` whose parameters the equally good ``rival`` reading places elsewhere have no
    standard error.

    Where two readings of the same data fit within the diagnosis's threshold (the drive's pair and a
    structural mode's exchanged, :func:`swapped_reading`), a standard error holds only within its reading:
    a parameter whose value under the rival lies outside its ±2σ is not determined by these data, and its
    note gives the rival's value. The others keep theirs; the correlations are cut to them.
    """
    params = dict(result.parameters)
    for name, q in result.parameters.items():
        other = rival.parameters.get(name)
        if q.std is None or other is None or abs(other.value - q.value) <= 2.0 * q.std:
            continue
        params[name] = ParameterEstimate(
            value=q.value,
            std=None,
            unit=q.unit,
            note=f"two readings fit these data; the other gives {other.value:.4g}",
        )
    keep = [i for i, n in enumerate(result.correlation_names) if params[n].std is not None]
    return replace(
        result,
        parameters=MappingProxyType(params),
        correlation_names=tuple(result.correlation_names[i] for i in keep),
        correlations=np.array(result.correlations)[np.ix_(keep, keep)],
    )


def _drive_at_mode(result: FitResult, index: int) -> list[dict[str, float]]:
    """Starts of a two-inertia fit's drive at the pair of its structural mode ``index`` (0-based), else ``[]``.

    The mode's fitted pair (``f_hz``, :attr:`~drivefreq.models.effects.StructuralMode.f_anti_hz`, ``zeta``)
    given to :func:`~drivefreq.analysis.start.swap_starts`, which also starts the mode at the drive's pair.
    """
    if result.layout.structure.name != "two-inertia" or not 0 <= index < len(result.effects):
        return []
    mode = result.effects[index]
    if not isinstance(mode, StructuralMode):
        return []
    vals = result.values()
    base = {n: vals[n] for n in result.layout.slots[0].names}
    return _start.swap_starts(base, [(mode.f_anti_hz, mode.f_hz, mode.zeta)])


def _check_start_in_band(cls: type[EffectInterface], given: Mapping[str, float], lines: Sequence[Any]) -> None:
    """A given resonance start must lie in the data's band: outside it the data cannot place a mode.

    Raises
    ------
    ParameterError
        A structural mode's ``f_hz`` start outside the used lines' range.
    """
    if getattr(cls, "name", "") != "structural-mode" or "f_hz" not in given:
        return
    lo = min(float(ln.f_hz[0]) for ln in lines)
    hi = max(float(ln.f_hz[-1]) for ln in lines)
    if not lo <= given["f_hz"] <= hi:
        raise ParameterError(
            f"effect 'structural-mode': start value f_hz={given['f_hz']:g} is outside the data's "
            f"band {lo:.4g}–{hi:.4g} Hz; a mode there cannot be placed from these FRFs",
            parameter="add",
        )


def _level_specs(
    specs: Sequence[tuple[type[EffectInterface], dict[str, float], str]], frfs: Sequence[FRF]
) -> list[tuple[type[EffectInterface], dict[str, float], str]]:
    """The nonlinear specifications in the form the FRFs' levels allow: absolute, or relative to the limit.

    Raises
    ------
    DataError
        A current-input FRF without a level (no ``amplitude_pct``).
    ParameterError
        A start value given in the form the levels do not allow (an absolute
        size when the current limit is not known, or a relative one when it is).
    """
    from .nonlinear import excitation_level, level_class, level_mode

    mode = level_mode(frfs)
    if mode is None:
        for f in frfs:
            if f.input == "current":
                excitation_level(f, relative=True)  # names the FRF without a level
    out = []
    for cls, given, kind in specs:
        if kind == "nonlinear":
            cls = level_class(cls, mode)
            wrong = [k for k in given if k not in cls.units]
            if wrong:
                how = (
                    "the FRFs give amplitude_pct but not the current limit (current_limit_a, --current-limit-a "
                    "or --axis)"
                    if mode == "relative"
                    else "the current limit is known"
                )
                raise ParameterError(
                    f"effect {cls.name!r}: start value {wrong[0]} cannot be used: {how}; give "
                    f"{', '.join(cls.units)} instead"
                )
        out.append((cls, given, kind))
    return out


def _base_starts(previous: FitResult, frfs: Sequence[FRF], fixed: dict[str, float]) -> list[dict[str, float]]:
    """Base-model starts of a refit: the previous fit, the same with its dampings re-spread, and the data's."""
    info = previous.layout.structure
    vals = {n: previous.parameters[n].value for n in previous.layout.slots[0].names}
    out = [vals]
    damp = [n for n in info.may_be_zero if n not in fixed]
    if len(damp) > 1:
        total = sum(vals[n] for n in damp)
        out.append({**vals, **{n: total / len(damp) for n in damp}})
    same = len(frfs) == len(previous.frfs) and all(a is b for a, b in zip(frfs, previous.frfs))
    kt = vals.get("torque_constant", 1.0)
    data_starts = previous._data_starts if same else _data_starts(info.name, frfs, kt)
    out += [{k: v for k, v in s.items() if k not in fixed} for s in data_starts[:2]]
    return out


def _data_starts(structure: str, frfs: Sequence[FRF], kt: float) -> list[dict[str, float]]:
    try:
        return starts_for(structure, frfs, kt)
    except ParameterError:
        return []


def finish(
    layout: Layout,
    data: Sequence[_Data],
    starts: Sequence[dict[str, float]],
    note: str,
    noise_tolerance: float,
    *,
    screen: int = 4,
    keep: int = 2,
    polish: int = 200,
    forced: Sequence[int] = (),
) -> FitResult:
    """Optimize from the starts (:func:`~drivefreq.analysis._engine.optimize`) and assemble the :class:`FitResult`."""
    values, n_starts = optimize(layout, data, starts, screen=screen, keep=keep, polish=polish, forced=forced)
    cov, ident, at_bound, rank = uncertainties(layout, data, values)
    base, linear, nonlinear = layout.build(values)
    frfs = [d.frf for d in data]
    h_full = responses(layout, data, values)
    lines = [line_errors(f, h, index=i) for i, (f, h) in enumerate(zip(frfs, h_full))]
    stats = error_statistics(lines, h_full, frfs, n_params=rank, noise_tolerance=noise_tolerance)
    birge = max(1.0, stats.chi2_per_line)
    params: dict[str, ParameterEstimate] = {}
    free_index = {n: i for i, n in enumerate(layout.free)}
    for name, value in values.items():
        unit = layout.unit(name)
        if name not in free_index:
            params[name] = ParameterEstimate(
                value=value, std=None, unit=unit, fixed=True, note=layout.fixed_reason.get(name, "fixed")
            )
            continue
        i = free_index[name]
        if at_bound[i]:
            params[name] = ParameterEstimate(value=value, std=None, unit=unit, note="at its fitting bound")
        elif not ident[i]:
            params[name] = ParameterEstimate(value=value, std=None, unit=unit, note="not identifiable from these data")
        else:
            su = math.sqrt(max(cov[i, i], 0.0) * birge)
            std = abs(value) * su if layout.log[name] else su
            params[name] = ParameterEstimate(value=value, std=std, unit=unit)
    names = tuple(n for n in layout.free if params[n].std is not None)
    idx = [free_index[n] for n in names]
    sub = cov[np.ix_(idx, idx)] if idx else np.zeros((0, 0))
    d = np.sqrt(np.clip(np.diag(sub), 1e-300, None))
    corr = sub / np.outer(d, d) if idx else sub
    notes = [layout.structure.note] if layout.structure.note else []
    model = WithEffects(model=base, effects=linear) if linear else base
    return FitResult(
        structure=layout.structure_name,
        model=model,
        base=base,
        effects=tuple(_ordered_effects(layout, linear, nonlinear)),
        parameters=MappingProxyType(params),
        correlation_names=names,
        correlations=corr,
        statistics=stats,
        scale_note=note,
        notes=tuple(notes),
        frfs=tuple(frfs),
        n_starts=n_starts,
        layout=layout,
        prepared=tuple(data),
    )


def _ordered_effects(layout: Layout, linear: tuple, nonlinear: tuple) -> list[Any]:
    lin, nl = iter(linear), iter(nonlinear)
    return [next(lin) if s.kind == "linear" else next(nl) for s in layout.slots[1:]]
