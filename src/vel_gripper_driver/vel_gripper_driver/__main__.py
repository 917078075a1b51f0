"""``python -m vel_gripper_driver [--ros-args ...]``: run the driver node."""

import sys

from vel_gripper_driver.node import main

sys.exit(main())
