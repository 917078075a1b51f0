"""The dynamic pull-out's load ramp: the reference, :data:`PULL_RATE_N_PER_S` from 0 N
until the object escapes (:func:`fine_ramp`), and the fallback's cheap one
(:func:`coarse_then_fine`, docs/quasi-static.md "The cheap pull ramp"): ramped at
:data:`COARSE_RATE_N_PER_S` with a copy of the world kept every :data:`SNAPSHOT_EVERY_N`,
then, from the last copy :data:`BACK_OFF_N` below where that ramp escaped, the reference
ramp to the escape. Only the fallback rows under ``--fidelity auto`` use it."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from vel_gripper_sim.world import GripperWorld

#: The reference ramp (N/s), the load update interval (s), the escape distance (m).
PULL_RATE_N_PER_S = 5.0
PULL_CHUNK_S = 0.01
PULL_SLIP_M = 0.01
#: The area friction's skin depth (m): pull_out.py's AREA_SHEAR_SWEEP_PA says why.
SKIN_DEPTH_M = 1e-3
#: The cheap ramp: 10x the reference rate; a world copy every SNAPSHOT_EVERY_N of load;
#: the reference ramp resumed from the last copy BACK_OFF_N below the coarse escape, whose
#: overshoot past the limit is about 2.5 N at 50 N/s (a 0.1 kg object moved 10 mm by a
#: surplus rising at R: R^(2/3) (6 m d)^(1/3); 0.5 N at 5 N/s, as measured); a refined
#: escape less than MIN_FINE_N after its restart started too near the limit and is redone
#: from BACK_OFF_N further down.
COARSE_RATE_N_PER_S = 50.0
SNAPSHOT_EVERY_N = 2.0
BACK_OFF_N = 4.0
MIN_FINE_N = 1.0
#: How a row names its ramp.
FINE = "fine"
COARSE_THEN_FINE = "coarse then fine"
#: What a fallback row's reason adds for its ramp (docs/quasi-static.md, "The cheap pull
#: ramp": the sample and the run kept the area-friction rows at 5 N/s, 3 of 18 off by 4-6 %,
#: and the rows with folds locked, 2 of 9 off by 4.4 %).
CHEAP_RAMP = (
    f"the pull ramped at {COARSE_RATE_N_PER_S:g} N/s, then at 5 N/s from a copy of the world "
    "below that escape (lab.pull_ramp)"
)
FINE_WITH_AREA_FRICTION = (
    "the pull at 5 N/s: with area friction the cheap ramp missed the pull-out's bound "
    "(lab.pull_ramp)"
)
FINE_WITH_FOLDS_LOCKED = (
    "the pull at 5 N/s: with folds locked the cheap ramp missed the pull-out's bound "
    "(lab.pull_ramp)"
)


def fallback_ramp_for(asked: str, shear_pa: float, locked_folds: int) -> tuple[str, str]:
    """The ramp a fallback row runs (``asked``, but FINE with area friction or folds
    locked) and what its reason adds."""
    if asked == FINE:
        return FINE, ""
    if shear_pa:
        return FINE, FINE_WITH_AREA_FRICTION
    if locked_folds:
        return FINE, FINE_WITH_FOLDS_LOCKED
    return asked, CHEAP_RAMP


@dataclass
class Pull:
    """A released world under the pull: where the object started, the load on it now."""

    world: GripperWorld
    origin: tuple[float, float, float]
    shear_pa: float
    width_m: float
    force_n: float = 0.0

    def chunk(self, rate_n_per_s: float) -> str | None:
        """Raise the load by one chunk at ``rate_n_per_s``, step; the escape, if any."""
        world = self.world
        self.force_n += rate_n_per_s * PULL_CHUNK_S
        world.set_object_force(0.0, -self.force_n)
        if self.shear_pa:
            near = sum(world.face_length_near_object_m(SKIN_DEPTH_M))
            world.set_object_shear(self.shear_pa * self.width_m * near)
        world.step(PULL_CHUNK_S)
        pose = world.state(with_contacts=False).object_pose
        assert pose is not None
        return escape_direction(self.origin, pose)

    def copy(self) -> Pull:
        """An independent copy: the world deep-copied (:func:`world_copy`)."""
        return Pull(self.world_copy(), self.origin, self.shear_pa, self.width_m, self.force_n)

    def world_copy(self) -> GripperWorld:
        """The world deep-copied (pymunk 7 copies the contact cache, so the warm start
        carries over), sharing what the pull never changes: the model, the fold law, and
        the welded folds' joints, out of the space (pymunk cannot rebuild a joint between
        two bodies that are not dynamic, and the pull never unlocks)."""
        world = self.world
        live = set(world.space.constraints)
        shared: list[Any] = [world.model, world.law, world.config]
        for f in world.fingers:
            shared += [c for c in (*f.pivots, *f.springs) if c not in live]
        memo: dict[int, Any] = {id(x): x for x in shared}
        return copy.deepcopy(world, memo)


def fine_ramp(pull: Pull, max_pull_n: float) -> tuple[float | None, str | None]:
    """The reference ramp from ``pull``'s load: the load and direction of the escape, or
    (None, None) if it held to ``max_pull_n``."""
    while pull.force_n < max_pull_n:
        escape = pull.chunk(PULL_RATE_N_PER_S)
        if escape is not None:
            return pull.force_n, escape
    return None, None


def coarse_then_fine(
    pull: Pull, max_pull_n: float
) -> tuple[Pull, float | None, str | None, dict[str, Any]]:
    """The cheap ramp: the world it ended in, the escape as :func:`fine_ramp` gives it,
    and how it got there (the coarse escape, the restart load, the restarts)."""
    snaps: list[Pull] = []
    coarse: float | None = None
    while pull.force_n < max_pull_n:
        if not snaps or pull.force_n >= snaps[-1].force_n + SNAPSHOT_EVERY_N - 1e-9:
            snaps.append(pull.copy())
        if pull.chunk(COARSE_RATE_N_PER_S) is not None:
            coarse = pull.force_n
            break
    target = (max_pull_n if coarse is None else coarse) - BACK_OFF_N
    restarts = 0
    while True:
        fine = max((s for s in snaps if s.force_n <= target), key=lambda s: s.force_n)
        restart_n = fine.force_n
        critical, escape = fine_ramp(fine, max_pull_n)
        done = critical is None or critical - restart_n >= MIN_FINE_N
        if done or restart_n == 0.0:
            break
        target, restarts = restart_n - BACK_OFF_N, restarts + 1
    info = {
        "ramp": COARSE_THEN_FINE,
        "coarse_rate_n_per_s": COARSE_RATE_N_PER_S,
        "coarse_escape_n": coarse,
        "fine_from_n": restart_n,
        "restarts": restarts,
    }
    return fine, critical, escape, info


def escape_direction(
    start: tuple[float, float, float], pose: tuple[float, float, float]
) -> str | None:
    """``down`` or ``sideways`` once the object has moved PULL_SLIP_M either way from
    ``start`` (x, y, angle), else None; settling up into the hand is no escape."""
    down, sideways = start[1] - pose[1], abs(pose[0] - start[0])
    if max(down, sideways) <= PULL_SLIP_M:
        return None
    return "down" if down >= sideways else "sideways"
