"""CLI: `drivefreq measure` and `drivefreq frf` (exit codes, files, reports, progress)."""

import sys
from pathlib import Path

import numpy as np
import pytest

import drivefreq as df
from drivefreq.measure import hold_factor, read_frf, read_recording
from tests.helpers import KULEUVEN_MAT

ROOT = Path(__file__).resolve().parents[2]
KULEUVEN = KULEUVEN_MAT
SHORT = ["--duration-s", "12", "--fs-hz", "1000", "--nperseg", "1024", "--period-samples", "1000", "--f-max-hz", "100"]


@pytest.mark.parametrize(
    "excitation,method", [("random", "welch"), ("multisine", "periodic"), ("chirp", "periodic"), ("impact", "welch")]
)
def test_measure_writes_an_frf_for_each_excitation(tmp_path, excitation, method, run_cli):
    out = tmp_path / "frf.csv"
    code, stdout, err = run_cli(
        "measure", "--axis", "base", "--excitation", excitation, "--seed", 3, "--out", out, *SHORT
    )
    assert code == 0 and err == "", err
    frf = read_frf(out)
    assert (frf.input, frf.output) == ("current", "motor-velocity")
    assert frf.metadata["method"] == method and frf.metadata["seed"] == "3"
    assert frf.metadata["excitation"] == excitation and frf.amplitude_pct == 20.0
    assert f"wrote {out}" in stdout
    # the sampled-data truth: the model times the first-order hold's sinc²(f/fs) (0.8 % at 50 Hz, 1 kHz),
    # which matters here because the default sensors are quiet
    model = df.get_axis("base").model.frequency_response(frf.f_hz, output="motor-velocity").h
    truth = model * hold_factor(frf.f_hz, 1000.0)
    band = (frf.coherence > 0.9) & (frf.f_hz >= 2) & (frf.f_hz <= 50)
    assert band.sum() > 10
    assert np.mean(frf.covers(truth, level=0.99)[band]) >= 0.9


def test_measure_with_hidden_delay_and_time_series_round_trip(tmp_path, run_cli):
    out, rec_path = tmp_path / "frf.csv", tmp_path / "rec.npz"
    code, _, err = run_cli(
        "measure",
        "--axis",
        "base",
        "--hidden",
        "time-delay:delay_s=0.004",
        "--out",
        out,
        "--time-series",
        rec_path,
        *SHORT,
    )
    assert code == 0, err
    frf = read_frf(out)
    assert frf.metadata["hidden"] == "time-delay:delay_s=0.004"
    rec = read_recording(rec_path)
    assert set(rec.names) == {"i_cmd", "i_meas", "tach", "accel"} and rec.quantity("accel") == "load-angle"
    # the recording gives the same FRF through `drivefreq frf`
    again = tmp_path / "again.csv"
    code, _, err = run_cli("frf", rec_path, "--input", "i_cmd", "--output", "tach", "--nperseg", 1024, "--out", again)
    assert code == 0, err
    b = read_frf(again).between(frf.f_hz[0], frf.f_hz[-1])
    np.testing.assert_allclose(b.h, frf.h, rtol=1e-12)
    # the measured current removes the delay: H(i_meas → tach)/H(i_cmd → tach) = exp(+jωτ)
    code, _, _ = run_cli("frf", rec_path, "--input", "i_meas", "--output", "tach", "--nperseg", 1024, "--out", again)
    ratio = read_frf(again).between(2.0, 20.0)
    ref = frf.between(2.0, 20.0)
    phase = np.unwrap(np.angle(ratio.h / ref.h))
    assert np.polyfit(ratio.omega, phase, 1)[0] == pytest.approx(0.004, rel=0.05)


@pytest.mark.parametrize("suffix", [".csv", ".mat"])
def test_measure_time_series_formats(tmp_path, suffix, run_cli):
    rec_path = tmp_path / f"rec{suffix}"
    code, out, err = run_cli(
        "measure",
        "--axis",
        "wrist-twist",
        "--out",
        tmp_path / "f.csv",
        "--time-series",
        rec_path,
        "--duration-s",
        3,
        "--fs-hz",
        1000,
        "--nperseg",
        512,
        "--f-max-hz",
        100,
    )
    assert code == 0, err
    rec = read_recording(rec_path)
    assert rec.fs_hz == 1000.0 and len(rec) == 3000


