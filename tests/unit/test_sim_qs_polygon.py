"""The polygon contact of the quasi-static fidelity (:mod:`.pairs`, the compiled
:mod:`.kernel_polygon` and its numpy oracle
:mod:`.polygon` / :mod:`.polygon_terms`): the object's parts are pymunk's; the gap
agrees with pymunk's collision depth; the kernel equals the oracle to 1e-12 of each
quantity's scale on random states (box and two-part polygon objects, the fingers
against each other, sticking and sliding, inherited stick forces); and the tangent is
the residual's derivative, column by column against a central difference."""

from __future__ import annotations

from typing import Any

import numpy as np
import pymunk
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.quasi_static import (
    QuasiStaticGrasp,
    kernel_polygon,
    pairs,
    polygon,
    polygon_terms,
    solver,
)
from vel_gripper_sim.quasi_static.geometry import finger_geometry
from vel_gripper_sim.quasi_static.kernel_polygon import slot_geometry
from vel_gripper_sim.quasi_static.polygon_commit import commit_slots, to_body
from vel_gripper_sim.quasi_static.solver import Memory, Problem
from vel_gripper_sim.scenes import GRASP_PLANS, plan_scene
from vel_gripper_sim.world import PALM_RADIUS_M
from vel_gripper_sim.world_types import SceneConfig

RTOL = 1e-12
STATES = 40
OPENING_M = 0.06
K = 2
#: An L-shaped object: two convex parts (outlines.convex_parts).
L_SHAPE = ObjectSpec(
    "polygon",
    0.2,
    0.8,
    vertices_m=(
        (-0.02, -0.03),
        (0.02, -0.03),
        (0.02, -0.01),
        (0.0, -0.01),
        (0.0, 0.03),
        (-0.02, 0.03),
    ),
)


def problem(model: FingerModel, law: FoldLaw, spec: ObjectSpec, released: bool) -> Problem:
    dims = finger_dims(model)
    fingers = (
        finger_geometry(dims, K, 1, OPENING_M),
        finger_geometry(dims, K, -1, OPENING_M),
    )
    half = OPENING_M / 2.0
    depth = dims.base_length_m + spec.extent_m[1] / 2.0 + 0.005
    return Problem(
        law=law,
        fingers=fingers,
        k=K,
        locked=0,
        radius=0.0,
        mu=spec.friction,
        mass=spec.mass_kg,
        gravity=9.81,
        pressure_pa=60e3,
        released=released,
        support=np.array([0.0, -depth, 0.0]),
        palm=(np.array([-half, 0.0]), np.array([half, 0.0]), PALM_RADIUS_M),
    )


def inputs(prob: Problem, spec: ObjectSpec) -> tuple[Any, ...]:
    """scal, hand, law, shapes, slots, stiff for ``prob`` (the circle's scal and hand)."""
    parts, counts = pairs.object_parts(spec)
    slots = pairs.slot_table(prob.fingers[0].n, counts, parts.shape[1], fingers=True)
    m = 2 * prob.fingers[0].n + 3
    mem = Memory(np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)))
    scal, hand, law, _, _, stiff, _ = solver.kernel_inputs(prob, mem)
    shapes = pairs.kernel_shapes(prob.hand, parts, counts, prob.palm, spec.friction)  # type: ignore[arg-type]
    return scal, hand, law, shapes, slots, stiff


def random_state(
    prob: Problem, rng: np.random.Generator, i: int, slots: np.ndarray
) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """Joints curled onto the object (or past it), the object near its support, some
    memory."""
    nf = prob.n_free
    q = np.zeros(prob.n_dof)
    # Every fourth state curled far enough for the fingertips to cross each other.
    q[: 2 * nf] = rng.normal(0.12 if i % 4 == 3 else 0.02, 0.03, 2 * nf)
    if prob.released:
        q[2 * nf :] = prob.support + rng.normal(0.0, [0.004, 0.004, 0.05])
    m = len(slots)
    mem = pairs.empty_pair_memory(m)
    if i % 2:
        donor = np.where(rng.random(m) < 0.3, rng.integers(0, m, m), -1)
        mem = (
            rng.normal(0.0, 3.0, (m, 2)),
            rng.normal(0.0, 0.01, (m, 2)),
            rng.normal(0.0, 0.01, (m, 2)),
            donor.astype(np.int64),
        )
    return q, mem


def assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(float(np.max(np.abs(want), initial=0.0)), 1e-300)
    err = float(np.max(np.abs(got - want), initial=0.0))
    assert err <= RTOL * scale, f"{what}: {err:.3g} against scale {scale:.3g}"


