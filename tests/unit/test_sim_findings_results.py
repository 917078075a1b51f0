"""The findings' verdict code is unchanged by the fidelity routing: the committed runs of
``paper`` (the default, each scene the resolution rule's choice, and the dynamic baseline
kept beside it) carry the verdicts that ``findings_table`` computes from their own
sweeps, and the two runs agree on every verdict (docs/sim-experiments.md, "Fidelity")."""

import json
from pathlib import Path

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.lab.findings import findings_table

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
