"""The fair setups (touching, escapes, area friction, placements, the half-disc) and the
findings table's computation; the full sweeps run in ``python -m vel_gripper_sim.lab paper``
only."""

import copy
from dataclasses import replace

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab import auto
from vel_gripper_sim.lab import pull_out as pull_out_module
from vel_gripper_sim.lab.auto import within_rule
from vel_gripper_sim.lab.cli import experiments as experiment_table
from vel_gripper_sim.lab.conformity import (
    IRREGULAR,
    ConformityCase,
    conformity_samples,
    half_disc_radius_m,
    run_conformity_case,
)
from vel_gripper_sim.lab.findings import findings_table, plot_paper
from vel_gripper_sim.lab.pull_dynamic import mean_grasp
from vel_gripper_sim.lab.pull_out import (
    BEST_DEPTH,
    FIXED_OPENING,
    TABLE_TOP,
    PullCase,
    best_depth_search,
    pull_out_force,
)
from vel_gripper_sim.lab.pull_ramp import escape_direction
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.scenes import (
    FIXED_OPENING_M,
    PullSetup,
    pull_cylinder,
    pull_out_grasp,
    table_top_depth_m,
)
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
TIP = 7


def test_touching_is_the_time_average_of_both_fingers():
    world = pull_out_grasp(MODEL, pull_cylinder(0.03), 40e3, "full", PullSetup(law=LAW))
    forces, contact_m = mean_grasp(world)
    # Measured: 1.55 / 1.55 N at 40 kPa, full mode, 30 mm (1.77 / 1.77 N under the fixed
    # rule); sim_paper.json has the same case.
    assert forces == pytest.approx([1.55, 1.55], rel=0.05)
    assert contact_m > 0.0


def test_escape_counts_sideways_and_down_but_not_settling_up():
    start = (0.0, -0.08, 0.0)
    assert escape_direction(start, (0.0, -0.085, 0.0)) is None
    assert escape_direction(start, (0.0, -0.0905, 0.0)) == "down"
    assert escape_direction(start, (-0.0105, -0.082, 0.0)) == "sideways"
    assert escape_direction(start, (0.0, -0.06, 0.0)) is None  # up into the hand


def test_the_fixed_opening_option_and_the_placement_are_reported():
    r = pull_out_force(MODEL, 0.06, 40e3, "tip", law=LAW, opening_m=FIXED_OPENING_M)
    assert r["opening_mm"] == pytest.approx(62.0)
    assert r["depth_mm"] == pytest.approx(table_top_depth_m(MODEL, 0.06) * 1e3)
    assert not r["touching"] and r["pull_out_force_n"] == 0.0  # beyond the tip's reach


def test_area_friction_holds_a_free_object_up_to_its_cap():
    """set_object_shear: a free cylinder, no finger touching, pulled with 1 N."""
    spec = ObjectSpec("cylinder", 0.1, diameter_m=0.02, depth_m=0.05)
    cfg = SceneConfig(opening_m=0.1, gravity_m_s2=0.0, obj=spec)
    moved = {}
    for cap_n in (2.0, 0.5):
        world = GripperWorld(MODEL, cfg, LAW)
        world.release_object()
        world.set_object_shear(cap_n)
        world.set_object_force(0.0, -1.0)
        world.step(0.2)
        pose = world.state(with_contacts=False).object_pose
        moved[cap_n] = -0.05 - pose[1]
    assert abs(moved[2.0]) < 1e-5  # held by the shear
    # The rest accelerates it: (1 - 0.5) N / 0.1 kg over 0.2 s -> 0.1 m.
    assert moved[0.5] == pytest.approx(0.5 / 0.1 * 0.2**2 / 2, rel=0.05)
    with pytest.raises(ValueError, match="must be finite and >= 0"):
        world.set_object_shear(-1.0)


