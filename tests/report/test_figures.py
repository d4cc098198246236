"""Every figure function draws into a reused figure exactly what it draws into a new one.

The report keeps one matplotlib figure per layout and process
(:mod:`drivefreq.report._svg`) and clears only what a drawing added. The
oracle is a new figure: each function is drawn with data A on a new figure,
then with other data B (which leave other lines, limits, ticks, legends and
texts behind), then with A again on the reused figure — the SVG must be
byte-identical to the first, so nothing of B survives and nothing of the
layout is lost. B drawn on the reused figure must equal B on a new one too.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from tests.helpers import noisy_frf

pytest.importorskip("drivefreq.report")
nonlinear = pytest.importorskip("drivefreq.nonlinear")
import drivefreq as df  # noqa: E402
from drivefreq.analysis import FailingBand  # noqa: E402
from drivefreq.analysis.stats import line_errors  # noqa: E402
from drivefreq.design import Controller, TimeDelay, VelocityPI, analyze_loop  # noqa: E402
from drivefreq.report import (  # noqa: E402  # noqa: E402
    _svg,  # noqa: E402
    figures,
    figures_analysis,
    figures_describing,
    figures_design,
    figures_fleet,
    figures_structural,
)
from drivefreq.report.section_describing import element_panels  # noqa: E402


def _bode_args(seed: int, stiffness_scale: float) -> dict:
    axis = df.get_axis("base")
    model = dataclasses.replace(axis.model, stiffness=axis.model.stiffness * stiffness_scale)
    f = np.linspace(0.5 + seed, 50.0 - 5 * seed, 120)
    meas = noisy_frf(model, f, seed=seed).replace(coherence=np.full(f.size, 0.9 - 0.1 * seed))
    dense = np.logspace(np.log10(f[0]), np.log10(f[-1]), 300)
    return {
        "models": [
            figures.Curve(
                label="model",
                frf=axis.model.frequency_response(dense, output="motor-velocity"),
                color="#1b1f24",
                dashes=None if seed == 0 else (5.0, 2.0),
            )
        ],
        "measurements": [figures.Curve(label=f"measurement {seed}", frf=meas, color="#d1495b")],
        "caption": "c",
    }


def _error_args(seed: int) -> tuple[tuple, dict]:
    axis = df.get_axis("base")
    f = np.linspace(1.0 + seed, 50.0, 80)
    truth = dataclasses.replace(axis.model, stiffness=axis.model.stiffness * (1.1 + 0.2 * seed))
    meas = noisy_frf(truth, f, seed=seed, metadata={"amplitude_pct": "5"})
    le = line_errors(meas, axis.model.frequency_response(f, output="motor-velocity").h)
    band = FailingBand(
        f_lo_hz=5.0 + 10 * seed,
        f_hi_hz=12.0 + 10 * seed,
        signature="s",
        outputs=("motor-velocity",),
        amplitudes_pct=(5.0,),
        max_abs_z=3.0,
    )
    curve = figures_analysis.ErrorCurve(
        label=f"level {seed}", errors=le, color="#d1495b", failing=((2.0, 8.0), (20.0, 30.0)) if seed == 0 else ()
    )
    after = [("motor velocity / current", le, "#1f5fa8")] if seed == 1 else []
    return ([("motor velocity / current", [curve])], [(1, band)]), {"caption": "c", "after": after}


def _loop(kp: float):
    return analyze_loop(
        df.get_axis("base").model, Controller(pi=VelocityPI(kp=kp, ti_s=0.16), delay=TimeDelay(delay_s=5e-4))
    )


def _fleet(seed: int) -> list:
    """Stand-ins for the fleet's points (the fields the figure reads), some flagged."""
    from types import SimpleNamespace

    rng = np.random.default_rng(seed)
    n = 40 + 20 * seed
    return [
        SimpleNamespace(
            torsional_f_hz=9.6 + rng.normal(),
            torsional_zeta=0.29 + 0.02 * rng.normal(),
            flagged=bool(k % (7 + seed) == 0),
            robot=f"r{k}",
        )
        for k in range(n)
    ]


