"""Reserve a ROS domain ID so that concurrent runs on one machine never share DDS traffic.

Like ``domain_coordinator`` (which ``ament_cmake_ros``'s ``run_test_isolated.py`` uses),
an ID in 1-100 is held by an exclusive ``flock`` on a file for as long as the process
lives; the kernel drops the lock when the process exits, however it exits. An explicit
``ROS_DOMAIN_ID`` in the environment wins, as upstream does: isolation is then the
caller's job.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

#: The IDs handed out: the range the Jazzy "About Domain ID" page recommends, minus 0.
DOMAIN_IDS = range(1, 101)
LOCK_DIR = Path(tempfile.gettempdir()) / "vel_gripper_domains"

_held: list[IO[bytes]] = []  # open lock files: closing one would release its ID


def reserve_domain_id() -> int:
    """A domain ID no other live process holds; held until this process exits."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % len(DOMAIN_IDS)
    for k in range(len(DOMAIN_IDS)):
        domain_id = DOMAIN_IDS[(start + k) % len(DOMAIN_IDS)]
        f = (LOCK_DIR / f"{domain_id}.lock").open("ab")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held.append(f)
        return domain_id
    raise RuntimeError(f"all ROS domain IDs {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1} are held")


def isolate_ros_domain() -> int:
    """Set ``ROS_DOMAIN_ID`` (unless inherited) and localhost-only discovery; return the ID."""
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(reserve_domain_id())
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return int(os.environ["ROS_DOMAIN_ID"])
