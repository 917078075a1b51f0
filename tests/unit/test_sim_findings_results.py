"""The findings' verdict code is unchanged by the fidelity routing: the committed runs of
``paper`` (the default, each scene the resolution rule's choice, and the dynamic baseline
kept beside it) carry the verdicts that ``findings_table`` computes from their own
sweeps, and the two runs agree on every verdict (docs/sim-experiments.md, "Fidelity")."""

import json
from pathlib import Path

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.lab.compare import _pull_key
from vel_gripper_sim.lab.findings import findings_table
from vel_gripper_sim.lab.pull_out import capped_force_n

RESULTS = Path(__file__).resolve().parents[2] / "benchmarks" / "results"
RUNS = {"auto": "sim_paper.json", "dynamic": "sim_paper_dynamic.json"}
TIP = Lock.tip(FingerModel().geometry.n_folds).locked_folds


def _run(fidelity: str) -> dict:
    return json.loads((RESULTS / RUNS[fidelity]).read_text())


@pytest.mark.parametrize("fidelity", list(RUNS))
def test_each_runs_verdicts_follow_from_its_sweeps(fidelity):
    run = _run(fidelity)
    assert run["fidelity"] == fidelity
    table = findings_table(run["pullout"], run["trend"], run["conformity"], run["grasp"], TIP)
    assert [(r["finding"], r["verdict"], r["sim"]) for r in table] == [
        (r["finding"], r["verdict"], r["sim"]) for r in run["findings"]
    ]


def test_the_default_and_the_dynamic_run_give_the_same_verdicts():
    verdicts = {f: [r["verdict"] for r in _run(f)["findings"]] for f in RUNS}
    assert verdicts["auto"] == verdicts["dynamic"]
    assert len(verdicts["auto"]) == 7


def test_every_quasi_static_pull_out_is_within_its_expected_error_of_its_dynamic_row():
    """The resolution rule's promise checked on the committed run (docs/quasi-static.md,
    "Every quasi-static answer against its dynamic row"): each pull-out the quasi-static
    fidelity answered against the dynamic run's row of the same scene."""
    base = _run("dynamic")
    dynamic = {_pull_key(r): r for r in [*base["pullout"]["rows"], *base["trend"]["rows"]]}
    auto = _run("auto")
    rows = [*auto["pullout"]["rows"], *auto["trend"]["rows"]]
    answered = [r for r in rows if r["fidelity"] == "quasi_static"]
    assert len(answered) >= 200
    misses = []
    for r in answered:
        ref = capped_force_n(dynamic[_pull_key(r)])
        error_pct = 100.0 * abs(capped_force_n(r) - ref) / max(ref, 1e-9)
        if error_pct > r["expected_force_error_pct"] + 1e-9:
            misses.append((_pull_key(r), round(error_pct, 1), r["expected_force_error_pct"]))
    assert misses == []
