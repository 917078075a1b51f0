"""The scene's TF frames: where the palm is in the world, and the object on the palm.

Pure geometry (no ROS, no pymunk): :class:`~vel_gripper_sim.session.SimSession` turns a
:class:`~vel_gripper_sim.world_types.WorldState` into :class:`Transform` rows, and the node
only converts them to ``geometry_msgs/TransformStamped`` and publishes them on ``/tf``.

Frames (names from ``vel_gripper_common.names``, each but the world under the gripper's
frame prefix):

* ``world``: REP 103, z up. The sim's gravity acts along its plane's -y, so the plane
  stands upright in the world: palm x = world x (turned by ``yaw``), palm y = world z,
  palm z = world -y. ``world -> palm`` is that rotation, ``Rz(yaw) Rx(+pi/2)``, at
  the palm's position; the placement is the only free part.
* ``palm``: the sim plane (x across toward the right finger, y up, z out of the plane),
  the URDF's root link (vel_gripper_description) and the frame of the sim's
  ``object_pose`` and ``markers``.
* ``object``: the object's centre and heading in the plane (``palm -> object``), only
  while the scene has one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vel_gripper_common import names
from vel_gripper_sim.world_types import WorldState

Vector3 = tuple[float, float, float]
#: A unit quaternion (x, y, z, w).
Quaternion = tuple[float, float, float, float]


@dataclass(frozen=True)
class Transform:
    """``child``'s pose in ``parent``: translation (m) and rotation (x, y, z, w)."""

    parent: str
    child: str
    translation_m: Vector3
    rotation_xyzw: Quaternion


@dataclass(frozen=True)
class PalmPlacement:
    """Where the gripper stands in the world: the palm origin ``xyz_m`` (m, world frame)
    and the heading ``yaw_rad`` of the upright sim plane about world z (rad)."""

    xyz_m: Vector3 = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if len(self.xyz_m) != 3 or not all(math.isfinite(v) for v in self.xyz_m):
            raise ValueError(f"palm position {self.xyz_m!r} must be three finite numbers (m)")
        if not math.isfinite(self.yaw_rad):
            raise ValueError(f"palm yaw {self.yaw_rad!r} must be finite (rad)")


@dataclass(frozen=True)
class FrameNames:
    """The frame names one gripper publishes: ``prefix`` on all but the world frame."""

    prefix: str = ""
    world: str = names.WORLD_FRAME

    def __post_init__(self) -> None:
        for label, value in (("frame prefix", self.prefix), ("world frame", self.world)):
            if any(c.isspace() for c in value) or value.startswith("/"):
                raise ValueError(f"{label} {value!r} must have no spaces and no leading '/'")
        if not self.world:
            raise ValueError("the world frame name must not be empty")
        if self.palm == self.world:
            raise ValueError(f"the palm frame {self.palm!r} must differ from the world frame")

    @property
    def palm(self) -> str:
        return names.prefixed(self.prefix, names.PALM_FRAME)

    @property
    def object(self) -> str:
        return names.prefixed(self.prefix, names.OBJECT_FRAME)


def yaw_quaternion(angle_rad: float) -> Quaternion:
    """The rotation by ``angle_rad`` about z."""
    return (0.0, 0.0, math.sin(angle_rad / 2.0), math.cos(angle_rad / 2.0))


def palm_rotation(yaw_rad: float) -> Quaternion:
    """``Rz(yaw) Rx(pi/2)``: the upright sim plane in a z-up world (module docstring)."""
    s, c = math.sin(math.pi / 4.0), math.cos(math.pi / 4.0)
    sz, cz = math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0)
    return (cz * s, sz * s, sz * c, cz * c)


def scene_transforms(
    state: WorldState, placement: PalmPlacement, frames: FrameNames
) -> list[Transform]:
    """``world -> palm`` always, ``palm -> object`` while the scene has an object."""
    out = [Transform(frames.world, frames.palm, placement.xyz_m, palm_rotation(placement.yaw_rad))]
    if state.object_pose is not None:
        x, y, angle = state.object_pose
        out.append(Transform(frames.palm, frames.object, (x, y, 0.0), yaw_quaternion(angle)))
    return out
