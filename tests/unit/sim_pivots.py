"""The sim's pivot error, measured apart from the world's own health check."""

import math

from vel_gripper_sim.world import GripperWorld


def pivot_separation_m(world: GripperWorld) -> float:
    """Largest distance of a segment's origin from its parent's pivot anchor in pymunk (m)."""
    worst = 0.0
    for finger in world.fingers:
        for i, body in enumerate(finger.bodies):
            parent = finger.bodies[i - 1] if i else finger.mount
            anchor = parent.local_to_world((float(finger.anchor_x[i]), 0.0))
            worst = max(worst, math.dist(anchor, body.position))
    return worst
