"""The ``drivefreq`` command line (the only module that imports click).

Each command parses its options, calls one job of :mod:`drivefreq.jobs` and
prints what the job's result says. An option's Python name is the job's
parameter name, so the library's errors, which name parameters
(:mod:`drivefreq.errors`), are reported under the options the user typed:
``fs_hz=0.0 must be …`` becomes ``--fs-hz=0.0 must be …``.

Exit codes: 0 success, 1 a computation failed, 2 bad input (unknown axis, bad
file, bad option), 130 interrupted (Ctrl-C; SIGTERM 143, SIGHUP 129: see
:mod:`drivefreq.__main__` and docs/limits.md). Errors are one line on
stderr, never a traceback; set ``DRIVEFREQ_DEBUG=1`` to see the traceback
of an unexpected internal error.
"""

from __future__ import annotations

import os
import re
import shlex
import sys
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import click

from . import jobs
from ._version import __version__
from .errors import DataError, DrivefreqError, FitError, ParameterError

__all__ = ["main", "cli"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


# ----------------------------------------------------------------- helpers
def _show(result: Any, as_json: bool = False) -> None:
    """A job's result: its JSON document (``json()``) or its text (``lines()``)."""
    click.echo(result.json() if as_json else "\n".join(result.lines()))


class _Progress:
    """A progress callback ``(done, total)`` for library functions.

    Draws a click progress bar on stderr only when stderr is a terminal and
    ``--quiet`` is off; otherwise it does nothing. Use as a context manager::

        with _progress(ctx, "simulating") as cb:
            result = compute(..., progress=cb)
    """

    def __init__(self, label: str, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled
        self._bar: Any = None
        self._done = 0

    def __enter__(self) -> _Progress:
        return self

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        if self._bar is None:
            self._bar = click.progressbar(length=total, label=self.label, file=sys.stderr)
            self._bar.__enter__()
        step = max(0, min(done, total) - self._done)
        if step:
            self._bar.update(step)
            self._done += step

    def __exit__(self, *exc: Any) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)
            self._bar = None


def _is_quiet(ctx: click.Context | None) -> bool:
    """True when --quiet was given."""
    return bool(ctx and ctx.find_root().obj and ctx.find_root().obj.get("quiet"))


def _progress(ctx: click.Context | None, label: str) -> _Progress:
    """A progress callback that is live only on a terminal and without --quiet."""
    return _Progress(label, enabled=not _is_quiet(ctx) and sys.stderr.isatty())


def _typed(message: str, names: Mapping[str, str]) -> str:
    """*message* with the parameter names in *names* replaced by their options (rule in :mod:`drivefreq.errors`).

    A snake_case name is replaced wherever it stands as a word; a plain word
    (``output``, ``seed``) only as ``output=…`` or ``output[…]``; the entry
    ``fixed[torque_constant]=…`` of a ``NAME=VALUE`` option as
    ``--fix torque_constant=…``.
    """
    if not names:
        return message
    # an entry of a NAME=VALUE option, ``fixed[torque_constant]=nan``, is typed ``--fix torque_constant=nan``
    entries = "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True))
    message = re.sub(
        rf"(?<![\w.-])({entries})\[([A-Za-z_]\w*)\]=", lambda m: f"{names[m.group(1)]} {m.group(2)}=", message
    )
    alternatives = [
        re.escape(n) + (r"(?![\w-])" if "_" in n else r"(?=[=\[])") for n in sorted(names, key=len, reverse=True)
    ]
    return re.sub(rf"(?<![\w.-])(?:{'|'.join(alternatives)})", lambda m: names[m.group(0)], message)


class _Interrupted(BaseException):
    """Ctrl-C in a command, past click (which would print an empty line and call it Abort): exit 130."""


class _Command(click.Command):
    """A command whose errors about parameters name its options as typed (module docstring)."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise _Interrupted from None
        except (ParameterError, DataError) as exc:
            if isinstance(exc, DataError) and exc.parameter is None:  # about the data alone
                raise
            names = {p.name: p.opts[0] for p in self.params if isinstance(p, click.Option) and p.name}
            raise exc.reworded(_typed(str(exc), names)) from None


class _Group(click.Group):
    command_class = _Command


class _Percentages(click.ParamType):
    """``3,10,30,100``: percentages separated by commas (their rules are the library's)."""

    name = "a,b,..."

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[float, ...]:
        out = []
        for part in value.split(","):
            try:
                out.append(float(part))
            except ValueError:
                self.fail(
                    f"{value!r}: {part.strip()!r} is not a number; give percentages of the current limit "
                    "separated by commas, e.g. 3,10,30,100",
                    param,
                    ctx,
                )
        return tuple(out)


class _Assignment(click.ParamType):
    """``NAME=VALUE`` with a number VALUE."""

    name = "NAME=VALUE"

    def convert(self, value: Any, param: Any, ctx: Any) -> tuple[str, float]:
        name, eq, text = value.partition("=")
        if not eq or not name.strip():
            self.fail(f"{value!r} must be NAME=VALUE (e.g. --fix torque_constant=0.985)", param, ctx)
        try:
            return name.strip(), float(text)
        except ValueError:
            self.fail(f"{value!r}: {text.strip()!r} is not a number", param, ctx)


def _once(pairs: tuple[tuple[str, float], ...], option: str) -> dict[str, float]:
    """``NAME=VALUE`` options as a mapping; a NAME given twice is a usage error (not the last one silently)."""
    out: dict[str, float] = {}
    for name, value in pairs:
        if name in out:
            raise click.BadParameter(
                f"{name} is given twice ({out[name]:g} and {value:g}); give each parameter once",
                param_hint=f"'{option}'",
            )
        out[name] = value
    return out


def _command_line(ctx: click.Context) -> str:
    argv = (ctx.find_root().obj or {}).get("argv")
    return "drivefreq " + shlex.join(argv) if argv is not None else "drivefreq"


#: An output file as typed (a string: ``o.csv/`` keeps its slash, which names a directory; the jobs check outputs).
_OUTPUT = click.Path()
axis_option = click.option("--axis", required=True, help="Axis name (see `drivefreq axes`).")
axes_file_option = click.option(
    "--axes-file",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="TOML or JSON file with user-defined axes ([axes.NAME] tables; docs/cli.md).",
)
json_option = click.option("--json", "as_json", is_flag=True, help="Print one JSON object (schema in docs/json.md).")


def frf_file_options(what: str) -> Any:
    """--input-quantity, --output-quantity, --record and --n-averages: how to read the FRF files *what* names."""

    def wrap(f: Any) -> Any:
        f = click.option(
            "--n-averages",
            type=int,
            default=None,
            help=f"Averages behind the coherence of FRFs in {what} that do not say it (a drive tool's "
            "magnitude/phase CSV): the uncertainty follows from the two.",
        )(f)
        f = click.option(
            "--record", type=int, default=None, help=f"Which FRF of a UFF file ({what}) with several, counted from 1."
        )(f)
        f = click.option(
            "--output-quantity",
            default=None,
            help=f"Output quantity of the FRFs in {what}, e.g. motor-velocity: required for a "
            "magnitude/phase CSV, fills in what a UFF file leaves open, must agree with an "
            "FRF CSV's header.",
        )(f)
        f = click.option(
            "--input-quantity",
            default=None,
            help=f"Input quantity of the FRFs in {what}, e.g. current (as --output-quantity).",
        )(f)
        return f

    return wrap


# ----------------------------------------------------------------- commands
@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "--version", prog_name="drivefreq")
@click.option("--quiet", "-q", is_flag=True, help="Print only results and errors (no progress, no notes).")
@click.pass_context
def cli(ctx: click.Context, quiet: bool) -> None:
    """drivefreq — frequency-domain analysis of robot servo drives.

    Physical models after Good, Sweet & Strobel (1985), simulated and real
    FRFs, describing functions, and the model-vs-measurement loop. SI units;
    frequencies in Hz.
    """
    ctx.ensure_object(dict)
    ctx.obj["quiet"] = quiet


@cli.command("axes")
@axes_file_option
def axes_cmd(axes_file: Path | None) -> None:
    """List the axis presets (and user axes from --axes-file), one line each."""
    click.echo("\n".join(jobs.axis_lines(axes_file)))


@cli.command("model")
@axis_option
@click.option(
    "--model",
    type=click.Choice(["two-inertia", "four-dof", "sway-yaw"]),
    default=None,
    help="Model structure; default: the axis's own (two-inertia or first-order).",
)
@json_option
@axes_file_option
def model_cmd(axis: str, model: jobs.axes.Structure | None, as_json: bool, axes_file: Path | None) -> None:
    """Parameters, factored transfer functions, DC gains and modes of an axis."""
    _show(jobs.model_summary(jobs.resolve_axis(axis, axes_file=axes_file), model=model), as_json)


@cli.command("bode")
@axis_option
@click.option(
    "--out",
    type=_OUTPUT,
    default=None,
    help="HTML report file to write; default drivefreq-<axis>.html in the current directory. "
    "Replaced atomically; never one of the --data files.",
)
@click.option(
    "--data",
    multiple=True,
    type=click.Path(path_type=Path, dir_okay=False),
    help="Measured FRF file: FRF CSV (f_hz in Hz, complex h in SI units of output per input; see "
    "docs/file-formats.md), magnitude/phase CSV (with --input-quantity/--output-quantity) or UFF58 (.uff, .unv; "
    "docs/file-formats.md). Repeatable. Without --data the report uses a simulated "
    "random-excitation test.",
)
@frf_file_options("--data")
@click.option(
    "--model",
    type=click.Choice(["two-inertia", "first-order", "four-dof"]),
    default=None,
    help="Model structure to report on and compare: the axis's own (default), its "
    "rigid first-order approximation, or the four-DOF drive + forearm model.",
)
@click.option(
    "--effect",
    "effects",
    multiple=True,
    metavar="NAME:key=value,...",
    help="Add a linear effect to the model, e.g. structural-mode:f_hz=14,zeta=0.04 (f_hz in Hz), "
    "time-delay:delay_s=0.002 (s), current-loop-lag:fc_hz=200 (Hz). Repeatable.",
)
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="Seed (integer >= 0) of the simulated default measurement; same seed, same report.",
)
@click.option(
    "--no-ladder",
    "refine",
    flag_value=False,
    default=True,
    help="Fit once and rank the suggestions. Default: the model ladder (add the top suggestion, refit, "
    "repeat until within noise or nothing earns its place).",
)
@click.option(
    "--ladder",
    "refine",
    flag_value=True,
    hidden=True,
    help="The default since the ladder became it; accepted so that old scripts run.",
)
@click.option("--open", "open_browser", is_flag=True, help="Open the report in the web browser when done.")
@click.option("--verbose", "-v", is_flag=True, help="Print the time of each stage in seconds (stderr).")
@click.option(
    "--processes",
    type=click.Choice(["auto", "1", "2"]),
    default="auto",
    show_default=True,
    help="Processes for the job: 2 runs independent parts in a second process, 1 runs all here, "
    "auto uses a second process when a core is free for it now (the tasks runnable at this instant; "
    "the 1-minute load average where the platform does not say). The report "
    "is the same either way.",
)
@axes_file_option
@click.pass_context
def bode_cmd(
    ctx: click.Context,
    axis: str,
    axes_file: Path | None,
    open_browser: bool,
    verbose: bool,
    processes: str,
    **options: Any,
) -> None:
    """Write the self-contained HTML Bode report of an axis.

    Model vs measurement (magnitude, phase in degrees, coherence; frequency in
    Hz), where and why the model fails, describing functions, structural
    modes, parameters and provenance. Prints the report's path at the end.
    """
    t_start = time.perf_counter()

    def on_stage(st: jobs.StageTime) -> None:
        click.echo(f"  {st.name:<32} {st.seconds:6.2f} s", err=True)

    timer = jobs.StageTimer(on_stage=on_stage if verbose else None)
    parallel: dict[str, bool | Literal["auto"]] = {"auto": "auto", "1": False, "2": True}
    job = jobs.bode_to_file(
        jobs.resolve_axis(axis, axes_file=axes_file),
        axes_file=axes_file,
        command=_command_line(ctx),
        timer=timer,
        parallel=parallel[processes],
        progress=lambda label: _progress(ctx, label),
        **options,
    )
    if verbose:
        click.echo(f"  {'total':<32} {time.perf_counter() - t_start:6.2f} s", err=True)
    click.echo(str(job.path))
    if open_browser and job.path is not None:  # (bode_to_file always sets it)
        import webbrowser

        webbrowser.open(job.path.resolve().as_uri())
    if job.failures:
        raise FitError(f"{job.failures[0]} (the report {job.path} was written without the sections it feeds)")


