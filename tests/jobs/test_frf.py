"""jobs.frf and measure.frf_from_recording: the estimator's rules first, quality counts in their place."""

from __future__ import annotations

import numpy as np
import pytest

from drivefreq.errors import DataError, ParameterError
from drivefreq.jobs import frf_to_file
from drivefreq.measure import Recording, frf_from_recording, read_frf
from tests.helpers import KULEUVEN_MAT


def _recording(n: int = 3000) -> Recording:
    rng = np.random.default_rng(0)
    u = rng.standard_normal(n)
    y = np.convolve(u, [0.5, 0.3, 0.2])[:n] + 0.01 * rng.standard_normal(n)  # a short FIR and a little noise
    return Recording(channels={"u": u, "y": y}, fs_hz=1000.0, quantities={"y": "motor-velocity"}, source="rec.csv")


def test_the_quality_counts_are_filled_in_after_the_estimate_in_their_place():
    res = frf_from_recording(_recording(), input="u", output="y", nperseg=256)
    keys = list(res.frf.metadata)
    assert keys[keys.index("source") :] == [
        "source",
        "input_channel",
        "output_channel",
        "quality.input",
        "quality.output",
    ]
    assert res.frf.metadata["quality.output"] == "0 spikes, 0 missing, 0 held"
    # the estimate is Welch H1 of the FIR: 0.5 + 0.3 e^{-jω/fs} + 0.2 e^{-2jω/fs}, within its uncertainty
    w = 2 * np.pi * res.frf.f_hz / 1000.0
    fir = 0.5 + 0.3 * np.exp(-1j * w) + 0.2 * np.exp(-2j * w)
    assert np.mean(res.frf.covers(fir, level=0.99)) >= 0.9  # 99 % regions: ~99 % coverage, 90 % is room


def test_a_periodic_estimate_has_the_same_metadata_in_the_result_and_its_periodic_part():
    res = frf_from_recording(_recording(), input="u", output="y", period_samples=100, drop_periods=1)
    assert dict(res.periodic.frf.metadata) == dict(res.frf.metadata)
    assert res.frf.metadata["quality.input"].endswith("held")


@pytest.mark.parametrize(
    "options,error,message,parameter",
    [
        (
            {"period_samples": 100, "drop_periods": -1},
            ParameterError,
            r"^rec.csv: drop_periods=-1 must be an integer",
            "drop_periods",
        ),
        (
            {"period_samples": 1},
            ParameterError,
            r"^rec.csv: period_samples=1 must be an integer >= 4",
            "period_samples",
        ),
        (
            {"period_samples": 7},
            DataError,
            r"^rec.csv: the record has 3000 samples = 428.571 periods of period_samples=7",
            "period_samples",
        ),
        (
            {"period_samples": 4000},
            ParameterError,
            r"period_samples=4000 is longer than the record \(3000 samples\)",
            "period_samples",
        ),
        ({"drop_periods": 1}, ParameterError, r"^drop_periods=1 needs period_samples", "drop_periods"),
        ({"f_lo_hz": 30.0, "f_hi_hz": 10.0}, ParameterError, r"^f_lo_hz=30 must be less than f_hi_hz=10", "f_lo_hz"),
        ({"f_hi_hz": float("inf")}, ParameterError, r"^f_hi_hz=inf must be a finite frequency >= 0 Hz", "f_hi_hz"),
        ({"nperseg": 5000}, ParameterError, r"^rec.csv: nperseg=5000 is longer than the record", "nperseg"),
    ],
)
def test_every_rule_is_the_estimators_and_names_its_parameter(options, error, message, parameter):
    with pytest.raises(error, match=message) as info:
        frf_from_recording(_recording(), input="u", output="y", **options)
    assert info.value.parameter == parameter


def test_frf_to_file_reports_spikes_of_the_kuleuven_recording_and_never_writes_over_it(tmp_path):
    job = frf_to_file(
        KULEUVEN_MAT,
        out=tmp_path / "load.csv",
        input="iq_refx",
        output="-theta_my",
        output_quantity="load-angle",
        period_samples=2500,
        drop_periods=1,
    )
    notes = job.notes()
    # 664: the count of the periodic rule's two-sweep median polish (quality.py)
    assert len(notes) == 2 and "(the input); not removed" in notes[0] and "iq_adx 664 spikes" in notes[1]
    assert read_frf(job.out).n_averages == 19 and job.summary().startswith(f"wrote {job.out}: current → load-angle")
    with pytest.raises(ParameterError, match="is an input file"):
        frf_to_file(KULEUVEN_MAT, out=KULEUVEN_MAT, input="iq_refx", output="theta_mx", output_quantity="angle")


def test_frf_to_file_with_a_reference_writes_the_three_channel_frf_and_the_loop_functions(tmp_path):
    from drivefreq.jobs import measure_to_file
    from drivefreq.models import get_axis

    measure_to_file(
        get_axis("base"),
        out=tmp_path / "m.csv",
        time_series=tmp_path / "rec.npz",
        duration_s=8.0,
        closed_loop="kp=0.25,ti_s=0.05",
        nperseg=2048,
    )
    job = frf_to_file(
        tmp_path / "rec.npz",
        out=tmp_path / "g.csv",
        input="i_cmd",
        output="tach",
        reference="r",
        sensitivity_out=tmp_path / "s.csv",
        complementary_out=tmp_path / "t.uff",
        nperseg=2048,
    )
    g, s, t = read_frf(tmp_path / "g.csv"), read_frf(tmp_path / "s.csv"), read_frf(tmp_path / "t.uff")
    assert g.chain.estimator == "three-channel" and g.metadata["loop.excite"] == "current"
    np.testing.assert_allclose(s.h + t.h, 1.0, atol=1e-9)  # UFF keeps 12 significant digits
    lines = job.summary().splitlines()
    assert lines[0].startswith(f"wrote {tmp_path / 'g.csv'}: current → motor-velocity")
    assert "three-channel welch (closed loop, reference r) estimate" in lines[0]
    assert lines[1].startswith(f"wrote {tmp_path / 's.csv'}: sensitivity S current → current")
    assert lines[2].startswith(f"wrote {tmp_path / 't.uff'}: complementary T current → current")
    with pytest.raises(ParameterError, match=r"sensitivity_out needs a reference channel") as info:
        frf_to_file(
            tmp_path / "rec.npz",
            out=tmp_path / "h.csv",
            input="i_cmd",
            output="tach",
            sensitivity_out=tmp_path / "s2.csv",
        )
    assert info.value.parameter == "sensitivity_out"
    with pytest.raises(ParameterError, match=r"complementary_out='.*x.csv' is the same file as out") as info:
        frf_to_file(
            tmp_path / "rec.npz",
            out=tmp_path / "x.csv",
            input="i_cmd",
            output="tach",
            reference="r",
            complementary_out=tmp_path / "x.csv",
        )
    assert info.value.parameter == "complementary_out" and not (tmp_path / "x.csv").exists()
