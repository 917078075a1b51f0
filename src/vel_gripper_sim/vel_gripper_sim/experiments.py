"""Deprecated: ``python -m vel_gripper_sim.experiments`` is ``python -m vel_gripper_sim.lab``.

The experiments moved to :mod:`vel_gripper_sim.lab` (the runtime never imports the lab);
this module keeps only the old command line, and says where it went.
"""

import sys
import warnings

if __name__ == "__main__":
    from vel_gripper_sim.lab.cli import main

    warnings.warn(
        "python -m vel_gripper_sim.experiments is deprecated: use python -m vel_gripper_sim.lab",
        DeprecationWarning,
        stacklevel=1,
    )
    sys.exit(main())