@cli.command("compare")
@click.argument("frf_files", nargs=-1, required=True, type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "--model",
    type=click.Choice(["two-inertia", "first-order", "four-dof"]),
    default=None,
    help="Model structure to fit; default the axis's own (--axis), else two-inertia.",
)
@click.option(
    "--axis",
    default=None,
    help="The axis measured (see `drivefreq axes`): holds its torque constant and gear ratio (absolute "
    "parameters), sizes nonlinear effects with its current limit, tries its four-DOF model.",
)
@click.option(
    "--current-limit-a",
    type=float,
    default=None,
    help="Current limit in A that the FRFs' amplitude_pct refers to (nonlinear effects in N·m, rad, A); "
    "default: the axis's, else the files' metadata, else sizes relative to the limit.",
)
@click.option(
    "--add",
    multiple=True,
    metavar="EFFECT[:key=value,...]",
    help="Add an effect (structural-mode, time-delay, current-loop-lag, coulomb-friction, "
    "stiffening-spring, current-limit, backlash); given keys are start values. Repeatable.",
)
@click.option(
    "--fix",
    "fixed",
    multiple=True,
    type=_Assignment(),
    help="Hold a parameter at a value, e.g. a known torque_constant (fixes the scale). Repeatable.",
)
@click.option(
    "--no-ladder",
    "refine",
    flag_value=False,
    default=True,
    help="One step: fit, rank the suggestions. Default: add the top suggestion, refit, repeat until "
    "within noise or nothing earns its place.",
)
@click.option(
    "--ladder",
    "refine",
    flag_value=True,
    hidden=True,
    help="The default since the ladder became it; accepted so that old scripts run.",
)
@json_option
@click.option("--out", type=_OUTPUT, default=None, help="Write an HTML report.")
@frf_file_options("FRF_FILES")
@axes_file_option
def compare_cmd(
    frf_files: tuple[Path, ...],
    fixed: tuple[tuple[str, float], ...],
    as_json: bool,
    axis: str | None,
    axes_file: Path | None,
    **options: Any,
) -> None:
    """Compare a model with measured FRFs: fit, where it fails, what is missing.

    FRF_FILES are FRF CSV, magnitude/phase CSV (dB, degrees, Hz columns; give --input-quantity and
    --output-quantity) or UFF58 (.uff, .unv) files, as docs/file-formats.md describes.
    """
    known = jobs.resolve_axis(axis, axes_file=axes_file) if axis is not None else None
    _show(jobs.compare_files(frf_files, fixed=_once(fixed, "--fix"), axis=known, **options), as_json)


