"""`drivefreq bode`: default output, options, stage times, exit codes, determinism, size."""

from __future__ import annotations

import os
import re

import pytest

from _htmlcheck import parse
from drivefreq.cli import main

pytest.importorskip("drivefreq.report")


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def default_report(tmp_path_factory):
    """The default report, written once into a fresh current directory."""
    cwd = tmp_path_factory.mktemp("cwd")
    old = os.getcwd()
    os.chdir(cwd)
    try:
        code = main(["--quiet", "bode", "--axis", "base"])
    finally:
        os.chdir(old)
    assert code == 0
    return cwd / "drivefreq-base.html"


def test_bode_writes_drivefreq_axis_html_in_the_current_directory(default_report):
    assert default_report.is_file()
    assert default_report.name == "drivefreq-base.html"


def test_default_report_is_under_3_mb_and_self_contained(default_report):
    assert default_report.stat().st_size < 3_000_000
    s = parse(default_report.read_text(encoding="utf-8"))
    assert s.external_references() == [] and s.scripts == 0
    assert all(n == 1 for n in s.figures.values()) and s.svg_outside_figures == 0


def test_bode_prints_the_path_at_the_end_and_stage_times_with_verbose(capsys, tmp_path):
    out_file = tmp_path / "r.html"
    code, out, err = run(capsys, "bode", "--axis", "base", "--out", str(out_file), "--verbose")
    assert code == 0
    assert out.strip().splitlines()[-1] == str(out_file)
    stages = re.findall(r"^  (.+?)\s+(\d+\.\d\d) s$", err, flags=re.M)
    names = [n.strip() for n, _ in stages]
    assert names[-1] == "total" and {"model", "html", "write"} <= set(names)
    parts = sum(float(t) for n, t in stages if n.strip() != "total")
    total = float(stages[-1][1])
    # the stages cover the command: their sum is the total up to rounding (0.01 s per printed stage)
    assert parts <= total + 0.01 * len(stages)


def test_bode_is_silent_on_stderr_without_verbose(capsys, tmp_path):
    code, out, err = run(capsys, "bode", "--axis", "base", "--out", str(tmp_path / "r.html"))
    assert code == 0 and err == ""


def test_same_seed_gives_byte_identical_report(capsys, tmp_path):
    a, b = tmp_path / "a.html", tmp_path / "b.html"
    assert run(capsys, "bode", "--axis", "base", "--seed", "3", "--out", str(a))[0] == 0
    assert run(capsys, "bode", "--axis", "base", "--seed", "3", "--out", str(b))[0] == 0
    ta, tb = a.read_text(encoding="utf-8"), b.read_text(encoding="utf-8")
    # the command line (with its --out) is part of the provenance: compare with it normalized
    assert ta.replace(str(a), "OUT") == tb.replace(str(b), "OUT")


def test_bode_report_names_the_command_line(capsys, tmp_path):
    out_file = tmp_path / "r.html"
    run(capsys, "bode", "--axis", "base", "--out", str(out_file), "--seed", "4")
    assert f"drivefreq bode --axis base --out {out_file} --seed 4" in out_file.read_text(encoding="utf-8")


def test_bode_with_an_effect_shows_it_in_the_transfer_function(capsys, tmp_path):
    out_file = tmp_path / "r.html"
    code, _, err = run(capsys, "bode", "--axis", "base", "--effect", "time-delay:delay_s=0.002",
                       "--out", str(out_file))
    assert code == 0, err
    assert "exp(−s·0.002 s)" in out_file.read_text(encoding="utf-8")


def test_bode_first_order_model_of_a_resonant_axis_is_its_rigid_approximation(capsys, tmp_path):
    out_file = tmp_path / "r.html"
    code, _, err = run(capsys, "bode", "--axis", "base", "--model", "first-order", "--out", str(out_file))
    assert code == 0, err
    # Kt/((Jm+Jl)s + Bm+Bl): pole (Bm+Bl)/(Jm+Jl) = 36.9e-3/1.985e-3 = 18.6 rad/s (paper eq. 4 form)
    assert "26.7/(18.6)" in out_file.read_text(encoding="utf-8")