def test_measure_four_dof_model_at_the_wrist(tmp_path, run_cli):
    out = tmp_path / "w.csv"
    code, _, err = run_cli(
        "measure", "--axis", "base", "--model", "four-dof", "--output", "wrist-acceleration", "--out", out, *SHORT
    )
    assert code == 0, err
    frf = read_frf(out)
    assert frf.output == "wrist-acceleration" and frf.metadata["model"] == "four-dof"


def test_measure_shows_a_progress_bar_on_a_terminal(tmp_path, monkeypatch, run_cli):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    code, _, err = run_cli("measure", "--axis", "base", "--out", tmp_path / "f.csv", *SHORT)
    assert code == 0 and "simulating" in err
    code, _, err = run_cli("--quiet", "measure", "--axis", "base", "--out", tmp_path / "f.csv", *SHORT)
    assert code == 0 and err == ""


@pytest.mark.parametrize(
    "args,match",
    [
        (["measure", "--axis", "nope", "--out", "x.csv"], "axis='nope' is not known"),
        (["measure", "--axis", "base", "--hidden", "backlash:gap=1", "--out", "x.csv"], "not a linear effect"),
        (
            ["measure", "--axis", "base", "--hidden", "time-delay", "--out", "x.csv"],
            "--hidden='time-delay': effect 'time-delay' needs delay_s",
        ),
        (
            ["measure", "--axis", "base", "--output", "yaw-angle", "--out", "x.csv"],
            "output='yaw-angle' is not measured",
        ),
        (["measure", "--axis", "wrist-twist", "--model", "two-inertia", "--out", "x.csv"], "needs a resonant axis"),
        (["measure", "--axis", "upper-arm", "--model", "four-dof", "--out", "x.csv"], "has no four-DOF"),
        (
            ["measure", "--axis", "base", "--excitation", "multisine", "--duration-s", "2", "--out", "x.csv"],
            "at least 3 are needed",
        ),
        (
            ["measure", "--axis", "base", "--nperseg", "100000", "--duration-s", "1", "--out", "x.csv"],
            "--duration-s=1 at --fs-hz=2000 is 2000 samples: --nperseg=100000 is longer than the record (2000 samples); "
            "give at most --nperseg=2000",
        ),
        (
            ["measure", "--axis", "base", "--excitation", "impact", "--duration-s", "2", "--out", "x.csv"],
            "--duration-s=2 at --fs-hz=2000 is 4000 samples: 0 impact interval(s) of --nperseg=4096; at least 2",
        ),
        (
            ["measure", "--axis", "base", "--excitation", "chirp", "--duration-s", "4", "--out", "x.csv"],
            "is 8000 samples: 1 period(s) of --period-samples=4096; at least 3 are needed",
        ),
        (
            ["measure", "--axis", "base", "--f-max-hz", "1500", "--out", "x.csv"],
            "--f-max-hz=1500.0 must be a finite frequency between 0 and --fs-hz/2 = 1000 Hz",
        ),
        (["measure", "--axis", "base", "--f-max-hz", "0", "--out", "x.csv"], "--f-max-hz=0.0 must be"),
        # the numeric options are named as typed, not by the library parameters behind them
        (["measure", "--axis", "base", "--fs-hz", "0", "--out", "x.csv"], "--fs-hz=0.0 must be finite and > 0 Hz"),
        (["measure", "--axis", "base", "--fs-hz", "nan", "--out", "x.csv"], "--fs-hz=nan must be finite"),
        (["measure", "--axis", "base", "--duration-s", "-1", "--out", "x.csv"], "--duration-s=-1.0 must be"),
        (["measure", "--axis", "base", "--amplitude-pct", "-5", "--out", "x.csv"], "--amplitude-pct=-5.0 must be"),
        (["measure", "--axis", "base", "--nperseg", "3", "--out", "x.csv"], "--nperseg=3 must be an integer >= 8"),
        (["measure", "--axis", "base", "--period-samples", "7", "--out", "x.csv"], "--period-samples=7 must be"),
        (["measure", "--axis", "base", "--seed", "-1", "--out", "x.csv"], "--seed=-1 must be an integer >= 0"),
        # a closed loop's options, in the user's terms
        (
            ["measure", "--axis", "base", "--closed-loop", "kp=x", "--out", "x.csv"],
            "--closed-loop='kp=x': kp='x' is not a number",
        ),
        (["measure", "--axis", "base", "--closed-loop", "ti_s=0.1", "--out", "x.csv"], "the controller needs kp"),
        (
            ["measure", "--axis", "base", "--excite", "reference", "--out", "x.csv"],
            "--excite='reference' places the excitation in a closed velocity loop; give the controller (--closed-loop)",
        ),
        (
            ["measure", "--axis", "base", "--closed-loop", "kp=0.1", "--excite", "reference", "--out", "x.csv"],
            "an excitation at the velocity reference needs --amplitude-rad-s",
        ),
        (
            ["measure", "--axis", "base", "--amplitude-rad-s", "1", "--out", "x.csv"],
            "--amplitude-rad-s=1.0 is the level of an excitation at the velocity reference",
        ),
    ],
)
def test_measure_bad_input_is_one_line_with_exit_2(tmp_path, monkeypatch, args, match, run_cli):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(*args)
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "x.csv").exists()


