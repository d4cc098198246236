"""`drivefreq bode`: default output, options, stage times, exit codes, determinism, size."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tests._bode_run import default_run
from tests._htmlcheck import parse

pytest.importorskip("drivefreq.report")


@pytest.fixture(scope="module")
def default_runs():
    """The main job as a user runs it (shared with the screenshot test), and the same job again through
    the library with a second process forced (the command uses one only when a core is free for it, which
    on a busy machine it is not): the two reports must be byte-identical."""
    first = default_run()
    from drivefreq import get_axis
    from drivefreq.jobs import bode_report
    from drivefreq.report import render_html

    second = render_html(bode_report(get_axis("base"), seed=3, command=first["command"], parallel=True).report)
    return [first, {"text": second}]


@pytest.fixture()
def light(monkeypatch):
    """Skip the simulated test and the describing-function map (for tests of CLI wiring only)."""
    import drivefreq.jobs.bode as job
    import drivefreq.jobs.bode_parts as parts

    monkeypatch.setattr(job, "default_measurement", lambda axis, *, seed, progress=None: ([], "no simulated test"))
    monkeypatch.setattr(parts, "default_describing", lambda axis, progress=None: (None, None, ""))


def test_bode_writes_drivefreq_axis_html_in_the_current_directory(default_runs):
    run0 = default_runs[0]
    assert run0["code"] == 0, run0["err"]
    assert run0["file"].is_file()
    assert run0["out"].strip().splitlines()[-1] == "drivefreq-base.html"  # the path, printed at the end


def test_default_report_is_under_3_mb_and_self_contained(default_runs):
    f = default_runs[0]["file"]
    assert f.stat().st_size < 3_000_000
    s = parse(f.read_text(encoding="utf-8"))
    assert s.external_references() == [] and s.scripts == 0
    assert all(n == 1 for n in s.figures.values()) and s.svg_outside_figures == 0


def test_default_report_has_all_seven_sections_when_every_part_is_installed(default_runs):
    for module in ("drivefreq.measure", "drivefreq.analysis", "drivefreq.nonlinear"):
        pytest.importorskip(module)
    from drivefreq.report import SECTION_IDS

    text = default_runs[0]["file"].read_text(encoding="utf-8")
    assert parse(text).sections == [s for s in SECTION_IDS if s != "fleet"]  # fleet: its own report
    assert "Not in this report" not in text


def test_the_default_report_designs_the_loop_on_the_model_the_comparison_ends_at(default_runs):
    s = parse(default_runs[0]["file"].read_text(encoding="utf-8"))
    assert {"design-open-loop", "design-nichols", "design-sensitivity"} <= set(s.figures)
    text = s.all_text
    assert "motor loop" in text and "load loop" in text and "with the suggested notch" in text
    assert "Next steps" in text and "Try the suggested notch on the load loop" in text


def test_verbose_prints_the_time_of_each_stage(default_runs):
    err = default_runs[0]["err"]
    stages = re.findall(r"^  (.+?)\s+(\d+\.\d\d) s$", err, flags=re.M)
    names = [n.strip() for n, _ in stages]
    assert names[-1] == "total" and {"model", "sections", "html", "write"} <= set(names)
    assert {"loop design", "loop design (parallel)"} & set(names)
    # the command says whether it used a second process, and why
    chose = r"(a second process|one process): \d+\.\d of \d+ cores free (now|of the 1-minute load average)"
    assert any(re.fullmatch(chose, n) for n in names)
    # stages run in a second process overlap the others and are not part of the sum
    parts = sum(
        float(t) for n, t in stages if n.strip() != "total" and "(parallel)" not in n and not n.startswith("of which")
    )
    total = float(stages[-1][1])
    # the stages cover the command: their sum is the total up to rounding (0.005 s per printed stage)
    assert parts <= total + 0.01 * len(stages)
    assert total > 0.5 * parts


def test_without_verbose_nothing_goes_to_stderr(tmp_path, light, run_cli):
    code, out, err = run_cli("bode", "--axis", "base", "--out", str(tmp_path / "r.html"))
    assert code == 0 and err == "" and out.strip() == str(tmp_path / "r.html")


def test_same_seed_gives_a_byte_identical_report(default_runs):
    a = default_runs[0]["file"].read_bytes()
    assert a == default_runs[1]["text"].encode("utf-8")


def test_bode_report_names_the_command_line_and_seed(default_runs):
    text = default_runs[0]["file"].read_text(encoding="utf-8")
    assert default_runs[0]["command"] in text


def test_a_failed_comparison_still_writes_the_report_and_exits_1(tmp_path, monkeypatch, frf_file, run_cli):
    import drivefreq.jobs.bode as job
    from drivefreq.errors import FitError

    def no_convergence(*a, **k):
        raise FitError("the two-inertia fit did not converge from 12 starts")

    monkeypatch.setattr(job, "compare_model", no_convergence)
    out_file = tmp_path / "r.html"
    code, out, err = run_cli("bode", "--axis", "base", "--data", str(frf_file), "--out", str(out_file))
    assert code == 1 and len(err.strip().splitlines()) == 1
    assert "comparison: the two-inertia fit did not converge" in err and str(out_file) in err
    assert out.strip() == str(out_file)
    text = out_file.read_text(encoding="utf-8")
    assert "the comparison failed: the two-inertia fit did not converge" in text
    assert "errors" not in parse(text).sections


def test_bode_with_an_effect_shows_it_in_the_transfer_function(tmp_path, light, run_cli):
    out_file = tmp_path / "r.html"
    code, _, err = run_cli("bode", "--axis", "base", "--effect", "time-delay:delay_s=0.002", "--out", str(out_file))
    assert code == 0, err
    assert "exp(−s·0.002 s)" in out_file.read_text(encoding="utf-8")


def test_bode_first_order_model_of_a_resonant_axis_is_its_rigid_approximation(tmp_path, light, run_cli):
    out_file = tmp_path / "r.html"
    code, _, err = run_cli("bode", "--axis", "base", "--model", "first-order", "--out", str(out_file))
    assert code == 0, err
    # Kt/((Jm+Jl)s + Bm+Bl): pole (Bm+Bl)/(Jm+Jl) = 36.9e-3/1.985e-3 = 18.6 rad/s (paper eq. 4 form)
    assert "26.7/(18.6)" in out_file.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "args,match",
    [
        (("bode",), "Missing option '--axis'"),
        (("bode", "--axis", "elbow"), "axis='elbow' is not known"),
        (("bode", "--axis", "base", "--seed", "-1"), "--seed=-1 must be an integer >= 0"),
        (
            ("bode", "--axis", "base", "--effect", "backlash:gap=1"),
            "--effect='backlash:gap=1': effect 'backlash' is not a linear effect",
        ),
        (
            ("bode", "--axis", "base", "--effect", "structural-mode:f_hz=-3"),
            "--effect='structural-mode:f_hz=-3': f_hz=-3.0 must be finite and > 0 Hz",
        ),
        (("bode", "--axis", "wrist-twist", "--model", "two-inertia"), "does not fit axis 'wrist-twist'"),
        (("bode", "--axis", "base", "--out", "/nonexistent-dir/r.html"), "does not exist"),
    ],
)
def test_bode_bad_input_is_one_line_with_exit_2(args, match, run_cli):
    code, out, err = run_cli(*args)
    assert code == 2
    assert match in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bode_out_to_a_directory_is_exit_2_before_any_computation(tmp_path, monkeypatch, run_cli):
    import drivefreq.jobs.bode as job

    def must_not_run(*a, **k):
        raise AssertionError("the report was computed before the output path was checked")

    monkeypatch.setattr(job, "bode_report", must_not_run)
    code, _, err = run_cli("bode", "--axis", "base", "--out", str(tmp_path))
    assert code == 2 and "is a directory" in err and len(err.strip().splitlines()) == 1


def test_bode_never_overwrites_its_input_file(tmp_path, run_cli):
    axes = tmp_path / "axes.toml"
    axes.write_text(
        '[axes.spindle]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
        "damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n"
    )
    before = axes.read_text()
    code, _, err = run_cli("bode", "--axis", "spindle", "--axes-file", str(axes), "--out", str(axes))
    assert code == 2 and "refusing to overwrite" in err
    assert axes.read_text() == before


def test_bode_failure_in_a_computation_is_exit_1(tmp_path, monkeypatch, light, run_cli):
    import drivefreq.report as report
    from drivefreq.errors import FitError

    def failing(*a, **k):
        raise FitError("the fit did not converge")

    monkeypatch.setattr(report, "build_report", failing)
    code, _, err = run_cli("bode", "--axis", "base", "--out", str(tmp_path / "r.html"))
    assert code == 1 and "failed: the fit did not converge" in err
    assert not (tmp_path / "r.html").exists()


def test_bode_open_hands_the_file_to_the_browser(tmp_path, monkeypatch, light, run_cli):
    import webbrowser

    opened = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    out_file = tmp_path / "r.html"
    code, _, _ = run_cli("bode", "--axis", "base", "--out", str(out_file), "--open")
    assert code == 0 and opened == [out_file.resolve().as_uri()]


def test_default_name_is_made_safe_for_odd_axis_names(tmp_path, monkeypatch, light, run_cli):
    axes = tmp_path / "axes.toml"
    axes.write_text(
        '[axes."gantry/x y"]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
        "damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n"
    )
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli("bode", "--axis", "gantry/x y", "--axes-file", str(axes))
    assert code == 0, err
    assert out.strip() == "drivefreq-gantry_x_y.html" and (tmp_path / "drivefreq-gantry_x_y.html").is_file()


def test_every_option_of_every_command_has_help_and_units_where_physical(run_cli):
    import click

    from drivefreq.cli import cli

    code, out, _ = run_cli("--help")
    assert code == 0 and "bode" in out and "--version" in out and "--quiet" in out
    for name, cmd in cli.commands.items():
        code, out, _ = run_cli(name, "--help")
        assert code == 0
        for param in cmd.params:
            if isinstance(param, click.Option) and param.name != "help":
                assert param.help, f"{name} {param.opts[0]} has no help text"
    bode = cli.commands["bode"]
    texts = {p.opts[0]: p.help for p in bode.params if isinstance(p, click.Option)}
    assert "Hz" in texts["--data"] and "Hz" in texts["--effect"] and "(s)" in texts["--effect"]
    assert "seconds" in texts["--verbose"]


@pytest.fixture()
def frf_file(tmp_path):
    """An FRF CSV written by drivefreq.measure: the base model plus seeded 2 % noise (test data)."""
    measure = pytest.importorskip("drivefreq.measure")
    from drivefreq import get_axis

    f = np.linspace(1.0, 50.0, 99)
    frf = get_axis("base").model.frequency_response(f, output="motor-velocity")
    rng = np.random.default_rng(8)
    std = 0.02 * np.abs(frf.h)
    frf = frf.replace(
        h=frf.h + std / np.sqrt(2) * (rng.standard_normal(99) + 1j * rng.standard_normal(99)),
        std=std,
        metadata={"operator": "<script>alert(1)</script>"},
    )
    return measure.write_frf(frf, tmp_path / "bench frf.csv")


def test_bode_with_data_reports_the_file_its_hash_and_escapes_its_metadata(tmp_path, frf_file, light, run_cli):
    import hashlib

    out_file = tmp_path / "r.html"
    code, out, err = run_cli("bode", "--axis", "base", "--data", str(frf_file), "--out", str(out_file))
    assert code == 0, err
    text = out_file.read_text(encoding="utf-8")
    assert hashlib.sha256(frf_file.read_bytes()).hexdigest() in text
    assert "bench frf.csv" in text
    assert "<script>alert(1)</script>" not in text and "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    s = parse(text)
    assert s.scripts == 0 and "bode-motor-velocity-current" in s.figures


def test_bode_refuses_to_write_over_its_data_file(frf_file, light, run_cli):
    before = frf_file.read_bytes()
    code, _, err = run_cli("bode", "--axis", "base", "--data", str(frf_file), "--out", str(frf_file))
    assert code == 2 and "refusing to overwrite" in err and len(err.strip().splitlines()) == 1
    assert frf_file.read_bytes() == before


def test_bode_with_a_malformed_data_file_names_the_file_with_exit_2(tmp_path, run_cli):
    pytest.importorskip("drivefreq.measure")
    bad = tmp_path / "bad.csv"
    bad.write_text("this is not an FRF file\n1,2,3\n")
    code, _, err = run_cli("bode", "--axis", "base", "--data", str(bad), "--out", str(tmp_path / "r.html"))
    assert code == 2 and str(bad) in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_compare_out_writes_the_report_and_never_its_input(tmp_path, frf_file, run_cli):
    pytest.importorskip("drivefreq.analysis")
    import hashlib

    before = frf_file.read_bytes()
    code, _, err = run_cli("compare", str(frf_file), "--out", str(frf_file))
    assert code == 2 and "refusing to overwrite" in err and frf_file.read_bytes() == before
    out_file = tmp_path / "cmp.html"
    code, _, err = run_cli("compare", str(frf_file), "--out", str(out_file))
    assert code == 0, err
    text = out_file.read_text(encoding="utf-8")
    assert hashlib.sha256(before).hexdigest() in text  # the input is hashed into the provenance
    assert parse(text).sections == ["summary", "bode", "errors", "missing", "parameters"]
