"""The atomic report writer and the deterministic SVG pipeline."""

from __future__ import annotations

import os
import re
import sys

import numpy as np
import pytest

from drivefreq.errors import DataError, ParameterError

pytest.importorskip("drivefreq.report")
from drivefreq.report import InputFile, write_html  # noqa: E402
from drivefreq.report._svg import Layout, render_svg  # noqa: E402


# ------------------------------------------------------------------ writer
def test_write_html_writes_utf8_and_replaces_an_existing_report(tmp_path):
    out = tmp_path / "r.html"
    out.write_text("old")
    assert write_html(out, "<p>ζ ω</p>") == out
    assert out.read_text(encoding="utf-8") == "<p>ζ ω</p>"
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"]  # no temporary file left


def test_write_html_gives_the_file_normal_permissions(tmp_path):
    out = write_html(tmp_path / "r.html", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask


def test_write_html_is_atomic_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    out = tmp_path / "r.html"
    out.write_text("previous report")

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(ParameterError, match="cannot write .*No space left on device"):
        write_html(out, "new report")
    assert out.read_text() == "previous report"
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"]  # the temporary file was removed


def test_write_html_refuses_to_overwrite_an_input_file(tmp_path):
    data = tmp_path / "frf.csv"
    data.write_text("f_hz,re,im\n")
    with pytest.raises(ParameterError, match=r"is an input file \("):
        write_html(data, "<html>", inputs=[data])
    # also through another spelling of the same file (a symlink)
    link = tmp_path / "link.html"
    link.symlink_to(data)
    with pytest.raises(ParameterError, match="refusing to overwrite it"):
        write_html(link, "<html>", inputs=[str(data)])
    assert data.read_text() == "f_hz,re,im\n"


def test_write_html_to_a_directory_is_a_clear_error(tmp_path):
    with pytest.raises(ParameterError, match=r"is a directory; give a file name, e.g. .*report.html"):
        write_html(tmp_path, "<html>")


def test_write_html_into_a_missing_directory_is_a_clear_error(tmp_path):
    with pytest.raises(ParameterError, match="directory .*nope does not exist"):
        write_html(tmp_path / "nope" / "r.html", "<html>")


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root ignores permissions")
def test_write_html_into_a_read_only_directory_is_a_clear_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ParameterError, match="is not writable"):
            write_html(ro / "r.html", "<html>")
    finally:
        ro.chmod(0o755)


def test_write_html_into_an_unwritable_directory_is_a_clear_error(tmp_path, monkeypatch):
    # works as root too: make the temporary file creation fail as a read-only directory would
    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "open", denied)  # the writer creates its temporary file with os.open
    with pytest.raises(ParameterError, match=r"directory .* is not writable \(permission denied\)"):
        write_html(tmp_path / "r.html", "<html>")


def test_write_html_reports_other_creation_failures(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "open", full)
    with pytest.raises(ParameterError, match="cannot create a file in .*No space left"):
        write_html(tmp_path / "r.html", "<html>")


@pytest.mark.skipif(sys.platform == "win32" or os.geteuid() == 0, reason="root ignores permissions")
def test_write_html_over_a_read_only_file_is_a_clear_error(tmp_path):
    out = tmp_path / "r.html"
    out.write_text("x")
    out.chmod(0o444)
    with pytest.raises(ParameterError, match="is not writable"):
        write_html(out, "<html>")


def test_input_file_hash_matches_hashlib_and_missing_file_is_a_data_error(tmp_path):
    import hashlib

    p = tmp_path / "a.bin"
    payload = bytes(range(256)) * 5000  # > 1 MiB: several chunks
    p.write_bytes(payload)
    info = InputFile.from_path(p)
    assert info.sha256 == hashlib.sha256(payload).hexdigest() and info.size_bytes == len(payload)
    with pytest.raises(DataError, match="cannot read input file"):
        InputFile.from_path(tmp_path / "missing.csv")


# --------------------------------------------------------------------- svg
LAYOUT = Layout(kind="test", size_in=(4, 3))


def _draw(fig, axes, label="curve"):
    ax = axes[0, 0]
    f = np.logspace(0, 2, 200)
    ax.semilogx(f, 1 / (1 + (f / 10) ** 2), label=label)
    ax.legend()
    ax.set_xlabel("frequency (Hz)")


def test_svg_is_byte_identical_across_calls_and_clean():
    a = render_svg(_draw, key="fig-a", label="a", layout=LAYOUT)
    b = render_svg(_draw, key="fig-a", label="a", layout=LAYOUT)
    assert a == b
    assert a.startswith('<svg role="img" aria-label="a"')
    for bad in ("<?xml", "<!DOCTYPE", "<metadata", "<!--", "http", "xlink:", "Matplotlib"):
        assert bad not in a, bad


def test_svg_ids_carry_the_figure_key_and_references_follow():
    svg = render_svg(_draw, key="k1", label="a", layout=LAYOUT)
    ids = re.findall(r'\bid="([^"]+)"', svg)
    assert ids and all(i.startswith("k1-") for i in ids)
    refs = re.findall(r'href="#([^"]+)"', svg) + re.findall(r"url\(#([^)]+)\)", svg)
    assert refs and set(refs) <= set(ids)


def test_svg_does_not_depend_on_the_global_hashsalt():
    import matplotlib

    a = render_svg(_draw, key="k", label="a", layout=LAYOUT)
    with matplotlib.rc_context({"svg.hashsalt": "something else"}):
        b = render_svg(_draw, key="k", label="a", layout=LAYOUT)
    assert a == b


def test_svg_text_is_drawn_as_paths_so_labels_cannot_inject_markup():
    svg = render_svg(
        lambda fig, axes: _draw(fig, axes, "<script>alert(1)</script>"), key="k", label="<b>x</b>", layout=LAYOUT
    )
    assert "<script" not in svg and "alert" not in svg and "<b>" not in svg
    assert 'aria-label="&lt;b&gt;x&lt;/b&gt;"' in svg


def test_svg_key_must_be_a_plain_identifier():
    with pytest.raises(ValueError, match="figure key 'a b' must be letters"):
        render_svg(_draw, key="a b", label="", layout=LAYOUT)
