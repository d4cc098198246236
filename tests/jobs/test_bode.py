"""The bode job: stage timer, sections built in a second process, prebuilt sections."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq import get_axis
from drivefreq.errors import ParameterError

pytest.importorskip("drivefreq.report")
from drivefreq.jobs._worker import _Worker  # noqa: E402
from drivefreq.jobs.bode import StageTimer, bode_report  # noqa: E402
from drivefreq.jobs.bode_parts import side_sections  # noqa: E402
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
    with pytest.raises(
        ParameterError,
        match="prebuilt sections must be 'missing', 'describing', 'structural' or 'design', got summary",
    ):
        build_report(axis, prebuilt=[summary])


def test_section_4_built_from_a_pickled_ladder_is_the_one_built_here():
    # the main job's second process draws section 4 from a copy of the ladder (pickled across): the report must be
    # byte for byte the one drawn from the original
    import pickle

    from drivefreq.analysis import ladder
    from drivefreq.jobs.bode_parts import missing_part
    from tests.helpers import noisy_frf

    axis = get_axis("base")
    frfs = [noisy_frf(axis.model, np.linspace(1.0, 40.0, 120), rel=0.03, seed=11)]
    lad = ladder(frfs, "two-inertia")
    sections, omitted, times = missing_part(*pickle.loads(pickle.dumps((lad, frfs))))
    assert [s.id for s in sections] == ["missing"] and omitted == [] and times[0][0] == "section 4"
    here = build_report(axis, measurements=frfs, ladder=lad)
    there = build_report(axis, measurements=frfs, ladder=lad, prebuilt=sections)
    assert [s.id for s in there.sections] == [s.id for s in here.sections]
    assert render_html(there) == render_html(here)
    with pytest.raises(ParameterError, match="a prebuilt 'missing' section needs the ladder it shows"):
        build_report(axis, prebuilt=sections)


def test_a_prebuilt_design_section_goes_before_the_parameters():
    from drivefreq.jobs.bode_parts import loop_section

    axis = get_axis("base")
    design = loop_section(axis.model, "the base axis model")
    rep = build_report(axis, prebuilt=[design])
    assert [s.id for s in rep.sections] == ["summary", "bode", "design", "parameters"]
    assert rep.section("design") is design
    rows = [r[0] for r in design.context["margins"].rows]
    assert rows == ["motor loop", "load loop", "with the suggested notch"]  # the load loop is the notch's "before"
    # on the preset the load loop's notch buys 6.56 - 4.78 = 1.8 dB, less than a notch worth trying (3 dB)
    assert design.context["margins"].rows[2][1] == "6.56" and design.context["next_steps"] == []


def test_bode_report_times_every_stage_without_a_second_process_by_default(monkeypatch):
    import drivefreq.jobs._worker as w

    def forbidden(self, enabled):
        assert not enabled, "bode_report started a second process without parallel=True"
        self._pool = None

    monkeypatch.setattr(w._Worker, "__init__", forbidden)
    import drivefreq.jobs.bode as job_module

    # no simulated test: this is about the stages, not the data
    monkeypatch.setattr(
        job_module, "default_measurement", lambda axis, *, seed, progress=None: ([], "no simulated test")
    )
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
        "from drivefreq.jobs.bode_parts import side_sections\n"
        "axis = df.get_axis('wrist-twist')\n"
        "worker = _Worker(True)\n"
        "sections, omitted, times = worker.submit(side_sections, axis).result()\n"
        "worker.close()\n"
        "print(sorted(dict(omitted)))\n"
    )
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
    assert set(seen) == {"simulating the test", "fitting and diagnosing", "describing functions", "drawing the report"}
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
    assert not any(np.allclose(x.h, y.h) for x, y in zip(a, b))  # another seed, other noise


def _readme_friction() -> str:
    import re

    from tests.helpers import ROOT

    text = (ROOT / "docs" / "user-guide.md").read_text(encoding="utf-8")
    found = re.findall(r"Coulomb\s+friction\s+of\s+the\s+nonlinear\s+drive\s+\(([\d.]+)\s+N·m\s+fitted", text)
    assert len(found) == 1, "the user guide states the main job's Coulomb friction once"
    return found[0]


def test_the_seed_0_job_has_one_coulomb_friction_in_report_and_readme_and_reports_progress():
    from contextlib import contextmanager

    seen: set[str] = set()

    @contextmanager
    def factory(label):
        seen.add(label)
        yield lambda done, total: None

    job = bode_report(get_axis("base"), seed=0, progress=factory)
    rows = {r[0]: r for r in job.report.section("parameters").context["parameters"].rows}
    value = rows["coulomb-friction.torque_nm"][1]  # section 7: the model the comparison ends at
    readme = _readme_friction()
    digits = len(readme.split(".")[1])
    assert digits >= 3, "the README gives the friction to 3 digits, as section 4 prints it"
    # the README's number is section 7's, rounded to the digits it gives
    assert float(readme) == pytest.approx(float(value), abs=0.5 * 10.0**-digits + 1e-12)
    # section 4: the ladder added the friction (its value at that step; section 7 has the final model's)
    added = job.report.section("missing").context["added"].rows
    assert added[0][0] == "coulomb-friction" and "torque_nm = " in added[0][2]
    # the truth's stiffening spring and the backlash the ladder added explain the two levels alike: section 4
    # and the summary say so, and section 4 names the test that tells them apart
    amb = job.report.section("missing").context["ambiguities"].rows
    assert any(set(r[0].split(", ")) == {"backlash", "stiffening-spring"} and "preload" in r[2] for r in amb)
    assert (
        "cannot tell backlash from stiffening-spring apart"
        in job.report.section("summary").context["verdict"]["suggestion"]
    )
    assert {
        "simulating the test",
        "fitting and diagnosing",
        "loop design",
        "describing functions",
        "drawing the report",
    } <= seen
    # the loop is designed on that same model, its linear part (the friction is nonlinear)
    plant = job.report.section("design").context["plant"]
    assert (
        plant.startswith("the fitted two-inertia+coulomb-friction")
        and plant.endswith("(the loop analysis is linear)")
        and "its linear part, without the coulomb-friction" in plant
    )


def test_the_default_measurement_is_the_same_level_by_level():
    # measure_levels measures any subset of the levels alike (each level its own seeds): the test of two
    # levels is that of each level on its own, put together by measurement_of
    from drivefreq.jobs.defaults import default_measurement, measure_levels, measurement_of

    axis = get_axis("base")
    whole, _ = default_measurement(axis, seed=3)
    split, _ = measurement_of(axis, 3, measure_levels(axis, 3, [1]) + measure_levels(axis, 3, [0]))
    assert [(f.output, f.amplitude_pct) for f in split] == [(f.output, f.amplitude_pct) for f in whole]
    assert all(np.array_equal(a.h, b.h) and np.array_equal(a.coherence, b.coherence) for a, b in zip(split, whole))


def _machine(monkeypatch, *, cores, runnable=None, load=0.0):
    """The readings of :mod:`drivefreq.jobs._worker`: *cores* in the affinity mask, the runnable counts of the
    successive reads of /proc/loadavg (None: no such file) and the 1-minute load average."""
    import os

    import drivefreq.jobs._worker as w

    reads = iter(runnable or ())

    def read():
        if runnable is None:
            raise FileNotFoundError("/proc/loadavg")
        return f"{load:.2f} 0.50 0.40 {next(reads)}/312 4242\n"

    monkeypatch.setattr(w, "_read_loadavg", read)
    monkeypatch.setattr(w.time, "sleep", lambda s: None)
    monkeypatch.setattr(os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(cores)), raising=False)
    return w


@pytest.mark.parametrize(
    "runnable,cores,pays,free",
    [
        ((1, 1, 1), 2, True, 2),  # only the reader runs: both cores free, whatever the load average says
        ((2, 2, 2), 2, False, 1),  # one other task computes: one core free, not enough (FREE_CORES_NEEDED 1.5)
        ((1, 4, 1), 2, True, 2),  # a task woken for one read of three: the median does not count it
        ((2, 1, 2), 2, False, 1),
        ((6, 5, 6), 2, False, 0),  # a campaign and a test run: no core free (shown as 0, not -4)
        ((3, 3, 3), 4, True, 2),  # 2 others on 4 cores
        ((4, 4, 4), 4, False, 1),
    ],
)
def test_a_second_process_is_used_only_when_a_core_is_free_for_it_now(monkeypatch, runnable, cores, pays, free):
    w = _machine(monkeypatch, cores=cores, runnable=runnable, load=1.9)  # the average of the last minute is ignored
    ok, why = w.second_process_pays()
    assert ok is pays
    assert why == f"{'a second process' if pays else 'one process'}: {free:.1f} of {cores} cores free now"


@pytest.mark.parametrize(
    "load,cores,pays",
    [(0.2, 2, True), (0.5, 2, True), (0.6, 2, False), (3.5, 2, False), (2.4, 4, True), (2.6, 4, False)],
)
def test_without_a_runnable_count_the_rule_falls_back_on_the_load_average(monkeypatch, load, cores, pays):
    w = _machine(monkeypatch, cores=cores, runnable=None, load=load)
    assert w.busy_now() is None
    ok, why = w.second_process_pays()
    assert ok is pays  # 1.5 cores free of the 1-minute load: FREE_CORES_NEEDED
    chose = "a second process" if pays else "one process"
    assert why == f"{chose}: {max(cores - load, 0):.1f} of {cores} cores free of the 1-minute load average"


def test_a_runnable_count_not_in_the_expected_format_falls_back_on_the_load_average(monkeypatch):
    w = _machine(monkeypatch, cores=2, load=0.2)
    monkeypatch.setattr(w, "_read_loadavg", lambda: "0.20 0.50 0.40\n")  # a platform's file without the 4th field
    assert w.busy_now() is None
    assert w.second_process_pays() == (True, "a second process: 1.8 of 2 cores free of the 1-minute load average")


def test_bode_to_file_reads_its_data_files_with_the_quantities_and_record(tmp_path, monkeypatch):
    import drivefreq.jobs.bode as bode
    from drivefreq import FRF
    from drivefreq.measure import write_magphase

    f = np.linspace(1.0, 50.0, 50)
    frf = FRF(f_hz=f, h=get_axis("base").model.frequency_response(f, output="motor-velocity").h, std=np.full(50, 0.1))
    path = write_magphase(frf, tmp_path / "drive-tool.csv")
    seen = {}

    class Stop(Exception):
        pass

    def fake_report(axis, *, data, **_):  # stop before the (slow) report: the data is what is tested
        seen["data"] = data
        raise Stop

    monkeypatch.setattr(bode, "bode_report", fake_report)
    with pytest.raises(Stop):
        bode.bode_to_file(
            get_axis("base"),
            out=tmp_path / "r.html",
            data=[path],
            input_quantity="current",
            output_quantity="motor-velocity",
        )
    np.testing.assert_allclose(seen["data"][0].h, frf.h, rtol=1e-9)  # dB and degrees at full precision
    assert seen["data"][0].metadata["source"] == str(path)
    for name, value in (("input_quantity", "current"), ("output_quantity", "motor-velocity"), ("record", 1)):
        with pytest.raises(
            ParameterError,
            match=rf"{name}={value!r} says how to read the data files; there is no "
            r"data file",
        ) as info:
            bode.bode_to_file(get_axis("base"), out=tmp_path / "r.html", **{name: value})
        assert info.value.parameter == name
