"""benchmarks/_common.py: the one percentile definition, the writer and the --quick flag."""

import importlib.util
import json
import math
import random
from pathlib import Path

import matplotlib
import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
# benchmarks/ is a directory of scripts, not a package: load the module from its file.
_spec = importlib.util.spec_from_file_location("_common", BENCHMARKS / "_common.py")
assert _spec is not None and _spec.loader is not None
common = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(common)


def test_percentiles_interpolate_linearly_between_ranks():
    # rank q/100 * (n - 1): p50 of 1..4 is halfway between 2 and 3; nearest-rank would say 2 or 3
    assert common.percentiles([4, 1, 3, 2], (0, 50, 100)) == {"p0": 1, "p50": 2.5, "p100": 4}
    assert common.percentiles([0.0, 10.0], (25, 99)) == pytest.approx({"p25": 2.5, "p99": 9.9})
    # p99 of 0..100 lands exactly on 99; statistics.quantiles' default would give 99.99
    assert common.percentiles(range(101))["p99"] == pytest.approx(99.0)


def test_percentiles_match_numpy_default_method():
    rng = random.Random(3)
    samples = [rng.lognormvariate(0.0, 1.0) for _ in range(997)]
    qs = (1, 50, 90, 99, 99.9)
    got = common.percentiles(samples, qs)
    assert list(got) == ["p1", "p50", "p90", "p99", "p99.9"]
    assert list(got.values()) == pytest.approx(list(np.percentile(samples, qs)), rel=1e-12)


def test_percentiles_edge_cases():
    assert common.percentiles([7.0]) == {"p50": 7.0, "p90": 7.0, "p99": 7.0}
    assert all(math.isnan(v) for v in common.percentiles([]).values())
    with pytest.raises(ValueError, match="outside"):
        common.percentiles([1.0], (101,))


def test_latency_ms_converts_seconds_and_counts():
    out = common.latency_ms([0.001, 0.002, 0.003])
    assert out["p50_ms"] == pytest.approx(2.0)
    assert out["mean_ms"] == pytest.approx(2.0)
    assert out["max_ms"] == pytest.approx(3.0)
    assert out["n"] == 3


def test_write_results_round_trip(tmp_path):
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 - after the backend is chosen

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    report = {
        "ratio": np.float64(1.5),
        "curve": np.array([1.0, 2.0]),
        "missing": math.nan,
        "rows": [{"n": np.int64(3)}],
    }
    path = common.write_results("thing", report, fig, tmp_path / "deep", quick=True)
    doc = json.loads(path.read_text())  # strict JSON: NaN would still parse, so check below
    assert path == tmp_path / "deep" / "thing.json"
    assert list(doc)[:2] == ["machine", "quick"]
    assert doc["quick"] is True
    assert doc["ratio"] == 1.5 and doc["curve"] == [1.0, 2.0] and doc["rows"] == [{"n": 3}]
    assert doc["missing"] == "nan"
    assert "NaN" not in path.read_text()
    assert doc["machine"]["cpu_count"] >= 1 and doc["machine"]["python"]
    assert "numpy" in doc["machine"]["versions"]
    png = (tmp_path / "deep" / "thing.png").read_bytes()
    assert png.startswith(b"\x89PNG")
    assert not plt.fignum_exists(fig.number)  # closed after saving


def test_write_results_refuses_quick_output_into_results():
    with pytest.raises(ValueError, match="must not overwrite"):
        common.write_results("x", {}, None, common.RESULTS, quick=True)


def test_write_results_refuses_a_report_that_sets_its_own_machine(tmp_path):
    with pytest.raises(ValueError, match="machine"):
        common.write_results("x", {"machine": {}}, None, tmp_path, quick=False)


def test_quick_flag_picks_the_throwaway_output_directory(tmp_path):
    assert common.parse_args("d", []).quick is False
    assert common.parse_args("d", []).out == common.RESULTS
    quick = common.parse_args("d", ["--quick"])
    assert quick.quick is True
    assert quick.out == common.QUICK_OUT
    assert common.QUICK_OUT.resolve() != common.RESULTS.resolve()
    assert common.parse_args("d", ["--quick", "--out", str(tmp_path)]).out == tmp_path


def test_parse_args_keeps_a_scripts_own_flags():
    parser = common.argument_parser("load")
    parser.add_argument("--clients", type=int, default=4)
    args = common.parse_args(parser, ["--quick", "--clients", "2"])
    assert (args.quick, args.clients, args.out) == (True, 2, common.QUICK_OUT)
