"""The ``drivefreq`` command line (the only module that imports click).

Exit codes: 0 success, 1 a computation failed, 2 bad input (unknown axis, bad
file, bad option). Errors are one line on stderr, never a traceback; set
``DRIVEFREQ_DEBUG=1`` to see the traceback of an unexpected internal error.
"""

from __future__ import annotations

import json
import math
import os
import sys
import traceback
from pathlib import Path
from typing import Any

import click

from . import __version__
from .errors import DataError, DrivefreqError, FitError, ParameterError

__all__ = ["main", "cli"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


# ----------------------------------------------------------------- helpers
def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _clean(obj: Any) -> Any:
    """Replace non-finite floats by None so the output is strict JSON."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def echo_json(obj: Any) -> None:
    """Print one strict-JSON object on stdout."""
    click.echo(json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=2,
                          ensure_ascii=False, allow_nan=False))


def _load_extra_axes(axes_file: Path | None) -> dict[str, Any]:
    if axes_file is None:
        return {}
    from .models import load_axes

    return load_axes(axes_file)


def _resolve_axis(name: str, axes_file: Path | None) -> Any:
    from .models import get_axis

    return get_axis(name, _load_extra_axes(axes_file))


axes_file_option = click.option(
    "--axes-file", type=click.Path(path_type=Path, dir_okay=False), default=None,
    help="TOML or JSON file with user-defined axes ([axes.NAME] tables; see README).")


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


def _fmt(x: float | None, spec: str = ".4g") -> str:
    return "—" if x is None else format(x, spec)


# ----------------------------------------------------------------- commands
@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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
    from .models import AXES

    table = dict(AXES)
    table.update(_load_extra_axes(axes_file))
    width = max(len(n) for n in table)
    for name, axis in table.items():
        click.echo(f"{name:<{width}}  {axis.model.structure:<11}  {axis.description}")


_TF_CHANNELS = {
    "wm/ic": ("motor-velocity", "current"),
    "wl/ic": ("load-velocity", "current"),
    "wm/tl": ("motor-velocity", "load-torque"),
    "wl/tl": ("load-velocity", "load-torque"),
}


def _drive_summary(axis: Any) -> dict[str, Any]:
    model = axis.model
    tfs = {}
    for key, (out, inp) in _TF_CHANNELS.items():
        tfs[key] = {"output": out, "input": inp, "factored": model.factored(out, inp).format(),
                    "dc_gain": model.dc_gain(out, inp)}
    extra = {}
    if hasattr(model, "antiresonance"):
        extra["antiresonances"] = [model.antiresonance().as_dict()]
    return {
        "axis": axis.name,
        "model": model.structure,
        "description": axis.description,
        "source": axis.source,
        "parameters": model.parameters(),
        "units": dict(model.units),
        "transfer_functions": tfs,
        "modes": [m.as_dict() for m in model.modes()],
        **extra,
    }


#: Summaries of the structural models, by --model name: function(axis) -> dict.
_STRUCTURAL_SUMMARIES: dict[str, Any] = {}


def _channels_summary(model: Any, channels: dict[str, tuple[str, str]]) -> dict[str, Any]:
    return {key: {"output": out, "input": inp, "factored": model.factored(out, inp).format(),
                  "dc_gain": model.dc_gain(out, inp) + 0.0} for key, (out, inp) in channels.items()}


def _structural_mode(mode: Any, **extra: Any) -> dict[str, Any]:
    d = mode.as_dict()
    if mode.shape is not None:
        d["shape"] = list(mode.shape)
    d.update(extra)
    return d


_FOUR_DOF_CHANNELS = {
    **_TF_CHANNELS,
    "ab/ic": ("base-acceleration", "current"),
    "aw/fw": ("wrist-acceleration", "wrist-force"),
    "xs/fw": ("sway-displacement", "wrist-force"),
}


def _four_dof_summary(axis: Any) -> dict[str, Any]:
    from .models import four_dof_for_axis

    model = four_dof_for_axis(axis.name)
    energy = model.strain_energy_fractions()
    return {
        "axis": axis.name,
        "model": model.structure,
        "description": "motor, base, forearm sway and yaw (paper Fig. 4)",
        "source": "drive: the axis preset; forearm: the reference sheet's sway/yaw set with a chosen scale "
                  "(see drivefreq.models.four_dof.base_four_dof)",
        "parameters": model.parameters(),
        "units": dict(model.units),
        "transfer_functions": _channels_summary(model, _FOUR_DOF_CHANNELS),
        "modes": [_structural_mode(m, strain_energy=energy.get(m.name)) for m in model.modes()],
        "shape_coordinates": ["motor-angle/N", "base-angle", "sway-displacement/a", "yaw-angle"],
        "fixed_base_modes": [m.as_dict() for m in model.forearm.modes()],
    }


_SWAY_YAW_CHANNELS = {
    "yaw/thb": ("yaw-angle", "base-angle"),
    "sway/thb": ("sway-displacement", "base-angle"),
    "wrist/thb": ("wrist-displacement", "base-angle"),
}


def _sway_yaw_summary(axis: Any) -> dict[str, Any]:
    from .models import four_dof_for_axis

    model = four_dof_for_axis(axis.name).forearm
    nd = model.nondimensional()
    f_nd = nd.natural_frequencies()
    return {
        "axis": axis.name,
        "model": model.structure,
        "description": "forearm sway/yaw sub-system, base rotation as input (paper eq. 6–7)",
        "source": "reference sheet's nondimensional set (paper 0.9/2.7, 0.045/0.14) with the scale of "
                  "the four-dof preset",
        "parameters": model.parameters(),
        "units": dict(model.units),
        "nondimensional": nd.symbols(),
        "transfer_functions": _channels_summary(model, _SWAY_YAW_CHANNELS),
        "modes": [_structural_mode(m, f_nondimensional=f_nd[m.name]) for m in model.modes()],
        "shape_coordinates": ["sway-displacement/a / yaw-angle", "1"],
    }


_STRUCTURAL_SUMMARIES["four-dof"] = _four_dof_summary
_STRUCTURAL_SUMMARIES["sway-yaw"] = _sway_yaw_summary


def _summary_for(axis: Any, structure: str | None) -> dict[str, Any]:
    if structure is None or structure == axis.model.structure:
        return _drive_summary(axis)
    if structure == "two-inertia":
        raise ParameterError(f"axis {axis.name!r} is a {axis.model.structure} axis; "
                             "--model two-inertia needs a resonant axis")
    builder = _STRUCTURAL_SUMMARIES.get(structure)
    if builder is None:
        raise ParameterError(f"--model {structure} is not available")
    return builder(axis)


@cli.command("model")
@click.option("--axis", "axis_name", required=True, help="Axis name (see `drivefreq axes`).")
@click.option("--model", "model_name", type=click.Choice(["two-inertia", "four-dof", "sway-yaw"]),
              default=None, help="Model structure; default: the axis's own (two-inertia or first-order).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (schema in the README).")
@axes_file_option
def model_cmd(axis_name: str, model_name: str | None, as_json: bool, axes_file: Path | None) -> None:
    """Parameters, factored transfer functions, DC gains and modes of an axis."""
    summary = _summary_for(_resolve_axis(axis_name, axes_file), model_name)
    if as_json:
        echo_json(summary)
        return
    click.echo(f"axis {summary['axis']}: {summary['model']} model — {summary['description']}")
    click.echo(f"  source: {summary['source']}")
    click.echo("  parameters:")
    for name, value in summary["parameters"].items():
        click.echo(f"    {name:<18} {value:<12.6g} {summary['units'].get(name, '')}")
    if summary.get("nondimensional"):
        click.echo("  nondimensional (paper eq. 6–7; omega0 in rad/s):")
        click.echo("    " + "  ".join(f"{name} {value:.6g}" for name, value in summary["nondimensional"].items()))
    click.echo("  transfer functions (paper notation K(a)[z,w], a and w in rad/s):")
    for key, tf in summary["transfer_functions"].items():
        click.echo(f"    {key:<6} = {tf['factored']:<40} DC gain {tf['dc_gain']:.4g}")
    click.echo("  modes:")
    for m in summary["modes"]:
        shape = ""
        if m.get("shape") is not None:
            shape = "   shape (" + ", ".join(f"{x:.3g}" for x in m["shape"]) + ")"
        click.echo(f"    {m['name']:<12} f {_fmt(m['f_hz'])} Hz   zeta {_fmt(m['zeta'], '.3f')}   "
                   f"tau {_fmt(m['tau_s'])} s{shape}")
    if summary.get("shape_coordinates"):
        click.echo(f"    (mode shapes in {', '.join(summary['shape_coordinates'])})")
    for m in summary.get("fixed_base_modes", []):
        click.echo(f"    {m['name']:<12} f {_fmt(m['f_hz'])} Hz   zeta {_fmt(m['zeta'], '.3f')}  (base held fixed)")
    for m in summary.get("antiresonances", []):
        click.echo(f"    {m['name']:<12} f {_fmt(m['f_hz'])} Hz   zeta {_fmt(m['zeta'], '.3f')}  (zero of wm/ic)")


def _default_report_name(axis_name: str) -> Path:
    safe = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in axis_name)
    return Path(f"drivefreq-{safe}.html")


def _command_line(ctx: click.Context) -> str:
    import shlex

    root = ctx.find_root().obj or {}
    argv = root.get("argv")
    return "drivefreq " + shlex.join(argv) if argv is not None else "drivefreq"


@cli.command("bode")
@click.option("--axis", "axis_name", required=True, help="Axis name (see `drivefreq axes`).")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="HTML report file to write; default drivefreq-<axis>.html in the current directory. "
                   "Replaced atomically; never one of the --data files.")
@click.option("--data", "data_files", multiple=True, type=click.Path(path_type=Path, dir_okay=False),
              help="Measured FRF file (CSV: f_hz in Hz, complex h in SI units of output per input; see "
                   "README). Repeatable. Without --data the report uses a simulated random-excitation test.")
@click.option("--model", "model_name", type=click.Choice(["two-inertia", "first-order", "four-dof"]),
              default=None, help="Model structure to report on and compare: the axis's own (default), its "
                                 "rigid first-order approximation, or the four-DOF drive + forearm model.")
@click.option("--effect", "effect_specs", multiple=True, metavar="NAME:key=value,...",
              help="Add a linear effect to the model, e.g. structural-mode:f_hz=14,zeta=0.04 (f_hz in Hz), "
                   "time-delay:delay_s=0.002 (s), current-loop-lag:fc_hz=200 (Hz). Repeatable.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed (integer >= 0) of the simulated default measurement; same seed, same report.")
@click.option("--ladder", "refine", is_flag=True,
              help="Refine the model greedily (add the top suggestion, refit, repeat) until it is within noise; "
                   "slower. Default: fit once and rank the suggestions.")
@click.option("--open", "open_browser", is_flag=True, help="Open the report in the web browser when done.")
@click.option("--verbose", "-v", is_flag=True, help="Print the time of each stage in seconds (stderr).")
@axes_file_option
@click.pass_context
def bode_cmd(ctx: click.Context, axis_name: str, out: Path | None, data_files: tuple[Path, ...],
             model_name: str | None, effect_specs: tuple[str, ...], seed: int, refine: bool, open_browser: bool,
             verbose: bool, axes_file: Path | None) -> None:
    """Write the self-contained HTML Bode report of an axis.

    Model vs measurement (magnitude, phase in degrees, coherence; frequency in
    Hz), where and why the model fails, describing functions, structural
    modes, parameters and provenance. Prints the report's path at the end.
    """
    import time

    t_start = time.perf_counter()
    from .report.html import check_output_path, render_html, write_html
    from .report.job import StageTimer, bode_report

    def on_stage(st: Any) -> None:
        if verbose:
            click.echo(f"  {st.name:<32} {st.seconds:6.2f} s", err=True)

    timer = StageTimer(on_stage=on_stage)
    timer.record("import report modules", time.perf_counter() - t_start)
    with timer.stage("read inputs"):
        axis = _resolve_axis(axis_name, axes_file)
        model = _bode_model(axis, model_name, effect_specs)
        out_path = out if out is not None else _default_report_name(axis.name)
        inputs = list(data_files) + ([axes_file] if axes_file is not None else [])
        check_output_path(out_path, inputs=inputs)
        data = _read_frf_files(data_files)
    job = bode_report(axis, model=model, data=data, data_files=data_files, seed=seed, refine=refine,
                      command=_command_line(ctx), timer=timer, parallel=True,
                      progress=lambda label: _progress(ctx, label))
    with timer.stage("html"):
        text = render_html(job.report)
    with timer.stage("write"):
        written = write_html(out_path, text, inputs=inputs)
    if verbose:
        click.echo(f"  {'total':<32} {time.perf_counter() - t_start:6.2f} s", err=True)
    click.echo(str(written))
    if open_browser:
        import webbrowser

        webbrowser.open(written.resolve().as_uri())
    if job.failures:
        raise FitError(f"{job.failures[0]} (the report {written} was written without the sections it feeds)")


def _bode_model(axis: Any, model_name: str | None, effect_specs: tuple[str, ...]) -> Any:
    from .models import WithEffects

    model = axis.model
    if model_name is not None and model_name != model.structure:
        if model_name == "first-order" and hasattr(model, "rigid"):
            model = model.rigid()
        elif model_name == "four-dof":
            from .models.four_dof import four_dof_for_axis

            model = four_dof_for_axis(axis.name)
        else:
            raise ParameterError(f"--model {model_name} does not fit axis {axis.name!r}, a "
                                 f"{model.structure} axis")
    if effect_specs:
        model = WithEffects(model=model, effects=_parse_effects("--effect", effect_specs))
    return model


def _parse_effects(option: str, specs: tuple[str, ...]) -> tuple[Any, ...]:
    """The linear effects of a repeatable option, an error naming the option and the specification."""
    from .models import parse_effect

    out = []
    for spec in specs:
        try:
            out.append(parse_effect(spec))
        except ParameterError as exc:
            raise ParameterError(f"{option} {spec}: {exc}") from None
    return tuple(out)


# ------------------------------------------------------------------ compare
def _read_frf_files(paths: tuple[Path, ...]) -> list[Any]:
    """Read FRF CSV files with the measurement reader (DataError names file and line)."""
    from .measure import read_frf

    frfs = []
    for path in paths:
        frf = read_frf(path)
        if "source" not in frf.metadata:
            frf = frf.replace(metadata={**frf.metadata, "source": str(path)})
        frfs.append(frf)
    return frfs


def _parse_fix(items: tuple[str, ...]) -> dict[str, float]:
    fixed: dict[str, float] = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise ParameterError(f"--fix {item!r} must be NAME=VALUE (e.g. --fix torque_constant=0.985)")
        try:
            fixed[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--fix {item!r}: {value.strip()!r} is not a number") from None
    return fixed


def _print_comparison(doc: dict[str, Any]) -> None:
    err = doc["error"]
    click.echo(f"model {doc['model']}: χ² per line {err['chi2_per_line']:.3g}, RMS {err['rms_db']:.3g} dB, "
               f"{err['rms_deg']:.3g}°, fit {err['fit_pct']:.1f} % — "
               f"{'within noise' if err['within_noise'] else 'not within noise'}")
    if doc["scale"]:
        click.echo(f"  {doc['scale']}")
    for note in doc["notes"]:
        click.echo(f"  note: {note}")
    click.echo("  parameters:")
    for name, p in doc["parameters"].items():
        std = "" if p["std"] is None else f" ± {p['std']:.3g}"
        tag = f"  ({p['note']})" if p["note"] else ""
        click.echo(f"    {name:<26} {p['value']:<12.6g}{std:<14} {p['unit']}{tag}")
    if doc["failing_bands"]:
        click.echo("  failing bands:")
        for b in doc["failing_bands"]:
            click.echo(f"    {b['f_lo_hz']:.4g}–{b['f_hi_hz']:.4g} Hz: {b['signature']}")
    if doc["suggestions"]:
        click.echo("  suggestions (best first):")
        for s in doc["suggestions"]:
            e = s["error_after"]
            click.echo(f"    {s['effect']:<17} {s['description']}: χ² per line → {e['chi2_per_line']:.3g}, "
                       f"RMS → {e['rms_db']:.3g} dB")
            click.echo(f"      {s['explanation']}")
    click.echo(f"  {doc['message']}")
    if len(doc["ladder"]) > 1:
        click.echo("  ladder:")
        for step in doc["ladder"]:
            click.echo(f"    {step['model']:<48} χ² per line {step['chi2_per_line']:<10.3g} "
                       f"RMS {step['rms_db']:.3g} dB")


@cli.command("compare")
@click.argument("frf_files", nargs=-1, required=True, type=click.Path(path_type=Path, dir_okay=False))
@click.option("--model", "model_name", type=click.Choice(["two-inertia", "first-order", "four-dof"]),
              default="two-inertia", show_default=True, help="Model structure to fit.")
@click.option("--add", "add", multiple=True, metavar="EFFECT[:key=value,...]",
              help="Add an effect (structural-mode, time-delay, current-loop-lag, coulomb-friction, "
                   "stiffening-spring, current-limit, backlash); given keys are start values. Repeatable.")
@click.option("--fix", "fix", multiple=True, metavar="NAME=VALUE",
              help="Hold a parameter at a value, e.g. a known torque_constant (fixes the scale). Repeatable.")
@click.option("--ladder", "refine", is_flag=True, help="Refine greedily until the residual is within noise.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (schema in the README).")
@click.option("--out", "out", type=click.Path(path_type=Path, dir_okay=False), default=None,
              help="Write an HTML report.")
def compare_cmd(frf_files: tuple[Path, ...], model_name: str, add: tuple[str, ...], fix: tuple[str, ...],
                refine: bool, as_json: bool, out: Path | None) -> None:
    """Compare a model with measured FRFs: fit, where it fails, what is missing."""
    from .analysis.comparison import compare

    if out is not None:  # before the fit: a bad --out (or an input file as --out) is exit 2 at once
        from .report.html import check_output_path

        check_output_path(out, inputs=frf_files)
    frfs = _read_frf_files(frf_files)
    result = compare(frfs, model_name, add=list(add), refine=refine, fixed=_parse_fix(fix))
    doc = result.as_dict()
    if out is not None:
        from .report import write_compare_report

        write_compare_report(result, out, input_files=list(frf_files))
    if as_json:
        echo_json(doc)
    else:
        _print_comparison(doc)


# ------------------------------------------------------- measure and frf
def _frf_summary(path: Path, frf: Any) -> str:
    import numpy as np

    what = frf.metadata.get("method", "")
    extra = ""
    if frf.coherence is not None:
        overall = float(np.median(frf.coherence))
        extra = f", median coherence {overall:.3f}"
        band = _excitation_band(frf)
        if band is not None:
            # lines beyond the excitation band carry noise only: their coherence says nothing of the test
            inside = (frf.f_hz >= band[0]) & (frf.f_hz <= band[1])
            if np.any(inside) and not np.all(inside):
                extra = (f", median coherence {float(np.median(frf.coherence[inside])):.3f} in the excitation band "
                         f"{band[0]:g}–{band[1]:g} Hz ({overall:.3f} over all lines)")
    return (f"wrote {path}: {frf.input} → {frf.output}, {len(frf)} lines {frf.f_hz[0]:.6g}–{frf.f_hz[-1]:.6g} Hz, "
            f"{what} estimate from {frf.n_averages} averages{extra}")


def _check_band(f_min_hz: float | None, f_max_hz: float | None, *, zero_ok: bool) -> None:
    """``--f-min-hz``/``--f-max-hz``: finite, > 0 Hz (>= 0 with *zero_ok*), min < max; None: not given."""
    for name, value in (("--f-min-hz", f_min_hz), ("--f-max-hz", f_max_hz)):
        if value is not None and not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
            raise ParameterError(f"{name}={value!r} must be a finite frequency {'>=' if zero_ok else '>'} 0 Hz")
    if f_min_hz is not None and f_max_hz is not None and not f_min_hz < f_max_hz:
        raise ParameterError(f"--f-min-hz={f_min_hz:g} must be less than --f-max-hz={f_max_hz:g}")


def _excitation_band(frf: Any) -> tuple[float, float] | None:
    """The excitation band recorded in an FRF's metadata (a simulated test's), or None."""
    try:
        lo, hi = (float(frf.metadata[k]) for k in ("excitation.f_lo_hz", "excitation.f_hi_hz"))
    except (KeyError, ValueError):
        return None
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) and lo < hi else None


def _check_measure_options(*, fs_hz: float, duration_s: float, amplitude_pct: float, f_max_hz: float,
                           nperseg: int, period_samples: int, excitation: str) -> None:
    """The numeric options of ``measure``, checked under the names the user typed (the library's checks
    behind them name its own parameters, e.g. ``f_hi_hz`` for ``--f-max-hz``)."""
    from . import _validate as v

    fs = v.positive("--fs-hz", fs_hz, unit="Hz")
    v.positive("--duration-s", duration_s, unit="s")
    v.positive("--amplitude-pct", amplitude_pct, unit="%")
    if not (math.isfinite(f_max_hz) and 0 < f_max_hz < fs / 2):
        raise ParameterError(f"--f-max-hz={f_max_hz!r} must be a finite frequency between 0 and "
                             f"--fs-hz/2 = {fs / 2:g} Hz (Nyquist)")
    v.positive_int("--nperseg", nperseg, minimum=8)
    v.positive_int("--period-samples", period_samples, minimum=8)
    n = int(round(duration_s * fs))
    record = f"--duration-s {duration_s:g} at --fs-hz {fs:g} is {n} samples"
    if excitation == "random" and nperseg > n:
        raise ParameterError(f"--nperseg {nperseg} is longer than the record ({record}); give a shorter "
                             "--nperseg or a longer --duration-s")
    if excitation == "impact" and n // nperseg < 2:
        raise ParameterError(f"{record}: {n // nperseg} impact interval(s) of --nperseg {nperseg}; at least 2 "
                             "are needed")
    if excitation in ("multisine", "chirp") and n // period_samples < 3:
        raise ParameterError(f"{record}: {n // period_samples} period(s) of --period-samples {period_samples}; "
                             "at least 3 are needed (the first is dropped as transient)")


@cli.command("measure")
@click.option("--axis", "axis_name", required=True, help="Axis name (see `drivefreq axes`).")
@click.option("--model", "model_name", type=click.Choice(["two-inertia", "four-dof"]), default=None,
              help="Truth model; default: the axis's own.")
@click.option("--hidden", "hidden", multiple=True, metavar="EFFECT:key=value,...",
              help="Effect hidden in the truth plant (repeatable), e.g. time-delay:delay_s=0.002, "
                   "structural-mode:f_hz=14,zeta=0.04, current-loop-lag:fc_hz=80.")
@click.option("--excitation", type=click.Choice(["random", "multisine", "chirp", "impact"]), default="random",
              show_default=True, help="Excitation signal.")
@click.option("--amplitude-pct", type=float, default=20.0, show_default=True,
              help="Level in % of the axis's current limit (RMS for random, peak otherwise).")
@click.option("--duration-s", type=float, default=60.0, show_default=True, help="Record length in s.")
@click.option("--fs-hz", type=float, default=2000.0, show_default=True, help="Sample rate in Hz.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of excitation and sensor noise.")
@click.option("--output", "output_q", default="motor-velocity", show_default=True,
              help="Measured quantity: motor-velocity (tachometer), current, or the accelerometer's "
                   "(load-angle; wrist-acceleration for four-dof).")
@click.option("--f-max-hz", type=float, default=200.0, show_default=True, help="Top of the excitation band, Hz.")
@click.option("--nperseg", type=int, default=4096, show_default=True,
              help="Segment length (random) or impact interval (impact), samples.")
@click.option("--period-samples", type=int, default=4096, show_default=True,
              help="Period length of multisine and chirp, samples.")
@click.option("--grid", type=click.Choice(["full", "odd", "odd-odd"]), default="full", show_default=True,
              help="Excited lines of the multisine (odd-odd leaves lines free to show distortion).")
@click.option("--out", "out", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="FRF CSV file to write (format in the README).")
@click.option("--time-series", "time_series", type=click.Path(path_type=Path, dir_okay=False), default=None,
              help="Also write the recording (.csv, .npz or .mat).")
@axes_file_option
@click.pass_context
def measure_cmd(ctx: click.Context, axis_name: str, model_name: str | None, hidden: tuple[str, ...],
                excitation: str, amplitude_pct: float, duration_s: float, fs_hz: float, seed: int,
                output_q: str, f_max_hz: float, nperseg: int, period_samples: int, grid: str, out: Path,
                time_series: Path | None, axes_file: Path | None) -> None:
    """Simulate a frequency-response test of an axis and write the estimated FRF.

    The truth plant is the axis model (or its four-DOF model) with the
    --hidden effects; the rig records commanded and measured current,
    tachometer and accelerometer with sensor noise (README, "Simulated
    tests"); the FRF is commanded current → --output.
    """
    from ._files import check_output_path
    from .measure import write_recording
    from .measure.frf_io import write_frf
    from .measure.pipeline import simulate_test

    axis = _resolve_axis(axis_name, axes_file)
    effects = _parse_effects("--hidden", hidden)
    if seed < 0:
        raise ParameterError(f"--seed {seed} must be >= 0")
    _check_measure_options(fs_hz=fs_hz, duration_s=duration_s, amplitude_pct=amplitude_pct, f_max_hz=f_max_hz,
                           nperseg=nperseg, period_samples=period_samples, excitation=excitation)
    # the outputs are checked before the simulation; the two must be different files
    check_output_path(out)
    if time_series is not None:
        check_output_path(time_series, inputs=[out])
        if Path(os.path.abspath(time_series)) == Path(os.path.abspath(out)):
            raise ParameterError(f"--time-series {time_series} is the same file as --out; give two file names")
    with _progress(ctx, "simulating") as cb:
        result = simulate_test(axis, model=model_name, hidden=effects, excitation=excitation,
                               amplitude_pct=amplitude_pct, duration_s=duration_s, fs_hz=fs_hz, seed=seed,
                               output=output_q, f_max_hz=f_max_hz, nperseg=nperseg,
                               period_samples=period_samples, grid=grid, progress=cb)
    write_frf(result.frf, out)
    if time_series is not None:
        write_recording(result.recording, time_series)
    if not _is_quiet(ctx):
        click.echo(_frf_summary(out, result.frf))
        if result.periodic is not None and result.periodic.nonexcited is not None:
            levels = result.periodic.levels_db()
            click.echo("  non-excited lines (dB re excited output): " +
                       ", ".join(f"{k} {val:.1f}" for k, val in levels.items()))
        if time_series is not None:
            click.echo(f"wrote {time_series}: {len(result.recording.channels)} channels × "
                       f"{len(result.recording)} samples at {result.recording.fs_hz:g} Hz")


def _check_frf_options(*, fs_hz: float | None, nperseg: int, period_samples: int | None,
                       drop_periods: int) -> None:
    """The numeric options of ``frf``, checked under the names the user typed."""
    from . import _validate as v

    if fs_hz is not None:
        v.positive("--fs-hz", fs_hz, unit="Hz")
    v.positive_int("--nperseg", nperseg, minimum=8)
    if period_samples is not None:
        v.positive_int("--period-samples", period_samples, minimum=4)
    if drop_periods < 0:
        raise ParameterError(f"--drop-periods {drop_periods} must be >= 0")
    if drop_periods and period_samples is None:
        raise ParameterError(f"--drop-periods {drop_periods} needs --period-samples: it drops whole periods "
                             "of the periodic estimator (Welch uses every segment)")


def _check_frf_lengths(recording: Path, n: int, *, nperseg: int, period_samples: int | None,
                       drop_periods: int) -> None:
    """``--nperseg`` or ``--period-samples``/``--drop-periods`` against the *n* samples of *recording*."""
    if period_samples is None:
        if nperseg > n:
            raise ParameterError(f"--nperseg {nperseg} is longer than {recording} ({n} samples); give at most "
                                 f"--nperseg {n} (drivefreq does not pad)")
        return
    p = period_samples
    if p > n:
        raise ParameterError(f"--period-samples {p} is longer than {recording} ({n} samples)")
    if n % p:
        raise ParameterError(f"{recording} has {n} samples = {n / p:.6g} periods of --period-samples {p}; the "
                             "periodic estimator needs whole periods: check --period-samples (the excitation's "
                             f"period), or cut the recording to {n // p * p} samples")
    if n // p - drop_periods < 2:
        raise ParameterError(f"{recording} holds {n // p} periods of --period-samples {p}; --drop-periods "
                             f"{drop_periods} leaves {n // p - drop_periods}, and at least 2 are needed")


@cli.command("frf")
@click.argument("recording", type=click.Path(path_type=Path, dir_okay=False))
@click.option("--input", "input_ch", required=True, help="Input channel (a leading '-' flips its sign).")
@click.option("--output", "output_ch", required=True, help="Output channel (a leading '-' flips its sign).")
@click.option("--output-quantity", default=None,
              help="What the output channel records: angle|velocity|acceleration (motor side unless the "
                   "recording says otherwise) or a full name such as load-angle.")
@click.option("--input-quantity", default=None, help="Input quantity (default: as recorded, else current).")
@click.option("--fs-hz", type=float, default=None, help="Sample rate in Hz (if the file has none, or to check it).")
@click.option("--period-samples", type=int, default=None,
              help="Samples per period: use the per-period estimator for periodic excitation.")
@click.option("--drop-periods", type=int, default=0, show_default=True,
              help="Periods dropped at the start (transient), periodic estimator.")
@click.option("--nperseg", type=int, default=4096, show_default=True, help="Welch segment length, samples.")
@click.option("--estimator", type=click.Choice(["H1", "H2", "Hv"]), default="H1", show_default=True,
              help="Welch estimator.")
@click.option("--f-min-hz", type=float, default=None, help="Lowest line to write, Hz (default: the first).")
@click.option("--f-max-hz", type=float, default=None, help="Highest line to write, Hz (default: Nyquist).")
@click.option("--out", "out", required=True, type=click.Path(path_type=Path, dir_okay=False),
              help="FRF CSV file to write.")
@click.pass_context
def frf_cmd(ctx: click.Context, recording: Path, input_ch: str, output_ch: str, output_quantity: str | None,
            input_quantity: str | None, fs_hz: float | None, period_samples: int | None, drop_periods: int,
            nperseg: int, estimator: str, f_min_hz: float | None, f_max_hz: float | None, out: Path) -> None:
    """Estimate an FRF from a recording (.csv, .npz, .mat) and write it as FRF CSV.

    Spikes and dropouts are reported on stderr (never removed): in full for
    the two channels used, in one line for the others; their counts for the
    two channels used go into the file's metadata.
    """
    from ._files import check_output_path
    from .measure import read_recording
    from .measure.frf_io import write_frf
    from .measure.pipeline import frf_from_recording, resolve_quantity

    _check_band(f_min_hz, f_max_hz, zero_ok=True)
    _check_frf_options(fs_hz=fs_hz, nperseg=nperseg, period_samples=period_samples, drop_periods=drop_periods)
    check_output_path(out, inputs=[recording])  # before the work; never over the recording
    rec = read_recording(recording, fs_hz=fs_hz)
    for spec, given, role in ((input_ch, input_quantity, "input"), (output_ch, output_quantity, "output")):
        resolve_quantity(rec, spec, given, role=role)       # unknown channels and quantities first
    _check_frf_lengths(recording, len(rec), nperseg=nperseg, period_samples=period_samples,
                       drop_periods=drop_periods)
    with _progress(ctx, "estimating") as cb:
        result = frf_from_recording(rec, input=input_ch, output=output_ch, input_quantity=input_quantity,
                                    output_quantity=output_quantity, period_samples=period_samples,
                                    drop_periods=drop_periods, nperseg=nperseg, estimator=estimator,
                                    f_lo_hz=f_min_hz, f_hi_hz=f_max_hz, progress=cb)
    write_frf(result.frf, out, inputs=[recording])
    if not _is_quiet(ctx):
        used = {rec.split_sign(input_ch)[0]: "input", rec.split_sign(output_ch)[0]: "output"}
        others = []
        for cq in result.quality.channels:
            if cq.clean:
                continue
            if cq.name in used:
                click.echo(f"drivefreq: note: {recording}: channel {cq.describe(rec.fs_hz)} (the "
                           f"{used[cq.name]}); not removed", err=True)
            else:
                others.append(cq.brief())
        if others:
            click.echo(f"drivefreq: note: {recording}: channels not used here with spikes or dropouts: "
                       f"{'; '.join(others)}; not removed", err=True)
        click.echo(_frf_summary(out, result.frf))


# ------------------------------------------------------------ sidf (issue 4)
def _amplitude_list(text: str) -> list[float]:
    """Parse ``--amplitudes 3,10,30,100`` (percent of the current limit, each > 0)."""
    out = []
    for part in text.split(","):
        part = part.strip()
        try:
            value = float(part)
        except ValueError:
            raise ParameterError(f"--amplitudes {text!r}: {part!r} is not a number; give percentages of the current "
                                 "limit separated by commas, e.g. 3,10,30,100") from None
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"--amplitudes {text!r}: {part!r} must be a finite percentage > 0")
        out.append(value)
    return out


@cli.command("sidf")
@click.option("--axis", "axis_name", required=True, help="Axis with a nonlinear preset (base).")
@click.option("--amplitudes", default="3,10,30,100", show_default=True,
              help="Input amplitudes in percent of the current limit, comma separated.")
@click.option("--method", type=click.Choice(["balance", "simulate"]), default="balance", show_default=True,
              help="Harmonic balance (fast) or sine-dwell simulation (also reports distortion).")
@click.option("--closed-loop", is_flag=True,
              help="The velocity servo (velocity-command input) instead of the open-loop drive (current command).")
@click.option("--f-min-hz", type=float, default=1.0, show_default=True, help="Lowest frequency, Hz.")
@click.option("--f-max-hz", type=float, default=100.0, show_default=True, help="Highest frequency, Hz.")
@click.option("--n-freq", type=int, default=40, show_default=True, help="Log-spaced frequencies.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (schema in the README).")
@click.pass_context
def sidf_cmd(ctx: click.Context, axis_name: str, amplitudes: str, method: str, closed_loop: bool, f_min_hz: float,
             f_max_hz: float, n_freq: int, as_json: bool) -> None:
    """Sinusoidal-input describing function G(jw; a) of an axis's nonlinear drive (paper Fig. 9)."""
    import numpy as np

    from .nonlinear import describing_function_map, get_nonlinear_axis

    amps = _amplitude_list(amplitudes)
    _check_band(f_min_hz, f_max_hz, zero_ok=False)
    if n_freq < 2:
        raise ParameterError(f"--n-freq={n_freq} must be >= 2")
    axis = get_nonlinear_axis(axis_name)
    model = axis.servo if closed_loop else axis.drive
    f = np.logspace(math.log10(f_min_hz), math.log10(f_max_hz), n_freq)
    with _progress(ctx, "sine dwell") as cb:
        # the map reports the fraction done; only the sine-dwell simulation is long enough for a bar
        progress = (lambda fraction: cb(int(fraction * 1000), 1000)) if method == "simulate" and cb.enabled else None
        dfm = describing_function_map(model, f, amps, method=method, progress=progress)
    if as_json:
        echo_json({"axis": axis.name, **dfm.to_dict()})
        return
    loop = "velocity servo, velocity-command input" if closed_loop else "open-loop drive, current-command input"
    click.echo(f"axis {axis.name}: describing function G(jw; a) by {method} ({loop}), "
               f"{dfm.output} per {dfm.input} [{dfm.unit}]")
    picks = np.unique(np.linspace(0, f.size - 1, min(f.size, 9)).round().astype(int))
    click.echo("  a %     " + "".join(f"{f[j]:>14.3g}" for j in picks) + "   (Hz)")
    for i, a in enumerate(dfm.amplitudes_pct):
        cells = []
        for j in picks:
            mag, ph = dfm.mag_db[i, j], dfm.phase_deg[i, j]
            cells.append(f"{mag:7.1f}/{ph:5.0f}" if np.isfinite(mag) else f"{'stuck':>13}")
        click.echo(f"  {a:<8g}" + "".join(f"{c:>14}" for c in cells))
    click.echo("  (magnitude dB / phase deg)")
    if dfm.thd is not None:
        worst = np.nanmax(dfm.thd, axis=1)
        click.echo("  max distortion: " + ", ".join(f"{a:g} %: {100 * w:.1f} %" for a, w in zip(dfm.amplitudes_pct, worst)))


# --------------------------------------------------------------- entry point
def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (used by the console script)."""
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        cli.main(args=args, prog_name="drivefreq", standalone_mode=False, obj={"argv": args})
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.exceptions.Abort:
        click.echo("drivefreq: aborted", err=True)
        return EXIT_FAILED
    except click.UsageError as exc:
        cmd = exc.ctx.command_path if exc.ctx is not None else "drivefreq"
        click.echo(f"{cmd}: error: {exc.format_message()} (see '{cmd} --help')", err=True)
        return EXIT_BAD_INPUT
    except click.ClickException as exc:
        click.echo(f"drivefreq: error: {exc.format_message()}", err=True)
        return EXIT_BAD_INPUT
    except (ParameterError, DataError) as exc:
        click.echo(f"drivefreq: error: {exc}", err=True)
        return EXIT_BAD_INPUT
    except (FitError, DrivefreqError) as exc:
        click.echo(f"drivefreq: failed: {exc}", err=True)
        return EXIT_FAILED
    except KeyboardInterrupt:
        click.echo("drivefreq: interrupted", err=True)
        return 130
    except OSError as exc:
        name = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        click.echo(f"drivefreq: error:{name} {exc.strerror or exc}", err=True)
        return EXIT_FAILED
    except Exception as exc:  # a bug: say so in one line, keep the traceback on request
        if os.environ.get("DRIVEFREQ_DEBUG"):
            traceback.print_exc()
        click.echo(f"drivefreq: internal error: {type(exc).__name__}: {exc} "
                   "(a bug; rerun with DRIVEFREQ_DEBUG=1 for the traceback)", err=True)
        return EXIT_FAILED
    return EXIT_OK