@cli.command("measure")
@axis_option
@click.option(
    "--model",
    type=click.Choice(["two-inertia", "four-dof"]),
    default=None,
    help="Truth model; default: the axis's own.",
)
@click.option(
    "--hidden",
    multiple=True,
    metavar="EFFECT:key=value,...",
    help="Effect hidden in the truth plant (repeatable), e.g. time-delay:delay_s=0.002, "
    "structural-mode:f_hz=14,zeta=0.04, current-loop-lag:fc_hz=80.",
)
@click.option(
    "--excitation",
    type=click.Choice(["random", "multisine", "chirp", "impact"]),
    default="random",
    show_default=True,
    help="Excitation signal.",
)
@click.option(
    "--amplitude-pct",
    type=float,
    default=20.0,
    show_default=True,
    help="Level in % of the axis's current limit (RMS for random, peak otherwise).",
)
@click.option("--duration-s", type=float, default=60.0, show_default=True, help="Record length in s.")
@click.option("--fs-hz", type=float, default=2000.0, show_default=True, help="Sample rate in Hz.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of excitation and sensor noise.")
@click.option(
    "--output",
    default="motor-velocity",
    show_default=True,
    help="Measured quantity: motor-velocity (tachometer), current, or the accelerometer's "
    "(load-angle; wrist-acceleration for four-dof).",
)
@click.option("--f-max-hz", type=float, default=200.0, show_default=True, help="Top of the excitation band, Hz.")
@click.option(
    "--nperseg",
    type=int,
    default=4096,
    show_default=True,
    help="Segment length (random) or impact interval (impact), samples.",
)
@click.option(
    "--period-samples", type=int, default=4096, show_default=True, help="Period length of multisine and chirp, samples."
)
@click.option(
    "--grid",
    type=click.Choice(["full", "odd", "odd-odd"]),
    default="full",
    show_default=True,
    help="Excited lines of the multisine (odd-odd leaves lines free to show distortion).",
)
@click.option(
    "--closed-loop",
    default=None,
    metavar="kp=…,ti_s=…[,…]",
    help="Run the test with the drive's velocity loop closed on the tachometer (a digital PI, Tustin). "
    "Keys: kp (A·s/rad, required), ti_s (s) or ki (A/rad), notch_hz with notch_width_hz (Hz) and "
    "notch_depth_db (dB <= 0), current_loop_hz (current-loop bandwidth, Hz), delay_s (s). The "
    "recording gains the excitation r; the FRF is the three-channel estimate from the current "
    "command, with the excitation as the reference.",
)
@click.option(
    "--excite",
    type=click.Choice(["current", "reference"]),
    default="current",
    show_default=True,
    help="With --closed-loop: add the excitation to the current command (level --amplitude-pct) or to "
    "the velocity reference (level --amplitude-rad-s).",
)
@click.option(
    "--amplitude-rad-s",
    type=float,
    default=None,
    help="Level of an excitation at the velocity reference, rad/s (RMS for random, peak otherwise).",
)
@click.option(
    "--out",
    required=True,
    type=_OUTPUT,
    help="FRF file to write: FRF CSV (docs/file-formats.md), or UFF58 for .uff/.unv.",
)
@click.option(
    "--time-series",
    type=_OUTPUT,
    default=None,
    help="Also write the recording (.csv, .npz, .mat, or UFF58 time records for .uff/.unv).",
)
@axes_file_option
@click.pass_context
def measure_cmd(ctx: click.Context, axis: str, axes_file: Path | None, **options: Any) -> None:
    """Simulate a frequency-response test of an axis and write the estimated FRF.

    The truth plant is the axis model (or its four-DOF model) with the
    --hidden effects; the rig records commanded and measured current,
    tachometer and accelerometer with sensor noise (docs/cli.md,
    "drivefreq measure"); the FRF is commanded current → --output.
    """
    the_axis = jobs.resolve_axis(axis, axes_file=axes_file)
    with _progress(ctx, "simulating") as cb:
        job = jobs.measure_to_file(the_axis, axes_file=axes_file, progress=cb, **options)
    if not _is_quiet(ctx):
        _show(job)


