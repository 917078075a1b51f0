"""benchmarks/ladder.py: docs/performance.md's speed table is the one generated from
benchmarks/results/ladder.json; a figure a result file lacks is listed as missing, not
invented; the table follows the JSON's figures."""

import copy
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "benchmarks"
RESULTS = BENCHMARKS / "results"
#: Stand-ins for the model's 130 kPa angle and sim.py's sim seconds per answer: these tests
#: check which points exist, not their values.
ANGLE_130_RAD = 3.0
SIM_S_PER_ANSWER = 1.3


@pytest.fixture(scope="module")
def ladder():
    # benchmarks/ is a directory of scripts that import each other (_common).
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(BENCHMARKS))
        import ladder  # noqa: PLC0415

        yield ladder


@pytest.fixture(scope="module")
def docs(ladder):
    return {
        name: json.loads((RESULTS / f"{name}.json").read_text())
        for name in ladder.SOURCES
        if (RESULTS / f"{name}.json").exists()
    }


def test_the_docs_table_is_the_generated_one(ladder):
    generated = ladder.table_markdown(json.loads((RESULTS / "ladder.json").read_text()))
    in_doc = ladder.doc_table((ROOT / "docs" / "performance.md").read_text())
    assert in_doc is not None, "docs/performance.md has no ladder-table block"
    assert in_doc == generated, "regenerate it: python benchmarks/ladder.py --update-doc"


def test_every_fidelity_has_a_point_or_a_missing_entry_on_each_panel(ladder, docs):
    built = ladder.build(docs, ANGLE_130_RAD, SIM_S_PER_ANSWER)
    fidelities = (
        "energy model",
        "quasi-static",
        "dynamic adaptive",
        "dynamic fine",
        "MuJoCo",
        "FE",
    )
    for panel in ("free_bending", "hold"):
        have = {p["fidelity"] for p in built[panel]}
        missing = {m["fidelity"] for m in built["missing"] if m["panel"] == panel}
        assert set(fidelities) <= have | missing, (panel, have, missing)


def test_a_missing_result_file_gives_missing_entries_not_points(ladder, docs):
    without = {k: v for k, v in docs.items() if k != "quasi_static"}
    built = ladder.build(without, ANGLE_130_RAD, SIM_S_PER_ANSWER)
    assert not [p for p in built["hold"] if p["source"] == "quasi_static"]
    assert any("quasi_static.json" in m["why"] for m in built["missing"] if m["panel"] == "hold")


def test_the_table_follows_the_json(ladder):
    report = json.loads((RESULTS / "ladder.json").read_text())
    edited = copy.deepcopy(report)
    point = next(p for p in edited["hold"] if p["fidelity"] == "quasi-static")
    point["error_pct"] = 0.123
    table = ladder.table_markdown(edited)
    assert table != ladder.table_markdown(report)
    assert "| 0.12 %," in table


def test_a_result_file_without_a_figure_gives_missing_entries(ladder, docs):
    broken = copy.deepcopy(docs)
    del broken["sim"]["default_scene"]
    built = ladder.build(broken, ANGLE_130_RAD, SIM_S_PER_ANSWER)
    assert not [p for p in built["free_bending"] if p["source"] == "sim"]
    whys = [m["why"] for m in built["missing"] if m["fidelity"] == "dynamic adaptive"]
    assert any("default_scene" in why for why in whys), whys
