"""The world's health: the check after every interval (finite state, pivots together,
bounded energy), recovery from a blow-up (a fresh space at the last healthy
:class:`WorldCheckpoint`, finer substeps) and their relaxation (:class:`WorldHealth`, a
part of :class:`~vel_gripper_sim.world.GripperWorld`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_sim.chain import write_body as _write_body
from vel_gripper_sim.contacts import FINGER_NAMES

if TYPE_CHECKING:
    import pymunk

    from vel_gripper_sim.chain import FingerChain
    from vel_gripper_sim.fidelity import Phase
    from vel_gripper_sim.resolution import Resolution
    from vel_gripper_sim.world_types import SceneConfig

#: A pivot whose anchors drift apart by more than this has come apart (m).
JOINT_SEPARATION_TOL_M = 1e-3
#: Kinetic energy above this multiple of the actuators' stored energy is blow-up.
ENERGY_BLOWUP_FACTOR = 10.0
#: Healthy sim time (s) after which substeps are halved again.
SUBSTEP_RELAX_S = 1.0
#: Substep doubling stops here; beyond it the world raises SimulationUnstableError.
MAX_SUBSTEPS = 16


class SimulationUnstableError(RuntimeError):
    """The integration blew up and substepping could not recover it."""


@dataclass(frozen=True)
class WorldCheckpoint:
    """What recovery carries from the blown-up space into a fresh one.

    Everything else is rebuilt from the config; a field left out here would be
    silently reset by a recovery, so every input and counter belongs here.
    """

    snapshot: dict[str, np.ndarray]  # the last healthy body rows
    steps: int
    health_checks: int
    instability_events: int
    pressure_pa: float
    lock: Lock
    tip_free_folds: int  # the tip preset
    object_force: tuple[float, float]
    object_supported: bool
    object_shear_n: float


class WorldHealth:
    """The health check and recovery's part of :class:`~vel_gripper_sim.world.GripperWorld`:
    it reads and writes the world's state below (the world builds it, in ``_build``)."""

    # What the check and recovery read and write of the world.
    config: SceneConfig
    resolution: Resolution
    fingers: tuple[FingerChain, ...]
    object_body: pymunk.Body | None
    instability_events: int
    _adaptive: bool
    _energy_bound_j: float
    _steps: int
    _checks: int
    _substeps: int
    _healthy_steps: int
    _snapshot: dict[str, np.ndarray]
    _pressure_pa: float
    _lock: Lock
    _tip_free_folds: int
    _support: list[pymunk.Constraint]
    _object_force: tuple[float, float]
    _shear_n: float
    _moment_all: np.ndarray

    if TYPE_CHECKING:

        @property
        def time_s(self) -> float: ...
        def _build(self) -> None: ...
        def _update_springs(
            self, all_joints: bool, state: dict[str, np.ndarray] | None = None
        ) -> None: ...
        def set_lock(self, lock: Lock) -> None: ...
        def release_object(self) -> None: ...
        def set_object_shear(self, max_force_n: float) -> None: ...
        def _moving_phase(self) -> Phase: ...
        def _enter(self, phase: Phase) -> None: ...

    def _relax_substeps(self, n_steps: int) -> None:
        """Halve the substeps again after SUBSTEP_RELAX_S of healthy sim time.

        A transient (a pressure step, an impact) should not slow the rest of the
        session; if the coarser step blows up again it is simply refined again.
        """
        if self._substeps == 1:
            return
        self._healthy_steps += n_steps
        if self._healthy_steps * self.resolution.dt_s >= SUBSTEP_RELAX_S:
            self._substeps //= 2
            self._healthy_steps = 0

    def _init_vector_checks(self) -> None:
        """Both fingers' constants stacked, so a check is a few numpy calls, not a loop."""
        n = len(self.fingers[0].bodies)
        self._n_seg = n
        self._finger_bodies = [b for f in self.fingers for b in f.bodies]
        # Rows of [mount 0, mount 1, every segment]: each joint's parent body.
        self._mount_rows = np.array([[*f.base_xy, f.base_angle] for f in self.fingers])
        parent = []
        for f in range(len(self.fingers)):
            parent += [f, *(2 + f * n + np.arange(n - 1))]
        self._parent_idx = np.array(parent)
        self._anchor_all = np.concatenate([f.anchor_x for f in self.fingers])
        self._mass_all = np.concatenate([f.masses for f in self.fingers])
        self._moment_all = np.concatenate([f.moments for f in self.fingers])

    def _joint_angles_all(self, state: dict[str, np.ndarray]) -> np.ndarray:
        """Joint angles (rad, model sign), both fingers stacked as rows (2, joints)."""
        return np.vstack(
            [
                f.joint_angles(state[name])[0]
                for name, f in zip(FINGER_NAMES, self.fingers, strict=True)
            ]
        )

    def _health(self, state: dict[str, np.ndarray]) -> str | None:
        """None if healthy, else what went wrong (vectorised over both fingers)."""
        for name, arr in state.items():
            if not np.isfinite(arr).all():
                return f"non-finite state in {name}"
        fingers = np.vstack((state["left"], state["right"]))
        ext = np.vstack((self._mount_rows, fingers[:, :3]))
        par = ext[self._parent_idx]
        ax = par[:, 0] + self._anchor_all * np.cos(par[:, 2])
        ay = par[:, 1] + self._anchor_all * np.sin(par[:, 2])
        sep = np.hypot(fingers[:, 0] - ax, fingers[:, 1] - ay)
        # A welded segment has no pivot: the weld places it, nothing holds it there.
        sep.reshape(2, self._n_seg)[:, : self.fingers[0].welded] = 0.0
        worst = int(np.argmax(sep))
        if sep[worst] > JOINT_SEPARATION_TOL_M:
            name = FINGER_NAMES[worst // self._n_seg]
            return f"{name} finger joint separated by {sep[worst] * 1e3:.2f} mm"
        energy = 0.5 * float(
            self._mass_all @ (fingers[:, 3] ** 2 + fingers[:, 4] ** 2)
            + self._moment_all @ fingers[:, 5] ** 2
        )
        if energy > self._energy_bound_j:
            return (
                f"finger kinetic energy {energy:.3g} J exceeds the physical bound "
                f"{self._energy_bound_j:.3g} J"
            )
        return None

    def _recover(self, problem: str) -> None:
        dt = self.resolution.dt_s
        if self.config.on_instability == "raise" or self._substeps >= MAX_SUBSTEPS:
            raise SimulationUnstableError(
                f"simulation blew up at t = {self.time_s:.4f} s ({problem}) with dt = "
                f"{dt / self._substeps:.3g} s ({self._substeps} substeps, "
                f"policy {self.config.on_instability!r}); use a smaller dt_s than "
                f"{dt:.3g} s or the automatic resolution"
            )
        # A fresh space: pymunk warm-starts constraints from the blown-up impulses.
        checkpoint = self._checkpoint()
        substeps = 2 * self._substeps
        self._build()
        self._restore(checkpoint)
        self.instability_events += 1
        self._substeps = substeps

    def _checkpoint(self) -> WorldCheckpoint:
        """The last healthy state and every input, as recovery must carry them over."""
        return WorldCheckpoint(
            snapshot=self._snapshot,
            steps=self._steps,
            health_checks=self._checks,
            instability_events=self.instability_events,
            pressure_pa=self._pressure_pa,
            lock=self._lock,
            tip_free_folds=self._tip_free_folds,
            object_force=self._object_force,
            object_supported=bool(self._support),
            object_shear_n=self._shear_n,
        )

    def _restore(self, cp: WorldCheckpoint) -> None:
        """Put a freshly built space back at ``cp`` (substeps and their relaxation restart)."""
        self._steps, self.instability_events = cp.steps, cp.instability_events
        self._checks = cp.health_checks
        self._healthy_steps = 0
        for name, finger in zip(FINGER_NAMES, self.fingers, strict=True):
            finger.write(cp.snapshot[name])
        if self.object_body is not None:
            _write_body(self.object_body, cp.snapshot["object"][0])
            if not cp.object_supported:
                self.release_object()
        self._object_force = cp.object_force
        if cp.object_shear_n:
            self.set_object_shear(cp.object_shear_n)
        self._tip_free_folds = cp.tip_free_folds
        self.set_lock(cp.lock)  # relocks from the snapshot's pose, as the drive left it
        self._pressure_pa = cp.pressure_pa
        self._snapshot = cp.snapshot
        self._update_springs(all_joints=True)
        if self._adaptive:
            self._enter(self._moving_phase())  # the finest fidelity the inputs call for
