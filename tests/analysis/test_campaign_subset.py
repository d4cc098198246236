"""Issue 13's diagnosis campaign on its committed 20-case subset, through the CLI.

The files in ``tests/data/campaign`` were made by ``tests/bench/campaign_diagnose.py``
(``--write-subset``): its own simulator of the continuous drive equations, its own
FRF estimator and writer, nothing of drivefreq's rig, models or fit. Each case is
run as a user would (``drivefreq compare FILES --json --fix torque_constant=Kt``,
plus ``--ladder`` where the ladder is not yet the default) and scored with the
campaign's own scoring; the assertion is issue 13's acceptance targets (top-1 ≥ 0.95,
false alarms ≤ 0.02, frequencies and delays within 5 % in ≥ 95 %, |median z| ≤ 0.5,
≥ 90 % of |z| ≤ 2, χ² of the final model ≤ 1.25× the truth's). On a subset of 20 the
targets are strict (one miss in the 16 cases with an effect already fails top-1):
they are the issue's, not loosened for the smaller sample.
"""

from __future__ import annotations

import json

from tests.bench import campaign_diagnose as campaign
from tests.helpers import TEST_DATA

SUBSET = TEST_DATA / "campaign"


def _run(run_cli, truth: dict, help_text: str) -> dict:
    code, out, err = run_cli(*campaign.engine_args(truth, SUBSET, help_text))
    if code or not out.strip():
        return {"_error": f"exit {code}: {(err.strip().splitlines() or [''])[-1][:200]}"}
    return json.loads(out)


def test_the_subset_is_the_campaigns_own():
    truths = json.loads((SUBSET / "truth.json").read_text(encoding="utf-8"))
    assert len(truths) == 20
    assert {t["kind"] for t in truths.values()} == set(campaign.KINDS)
    for truth in truths.values():
        for name in truth["files"]:
            head = campaign.read_frf_csv(SUBSET / name)["head"]
            assert head["source"] == f"campaign_diagnose.py {truth['id']}"


def test_diagnosis_meets_the_issue_13_targets_on_the_subset(run_cli):
    truths = json.loads((SUBSET / "truth.json").read_text(encoding="utf-8"))
    _, help_text, _ = run_cli("compare", "--help")
    results = [campaign.score_case(truth, _run(run_cli, truth, help_text), SUBSET) for truth in truths.values()]
    summary = campaign.summarize(results)
    missed = {name: value for name, (value, met) in campaign.meets_targets(summary).items() if not met}
    assert not missed, (
        f"issue 13 targets missed on the campaign subset: {missed}\n"
        f"{campaign.report(results)}\n{campaign.result_line(summary)}"
    )
