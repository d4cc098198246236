"""The embedded defaults of the main job: the simulated test and the describing-function map.

:func:`default_measurement` is the "measurement" of ``drivefreq bode``
without ``--data`` (:data:`DEFAULT_TEST`); :func:`default_describing` the
map of section 5 (:data:`DEFAULT_DESCRIBING`). Both are pure functions of
the axis (and the seed), so they can run in any process.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..frf import FRF
from ..measure import Rig, random_noise, recording_chain, welch_frf
from ..models import Axis
from ..nonlinear import describing_function_map
from .axes import nonlinear_preset
from .measure import default_sensors

__all__ = [
    "DEFAULT_TEST",
    "DEFAULT_DESCRIBING",
    "DESCRIBING_BAND",
    "default_measurement",
    "default_describing",
    "measure_level",
    "measure_levels",
    "level_seeds",
    "measurement_of",
]

#: The embedded default measurement (all values chosen, see the notes):
#: band-limited white current, 0–50 Hz (the paper's model validity range), at
#: 5 % RMS of the current limit — the nonlinear preset's nominal level, where
#: its random-input equivalent is the linear preset — and at 20 %, where
#: Coulomb friction has faded and the spring has stiffened, so that the two
#: FRFs differ as the paper's measurements at several levels do; 30 s each
#: at 2 kHz, Welch H1 with 4096-sample Hann segments (0.49 Hz lines, about 28
#: averages with half overlap); the rig's default sensors (measurement noise
#: on tachometer and accelerometer).
DEFAULT_TEST: dict[str, Any] = {
    "levels_pct": (5.0, 20.0),
    "duration_s": 30.0,
    "fs_hz": 2000.0,
    "f_lo_hz": 0.0,
    "f_hi_hz": 50.0,
    "nperseg": 4096,
    "outputs": ("motor-velocity", "load-angle"),
}

#: The band of every describing-function map by default — section 5 of the
#: report and ``drivefreq sidf``: the paper's Fig. 9, 60–1000 rad/s
#: (9.55–159 Hz), at 30 log-spaced frequencies.
DESCRIBING_BAND: dict[str, Any] = {"f_min_hz": 60.0 / (2 * np.pi), "f_max_hz": 1000.0 / (2 * np.pi), "n_freq": 30}

#: The describing-function map of section 5 (chosen to follow the paper's
#: Fig. 9): the velocity servo driven by sines of 3, 10, 30 and 100 % of the
#: current limit over :data:`DESCRIBING_BAND`, by sine-dwell simulation so
#: that the distortion is known.
DEFAULT_DESCRIBING: dict[str, Any] = {
    "amplitudes_pct": (3.0, 10.0, 30.0, 100.0),
    "f_hz": tuple(
        np.logspace(
            np.log10(DESCRIBING_BAND["f_min_hz"]), np.log10(DESCRIBING_BAND["f_max_hz"]), DESCRIBING_BAND["n_freq"]
        )
    ),
    "method": "simulate",
}


def _truth(axis: Axis) -> tuple[Any, str]:
    """The truth plant of the default measurement and its description: the nonlinear drive, else the model."""
    nl = nonlinear_preset(axis)
    if nl is not None:
        return nl.drive, "nonlinear drive (" + nl.description + ")"
    return axis.model, f"linear {axis.model.structure} model"


def measure_level(
    axis: Axis, level_pct: float, seeds: tuple[Any, Any], *, progress: Callable[[int, int], None] | None = None
) -> list[FRF]:
    """One level of the default measurement: the FRFs of :data:`DEFAULT_TEST` at *level_pct* % RMS.

    *seeds* are the ``SeedSequence`` s of the excitation and of the sensor
    noise (:func:`level_seeds`).
    """
    t = DEFAULT_TEST
    fs = float(t["fs_hz"])
    n = int(round(t["duration_s"] * fs))
    plant, truth = _truth(axis)
    rig = Rig(plant=plant, sensors=default_sensors(axis, structure="two-inertia"))
    exc = random_noise(
        fs_hz=fs,
        n_samples=n,
        f_lo_hz=t["f_lo_hz"],
        f_hi_hz=t["f_hi_hz"],
        rng=np.random.default_rng(seeds[0]),
        amplitude_pct=level_pct,
        current_limit_a=axis.current_limit_a,
    )
    rec = rig.run(exc, rng=np.random.default_rng(seeds[1]), progress=progress)
    u = rec.channel(rig.command_name)
    frfs = []
    for sensor in rig.sensors:
        if sensor.quantity not in t["outputs"]:
            continue
        # provenance; the chain (the rig's hold, the excitation's level and band, the sensor's dynamics) comes
        # with the recording
        meta = {
            "source": "simulated test",
            "label": "simulated test",
            "truth": truth,
            "axis": axis.name,
            "excitation": "random",
            "duration_s": repr(float(t["duration_s"])),
            "sensor": sensor.name,
        }
        frfs.append(
            welch_frf(
                u,
                rec.channel(sensor.name),
                fs_hz=fs,
                nperseg=int(t["nperseg"]),
                f_hi_hz=t["f_hi_hz"],
                output=sensor.quantity,
                metadata=meta,
                chain=recording_chain(rec, rig.command_name, sensor.name),
            )
        )
    return frfs


def level_seeds(seed: int) -> list[tuple[Any, Any]]:
    """(excitation, noise) ``SeedSequence`` pairs of the default levels, spawned from *seed*."""
    levels = DEFAULT_TEST["levels_pct"]
    seeds = np.random.SeedSequence(int(seed)).spawn(2 * len(levels))
    return [(seeds[2 * k], seeds[2 * k + 1]) for k in range(len(levels))]


def _measurement_note(axis: Axis, seed: int) -> str:
    t = DEFAULT_TEST
    return (
        f"Default measurement (no --data): simulated random-excitation test of the {_truth(axis)[1]}; "
        f"band-limited white current {t['f_lo_hz']:g}–{t['f_hi_hz']:g} Hz at "
        f"{' and '.join(f'{x:g} %' for x in t['levels_pct'])} RMS of the current limit "
        f"({axis.current_limit_a:g} A), "
        f"{t['duration_s']:g} s each at {t['fs_hz']:g} Hz, Welch H1 with {t['nperseg']}-sample Hann segments; "
        f"seed {seed}."
    )


def measurement_of(axis: Axis, seed: int, frfs: list[FRF]) -> tuple[list[FRF], str]:
    """The default measurement from the FRFs of all its levels (any order): sorted by output and level, with its note."""
    outputs = DEFAULT_TEST["outputs"]
    ordered = sorted(frfs, key=lambda f: (outputs.index(f.output), f.amplitude_pct))
    return ordered, _measurement_note(axis, seed)


def measure_levels(
    axis: Axis, seed: int, indices: Sequence[int], *, progress: Callable[[int, int], None] | None = None
) -> list[FRF]:
    """The FRFs of the levels ``DEFAULT_TEST["levels_pct"][k]`` for *k* in *indices*, each with its own seeds.

    A level's data depend only on *seed* and the level, so the levels can be
    measured in any process and in any order (:func:`measurement_of` puts
    them together); *progress* runs over the levels asked for.
    """
    levels, pairs = DEFAULT_TEST["levels_pct"], level_seeds(seed)
    n = int(round(DEFAULT_TEST["duration_s"] * float(DEFAULT_TEST["fs_hz"])))
    frfs: list[FRF] = []
    for j, k in enumerate(indices):
        sub = (
            None
            if progress is None
            else (lambda d, tot, j=j: progress(j * n + int(d * n / max(tot, 1)), len(indices) * n))
        )
        frfs += measure_level(axis, levels[k], pairs[k], progress=sub)
    return frfs


def default_measurement(
    axis: Axis,
    *,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[FRF], str]:
    """The embedded default "measurement" of *axis* (:data:`DEFAULT_TEST`) and a note on what it is.

    The truth plant is the axis's nonlinear drive when it has a nonlinear
    preset (:func:`drivefreq.nonlinear.get_nonlinear_axis`), else its linear
    model. Each level gets its own two seeds (excitation, sensor noise),
    spawned from *seed* (``numpy.random.SeedSequence``), so the result
    depends only on *seed* (:func:`measure_levels` measures any subset of
    the levels alike).
    """
    levels = range(len(DEFAULT_TEST["levels_pct"]))
    return measurement_of(axis, seed, measure_levels(axis, seed, levels, progress=progress))


def default_describing(axis: Axis, *, progress: Callable[[int, int], None] | None = None) -> tuple[Any, Any, str]:
    """``(map, nonlinear drive, description)`` of section 5 for *axis* (:data:`DEFAULT_DESCRIBING`), or Nones."""
    nl = nonlinear_preset(axis)
    if nl is None:
        return None, None, ""
    d = DEFAULT_DESCRIBING
    frac = None if progress is None else (lambda x: progress(int(round(1000 * x)), 1000))
    dfmap = describing_function_map(
        nl.servo, np.asarray(d["f_hz"]), list(d["amplitudes_pct"]), method=d["method"], progress=frac
    )
    return dfmap, nl.drive, f"{nl.description} ({nl.source})"
