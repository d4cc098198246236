"""Section 5: describing functions of the nonlinear drive (paper Fig. 8–9).

Data in: a describing-function map ``G(jω; a)`` (a
:class:`~drivefreq.nonlinear.DescribingFunctionMap`, preferably from a
sine-dwell simulation so that it carries the distortion) and the nonlinear
drive whose elements (current limiter, friction, hardening spring) are shown
with their single-element describing functions. Out: the family of
``G(jω; a)`` curves, the distortion map, the element plots and a table of
the gain and resonance at each amplitude.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._plot import ratio_unit
from .content import Section, Table
from .figures_describing import df_family_figure, sidf_figure, thd_figure
from .format import fmt

__all__ = ["describing_section", "element_panels", "THD_GUIDE_PCT"]

#: Distortion above which the one-harmonic (describing-function) picture is
#: doubtful: 10 % (a chosen, conventional guide; drawn as a dashed line).
THD_GUIDE_PCT = 10.0


def element_panels(drive: Any) -> list[tuple[str, Any, np.ndarray]]:
    """``(title, element, amplitudes)`` for the limiter, the motor friction and the spring of *drive*.

    Amplitude ranges (chosen to show each element's whole transition): the
    limiter from 0.1 to 10 times its limit; the friction from 0.01 to 100
    times the velocity ``Fc/B`` at which Coulomb and viscous torques are
    equal; the spring from 0.01 to 1.5 times the twist at which the cubic
    term doubles the stiffness. Elements that are absent (zero) are left out.
    """
    panels = []
    limiter = getattr(drive, "limiter", None)
    if limiter is not None and np.isfinite(getattr(limiter, "limit", np.inf)):
        lim = float(limiter.limit)
        panels.append(
            (
                f"current limiter, {lim:g} {limiter.input_unit}",
                limiter,
                np.logspace(np.log10(0.1 * lim), np.log10(10 * lim), 200),
            )
        )
    fr = getattr(drive, "friction_motor", None)
    if fr is not None and getattr(fr, "coulomb_torque", 0.0) > 0:
        v0 = fr.coulomb_torque / fr.viscous_damping if fr.viscous_damping > 0 else 1.0
        panels.append(
            (
                f"motor friction, Fc {fmt(fr.coulomb_torque, 3)} N·m",
                fr,
                np.logspace(np.log10(0.01 * v0), np.log10(100 * v0), 200),
            )
        )
    spring = getattr(drive, "spring", None)
    k3 = float(getattr(spring, "cubic_stiffness", 0.0) or 0.0)
    if spring is not None and k3 > 0:
        x2 = float(np.sqrt(4.0 * spring.linear_stiffness / (3.0 * k3)))  # ¾ k3 x² = k1
        panels.append(
            ("hardening spring (harmonic drive)", spring, np.logspace(np.log10(0.01 * x2), np.log10(1.5 * x2), 200))
        )
    return panels


def _gain_table(dfmap: Any) -> Table:
    """Per amplitude: the peak of |G| and its frequency, |G| at the lowest frequency (both in dB), the distortion."""
    rows = []
    f = np.asarray(dfmap.f_hz, float)
    for i, a in enumerate(np.asarray(dfmap.amplitudes_pct, float)):
        mag = np.abs(np.asarray(dfmap.g[i], complex))
        k = int(np.argmax(mag))
        thd = "—"
        if dfmap.thd is not None:
            t = np.asarray(dfmap.thd[i], float)
            if np.any(np.isfinite(t)):
                thd = fmt(100.0 * float(np.nanmax(t)), 3)
        rows.append((f"{a:g}", fmt(_db(mag[k]), 3), fmt(float(f[k]), 3), fmt(_db(mag[0]), 3), thd))
    unit = ratio_unit(dfmap.unit)
    ref = "dB (|G| of 1 = 0 dB)" if unit == "1" else f"dB re 1 {unit}"
    return Table(
        columns=(
            "sine amplitude a (% of the current limit)",
            "peak |G| (dB)",
            "at (Hz)",
            f"|G| at {f[0]:.3g} Hz (dB)",
            "max distortion (%)",
        ),
        rows=tuple(rows),
        numeric=(True, True, True, True, True),
        caption=f"|G| in {ref}; — where the drive is stuck (no output).",
    )


def _db(x: float) -> float | None:
    return 20.0 * float(np.log10(x)) if x > 0 else None


def describing_section(dfmap: Any, drive: Any, *, description: str = "") -> Section:
    """Section 5 from a describing-function map and the nonlinear drive.

    Parameters
    ----------
    dfmap : DescribingFunctionMap
        ``G(jω; a)``; with ``thd`` (``method="simulate"``) the distortion is shown.
    drive : NonlinearDrive
        Its ``limiter``, ``friction_motor`` and ``spring`` give the element plots.
    description : str
        One line on the nonlinear model (its source).
    """
    loop = "closed-loop velocity servo" if getattr(dfmap, "closed_loop", False) else "open-loop drive"
    how = "sine-dwell simulation" if dfmap.method == "simulate" else "harmonic balance"
    figures = [
        df_family_figure(
            "describing-family",
            dfmap,
            caption=(
                f"Describing function G(jω; a) of the {loop} ({how}): one curve per sine amplitude a, in % of the "
                "current limit. As in the paper's Fig. 9, rising amplitude changes gain, damping and resonance."
            ),
        )
    ]
    if dfmap.thd is not None:
        figures.append(
            thd_figure(
                "describing-distortion",
                dfmap,
                threshold_pct=THD_GUIDE_PCT,
                caption=(
                    "Distortion of the output: everything but the fundamental, relative to it. Above the dashed "
                    f"{THD_GUIDE_PCT:g} % guide one harmonic is not the whole story and G(jω; a) is only a rough "
                    "summary."
                ),
            )
        )
    panels = element_panels(drive)
    if panels:
        figures.append(
            sidf_figure(
                "describing-elements",
                panels,
                caption=(
                    "Single-element describing functions N(A): the gain each nonlinearity presents to a sine of "
                    "amplitude A (solid) and to Gaussian noise of that RMS (dashed; what a random test sees)."
                ),
            )
        )
    facts = [
        ("map", f"{loop}, input {dfmap.input.replace('-', ' ')}, output {dfmap.output.replace('-', ' ')}"),
        ("method", how),
        ("amplitudes", ", ".join(f"{a:g} %" for a in np.asarray(dfmap.amplitudes_pct, float))),
        ("frequencies", f"{fmt(float(dfmap.f_hz[0]), 3)}–{fmt(float(dfmap.f_hz[-1]), 3)} Hz, {len(dfmap.f_hz)} lines"),
    ]
    if description:
        facts.append(("nonlinear model", description))
    lead = (
        "A nonlinear drive has no single frequency response: its gain depends on the amplitude. The describing "
        "function G(jω; a) is the first-harmonic response to a sine of amplitude a (paper Fig. 9); the "
        "current limiter, friction and the hardening spring of the harmonic drive (Fig. 8) cause the change."
    )
    return Section(
        id="describing",
        title="Describing functions",
        lead=lead,
        context={"figures": figures, "facts": facts, "gains": _gain_table(dfmap)},
    )
