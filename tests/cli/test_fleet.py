"""drivefreq fleet-sim and drivefreq fleet: the commands end to end (embedded local cluster), and their errors."""

from __future__ import annotations

import csv
import sys

import pytest

pytest.importorskip("distributed")


def test_fleet_sim_then_fleet_on_an_embedded_cluster_writes_the_table_and_the_report(run_cli, tmp_path):
    code, out, err = run_cli(
        "fleet-sim",
        "--robots",
        2,
        "--axis",
        "base",
        "--measurements",
        2,
        "--degraded",
        1,
        "--out",
        tmp_path / "sim",
        "--seed",
        4,
    )
    assert code == 0, err
    assert out.splitlines()[0] == f"wrote 8 recordings of 2 axes under {tmp_path / 'sim' / 'recordings'}"
    with open(tmp_path / "sim" / "manifest.csv", newline="") as fh:
        manifest = list(csv.DictReader(fh))
    assert len(manifest) == 8 and {m["file"].split("/")[1] for m in manifest} == {"R1", "R2"}
    with open(tmp_path / "sim" / "truth.csv", newline="") as fh:
        truth = list(csv.DictReader(fh))
    assert [t["degradation"] != "none" for t in truth].count(True) == 1

    code, out, err = run_cli("fleet", tmp_path / "sim" / "manifest.csv", "--out", tmp_path / "res", "--workers", 2)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("fleet: 8 items — 8 analysed, 0 done before; 0 error rows; on 2 workers,")
    assert lines[1] == f"wrote {tmp_path / 'res' / 'fleet.parquet'} and {tmp_path / 'res' / 'fleet.csv'} (8 rows)"
    assert lines[-1] == f"wrote {tmp_path / 'res' / 'fleet.html'}"
    for name in ("fleet.parquet", "fleet.csv", "fleet.html"):
        assert (tmp_path / "res" / name).is_file()

    code, out, err = run_cli("-q", "fleet", tmp_path / "sim" / "manifest.csv", "--out", tmp_path / "res", "--no-report")
    assert code == 0 and out.startswith("fleet: 8 items — 0 analysed, 8 done before; 0 error rows; no cluster")


def test_without_dask_fleet_exits_2_with_one_line_naming_the_install_command(run_cli, tmp_path, monkeypatch):
    manifest = tmp_path / "m.csv"
    manifest.write_text("robot,axis,date,file\n")
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if Dask were not installed
    code, out, err = run_cli("fleet", manifest, "--out", tmp_path / "out")
    assert code == 2 and out == ""
    assert err == (
        "drivefreq: error: drivefreq fleet needs Dask distributed and pyarrow (distributed is not "
        "installed); install them with: pip install 'drivefreq[fleet]'\n"
    )


@pytest.mark.parametrize(
    "args,message",
    [
        (["--workers", "0"], "drivefreq: error: --workers=0 must be an integer >= 1\n"),
        (["--margin", "0"], "drivefreq: error: --margin=0.0 must be finite and > 0\n"),
    ],
)
def test_bad_fleet_options_exit_2_naming_the_option(run_cli, tmp_path, args, message):
    manifest = tmp_path / "m.csv"
    manifest.write_text("robot,axis,date,file\n")
    code, _, err = run_cli("fleet", manifest, "--out", tmp_path / "out", *args)
    assert (code, err) == (2, message)


def test_a_bad_manifest_header_exits_2_in_one_line(run_cli, tmp_path):
    manifest = tmp_path / "m.csv"
    manifest.write_text("robot,axis,when,file\n")
    code, _, err = run_cli("fleet", manifest, "--out", tmp_path / "out")
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"drivefreq: error: {manifest} line 1: column 'when' is not a manifest column")


@pytest.mark.parametrize(
    "args,message",
    [
        (["--robots", "0"], "drivefreq: error: --robots=0 must be an integer >= 1\n"),
        (["--robots", "2", "--measurements", "0"], "drivefreq: error: --measurements=0 must be an integer >= 1\n"),
        (
            ["--robots", "1", "--degraded", "9"],
            "drivefreq: error: --degraded=9 is more than the 3 axes of 1 robots × 3 axes\n",
        ),
        (
            ["--robots", "1", "--axis", "wrist-twist"],
            "drivefreq: error: axes: 'wrist-twist' is a first-order axis; a simulated fleet needs two-inertia axes (their "
            "stiffness and torsional mode drift)\n",
        ),
    ],
)
def test_bad_fleet_sim_options_exit_2_naming_the_option(run_cli, tmp_path, args, message):
    code, _, err = run_cli("fleet-sim", "--out", tmp_path / "sim", *args)
    assert (code, err) == (2, message)
