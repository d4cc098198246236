"""fleet.table: one item's row holds its fit and diagnosis as they are; the Parquet and CSV tables agree."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from drivefreq import AXES
from drivefreq.fleet import ID_COLUMNS, result_columns, table_columns, write_tables
from drivefreq.jobs import compare_model
from drivefreq.models.effects import StructuralMode
from tests.helpers import noisy_frf

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

F_HZ = np.linspace(1.0, 100.0, 120)


def _comparison(effects=(), seed=0):
    model = AXES["base"].model
    frf = noisy_frf(model, F_HZ, rel=0.02, seed=seed, effects=effects, metadata={"amplitude_pct": "5.0"})
    return compare_model([frf], model, refine=False)  # as the fleet job runs it


def test_the_result_columns_are_the_fit_and_its_modes_as_fitted():
    c = _comparison()
    cols, units = result_columns(c.fit, c.diagnosis)
    for name, p in c.fit.parameters.items():
        assert cols[name] == p.value and cols[f"{name}_std"] == p.std and units[name] == p.unit
    assert cols["torque_constant_std"] is None  # held at the axis's value
    # the modes of the fitted drive, checked against eq. 2's closed forms of the fitted parameters
    k, jl, c_, bl = (cols[n] for n in ("stiffness", "inertia_load", "shaft_damping", "damping_load"))
    assert cols["antiresonance_f_hz"] == pytest.approx(math.sqrt(k / jl) / (2 * math.pi), rel=1e-12)
    assert cols["antiresonance_zeta"] == pytest.approx((bl + c_) / (2 * math.sqrt(k * jl)), rel=1e-12)
    (tors,) = [m for m in c.fit.base.modes() if m.name == "torsional"]
    assert (cols["torsional_f_hz"], cols["torsional_zeta"]) == (tors.f_hz, tors.zeta)
    st = c.fit.statistics
    assert (cols["chi2_per_line"], cols["within_noise"], cols["n_lines"]) == (
        st.chi2_per_line,
        st.within_noise,
        st.n_lines,
    )
    assert (cols["level_pct"], cols["n_frfs"], cols["structure"]) == ("5", 1, "two-inertia")
    assert st.within_noise and cols["suggestion"] == "" and cols["suggestion_parameters"] == ""


def test_the_top_suggestion_and_its_parameters_are_in_the_row():
    c = _comparison(effects=(StructuralMode(f_hz=25.0, zeta=0.03, strength=0.1),), seed=1)
    cols, _ = result_columns(c.fit, c.diagnosis)
    top = c.diagnosis.suggestions[0]
    assert cols["suggestion"] == top.effect == "structural-mode"
    assert json.loads(cols["suggestion_parameters"]) == pytest.approx(top.parameters)
    assert json.loads(cols["suggestion_parameters"])["f_hz"] == pytest.approx(25.0, rel=0.02)  # 2 % noise per line
    assert cols["suggestion_delta_criterion"] == top.delta_criterion < -10


def _rows():
    c = _comparison()
    cols, units = result_columns(c.fit, c.diagnosis)
    ok = [
        {
            "robot": f"R{i}",
            "axis": "base",
            "date": f"2025-01-{i + 1:02d}",
            "file": f"r{i}.npz",
            "line": i + 2,
            "kind": "recording",
            "key": f"{i:064x}",
            "status": "ok",
            "error": "",
            **cols,
            "seconds": 0.5 + i,
            "drivefreq_version": "x",
            "units": units,
        }
        for i in range(6)
    ]
    bad = {
        "robot": "R9",
        "axis": "base",
        "date": "2025-02-01",
        "file": "bad.npz",
        "line": 9,
        "kind": "recording",
        "key": "f" * 64,
        "status": "error",
        "error": 'bad.npz: not a recording, "quoted"',
        "units": {},
    }
    return ok[:3] + [bad] + ok[3:]


def test_parquet_and_csv_hold_the_same_rows_in_the_same_columns_across_batches(tmp_path):
    rows = _rows()
    calls = []

    def factory():
        calls.append(1)
        return iter(rows)

    n = write_tables(factory, parquet=tmp_path / "t.parquet", csv_path=tmp_path / "t.csv", batch_rows=3)
    assert n == 7 and len(calls) == 2
    table = pq.read_table(tmp_path / "t.parquet")
    names = [
        "inertia_motor",
        "inertia_load",
        "damping_motor",
        "damping_load",
        "stiffness",
        "shaft_damping",
        "torque_constant",
        "gear_ratio",
    ]
    assert table.column_names == table_columns(names)
    assert table.column_names[: len(ID_COLUMNS)] == list(ID_COLUMNS) and "units" not in table.column_names
    assert json.loads(table.schema.metadata[b"drivefreq.units"])["stiffness"] == "N·m/rad"
    assert table.schema.field("line").type == pa.int64() and table.schema.field("within_noise").type == pa.bool_()
    with open(tmp_path / "t.csv", newline="", encoding="utf-8") as fh:
        lines = list(csv.reader(fh))
    assert lines[0] == table.column_names and len(lines) == 8
    from_parquet = table.to_pylist()
    for row, text, parquet_row in zip(rows, lines[1:], from_parquet):
        cells = dict(zip(lines[0], text))
        assert cells["error"] == row["error"] and parquet_row["error"] == row["error"]
        for name in ("stiffness", "chi2_per_line", "seconds"):
            if row["status"] == "ok":  # full precision: the CSV text reads back to the same float
                assert float(cells[name]) == row[name] == parquet_row[name]
            else:
                assert cells[name] == "" and parquet_row[name] is None
    assert [tmp for tmp in tmp_path.iterdir() if tmp.name.startswith(".")] == []


def test_an_empty_fleet_writes_tables_with_their_header(tmp_path):
    assert write_tables(lambda: iter(()), parquet=tmp_path / "t.parquet", csv_path=tmp_path / "t.csv") == 0
    assert pq.read_table(tmp_path / "t.parquet").num_rows == 0
    assert (tmp_path / "t.csv").read_text().splitlines()[0].startswith("robot,axis,date,file,line")
