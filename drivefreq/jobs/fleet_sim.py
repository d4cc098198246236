"""The job behind ``drivefreq fleet-sim``: a simulated fleet — recordings, a manifest and the truth.

:func:`fleet_sim` draws the robots' axes (:func:`drivefreq.fleet.simulate.plan_fleet`:
per-robot spread, a few axes that degrade in known ways) and measures every
axis every ``interval_days`` with the rig's random test
(:func:`drivefreq.measure.run_test`, the default sensors of ``drivefreq
measure``) at each level of ``levels_pct``, one recording per test. It
writes under ``out``::

    recordings/R01/base-2025-01-06-5pct.npz    one recording per test (small: 8 s at 500 Hz)
    manifest.csv                                one line per recording (drivefreq fleet's input)
    truth.csv                                   per axis: its physics, its degradation and its size

The seed fixes everything: the same seed gives the same files.
"""

from __future__ import annotations

import csv
import datetime as dt
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as v
from .._files import write_atomic
from ..errors import ParameterError
from ..fleet.simulate import SPREAD, SimulatedAxis, plan_fleet
from ..measure import Rig, run_test, write_recording
from .axes import resolve_axis
from .measure import default_sensors

__all__ = ["fleet_sim", "FleetSimJob", "SIM_AXES"]

#: The axis types of a simulated robot (its resonant axes).
SIM_AXES: tuple[str, ...] = ("base", "upper-arm", "forearm")
_FIRST_DATE = dt.date(2025, 1, 6)
_CHANNELS = {"input": "i_cmd", "output": "tach"}


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetSimJob:
    """What :func:`fleet_sim` wrote.

    Attributes
    ----------
    out, manifest, truth : Path
    axes : tuple of SimulatedAxis
    n_recordings : int
    """

    out: Path
    manifest: Path
    truth: Path
    axes: tuple[SimulatedAxis, ...]
    n_recordings: int

    def lines(self) -> list[str]:
        """What ``drivefreq fleet-sim`` prints."""
        degraded = [a for a in self.axes if a.degradation != "none"]
        return [
            f"wrote {self.n_recordings} recordings of {len(self.axes)} axes under {self.out / 'recordings'}",
            f"wrote {self.manifest} and {self.truth} ({len(degraded)} degraded axes: "
            + ", ".join(f"{a.robot} {a.axis.name} {a.degradation}" for a in degraded)
            + ")",
        ]


def _csv_bytes(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> bytes:
    import io

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue().encode("utf-8")


def fleet_sim(
    *,
    robots: int,
    out: str | Path,
    axes: Sequence[str] = SIM_AXES,
    measurements: int = 3,
    interval_days: int = 60,
    degraded: int | None = None,
    levels_pct: Sequence[float] = (5.0, 15.0),
    duration_s: float = 8.0,
    fs_hz: float = 500.0,
    nperseg: int = 512,
    f_max_hz: float = 100.0,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> FleetSimJob:
    """Simulate a fleet's recordings and write them with a manifest and the truth (module docstring).

    Parameters
    ----------
    robots : int
        Robots (>= 1); each has one axis of every type in *axes*.
    out : path
        The folder to write (created if missing; its parent must exist).
    axes : sequence of str
        Axis presets (two-inertia).
    measurements : int
        Measurements of every axis (>= 1), *interval_days* apart.
    degraded : int, optional
        Axes that degrade (default: 5 % of the axes, at least 1).
    levels_pct : sequence of float
        Random-excitation levels of each measurement, RMS in % of the
        current limit (one recording each; two or more let a clearance be told
        from a stiffness loss).
    duration_s, fs_hz, nperseg, f_max_hz : float, int
        The test (:func:`drivefreq.measure.run_test`); the manifest gives the
        FRF its ``nperseg`` and ``f_max_hz``: the FRF keeps the lines of the
        excitation band (above it an H1 estimate has no excitation power, and
        its leftovers — the band edge's roll-off — are not the drive's).
    seed : int
        Seeds the spread, the choice of degraded axes and every test.
    progress : callable, optional
        ``progress(done, total)`` over the recordings.

    Raises
    ------
    ParameterError
        A bad option (each named), an unknown or non-resonant axis.
    """
    root = Path(out)
    if root.exists() and not root.is_dir():
        raise ParameterError(f"out={str(out)!r} is a file; give a folder", parameter="out")
    n_meas = v.positive_int("measurements", measurements, minimum=1)
    days = v.positive_int("interval_days", interval_days, minimum=1)
    levels = sorted(v.positive(f"levels_pct[{i}]", x, unit="%") for i, x in enumerate(levels_pct))
    if not levels:
        raise ParameterError("levels_pct must name at least one level", parameter="levels_pct")
    types = [resolve_axis(name) for name in axes]
    n_axes = v.positive_int("robots", robots, minimum=1) * len(types)
    plan = plan_fleet(
        types,
        robots=robots,
        degraded=max(1, round(0.05 * n_axes)) if degraded is None else degraded,
        seed=seed,
        level_pct=levels[0],
        f_max_hz=f_max_hz,
    )
    if not root.parent.is_dir():
        raise ParameterError(f"out={str(out)!r}: folder {root.parent} does not exist", parameter="out")
    seeds = np.random.SeedSequence(int(seed)).spawn(len(plan))
    total, done = len(plan) * n_meas * len(levels), 0
    lines = []
    for sim, ss in zip(plan, seeds):
        folder = root / "recordings" / sim.robot
        folder.mkdir(parents=True, exist_ok=True)
        test_seeds = ss.generate_state(n_meas * len(levels))
        offset = int(sim.robot[1:]) % 7  # robots are measured on different days of the week
        for j in range(n_meas):
            date = (_FIRST_DATE + dt.timedelta(days=offset + j * days)).isoformat()
            rig = Rig(
                plant=sim.plant(j / (n_meas - 1) if n_meas > 1 else 0.0),
                sensors=default_sensors(sim.axis, structure="two-inertia"),
            )
            for i, level in enumerate(levels):
                test = run_test(
                    rig,
                    current_limit_a=sim.axis.current_limit_a,
                    amplitude_pct=level,
                    duration_s=duration_s,
                    fs_hz=fs_hz,
                    seed=int(test_seeds[j * len(levels) + i]),
                    f_max_hz=f_max_hz,
                    nperseg=nperseg,
                    metadata={"axis": sim.axis.name, "robot": sim.robot, "date": date},
                )
                name = f"{sim.axis.name}-{date}-{level:g}pct.npz"
                write_recording(test.recording, folder / name)
                lines.append(
                    [
                        sim.robot,
                        sim.axis.name,
                        date,
                        f"recordings/{sim.robot}/{name}",
                        "recording",
                        _CHANNELS["input"],
                        _CHANNELS["output"],
                        nperseg,
                        f"{f_max_hz:g}",
                    ]
                )
                done += 1
                if progress is not None:
                    progress(done, total)
    manifest = write_atomic(
        root / "manifest.csv",
        _csv_bytes(["robot", "axis", "date", "file", "kind", "input", "output", "nperseg", "f_max_hz"], lines),
    )
    params = list(SPREAD) + ["gear_ratio"]
    truth_rows = [
        [a.robot, a.axis.name, a.degradation, repr(a.size), a.size_unit]
        + [repr(float(getattr(a.model, p))) for p in params]
        for a in plan
    ]
    truth = write_atomic(
        root / "truth.csv", _csv_bytes(["robot", "axis", "degradation", "size", "size_unit"] + params, truth_rows)
    )
    return FleetSimJob(out=root, manifest=manifest, truth=truth, axes=plan, n_recordings=len(lines))