@cli.command("frf")
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--input", required=True, help="Input channel (a leading '-' flips its sign).")
@click.option("--output", required=True, help="Output channel (a leading '-' flips its sign).")
@click.option(
    "--output-quantity",
    default=None,
    help="What the output channel records: angle|velocity|acceleration (motor side unless the "
    "recording says otherwise) or a full name such as load-angle.",
)
@click.option("--input-quantity", default=None, help="Input quantity (default: as recorded, else current).")
@click.option(
    "--reference",
    default=None,
    help="Excitation channel of a closed-loop test: the FRF is then the three-channel estimate "
    "S_ry/S_ru with it as the reference, unbiased by the noise the loop feeds back.",
)
@click.option(
    "--reference-quantity",
    type=click.Choice(["current", "velocity-command"]),
    default=None,
    help="Where the reference's excitation entered (default: as recorded): the current command or the "
    "velocity reference; S and T need it.",
)
@click.option(
    "--sensitivity-out",
    type=_OUTPUT,
    default=None,
    help="With --reference: also write the loop's sensitivity S = 1/(1+L) (FRF CSV, or UFF58). For an "
    "excitation at the current command --input must be that command; at the velocity reference "
    "--output must be the fed-back velocity.",
)
@click.option(
    "--complementary-out",
    type=_OUTPUT,
    default=None,
    help="With --reference: also write the complementary sensitivity T = L/(1+L) (as --sensitivity-out).",
)
@click.option("--fs-hz", type=float, default=None, help="Sample rate in Hz (if the file has none, or to check it).")
@click.option(
    "--period-samples",
    type=int,
    default=None,
    help="Samples per period: use the per-period estimator for periodic excitation.",
)
@click.option(
    "--drop-periods",
    type=int,
    default=0,
    show_default=True,
    help="Periods dropped at the start (transient), periodic estimator.",
)
@click.option("--nperseg", type=int, default=4096, show_default=True, help="Welch segment length, samples.")
@click.option(
    "--estimator",
    type=click.Choice(["H1", "H2", "Hv"]),
    default="H1",
    show_default=True,
    help="Welch estimator (with --reference: the three-channel estimate instead).",
)
@click.option("--f-min-hz", "f_lo_hz", type=float, default=None, help="Lowest line to write, Hz (default: the first).")
@click.option("--f-max-hz", "f_hi_hz", type=float, default=None, help="Highest line to write, Hz (default: Nyquist).")
@click.option("--out", required=True, type=_OUTPUT, help="FRF file to write: FRF CSV, or UFF58 for .uff/.unv.")
@click.pass_context
def frf_cmd(ctx: click.Context, recording: Path, **options: Any) -> None:
    """Estimate an FRF from a recording (.csv, .npz, .mat, .uff, .unv) and write it as FRF CSV (or UFF58).

    Spikes and dropouts are reported on stderr (never removed): in full for
    the channels used (input, output, reference), in one line for the others;
    their counts for the channels used go into the file's metadata. With
    --reference (a closed-loop test's excitation) the FRF is the three-channel
    estimate.
    """
    with _progress(ctx, "estimating") as cb:
        job = jobs.frf_to_file(recording, progress=cb, **options)
    if not _is_quiet(ctx):
        for note in job.notes():
            click.echo(f"drivefreq: note: {note}", err=True)
        click.echo(job.summary())


