"""vel_gripper_bringup: start, drive and demonstrate the gripper (launcher, CLI, client)."""

from importlib.metadata import version as _version

__version__ = _version("vel_gripper_bringup")
