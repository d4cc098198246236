"""The fleet report: one self-contained HTML file that shows what the drift found and the table, computing nothing."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq.fleet import fleet_drift
from drivefreq.report import build_fleet_report, render_html, write_fleet_report
from drivefreq.report.section_fleet import MAX_ROWS
from tests._htmlcheck import parse, urls_anywhere


def _rows(n_robots: int, *, degraded: bool = True) -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for i in range(n_robots):
        for axis, k0, f0 in (("base", 2.0, 9.6), ("upper-arm", 1.9, 8.1)):
            for j, date in enumerate(("2025-01-06", "2025-07-06")):
                soft = degraded and i == 0 and axis == "base" and j == 1
                k = k0 * (0.75 if soft else 1 + 0.02 * rng.standard_normal())
                rows.append(
                    {
                        "robot": f"R{i:03d}",
                        "axis": axis,
                        "date": date,
                        "status": "ok",
                        "error": "",
                        "level_pct": "5",
                        "stiffness": k,
                        "stiffness_std": 0.02 * k0,
                        "damping_motor": 0.03,
                        "damping_motor_std": 3e-4,
                        "torsional_f_hz": f0 * np.sqrt(k / k0),
                        "torsional_zeta": 0.3,
                        "chi2_per_line": 1.0,
                        "suggestion": "",
                    }
                )
    rows.append(
        {
            "robot": "R999",
            "axis": "base",
            "date": "2025-07-07",
            "status": "error",
            "error": "R999.npz: <not> a recording & more",
            "level_pct": "",
        }
    )
    return rows


def test_the_report_shows_the_flags_the_modes_of_each_axis_type_and_the_table(tmp_path):
    rows = _rows(12)
    drift = fleet_drift(rows, units={"stiffness": "N·m/rad"})
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("robot,axis,date,file\n")
    path = write_fleet_report(
        tmp_path / "fleet.html",
        drift,
        rows,
        n_rows=len(rows),
        units={"stiffness": "N·m/rad"},
        command="drivefreq fleet manifest.csv --out x",
        manifest=manifest,
    )
    html = path.read_text(encoding="utf-8")
    s = parse(html)
    assert s.sections == ["fleet"] and s.scripts == 0
    assert s.external_references() == [] and urls_anywhere(html) == []
    assert sorted(s.figures) == ["fleet-modes-1", "fleet-modes-2"] and set(s.figures.values()) == {1}
    (flag,) = drift.flagged
    assert flag.robot == "R000" and flag.cause == "stiffness-loss" and flag.line() in s.all_text
    assert "R999.npz: <not> a recording & more" in s.all_text  # escaped text, not markup
    assert "&lt;not&gt;" in html and "<not>" not in html
    assert html.count("R000 ⚑") == 2  # both rows of the flagged axis
    assert "all 49 rows" in s.all_text and "drivefreq fleet manifest.csv --out x" in s.all_text
    assert "sha256" in s.all_text
    assert "k (N·m/rad)" in s.all_text


def test_a_large_table_shows_its_first_rows_and_says_where_the_rest_is():
    rows = _rows(MAX_ROWS // 4 + 10, degraded=False)
    drift = fleet_drift(rows)
    report = build_fleet_report(drift, rows, n_rows=len(rows), units={})
    table = report.section("fleet").context["table"]
    assert len(table.rows) == MAX_ROWS
    assert table.caption.startswith(f"the first {MAX_ROWS} of {len(rows)} rows")
    assert "No axis moved beyond its uncertainty" in render_html(report)


def test_the_report_is_the_same_for_the_same_inputs():
    rows = _rows(10)
    drift = fleet_drift(rows)
    one = render_html(build_fleet_report(drift, rows, n_rows=len(rows), units={}))
    two = render_html(build_fleet_report(fleet_drift(rows), rows, n_rows=len(rows), units={}))
    assert one == two


def test_the_report_is_never_written_over_the_manifest(tmp_path):
    from drivefreq.errors import ParameterError

    rows = _rows(3)
    manifest = tmp_path / "m.csv"
    manifest.write_text("robot,axis,date,file\n")
    with pytest.raises(ParameterError, match=r"is an input file"):
        write_fleet_report(manifest, fleet_drift(rows), rows, n_rows=len(rows), units={}, manifest=manifest)
