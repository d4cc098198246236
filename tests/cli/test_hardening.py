"""Issue 18, case by case: nothing a user has is lost, every input bounded, interrupts clean, messages short.

Each test names the issue's case it covers (``case N``); the processes
(orphans, Ctrl-C at random moments, SIGTERM) are in
``tests/project/test_processes.py``, the fuzz tests of every reader in
``tests/measure/test_fuzz_readers.py``. The commands run in-process
(``run_cli``), with short options, so this table takes a few seconds.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import sys
from pathlib import Path

import numpy as np
import pytest

import drivefreq as df
from drivefreq.errors import DataError, ParameterError

AXES_TOML = """[axes.gx]
model = "two-inertia"
current_limit_a = 5
inertia_motor = 2.0e-3
inertia_load = 1.5e-3
damping_motor = 0.02
damping_load = 0.0
stiffness = 3.0
shaft_damping = 0.01
torque_constant = 0.9
"""
GX = {
    "model": "two-inertia",
    "current_limit_a": 5,
    "inertia_motor": 2.0e-3,
    "inertia_load": 1.5e-3,
    "damping_motor": 0.02,
    "damping_load": 0.0,
    "stiffness": 3.0,
    "shaft_damping": 0.01,
    "torque_constant": 0.9,
}
QUICK = ["--duration-s", "2", "--fs-hz", "500", "--nperseg", "256", "--f-max-hz", "50"]


def _frf(n: int = 40, *, scale: float = 1.0, f_hi: float = 100.0, seed: int = 0) -> df.FRF:
    """The base axis's response with 3 % circular noise and its std (a measured-style FRF)."""
    f = np.linspace(1.0, f_hi, n)
    h = df.get_axis("base").model.frequency_response(f, output="motor-velocity", input="current").h * scale
    rng = np.random.default_rng(seed)
    std = 0.03 * np.abs(h)
    h = h + std * (rng.normal(size=n) + 1j * rng.normal(size=n)) / np.sqrt(2)
    return df.FRF(f_hz=f, h=h, std=std, input="current", output="motor-velocity")


def _one_line(err: str, limit: int = 700) -> bool:
    return err.endswith("\n") and err.count("\n") == 1 and len(err) < limit and "Traceback" not in err


@pytest.fixture
def axes_file(tmp_path):
    p = tmp_path / "axes.toml"
    p.write_text(AXES_TOML)
    return p


# ------------------------------------------------------------ data damaged
def test_case1_measure_never_writes_over_its_axes_file(axes_file, tmp_path, run_cli):
    before = axes_file.read_bytes()
    for args in (["--out", axes_file], ["--out", tmp_path / "o.csv", "--time-series", tmp_path / "axes.toml"]):
        code, _, err = run_cli("measure", "--axis", "gx", "--axes-file", axes_file, *QUICK, *args)
        assert code == 2 and "is an input file" in err and _one_line(err), err
        assert axes_file.read_bytes() == before
    assert not (tmp_path / "o.csv").exists()  # checked before either output is written


def _special(kind: str, tmp_path: Path) -> Path:
    """A FIFO, socket or character device node under *tmp_path* (never a real /dev node: on a regression the
    rename would replace it, as it did the machine's /dev/null when these tests first ran on the old code)."""
    path = tmp_path / "o.csv"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "socket":
        sock = socket.socket(socket.AF_UNIX)
        sock.bind(str(path))
        sock.close()
    else:
        device = tmp_path / "null"
        try:
            os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a second node of /dev/null
        except (PermissionError, AttributeError):
            pytest.skip("creating a device node needs root")
        if kind == "device":
            return device
        path.symlink_to(device)
    return path


SPECIAL = ["fifo", "socket", "device", "link to a device"]


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX special files")
@pytest.mark.parametrize("kind", SPECIAL)
@pytest.mark.parametrize("command", ["measure", "bode"])
def test_case2_outputs_are_never_devices_fifos_or_sockets(kind, command, tmp_path, run_cli):
    target = _special(kind, tmp_path)
    mode = os.stat(target).st_mode
    args = ["measure", "--axis", "base", *QUICK] if command == "measure" else ["bode", "--axis", "base"]
    code, _, err = run_cli(*args, "--out", target)
    assert code == 2 and "drivefreq writes regular files only" in err and "--out=" in err and _one_line(err), err
    assert os.stat(target).st_mode == mode  # still the node it was (the rename did not replace it)


