"""fleet.store: keys follow the content (bytes and settings), not the ids; results are written whole or not at all."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from drivefreq.errors import DataError, ParameterError
from drivefreq.fleet import ResultStore, item_key, read_manifest
from drivefreq.fleet.store import file_digest


def _items(tmp_path, lines):
    p = tmp_path / "m.csv"
    p.write_text("robot,axis,date,file,input,output,nperseg\n" + "".join(line + "\n" for line in lines))
    return list(read_manifest(p))


def test_the_key_follows_the_files_bytes_and_the_settings_not_the_robot_or_date(tmp_path):
    (tmp_path / "a.npz").write_bytes(b"recording A")
    (tmp_path / "b.npz").write_bytes(b"recording A")  # same bytes, another name
    items = _items(
        tmp_path,
        [
            "R1,base,2025-01-01,a.npz,i,o,512",
            "R7,base,2026-05-05,b.npz,i,o,512",
            "R1,base,2025-01-01,a.npz,i,o,1024",
            "R1,forearm,2025-01-01,a.npz,i,o,512",
        ],
    )
    keys = [item_key(it, version="1.0")[0] for it in items]
    assert keys[0] == keys[1] and len({keys[0], keys[2], keys[3]}) == 3
    assert item_key(items[0], version="1.1")[0] != keys[0]  # a new version analyses again
    (tmp_path / "a.npz").write_bytes(b"recording A, changed")
    assert item_key(items[0], version="1.0")[0] != keys[0]  # a changed file is analysed again
    assert all(len(k) == 64 and int(k, 16) >= 0 for k in keys)


def test_a_missing_file_gives_a_key_and_its_problem_and_the_file_appearing_gives_another_key(tmp_path):
    (item,) = _items(tmp_path, ["R1,base,2025-01-01,gone.npz,i,o,512"])
    key, problem = item_key(item, version="1.0")
    assert problem == f"{item.where}: {tmp_path / 'gone.npz'}: no such input file"
    (tmp_path / "gone.npz").write_bytes(b"here now")
    again, none = item_key(item, version="1.0")
    assert none == "" and again != key


def test_a_bad_line_has_a_stable_key_and_its_error_as_problem(tmp_path):
    (item,) = _items(tmp_path, ["R1,base,yesterday,a.npz,i,o,512"])
    assert item_key(item, version="1") == item_key(item, version="1")
    assert "date='yesterday' is not an ISO 8601 date" in item_key(item, version="1")[1]


def test_file_digest_is_sha256_of_the_bytes(tmp_path):
    data = os.urandom(3 << 20)  # more than one 1 MiB chunk
    (tmp_path / "x").write_bytes(data)
    assert file_digest(tmp_path / "x") == hashlib.sha256(data).hexdigest()


def test_results_round_trip_as_strict_json_and_nothing_half_written_stays(tmp_path):
    store = ResultStore(tmp_path / "out")
    key = "ab" + "0" * 62
    assert store.get(key) is None and not store.has(key)
    path = store.put(key, {"status": "ok", "results": {"k": 1.5, "bad": float("nan"), "inf": float("inf")}})
    assert path == tmp_path / "out" / "items" / "ab" / f"{key}.json"
    assert store.get(key) == {"status": "ok", "results": {"k": 1.5, "bad": None, "inf": None}, "key": key}
    json.loads(path.read_text())  # strict JSON: no NaN
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left
    assert list(store.keys()) == [key]
    assert store.frf_path(key, 2) == tmp_path / "out" / "frf" / "ab" / f"{key}-2.csv"


def test_a_damaged_result_is_a_data_error_that_says_how_to_redo_it(tmp_path):
    store = ResultStore(tmp_path)
    key = "cd" + "1" * 62
    store.path(key).parent.mkdir(parents=True)
    store.path(key).write_text("{not json")
    with pytest.raises(DataError, match=r"line 1: not a fleet result .*; delete it to analyse the item again$"):
        store.get(key)
    store.path(key).write_text(json.dumps({"key": "other"}))
    with pytest.raises(DataError, match=rf"not the fleet result of item {key}; delete it"):
        store.get(key)


def test_the_log_appends_one_line_per_event(tmp_path):
    store = ResultStore(tmp_path)
    store.log("start", "k1", line=3)
    store.log("end", "k1", status="ok")
    lines = (tmp_path / "log" / "attempts.log").read_text().splitlines()
    assert [ln.split()[1:3] for ln in lines] == [["start", "k1"], ["end", "k1"]]
    assert lines[0].endswith(f"pid={os.getpid()} line=3") and lines[1].endswith("status=ok")


def test_a_store_is_a_folder_whose_parent_exists(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ParameterError, match=r"^out='.*f' is a file; give a folder"):
        ResultStore(tmp_path / "f")
    with pytest.raises(ParameterError, match=r"^out='.*a/b': folder .*a does not exist"):
        ResultStore(tmp_path / "a" / "b")


def test_a_store_that_cannot_be_created_is_a_parameter_error(tmp_path, monkeypatch):
    def refuse(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "mkdir", refuse)  # as root every folder is writable: refuse by hand
    with pytest.raises(ParameterError, match=r"^out='.*out': cannot create the folder \(Permission denied\)$"):
        ResultStore(tmp_path / "out")
