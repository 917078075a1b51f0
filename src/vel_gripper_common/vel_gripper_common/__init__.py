"""vel_gripper_common: the vocabulary shared by the driver, the sim, the bring-up and the tests.

``names``, ``modes`` and ``units`` are plain Python; ``qos`` and ``parameters`` import rclpy.
"""

from importlib.metadata import version as _version

__version__ = _version("vel_gripper_common")
