"""Diagnosis and the ladder on synthetic FRFs with a known hidden effect (exact noise model).

The rig-made versions of these cases are in test_analysis_rig.py; here the
data are the truth plant's response times the effect's factor plus circular
complex Gaussian noise of a known std, so the answer is known exactly.
"""

import numpy as np
import pytest

from drivefreq import AXES, ParameterError
from drivefreq.analysis import diagnose, fit, ladder
from drivefreq.analysis.diagnosis import diagnose_fit
from drivefreq.models.effects import CurrentLoopLag, StructuralMode, TimeDelay
from tests.helpers import noisy_frf

BASE = AXES["base"].model
FORE = AXES["forearm"].model
TWIST = AXES["wrist-twist"].model
F = np.linspace(0.5, 50.0, 250)


def synth(model, effects=(), *, f=F, rel=0.03, seed=0, output="motor-velocity"):
    return noisy_frf(model, f, effects=effects, rel=rel, seed=seed, output=output)


CASES = [
    (BASE, StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1), "f_hz", 0.05),
    (BASE, TimeDelay(delay_s=2e-3), "delay_s", 0.10),
    (FORE, CurrentLoopLag(fc_hz=60.0), "fc_hz", 0.05),
    (FORE, StructuralMode(f_hz=25.0, zeta=0.03, strength=0.15), "zeta", 0.30),
]


@pytest.mark.parametrize("truth,effect,param,tol", CASES, ids=lambda x: getattr(x, "name", None))
def test_the_hidden_effect_is_ranked_first_and_recovered(truth, effect, param, tol):
    d = diagnose(synth(truth, [effect], seed=1), truth.structure)
    assert not d.within_noise and d.bands
    top = d.suggestions[0]
    assert top.effect == effect.name
    assert top.parameters[param] == pytest.approx(getattr(effect, param), rel=tol)
    assert top.chi2_after < 1.5
    assert top.chi2_before >= 3 * top.chi2_after
    assert top.delta_criterion < 0 and top.earns_place
    assert top.explanation == effect.explanation


def test_nothing_is_suggested_when_the_model_is_within_noise():
    for seed in (2, 3):
        d = diagnose(synth(BASE, seed=seed), "two-inertia")
        assert d.within_noise and d.suggestions == () and d.candidates == () and d.bands == ()
        assert "within noise" in d.message


def test_a_first_order_axis_with_a_hidden_delay():
    d = diagnose(synth(TWIST, [TimeDelay(delay_s=1.5e-3)], f=np.linspace(1, 100, 200), seed=4), "first-order")
    top = d.suggestions[0]
    assert top.effect == "time-delay" and top.parameters["delay_s"] == pytest.approx(1.5e-3, rel=0.1)
    assert top.chi2_after < 1.5


def test_a_band_names_the_missing_pair_near_its_frequency():
    d = diagnose(synth(BASE, [StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)], seed=5), "two-inertia")
    pairs = [b for b in d.bands if "pair near" in b.signature]
    assert pairs
    near = float(pairs[0].signature.split("near ")[1].split()[0])
    assert near == pytest.approx(14.0, rel=0.05)
    assert pairs[0].f_lo_hz <= 14.0 <= pairs[0].f_hi_hz


def test_the_greedy_ladder_adds_both_hidden_effects_and_stops_within_noise():
    hidden = [StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1), TimeDelay(delay_s=2e-3)]
    lad = ladder(synth(BASE, hidden, seed=6), "two-inertia")
    added = [s.added for s in lad.steps]
    assert added[0] is None and set(added[1:]) == {"structural-mode", "time-delay"}
    chi2 = [s.chi2_per_line for s in lad.steps]
    assert all(a > b for a, b in zip(chi2, chi2[1:]))
    assert lad.stopped == "within noise" and lad.final.statistics.within_noise
    assert lad.final.structure in ("two-inertia+structural-mode+time-delay", "two-inertia+time-delay+structural-mode")


def test_the_user_directs_the_ladder_with_add():
    frf = synth(BASE, [TimeDelay(delay_s=2e-3)], seed=7)
    lad = ladder(frf, "two-inertia", add=["time-delay:delay_s=0.001"], greedy=False)
    assert [s.how for s in lad.steps] == ["start", "user"]
    assert lad.final.parameters["time-delay.delay_s"].value == pytest.approx(2e-3, rel=0.1)
    assert lad.final.parameters["time-delay.delay_s"].std is not None
    assert lad.diagnosis.within_noise and lad.diagnosis.suggestions == ()


def test_a_fitted_effect_can_be_held_fixed():
    frf = synth(BASE, [TimeDelay(delay_s=2e-3)], seed=8)
    r = fit(frf, "two-inertia", effects=["time-delay:delay_s=0.002"], fixed={"time-delay.delay_s": 0.002})
    p = r.parameters["time-delay.delay_s"]
    assert p.fixed and p.value == 0.002 and p.std is None
    assert r.statistics.chi2_per_line < 1.3


