"""``python -m vel_gripper_live [--ros-args ...]``, and the console script: the live node."""

import sys

from vel_gripper_common.process import catch_stop_signals

# First, before the heavy imports: a SIGTERM during them exits 0 (vel_gripper_common.process).
catch_stop_signals()


def main() -> int:
    from vel_gripper_live.node import main as node_main  # noqa: PLC0415 - after the catcher

    return node_main()


if __name__ == "__main__":
    sys.exit(main())
