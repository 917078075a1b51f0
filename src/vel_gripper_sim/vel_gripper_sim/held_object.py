"""The object in the world: its body and shapes, placed and held on its support until
released, and the loads on it, an external force and the area friction of a soft skin
(:class:`HeldObject`, a part of :class:`~vel_gripper_sim.world.GripperWorld`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import pymunk

from vel_gripper_model.effective_length import PALM_CLEARANCE_M
from vel_gripper_sim import outlines
from vel_gripper_sim.chain import CAT_OBJECT, FINGER_FRICTION
from vel_gripper_sim.contacts import face_length_near
from vel_gripper_sim.objects import BOX_SHAPES, ROUND_SHAPES, ObjectSpec

if TYPE_CHECKING:
    from vel_gripper_sim.chain import FingerChain
    from vel_gripper_sim.fidelity import Phase
    from vel_gripper_sim.fold_law import FingerDims
    from vel_gripper_sim.resolution import Resolution

#: Clearance between the palm and the top of a default-placed object (m): the model's
#: least gap under the palm, one value for both.
OBJECT_CLEARANCE_M = PALM_CLEARANCE_M
#: The support's full strength (set_support_strength) is twice what its pivot (N) and
#: gear (N m) carry when it first weakens, at least these: it still holds the object.
SUPPORT_FLOOR_N = 1.0
SUPPORT_FLOOR_N_M = 1e-3


class HeldObject:
    """The object's part of :class:`~vel_gripper_sim.world.GripperWorld`: it reads and
    writes the world's state below (the world builds it, in ``_build``)."""

    # What the object's part reads and writes of the world.
    dims: FingerDims
    space: pymunk.Space
    fingers: tuple[FingerChain, ...]
    object_body: pymunk.Body | None
    object_shapes: list[pymunk.Shape]
    resolution: Resolution
    _adaptive: bool
    _support: list[pymunk.Constraint]
    _support_full: list[float] | None
    _object_force: tuple[float, float]
    _object_m_inv: float
    _object_home: tuple[float, float]
    _shear_joint: pymunk.PivotJoint | None
    _shear_n: float

    if TYPE_CHECKING:

        def _wake(self) -> None: ...
        def _moving_phase(self) -> Phase: ...
        def _enter(self, phase: Phase) -> None: ...

    def _add_object(self, spec: ObjectSpec) -> None:
        body = pymunk.Body()
        width, height = spec.extent_m
        if spec.shape in ROUND_SHAPES:
            shapes: list[pymunk.Shape] = [pymunk.Circle(body, width / 2.0)]
        elif spec.shape in BOX_SHAPES:
            shapes = [pymunk.Poly.create_box(body, (width, height))]
        else:
            shapes = [pymunk.Poly(body, part) for part in outlines.convex_parts(spec.vertices_m)]
        total_area = sum(s.area for s in shapes)
        for s in shapes:
            s.mass = spec.mass_kg * s.area / total_area
            s.friction = spec.friction / FINGER_FRICTION
            s.filter = pymunk.ShapeFilter(categories=CAT_OBJECT)
        depth = (
            spec.depth_m
            if spec.depth_m is not None
            else self.dims.base_length_m + height / 2.0 + OBJECT_CLEARANCE_M
        )
        body.position = (0.0, -depth)
        top = max(sh.cache_bb().top for sh in shapes)
        if top >= 0.0:
            raise ValueError(
                f"object at depth_m = {depth:.4g} m reaches {top * 1e3:.1f} mm above the palm; "
                "place it deeper"
            )
        body.velocity_func = self._object_velocity
        self.space.add(body, *shapes)
        self._object_m_inv = 1.0 / body.mass
        self.object_body = body
        self.object_shapes = shapes
        self._object_home = (0.0, -depth)
        # Held in place (as if resting on a table) until release_object().
        self._support = [
            pymunk.PivotJoint(self.space.static_body, body, body.position),
            pymunk.GearJoint(self.space.static_body, body, 0.0, 1.0),
        ]
        self.space.add(*self._support)
        self._support_full = None  # its full strength, fixed when it first weakens

    def _object_velocity(
        self, body: pymunk.Body, gravity: tuple[float, float], _damping: float, dt: float
    ) -> None:
        """The object's velocity update: undamped (no air drag), plus its external force.

        The force enters as an acceleration here rather than through ``body.force``,
        which Chipmunk clears after every step: setting it per step would need a
        Python ``Space.step`` per step. ``f m_inv`` is what Chipmunk itself adds.
        """
        fx, fy = self._object_force
        m_inv = self._object_m_inv
        pymunk.Body.update_velocity(
            body,
            (gravity[0] + fx * m_inv, gravity[1] + fy * m_inv),
            1.0,
            dt,
        )

    def release_object(self) -> None:
        """Let go of the object's support: from now gravity and the fingers act on it."""
        if self._support:
            self.space.remove(*self._support)
            self._support = []
            self._wake()
            self._enter(self._moving_phase())  # it may fall: resolve the catch from the start

    def set_support_strength(self, fraction: float) -> None:
        """Weaken the object's support to ``fraction`` (0 to 1) of its full strength:
        stepping between calls with a falling fraction lets it give way gradually, its
        reaction ramping off as in the quasi-static release (``release_object`` then
        removes it). Full strength caps its pivot's force and its gear's torque at twice
        what each carries at the first call (its impulse over the time step), at least
        SUPPORT_FLOOR_N and SUPPORT_FLOOR_N_M.
        """
        if not self._support:
            why = "has no object" if self.object_body is None else "has released its object"
            raise ValueError(f"the scene {why}: there is no support to weaken")
        if self._adaptive:
            # Its rule takes the object as held until release_object(): it would rest
            # the world while a weakened support lets the object fall.
            raise ValueError("set_support_strength needs SceneConfig(adaptive=False)")
        if not (math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            raise ValueError(f"support strength fraction = {fraction!r} must be in [0, 1]")
        if self._support_full is None:
            floors = (SUPPORT_FLOOR_N, SUPPORT_FLOOR_N_M)
            self._support_full = [
                max(2.0 * joint.impulse / self.resolution.dt_s, floor)
                for joint, floor in zip(self._support, floors, strict=True)
            ]
        for joint, full in zip(self._support, self._support_full, strict=True):
            joint.max_force = full * fraction

    def set_object_force(self, fx_n: float, fy_n: float) -> None:
        """Constant external force on the object's centre (N), e.g. a pull-out load."""
        if self.object_body is None:
            raise ValueError("the scene has no object to apply a force to")
        if not (math.isfinite(fx_n) and math.isfinite(fy_n)):
            raise ValueError(f"object force ({fx_n!r}, {fy_n!r}) N must be finite")
        force = (float(fx_n), float(fy_n))
        if force != self._object_force:
            self._object_force = force
            self._wake()

    def set_object_shear(self, max_force_n: float) -> None:
        """Area friction on the object: it resists sliding with up to ``max_force_n`` (N).

        The contact-area term of a soft skin (``F_t <= mu N + tau b l_c``), for the
        scenes that need it: a velocity-only pivot (no position bias) between the object
        and the ground, pymunk's idiom for planar friction. Ground-referenced, because
        the fingers are at rest while they hold. 0 removes it.
        """
        if self.object_body is None:
            raise ValueError("the scene has no object to apply a shear to")
        if not (math.isfinite(max_force_n) and max_force_n >= 0.0):
            raise ValueError(f"max_force_n = {max_force_n!r} must be finite and >= 0")
        if float(max_force_n) != self._shear_n:
            self._wake()
        self._shear_n = float(max_force_n)
        if self._shear_n == 0.0:
            if self._shear_joint is not None:
                self.space.remove(self._shear_joint)
                self._shear_joint = None
            return
        if self._shear_joint is None:
            body = self.object_body
            # At the centre of mass, so the object's spin does not load it.
            cog = body.center_of_gravity
            self._shear_joint = pymunk.PivotJoint(
                self.space.static_body, body, body.local_to_world(cog), cog
            )
            self._shear_joint.max_bias = 0.0  # resists velocity only: friction, not a spring
            self.space.add(self._shear_joint)
        self._shear_joint.max_force = self._shear_n

    def face_length_near_object_m(self, gap_m: float) -> tuple[float, float]:
        """Each finger's inner-face length within ``gap_m`` of the object (m), touching
        or not (the proximity measure; ``state()`` reports the touching length)."""
        if self.object_body is None:
            raise ValueError("the scene has no object to measure against")
        left, right = (face_length_near(f, self.object_shapes, gap_m) for f in self.fingers)
        return left, right
