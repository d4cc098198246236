"""The loop-design section: margins of the velocity loop, the suggested notch, the gains, next steps.

Data in: loop analyses (:class:`~drivefreq.design.LoopAnalysis`, each with
a label), optionally a notch suggestion
(:class:`~drivefreq.design.NotchSuggestion`, whose loops without and with
the notch are added to the plots when not given already) and a gain design
(:class:`~drivefreq.design.GainDesign`, likewise), and the caller's "next
steps" (plain strings: which test to run, what to add, which filter to try).
Out: a margins table, the controllers, the notch before/after, the
open-loop Bode plot with the margins marked, the Nichols chart, |S| and |T|.
Nothing is computed here: every number comes from the analyses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..errors import ParameterError
from .content import Section, Table
from .figures_design import nichols_figure, open_loop_figure, sensitivity_figure
from .format import fmt

__all__ = ["design_section"]


def _loops(loops: Sequence[tuple[str, Any]], notch: Any, gains: Any) -> list[tuple[str, Any]]:
    items = [(str(label), a) for label, a in loops]
    extra = []
    if notch is not None:
        extra += [("without the notch", notch.before), ("with the suggested notch", notch.after)]
    if gains is not None:
        extra.append(("designed gains", gains.analysis))
    for label, a in extra:
        if not any(b is a for _, b in items):
            items.append((label, a))
    return items


def _margins(items: list[tuple[str, Any]]) -> Table:
    rows = tuple(
        (
            label,
            fmt(a.gain_margin_db, 3),
            fmt(a.gain_margin_hz, 4),
            fmt(a.phase_margin_deg, 3),
            fmt(a.crossover_hz, 4),
            fmt(a.ms_db, 3),
            fmt(a.ms_hz, 4),
            fmt(a.bandwidth_hz, 4),
        )
        for label, a in items
    )
    return Table(
        columns=("loop", "GM (dB)", "at (Hz)", "PM (°)", "crossover (Hz)", "Ms (dB)", "at (Hz)", "bandwidth (Hz)"),
        rows=rows,
        numeric=(False,) + (True,) * 7,
        caption=(
            "Worst margins over all crossings (∞: no crossing in the analysed band); Ms is the peak "
            "of |S| = |1/(1+L)|; the bandwidth is where |T| falls through −3 dB."
        ),
    )


def _notch(notch: Any) -> dict[str, Any]:
    n, r, b, a = notch.notch, notch.resonance, notch.before, notch.after
    anti = notch.antiresonance
    found = f"{r.name} at {fmt(r.f_hz, 4)} Hz, ζ {fmt(r.zeta, 3)}"
    if anti is not None:
        found += f"; anti-resonance at {fmt(anti.f_hz, 4)} Hz"
    table = Table(
        columns=("", "GM (dB)", "at (Hz)", "PM (°)", "crossover (Hz)", "Ms (dB)"),
        rows=tuple(
            (
                label,
                fmt(x.gain_margin_db, 3),
                fmt(x.gain_margin_hz, 4),
                fmt(x.phase_margin_deg, 3),
                fmt(x.crossover_hz, 4),
                fmt(x.ms_db, 3),
            )
            for label, x in (("without the notch", b), ("with the notch", a))
        ),
        numeric=(False,) + (True,) * 5,
    )
    return {
        "filter": (
            f"{fmt(n.f_hz, 4)} Hz, width {fmt(n.width_hz, 3)} Hz, depth {fmt(n.depth_db, 3)} dB "
            f"(ζz {fmt(n.zeta_zero, 3)}, ζp {fmt(n.zeta_pole, 3)})"
        ),
        "resonance": found,
        "table": table,
        "rule": f"{notch.rule} (max_pm_loss_deg = {fmt(notch.max_pm_loss_deg, 3)}°)",
    }


def design_section(
    loops: Sequence[tuple[str, Any]] = (),
    *,
    notch: Any = None,
    gains: Any = None,
    next_steps: Sequence[str] = (),
    plant: str = "",
) -> Section:
    """The loop-design section from loop analyses, a notch suggestion and a gain design.

    Parameters
    ----------
    loops : sequence of (label, LoopAnalysis)
        The loops to show, e.g. ``[("motor loop", analyze_loop(...)), ("load loop", ...)]``.
    notch : NotchSuggestion, optional
        Shown as a table; its loops without and with the notch are plotted
        too unless they are among *loops* already.
    gains : GainDesign, optional
        Shown with its target; its loop is plotted unless among *loops*.
    next_steps : sequence of str
        What to do next, in the caller's words (one list item each).
    plant : str
        What the plant is, in the caller's words (e.g. which fitted model).

    Raises
    ------
    ParameterError
        If there is no loop at all, or a next step is not a string.
    """
    items = _loops(loops, notch, gains)
    if not items:
        raise ParameterError("design_section needs at least one loop analysis (loops, notch or gains)")
    steps = list(next_steps)
    for s in steps:
        if not isinstance(s, str):
            raise ParameterError(f"next_steps must be strings, got {type(s).__name__}")
    figures = [
        open_loop_figure(
            "design-open-loop",
            items,
            caption=(
                "Open loop L = C·P: magnitude and phase. Bars mark the worst gain margin (from |L| up to 0 dB at the "
                "phase crossover) and the worst phase margin (from the −180° line up to the phase at the gain "
                "crossover)."
            ),
        ),
        nichols_figure(
            "design-nichols",
            items,
            caption=(
                "Nichols chart: |L| against its phase. The cross is the critical point (−180°, 0 dB); the dotted "
                "contour is |S| = 6 dB (Ms = 2, a common robustness guide); the bars are the margins."
            ),
        ),
        sensitivity_figure(
            "design-sensitivity",
            items,
            caption=(
                "Sensitivity |S| = |1/(1+L)| (solid: how much of a disturbance remains) and complementary "
                "sensitivity |T| = |L/(1+L)| (dashed: the velocity response to its reference), with the peak Ms and "
                "the −3 dB bandwidth marked."
            ),
        ),
    ]
    controllers = Table(
        columns=("loop", "plant", "controller"),
        rows=tuple((label, a.plant_label, a.controller.describe()) for label, a in items),
    )
    warnings = [f"{label}: {w}" for label, a in items for w in a.warnings]
    gain_facts = None
    if gains is not None:
        gain_facts = [
            ("asked for", gains.target),
            ("gains", gains.controller.pi.describe()),
            (
                "reached",
                f"PM {fmt(gains.analysis.phase_margin_deg, 4)}° at "
                f"{fmt(gains.analysis.crossover_hz, 4)} Hz, bandwidth "
                f"{fmt(gains.analysis.bandwidth_hz, 4)} Hz",
            ),
        ]
    lead = (
        "The velocity loop closed around the plant: how far it is from instability (gain and phase margins, "
        "the peak of the sensitivity), how fast it is (bandwidth), and what a notch at the resonance buys."
    )
    return Section(
        id="design",
        title="Loop design: margins, notch and gains",
        lead=lead,
        context={
            "margins": _margins(items),
            "controllers": controllers,
            "notch": None if notch is None else _notch(notch),
            "gains": gain_facts,
            "warnings": warnings,
            "figures": figures,
            "next_steps": steps,
            "plant": str(plant),
        },
    )
