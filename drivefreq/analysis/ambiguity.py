"""Where the data cannot tell effects apart: say so, and name the test that would.

A diagnosis that picks one of two readings the data support equally is a
confident wrong answer half of the time. These rules state an
:class:`Ambiguity` instead, each only when the data give a reason to
(:mod:`~drivefreq.analysis.diagnosis` calls them):

- **Nonlinear effects that tie.** Two nonlinear candidates both lower the
  criterion and differ by less than the improvement a suggestion needs (or
  the rival lowers it more but its size is not identifiable): the level
  dependence the FRFs show is explained by either. The
  classic pair is backlash against a stiffening spring — both make the
  coupling stiffer as the level rises, and with two levels any two-parameter
  law of stiffness against level passes through both points.
- **One excitation level.** With every current-input FRF at one level, a
  random (or random-phase multisine) test measures the drive's best linear
  approximation there: a friction, spring, clearance or limiter looks like
  a linear change of damping, stiffness or gain. When such data are *not*
  within noise and no effect earns its place, the misfit left may be that
  nonlinearity's distortion, and no fit at one level can say which it is.
  When they *are* within noise, the same holds the other way round: the
  linear model fitted may be such a nonlinearity's linear approximation, so
  the data neither show nor exclude one; the result says so (as a caveat,
  not an alarm) and names the level that would.
- **At the distortion level** (the periodic tests that measure the
  nonlinear distortion beside the noise): a linear model within noise and
  distortion but not within noise alone leaves a rest that is nonlinear; no
  linear effect removes it, another level tells which nonlinearity it is.

The tests named (``next_test``) are the physical differences of the effects
(:mod:`drivefreq.analysis.nonlinear`): Coulomb friction adds damping that
fades as the level rises (the low-frequency gain rises with level); a
stiffening spring raises the torsional resonance without bound as the level
rises; backlash lowers it towards the rigid-body line as the level falls
and a constant torque offset (preload) closes its clearance; a current limit
lowers the whole response at high levels only.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Ambiguity", "nonlinear_tie", "one_level", "at_distortion", "NONLINEAR_NAMES"]

#: The nonlinear effects a current-input test can hide (their CLI names).
NONLINEAR_NAMES = ("coulomb-friction", "stiffening-spring", "backlash", "current-limit")

_HOW = {
    "coulomb-friction": "Coulomb friction adds damping that fades as the level rises",
    "stiffening-spring": "a stiffening spring raises the torsional resonance without bound as the level rises",
    "backlash": (
        "backlash lowers the torsional resonance towards the rigid-body line as the level falls and is "
        "closed by a constant torque offset"
    ),
    "current-limit": "a current limit lowers the whole response at high levels only",
}


@dataclass(frozen=True, kw_only=True)
class Ambiguity:
    """Effects the data cannot tell apart, why, and the test that would.

    Attributes
    ----------
    effects : tuple of str
        The effect names (CLI names) the data leave open.
    reason : str
        Why the data cannot tell them apart (one sentence, with the numbers).
    next_test : str
        The measurement that would.
    summary : str
        One sentence for a report's summary; default: "These data cannot
        tell A from B apart" (:attr:`headline`).
    """

    effects: tuple[str, ...]
    reason: str
    next_test: str
    summary: str = ""

    @property
    def headline(self) -> str:
        """The summary sentence (``summary``, or one built from the effects)."""
        return self.summary or f"These data cannot tell {' from '.join(self.effects)} apart."

    def as_dict(self) -> dict[str, object]:
        """The JSON form of ``drivefreq compare --json`` (``ambiguities``)."""
        return {"effects": list(self.effects), "reason": self.reason, "next_test": self.next_test}


def _tells_apart(effects: tuple[str, ...]) -> str:
    return "; ".join(_HOW[e] for e in effects if e in _HOW)


def nonlinear_tie(first: str, second: str, gap: float, n_levels: int) -> Ambiguity:
    """Two nonlinear effects whose criteria differ by only ``gap`` (module docstring)."""
    effects = (first, second)
    if {first, second} == {"backlash", "stiffening-spring"}:
        test = (
            "a test with a constant torque offset (preload) on top of the excitation, which closes a "
            "backlash's clearance and leaves a stiffening spring's law; or a further level below the lowest: "
            + _tells_apart(effects)
        )
    else:
        test = "a further excitation level outside the range measured: " + _tells_apart(effects)
    return Ambiguity(
        effects=effects,
        reason=(
            f"{first} and {second} both explain the change with level of the {n_levels} levels "
            + (
                f"(criterion within {gap:.2g})"
                if gap >= 0
                else f"({second} fits better by {-gap:.2g} but its size is not determined)"
            )
        ),
        next_test=test,
    )


def _one_level_where(n_levels: int) -> str:
    if n_levels == 0:
        return "the current-input FRFs state no excitation level, so no change with the level can be seen"
    return "all current-input FRFs are at one excitation level"


_ANOTHER_LEVEL = "measure again at another excitation level (a third and three times this one): "


def one_level(chi2_per_line: float, n_levels: int = 1, *, within_noise: bool = False) -> Ambiguity:
    """One excitation level: a misfit no effect removes, or a linear model within noise (module docstring)."""
    where = (
        "the current-input FRFs state no excitation level, so no change with the level can be seen"
        if n_levels == 0
        else "all current-input FRFs are at one excitation level"
    )
    if within_noise:
        reason = (
            f"{where}: the linear model fits within noise (χ² per line {chi2_per_line:.3g}), but a friction, "
            "stiffening spring, clearance or current limit would look like a linear drive with other damping, "
            "stiffness or gain here, so these data neither show nor exclude one"
        )
        summary = (
            "At one excitation level the data neither show nor exclude an amplitude-dependent effect "
            "(friction, stiffening spring, backlash, current limit); section 4 names the level that would."
        )
    else:
        reason = (
            f"{where}, and there a nonlinear effect looks like a linear change of damping, stiffness or gain; "
            f"the misfit left (χ² per line {chi2_per_line:.3g}) may be its distortion"
        )
        summary = ""
    return Ambiguity(
        effects=NONLINEAR_NAMES,
        reason=reason,
        next_test=(
            "measure again at another excitation level (a third and three times this one): "
            + _tells_apart(NONLINEAR_NAMES)
        ),
        summary=summary,
    )


def at_distortion(chi2_noise: float, chi2_distortion: float, distortion_db: float | None) -> Ambiguity:
    """A linear model within noise + distortion but not within noise (module docstring)."""
    level = "" if distortion_db is None else f" ({distortion_db:.3g} dB relative to the response)"
    return Ambiguity(
        effects=NONLINEAR_NAMES[:3],
        reason=(
            f"the residual (χ² per line {chi2_noise:.3g} against the noise) sits at the level of "
            f"the measured nonlinear distortion{level} (χ² per line {chi2_distortion:.3g} against "
            "noise and distortion): the rest is nonlinear and no linear effect removes it"
        ),
        next_test=("measure at another excitation level, which tells them apart: " + _tells_apart(NONLINEAR_NAMES[:3])),
    )
