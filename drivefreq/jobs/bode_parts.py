"""The parts of the main job that do not need the comparison's fits, so they can run in another process.

:func:`side_sections` builds sections 5 and 6 from the axis alone;
:func:`design_part` the loop-design section from the fitted model (a plain
model object) and the next steps' text; :func:`missing_part` section 4
from the comparison's ladder; :func:`loop_section` is that
section's content: the motor loop with the default gain design, the load
loop with the same controller, the suggested notch and the next steps.
:func:`drivefreq.jobs.bode.bode_report` runs them in a second process when
a core is free for it, else in its own.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ..errors import FitError, ParameterError
from ..models import Axis
from ..models.effects import Effect
from ..models.four_dof import FOUR_DOF_AXES
from ._progress import ProgressFactory
from ._progress import bar as _bar
from .axes import structural_models
from .defaults import default_describing
from .loop import design_section
from .loop_design import loop_design
from .next_steps import design_steps

__all__ = ["side_sections", "loop_section", "design_part", "missing_part", "plant_text"]


def side_sections(
    axis: Axis, progress: ProgressFactory | None = None
) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """Sections 5 and 6 of *axis*: ``(sections, omitted, stage times)``.

    They depend only on the axis (not on the measurement), so
    :func:`bode_report` builds them in a second process while the first
    simulates the test and runs the comparison. The stages: ``describing
    functions`` (the map), ``section 5`` (its figures and tables), ``section
    6`` (the structural models, their figures and tables).
    """
    sections: list[Any] = []
    omitted: list[tuple[str, str]] = []
    times: list[tuple[str, float]] = []
    t0 = time.perf_counter()
    with _bar(progress, "describing functions") as cb:
        dfmap, drive, desc = default_describing(axis, progress=cb)
    times.append(("describing functions", time.perf_counter() - t0))
    t0 = time.perf_counter()
    if dfmap is None:
        omitted.append(("Describing functions", f"axis {axis.name!r} has no nonlinear preset"))
    else:
        from ..report.section_describing import describing_section

        sections.append(describing_section(dfmap, drive, description=desc))
    times.append(("section 5", time.perf_counter() - t0))
    t0 = time.perf_counter()
    sway_yaw, four_dof = structural_models(axis)
    if four_dof is None:
        omitted.append(
            (
                "Structural modes",
                f"axis {axis.name!r} has no sway/yaw or four-DOF model; the paper "
                f"gives structural-mode data only for {', '.join(FOUR_DOF_AXES)}",
            )
        )
    else:
        from ..report.section_structural import structural_section

        sections.append(structural_section(sway_yaw, four_dof))
    times.append(("section 6", time.perf_counter() - t0))
    return sections, omitted, times


def loop_section(plant: Any, label: str, steps: Sequence[str] = (), progress: ProgressFactory | None = None) -> Any:
    """The main job's loop-design section around *plant* (the model the comparison ends at).

    The motor loop (tachometer feedback, as in the paper's servo) with the
    gain design of :func:`.loop_design` (its defaults: 60° phase margin at
    half the lowest anti-resonance, 0.5 ms delay); when the plant has a load
    velocity, the load loop with the same controller; the notch suggested
    for each; *steps* (the next steps of the comparison) followed by the
    filter to try (:func:`.design_steps`).

    Raises
    ------
    FitError, ParameterError
        When no default design exists for the plant (no PI meets the phase
        margin; no resonance to place the crossover below).
    """
    with _bar(progress, "loop design") as cb:
        motor = loop_design(plant, output="motor-velocity", label=label, progress=cb)
    designs = [("motor loop", motor)]
    if "load-velocity" in getattr(plant, "outputs", ()):
        designs.append(
            (
                "load loop",
                loop_design(
                    plant, output="load-velocity", controller=motor.loop.controller, with_gains=False, label=label
                ),
            )
        )
    return design_section(designs, [*steps, *design_steps(designs)])


def plant_text(desc: str, fit: Any) -> str:
    """The loop's plant in words: the fitted model (*desc*, :func:`~drivefreq.report.section_analysis.final_rung`).

    Its nonlinear effects are said to be left out: the loop analysis is linear.
    """
    nonlinear = [getattr(e, "name", "") for e in fit.effects if not isinstance(e, Effect)]
    text = f"the fitted {fit.structure} model" + (" (the top suggestion)" if desc != fit.structure else "")
    return text + (
        f": its linear part, without the {', '.join(nonlinear)} (the loop analysis is linear)" if nonlinear else ""
    )


def design_part(
    plant: Any, label: str, steps: Sequence[str], desc: str, progress: ProgressFactory | None = None
) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """The loop-design section (:func:`loop_section`) as ``(sections, omitted, stage times)``.

    It needs only the fitted model (*plant*) and the next steps' text, so
    :func:`bode_report` runs it in the second process while this one draws
    sections 2-4. When no default design exists for the plant, the section
    is omitted with the reason.
    """
    t0 = time.perf_counter()
    try:
        sections, omitted = [loop_section(plant, label, steps, progress)], []
    except (FitError, ParameterError) as exc:
        sections, omitted = [], [("Loop design", f"no default design for the fitted {desc} model: {exc}")]
    return sections, omitted, [("loop design", time.perf_counter() - t0)]


def missing_part(
    ladder: Any, measurements: Sequence[Any]
) -> tuple[list[Any], list[tuple[str, str]], list[tuple[str, float]]]:
    """Section 4, what is missing (:func:`drivefreq.report.section_analysis.missing_section`), as
    ``(sections, omitted, stage times)``.

    It needs only the ladder and the measurements, so :func:`bode_report`
    builds it in the second process while this one draws sections 2-3.
    """
    from ..report.section_analysis import missing_section

    t0 = time.perf_counter()
    section = missing_section(ladder, measurements)
    return [section], [], [("section 4", time.perf_counter() - t0)]