def test_frf_bad_input_is_one_line_with_exit_2(tmp_path, run_cli):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,a,b\n0,1,2\n0.001,x,3\n")
    code, _, err = run_cli("frf", bad, "--input", "a", "--output", "b", "--out", tmp_path / "o.csv")
    assert code == 2 and f"{bad} line 3: a='x' is not a number" in err
    good = tmp_path / "good.csv"
    good.write_text("t_s,a,b\n" + "".join(f"{k / 100},{np.sin(k)},{np.cos(k)}\n" for k in range(300)))
    code, _, err = run_cli("frf", good, "--input", "a", "--output", "c", "--out", tmp_path / "o.csv")
    assert code == 2 and "no channel 'c'; the recording has a, b" in err
    code, _, err = run_cli("frf", good, "--input", "a", "--output", "b", "--out", tmp_path / "o.csv")
    assert code == 2 and "has no stated quantity" in err
    code, _, err = run_cli(
        "frf", good, "--input", "a", "--output", "b", "--output-quantity", "velocity", "--out", tmp_path / "o.csv"
    )
    assert code == 2 and f"{good}: --nperseg=4096 is longer than the record (300 samples)" in err
    code, _, err = run_cli(
        "frf",
        good,
        "--input",
        "a",
        "--output",
        "b",
        "--output-quantity",
        "velocity",
        "--nperseg",
        64,
        "--out",
        tmp_path / "o.csv",
    )
    assert code == 0 and read_frf(tmp_path / "o.csv").output == "motor-velocity"
    for band, message in (
        (["--f-min-hz", 30, "--f-max-hz", 10], "--f-min-hz=30 must be less than --f-max-hz=10"),
        (["--f-max-hz", "nan"], "--f-max-hz=nan must be a finite frequency >= 0 Hz"),
        (["--f-min-hz", -1], "--f-min-hz=-1.0 must be a finite frequency >= 0 Hz"),
        (["--f-min-hz", 60], "lies in the requested band [60, 50 (Nyquist)] Hz"),
    ):
        (tmp_path / "o.csv").unlink(missing_ok=True)
        code, out, err = run_cli(
            "frf",
            good,
            "--input",
            "a",
            "--output",
            "b",
            "--output-quantity",
            "velocity",
            "--nperseg",
            64,
            *band,
            "--out",
            tmp_path / "o.csv",
        )
        assert code == 2 and out == "" and message in err and len(err.strip().splitlines()) == 1, err
        assert not (tmp_path / "o.csv").exists()


def test_frf_numeric_options_are_named_as_typed(tmp_path, run_cli):
    rec = tmp_path / "rec.npz"
    rng = np.random.default_rng(0)
    np.savez(rec, fs_hz=1000.0, a=rng.standard_normal(3000), b=rng.standard_normal(3000))
    base = ["frf", rec, "--input", "a", "--output", "b", "--output-quantity", "velocity", "--out", tmp_path / "o.csv"]
    for extra, message in (
        (["--fs-hz", -3], "--fs-hz=-3.0 must be finite and > 0 Hz"),
        (["--nperseg", 0], "--nperseg=0 must be an integer >= 8"),
        (
            ["--nperseg", 5000],
            f"{rec}: --nperseg=5000 is longer than the record (3000 samples); give at most --nperseg=3000",
        ),
        (["--period-samples", 2], "--period-samples=2 must be an integer >= 4"),
        (
            ["--period-samples", 7],
            f"{rec}: the record has 3000 samples = 428.571 periods of --period-samples=7; "
            "the periodic estimator needs whole periods: check --period-samples (the "
            "excitation's period), or cut the record to 2996 samples",
        ),
        (["--period-samples", 4000], f"{rec}: --period-samples=4000 is longer than the record (3000 samples)"),
        (
            ["--period-samples", 1000, "--drop-periods", 2],
            f"{rec}: the record holds 3 periods of --period-samples=1000; --drop-periods=2 leaves 1, and at least 2 "
            "are needed",
        ),
        (["--period-samples", 1000, "--drop-periods", -1], "--drop-periods=-1 must be an integer >= 0"),
        (["--drop-periods", 1], "--drop-periods=1 needs --period-samples"),
    ):
        code, out, err = run_cli(*base, *extra)
        assert code == 2 and out == "" and message in err and len(err.strip().splitlines()) == 1, (extra, err)
        assert not (tmp_path / "o.csv").exists()
    # the limits themselves are accepted
    for extra in (["--nperseg", 3000], ["--period-samples", 1000, "--drop-periods", 1]):
        code, _, err = run_cli(*base, *extra)
        assert code == 0, err
        (tmp_path / "o.csv").unlink()