def test_area_friction_adds_to_the_pull_out():
    """Full mode, 40 mm, 40 kPa (a short pull), fixed opening: the skin's shear adds
    about tau b l_c on top of the Coulomb hold."""
    plain = pull_out_force(MODEL, 0.04, 40e3, "full", law=LAW, opening_m=FIXED_OPENING_M)
    skin = pull_out_force(
        MODEL, 0.04, 40e3, "full", law=LAW, opening_m=FIXED_OPENING_M, shear_pa=10e3
    )
    assert plain["pull_out_force_n"] is not None and skin["pull_out_force_n"] is not None
    assert skin["pull_out_force_n"] > plain["pull_out_force_n"] + 1.0


def test_best_depth_search_keeps_the_strongest_depth(monkeypatch):
    def fake(case):
        peak_m = 0.062 if case.locked == 0 else 0.052
        return {"pull_out_force_n": 10.0 - abs(case.depth_m - peak_m) * 100, "max_pull_n": 40.0}

    monkeypatch.setattr(pull_out_module, "run_pull_case", fake)
    best = best_depth_search(MODEL, (0.02, 0.04), (0, TIP))
    assert best[0.02, 0] == pytest.approx(0.065)  # 85, 75, 65, ... mm: nearest to 62
    assert best[0.04, TIP] == pytest.approx(0.055)  # 75, 65, 55, ... mm: nearest to 52


def test_the_half_disc_sits_at_the_finger_base_and_fits_the_full_finger():
    sample = conformity_samples(MODEL)["half_disc"]
    radius_m = half_disc_radius_m(MODEL)
    assert radius_m == pytest.approx(0.0867, abs=2e-4)  # the free curl at 50 kPa
    placed = replace(sample.spec, depth_m=sample.depth_m)
    world = GripperWorld(
        MODEL, SceneConfig(opening_m=2 * radius_m + 1e-3, gravity_m_s2=0.0, obj=placed)
    )
    top_m = max(y for poly in world.object_outline() for _, y in poly)
    assert top_m == pytest.approx(-1.5e-3, abs=1e-6)  # the equator just under the palm
    full, locked = (
        run_conformity_case(
            ConformityCase(MODEL, "half_disc", sample, n, sample.depth_m, (50e3, 100e3))
        )
        for n in (0, 5)
    )
    # Measured: full 73.5 mm at 50 kPa (the matched pressure); 5 locked 0 mm.
    assert full[0]["contact_length_mm"] > 60.0
    assert max(r["contact_length_mm"] for r in locked) < 5.0


def _pull_rows(tip_small, full_small, tip_large):
    rows = []
    for setup, locked, d, forces in [
        (TABLE_TOP, TIP, 20.0, tip_small),
        (TABLE_TOP, 0, 20.0, full_small),
        (TABLE_TOP, TIP, 60.0, tip_large),
        (TABLE_TOP, 0, 60.0, [5.0, 30.0]),
        (BEST_DEPTH, TIP, 60.0, [8.0, 30.0]),
        (FIXED_OPENING, 0, 20.0, [2.0, 25.0]),
        (FIXED_OPENING, 0, 60.0, [4.0, 24.0]),
    ]:
        for p, f in zip((40.0, 130.0), forces, strict=True):
            rows.append(
                {
                    "setup": setup,
                    "locked_folds": locked,
                    "diameter_mm": d,
                    "pressure_kpa": p,
                    "pull_out_force_n": f,
                    "max_pull_n": 40.0,
                }
            )
    return {"rows": rows, "max_pull_n": 40.0}


TREND = {
    "series": [
        {"shear_pa": 3e3, "pressure_kpa": 100.0, "largest_over_smallest": 1.10},
        {"shear_pa": 3e3, "pressure_kpa": 130.0, "largest_over_smallest": 1.08},
    ]
}


def _summary(name, kind, full, locked):
    return {
        "object": name,
        "kind": kind,
        "full_mm": full,
        "full_pressure_kpa": 50.0,
        "best_locked_mm": locked,
        "best_locked_folds": 5,
        "best_locked_pressure_kpa": 100.0,
        "locked_over_full": locked / full,
    }


