"""The hand-off (quasi_static/handoff.py, issue 29 item 3): the dynamic world started
from a converged quasi-static equilibrium is in equilibrium at its first step, a
handed-off pull-out is the dynamic one from scratch within the pull-out's bound, and the
lab records the hand-off."""

from __future__ import annotations

import numpy as np
import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab import pull_out as po
from vel_gripper_sim.lab.fidelity import FELL_BACK, HANDED_OFF, closed_grasp
from vel_gripper_sim.lab.pull_dynamic import CLOSED, PULL_MAX_N, dynamic_pull_out
from vel_gripper_sim.quasi_static.choice import DYNAMIC, EXPECTED_ERROR_PULL_OUT_PCT
from vel_gripper_sim.quasi_static.handoff import HandOff, hand_off, handed_world
from vel_gripper_sim.scenes import PullSetup, pull_cylinder, pull_out_config

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
N_FOLDS = MODEL.geometry.n_folds
#: The 30 mm cylinder in tip mode at 100 kPa (table-top) holds to 32.4 N quasi-statically;
#: handed over at half of that, released and pulled.
HELD_PULL_N = 16.0
#: The object's motion allowed in the first ms (m): 10 um, against the 80 um an
#: unbalanced 16 N would move the 0.1 kg cylinder in that time (measured: 1.5 um).
FIRST_MS_MOVE_M = 1e-5
#: A release past a limit point the lab hands off: the 60 mm cylinder in full mode at
#: 130 kPa (table-top; the dynamic row from scratch: 24.85 N); one it does not, with 3
#: folds locked: the 60 mm cylinder at 100 kPa.
SNAP = (0.06, 130e3, 0)
SNAP_LOCKED = (0.06, 100e3, 3)


def test_a_handed_state_below_the_limit_is_in_equilibrium_at_the_first_step():
    """Released and pulled at half its limit, the grasp handed to the dynamic world: the
    cylinder moves under FIRST_MS_MOVE_M in its first ms; handed with a pull past its
    limit (3 x, 48 N) it slips at once."""
    lock = Lock.tip(N_FOLDS)
    config = pull_out_config(MODEL, pull_cylinder(0.03), PullSetup(law=LAW))
    grasp = closed_grasp(MODEL, config, lock, 100e3, LAW)
    grasp.release_object()
    grasp.set_object_force(0.0, -HELD_PULL_N)
    state = hand_off(grasp, lock, "pulled")
    assert state.released and state.pull_n == (0.0, -HELD_PULL_N)
    moved = []
    for handed in (state, HandOff(**{**state.__dict__, "pull_n": (0.0, -3.0 * HELD_PULL_N)})):
        world = handed_world(MODEL, config, handed, LAW)
        before = np.array(world.state(with_contacts=False).object_pose)
        world.step(1e-3)
        after = np.array(world.state(with_contacts=False).object_pose)
        moved.append(float(np.hypot(*(after - before)[:2])))
    assert moved[0] < FIRST_MS_MOVE_M < moved[1]


def test_the_handed_world_refuses_another_resolution():
    """The joint angles are per segment: a world of other segments per fold refuses them."""
    lock = Lock.full(N_FOLDS)
    config = pull_out_config(MODEL, pull_cylinder(0.05), PullSetup(law=LAW))
    state = hand_off(closed_grasp(MODEL, config, lock, 40e3, LAW), lock, CLOSED)
    other = HandOff(**{**state.__dict__, "segments_per_fold": state.segments_per_fold + 1})
    with pytest.raises(ValueError, match="segments per fold"):
        handed_world(MODEL, config, other, LAW)


def _snap_scene() -> tuple[Lock, PullSetup, HandOff]:
    d, p, locked = SNAP
    lock = Lock(N_FOLDS, locked)
    setup = PullSetup(law=LAW)
    config = pull_out_config(MODEL, pull_cylinder(d), setup)
    return lock, setup, hand_off(closed_grasp(MODEL, config, lock, p, LAW), lock, CLOSED)


def test_a_handed_off_pull_out_is_the_dynamic_one_from_scratch_within_the_bound():
    """SNAP from the closed quasi-static grasp and from scratch: the same pull-out within
    the pull-out's expected error, both touching, the handed row saying so."""
    lock, setup, state = _snap_scene()
    d, p, _ = SNAP
    kw = {"shear_pa": 0.0, "max_pull_n": PULL_MAX_N}
    handed = dynamic_pull_out(MODEL, pull_cylinder(d), p, lock, setup, start=state, **kw)
    scratch = dynamic_pull_out(MODEL, pull_cylinder(d), p, lock, setup, **kw)
    assert handed["touching"] and scratch["touching"]
    f, ref = handed["pull_out_force_n"], scratch["pull_out_force_n"]
    assert abs(f - ref) <= EXPECTED_ERROR_PULL_OUT_PCT / 100.0 * ref
    assert handed["handed_off"]["stage"] == CLOSED and scratch["handed_off"] is None


def test_the_lab_hands_a_snapping_release_off_and_records_it(monkeypatch):
    """Under auto, SNAP's release has no equilibrium: the row is the dynamic world's
    (faked here) started from the closed grasp at the row's pressure, and its reason says
    it was handed off."""
    starts: list[HandOff | None] = []

    def fake(model, spec, pressure_pa, lock, setup, *, start=None, **kw):
        starts.append(start)
        return {"pull_out_force_n": 1.0, "handed_off": start and start.describe()}

    monkeypatch.setattr(po, "dynamic_pull_out", fake)
    d, p, locked = SNAP
    row = po.pull_out_force(MODEL, d, p, Lock(N_FOLDS, locked), law=LAW, fidelity="auto")
    (start,) = starts
    assert start is not None and start.stage == CLOSED and not start.released
    assert start.pressure_pa == p and start.lock.locked_folds == locked
    assert row["fidelity"] == DYNAMIC and row["handed_off"]["pressure_kpa"] == p / 1e3
    assert row["fidelity_reason"].startswith(f"{FELL_BACK}: NoEquilibriumError")
    assert row["fidelity_reason"].endswith(HANDED_OFF)


def test_a_snapping_release_with_folds_locked_is_rerun_from_scratch(monkeypatch):
    """SNAP_LOCKED: no hand-off (the rule: with folds locked the closings differ), and
    the reason says so."""
    starts: list[HandOff | None] = []

    def fake(model, spec, pressure_pa, lock, setup, *, start=None, **kw):
        starts.append(start)
        return {"pull_out_force_n": 1.0}

    monkeypatch.setattr(po, "dynamic_pull_out", fake)
    d, p, locked = SNAP_LOCKED
    row = po.pull_out_force(MODEL, d, p, Lock(N_FOLDS, locked), law=LAW, fidelity="auto")
    assert starts == [None] and row["fidelity"] == DYNAMIC
    assert row["fidelity_reason"].startswith(f"{FELL_BACK}: NoEquilibriumError")
    assert row["fidelity_reason"].endswith("(no hand-off)")
