"""The sim node's parameter table: one row per parameter, with its default, range, doc
and read-only flag (declared in this order by :class:`~vel_gripper_sim.node.SimNode`).
The README's table is :func:`markdown` (``python -m vel_gripper_sim.params``)."""

from __future__ import annotations

from vel_gripper_common import names
from vel_gripper_common.lock import fold_range
from vel_gripper_common.modes import DEFAULT_N_FOLDS, DEFAULT_TIP_FREE_FOLDS
from vel_gripper_common.parameters import ParamSpec, markdown_of
from vel_gripper_sim.session import MAX_REAL_TIME_FACTOR, PRESSURE_TIMEOUT_S
from vel_gripper_sim.world_types import (
    LOCK_LAWS,
    MAX_GRAVITY_M_S2,
    MAX_INERTIA_SCALE,
    MAX_OPENING_M,
    SceneConfig,
)

#: Narrowest opening the node accepts (m): a finger gap below this holds nothing.
MIN_OPENING_M = 0.005
MIN_REAL_TIME_FACTOR = 0.01
PUBLISH_RATE_RANGE_HZ = (10.0, 1000.0)
MARKER_RATE_RANGE_HZ = (0.1, 100.0)


def sim_parameters(n_folds: int) -> list[ParamSpec]:
    """The node's parameter table for a finger of ``n_folds`` folds (declared in this order)."""
    return [*_scene_parameters(n_folds), *_node_parameters()]


def markdown() -> str:
    """The README's parameter table, for the default finger."""
    return markdown_of(sim_parameters(DEFAULT_N_FOLDS))


def _scene_parameters(n_folds: int) -> list[ParamSpec]:
    """What the world contains: changing one rebuilds the scene."""
    return [
        ParamSpec(
            "object",
            "none",
            "object spec: none, a preset (plate_22g, knife_78g, block_202g, block_207g, "
            "spray_bottle_435g, ball_60mm, cylinder_40mm) or a YAML mapping like "
            "{shape: cylinder, diameter_m: 0.05, mass_kg: 0.2, friction: 0.8}",
        ),
        ParamSpec(
            "opening_m",
            SceneConfig.opening_m,
            "gap between the finger faces in m",
            float_range=(MIN_OPENING_M, MAX_OPENING_M),
        ),
        ParamSpec(
            "gravity_m_s2",
            SceneConfig.gravity_m_s2,
            "gravity along -y (fingers point down) in m/s^2; 0 for a horizontal test",
            float_range=(0.0, MAX_GRAVITY_M_S2),
        ),
        ParamSpec(
            "tip_free_folds",
            DEFAULT_TIP_FREE_FOLDS,
            "the tip preset: folds left free by a mode input of tip (the gripper block's)",
            int_range=fold_range(n_folds, "tip_free_folds"),
        ),
        ParamSpec(
            "lock_law",
            SceneConfig.lock_law,
            f"what the locked tendon does, one of {', '.join(LOCK_LAWS)}: rigid resists "
            "bending both ways (the paper's result needs it), tension_only is a bare "
            "tendon that only keeps the locked folds from closing",
        ),
        ParamSpec(
            "inertia_scale",
            SceneConfig.inertia_scale,
            "multiplies the segments' rotational inertia (1: physical); larger allows a "
            "longer time step, statics and gravity unchanged; 0: automatic (the "
            "quasi-static rule: scaled without an object, physical with one)",
            float_range=(0.0, MAX_INERTIA_SCALE),
        ),
    ]


def _node_parameters() -> list[ParamSpec]:
    """How the node runs the world: pacing, rates, frames, the clock."""
    return [
        ParamSpec(
            "pressure_timeout_s",
            PRESSURE_TIMEOUT_S,
            "no driver pressure for this long (after the first) relaxes the fingers, as the "
            "device's own watchdog vents; 0 never relaxes, s",
            float_range=(0.0, 60.0),
            read_only=True,
        ),
        ParamSpec(
            "real_time_factor",
            1.0,
            "sim seconds per wall second",
            float_range=(MIN_REAL_TIME_FACTOR, MAX_REAL_TIME_FACTOR),
        ),
        ParamSpec(
            "publish_rate_hz",
            100.0,
            "rate of stepping and of the state topics in Hz (wall clock)",
            float_range=PUBLISH_RATE_RANGE_HZ,
            read_only=True,
        ),
        ParamSpec(
            "marker_rate_hz",
            10.0,
            "rate of the markers topic in Hz",
            float_range=MARKER_RATE_RANGE_HZ,
            read_only=True,
        ),
        ParamSpec(
            "frame_prefix",
            "",
            "prefix of this gripper's TF frames (<prefix>palm, the sim plane, and "
            "<prefix>object), as the URDF's prefix, e.g. left_hand_",
            read_only=True,
        ),
        ParamSpec(
            "world_frame",
            names.WORLD_FRAME,
            "the parent of the palm frame on /tf (z up, shared by every gripper)",
            read_only=True,
        ),
        ParamSpec(
            "palm_xyz_m",
            [0.0, 0.0, 0.0],
            "the palm origin in the world frame in m (the sim plane stands upright: gravity "
            "along its -y is world -z)",
            read_only=True,
        ),
        ParamSpec(
            "palm_yaw_rad",
            0.0,
            "heading of the upright sim plane about world z in rad",
            read_only=True,
        ),
        ParamSpec(
            "clock_topic",
            names.CLOCK_TOPIC,
            "where the sim time is published (rosgraph_msgs/Clock): /clock, what use_sim_time "
            "nodes read, or a relative name such as clock (<namespace>/clock) when several "
            "sims run on one domain (their times are unrelated)",
            read_only=True,
        ),
    ]


if __name__ == "__main__":
    print(markdown(), end="")