def test_frf_band_options_and_the_summary_in_the_excitation_band(tmp_path, run_cli):
    rec = tmp_path / "rec.npz"
    code, _, err = run_cli("measure", "--axis", "base", "--out", tmp_path / "m.csv", "--time-series", rec, *SHORT)
    assert code == 0, err
    full, band = tmp_path / "full.csv", tmp_path / "band.csv"
    code, out_full, _ = run_cli("frf", rec, "--input", "i_cmd", "--output", "tach", "--nperseg", 1024, "--out", full)
    assert code == 0
    code, out_band, _ = run_cli(
        "frf",
        rec,
        "--input",
        "i_cmd",
        "--output",
        "tach",
        "--nperseg",
        1024,
        "--f-min-hz",
        5,
        "--f-max-hz",
        80,
        "--out",
        band,
    )
    assert code == 0
    a, b = read_frf(full), read_frf(band)
    assert a.f_hz[-1] == 500.0 and b.f_hz[0] >= 5 and b.f_hz[-1] <= 80
    sel = a.between(5, 80)
    assert np.array_equal(sel.f_hz, b.f_hz) and np.array_equal(sel.h, b.h)  # the same estimate, fewer lines
    # the unlimited file reaches Nyquist; its summary's coherence is the one inside the excitation band
    # (0–100 Hz here), with the all-lines median beside it
    inside = a.coherence[a.f_hz <= 100.0]
    assert (
        f"median coherence {np.median(inside):.3f} in the excitation band 0–100 Hz "
        f"({np.median(a.coherence):.3f} over all lines)"
    ) in out_full
    assert np.median(inside) > 0.9 > np.median(a.coherence)
    assert f"median coherence {np.median(b.coherence):.3f}\n" in out_band  # all inside: one figure


def test_frf_on_the_kuleuven_recording_reports_spikes(tmp_path, run_cli):
    out = tmp_path / "load.csv"
    code, stdout, err = run_cli(
        "frf",
        KULEUVEN,
        "--input",
        "iq_refx",
        "--output",
        "-theta_my",
        "--output-quantity",
        "load-angle",
        "--period-samples",
        2500,
        "--drop-periods",
        1,
        "--out",
        out,
    )
    assert code == 0
    # the channels used in full, the others in one line; clean channels are not mentioned
    assert "channel iq_refx: 1 spike sample (> 10" in err and "(the input); not removed" in err
    others = [ln for ln in err.splitlines() if "channels not used here" in ln]
    assert len(others) == 1 and "iq_adx 664 spikes" in others[0] and others[0].endswith("not removed")
    assert "channel iq_adx" not in err and "theta_my" not in err
    frf = read_frf(out)
    assert frf.output == "load-angle" and len(frf) == 240 and frf.n_averages == 19
    assert frf.metadata["output_channel"] == "-theta_my"
    assert frf.metadata["quality.output"] == "0 spikes, 0 missing, 0 held"


def test_measure_odd_odd_multisine_prints_the_free_line_levels(tmp_path, run_cli):
    code, out, err = run_cli(
        "measure",
        "--axis",
        "base",
        "--excitation",
        "multisine",
        "--grid",
        "odd-odd",
        "--out",
        tmp_path / "f.csv",
        *SHORT,
    )
    assert code == 0, err
    assert "non-excited lines (dB re excited output): noise" in out and "odd" in out and "even" in out