def test_case3_both_outputs_of_measure_are_checked_before_either_is_written(tmp_path, run_cli):
    out = tmp_path / "o.csv"
    code, _, err = run_cli("measure", "--axis", "base", *QUICK, "--out", out, "--time-series", tmp_path / "rec.txt")
    assert code == 2 and "--time-series=" in err and "must end in .csv, .npz, .mat, .uff, .unv" in err, err
    assert not out.exists() and _one_line(err)
    code, _, err = run_cli("measure", "--axis", "base", *QUICK, "--out", out, "--time-series", out)
    assert code == 2 and "is the same file as" in err and not out.exists()


def test_case12_an_output_ending_in_a_slash_is_an_error_not_the_file(tmp_path, run_cli):
    for command in (["measure", "--axis", "base", *QUICK], ["bode", "--axis", "base"]):
        code, _, err = run_cli(*command, "--out", f"{tmp_path}/o.csv/")
        assert code == 2 and "ends with '/', so it names a directory" in err and _one_line(err), err
        assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("where", ["fsync", "replace"])
@pytest.mark.parametrize("signal_like", [KeyboardInterrupt, SystemExit])
def test_case17_an_interrupted_write_leaves_the_old_file_and_no_temporary_file(
    tmp_path, monkeypatch, where, signal_like
):
    # the command line's SIGTERM/SIGHUP handler raises drivefreq.__main__.Interrupted, a BaseException as these
    from drivefreq import _files
    from drivefreq.__main__ import Interrupted

    out = tmp_path / "r.html"
    out.write_text("old report")

    def stop(*args):
        raise signal_like()

    monkeypatch.setattr(_files.os, where, stop)
    with pytest.raises(signal_like):
        _files.write_atomic(out, b"new report")
    monkeypatch.undo()
    assert out.read_text() == "old report" and [p.name for p in tmp_path.iterdir()] == ["r.html"]

    def term(*args):
        raise Interrupted(15)

    monkeypatch.setattr(_files.os, where, term)
    with pytest.raises(Interrupted):
        _files.write_atomic(out, b"new report")
    monkeypatch.undo()
    assert out.read_text() == "old report" and [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_the_output_policy_names_each_rule(tmp_path):
    from drivefreq._files import check_outputs

    data = tmp_path / "d.csv"
    data.write_text("x")
    with pytest.raises(ParameterError, match=r"output out='.*d\.csv' is an input file") as info:
        check_outputs({"out": data}, inputs=[data, None])
    assert info.value.parameter == "out"
    with pytest.raises(ParameterError, match=r"time_series='.*a\.csv' is the same file as out=") as info:
        check_outputs({"out": tmp_path / "a.csv", "time_series": str(tmp_path / "." / "a.csv")})
    assert info.value.parameter == "time_series"
    with pytest.raises(ParameterError, match=r"must end in \.html, not '\.csv'"):
        check_outputs({"out": tmp_path / "a.csv"}, suffixes={"out": (".html",)})
    assert check_outputs({"out": tmp_path / "a.csv", "time_series": None}) == {"out": tmp_path / "a.csv"}


# ---------------------------------------------------- internal errors, exit 1
def _deep_json(depth: int) -> str:
    return '{"axes": {"gx": ' + "[" * depth + "]" * depth + "}}"


@pytest.mark.parametrize(
    "name,text",
    [
        ("deep.json", _deep_json(100_000)),  # RecursionError in the decoder
        ("deep.toml", "x = " + "[" * 5000 + "]" * 5000 + "\n"),  # RecursionError in tomllib
        ("nested.json", _deep_json(20)),  # within Python's limits, beyond ours
    ],
)
def test_case4_deeply_nested_axes_files_are_refused(tmp_path, name, text, run_cli):
    path = tmp_path / name
    path.write_text(text)
    code, _, err = run_cli("axes", "--axes-file", path)
    assert code == 2 and "nested deeper than 16 levels" in err and str(path) in err and _one_line(err), err


def test_case4_nested_metadata_of_an_npz_recording_is_refused(tmp_path):
    path = tmp_path / "r.npz"
    np.savez(path, fs_hz=100.0, a=np.arange(10.0), drivefreq_metadata=np.array(_deep_json(50_000)))
    with pytest.raises(DataError, match=r"r\.npz: variable drivefreq_metadata: .*nested deeper than 16"):
        df.read_recording(path)


@pytest.mark.parametrize("key", ["stiffness", "current_limit_a"])
def test_case5_a_huge_json_integer_names_file_and_key(tmp_path, key, run_cli):
    path = tmp_path / "axes.json"
    path.write_text(json.dumps({"axes": {"gx": {**GX, key: 10**400}}}))
    code, _, err = run_cli("model", "--axis", "gx", "--axes-file", path, "--json")
    assert code == 2 and f"axes.gx.{key} is an integer beyond ±(2**63 - 1)" in err and str(path) in err, err
    assert _one_line(err)
    path.write_text('{"axes": {"gx": {"stiffness": ' + "9" * 5000 + "}}}")  # more digits than Python converts
    code, _, err = run_cli("axes", "--axes-file", path)
    assert code == 2 and "invalid JSON" in err and _one_line(err), err


def test_case6_a_list_where_the_model_name_goes_is_refused(tmp_path, run_cli):
    path = tmp_path / "axes.toml"
    path.write_text(AXES_TOML.replace('model = "two-inertia"', 'model = ["two-inertia"]'))
    code, _, err = run_cli("axes", "--axes-file", path)
    assert code == 2 and "axes.gx.model=list ['two-inertia'] is not a model" in err and _one_line(err), err


@pytest.mark.parametrize(
    "line,key",
    [
        ("stiffness = 1e308", "stiffness"),
        ("inertia_motor = 5e-324", "inertia_motor"),
        ("torque_constant = 1e-13", "torque_constant"),
    ],
)
def test_case7_parameters_outside_the_physical_range_are_refused_with_file_and_key(tmp_path, line, key, run_cli):
    path = tmp_path / "axes.toml"
    path.write_text("\n".join(line if ln.startswith(key + " ") else ln for ln in AXES_TOML.splitlines()))
    code, _, err = run_cli("model", "--axis", "gx", "--axes-file", path, "--json")
    assert code == 2 and f"axes.gx.{key}=" in err and "outside the physical range" in err and str(path) in err
    assert _one_line(err)


def test_case7_parameters_each_in_range_but_extreme_together_are_refused(tmp_path, run_cli):
    # each value in range, together a drive whose poles double precision does not separate
    spec = {
        "model": "two-inertia",
        "inertia_motor": 1e12,
        "inertia_load": 1e12,
        "damping_motor": 0.0038,
        "damping_load": 0.0,
        "stiffness": 1.8e-11,
        "shaft_damping": 1e-12,
        "torque_constant": 1e-12,
        "gear_ratio": 1e-12,
    }
    path = tmp_path / "axes.json"
    path.write_text(json.dumps({"axes": {"gx": spec}}))
    code, _, err = run_cli("model", "--axis", "gx", "--axes-file", path, "--json")
    assert code == 2 and "axes.gx: these parameters give a model whose modes cannot be computed" in err, err


@pytest.mark.parametrize("option,value", [("--fs-hz", "1e12"), ("--duration-s", "1e9")])
def test_case8_records_too_long_to_simulate_are_refused_up_front(tmp_path, option, value, run_cli):
    args = {"--fs-hz": "2000", "--duration-s": "60", option: value}
    code, _, err = run_cli(
        "measure", "--axis", "base", "--out", tmp_path / "o.csv", *[x for kv in args.items() for x in kv]
    )
    assert code == 2 and "--fs-hz × --duration-s" in err and "more than the limit of 8388608" in err, err
    assert _one_line(err) and not (tmp_path / "o.csv").exists()


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
@pytest.mark.parametrize(
    "args",
    [
        ["compare", "/dev/zero"],
        ["axes", "--axes-file", "/dev/zero"],
        ["frf", "/dev/zero", "--input", "a", "--output", "b", "--out", "{tmp}/o.csv"],
    ],
)
def test_case9_endless_inputs_are_read_up_to_the_cap_and_refused(tmp_path, args, run_cli):
    code, _, err = run_cli(*[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and "/dev/zero: more than" in err and "files may have at most" in err and _one_line(err), err


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX FIFOs")
def test_case9_a_fifo_without_a_writer_does_not_block(tmp_path):
    import subprocess

    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    # a separate process: a reader that blocks would fail the test by the timeout instead of hanging the suite
    res = subprocess.run(
        [sys.executable, "-m", "drivefreq", "compare", str(fifo)], capture_output=True, text=True, timeout=60
    )
    assert res.returncode == 2 and "empty file" in res.stderr and _one_line(res.stderr), res.stderr


@pytest.mark.parametrize("digits", ["٢٣.٥", "２３", "23.٥"])
def test_case10_numbers_in_non_ascii_digits_are_refused(tmp_path, digits, run_cli):
    text = df.measure.format_frf(_frf(3)).splitlines()
    text[-1] = ",".join([text[-1].split(",")[0], digits, *text[-1].split(",")[2:]])
    path = tmp_path / "u.csv"
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    code, _, err = run_cli("compare", path)
    assert code == 2 and "is not a number (only the ASCII digits 0-9 are read)" in err and _one_line(err), err
    rec = tmp_path / "r.csv"
    rec.write_text(f"# fs_hz: 100\nu,y\n1,2\n{digits},3\n", encoding="utf-8")
    with pytest.raises(DataError, match=r"r\.csv line 4: u=.* is not a number \(only the ASCII digits"):
        df.read_recording(rec)


def test_case11_an_option_given_twice_is_refused(tmp_path, run_cli):
    path = tmp_path / "f.csv"
    df.write_frf(_frf(), path)
    code, _, err = run_cli("compare", path, "--fix", "torque_constant=1", "--fix", "torque_constant=2")
    assert code == 2 and "'--fix': torque_constant is given twice (1 and 2)" in err and _one_line(err), err


# ------------------------------------------------- unclear or unbounded messages
@pytest.mark.parametrize(
    "content",
    [
        b"# format: drivefreq-frf " + b"1" * 2**20 + b"\n",  # a 1 MB version
        b"# format: drivefreq-frf 1\r# input: current\r" + b"1.0,2.0,3.0\r" * 4000,  # CR-only line ends
        b"# format: drivefreq-frf 1\n# " + b"k" * 2**20 + b": v\n# " + b"k" * 2**20 + b": v\n",  # a 1 MB key, twice
    ],
)
def test_case13_messages_quote_at_most_a_few_dozen_characters(tmp_path, content, run_cli):
    path = tmp_path / "f.csv"
    path.write_bytes(content)
    code, _, err = run_cli("compare", path)
    assert code == 2 and _one_line(err, limit=300) and str(path) in err, err


def test_case13_cr_only_line_ends_are_named(tmp_path):
    path = tmp_path / "f.csv"
    path.write_bytes(b"# format: drivefreq-frf 1\r# input: current\r")
    with pytest.raises(DataError, match=r"f\.csv: the lines end in CR only"):
        df.read_frf(path)


def test_the_cli_cuts_any_message_to_one_bounded_line(monkeypatch, run_cli):
    from drivefreq import jobs

    def long(*args, **kwargs):
        raise DataError("x\n" * 10_000)

    monkeypatch.setattr(jobs, "axis_lines", long)
    code, _, err = run_cli("axes")
    assert code == 2 and _one_line(err) and err.endswith("… (message cut)\n"), err[:200]


def test_case14_missing_samples_name_file_and_channel(tmp_path, run_cli):
    fs = 500.0
    t = np.arange(4000) / fs
    rng = np.random.default_rng(1)
    u = rng.normal(size=t.size)
    y = np.convolve(u, [0.5, 0.3, 0.2])[: t.size]
    y[1000:1500] = np.nan  # a burst of 500 dropouts
    rec = df.Recording(
        channels={"i_cmd": u, "tach": y}, fs_hz=fs, quantities={"i_cmd": "current", "tach": "motor-velocity"}
    )
    path = df.write_recording(rec, tmp_path / "r.npz")
    code, _, err = run_cli(
        "frf", path, "--input", "i_cmd", "--output", "tach", "--nperseg", 256, "--out", tmp_path / "o.csv"
    )
    assert code == 2 and _one_line(err), err
    assert f"{path}: channel 'tach' (the output) has 500 missing samples (NaN), first at sample 1000" in err


def test_case14_a_held_value_must_be_finite_in_the_options_terms(tmp_path, run_cli):
    path = tmp_path / "f.csv"
    df.write_frf(_frf(), path)
    code, _, err = run_cli("compare", path, "--fix", "torque_constant=nan")
    assert code == 2 and "--fix torque_constant=nan must be finite" in err and _one_line(err), err
    code, _, err = run_cli("compare", path, "--fix", "torque_constant=1e300")
    assert code == 2 and "--fix torque_constant=1e+300 is outside the physical range" in err, err
    with pytest.raises(ParameterError, match=r"fixed\[torque_constant\]=inf must be finite") as info:
        df.compare([_frf()], fixed={"torque_constant": float("inf")})
    assert info.value.parameter == "fixed[torque_constant]"


def test_case14_frf_values_out_of_the_fits_range_are_named(tmp_path, run_cli):
    path = tmp_path / "tiny.csv"
    df.write_frf(_frf(scale=1e-320), path)
    code, _, err = run_cli("compare", path)
    assert code == 2 and f"{path}: |h|=" in err and "outside the range the fit takes" in err, err
    assert "start value" not in err and _one_line(err)


@pytest.mark.parametrize(
    "value,why",
    [
        (np.arange(10.0) + 1j, "complex values"),
        (np.arange(20.0).reshape(2, 10), "2-D, shape 2×10, not a vector"),
        (np.array(["a", "b"]), "text"),
    ],
)
def test_case14_a_variable_that_is_no_channel_says_why(tmp_path, value, why):
    path = tmp_path / "r.npz"
    np.savez(path, fs_hz=100.0, i_cmd=np.arange(10.0), tach=value)
    rec = df.read_recording(path)
    with pytest.raises(DataError, match=rf"no channel 'tach'; the recording has i_cmd; not channels: tach \({why}\)"):
        rec.channel("tach")


def test_case14_an_infinite_current_limit_names_the_file(tmp_path, run_cli):
    path = tmp_path / "axes.toml"
    path.write_text(AXES_TOML.replace("current_limit_a = 5", "current_limit_a = inf"))
    code, _, err = run_cli("axes", "--axes-file", path)
    assert code == 2 and f"{path}: axes.gx.current_limit_a=inf must be finite" in err and _one_line(err), err


def test_case14_a_toml_file_with_a_byte_order_mark_is_read(tmp_path, run_cli):
    path = tmp_path / "axes.toml"
    path.write_bytes(b"\xef\xbb\xbf" + AXES_TOML.encode())
    code, out, err = run_cli("axes", "--axes-file", path)
    assert code == 0 and "gx" in out and err == "", err
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"axes": {"gx": GX}}).encode())
    assert "gx" in df.load_axes(path.rename(tmp_path / "axes.json"))


