"""The bode job: stage timer, sections built in a second process, prebuilt sections."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import get_axis
from drivefreq.errors import ParameterError

pytest.importorskip("drivefreq.report")
from drivefreq.jobs._worker import _Worker  # noqa: E402
from drivefreq.jobs.bode import StageTimer, bode_report, side_sections  # noqa: E402
from drivefreq.report import build_report, render_html  # noqa: E402


def test_the_worker_runs_jobs_in_order_and_closes():
    worker = _Worker(True)
    assert worker.parallel
    try:
        first = worker.submit(sorted, [3, 1, 2])
        second = worker.submit(max, [3, 1, 2])
        assert first.result() == [1, 2, 3] and second.result() == 3
    finally:
        worker.close()
    assert not worker.parallel
    assert _Worker(False).submit(min, [3, 1, 2]).result() == 1  # inline when not enabled


def test_prebuilt_sections_are_used_as_given_and_others_rejected():
    axis = get_axis("base")
    sections, _, _ = side_sections(axis)
    structural = [s for s in sections if s.id == "structural"]
    rep = build_report(axis, prebuilt=structural)
    assert rep.section("structural") is structural[0]
    summary = rep.section("summary")
    with pytest.raises(ParameterError, match="prebuilt sections must be 'describing' or 'structural', got summary"):
        build_report(axis, prebuilt=[summary])


def test_bode_report_times_every_stage_without_a_second_process_by_default(monkeypatch):
    import drivefreq.jobs._worker as w

    def forbidden(self, enabled):
        assert not enabled, "bode_report started a second process without parallel=True"
        self._pool = None

    monkeypatch.setattr(w._Worker, "__init__", forbidden)
    import drivefreq.jobs.bode as job_module

    # no simulated test: this is about the stages, not the data
    monkeypatch.setattr(job_module, "default_measurement",
                        lambda axis, *, seed, progress=None: ([], "no simulated test"))
    timer = StageTimer()
    job = bode_report(get_axis("wrist-twist"), timer=timer)
    names = [t.name for t in timer.times]
    assert names[0] == "model" and names[-1] == "sections"
    assert all(t.seconds >= 0 for t in timer.times)
    assert abs(timer.total_s - sum(t.seconds for t in timer.times)) < 1e-12
    assert "<svg" in render_html(job.report)


def test_bode_report_rejects_a_bad_seed():
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ParameterError, match="seed=.* must be an integer >= 0"):
            bode_report(get_axis("wrist-twist"), seed=bad)


def test_a_script_without_a_main_guard_still_gets_its_report(tmp_path):
    # the second process is spawned: it imports the unguarded script, which fails there; the job must
    # notice the broken worker and build the sections itself
    import subprocess
    import sys

    script = tmp_path / "unguarded.py"
    script.write_text(
        "import drivefreq as df\n"
        "from drivefreq.jobs._worker import _Worker\n"
        "from drivefreq.jobs.bode import _side_result, side_sections\n"
        "axis = df.get_axis('wrist-twist')\n"
        "worker = _Worker(True)\n"
        "sections, omitted, times = _side_result(worker.submit(side_sections, axis), axis)\n"
        "worker.close()\n"
        "print(sorted(dict(omitted)))\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-1500:]
    assert proc.stdout.strip().splitlines()[-1] == "['Describing functions', 'Structural modes']"


def test_long_stages_report_progress_through_the_factory(monkeypatch):
    from contextlib import contextmanager

    import drivefreq.jobs.bode as job_module
    from drivefreq.errors import FitError

    monkeypatch.setattr(job_module, "compare_model", lambda *a, **k: (_ for _ in ()).throw(FitError("skipped here")))
    seen: dict[str, list[tuple[int, int]]] = {}

    @contextmanager
    def factory(label):
        calls = seen.setdefault(label, [])
        yield lambda done, total: calls.append((done, total))

    job = bode_report(get_axis("base"), progress=factory)
    assert job.failures == ("comparison: skipped here",)
    assert set(seen) == {"simulating the test", "describing functions"}
    for label, calls in seen.items():
        assert calls, f"no progress reported for {label!r}"
        done, total = calls[-1]
        assert 0 < done <= total and all(d <= t for d, t in calls)


def test_an_axis_without_structural_data_says_why_the_section_is_missing(monkeypatch):
    import drivefreq.jobs.bode as job

    # no simulated test needed to see the omitted section
    monkeypatch.setattr(job, "default_measurement", lambda axis, *, seed, progress=None: ([], "no simulated test"))
    rep = job.bode_report(get_axis("wrist-twist")).report
    assert "structural" not in [s.id for s in rep.sections]
    omitted = dict(rep.section("summary").context["omitted"])
    assert "no sway/yaw or four-DOF model" in omitted["Structural modes"]
    assert "Not in this report" in render_html(rep)


def test_a_different_seed_gives_different_data():
    from drivefreq.jobs.defaults import DEFAULT_TEST, level_seeds, measure_level

    axis, level = get_axis("base"), DEFAULT_TEST["levels_pct"][0]
    a = measure_level(axis, level, level_seeds(3)[0])
    b = measure_level(axis, level, level_seeds(4)[0])
    again = measure_level(axis, level, level_seeds(3)[0])
    assert all(np.array_equal(x.h, y.h) for x, y in zip(a, again))  # same seed, same data
    assert not any(np.allclose(x.h, y.h) for x, y in zip(a, b))     # another seed, other noise


def test_bode_to_file_reads_its_data_files_with_the_quantities_and_record(tmp_path, monkeypatch):
    import drivefreq.jobs.bode as bode
    from drivefreq import FRF
    from drivefreq.measure import write_magphase

    f = np.linspace(1.0, 50.0, 50)
    frf = FRF(f_hz=f, h=get_axis("base").model.frequency_response(f, output="motor-velocity").h,
              std=np.full(50, 0.1))
    path = write_magphase(frf, tmp_path / "drive-tool.csv")
    seen = {}

    class Stop(Exception):
        pass

    def fake_report(axis, *, data, **_):           # stop before the (slow) report: the data is what is tested
        seen["data"] = data
        raise Stop

    monkeypatch.setattr(bode, "bode_report", fake_report)
    with pytest.raises(Stop):
        bode.bode_to_file(get_axis("base"), out=tmp_path / "r.html", data=[path], input_quantity="current",
                          output_quantity="motor-velocity")
    np.testing.assert_allclose(seen["data"][0].h, frf.h, rtol=1e-9)   # dB and degrees at full precision
    assert seen["data"][0].metadata["source"] == str(path)
    for name, value in (("input_quantity", "current"), ("output_quantity", "motor-velocity"), ("record", 1)):
        with pytest.raises(ParameterError, match=rf"{name}={value!r} says how to read the data files; there is no "
                                                 r"data file") as info:
            bode.bode_to_file(get_axis("base"), out=tmp_path / "r.html", **{name: value})
        assert info.value.parameter == name