def test_bad_diagnosis_options_are_rejected():
    r = fit(synth(BASE, [TimeDelay(delay_s=2e-3)], seed=9), "two-inertia")
    with pytest.raises(ParameterError, match=r"criterion='r2' must be 'bic' or 'aic'"):
        diagnose_fit(r, criterion="r2")
    with pytest.raises(ParameterError, match=r"max_steps=-1 must be an integer >= 0"):
        ladder(r.frfs, "two-inertia", max_steps=-1)


def test_a_candidate_whose_fit_fails_is_skipped_and_named_not_fatal(monkeypatch):
    # a refit that raises FitError (as a hard nonlinear candidate may) must not stop the diagnosis:
    # the other candidates are ranked, and the failure is said in the notes
    import drivefreq.analysis.diagnosis as dg
    from drivefreq import FitError

    real_refit = dg.refit

    def refit(result, specs, **kw):
        if specs[0][0].name == "time-delay":
            raise FitError("the two-inertia+time-delay fit did not converge from 3 starts")
        return real_refit(result, specs, **kw)

    monkeypatch.setattr(dg, "refit", refit)
    d = diagnose(synth(BASE, [StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)], seed=1), "two-inertia")
    assert d.suggestions[0].effect == "structural-mode"
    assert "time-delay" not in [c.effect for c in d.candidates]
    assert any("candidate time-delay was not ranked: its fit failed" in n and "did not converge" in n for n in d.notes)


# ------------------------------------------------ the candidates refitted serially or on threads
def test_candidates_refitted_one_after_another_give_the_threaded_diagnosis():
    # workers=1 (as inside a Dask worker, one per core) against 2 threads: the refits are independent and
    # each is the same sequence of float operations whichever thread runs it, with BLAS on one thread in
    # both, so the numbers agree to rounding (rel 1e-12: far below any fit's std, above bit noise)
    frf = synth(BASE, [StructuralMode(f_hz=14.0, zeta=0.04, strength=0.1)], seed=1)
    threaded = diagnose(frf, "two-inertia", workers=2)
    serial = diagnose(frf, "two-inertia", workers=1)
    assert len(threaded.candidates) == 3  # the three linear candidates were refitted (on 2 threads)
    assert [c.effect for c in serial.candidates] == [c.effect for c in threaded.candidates]
    for a, b in zip(serial.candidates, threaded.candidates, strict=True):
        assert a.parameters == pytest.approx(b.parameters, rel=1e-12)
        assert a.delta_criterion == pytest.approx(b.delta_criterion, rel=1e-12)
        assert a.chi2_after == pytest.approx(b.chi2_after, rel=1e-12)
    assert serial.message == threaded.message and serial.suggestions[0].effect == "structural-mode"


def test_workers_is_threaded_from_the_public_entry_points_down_to_the_refits(monkeypatch):
    import drivefreq.analysis.diagnosis as dg
    from drivefreq.jobs import compare, compare_model

    seen = []
    real = dg._run_each

    def spy(jobs, *, workers=None):
        seen.append(workers)
        return real(jobs, workers=workers)

    monkeypatch.setattr(dg, "_run_each", spy)
    frf = synth(BASE, [TimeDelay(delay_s=2e-3)], seed=9)  # misses a delay: every diagnosis refits candidates
    calls = [
        (lambda: diagnose(frf, "two-inertia", workers=1), 1),
        (lambda: diagnose_fit(fit(frf, "two-inertia"), workers=2), 2),
        (lambda: ladder(frf, "two-inertia", workers=1, greedy=False), 1),
        (lambda: compare(frf, "two-inertia", workers=2), 2),
        (lambda: compare_model([frf], BASE, workers=1), 1),
        (lambda: diagnose(frf, "two-inertia"), None),
    ]
    for call, workers in calls:
        seen.clear()
        call()
        assert seen and set(seen) == {workers}


@pytest.mark.parametrize("workers", [0, -2, 1.5, True, "2"])
def test_bad_workers_are_parameter_errors_before_any_fit(workers, monkeypatch):
    import drivefreq.analysis.diagnosis as dg
    import drivefreq.analysis.model_ladder as ml
    from drivefreq.jobs import compare

    def no_fit(*args, **kw):
        raise AssertionError("fitted before the options were checked")

    monkeypatch.setattr(dg, "fit", no_fit)
    monkeypatch.setattr(ml, "fit", no_fit)
    frf = synth(BASE, seed=2)
    message = rf"^workers={workers!r} must be an integer >= 1".replace(".", r"\.")
    for call in (
        lambda: diagnose(frf, "two-inertia", workers=workers),
        lambda: ladder(frf, "two-inertia", workers=workers),
        lambda: compare(frf, "two-inertia", workers=workers),
    ):
        with pytest.raises(ParameterError, match=message):
            call()
    r = fit(frf, "two-inertia")
    with pytest.raises(ParameterError, match=message):
        diagnose_fit(r, workers=workers)
