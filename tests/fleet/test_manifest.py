"""fleet.manifest: the header is checked before any work; a bad line is an item with its error, named by line."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from drivefreq.errors import DataError
from drivefreq.fleet import read_manifest

HEADER = "robot,axis,date,file,kind,input,output,nperseg,f_min_hz,period_samples\n"


def _write(tmp_path: Path, text: str, name: str = "manifest.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_good_lines_become_items_with_typed_options_and_paths_relative_to_the_manifest(tmp_path):
    (tmp_path / "sub").mkdir()
    p = _write(
        tmp_path / "sub",
        HEADER
        + "R1,base,2025-03-14,rec.npz,,i_cmd,tach,512,1.5,\n"
        + "\n"  # blank lines are skipped
        + f"R2,forearm,2025-03-14T09:30,a.npz; {tmp_path / 'b.npz'},recording,i_cmd,-tach,,,256\n",
    )
    m = read_manifest(p)
    assert m.columns == tuple(HEADER.strip().split(","))
    one, two = list(m)
    assert (one.line, one.robot, one.axis, one.date, one.kind, one.error) == (
        2,
        "R1",
        "base",
        "2025-03-14",
        "recording",
        "",
    )
    assert one.files == (tmp_path / "sub" / "rec.npz",)
    assert one.options == {"nperseg": 512, "f_lo_hz": 1.5} and isinstance(one.options["nperseg"], int)
    assert two.line == 4 and two.files == (tmp_path / "sub" / "a.npz", tmp_path / "b.npz")
    assert (two.input, two.output, two.options) == ("i_cmd", "-tach", {"period_samples": 256})
    assert two.where == f"{p} line 4"


def test_the_settings_of_an_item_are_what_its_analysis_depends_on_not_its_ids(tmp_path):
    p = _write(
        tmp_path,
        HEADER
        + "R1,base,2025-01-01,a.npz,,i,o,512,,\nR2,base,2025-06-01,a.npz,,i,o,512,,\n"
        + "R1,base,2025-01-01,a.npz,,i,o,1024,,\n",
    )
    a, b, c = read_manifest(p)
    assert a.settings() == b.settings() != c.settings()


@pytest.mark.parametrize(
    "line,message",
    [
        (",base,2025-01-01,a.npz,,i,o,,,", r"line 2: robot is empty$"),
        ("R1,base,2025-02-30,a.npz,,i,o,,,", r"line 2: date='2025-02-30' is not an ISO 8601 date"),
        ("R1,base,14.03.2025,a.npz,,i,o,,,", r"line 2: date='14.03.2025' is not an ISO 8601 date"),
        ("R1,base,2025-01-01,a.npz,wav,i,o,,,", r"line 2: kind='wav' must be one of recording, frf$"),
        ("R1,base,2025-01-01,a.npz,,i,o,5x,,", r"line 2: nperseg='5x' is not an integer$"),
        ("R1,base,2025-01-01,a.npz,,i,o,,fast,", r"line 2: f_min_hz='fast' is not a number$"),
        ("R1,base,2025-01-01,a.npz,,,o,,,", r"line 2: a recording needs its input and output channels"),
        ("R1,base,2025-01-01,a.csv,frf,i,o,,,", r"line 2: an FRF file takes no channels or frf options"),
        ("R1,base,2025-01-01,a.npz,,i,o,,,,extra", r"line 2: 11 cells but the header has 10 columns$"),
    ],
)
def test_a_bad_line_is_an_item_whose_error_names_the_manifest_line_and_the_rule(tmp_path, line, message):
    p = _write(tmp_path, HEADER + line + "\n")
    (item,) = read_manifest(p)
    assert item.error.startswith(f"{p} line 2: ")
    assert re.search(message, item.error), item.error


@pytest.mark.parametrize(
    "text,message",
    [
        ("robot,axis,date\nR1,base,2025-01-01\n", r"line 1: required column\(s\) file missing"),
        ("robot,axis,date,file,colour\n", r"line 1: column 'colour' is not a manifest column; the columns are robot,"),
        ("robot,axis,date,file,file\n", r"line 1: column 'file' appears twice"),
        ("", r": empty; a manifest starts with a header"),
    ],
)
def test_a_bad_header_is_a_data_error_before_any_item(tmp_path, text, message):
    with pytest.raises(DataError, match=message):
        read_manifest(_write(tmp_path, text))


def test_a_manifest_that_is_missing_a_folder_or_not_utf8_is_a_data_error(tmp_path):
    with pytest.raises(DataError, match=r"missing.csv: no such manifest file$"):
        read_manifest(tmp_path / "missing.csv")
    with pytest.raises(DataError, match=r": is a directory, not a manifest file$"):
        read_manifest(tmp_path)
    p = tmp_path / "latin1.csv"
    p.write_bytes(HEADER.encode() + "R1,base,2025-01-01,Überlingen.npz,,i,o,,,\n".encode("latin-1"))
    at = len(HEADER) + len("R1,base,2025-01-01,")  # where the Latin-1 Ü stands
    with pytest.raises(DataError, match=rf"latin1.csv: not UTF-8 text \(near byte {at}\); a manifest is a CSV file"):
        read_manifest(p)


def test_a_byte_order_mark_is_not_part_of_the_first_column(tmp_path):
    p = tmp_path / "bom.csv"
    p.write_bytes(b"\xef\xbb\xbf" + HEADER.encode() + b"R1,base,2025-01-01,a.npz,,i,o,,,\n")
    assert read_manifest(p).columns[0] == "robot" and next(iter(read_manifest(p))).robot == "R1"