CONF = {
    "tolerance_mm": 0.25,
    "summary": [
        _summary("half_disc", "constant curvature", 70.0, 2.0),
        _summary("block_40mm", IRREGULAR, 2.0, 10.0),
        _summary("egg_contour", IRREGULAR, 10.0, 11.0),
        _summary("flat_flank", IRREGULAR, 10.0, 9.0),
    ],
}
GRASP = {
    "opening_mm": 62.0,
    "summary": [{"object": "plate_22g", "held": True, "held_by": ["full 60 kPa"]}],
}


def _verdicts(pull, trend=TREND, conf=CONF, grasp=GRASP):
    table = findings_table(pull, trend, conf, grasp, TIP)
    return {r["finding"]: r["verdict"] for r in table}


def test_findings_agree_when_the_sim_shows_the_papers_claims():
    pull = _pull_rows(tip_small=[8.0, None], full_small=[4.0, 25.0], tip_large=[0.0, 0.0])
    assert set(_verdicts(pull).values()) == {"agrees"}


def test_findings_disagree_when_it_does_not():
    pull = _pull_rows(tip_small=[3.0, None], full_small=[30.0, 25.0], tip_large=[0.0, 12.0])
    flat = {"series": [{**s, "largest_over_smallest": 1.02} for s in TREND["series"]]}
    conf = copy.deepcopy(CONF)
    conf["summary"][0]["locked_over_full"] = 1.2  # a lock count beats full on the disc
    conf["summary"][2]["locked_over_full"] = 0.9  # only the block is left
    grasp = {"opening_mm": 62.0, "summary": [{"object": "knife_78g", "held": False}]}
    verdicts = _verdicts(pull, flat, conf, grasp)
    assert verdicts == {
        "pressure": "disagrees",  # full on 20 mm falls from 30 to 25 N
        "diameter": "disagrees",
        "small": "disagrees",
        "large": "disagrees",
        "constant": "disagrees",
        "irregular": "disagrees",
        "grasps": "disagrees",
    }


def test_the_table_figure_is_written(tmp_path):
    pull = _pull_rows(tip_small=[8.0, None], full_small=[4.0, 25.0], tip_large=[0.0, 0.0])
    result = {"findings": findings_table(pull, TREND, CONF, GRASP, TIP)}
    plot_paper(result, tmp_path / "t.png")
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_auto_rule():
    assert within_rule(auto_n=19.0, full_n=10.0, tip_n=20.0)  # 5 % below the better
    assert not within_rule(auto_n=18.9, full_n=10.0, tip_n=20.0)
    assert within_rule(auto_n=0.0, full_n=0.0, tip_n=0.0)


def test_the_cli_knows_paper_and_auto():
    assert {"paper", "auto", "trend", "pullout", "conformity", "grasp"} <= set(experiment_table())
    assert PullCase(MODEL, TABLE_TOP, 0.03, 40e3, 0).locked == 0


def _fake_pulls(monkeypatch, case, force_n):
    """Fake the sim's pull-out of ``case``: ``force_n(locked, offset_mm)``. Returns the
    pulls made, as (locked, pressure_pa, offset_mm)."""
    pulled: list[tuple[int, float, float]] = []

    def fake_pull(model, spec, pressure, lock, setup, **kw):
        locked = lock.locked_folds
        offset_mm = round((setup.depth_m - case.depth_m) * 1e3, 6)
        pulled.append((locked, pressure, offset_mm))
        return {
            "pull_out_force_n": force_n(locked, offset_mm),
            "max_pull_n": kw["max_pull_n"],
            "fidelity": "dynamic",
            "fidelity_reason": "faked",
        }

    monkeypatch.setattr(auto, "pull_out_object", fake_pull)
    return pulled