def held(model: FingerModel, law: FoldLaw, obj: str) -> tuple[QuasiStaticGrasp, Any]:
    """The grasp plan of ``obj`` closed on and let go quasi-statically, and its state."""
    plan = next(p for p in GRASP_PLANS if p.obj == obj)
    spec, opening = plan_scene(model, plan)
    g = QuasiStaticGrasp(model, SceneConfig(opening_m=opening, obj=spec), law)
    g.set_mode(plan.mode)
    g.close_on(plan.pressure_pa)
    g.release_object()
    return g, g.state()


def test_object_parts_are_pymunks() -> None:
    parts, counts = pairs.object_parts(PRESETS["block_202g"])
    assert counts.tolist() == [4]
    assert np.allclose(np.abs(parts[0]), [0.025, 0.03])
    parts, counts = pairs.object_parts(L_SHAPE)
    assert len(counts) == 2 and counts.sum() >= 8
    areas = [
        abs(float(np.sum(p[:c, 0] * np.roll(p[:c, 1], -1) - np.roll(p[:c, 0], -1) * p[:c, 1]))) / 2
        for p, c in zip(parts, counts, strict=True)
    ]
    assert sum(areas) == pytest.approx(0.04 * 0.02 + 0.02 * 0.04, rel=1e-9)


def test_gap_is_pymunks_penetration_depth() -> None:
    """A finger box's corner pressed into the block: the deepest slot's gap is the
    depth pymunk's collision reports (its contact distance)."""
    block = PRESETS["block_202g"]
    parts, counts = pairs.object_parts(block)
    box_local = np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.004], [0.0, 0.004]])
    for angle, depth in ((0.3, 2e-4), (-0.7, 5e-4), (1.1, 1e-3)):
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.angle = angle
        c, s = np.cos(angle), np.sin(angle)
        corner = np.array([c * box_local[0, 0] - s * box_local[0, 1], 0.0])
        # Place the box so its first corner sits ``depth`` inside the block's right face.
        body.position = (0.025 - depth - corner[0], 0.01)
        box = pymunk.Poly(body, box_local.tolist())
        obj = pymunk.Poly(pymunk.Body(body_type=pymunk.Body.KINEMATIC), parts[0].tolist())
        box.cache_bb(), obj.cache_bb()  # the shapes' world vertices, outside a space
        info = box.shapes_collide(obj)
        pymunk_depth = -min(p.distance for p in info.points)
        world = np.array([body.local_to_world(tuple(v)) for v in box_local])
        boxes = np.concatenate((world[None], np.zeros((1, 4, 2))))
        slots = np.array([[0, 3, 1, 0, k, 3, 0, 0] for k in range(4)], dtype=np.int64)
        gap, _, _ = slot_geometry(boxes, parts, counts, np.zeros(5), slots, 0)
        assert -gap.min() == pytest.approx(pymunk_depth, abs=1e-9)


@pytest.mark.parametrize(
    ("name", "released"), [("block_202g", True), ("plate_22g", False), ("L", True)]
)
def test_kernel_equals_the_numpy_oracle(
    model: FingerModel, law: FoldLaw, name: str, released: bool
) -> None:
    spec = L_SHAPE if name == "L" else PRESETS[name]
    prob = problem(model, law, spec, released)
    scal, hand, law_in, shapes, slots, stiff = inputs(prob, spec)
    rng = np.random.default_rng(29)
    seen = {"sliding": 0, "sticking": 0, "fingers": 0, "object_edge": 0, "palm": 0}
    for i in range(STATES):
        q, mem = random_state(prob, rng, i, slots)
        scal[14:16] = rng.normal(0.0, 5.0, 2)
        got = kernel_polygon.evaluate(q, scal, hand, law_in, shapes, slots, mem, stiff)
        res, tan, geo, fr = polygon_terms.assemble(
            q, scal, hand, (law.wall_moment, law.stiffness), shapes, slots, mem, stiff, prob.hand
        )
        for j, what in enumerate(("gap", "normal", "point")):
            assert_close(got[3 + j], geo[j], what)
        assert np.array_equal(got[7], fr[0]) and np.array_equal(got[10], fr[3])
        for j, what in ((8, "normal force"), (9, "friction"), (11, "mu"), (12, "sign")):
            assert_close(got[j], fr[j - 7], what)
        assert_close(got[0], res, "residual")
        assert_close(got[1], tan, "tangent")
        touch = fr[0]
        seen["sliding"] += int(np.sum(fr[3]))
        seen["sticking"] += int(np.sum(touch & ~fr[3]))
        seen["fingers"] += int(np.sum(touch & (slots[:, 7] == pairs.KIND_FINGERS)))
        seen["object_edge"] += int(np.sum(touch & (slots[:, 5] == 2 * prob.fingers[0].n + 3)))
        seen["palm"] += int(np.sum(touch & (slots[:, 7] == pairs.KIND_NONE)))
    assert all(v > 0 for k, v in seen.items() if released or k != "palm"), seen