def test_frf_never_writes_over_its_recording(tmp_path, run_cli):
    rec = tmp_path / "rec.csv"
    code, _, err = run_cli("measure", "--axis", "base", "--out", tmp_path / "m.csv", "--time-series", rec, *SHORT)
    assert code == 0, err
    before = rec.read_bytes()
    code, out, err = run_cli(
        "frf", rec, "--input", "i_cmd", "--output", "tach", "--output-quantity", "velocity", "--out", rec
    )
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "is an input file" in err and "refusing to overwrite it" in err
    assert rec.read_bytes() == before
    # another spelling of the same file (a symlink) is caught as well
    link = tmp_path / "link.csv"
    link.symlink_to(rec)
    code, _, err = run_cli("frf", rec, "--input", "i_cmd", "--output", "tach", "--out", link)
    assert code == 2 and rec.read_bytes() == before


@pytest.mark.parametrize(
    "args,message",
    [
        (["--out", "{d}/missing/x.csv"], "directory {d}/missing does not exist"),
        (["--out", "{d}/a.csv", "--time-series", "{d}/a.csv"], "is the same file as --out"),
        (["--out", "{d}/a.csv", "--time-series", "{d}/nodir/r.csv"], "directory {d}/nodir does not exist"),
    ],
)
def test_measure_checks_its_outputs_before_simulating(tmp_path, args, message, run_cli):
    args = [a.format(d=tmp_path) for a in args]
    code, out, err = run_cli("measure", "--axis", "base", *args, *SHORT)
    assert code == 2 and out == "" and message.format(d=tmp_path) in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.csv").exists()


def test_writers_are_atomic_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    import os

    from drivefreq.measure import write_frf

    frf = df.get_axis("base").model.frequency_response([1.0, 2.0], output="motor-velocity")
    out = write_frf(frf, tmp_path / "f.csv")
    before = out.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(df.ParameterError, match="cannot write"):
        write_frf(frf.replace(h=frf.h * 2), out)
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["f.csv"]  # no temporary file left behind


def test_measure_in_closed_loop_then_frf_with_the_reference_then_compare(tmp_path, run_cli):
    code, out, err = run_cli(
        "measure",
        "--axis",
        "base",
        "--closed-loop",
        "kp=0.25,ti_s=0.05,current_loop_hz=500,delay_s=0.00025",
        "--duration-s",
        "30",
        "--out",
        tmp_path / "m.csv",
        "--time-series",
        tmp_path / "rec.uff",
    )
    assert code == 0, err
    assert "three-channel welch (closed loop, reference r)" in out and "closed loop: PI, kp 0.25" in out
    rec = read_recording(tmp_path / "rec.uff")
    assert {"r", "i_cmd", "tach"} <= set(rec.names)
    # UFF time records keep the channels, not the drive's metadata: the reference's excitation point is said
    code, out, err = run_cli(
        "frf",
        tmp_path / "rec.uff",
        "--input",
        "i_cmd",
        "--output",
        "tach",
        "--reference",
        "r",
        "--reference-quantity",
        "current",
        "--f-max-hz",
        "200",
        "--out",
        tmp_path / "g.csv",
        "--sensitivity-out",
        tmp_path / "s.csv",
        "--complementary-out",
        tmp_path / "t.csv",
    )
    assert code == 0, err
    assert out.count("wrote") == 3 and "sensitivity S current → current" in out
    g = read_frf(tmp_path / "g.csv")
    assert g.chain.estimator == "three-channel" and g.metadata["reference_channel"] == "r"
    # the FRF from the current command holds the plant, the current loop and the delay: the comparison finds them
    code, out, err = run_cli(
        "compare",
        tmp_path / "m.csv",
        "--add",
        "current-loop-lag",
        "--add",
        "time-delay",
        "--fix",
        "torque_constant=0.985",
        "--json",
    )
    assert code == 0, err
    doc = __import__("json").loads(out)
    assert doc["error"]["within_noise"] is True
    assert doc["parameters"]["time-delay.delay_s"]["value"] == pytest.approx(2.5e-4, rel=0.02)
    assert doc["parameters"]["current-loop-lag.fc_hz"]["value"] == pytest.approx(500.0, rel=0.02)
    code, out, err = run_cli(
        "frf",
        tmp_path / "rec.uff",
        "--input",
        "i_cmd",
        "--output",
        "tach",
        "--out",
        tmp_path / "h.csv",
        "--sensitivity-out",
        tmp_path / "s2.csv",
    )
    assert code == 2 and "--sensitivity-out needs a reference channel" in err and not (tmp_path / "h.csv").exists()
