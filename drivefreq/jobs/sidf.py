"""The job behind ``drivefreq sidf``: the describing function ``G(jω; a)`` of an axis's nonlinear drive.

:func:`sidf_map` computes the map at log-spaced frequencies
(:func:`drivefreq.nonlinear.describing_function_map`, paper Fig. 9) of the
open-loop drive (current command) or the velocity servo (velocity
command); the :class:`SidfJob` gives the JSON document of ``drivefreq sidf
--json`` (:meth:`~SidfJob.as_dict`, schema in docs/json.md) and the table the
command prints (:meth:`~SidfJob.lines`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _validate as v
from ..nonlinear import DescribingFunctionMap, describing_function_map
from ._json import strict_json
from .axes import nonlinear_model
from .defaults import DEFAULT_DESCRIBING, DESCRIBING_BAND

#: Frequencies the text table shows at most (``--json`` has them all).
TABLE_FREQUENCIES = 9

__all__ = ["SidfJob", "sidf_map", "TABLE_FREQUENCIES"]


@dataclass(frozen=True, kw_only=True, eq=False)
class SidfJob:
    """What :func:`sidf_map` computed.

    Attributes
    ----------
    axis : str
        The axis name.
    map : DescribingFunctionMap
        Of the velocity servo (``map.closed_loop``) or of the open-loop drive.
    """

    axis: str
    map: DescribingFunctionMap

    def json(self) -> str:
        """:meth:`as_dict` as the strict JSON text ``--json`` prints."""
        return strict_json(self.as_dict())

    def as_dict(self) -> dict[str, Any]:
        """The JSON document of ``drivefreq sidf --json``."""
        return {"axis": self.axis, **self.map.to_dict()}

    def lines(self) -> list[str]:
        """The table ``drivefreq sidf`` prints: magnitude/phase at up to :data:`TABLE_FREQUENCIES` frequencies.

        When the map has more, the table says how many of them it shows.
        """
        dfm = self.map
        f = dfm.f_hz
        loop = "velocity servo, velocity-command input" if dfm.closed_loop else "open-loop drive, current-command input"
        out = [
            f"axis {self.axis}: describing function G(jw; a) by {dfm.method} ({loop}), "
            f"{dfm.output} per {dfm.input} [{dfm.unit}]"
        ]
        picks = np.unique(np.linspace(0, f.size - 1, min(f.size, TABLE_FREQUENCIES)).round().astype(int))
        out.append("  a %     " + "".join(f"{f[j]:>14.3g}" for j in picks) + "   (Hz)")
        for i, a in enumerate(dfm.amplitudes_pct):
            cells = []
            for j in picks:
                mag, ph = dfm.mag_db[i, j], dfm.phase_deg[i, j]
                cells.append(f"{mag:7.1f}/{ph:5.0f}" if np.isfinite(mag) else f"{'stuck':>13}")
            out.append(f"  {a:<8g}" + "".join(f"{c:>14}" for c in cells))
        subset = (
            ""
            if picks.size == f.size
            else f"; {picks.size} of the {f.size} frequencies, evenly spread — --json gives all"
        )
        out.append(f"  (magnitude dB / phase deg{subset})")
        if dfm.thd is not None:
            worst = np.nanmax(dfm.thd, axis=1)
            out.append(
                "  max distortion: " + ", ".join(f"{a:g} %: {100 * w:.1f} %" for a, w in zip(dfm.amplitudes_pct, worst))
            )
        return out


def sidf_map(
    axis: str,
    *,
    amplitudes_pct: Sequence[float] = DEFAULT_DESCRIBING["amplitudes_pct"],
    method: Literal["balance", "simulate"] = "balance",
    closed_loop: bool = False,
    f_min_hz: float = DESCRIBING_BAND["f_min_hz"],
    f_max_hz: float = DESCRIBING_BAND["f_max_hz"],
    n_freq: int = DESCRIBING_BAND["n_freq"],
    progress: Callable[[int, int], None] | None = None,
) -> SidfJob:
    """``G(jω; a)`` of the nonlinear preset of *axis* at *n_freq* log-spaced frequencies *f_min_hz*–*f_max_hz*.

    Parameters
    ----------
    axis : str
        An axis with a nonlinear preset (:func:`.nonlinear_model`).
    amplitudes_pct : sequence of float
        Input amplitudes, % of the current limit (each > 0).
    method : {"balance", "simulate"}
        Harmonic balance (fast) or sine-dwell simulation (also the distortion).
    closed_loop : bool
        The velocity servo (velocity-command input) instead of the open-loop drive.
    f_min_hz, f_max_hz : float
        The band, Hz (``0 < f_min_hz < f_max_hz``); default the report's,
        :data:`~drivefreq.jobs.defaults.DESCRIBING_BAND` (9.55–159 Hz).
    n_freq : int
        Frequencies (>= 2); default the report's (30); frequencies ×
        amplitudes at most :data:`drivefreq._validate.MAX_MAP_POINTS` (docs/limits.md).
    progress : callable, optional
        ``progress(done, total)`` of the sine-dwell simulation (the balance is quick).

    Raises
    ------
    ParameterError
        A bad option; an axis without a nonlinear preset.
    """
    v.band_hz("f_min_hz", f_min_hz, "f_max_hz", f_max_hz, zero_ok=False)
    n = v.positive_int("n_freq", n_freq, minimum=2)
    amplitudes_pct = list(amplitudes_pct)
    v.at_most(
        "n_freq",
        n * max(len(amplitudes_pct), 1),
        v.MAX_MAP_POINTS,
        what=f"the points of the map, n_freq × amplitudes_pct ({n} × {len(amplitudes_pct)})",
    )
    model = nonlinear_model(axis, closed_loop=closed_loop)
    f = np.logspace(math.log10(f_min_hz), math.log10(f_max_hz), n)
    # the map reports the fraction done; only the sine-dwell simulation is long enough for a bar
    fraction = None if progress is None or method != "simulate" else (lambda x: progress(int(x * 1000), 1000))
    dfm = describing_function_map(model, f, amplitudes_pct, method=method, progress=fraction)
    return SidfJob(axis=axis, map=dfm)
