"""vel_gripper_model."""

from importlib.metadata import version as _version

__version__ = _version("vel_gripper_model")
