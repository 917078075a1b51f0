"""The adaptive contact fidelity (README, "Adaptive contact fidelity"): the phase a scene
runs at (:class:`Phase`), the thresholds that decide it, and the rule itself
(:class:`AdaptiveFidelity`, a part of :class:`~vel_gripper_sim.world.GripperWorld`).

The rule is decided at every health check: it classifies the interval just stepped
(``_classify``), switches the fidelity (``_enter``: inertia, damping, step split and
iterations, from the scene's :class:`~vel_gripper_sim.resolution.ContactFidelity`) and
leaves rest at once when an input changes (``_wake``).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np
import pymunk

from vel_gripper_sim.contacts import FINGER_NAMES, measure_contacts

if TYPE_CHECKING:
    from collections import deque

    from vel_gripper_sim.chain import FingerChain
    from vel_gripper_sim.contacts import ContactReport
    from vel_gripper_sim.fold_law import FingerDims
    from vel_gripper_sim.resolution import ContactFidelity, Resolution
    from vel_gripper_sim.world_types import SceneConfig

#: The adaptive rule (automatic scenes, ``SceneConfig.adaptive``), decided at every
#: health check. The scene is at rest, and is no longer stepped, when no input changed
#: since the last check, the free object moved less than REST_MOVE_M and every fold less
#: than REST_FOLD_MOVE_RAD since then (no creep), and every point of the object is
#: slower than REST_SPEED_M_S and every fold slower than REST_FOLD_RATE_RAD_S (what is
#: left is a small rocking: at the held bottle's ~200 rad/s, 2e-3 m/s is 0.01 mm).
REST_MOVE_M = 2e-5
REST_FOLD_MOVE_RAD = 1e-3
REST_SPEED_M_S = 2e-3
REST_FOLD_RATE_RAD_S = 0.2
#: Without an object the folds alone decide, 10x tighter: fingertips pressed on each
#: other creep for seconds, and the thresholds above froze the default scene 3.6e-3 rad
#: a fold from the fixed rule's end state (0.9 % of its bend); these 2.5e-4 rad, at 124x
#: real time against 146x (measured, README). With one, its force window governs.
FREE_REST_FOLD_MOVE_RAD = 1e-4
FREE_REST_FOLD_RATE_RAD_S = 0.02
#: ... and each finger's normal force on the object stayed within this fraction (of at
#: least REST_FORCE_FLOOR_N) over the last REST_FORCE_CHECKS checks: the forces are what
#: a scene measures, and a contact can still ring when the motion is below the thresholds.
REST_FORCE_CHANGE = 0.005
REST_FORCE_FLOOR_N = 0.01
REST_FORCE_CHECKS = 4
#: A finger this close to the object's bounding box (m) counts as in contact for the
#: adaptive rule: a check interval (50 ms) of closing at up to ~0.06 m/s.
NEAR_OBJECT_M = 3e-3


class Phase(StrEnum):
    """What the adaptive rule runs the scene at now (README, "Adaptive contact fidelity")."""

    #: No free object (none, or on its support): quasi-static inertia, the base step.
    QUASI_STATIC = "quasi_static"
    #: A free object falls, strikes or slips: physical inertia, finer step, more iterations.
    DYNAMIC = "dynamic"
    #: The same under an external force (a pull): its contacts slip, a finer step still.
    LOADED = "loaded"
    #: Nothing moves and no input changed: time passes, the space is not stepped.
    REST = "rest"


class AdaptiveFidelity:
    """The adaptive rule's part of :class:`~vel_gripper_sim.world.GripperWorld`: it reads
    and writes the world's state below (the world builds it, in ``_build``)."""

    # What the rule reads and writes of the world.
    config: SceneConfig
    dims: FingerDims
    resolution: Resolution
    fidelity: ContactFidelity | None
    space: pymunk.Space
    fingers: tuple[FingerChain, ...]
    object_body: pymunk.Body | None
    object_shapes: list[pymunk.Shape]
    inertia_scale: float
    damping_rate_per_s: float
    _adaptive: bool
    _base_scale: float
    _k: int
    _phase: Phase
    _phase_substeps: int
    _woken: bool
    _rest_report: ContactReport | None
    _check_forces: deque[list[float]]
    _last_h: float
    _moment_all: np.ndarray
    _shape_owner: dict[pymunk.Shape, tuple[int, int]]
    _support: list[pymunk.Constraint]
    _object_force: tuple[float, float]
    _relock: np.ndarray | None
    _tendons: list[pymunk.RotaryLimitJoint]

    if TYPE_CHECKING:

        def _damping_rate_per_s(self, inertia_scale: float) -> float: ...
        def _read_all(self) -> dict[str, np.ndarray]: ...

    @property
    def phase(self) -> Phase:
        """What the adaptive rule runs the scene at now (:class:`Phase`)."""
        return self._phase

    @property
    def _object_free(self) -> bool:
        return self.object_body is not None and not self._support

    def _moving_phase(self) -> Phase:
        """Dynamic while the object is free (loaded if a force acts on it) or a finger is
        within NEAR_OBJECT_M of it, else quasi-static. Slow is not quasi-static enough in
        contact: at the quasi-static step the pull-out ramp (creeping at 0.2 mm/s) is
        22 % off its reference in mean force, and closing on the supported object 17 %
        (measured)."""
        if self.fidelity is None or self.object_body is None:
            return Phase.QUASI_STATIC
        if self._object_free:
            return Phase.LOADED if self._object_force != (0.0, 0.0) else Phase.DYNAMIC
        box = self.object_shapes[0].cache_bb()
        for shape in self.object_shapes[1:]:
            box = box.merge(shape.cache_bb())
        m = NEAR_OBJECT_M
        box = pymunk.BB(box.left - m, box.bottom - m, box.right + m, box.top + m)
        touching = any(box.intersects(s.cache_bb()) for f in self.fingers for s in f.shapes)
        return Phase.DYNAMIC if touching else Phase.QUASI_STATIC

    def _wake(self) -> None:
        """An input changed: leave rest at once (not at the next check); with the object
        free, a force set or taken off makes it loaded or dynamic at once too."""
        self._woken = True
        if self._adaptive and (self._phase is Phase.REST or self._object_free):
            self._enter(self._moving_phase())

    def _classify(self, state: dict[str, np.ndarray], previous: dict[str, np.ndarray]) -> None:
        """The phase for the next interval, from this check's state (module constants)."""
        if not self._adaptive:
            return
        woken, self._woken = self._woken, False
        n, k = self.dims.n_folds, self._k
        rate, move = 0.0, 0.0
        for name, f in zip(FINGER_NAMES, self.fingers, strict=True):
            q, qd = f.joint_angles(state[name])
            q0 = f.joint_angles(previous[name])[0]
            rate = max(rate, float(np.max(np.abs(qd.reshape(n, k).sum(axis=1)))))
            move = max(move, float(np.max(np.abs((q - q0).reshape(n, k).sum(axis=1)))))
        speed = shift = 0.0
        if self._object_free and self.config.obj is not None:
            row, before = state["object"][0], previous["object"][0]
            # The fastest point of the object: its centre plus its spin at its far edge.
            reach = 0.5 * max(self.config.obj.extent_m)
            speed = math.hypot(row[3], row[4]) + abs(row[5]) * reach
            shift = (
                math.hypot(row[0] - before[0], row[1] - before[1]) + abs(row[2] - before[2]) * reach
            )
        fold_rate, fold_move = (
            (FREE_REST_FOLD_RATE_RAD_S, FREE_REST_FOLD_MOVE_RAD)
            if self.config.obj is None
            else (REST_FOLD_RATE_RAD_S, REST_FOLD_MOVE_RAD)
        )
        at_rest = (
            not woken
            and self._relock is None
            and not self._tendons
            and rate < fold_rate
            and move < fold_move
            and speed < REST_SPEED_M_S
            and shift < REST_MOVE_M
        )
        steady = self._forces_steady()
        self._enter(Phase.REST if at_rest and steady else self._moving_phase())

    def _forces_steady(self) -> bool:
        """Whether each finger's normal force on the object is within REST_FORCE_CHANGE of
        its value at the last check (True without an object). At rest nothing is stepped,
        so the forces stay the rest report's and the scene stays at rest."""
        body = self.object_body
        if body is None or not self._object_free:
            return True
        if self._phase is Phase.REST and self._rest_report is not None:
            return True
        forces = measure_contacts(
            body, self.object_shapes, self.fingers, self._shape_owner, self._last_h
        ).normal_force_n
        self._check_forces.append(forces)
        if len(self._check_forces) < REST_FORCE_CHECKS:
            return False
        window = np.asarray(self._check_forces)  # (checks, fingers)
        spread = window.max(axis=0) - window.min(axis=0)
        scale = np.maximum(np.abs(window).mean(axis=0), REST_FORCE_FLOOR_N)
        return bool(np.all(spread <= REST_FORCE_CHANGE * scale))

    def _enter(self, phase: Phase) -> None:
        """Switch the fidelity to ``phase``'s: inertia, damping, step split, iterations."""
        if phase is self._phase:
            return
        if self._phase is Phase.REST:
            self._check_forces.clear()  # forces from before the wake say nothing of after
        self._phase = phase
        self._rest_report = None
        if phase is Phase.REST:
            # At rest means at rest: the motion left is below the thresholds (their
            # comment), and a caller waiting for the scene to settle sees it settled.
            # The fingers also go back on their pivots: the solver's last pivot error
            # would stand for as long as the rest lasts (0.03-0.2 mm in the free finger
            # at 30-130 kPa, measured), where stepping closes it.
            rows = self._read_all()
            for name, finger in zip(FINGER_NAMES, self.fingers, strict=True):
                finger.snap_to_pivots(rows[name])
            body = self.object_body
            if self._object_free and body is not None:
                body.velocity = (0.0, 0.0)
                body.angular_velocity = 0.0
        fid = self.fidelity
        if fid is None:
            return  # a scene without an object only rests or moves
        dynamic = phase in (Phase.DYNAMIC, Phase.LOADED)
        scale = fid.dynamic_scale if dynamic else self._base_scale
        if scale != self.inertia_scale:
            self.inertia_scale = scale
            for finger in self.fingers:
                finger.set_inertia_scale(scale)
            self._moment_all = np.concatenate([f.moments for f in self.fingers])
            self.damping_rate_per_s = self._damping_rate_per_s(scale)
            self.space.damping = math.exp(-self.damping_rate_per_s)
        if phase is Phase.LOADED:
            substeps, iterations = fid.loaded_substeps, fid.loaded_iterations
        elif dynamic:
            substeps, iterations = fid.dynamic_substeps, fid.dynamic_iterations
        else:
            substeps, iterations = 1, self.resolution.iterations
        self._phase_substeps = substeps
        self.space.iterations = iterations
