"""The job behind ``drivefreq frf``: a recording file in, an FRF file out, its quality reported.

:func:`frf_to_file` reads the recording (``.csv``, ``.npz``, ``.mat``,
``.uff``, ``.unv``), estimates the FRF between two of its channels
(:func:`drivefreq.measure.frf_from_recording`: Welch or per-period; with a
``reference`` channel, the excitation of a closed-loop test, the
three-channel estimate) and writes it as FRF CSV (UFF58 for ``.uff``/``.unv``),
and on request the loop's sensitivity and complementary sensitivity; the
:class:`FrfJob` it returns says what was written (:meth:`~FrfJob.summary`)
and which channels have spikes or dropouts (:meth:`~FrfJob.notes`; they are
reported, never removed).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from .._files import check_outputs
from ..errors import ParameterError
from ..frf import FRF
from ..measure import Recording, RecordingFRF, frf_from_recording, read_recording, write_frf

__all__ = ["FrfJob", "frf_to_file", "frf_summary"]


def _excitation_band(frf: FRF) -> tuple[float, float] | None:
    """The excitation band of an FRF's measurement chain (a simulated test's), or None."""
    return None if frf.chain is None else frf.chain.excitation_band_hz


def frf_summary(path: str | Path, frf: FRF) -> str:
    """One line on an FRF file written: channels, lines, estimator, averages and median coherence.

    The coherence is the median over the excitation band when the FRF's
    measurement chain records one and the FRF reaches beyond it (lines outside carry
    noise only), with the median over all lines beside it.
    """
    what = frf.metadata.get("method", "")
    if frf.chain is not None and frf.chain.estimator == "three-channel":
        what = f"three-channel {what} (closed loop, reference {frf.metadata.get('reference_channel', 'r')})"
    extra = ""
    if frf.coherence is not None:
        overall = float(np.median(frf.coherence))
        extra = f", median coherence {overall:.3f}"
        band = _excitation_band(frf)
        if band is not None:
            inside = (frf.f_hz >= band[0]) & (frf.f_hz <= band[1])
            if np.any(inside) and not np.all(inside):
                extra = (
                    f", median coherence {float(np.median(frf.coherence[inside])):.3f} in the excitation band "
                    f"{band[0]:g}–{band[1]:g} Hz ({overall:.3f} over all lines)"
                )
    return (
        f"wrote {path}: {frf.input} → {frf.output}, {len(frf)} lines {frf.f_hz[0]:.6g}–{frf.f_hz[-1]:.6g} Hz, "
        f"{what} estimate from {frf.n_averages} averages{extra}"
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class FrfJob:
    """What :func:`frf_to_file` did.

    Attributes
    ----------
    result : RecordingFRF
        The estimate and the recording's quality report.
    recording : Recording
    source, out : Path
        The recording read and the FRF file written.
    loop_files : mapping of str to Path
        The loop-function files written, if asked for: ``sensitivity`` and/or
        ``complementary`` → the file.
    """

    result: RecordingFRF
    recording: Recording
    source: Path
    out: Path
    loop_files: Mapping[str, Path] = field(default_factory=dict)

    def notes(self) -> list[str]:
        """Spikes and dropouts: in full for the two channels used, in one line for the others."""
        rec = self.recording
        meta = self.result.frf.metadata
        used = {
            rec.split_sign(meta[f"{role}_channel"])[0]: role
            for role in ("reference", "input", "output")
            if f"{role}_channel" in meta
        }
        notes, others = [], []
        for cq in self.result.quality.channels:
            if cq.clean:
                continue
            if cq.name in used:
                notes.append(f"{self.source}: channel {cq.describe(rec.fs_hz)} (the {used[cq.name]}); not removed")
            else:
                others.append(cq.brief())
        if others:
            notes.append(
                f"{self.source}: channels not used here with spikes or dropouts: {'; '.join(others)}; not removed"
            )
        return notes

    def summary(self) -> str:
        """The line on the file written (:func:`frf_summary`), and one per loop-function file."""
        lines = [frf_summary(self.out, self.result.frf)]
        for which, path in self.loop_files.items():
            frf = getattr(self.result.loop, which)
            lines.append(
                f"wrote {path}: {which} {'S' if which == 'sensitivity' else 'T'} {frf.input} → "
                f"{frf.output}, {len(frf)} lines {frf.f_hz[0]:.6g}–{frf.f_hz[-1]:.6g} Hz"
            )
        return "\n".join(lines)


def frf_to_file(
    recording: str | Path,
    *,
    out: str | Path,
    input: str,
    output: str,
    input_quantity: str | None = None,
    output_quantity: str | None = None,
    fs_hz: float | None = None,
    reference: str | None = None,
    reference_quantity: str | None = None,
    sensitivity_out: str | Path | None = None,
    complementary_out: str | Path | None = None,
    period_samples: int | None = None,
    drop_periods: int = 0,
    nperseg: int = 4096,
    estimator: Literal["H1", "H2", "Hv"] = "H1",
    f_lo_hz: float | None = None,
    f_hi_hz: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> FrfJob:
    """Estimate the FRF *input* → *output* of a *recording* file and write it to *out*.

    *out* (FRF CSV; UFF58 for ``.uff``/``.unv``) is checked before the work
    and is never the recording. *fs_hz* gives (or checks) the recording's
    sample rate (:func:`drivefreq.measure.read_recording`). With a
    *reference* channel the FRF is the closed-loop three-channel estimate,
    and *sensitivity_out*/*complementary_out* (either or both) receive the
    loop's S and T; the other options are those of
    :func:`drivefreq.measure.frf_from_recording`.

    Raises
    ------
    ParameterError
        A bad option or output path (the recording is never written over,
        the output files are different files); a loop-function file without
        a reference.
    DataError
        An unreadable recording, an unknown channel, a channel without a
        stated quantity, a record that is not a whole number of periods.
    """
    source = Path(recording)
    check_outputs(
        {"out": out, "sensitivity_out": sensitivity_out, "complementary_out": complementary_out}, inputs=[source]
    )
    loop = sensitivity_out is not None or complementary_out is not None
    if loop and reference is None:
        name = "sensitivity_out" if sensitivity_out is not None else "complementary_out"
        raise ParameterError(
            f"{name} needs a reference channel: S and T come from a closed-loop test's excitation (reference)",
            parameter=name,
        )
    rec = read_recording(source, fs_hz=fs_hz)
    result = frf_from_recording(
        rec,
        input=input,
        output=output,
        input_quantity=input_quantity,
        output_quantity=output_quantity,
        reference=reference,
        reference_quantity=reference_quantity,
        loop_functions=loop,
        period_samples=period_samples,
        drop_periods=drop_periods,
        nperseg=nperseg,
        estimator=estimator,
        f_lo_hz=f_lo_hz,
        f_hi_hz=f_hi_hz,
        progress=progress,
    )
    written = write_frf(result.frf, out, inputs=[source])
    loop_files = {}
    for which, path in (("sensitivity", sensitivity_out), ("complementary", complementary_out)):
        if path is not None:
            loop_files[which] = write_frf(getattr(result.loop, which), path, inputs=[source, written])
    return FrfJob(result=result, recording=rec, source=source, out=written, loop_files=loop_files)
