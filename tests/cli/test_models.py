"""CLI: `drivefreq axes`, `drivefreq model`, exit codes and one-line errors."""

import json

import pytest

from drivefreq import AXES, __version__, parse


def test_axes_lists_every_preset_one_line_each(run_cli):
    code, out, err = run_cli("axes")
    assert code == 0 and err == ""
    lines = out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == list(AXES)


def test_model_json_has_the_documented_schema(run_cli):
    code, out, _ = run_cli("model", "--axis", "base", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["axis"] == "base" and doc["model"] == "two-inertia"
    assert doc["parameters"]["stiffness"] == AXES["base"].model.stiffness
    wm = doc["transfer_functions"]["wm/ic"]
    assert wm["dc_gain"] == pytest.approx(26.7, rel=0.01)
    # the printed factored form parses back to the model's response within its 3 digits
    g = parse(wm["factored"]).rational()
    h = AXES["base"].model.frequency_response([1.0, 9.6, 30.0], output="motor-velocity").h
    assert abs(g.response([1.0, 9.6, 30.0]) / h - 1).max() < 0.02
    names = [m["name"] for m in doc["modes"]]
    assert names == ["rigid-body", "torsional"]
    for m in doc["modes"]:
        assert set(m) >= {"name", "f_hz", "zeta", "tau_s"}
    rigid = doc["modes"][0]
    assert rigid["f_hz"] is None and rigid["tau_s"] == pytest.approx(0.0487, rel=0.01)


def test_model_text_leaves_absent_values_out(run_cli):
    code, out, _ = run_cli("model", "--axis", "base")
    assert code == 0
    modes = {
        ln.split()[0]: ln
        for ln in out.splitlines()
        if ln.startswith("    ") and ln.split()[0] in ("rigid-body", "torsional")
    }
    assert modes["rigid-body"].split()[1:] == ["tau", "0.04868", "s"]  # a real pole: no f, no zeta
    assert modes["torsional"].split()[1:] == ["f", "9.607", "Hz", "zeta", "0.290"]  # a pair: no tau
    assert "—" not in out.split("modes:")[1]


def test_model_text_output_for_a_first_order_axis(run_cli):
    code, out, _ = run_cli("model", "--axis", "wrist-twist")
    assert code == 0
    assert "first-order" in out and "(74.4)" in out


def test_user_axes_file_feeds_axes_and_model(tmp_path, run_cli):
    p = tmp_path / "axes.toml"
    p.write_text(
        '[axes.spindle]\nmodel = "first-order"\ninertia_motor = 1e-4\ninertia_load = 0\n'
        "damping_motor = 1e-3\ndamping_load = 0\ntorque_constant = 0.2\n"
    )
    code, out, _ = run_cli("axes", "--axes-file", str(p))
    assert code == 0 and out.strip().splitlines()[-1].startswith("spindle")
    code, out, _ = run_cli("model", "--axis", "spindle", "--axes-file", str(p), "--json")
    assert code == 0 and json.loads(out)["transfer_functions"]["wm/ic"]["dc_gain"] == pytest.approx(200.0)


@pytest.mark.parametrize(
    "args,match",
    [
        (("model", "--axis", "elbow"), "axis='elbow' is not known"),
        (("model",), "Missing option '--axis'"),
        (("model", "--axis", "base", "--model", "rigid"), "Invalid value for '--model'"),
        (("model", "--axis", "wrist-twist", "--model", "two-inertia"), "needs a resonant axis"),
        (("bogus",), "No such command 'bogus'"),
        (("axes", "--axes-file", "/nonexistent/axes.toml"), "no such parameter file"),
    ],
)
def test_bad_input_is_one_line_on_stderr_with_exit_2(args, match, run_cli):
    code, out, err = run_cli(*args)
    assert code == 2
    assert out == ""
    assert match in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_bad_parameter_file_names_the_key(tmp_path, run_cli):
    p = tmp_path / "axes.toml"
    p.write_text('[axes.x]\nmodel = "first-order"\ninertia_motr = 1\n')
    code, _, err = run_cli("axes", "--axes-file", str(p))
    assert code == 2 and "axes.x.inertia_motr is not a parameter" in err and str(p) in err


def test_version_and_help(run_cli):
    code, out, _ = run_cli("--version")
    assert code == 0 and __version__ in out
    code, out, _ = run_cli("model", "--help")
    assert code == 0 and "--axis" in out and "--json" in out


def test_internal_errors_are_one_line_not_a_traceback(monkeypatch, run_cli):
    import drivefreq.jobs as jobs

    def boom(axis, **options):
        raise ZeroDivisionError("oops")

    monkeypatch.setattr(jobs, "model_summary", boom)
    code, _, err = run_cli("model", "--axis", "base")
    assert code == 1 and "internal error: ZeroDivisionError: oops" in err and "Traceback" not in err


def test_progress_callback_is_silent_off_a_terminal(capsys):
    from drivefreq.cli import _Progress

    with _Progress("work", enabled=False) as cb:
        for i in range(5):
            cb(i + 1, 5)
    assert capsys.readouterr().err == ""


def test_progress_callback_draws_a_bar_when_enabled(capsys):
    from drivefreq.cli import _Progress

    with _Progress("work", enabled=True) as cb:
        for i in range(5):
            cb(i + 1, 5)
    assert "work" in capsys.readouterr().err


def test_library_parameter_names_become_the_options_as_typed():
    from drivefreq.cli import _typed

    names = {"fs_hz": "--fs-hz", "f_hi_hz": "--f-max-hz", "output": "--output", "nperseg": "--nperseg"}
    assert (
        _typed("f_hi_hz=600.0 must lie below fs_hz/2 (fs_hz=1000)", names)
        == "--f-max-hz=600.0 must lie below --fs-hz/2 (--fs-hz=1000)"
    )
    # a plain word is a parameter only as word= or word[...]; dotted and longer names are not touched
    assert _typed("output='x' is not an output; nperseg[0]=3", names) == "--output='x' is not an output; --nperseg[0]=3"
    assert _typed("excitation.f_hi_hz=3 and fs_hz_total=2", names) == "excitation.f_hi_hz=3 and fs_hz_total=2"


def test_a_data_error_about_the_file_keeps_the_files_names(tmp_path, run_cli):
    rec = tmp_path / "rec.csv"
    rec.write_text("# fs_hz: -5\na,b\n1,2\n3,4\n")
    code, out, err = run_cli("frf", rec, "--input", "a", "--output", "b", "--fs-hz", 10, "--out", tmp_path / "o.csv")
    # the header's fs_hz is the file's, not the --fs-hz option: the message names it as the file does
    assert code == 2 and f"{rec} line 1: fs_hz='-5' must be > 0 Hz" in err and "--fs-hz" not in err
