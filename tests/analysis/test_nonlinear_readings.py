"""Nonlinear drives read by the diagnosis: what a linear block may add to them (issue 13).

The data are cases of the diagnosis campaign (``tests/data/nonlinear-readings``, the
files of ``tests/bench/campaign_diagnose.py``: its own simulator of the continuous
equations, RK4 for friction and backlash, its own estimators and writer; see
``tests/data/README.md``) and FRFs of ``outside_sim.py``. Each campaign case failed
before the rule its test names.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drivefreq.jobs import compare
from drivefreq.jobs.comparison import read_frf_files
from tests.analysis.outside_sim import BASE, Drive, frf_of, simulate_nonlinear
from tests.helpers import TEST_DATA

CASES = TEST_DATA / "nonlinear-readings"


def case(name):
    folder = CASES / name
    truth = json.loads((folder / "truth.json").read_text(encoding="utf-8"))
    frfs = read_frf_files([folder / f for f in truth["files"]])
    return truth, compare(frfs, fixed={"torque_constant": truth["drive"]["Kt"]})


def added(comparison):
    return [s.added for s in comparison.ladder.steps[1:] if s.added and s.how != "removed"]


def test_a_mode_pushed_against_its_strength_bound_is_not_a_finding():
    # one level of a backlash drive (multisine, load acceleration, std): the structural mode's strength ended at
    # 1.00001e-4 against its bound 1e-4, without a standard error: before the rule it was added as a finding
    truth, c = case("c0093_backlash")
    assert added(c) == []
    # on its bound the strength is the bound's number (without a standard error) or not told from zero (with one)
    reasons = [u.reason for u in c.ladder.diagnoses[0].not_identifiable if u.effect == "structural-mode"]
    assert reasons and "strength" in reasons[0] and ("search bound" in reasons[0] or "from zero" in reasons[0])
    # what the data do say: one level, a nonlinearity neither shown nor excluded (the lead's ambiguity)
    amb = c.as_dict()["ambiguities"]
    assert amb and truth["kind"] in amb[0]["effects"] and amb[0]["next_test"]


@pytest.mark.parametrize(
    ("name", "effect"), [("c0120_backlash", "backlash"), ("c0100_stiffening-spring", "stiffening-spring")]
)
def test_no_mode_on_the_resonance_that_the_nonlinear_effect_moves(name, effect):
    # three levels of a backlash drive (random, load acceleration), two of a stiffening spring (multisine, load
    # angle, ζ 0.006); the nonlinear effect explains the change with level, then a weak structural mode on top
    # of the drive's own resonance (within 4 % of it, strength 0.02-0.03) took the describing function's misfit
    # of the resonance's shape: before the rule the final model held both
    truth, c = case(name)
    assert added(c) == [effect]
    last = c.ladder.diagnoses[-1]
    modes = [s for s in last.candidates if s.effect == "structural-mode"]
    assert modes and not modes[0].earns_place and "drive's own resonance" in modes[0].remark


def test_a_second_effect_does_not_take_the_describing_functions_misfit_at_one_level():
    # three levels of a friction drive (3.5 % of the limit's torque, the lowest level at 6 %, coherence): after
    # the friction, backlash lowered the criterion by 97, all of it at the lowest level (at the others it
    # raised it): before the rule the final model held both
    truth, c = case("c0276_coulomb-friction")
    assert added(c) == ["coulomb-friction"]
    second = [s for s in c.ladder.diagnoses[-1].candidates if s.effect == "backlash"]
    assert second and not second[0].earns_place and "one excitation level only" in second[0].remark


@pytest.mark.parametrize(
    ("name", "effect", "size"),
    [
        ("c0238_stiffening-spring", "stiffening-spring", "stiffening-spring.stiffening_pct"),
        ("c0278_backlash", "backlash", "backlash.half_width_rad"),
    ],
)
def test_an_effect_sharing_the_load_sides_loose_direction_is_still_found(name, effect, size):
    # three levels of load angle with Kt held: the drive's stiffness and inertias are determined only loosely
    # (stiffness 40 ± 750 N·m/rad), and a relative spring or a clearance measured against that stiffness shares
    # the direction (stiffening_pct 4.9 ± 38 %) though the change with level places it (χ² per line 4.3 → 0.96);
    # before the conditional standard error it was "not identifiable" and nothing was added
    truth, c = case(name)
    assert added(c) == [effect]
    # the size itself shares the loose direction: its reported (marginal) standard error says so, and the
    # truth lies within two of them (6.3 % against 4.9 ± 37 %; 0.66 mrad against 3.1 ± 13 mrad)
    p = c.fit.parameters[size]
    assert p.std is not None and abs(p.value - truth["expect"]["nonlinear"][size]) < 2 * p.std


def _mode_factor(f_hz, f_res, zeta, strength):
    """The pair [(s/ωa)² + 2ζ s/ωa + 1]/[(s/ωr)² + 2ζ s/ωr + 1] (written here, not drivefreq's)."""
    s = 2j * np.pi * np.asarray(f_hz)
    wr = 2 * np.pi * f_res
    wa = wr / math.sqrt(1 + strength)
    return ((s / wa) ** 2 + 2 * zeta * s / wa + 1) / ((s / wr) ** 2 + 2 * zeta * s / wr + 1)


def test_a_mode_away_from_the_resonance_is_still_added_beside_a_nonlinear_effect():
    # friction (5 % of the torque at the limit, levels as amplitude_pct) and a structural mode of the sensor's
    # mount at 30 Hz, three times the torsional 10.1 Hz, in the output path: a linear block after the drive,
    # so each measured FRF (and its uncertainty, through |h| at the same coherence) is the friction drive's
    # times the pair, exactly
    i_lim, kt = 2.0, BASE["Kt"]
    d = Drive(**{**BASE, "Tc": 0.05 * kt * i_lim})
    frfs = []
    for i, pct in enumerate((10.0, 25.0, 60.0)):
        u, y = simulate_nonlinear(
            d, fs_hz=500.0, duration_s=30.0, f_max_hz=50.0, rms_a=pct / 100 * i_lim, noise_rel=0.02, seed=10 + i
        )
        frf = frf_of(
            u,
            y,
            fs_hz=500.0,
            nperseg=1024,
            f_lo_hz=0.5,
            f_hi_hz=45.0,
            metadata={"amplitude_pct": repr(pct), "excitation.f_lo_hz": "0", "excitation.f_hi_hz": "50"},
        )
        frfs.append(frf.replace(h=frf.h * _mode_factor(frf.f_hz, 30.0, 0.03, 0.3)))
    c = compare(frfs, fixed={"torque_constant": kt})
    assert sorted(added(c)) == ["coulomb-friction", "structural-mode"]
    f = c.fit.parameters["structural-mode.f_hz"]
    # 2 % noise, 3 × 92 lines: the mode's frequency within 1 % (and 3 standard errors) of 30 Hz
    assert abs(f.value - 30.0) < max(3 * f.std, 0.01 * 30.0)
