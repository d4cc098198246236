"""`drivefreq compare`: the JSON schema of the issue, --add, --ladder, --fix, --out, exit codes."""

import json

import numpy as np
import pytest

from drivefreq import AXES, FRF
from drivefreq.measure import write_frf
from drivefreq.models.effects import TimeDelay, WithEffects

BASE = AXES["base"].model
F = np.linspace(0.5, 50.0, 200)


def frf_file(tmp_path, name, effects=(), seed=0, output="motor-velocity"):
    rng = np.random.default_rng(seed)
    h = WithEffects(model=BASE, effects=tuple(effects)).frequency_response(F, output=output).h
    std = 0.03 * np.abs(h)
    e = (rng.normal(size=F.size) + 1j * rng.normal(size=F.size)) / np.sqrt(2)
    return str(write_frf(FRF(f_hz=F, h=h + std * e, std=std, output=output), tmp_path / name))


def test_compare_json_has_the_schema_of_the_issue(tmp_path, run_cli):
    path = frf_file(tmp_path, "delay.csv", [TimeDelay(delay_s=2e-3)])
    code, out, err = run_cli("compare", path, "--model", "two-inertia", "--json", "--no-ladder")
    assert code == 0, err
    doc = json.loads(out)
    assert {
        "model",
        "parameters",
        "error",
        "failing_bands",
        "suggestions",
        "ladder",
        "not_identifiable",
        "ambiguities",
    } <= set(doc)
    assert doc["model"] == "two-inertia"
    for p in doc["parameters"].values():
        assert {"value", "std"} <= set(p)
    assert {"chi2_per_line", "rms_db", "rms_deg", "within_noise"} <= set(doc["error"])
    assert doc["error"]["within_noise"] is False
    assert doc["failing_bands"] and all({"f_lo_hz", "f_hi_hz", "signature"} <= set(b) for b in doc["failing_bands"])
    top = doc["suggestions"][0]
    assert top["effect"] == "time-delay" and set(top["parameters"]) == {"delay_s"}
    assert top["parameters"]["delay_s"] == pytest.approx(2e-3, rel=0.1)
    assert {"chi2_per_line", "rms_db"} <= set(top["error_after"]) and top["explanation"]
    assert [s["model"] for s in doc["ladder"]] == ["two-inertia"]
    assert {"model", "chi2_per_line", "rms_db"} <= set(doc["ladder"][0])
    assert doc["parameters"]["torque_constant"]["std"] is None and "normalization" in doc["scale"]