@pytest.mark.parametrize("args,match", [
    (("bode",), "Missing option '--axis'"),
    (("bode", "--axis", "elbow"), "axis='elbow' is not known"),
    (("bode", "--axis", "base", "--seed", "-1"), "Invalid value for '--seed'"),
    (("bode", "--axis", "base", "--effect", "backlash:gap=1"), "effect 'backlash' is not a linear effect"),
    (("bode", "--axis", "wrist-twist", "--model", "two-inertia"), "does not fit axis 'wrist-twist'"),
    (("bode", "--axis", "base", "--out", "/nonexistent-dir/r.html"), "does not exist"),
])
def test_bode_bad_input_is_one_line_with_exit_2(capsys, args, match):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert match in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bode_out_to_a_directory_is_exit_2_before_any_computation(capsys, tmp_path, monkeypatch):
    import drivefreq.report.job as job

    def must_not_run(*a, **k):
        raise AssertionError("the report was computed before the output path was checked")

    monkeypatch.setattr(job, "build_report", must_not_run)
    code, _, err = run(capsys, "bode", "--axis", "base", "--out", str(tmp_path))
    assert code == 2 and "is a directory" in err and len(err.strip().splitlines()) == 1


def test_bode_never_overwrites_its_input_file(capsys, tmp_path):
    axes = tmp_path / "axes.toml"
    axes.write_text('[axes.spindle]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
                    'damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n')
    before = axes.read_text()
    code, _, err = run(capsys, "bode", "--axis", "spindle", "--axes-file", str(axes), "--out", str(axes))
    assert code == 2 and "refusing to overwrite" in err
    assert axes.read_text() == before


def test_bode_failure_in_a_computation_is_exit_1(capsys, tmp_path, monkeypatch):
    from drivefreq.errors import FitError
    import drivefreq.report.job as job

    def failing(*a, **k):
        raise FitError("the fit did not converge")

    monkeypatch.setattr(job, "build_report", failing)
    code, _, err = run(capsys, "bode", "--axis", "base", "--out", str(tmp_path / "r.html"))
    assert code == 1 and "failed: the fit did not converge" in err
    assert not (tmp_path / "r.html").exists()


def test_bode_open_hands_the_file_to_the_browser(capsys, tmp_path, monkeypatch):
    import webbrowser

    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    out_file = tmp_path / "r.html"
    code, _, _ = run(capsys, "bode", "--axis", "base", "--out", str(out_file), "--open")
    assert code == 0 and opened == [out_file.resolve().as_uri()]


def test_default_name_is_made_safe_for_odd_axis_names(capsys, tmp_path, monkeypatch):
    axes = tmp_path / "axes.toml"
    axes.write_text('[axes."gantry/x y"]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
                    'damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n')
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "bode", "--axis", "gantry/x y", "--axes-file", str(axes))
    assert code == 0, err
    assert out.strip() == "drivefreq-gantry_x_y.html" and (tmp_path / "drivefreq-gantry_x_y.html").is_file()


def test_every_option_of_every_command_has_help_and_units_where_physical(capsys):
    import click

    from drivefreq.cli import cli

    code, out, _ = run(capsys, "--help")
    assert code == 0 and "bode" in out and "--version" in out and "--quiet" in out
    for name, cmd in cli.commands.items():
        code, out, _ = run(capsys, name, "--help")
        assert code == 0
        for param in cmd.params:
            if isinstance(param, click.Option) and param.name != "help":
                assert param.help, f"{name} {param.opts[0]} has no help text"
    bode = cli.commands["bode"]
    texts = {p.opts[0]: p.help for p in bode.params if isinstance(p, click.Option)}
    assert "Hz" in texts["--data"] and "Hz" in texts["--effect"] and "(s)" in texts["--effect"]
    assert "seconds" in texts["--verbose"]
