"""vel_gripper_bringup: start, drive and demonstrate the gripper (launcher, CLI, client)."""

from vel_gripper_common import lazy_version

__getattr__ = lazy_version(__name__)