@cli.command("sidf")
@click.option("--axis", required=True, help="Axis with a nonlinear preset (base).")
@click.option(
    "--amplitudes",
    "amplitudes_pct",
    type=_Percentages(),
    default=",".join(f"{a:g}" for a in jobs.DEFAULT_DESCRIBING["amplitudes_pct"]),
    show_default=True,
    help="Input amplitudes in percent of the current limit, comma separated (the report's).",
)
@click.option(
    "--method",
    type=click.Choice(["balance", "simulate"]),
    default="balance",
    show_default=True,
    help="Harmonic balance (fast) or sine-dwell simulation (also reports distortion).",
)
@click.option(
    "--closed-loop",
    is_flag=True,
    help="The velocity servo (velocity-command input) instead of the open-loop drive (current command).",
)
@click.option(
    "--f-min-hz",
    type=float,
    default=jobs.DESCRIBING_BAND["f_min_hz"],
    show_default=f"{jobs.DESCRIBING_BAND['f_min_hz']:.3g} Hz = 60 rad/s, as the report",
    help="Lowest frequency, Hz.",
)
@click.option(
    "--f-max-hz",
    type=float,
    default=jobs.DESCRIBING_BAND["f_max_hz"],
    show_default=f"{jobs.DESCRIBING_BAND['f_max_hz']:.3g} Hz = 1000 rad/s, as the report",
    help="Highest frequency, Hz.",
)
@click.option(
    "--n-freq",
    type=int,
    default=jobs.DESCRIBING_BAND["n_freq"],
    show_default=True,
    help=f"Log-spaced frequencies (the table prints up to {jobs.sidf.TABLE_FREQUENCIES} of them; --json all).",
)
@json_option
@click.pass_context
def sidf_cmd(ctx: click.Context, as_json: bool, **options: Any) -> None:
    """Sinusoidal-input describing function G(jw; a) of an axis's nonlinear drive (paper Fig. 9)."""
    with _progress(ctx, "sine dwell") as cb:
        job = jobs.sidf_map(progress=cb if cb.enabled else None, **options)
    _show(job, as_json)


