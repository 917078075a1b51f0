"""``python -m vel_gripper_sim [--ros-args ...]``: run the sim node."""

import sys

from vel_gripper_sim.node import main

sys.exit(main())