def test_every_axes_file_value_is_type_checked(tmp_path):
    for spec, rule in (
        ({**GX, "description": "two\nlines"}, r"description must be a string of one line"),
        ({**GX, "stiffness": [3.0]}, r"axes\.gx\.stiffness=\[3\.0\] must be a number"),
        ({**GX, "current_limit_a": "5"}, r"current_limit_a='5' must be a number > 0"),
    ):
        path = tmp_path / "axes.json"
        path.write_text(json.dumps({"axes": {"gx": spec}}))
        with pytest.raises(DataError, match=rule):
            df.load_axes(path)
    path.write_text(json.dumps({"axes": {"g" * 65: GX}}))
    with pytest.raises(DataError, match=r"axis name 'g+…' must be 1 to 64 printable characters"):
        df.load_axes(path)


# --------------------------------------------------------------- interrupts
def test_case15_ctrl_c_inside_a_command_is_exit_130_with_one_line(monkeypatch, run_cli):
    from drivefreq import jobs

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(jobs, "axis_lines", interrupted)
    code, out, err = run_cli("axes")
    assert (code, out, err) == (130, "", "drivefreq: interrupted\n")


def test_case15_the_console_script_turns_signals_and_early_interrupts_into_their_exit_codes(capsys):
    import signal

    from drivefreq.__main__ import Interrupted, main

    def during_import(argv):
        raise KeyboardInterrupt  # what Ctrl-C raises before the handlers exist

    def terminated(argv):
        raise Interrupted(signal.SIGTERM)

    def hung_up(argv):
        raise Interrupted(signal.SIGHUP)

    before = signal.getsignal(signal.SIGTERM)
    assert main([], run=during_import) == 130 and capsys.readouterr().err == "drivefreq: interrupted\n"
    assert main([], run=terminated) == 143 and capsys.readouterr().err == "drivefreq: terminated\n"
    assert main([], run=hung_up) == 129 and capsys.readouterr().err == "drivefreq: hung up\n"
    assert signal.getsignal(signal.SIGTERM) is before  # a call with arguments restores the handlers