@cli.command("loop")
@click.argument("frf_files", nargs=-1, type=click.Path(path_type=Path, dir_okay=False))
@click.option("--axis", default=None, help="Design on the axis's model (preset); or give FRF files instead.")
@click.option(
    "--model",
    type=click.Choice(["two-inertia", "first-order", "four-dof"]),
    default=None,
    help="With --axis: the axis's model structure (default its own). With FRF files: the structure "
    "to fit (default two-inertia); the loop is closed around the model the comparison ends at.",
)
@click.option(
    "--add",
    multiple=True,
    metavar="EFFECT[:key=value,...]",
    help="With FRF files: effects to add to the fit, as for `drivefreq compare`. Repeatable.",
)
@click.option("--ladder", "refine", is_flag=True, help="With FRF files: refine the model until within noise.")
@click.option(
    "--measured",
    is_flag=True,
    help="Analyse the loop on the one measured FRF itself (current to a velocity; angles and "
    "accelerations are converted), not on a fitted model.",
)
@click.option(
    "--output",
    type=click.Choice(["motor-velocity", "load-velocity"]),
    default="motor-velocity",
    show_default=True,
    help="The fed-back velocity (a model plant).",
)
@click.option(
    "--kp",
    type=float,
    default=None,
    help="PI proportional gain, A·s/rad. Default: the gains for --phase-margin-deg at --crossover-hz.",
)
@click.option("--ti-s", type=float, default=None, help="PI integral time, s (with --kp; none: a P controller).")
@click.option(
    "--notch",
    multiple=True,
    metavar="f_hz=…,width_hz=…,depth_db=…",
    help="A notch in the controller: centre and width in Hz, depth in dB (<= 0). Repeatable.",
)
@click.option(
    "--current-loop-hz",
    type=float,
    default=None,
    help="Bandwidth of the current loop (first-order lag), Hz. Default: ideal.",
)
@click.option(
    "--delay-s",
    type=float,
    default=jobs.DEFAULT_DELAY_S,
    show_default=True,
    help="Servo delay, s (one sample of a 2 kHz loop plus computation); 0 for none.",
)
@click.option(
    "--phase-margin-deg",
    type=float,
    default=jobs.DEFAULT_PHASE_MARGIN_DEG,
    show_default=True,
    help="Phase margin of the gain design, degrees.",
)
@click.option(
    "--crossover-hz",
    type=float,
    default=None,
    help="Crossover of the gain design, Hz. Default: half the plant's lowest anti-resonance or resonance.",
)
@json_option
@click.option(
    "--out",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Write an HTML report with the loop-design section.",
)
@axes_file_option
@click.pass_context
def loop_cmd(
    ctx: click.Context,
    frf_files: tuple[Path, ...],
    axis: str | None,
    axes_file: Path | None,
    as_json: bool,
    **options: Any,
) -> None:
    """Velocity-loop design: margins, Ms, bandwidth, a suggested notch and PI gains.

    The plant is an axis's model (--axis), the model a comparison of FRF
    files ends at (FRF_FILES, --model, --add, --ladder), or one measured FRF
    (--measured). Prints the gain and phase margins with their frequencies,
    the peak sensitivity Ms, the -3 dB bandwidth, the notch suggested at the
    resonance with the margins before and after, and the gains for the
    requested phase margin.
    """
    the_axis = None if axis is None else jobs.resolve_axis(axis, axes_file=axes_file)
    job = jobs.loop_job(
        frf_files,
        axis=the_axis,
        axes_file=axes_file,
        command=_command_line(ctx),
        progress=lambda label: _progress(ctx, label),
        **options,
    )
    _show(job, as_json)