#: Central-difference step on q (rad, m) and the worst column's relative error allowed:
#: measured 6e-7-2.9e-4 on these states (the stick force's own turn is left out of the
#: tangent, as for the circle); without the geometric stiffness a column is off 7.7 %.
STEP = 1e-9
COLUMN_RTOL = 5e-4


def committed_memory(
    got: tuple[np.ndarray, ...], slots: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, ...]:
    """A memory committed at the state ``got`` was evaluated at: the material points
    at each touching slot's vertex, and a stick force inside the cone (sticking) or
    beyond it (sliding), away from its edge."""
    poses, q_pose, normal, point = got[2], got[-1], got[4], got[5]
    m = len(slots)
    force, a_local, b_local, donor = pairs.empty_pair_memory(m)
    for a in np.flatnonzero(got[7]):
        for col, code in ((a_local, slots[a, 0]), (b_local, slots[a, 1])):
            col[a] = to_body(int(code), poses, q_pose, *point[a])
        ratio = rng.choice([rng.uniform(0.2, 0.7), rng.uniform(1.4, 2.5)])
        t = np.array([-normal[a, 1], normal[a, 0]])
        force[a] = rng.choice([-1.0, 1.0]) * ratio * got[11][a] * got[8][a] * t
    return force, a_local, b_local, donor


@pytest.mark.parametrize(("name", "seed"), [("block_202g", 1), ("L", 2), ("knife_78g", 3)])
def test_tangent_is_the_residuals_derivative(
    model: FingerModel, law: FoldLaw, name: str, seed: int
) -> None:
    spec = L_SHAPE if name == "L" else PRESETS[name]
    prob = problem(model, law, spec, released=True)
    scal, hand, law_in, shapes, slots, stiff = inputs(prob, spec)
    rng = np.random.default_rng(seed)
    tested, kinds = 0, {"sliding": 0, "sticking": 0, "fingers": 0}
    for i in range(12):
        q0, _ = random_state(prob, rng, i, slots)
        empty = pairs.empty_pair_memory(len(slots))
        got = kernel_polygon.evaluate(q0, scal, hand, law_in, shapes, slots, empty, stiff)
        got = (*got, q0[2 * prob.n_free :])
        mem = committed_memory(got, slots, rng)
        q = q0 + rng.normal(0.0, 1e-8, len(q0))

        def run(x: np.ndarray, mem: tuple[np.ndarray, ...] = mem) -> tuple[np.ndarray, ...]:
            return kernel_polygon.evaluate(x, scal, hand, law_in, shapes, slots, mem, stiff)

        base = run(q)
        tan = base[1] - solver.REGULARISATION * np.eye(len(q))
        num = np.zeros_like(tan)
        switched = False
        for j in range(len(q)):
            dq = np.zeros_like(q)
            dq[j] = STEP
            hi, lo = run(q + dq), run(q - dq)
            for out in (hi, lo):
                switched |= not (
                    np.array_equal(out[7], base[7]) and np.array_equal(out[10], base[10])
                )
            num[:, j] = -(hi[0] - lo[0]) / (2.0 * STEP)
        if switched or not base[7].any():
            continue
        norms = np.maximum(np.linalg.norm(num, axis=0), 1e-6 * np.linalg.norm(num))
        worst = float(np.max(np.linalg.norm(tan - num, axis=0) / norms))
        assert worst <= COLUMN_RTOL, f"state {i}: worst column {worst:.3g}"
        tested += 1
        kinds["sliding"] += int(np.sum(base[10]))
        kinds["sticking"] += int(np.sum(base[7] & ~base[10]))
        kinds["fingers"] += int(np.sum(base[7] & (slots[:, 7] == pairs.KIND_FINGERS)))
    assert tested >= 6 and all(v > 0 for v in kinds.values()), (tested, kinds)