def test_case15_the_handler_raises_once_then_ignores_further_signals():
    import signal

    from drivefreq.__main__ import Interrupted, _Handlers

    handlers = _Handlers(restore=True)
    with pytest.raises(Interrupted) as info:
        handlers(signal.SIGINT, None)
    assert info.value.signum == signal.SIGINT
    handlers(signal.SIGTERM, None)  # a second signal while the first unwinds: ignored
    assert handlers.caught == signal.SIGINT


@pytest.mark.skipif(not hasattr(__import__("signal"), "setitimer"), reason="needs SIGALRM")
def test_case15_a_signal_during_an_import_or_a_held_section_is_raised_when_it_is_done():
    import signal

    from drivefreq import _interrupts
    from drivefreq.__main__ import Interrupted, _Handlers

    handlers = _Handlers(restore=True)
    with handlers:
        with _interrupts.held():
            handlers(signal.SIGTERM, None)  # held: no exception here
            assert handlers.held == signal.SIGTERM and handlers.caught is None
            signal.setitimer(signal.ITIMER_REAL, 0.0)  # the retry is driven by hand below
            handlers(signal.SIGALRM, None)  # still inside: held again
            signal.setitimer(signal.ITIMER_REAL, 0.0)
        with pytest.raises(Interrupted) as info:
            handlers(signal.SIGALRM, None)  # the retry after the section raises it
        assert info.value.signum == signal.SIGTERM
        handlers(signal.SIGALRM, None)  # nothing held any more: a stray alarm is ignored
    # an import is recognised from its frames
    from drivefreq.__main__ import _importing

    assert not _importing(sys._getframe())


