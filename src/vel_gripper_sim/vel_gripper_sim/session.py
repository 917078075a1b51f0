"""A running simulation as the node sees it: inputs, pacing, faults. No ROS.

:class:`SimSession` owns a :class:`~vel_gripper_sim.world.GripperWorld`, keeps
the latest pressure and lock (a :class:`~vel_gripper_common.lock.Lock`) across
scene changes and resets, paces sim time
against a wall clock at a real-time factor, and latches a fault when the world
blows up beyond recovery (cleared by :meth:`reset`). Once the driver has been
heard, a pressure stream that stops for ``pressure_timeout_s`` relaxes the
fingers, as the device's own watchdog would vent them.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, replace
from typing import Any

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.frames import FrameNames, PalmPlacement, Transform, scene_transforms
from vel_gripper_sim.health import SimulationUnstableError
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig, WorldState

#: A tick steps the world in chunks of this much sim time (s), checking its
#: wall-time budget between chunks.
TICK_CHUNK_S = 0.005
MAX_REAL_TIME_FACTOR = 1000.0
#: A measured pressure this far below zero (Pa) is sensor noise about vent:
#: read as 0. Further below, it is rejected.
ZERO_NOISE_PA = 2000.0
#: No pressure reading for this long (wall s) after the first one relaxes the fingers:
#: the mock device's own watchdog (``mock.device_watchdog_s``) vents after 1 s.
PRESSURE_TIMEOUT_S = 1.0


@dataclass(frozen=True)
class Pacing:
    """How sim time follows the wall clock: sim_s = anchor_sim + rtf (wall - anchor_wall)."""

    real_time_factor: float = 1.0

    def __post_init__(self) -> None:
        rtf = self.real_time_factor
        if not (math.isfinite(rtf) and 0.0 < rtf <= MAX_REAL_TIME_FACTOR):
            raise ValueError(f"real_time_factor = {rtf!r} must be in (0, {MAX_REAL_TIME_FACTOR}]")


class SimSession:
    """The world plus its inputs, pacing and fault latch."""

    def __init__(
        self,
        model: FingerModel,
        config: SceneConfig,
        pacing: Pacing | None = None,
        pressure_timeout_s: float = PRESSURE_TIMEOUT_S,
        placement: PalmPlacement | None = None,
        frames: FrameNames | None = None,
    ) -> None:
        """``pressure_timeout_s``: 0 never relaxes (module doc); ``placement`` and
        ``frames``: where the palm stands in the world and the TF frame names
        (:meth:`transforms`)."""
        self.model = model
        self.placement = placement or PalmPlacement()
        self.frames = frames or FrameNames()
        self.law = FoldLaw(model)
        self.pacing = pacing or Pacing()
        self._pressure_pa = 0.0
        self._mode = GripperMode.FULL
        self._lock: Lock | None = None  # the lock set_lock gave (the driver's); None: the mode's
        self.fault = ""
        self._time_offset_s = 0.0
        self._anchor: tuple[float, float] | None = None  # (wall_s, sim_s)
        self.behind_s = 0.0
        self.pressure_readings = 0  # sensor readings accepted: 0 until the driver is heard
        self.pressure_timeout_s = pressure_timeout_s
        self._reading_wall_s: float | None = None  # when the last reading came (wall s)
        self.pressure_stale = False  # relaxed because the readings stopped
        self.world = self._make_world(config)

    # -- configuration ---------------------------------------------------------
    def _make_world(self, config: SceneConfig) -> GripperWorld:
        world = GripperWorld(self.model, config, self.law)
        if self._lock is not None:
            world.set_lock(self._lock)
        else:  # a mode: tip is the scene's preset, which a rebuild may have moved
            world.set_mode(self._mode)
        world.set_pressure(self._pressure_pa)
        return world

    @property
    def config(self) -> SceneConfig:
        return self.world.config

    def check(self, config: SceneConfig) -> None:
        """Raise ValueError if ``config`` cannot be built; no side effects."""
        GripperWorld(self.model, config, self.law)

    def reconfigure(self, config: SceneConfig) -> None:
        """Rebuild the scene (the object back on its support) keeping pressure and mode."""
        self._time_offset_s = self.sim_time_s
        self.world = self._make_world(config)
        self._anchor = None
        self.fault = ""

    def with_changes(self, **changes: Any) -> SceneConfig:
        """The current scene config with some fields changed (validated by SceneConfig)."""
        return replace(self.config, **changes)

    # -- inputs ----------------------------------------------------------------
    def set_pressure(self, p_pa: float) -> None:
        """ValueError outside the model range; the previous pressure then stays."""
        self.world.set_pressure(p_pa)
        self._pressure_pa = self.world.pressure_pa

    def set_measured_pressure(self, p_pa: float, wall_s: float | None = None) -> None:
        """A sensor reading (Pa) at wall time ``wall_s`` (default: now, the clock of
        :meth:`tick`): noise just below zero reads as 0, the rest as set_pressure."""
        if -ZERO_NOISE_PA <= p_pa < 0.0:
            p_pa = 0.0
        self.set_pressure(p_pa)
        self.pressure_readings += 1
        self._reading_wall_s = time.monotonic() if wall_s is None else wall_s
        self.pressure_stale = False

    def _relax_if_stale(self, wall_s: float) -> None:
        last = self._reading_wall_s
        if self.pressure_stale or last is None or self.pressure_timeout_s <= 0.0:
            return
        if wall_s - last > self.pressure_timeout_s:
            self.set_pressure(0.0)
            self.pressure_stale = True

    @property
    def n_folds(self) -> int:
        """Folds per finger of the model: the fold count a :class:`Lock` must have."""
        return self.world.dims.n_folds

    def set_mode(self, mode: GripperMode | str) -> None:
        """Full mode or the scene's tip preset (a peer without a status); ValueError for an
        unknown mode, the previous lock then stays."""
        self.world.set_mode(mode)
        self._mode = self.world.mode
        self._lock = None

    def set_lock(self, lock: Lock) -> None:
        """The lock in force (the driver's status): kept across rebuilds and resets.
        ValueError for a lock of another fold count; the previous lock then stays."""
        self.world.set_lock(lock)
        self._lock = lock

    def set_locked_folds(self, locked_folds: int) -> None:
        """Deprecated: use :meth:`set_lock` (``Lock(n_folds, locked_folds)``)."""
        warnings.warn(
            "SimSession.set_locked_folds is deprecated; use "
            "SimSession.set_lock(Lock(n_folds, locked_folds))",
            DeprecationWarning,
            stacklevel=2,
        )
        self.set_lock(Lock(self.n_folds, locked_folds))

    def release_object(self) -> bool:
        """Take away the object's support; False if the scene has no object."""
        if self.world.object_body is None:
            return False
        self.world.release_object()
        return True

    def reset(self) -> None:
        """Fresh scene, same inputs; clears a latched fault; sim time keeps counting."""
        self.reconfigure(self.config)

    # -- time ------------------------------------------------------------------
    @property
    def sim_time_s(self) -> float:
        """Sim time (s), monotonic across resets and scene changes."""
        return self._time_offset_s + self.world.time_s

    def tick(self, wall_s: float, budget_s: float | None = None) -> float:
        """Advance sim time toward the pacing target at wall time ``wall_s`` (s).

        Stepping stops once it has used ``budget_s`` of wall time (None: no
        limit); the rest is dropped, counted in ``behind_s`` and the clock
        re-anchored, so a machine too slow for the real-time factor falls
        behind instead of freezing its caller. Returns the sim time advanced
        (s). A latched fault stops the clock.
        """
        self._relax_if_stale(wall_s)
        if self.fault:
            return 0.0
        if self._anchor is None:
            self._anchor = (wall_s, self.sim_time_s)
            return 0.0
        wall0, sim0 = self._anchor
        target = sim0 + self.pacing.real_time_factor * (wall_s - wall0)
        dt = self.world.resolution.dt_s
        steps = math.floor((target - self.sim_time_s) / dt + 1e-9)
        chunk = max(1, round(TICK_CHUNK_S / dt))
        before = self.sim_time_s
        start = time.perf_counter()
        done = 0
        try:
            while done < steps:
                n = min(chunk, steps - done)
                self.world.step(n * dt)
                done += n
                if budget_s is not None and time.perf_counter() - start > budget_s:
                    break
        except SimulationUnstableError as exc:
            self.fault = str(exc)
        if done < steps:
            self.behind_s += (steps - done) * dt
            self._anchor = (wall_s, self.sim_time_s)
        return self.sim_time_s - before

    def set_pacing(self, pacing: Pacing) -> None:
        self.pacing = pacing
        self._anchor = None

    def state(self) -> WorldState:
        return self.world.state()

    def transforms(self, state: WorldState | None = None) -> list[Transform]:
        """The scene's TF transforms for ``state`` (default: now): ``world -> palm`` from
        the placement, ``palm -> object`` from the world's object pose
        (:mod:`vel_gripper_sim.frames`)."""
        return scene_transforms(state or self.state(), self.placement, self.frames)
