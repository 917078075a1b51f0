"""``python -m vel_gripper_bringup.launcher``: the same as ``vel-gripper launch``."""

from vel_gripper_bringup.launcher.options import main

raise SystemExit(main())