#: The dynamic reference converged in its loading path, for each hold: its mean finger
#: force (N) and the object's final height (m) (benchmarks/results/quasi_static.json,
#: path_converged_reference, the 2026-12-25 15:40 UTC run): pymunk at the fine
#: reference's dt/4, 40 iterations, closed 0.5 kPa every 20 ms (level 2, the first to
#: move < 0.2 % and < 0.05 mm from the level before; that criterion was fixed before the
#: run, docs/quasi-static.md "The reference converged in its loading path"). The
#: quasi-static answer meets both goals against it on these three holds, so by that
#: protocol the tests take it (before: references chosen after seeing the results).
CONVERGED_HOLD = {
    "block_202g": (4.1115, -0.036661),
    "plate_22g": (3.2943, -0.066992),
    "knife_78g": (0.79406, -0.109851),
}
#: The issue's goals, fixed before the first comparison: 1 % a finger, 0.5 mm. The 1.5 %
#: these tests allowed before was chosen after seeing +0.73 / +1.30 / +1.24 % against
#: the dt/4 reference closed in 10 kPa steps.
GOAL_FORCE_REL = 0.01
GOAL_POSITION_M = 5e-4


@pytest.mark.parametrize("obj", sorted(CONVERGED_HOLD))
def test_box_holds_agree_with_the_converged_reference(
    model: FingerModel, law: FoldLaw, obj: str
) -> None:
    """The grasp plan closed on, let go and held quasi-statically: both fingers press
    alike, within the goal's 1 % of the dynamic reference converged in its loading path
    (CONVERGED_HOLD; measured: block_202g +0.98 %, plate +0.22 %, knife +0.72 %), the
    object where that reference left it (within the goal's 0.5 mm; measured 0.078, 0.002
    and 0.019 mm)."""
    _, st = held(model, law, obj)
    left, right = st.normal_force_n
    assert left == pytest.approx(right, rel=1e-6)
    force_n, height_m = CONVERGED_HOLD[obj]
    assert left == pytest.approx(force_n, rel=GOAL_FORCE_REL)
    assert abs(st.object_pose[1] - height_m) < GOAL_POSITION_M and abs(st.object_pose[0]) < 1e-9
    assert {c["body"] for c in st.contacts} == {"left", "right"}


def test_commit_stores_each_slots_material_points_and_stick_force(
    model: FingerModel, law: FoldLaw
) -> None:
    """The compiled commit (each body's frame once, :mod:`.polygon_commit`): every slot's
    stored points map back to its vertex through the oracle's frames, a sticking
    slot keeps its friction, a sliding one CONE_INSET inside the cone, an idle one none."""
    spec = PRESETS["block_202g"]
    prob = problem(model, law, spec, released=True)
    scal, hand, law_in, shapes, slots, stiff = inputs(prob, spec)
    rng = np.random.default_rng(7)
    touched = 0
    for i in range(8):
        q, mem = random_state(prob, rng, i, slots)
        ev = kernel_polygon.evaluate(q, scal, hand, law_in, shapes, slots, mem, stiff)
        poses, pose = ev[2], q[2 * prob.n_free :]
        store = pairs.empty_pair_memory(len(slots))
        neighbours = np.full((len(slots), 2), -1, dtype=np.int64)  # no hand-over here
        commit_slots(poses, pose, (ev[4], ev[5], ev[7], ev[8], ev[9], ev[10]), slots,
                     neighbours, solver.CONE_INSET, store)  # fmt: skip
        for col, local in ((0, store[1]), (1, store[2])):
            back = polygon.to_world(slots[:, col], poses, pose, local)
            assert np.max(np.abs(back - ev[5])) <= 1e-15
        tangent = np.column_stack((-ev[4][:, 1], ev[4][:, 0]))
        want = np.where(ev[10], 1.0 - solver.CONE_INSET, 1.0) * np.where(ev[7], ev[9], 0.0)
        assert_close(store[0], want[:, None] * tangent, "stick force")
        touched += int(np.sum(ev[7]))
    assert touched > 0


def test_the_knife_pinch_closes_and_holds(model: FingerModel, law: FoldLaw) -> None:
    """The knife's fingertip corners first touch its flat faces at ~73 kPa: without the
    new-contact step cut the closing found no equilibrium there. (Its goals against the
    converged reference: test_box_holds_agree_with_the_converged_reference; 0.62 mm from
    the scenes' 10 kPa closing: a friction-held grasp's closing path.)"""
    g, st = held(model, law, "knife_78g")
    assert {c["body"] for c in st.contacts} == {"left", "right"}
    # The second-order correction on the support: 185 evaluations (626 without it, the
    # fingertips' light sliding contacts opening and closing from one step to the next).
    assert g.evaluations <= 250
