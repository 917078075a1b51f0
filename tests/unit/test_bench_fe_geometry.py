"""benchmarks/fe_geometry.py: the criterion's verdict on one FE curve (no solve)."""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import FEResult
from vel_gripper_model import FingerGeometry

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
# benchmarks/ is a directory of scripts that import each other by name
sys.path.insert(0, str(BENCHMARKS))
import fe_geometry  # noqa: E402

PRESSURES_PA = np.array([50e3, 100e3, 130e3])


def _result(fold_deg_at_100: list[float], contact_pa: float | None = None) -> FEResult:
    """A 4-fold curve, fold angles linear in pressure; NaN past ``contact_pa``."""
    g = replace(FingerGeometry(), n_folds=4)
    folds = np.radians(np.outer(PRESSURES_PA / 100e3, fold_deg_at_100))
    ok = np.ones(len(PRESSURES_PA), bool) if contact_pa is None else contact_pa > PRESSURES_PA
    folds[~ok] = np.nan
    n = len(PRESSURES_PA)
    return FEResult(
        geometry=g,
        mesh=MeshOptions(),
        locked_folds=0,
        pressures_pa=PRESSURES_PA,
        tip_angle_rad=folds.sum(axis=1),
        fold_angles_rad=folds,
        min_gap_m=np.full((n, 4), 1e-3),
        converged=ok,
        newton_iterations=np.full(n, 5),
        dofs=100,
        wall_s=1.0,
        last_converged_pressure_pa=float(PRESSURES_PA[ok][-1]),
        status="complete" if contact_pa is None else "contact",
        message="",
        contact_pressure_pa=contact_pa,
        contact_fold=None if contact_pa is None else 3,
    )


def test_assess_extends_the_folds_and_finds_the_pressure_needed() -> None:
    # at 100 kPa: interior 10 deg, end 50: 40 mm arc turns 50 + 10 + 5 = 65 deg (needs 71.6)
    out = fe_geometry.assess(_result([12.0, 11.0, 10.0, 50.0]), FingerGeometry())
    forty, eighty = out["objects"]
    assert forty["bend_deg"][1] == pytest.approx(65.0)
    assert eighty["bend_deg"][1] == pytest.approx(50.0 + 3.5 * 10.0)
    # linear in pressure from (0, 0): 71.62 / 65 * 100 kPa
    assert forty["pressure_needed_kpa"] == pytest.approx(100 * 71.62 / 65.0, rel=1e-3)
    assert out["pressure_needed_kpa"] == forty["pressure_needed_kpa"]
    assert out["meets"]


def test_a_contact_before_the_pressure_needed_fails() -> None:
    out = fe_geometry.assess(_result([12.0, 11.0, 10.0, 50.0], contact_pa=105e3), FingerGeometry())
    assert out["contact_kpa"] == pytest.approx(105.0)
    assert out["pressure_needed_kpa"] is None  # the curve ends at 100 kPa, short of 71.6 deg
    assert not out["meets"]


def test_never_reaching_the_need_fails() -> None:
    out = fe_geometry.assess(_result([2.0, 2.0, 2.0, 10.0]), FingerGeometry())
    assert out["pressure_needed_kpa"] is None
    assert not out["meets"]
    assert math.isclose(out["objects"][0]["required_deg"], 71.62, abs_tol=0.01)


def test_every_candidate_builds_with_alpha_unscaled_and_lengths_in_mm() -> None:
    for name in fe_geometry.CANDIDATES:
        g = fe_geometry.geometry_of(name)  # FingerGeometry validates it
        assert 0.09 <= g.length <= 0.105, name  # printable limits: about 100 mm long
    g = fe_geometry.geometry_of("10 folds, a 4, gap 6, h_1 5.25, t_b 1.0, t_w 0.9")
    assert g.alpha == pytest.approx(2.68)
    assert g.a == pytest.approx(4e-3)
    assert g.t_w == pytest.approx(0.9e-3)
    assert g.t_c == FingerGeometry().t_c


def test_a_fold_wrapped_past_a_180_deg_tip_counts_its_own_angle() -> None:
    # block rotations wrap at 180 deg: an end fold of 50 deg beyond a 150 deg finger reads -310
    r = _result([12.0, 11.0, 10.0, 50.0])
    folds = r.fold_angles_rad.copy()
    folds[-1, -1] -= 2 * math.pi
    wrapped = fe_geometry.assess(replace(r, fold_angles_rad=folds), FingerGeometry())
    plain = fe_geometry.assess(r, FingerGeometry())
    for got, want in zip(wrapped["objects"], plain["objects"], strict=True):
        assert got["bend_deg"] == pytest.approx(want["bend_deg"])
    assert wrapped["pressure_needed_kpa"] == pytest.approx(plain["pressure_needed_kpa"])
    assert wrapped["meets"]


def test_lock_row_reads_the_locked_folds_against_the_bound() -> None:
    # 4 folds, 2 locked: the locked ones turn 0.1 / -0.3 deg at 100 kPa, the free 20 / 40
    r = replace(_result([0.1, -0.3, 20.0, 40.0], contact_pa=120e3), locked_folds=2)
    row = fe_geometry.lock_row("x", 2, r)
    assert row["locked_fold_max_deg"] == pytest.approx(0.3)  # largest |angle| over converged
    assert row["locked_below_bound"]
    assert row["free_fold_deg_at_last_converged"] == pytest.approx([20.0, 40.0])
    assert row["smallest_gap_mm"] == pytest.approx(1.0)
    assert row["newton_iterations_total"] == 15
    loose = fe_geometry.lock_row("x", 2, replace(r, fold_angles_rad=r.fold_angles_rad * 2))
    assert not loose["locked_below_bound"]  # 0.6 deg at 100 kPa is past the 0.5 bound
    assert fe_geometry.lock_row("x", 2, None)["not_run"]