def test_an_auto_row_ranks_the_choice_among_every_lock_count(monkeypatch, tmp_path):
    """The auto validation pulls with the model's choice and every other lock count at
    the nominal placement, with full, tip and the choice on either side of it (the sim
    is faked: a force per lock count), says where the sim's best lies, and charts it."""
    forces = [25.0, 26.0, 27.0, 28.0, 30.0, 33.0, 38.0, 44.0, 0.0, 0.0]  # 40 mm-like
    case = auto.auto_cases(MODEL, diameters_m=(0.04,), objects=())[0]
    pulled = _fake_pulls(monkeypatch, case, lambda locked, offset_mm: forces[locked])
    row = auto.run_auto_case(case)
    at_nominal = sorted(k for k, _, o in pulled if o == 0.0)
    assert at_nominal == list(range(MODEL.geometry.n_folds))
    assert sorted((o, k) for k, _, o in pulled if o != 0.0) == [(-1, 0), (-1, 7), (1, 0), (1, 7)]
    assert all(p == case.pressure_pa for _, p, _ in pulled)  # the cap, for every lock
    assert row["sim_by_lock_n"] == forces and row["sim_best_locked_folds"] == 7
    assert row["chosen_locked_folds"] == 7 and row["within_rule"]
    assert row["band"]["offsets_mm"] == [-1.0, 0.0, 1.0] and row["band"]["tip_n"] == [44.0] * 3
    assert len(row["model_hold_by_lock_n"]) == MODEL.geometry.n_folds
    result = {"rows": [row], "max_pull_n": 80.0, "pressure_cap_kpa": 130.0}
    auto.plot_auto(result, tmp_path / "a.png")
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Without every_lock only full, tip and the choice are pulled.
    pulled.clear()
    auto.run_auto_case(replace(case, every_lock=False, offsets_m=(0.0,)))
    assert sorted(k for k, _, _ in pulled) == [0, 7]
    with pytest.raises(ValueError, match=r"nominal placement 0\.0"):
        auto.run_auto_case(replace(case, offsets_m=(-1e-3, 1e-3)))


#: block_207g's cells as the sim measured them (docs/sim-experiments.md), N by (offset mm,
#: lock count):
#: tip interlocks at the nominal placement only, full a millimetre higher.
BLOCK_CELLS = {
    -1.0: {0: 72.2, 7: 55.2, 8: 71.8},
    0.0: {0: 35.7, 7: 77.6, 8: 72.2},
    1.0: {0: 35.8, 7: 49.0, 8: 64.2},
}


def test_the_auto_rule_is_judged_on_the_band_means(monkeypatch):
    """A block whose nominal cell fails the rule (auto 0.93 of tip) passes on the band's
    means (auto 69.4 against tip's 60.6 N), and the failing cell is still reported; an
    auto that holds less on average fails whatever its best cell."""
    cells = {
        o: dict.fromkeys(range(MODEL.geometry.n_folds), 0.0) | c for o, c in BLOCK_CELLS.items()
    }
    case = auto.auto_cases(MODEL, diameters_m=(), objects=("block_207g",))[0]
    _fake_pulls(monkeypatch, case, lambda locked, offset_mm: cells[offset_mm][locked])
    result = auto.auto_validation(MODEL, cases=[case])
    (row,) = result["rows"]
    assert row["chosen_locked_folds"] == 8  # the model's choice, as in sim_auto.json
    assert not row["within_rule_nominal"] and row["auto_over_best_nominal"] == pytest.approx(
        72.2 / 77.6
    )
    assert row["within_rule"] and row["auto_over_best"] == pytest.approx((208.2 / 3) / (181.8 / 3))
    assert result["rule_holds"] and result["nominal_failures"] == ["block_207g"]
    assert result["cells_below_tolerance"] == [
        {"object": "block_207g", "offset_mm": 0.0, "auto_over_best": pytest.approx(72.2 / 77.6)}
    ]
    assert result["cells"] == 3 and result["placement_offsets_mm"] == [-1.0, 0.0, 1.0]
    cells[1.0][8] = 20.0  # auto's mean drops to 54.7 N, below 0.95 x tip's 60.6 N
    assert not auto.auto_validation(MODEL, cases=[case])["rule_holds"]