def test_compare_add_and_fix_give_the_refined_model(tmp_path, run_cli):
    path = frf_file(tmp_path, "delay.csv", [TimeDelay(delay_s=2e-3)], seed=1)
    code, out, err = run_cli(
        "compare",
        path,
        "--add",
        "time-delay:delay_s=0.001",
        "--fix",
        f"torque_constant={BASE.torque_constant}",
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert doc["model"] == "two-inertia+time-delay"
    assert doc["parameters"]["time-delay.delay_s"]["value"] == pytest.approx(2e-3, rel=0.1)
    assert doc["parameters"]["stiffness"]["value"] == pytest.approx(BASE.stiffness, rel=0.05)
    assert doc["error"]["within_noise"] is True and doc["suggestions"] == []
    assert [s["model"] for s in doc["ladder"]] == ["two-inertia", "two-inertia+time-delay"]
    assert doc["ladder"][1]["chi2_per_line"] < doc["ladder"][0]["chi2_per_line"] / 3


@pytest.mark.parametrize("flag", [[], ["--ladder"]], ids=["default", "old --ladder"])
def test_compare_refines_until_within_noise_and_prints_text(tmp_path, run_cli, flag):
    path = frf_file(tmp_path, "delay.csv", [TimeDelay(delay_s=2e-3)], seed=2)
    code, out, err = run_cli("compare", path, *flag)
    assert code == 0, err
    assert "model two-inertia+time-delay: χ² per line" in out and "within noise" in out
    assert "ladder:" in out and "time delay" not in err


def test_the_ladder_flag_is_hidden_and_no_ladder_gives_one_step(tmp_path, run_cli):
    _, help_text, _ = run_cli("compare", "--help")
    assert "--no-ladder" in help_text and "--ladder " not in help_text.replace("--no-ladder", "")
    path = frf_file(tmp_path, "delay.csv", [TimeDelay(delay_s=2e-3)], seed=2)
    code, out, err = run_cli("compare", path, "--no-ladder", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["model"] == "two-inertia" and doc["suggestions"][0]["effect"] == "time-delay"


def test_compare_of_joint_motor_and_load_files(tmp_path, run_cli):
    a = frf_file(tmp_path, "m.csv", seed=3)
    b = frf_file(tmp_path, "l.csv", seed=4, output="load-velocity")
    code, out, err = run_cli("compare", a, b, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [f["output"] for f in doc["frfs"]] == ["motor-velocity", "load-velocity"]
    assert doc["error"]["within_noise"] and doc["suggestions"] == []


def test_a_recording_given_as_an_frf_file_is_named_as_such(tmp_path, run_cli):
    rec = tmp_path / "rec.npz"
    np.savez(rec, fs_hz=1000.0, a=np.zeros(10))
    code, out, err = run_cli("compare", str(rec))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert f"{rec}: a zip archive (a NumPy .npz file?), not CSV text; an FRF file is CSV text" in err


def test_a_bad_file_exits_2_naming_the_file_and_line(tmp_path, run_cli):
    good = frf_file(tmp_path, "good.csv")
    with open(good, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    bad = tmp_path / "bad.csv"
    lines[6] = "1.0,abc,0.5,0.1"
    bad.write_text("\n".join(lines) + "\n")
    code, out, err = run_cli("compare", str(bad))
    assert code == 2 and out == ""
    assert "bad.csv" in err and "line 7" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args,message",
    [
        (["--add", "gremlin"], "effect 'gremlin' is not known"),
        (["--add", "time-delay:delay_s=soon"], "delay_s='soon' is not a number"),
        (["--fix", "torque_constant"], "must be NAME=VALUE"),
        (["--fix", "torque_constant=big"], "'big' is not a number"),
        (["--fix", "stifness=2"], "fixed parameter 'stifness' is not a parameter"),
        (["--model", "three-inertia"], "Invalid value for '--model'"),
        # start values outside the range the fit searches are refused, not silently clipped
        (
            ["--add", "structural-mode:f_hz=-3"],
            "effect 'structural-mode': start value f_hz=-3.0 must be finite and within the range the fit searches, "
            "[0.001, 1e+06] Hz",
        ),
        (["--add", "structural-mode:f_hz=14,zeta=0.99"], "start value zeta=0.99 must be finite and within"),
        (
            ["--add", "time-delay:delay_s=-0.001"],
            "start value delay_s=-0.001 must be finite and within the range the fit searches, [0, 0.1] s",
        ),
        (["--add", "current-loop-lag:fc_hz=0"], "start value fc_hz=0.0 must be"),
        (["--add", "coulomb-friction:torque_nm=-1"], "start value torque_nm=-1.0 must be"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, args, message, run_cli):
    path = frf_file(tmp_path, "a.csv")
    code, out, err = run_cli("compare", path, *args)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "hidden,effect,param,value",
    [
        ([], None, None, None),
        (["--hidden", "time-delay:delay_s=0.002"], "time-delay", "delay_s", 0.002),
        (["--hidden", "structural-mode:f_hz=14,zeta=0.04,strength=0.1"], "structural-mode", "f_hz", 14.0),
    ],
)
def test_measure_then_compare_finds_what_was_hidden(tmp_path, hidden, effect, param, value, run_cli):
    # the whole workflow through files: drivefreq measure (its default 0–200 Hz random test, here 30 s)
    path = str(tmp_path / "m.csv")
    code, _, err = run_cli("measure", "--axis", "base", *hidden, "--seed", "3", "--duration-s", "30", "--out", path)
    assert code == 0, err
    code, out, err = run_cli("compare", path, "--fix", f"torque_constant={BASE.torque_constant}", "--json")
    assert code == 0, err
    doc = json.loads(out)
    if effect is None:
        assert doc["error"]["within_noise"] and doc["suggestions"] == [] and doc["model"] == "two-inertia"
        return
    # the ladder (the default) adds what was hidden and ends within noise
    assert doc["model"] == f"two-inertia+{effect}" and doc["ladder"][1]["added"] == effect
    assert doc["parameters"][f"{effect}.{param}"]["value"] == pytest.approx(value, rel=0.05)
    assert doc["error"]["chi2_per_line"] < 1.5


def test_compare_reads_a_magnitude_phase_csv_and_a_uff_file_end_to_end(tmp_path, run_cli):
    from drivefreq.measure import format_uff_frf, read_frf, write_magphase

    # a drive tool's export: f (Hz), dB, degrees and the coherence, but neither the quantities nor the averages
    code, _, err = run_cli(
        "measure",
        "--axis",
        "base",
        "--duration-s",
        "30",
        "--f-max-hz",
        "50",
        "--nperseg",
        "2048",
        "--hidden",
        "time-delay:delay_s=0.002",
        "--out",
        tmp_path / "m.csv",
    )
    assert code == 0, err
    measured = read_frf(tmp_path / "m.csv").between(0.5, 50.0)
    magphase = write_magphase(measured, tmp_path / "drive-tool.csv")
    code, out, err = run_cli(
        "compare",
        magphase,
        "--input-quantity",
        "current",
        "--output-quantity",
        "motor-velocity",
        "--n-averages",
        measured.n_averages,
        "--add",
        "time-delay",
        "--fix",
        f"torque_constant={BASE.torque_constant}",
        "--json",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert doc["frfs"][0]["source"] == str(magphase) and doc["frfs"][0]["n_lines"] == len(measured)
    # the uncertainty from the coherence (Bendat & Piersol 9.73) has no leakage term: the fit is close, not exact
    assert doc["parameters"]["time-delay.delay_s"]["value"] == pytest.approx(2e-3, rel=0.05)
    assert doc["parameters"]["stiffness"]["value"] == pytest.approx(BASE.stiffness, rel=0.05)
    # a universal file with two FRFs, the measured one second (record 3: the first one's std is record 2)
    two = tmp_path / "test-system.uff"
    other = read_frf(frf_file(tmp_path, "p.csv", seed=3, output="load-velocity"))
    two.write_bytes(format_uff_frf(other) + format_uff_frf(measured))
    code, out, err = run_cli(
        "compare",
        two,
        "--record",
        "3",
        "--add",
        "time-delay",
        "--fix",
        f"torque_constant={BASE.torque_constant}",
        "--json",
    )
    assert code == 0, err
    assert json.loads(out)["parameters"]["time-delay.delay_s"]["value"] == pytest.approx(2e-3, rel=0.05)
    # what the files do not say is asked for under the options' names, in one line
    for args, option in (
        ((magphase,), "--input-quantity"),
        ((two, "--record", "2"), "--record"),
        ((tmp_path / "m.csv", "--n-averages", "5"), "--n-averages"),
    ):
        code, out, err = run_cli("compare", *args)
        assert code == 2 and out == "" and option in err and len(err.strip().splitlines()) == 1, err