def test_case15_importing_drivefreq_loads_only_its_version_and_errors():
    import subprocess

    code = (
        "import sys, drivefreq\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('drivefreq', 'numpy', 'scipy', 'click')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['drivefreq', 'drivefreq._version', 'drivefreq.errors']"
    # the names of the facade are there on first use
    import drivefreq

    assert all(getattr(drivefreq, name) is not None for name in drivefreq.__all__)
    assert drivefreq.measure.read_frf is drivefreq.read_frf
    with pytest.raises(AttributeError, match="has no attribute 'no_such_name'"):
        drivefreq.no_such_name  # noqa: B018


# ------------------------------------------------------------- large inputs
def _zeros_archive(tmp_path: Path, sizes: list[int], suffix: str) -> Path:
    path = tmp_path / f"z{suffix}"
    chans = {f"c{i}": np.zeros(n) for i, n in enumerate(sizes)}
    if suffix == ".npz":
        np.savez_compressed(path, fs_hz=1000.0, **chans)
    else:
        from scipy.io import savemat

        savemat(path, {"fs_hz": 1000.0, **{k: a.reshape(-1, 1) for k, a in chans.items()}}, do_compression=True)
    return path


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_case18_the_inflate_cap_is_per_file_not_per_element(tmp_path, monkeypatch, suffix):
    # the issue's case scaled down: two channels of zeros, each within the cap, together beyond it
    from drivefreq.measure import _matcheck

    monkeypatch.setattr(_matcheck, "MAX_INFLATED_BYTES", 2**20)
    one = _zeros_archive(tmp_path, [2**16 + 2**15], suffix)  # 0.75 MiB inflated: read
    assert len(df.read_recording(one)) == 2**16 + 2**15
    two = _zeros_archive(tmp_path, [2**16 + 2**15] * 2, suffix)  # 1.5 MiB inflated
    assert two.stat().st_size < 20_000
    with pytest.raises(DataError, match=r"inflate.* 1048576 bytes"):
        df.read_recording(two)


def test_case19_sidf_refuses_a_map_too_large_up_front(run_cli):
    code, _, err = run_cli("sidf", "--axis", "base", "--n-freq", "1000000")
    assert code == 2 and "--n-freq × --amplitudes (1000000 × 4) = 4e+06 is more than the limit of 40000" in err, err
    assert _one_line(err)


def test_case19_a_long_frf_is_band_averaged_with_a_note_and_fits_as_the_truth(tmp_path, run_cli, monkeypatch):
    from drivefreq.jobs import comparison

    # the rule at a quarter of its size (the same code path, a quarter of the time)
    monkeypatch.setattr(comparison, "MAX_FIT_LINES", comparison.MAX_FIT_LINES // 4)
    monkeypatch.setattr(comparison, "FIT_BANDS", comparison.FIT_BANDS // 2)
    MAX_FIT_LINES, FIT_BANDS = comparison.MAX_FIT_LINES, comparison.FIT_BANDS
    path = tmp_path / "long.csv"
    df.write_frf(_frf(4 * MAX_FIT_LINES, f_hi=200.0, seed=3), path)
    code, out, err = run_cli("compare", path, "--json", "--fix", "torque_constant=0.985")
    assert code == 0, err
    doc = json.loads(out)
    assert any(f"{4 * MAX_FIT_LINES} lines averaged into" in note for note in doc["notes"])
    assert doc["frfs"][0]["n_lines"] <= FIT_BANDS
    # the averaged bands carry their combined uncertainty: χ² per line of the true structure stays ≈ 1
    # (its spread over ~1500 bands is 0.04; 0.8-1.25 allows the fit's few degrees of freedom)
    assert 0.8 < doc["error"]["chi2_per_line"] < 1.25 and doc["error"]["within_noise"]
    truth = df.get_axis("base").model
    for name in ("stiffness", "inertia_load", "inertia_motor"):
        p = doc["parameters"][name]
        assert abs(p["value"] - getattr(truth, name)) < 4 * p["std"], (name, p)


# ------------------------------------------------------------ quality report
def test_case20_a_reset_last_sample_of_a_periodic_record_is_one_spike():
    from drivefreq.measure.quality import find_spikes

    rng = np.random.default_rng(1)
    p = 2500
    k = np.arange(p)
    period = sum(np.cos(2 * np.pi * line * k / p + rng.uniform(0, 2 * np.pi)) for line in range(3, 250, 4))
    x = np.tile(period, 20)  # an odd-odd multisine, exactly periodic
    x[-1] = 0.0  # the acquisition resets the last sample
    hits, sigma, method = find_spikes(x, period_samples=p, skip_periods=1)
    assert method == "periodic" and hits.tolist() == [x.size - 1] and sigma == 0.0


# ------------------------------------------------------------- file caps
def test_recordings_have_a_size_cap_and_a_variable_cap(tmp_path, monkeypatch):
    from drivefreq.measure import recording_io

    path = tmp_path / "r.npz"
    np.savez(path, fs_hz=100.0, a=np.arange(10.0), b=np.arange(10.0), c=np.arange(10.0))
    monkeypatch.setattr(recording_io, "MAX_VARIABLES", 3)
    with pytest.raises(DataError, match=r"r\.npz: 4 variables; a recording may have at most 3"):
        df.read_recording(path)
    monkeypatch.setattr(recording_io, "MAX_RECORDING_BYTES", 100)
    with pytest.raises(DataError, match=r"r\.npz: \d+ bytes; recording files may have at most 100 bytes"):
        df.read_recording(path)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX sockets")
def test_inputs_that_are_no_files_are_named(tmp_path):
    from drivefreq._files import read_bytes

    with pytest.raises(DataError, match=r"is a directory, not a FRF file"):
        read_bytes(tmp_path, what="FRF", max_bytes=10)
    sock = _special("socket", tmp_path)
    with pytest.raises(DataError, match=r"o\.csv: cannot read \(a socket, not a FRF file\)"):
        read_bytes(sock, what="FRF", max_bytes=10)
