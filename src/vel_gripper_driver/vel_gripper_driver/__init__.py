"""vel_gripper_driver."""

from vel_gripper_common import lazy_version

__getattr__ = lazy_version(__name__)
