"""``python -m vel_gripper_bringup``: the ``vel-gripper`` CLI."""

from vel_gripper_bringup.cli import main

raise SystemExit(main())
