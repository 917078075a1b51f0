"""``python -m vel_gripper_sim.lab``: the lab's CLI (:func:`vel_gripper_sim.lab.cli.main`)."""

import sys

from vel_gripper_sim.lab.cli import main

if __name__ == "__main__":
    sys.exit(main())
