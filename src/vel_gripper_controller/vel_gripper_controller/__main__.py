"""``python -m vel_gripper_controller [--ros-args ...]``: run the controller node."""

import sys

from vel_gripper_controller.node import main

sys.exit(main())
