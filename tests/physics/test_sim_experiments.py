"""Experiments: the CLI writes JSON and PNG; pull-out force follows the physics."""

import json

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim import scenes
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab import pull_out as po
from vel_gripper_sim.lab.cli import main
from vel_gripper_sim.lab.pull_out import pull_out_force, pull_out_trends
from vel_gripper_sim.lab.stability import contact_stability_map

MODEL = FingerModel()
LAW = FoldLaw(MODEL)


def test_cli_bending_writes_json_and_png(tmp_path):
    assert main(["bending", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "sim_bending.json").read_text())
    assert data["experiment"] == "bending"
    assert data["max_abs_error_pct"] < 1.0
    png = (tmp_path / "sim_bending.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_cli_rejects_unknown_experiment(capsys):
    with pytest.raises(SystemExit):
        main(["levitation"])
    assert "invalid choice" in capsys.readouterr().err


def test_pull_out_force_rises_with_pressure():
    low = pull_out_force(MODEL, 0.04, 40e3, "full", law=LAW)
    high = pull_out_force(MODEL, 0.04, 130e3, "full", law=LAW)
    assert low["touching"] and high["touching"]
    assert 0.0 < low["pull_out_force_n"] < high["pull_out_force_n"]
    assert high["pull_out_force_n"] > 2.0 * low["pull_out_force_n"]


def test_tip_mode_cannot_reach_a_large_cylinder():
    r = pull_out_force(MODEL, 0.06, 100e3, "tip", law=LAW)
    assert not r["touching"] and r["pull_out_force_n"] == 0.0


def test_trend_summary():
    rows = [
        {"mode": m, "diameter_mm": d, "pressure_kpa": p, "pull_out_force_n": f}
        for m, d, p, f in [
            ("full", 30, 40, 1.0),
            ("full", 30, 130, 3.0),
            ("full", 60, 40, 2.0),
            ("full", 60, 130, 4.0),
            ("tip", 30, 40, 2.0),
            ("tip", 30, 130, 4.0),
            ("tip", 60, 40, 0.0),
            ("tip", 60, 130, None),
        ]
    ]
    t = pull_out_trends(rows)
    assert t["full_rises_with_pressure_fraction"] == 1.0
    assert t["full_rises_with_diameter_fraction"] == 1.0
    assert t["small_cylinder_tip_over_full"] == pytest.approx(1.5)
    assert t["large_cylinder_tip_over_full"] == pytest.approx(20.0 / 3.0)


def test_the_three_pull_out_setups_share_one_row_builder_and_keep_their_rows(monkeypatch):
    """pull_out's cases, one builder for the three setups, are the rows the sweep always ran:
    every lock at the table-top placement; full and tip at their best depth and at the fixed
    opening (the run itself is faked: only the cases are compared)."""
    ran: list[po.PullCase] = []
    monkeypatch.setattr(po, "best_depth_search", lambda m, ds, locks, jobs, fidelity: {
        (d, x): 0.05 + d + x * 1e-3 for d in ds for x in locks
    })  # fmt: skip
    monkeypatch.setattr(po, "parallel_map", lambda f, cases, jobs: ran.extend(cases) or [])
    monkeypatch.setattr(po, "pull_out_trends", lambda rows: {})
    ds, ps, locks = (0.02, 0.05), (40e3, 130e3), [0, 4, 7]
    po.pull_out(MODEL, ds, ps, locks)
    grid = [(d, p) for d in ds for p in ps]
    expected = [po.PullCase(MODEL, po.TABLE_TOP, d, p, x) for x in locks for d, p in grid]
    expected += [
        po.PullCase(MODEL, po.BEST_DEPTH, d, p, x, depth_m=0.05 + d + x * 1e-3)
        for x in (0, 7)
        for d, p in grid
    ]
    expected += [
        po.PullCase(MODEL, po.FIXED_OPENING, d, p, x, opening_m=scenes.FIXED_OPENING_M)
        for x in (0, 7)
        for d, p in grid
    ]
    assert ran == expected


def test_the_contact_stability_map_marks_blow_ups_and_their_recovery():
    """Issue 14 item 3: a contact scene past the chain's bound blows up under 'raise' and
    runs on under 'substep'; well under it, it is stable."""
    result = contact_stability_map(
        MODEL, dts_s=(2e-4, 1e-3), stiffness_scales=(1.0,), masses_kg=(0.435,), probe_s=0.1
    )
    fine, coarse = result["cells"]
    assert fine["stable"] and not fine["bound_fails"] and fine["held"]
    assert not coarse["stable"] and "blew up" in coarse["reason"]
    assert coarse["recovered"] and not coarse["bound_fails"]
    assert result["recovery_holds"]
