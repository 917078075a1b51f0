"""vel_gripper_driver."""

from importlib.metadata import version as _version

__version__ = _version("vel_gripper_driver")