@pytest.fixture(scope="module")
def cases():
    preset = nonlinear.get_nonlinear_axis("base")
    dfmap = nonlinear.describing_function_map(preset.servo, np.logspace(1, 2, 10), [3, 30, 100], method="balance")
    other = nonlinear.describing_function_map(preset.servo, np.logspace(0.5, 1.8, 8), [10, 100], method="balance")
    with_thd = dataclasses.replace(dfmap, thd=np.linspace(0.001, 0.3, dfmap.g.size).reshape(dfmap.g.shape))
    other_thd = dataclasses.replace(other, thd=np.linspace(0.01, 0.05, other.g.size).reshape(other.g.shape))
    sway = df.FOREARM_SWAY_YAW
    four = df.base_four_dof()
    f1, f2 = np.logspace(0, 2, 200), np.logspace(0.3, 1.7, 150)
    stations = [("wrist", sway.station_response(f1, 1.0)), ("elbow", sway.station_response(f1, 0.0))]
    one_station = [("wrist", sway.station_response(f2, 1.0))]
    acc1 = four.frequency_response(f1, output="wrist-acceleration", input="wrist-force")
    acc2 = four.frequency_response(f2, output="wrist-acceleration", input="wrist-force")
    panels = element_panels(preset.drive)
    ea, eb = _error_args(0), _error_args(1)
    loops_a = [("motor loop", _loop(0.072))]
    loops_b = [("a", _loop(0.2)), ("b", _loop(0.02))]
    return {
        "bode": (figures.bode_figure, ((), _bode_args(0, 1.0)), ((), _bode_args(1, 1.5))),
        "errors": (figures_analysis.error_figure, ea, eb),
        "ladder": (
            figures_analysis.ladder_figure,
            (([("a", 20.0, "#1f5fa8"), ("+ b", 4.0, "#6a4c93")],), {"threshold": 1.4, "caption": "c"}),
            (([("a", 3.0, "#1f5fa8"), ("+ c", 1.2, "#00798c")],), {"threshold": None, "caption": "c"}),
        ),
        "df-family": (
            figures_describing.df_family_figure,
            ((dfmap,), {"caption": "c"}),
            ((other,), {"caption": "c", "title": "other"}),
        ),
        "df-distortion": (
            figures_describing.thd_figure,
            ((with_thd,), {"caption": "c", "threshold_pct": 10.0}),
            ((other_thd,), {"caption": "c"}),
        ),
        "df-elements": (
            figures_describing.sidf_figure,
            ((panels,), {"caption": "c"}),
            (([(t, e, a[::2] * 2) for t, e, a in panels],), {"caption": "c"}),
        ),
        "stations": (
            figures_structural.station_response_figure,
            ((stations,), {"modes": sway.modes(), "reference_frequency_hz": 5.0, "caption": "c"}),
            ((one_station,), {"caption": "c"}),
        ),
        "mode-shapes": (
            figures_structural.mode_shape_figure,
            ((sway.modes(),), {"stations": [("O", 0.0), ("wrist", 1.0)], "span": (0.0, 1.0), "caption": "c"}),
            ((sway.modes(),), {"stations": [("G", 0.4)], "span": (-0.3, 1.0), "caption": "c"}),
        ),
        "accelerance": (
            figures_structural.accelerance_figure,
            ((acc1,), {"modes": four.modes(), "caption": "c"}),
            ((acc2,), {"caption": "c", "title": "other"}),
        ),
        "open-loop": (figures_design.open_loop_figure, ((loops_a,), {"caption": "c"}), ((loops_b,), {"caption": "c"})),
        "nichols": (figures_design.nichols_figure, ((loops_a,), {"caption": "c"}), ((loops_b,), {"caption": "c"})),
        "sensitivity": (
            figures_design.sensitivity_figure,
            ((loops_a,), {"caption": "c"}),
            ((loops_b,), {"caption": "c"}),
        ),
        "fleet-modes": (
            figures_fleet.fleet_mode_figure,
            (("base", _fleet(0)), {"caption": "c"}),
            (("elbow", _fleet(1)), {"caption": "c"}),
        ),
    }


def _draw(case, which):
    fn, a, b = case
    args, kwargs = a if which == "a" else b
    return fn("k", *args, **kwargs).svg


@pytest.mark.parametrize(
    "name",
    [
        "bode",
        "errors",
        "ladder",
        "df-family",
        "df-distortion",
        "df-elements",
        "stations",
        "mode-shapes",
        "accelerance",
        "open-loop",
        "nichols",
        "sensitivity",
        "fleet-modes",
    ],
)
def test_a_reused_figure_draws_what_a_new_one_draws(cases, name):
    case = cases[name]
    _svg._canvas.cache_clear()
    new_a = _draw(case, "a")
    _svg._canvas.cache_clear()
    new_b = _draw(case, "b")
    assert new_a != new_b  # the two drawings differ, so the comparison below can fail
    _svg._canvas.cache_clear()
    _draw(case, "a")
    reused_b = _draw(case, "b")
    reused_a = _draw(case, "a")
    assert reused_b == new_b
    assert reused_a == new_a


def test_a_figure_is_made_once_per_layout_and_reused():
    _svg._canvas.cache_clear()
    args = _bode_args(0, 1.0)
    for _ in range(3):
        figures.bode_figure("k", **args)
    info = _svg._canvas.cache_info()
    assert (info.misses, info.hits) == (1, 2)


def test_a_reused_figure_takes_the_size_and_margins_of_each_drawing():
    # the same grid (three panels), another height: six measurements need more legend rows than one
    one = _bode_args(0, 1.0)
    many = dict(
        one,
        measurements=[
            figures.Curve(label=f"a longer label of measurement {k}", frf=c.frf, color=c.color)
            for k in range(6)
            for c in one["measurements"]
        ],
    )
    _svg._canvas.cache_clear()
    new_one = figures.bode_figure("k", **one).svg
    _svg._canvas.cache_clear()
    new_many = figures.bode_figure("k", **many).svg
    assert re.search(r'height="([\d.]+)pt"', new_one).group(1) != re.search(r'height="([\d.]+)pt"', new_many).group(1)
    assert figures.bode_figure("k", **one).svg == new_one  # the figure of "many", reused
    assert figures.bode_figure("k", **many).svg == new_many
    assert _svg._canvas.cache_info().currsize == 1