@cli.command("fleet")
@click.argument("manifest", type=click.Path(path_type=Path, dir_okay=False))
@click.option(
    "--out",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="Results folder (created if missing): one result per item, fleet.parquet, fleet.csv, "
    "fleet.html. A rerun into it skips the items already done.",
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Address of an existing Dask scheduler (e.g. tcp://10.0.0.5:8786); its workers must have "
    "drivefreq and see the files at the same paths. Default: a local cluster on this machine.",
)
@click.option(
    "--workers", type=int, default=None, help="Worker processes of the local cluster (default: this machine's cores)."
)
@click.option(
    "--margin",
    type=float,
    default=jobs.DEFAULT_MARGIN,
    show_default=True,
    help="Drift margin: a parameter is flagged when it moves by more than this many combined standard uncertainties.",
)
@click.option("--redo-errors", is_flag=True, help="Analyse again the items whose stored result is an error.")
@click.option("--report/--no-report", default=True, show_default=True, help="Write the fleet report fleet.html.")
@click.pass_context
def fleet_cmd(ctx: click.Context, manifest: Path, **options: Any) -> None:
    """Run the diagnosis over every item of a fleet MANIFEST (CSV) on Dask; table, drift and report.

    Each line (robot, axis, date, recording or FRF file with its channels)
    is the FRF and the comparison a user runs by hand; see docs/fleet.md for
    the manifest, the table's columns and the drift rules.
    """
    with _progress(ctx, "analysing") as cb:
        job = jobs.fleet_run(manifest, command=_command_line(ctx), progress=cb if cb.enabled else None, **options)
    _show(job)


@cli.command("fleet-sim")
@click.option("--robots", type=int, required=True, help="Robots to simulate (each with one axis of each --axis).")
@click.option(
    "--out",
    required=True,
    type=click.Path(path_type=Path, file_okay=False),
    help="Folder to write: recordings/, manifest.csv, truth.csv.",
)
@click.option(
    "--axis",
    "axes",
    multiple=True,
    default=jobs.SIM_AXES,
    show_default=True,
    help="Axis preset of every robot (two-inertia). Repeatable.",
)
@click.option("--measurements", type=int, default=3, show_default=True, help="Measurements of every axis.")
@click.option("--interval-days", type=int, default=60, show_default=True, help="Days between measurements.")
@click.option(
    "--degraded",
    type=int,
    default=None,
    help="Axes that degrade (stiffness loss, friction rise, backlash in turn); default 5 % of the axes.",
)
@click.option(
    "--levels",
    "levels_pct",
    type=_Percentages(),
    default="5,15",
    show_default=True,
    help="Excitation levels of each measurement, RMS in % of the current limit, comma separated.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the whole fleet.")
@click.pass_context
def fleet_sim_cmd(ctx: click.Context, **options: Any) -> None:
    """Simulate a fleet for demos and tests: recordings, a manifest and the truth."""
    with _progress(ctx, "simulating") as cb:
        job = jobs.fleet_sim(progress=cb if cb.enabled else None, **options)
    if not _is_quiet(ctx):
        _show(job)


# --------------------------------------------------------------- entry point
#: Longest error line printed (a message that quotes input is cut; the library quotes at most ~80 characters).
MAX_MESSAGE = 600


def _error(prefix: str, message: object) -> None:
    """One line on stderr: *message* on a single line, at most :data:`MAX_MESSAGE` characters."""
    text = " ".join(str(message).split())
    if len(text) > MAX_MESSAGE:
        text = text[:MAX_MESSAGE] + "… (message cut)"
    click.echo(f"{prefix}{text}", err=True)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code.

    The console script runs it through :func:`drivefreq.__main__.main`,
    which handles the signals (exit ``128 + signal``, 130 for Ctrl-C); a
    ``KeyboardInterrupt`` that reaches this function is exit 130 too.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        cli.main(args=args, prog_name="drivefreq", standalone_mode=False, obj={"argv": args})
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.exceptions.Abort as exc:
        if isinstance(exc.__context__, KeyboardInterrupt):  # click turns Ctrl-C into Abort
            _error("drivefreq: ", "interrupted")
            return EXIT_INTERRUPTED
        _error("drivefreq: ", "aborted")
        return EXIT_FAILED
    except click.UsageError as exc:
        cmd = exc.ctx.command_path if exc.ctx is not None else "drivefreq"
        _error(f"{cmd}: error: ", f"{exc.format_message()} (see '{cmd} --help')")
        return EXIT_BAD_INPUT
    except click.ClickException as exc:
        _error("drivefreq: error: ", exc.format_message())
        return EXIT_BAD_INPUT
    except (ParameterError, DataError) as exc:
        _error("drivefreq: error: ", exc)
        return EXIT_BAD_INPUT
    except (FitError, DrivefreqError) as exc:
        _error("drivefreq: failed: ", exc)
        return EXIT_FAILED
    except (KeyboardInterrupt, _Interrupted):
        _error("drivefreq: ", "interrupted")
        return EXIT_INTERRUPTED
    except OSError as exc:
        name = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        _error("drivefreq: error:", f"{name} {exc.strerror or exc}")
        return EXIT_FAILED
    except Exception as exc:  # a bug: say so in one line, keep the traceback on request
        if os.environ.get("DRIVEFREQ_DEBUG"):
            traceback.print_exc()
        _error(
            "drivefreq: internal error: ",
            f"{type(exc).__name__}: {exc} (a bug; rerun with DRIVEFREQ_DEBUG=1 for the traceback)",
        )
        return EXIT_FAILED
    return EXIT_OK
