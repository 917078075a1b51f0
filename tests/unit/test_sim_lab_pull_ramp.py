"""The fallback's cheap pull ramp (lab/pull_ramp.py, issue 29 item 3): on one small scene
it reads the 5 N/s ramp's pull-out within the pull-out's bound, with the same touch test;
``--fidelity dynamic`` never uses it, and a fallback row under ``auto`` does and says so."""

from __future__ import annotations

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab import pull_out as po
from vel_gripper_sim.lab.pull_dynamic import PULL_MAX_N, dynamic_pull_out
from vel_gripper_sim.lab.pull_ramp import (
    BACK_OFF_N,
    CHEAP_RAMP,
    COARSE_THEN_FINE,
    FINE,
    FINE_WITH_AREA_FRICTION,
    FINE_WITH_FOLDS_LOCKED,
    MIN_FINE_N,
)
from vel_gripper_sim.quasi_static import NoEquilibriumError
from vel_gripper_sim.quasi_static.choice import DYNAMIC, EXPECTED_ERROR_PULL_OUT_PCT
from vel_gripper_sim.scenes import PullSetup, pull_cylinder

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
N_FOLDS = MODEL.geometry.n_folds


def test_the_cheap_ramp_reads_the_5_n_per_s_pull_out_within_the_bound():
    """The 20 mm cylinder in full mode at 40 kPa (table-top; the committed dynamic row
    4.0 N): the cheap ramp's pull-out within 4 % of the 5 N/s ramp's, the touch test
    bit for bit (it runs before the ramp), and its refined part at least MIN_FINE_N long.
    The coarse ramp alone overshoots by about 2.5 N here (60 %), so a refine step that
    did not go back would fail this."""
    kw = {"shear_pa": 0.0, "max_pull_n": PULL_MAX_N}
    lock, setup = Lock.full(N_FOLDS), PullSetup(law=LAW)
    rows = {
        ramp: dynamic_pull_out(MODEL, pull_cylinder(0.02), 40e3, lock, setup, ramp=ramp, **kw)
        for ramp in (FINE, COARSE_THEN_FINE)
    }
    fine, cheap = rows[FINE], rows[COARSE_THEN_FINE]
    assert fine["pull_ramp"] == {"ramp": FINE}
    assert cheap["normal_force_n"] == fine["normal_force_n"] and cheap["touching"]
    ref, f = fine["pull_out_force_n"], cheap["pull_out_force_n"]
    assert abs(f - ref) <= EXPECTED_ERROR_PULL_OUT_PCT / 100.0 * ref
    info = cheap["pull_ramp"]
    assert info["ramp"] == COARSE_THEN_FINE
    assert info["fine_from_n"] <= info["coarse_escape_n"] - BACK_OFF_N
    assert f - info["fine_from_n"] >= MIN_FINE_N


@pytest.fixture
def ramps(monkeypatch):
    """The dynamic pull-out faked: the ramp each call asked for."""
    asked: list[str] = []

    def fake(model, spec, pressure_pa, lock, setup, *, ramp=FINE, **kw):
        asked.append(ramp)
        return {"pull_out_force_n": 1.0, "pull_ramp": {"ramp": ramp}}

    monkeypatch.setattr(po, "dynamic_pull_out", fake)
    return asked


def test_fidelity_dynamic_ramps_at_5_n_per_s(ramps):
    """The baseline and the fine reference: the 5 N/s ramp, whatever the fallback's."""
    po.pull_out_force(MODEL, 0.03, 100e3, "full", law=LAW, fidelity=DYNAMIC)
    assert ramps == [FINE]


def refuse(*args, **kwargs):
    raise NoEquilibriumError("no equilibrium (faked)")


def test_a_fallback_under_auto_ramps_cheaply_and_says_so(ramps, monkeypatch):
    """A full-mode row whose quasi-static answer finds no equilibrium falls back with the
    cheap ramp, and its reason ends saying so."""
    monkeypatch.setattr(po, "quasi_static_pull_out", refuse)
    row = po.pull_out_force(MODEL, 0.03, 100e3, "full", law=LAW, fidelity="auto")
    assert ramps == [COARSE_THEN_FINE] and row["fidelity"] == DYNAMIC
    assert row["fidelity_reason"].endswith(CHEAP_RAMP)


def test_a_fallback_not_touching_says_nothing_of_a_ramp(monkeypatch):
    """No touch, no pull: the row records no ramp and its reason names none."""

    def untouched(model, spec, pressure_pa, lock, setup, **kw):
        return {"pull_out_force_n": 0.0, "touching": False, "pull_ramp": {"ramp": None}}

    monkeypatch.setattr(po, "dynamic_pull_out", untouched)
    monkeypatch.setattr(po, "quasi_static_pull_out", refuse)
    row = po.pull_out_force(MODEL, 0.03, 100e3, "full", law=LAW, fidelity="auto")
    assert row["fidelity"] == DYNAMIC and "ramp" not in row["fidelity_reason"]


def test_a_fallback_with_folds_locked_keeps_the_5_n_per_s_ramp_and_says_so(ramps, monkeypatch):
    """The run's locked rows missed the bound (2 of 9 by 4.4 %): they keep the reference."""
    monkeypatch.setattr(po, "quasi_static_pull_out", refuse)
    row = po.pull_out_force(MODEL, 0.03, 100e3, Lock(N_FOLDS, 3), law=LAW, fidelity="auto")
    assert ramps == [FINE] and row["fidelity_reason"].endswith(FINE_WITH_FOLDS_LOCKED)


def test_a_fallback_with_area_friction_keeps_the_5_n_per_s_ramp_and_says_so(ramps, monkeypatch):
    """The sample's area-friction rows missed the bound (up to 5.8 % off): they keep the
    reference ramp under auto, and their reason says why."""
    monkeypatch.setattr(po, "quasi_static_pull_out", refuse)
    row = po.pull_out_force(MODEL, 0.03, 100e3, "full", law=LAW, fidelity="auto", shear_pa=3e3)
    assert ramps == [FINE] and row["fidelity_reason"].endswith(FINE_WITH_AREA_FRICTION)
