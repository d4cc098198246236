"""The plant of the velocity loop as the analysis sees it (private).

:class:`Plant` wraps what the user gives — a model with
``frequency_response(f_hz, output=, input=)``, a :class:`~drivefreq.Rational`
or a measured :class:`~drivefreq.FRF` from current to a rotational velocity —
checks it, and answers the response on a grid: exact for a model or a
rational, at (or interpolated between) the lines of a measurement.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import _validate as v
from .. import quantities
from ..errors import ParameterError
from ..frf import FRF
from ..lti import Rational

__all__: list[str] = []

#: Model grid: 0.01 Hz – 10 kHz, 200 lines per decade (a drive's velocity loop
#: crosses over at 1–500 Hz; a 0.1–1 ms servo delay puts the phase crossover
#: at 250–2500 Hz; 200/decade resolves crossings 1.2 % apart).
DEFAULT_F_HZ = np.logspace(-2.0, 4.0, 1201)
DEFAULT_F_HZ.setflags(write=False)


class Plant:
    """The plant as the loop sees it: a response on a grid, exact (model) or at measured lines."""

    def __init__(self, plant: Any, *, output: str) -> None:
        self.lines: FRF | None = None
        self.exact: Callable[[np.ndarray], np.ndarray] | None = None
        if isinstance(plant, FRF):
            if plant.input != "current" or quantities.unit(plant.output) != "rad/s":
                raise ParameterError(
                    f"the velocity loop needs an FRF from current to a rotational velocity "
                    f"(rad/s per A), got {plant.input} → {plant.output}; convert angles with "
                    ".to_output('…-velocity')"
                )
            if len(plant) < 2:
                raise ParameterError(f"the FRF has {len(plant)} line; the loop analysis needs at least 2")
            self.lines, self.output, self.kind = plant, plant.output, "measurement"
            self.label = f"measured {plant.input} → {plant.output} ({len(plant)} lines)"
        elif isinstance(plant, Rational):
            self.exact, self.output, self.kind = plant.response, output, "transfer function"
            self.label = f"transfer function, current → {output}"
        elif callable(getattr(plant, "frequency_response", None)) and hasattr(plant, "inputs"):
            if "current" not in plant.inputs:
                raise ParameterError(
                    f"the {getattr(plant, 'structure', 'given')} model has no current input "
                    f"(inputs {', '.join(plant.inputs)}); the velocity loop drives current"
                )
            if quantities.unit(quantities.check_output(output)) != "rad/s":
                raise ParameterError(
                    f"output={output!r} is not a rotational velocity; the velocity loop feeds "
                    "back a velocity in rad/s (motor-velocity, load-velocity)"
                )
            self.exact = lambda f: plant.frequency_response(f, output=output, input="current").h
            self.output, self.kind = output, "model"
            self.label = f"model {getattr(plant, 'structure', type(plant).__name__)}, current → {output}"
        elif type(plant).__module__.split(".")[0] == "control":
            raise ParameterError(
                f"plant is a python-control {type(plant).__name__}: convert it with "
                "drivefreq.Rational.from_control(sys) or drivefreq.FRF.from_lti(sys, f_hz, ...)"
            )
        else:
            hint = " (for a fit, pass its .model)" if hasattr(plant, "model") else ""
            raise ParameterError(
                f"plant must be a model with frequency_response(f_hz, output=, input=), a "
                f"Rational or an FRF, got {type(plant).__name__}{hint}"
            )

    def grid(self, f_hz: Any) -> np.ndarray:
        if self.lines is not None:
            if f_hz is not None:
                raise ParameterError(
                    "f_hz is for models: a measured FRF is analysed at its own lines (select them with FRF.between)"
                )
            return self.lines.f_hz
        if f_hz is None:
            return DEFAULT_F_HZ
        f = v.frequencies_hz("f_hz", f_hz)
        if f.size < 3 or np.any(np.diff(f) <= 0) or f[0] <= 0:
            raise ParameterError("f_hz must hold at least 3 strictly increasing frequencies > 0 Hz")
        return f

    def response(self, f: np.ndarray) -> np.ndarray:
        """P at *f*: exact for a model, interpolated (log magnitude and unwrapped phase in ln f) for lines."""
        if self.exact is not None:
            return self.exact(f)
        frf = self.lines
        assert frf is not None
        lo, hi = frf.f_hz[0], frf.f_hz[-1]
        if np.any((f < lo) | (f > hi)):
            raise ParameterError(
                f"frequency {float(f[(f < lo) | (f > hi)][0]):g} Hz lies outside the measured lines {lo:g}–{hi:g} Hz"
            )
        if np.array_equal(f, frf.f_hz):
            return frf.h
        x = np.log(frf.f_hz)
        with np.errstate(divide="ignore"):
            mag = np.interp(np.log(f), x, np.log(np.abs(frf.h)))
        phase = np.interp(np.log(f), x, np.unwrap(np.angle(frf.h)))
        return np.exp(mag + 1j * phase)
