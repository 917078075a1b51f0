"""Bring-up without ``ros2 launch``: the driver, the sim and the controller as processes.

``launch_ros`` is not installable from PyPI, so this is the launcher for pip
installs (``docker/`` and ``launch/`` hold the ``ros2 launch`` equivalent). It

- reads one YAML config (``config/gripper.yaml``): namespace, ROS domain,
  readiness timeout, and per node its module, parameters file, parameter
  overrides and what "ready" means (services, topics, action servers, a first message,
  a managed node's lifecycle state);
  optionally ``grippers:`` (or ``--gripper NAME``, repeated): the nodes once per gripper,
  each in its own namespace with its own TF frame prefix and sim clock topic
  (:meth:`LaunchConfig.gripper_configs`), all under one readiness wait and one teardown;
- starts each node as ``python -m <module> --ros-args ...`` in its own
  process group, prefixing its output with ``[name]``;
- waits until every node is ready, or fails naming exactly what is missing;
- forwards SIGINT and SIGTERM, tears everything down (SIGINT to every node at once,
  then SIGTERM, then SIGKILL, each after a timeout), and exits non-zero if a node died
  unexpectedly, saying which;
- ties each child to its own life (``PR_SET_PDEATHSIG``: a SIGKILLed launcher leaves no
  orphans) and counts a node ready only while the child runs and the node of that name
  on the graph is the child's (not a stale one's; :mod:`vel_gripper_common.graph`).
"""

from vel_gripper_bringup.launcher.board import (
    BOARD_HELP,
    BOARDS,
    add_board_argument,
    board_for,
    board_overrides,
)
from vel_gripper_bringup.launcher.config import (
    ACTION_SERVICES,
    AUTOSTART,
    DEFAULT_CONFIG,
    GRIPPER_CLOCK_TOPIC,
    LIFECYCLE_READY,
    READY_TIMEOUT_S,
    UNCONFIGURED,
    GripperSpec,
    LaunchConfig,
    LaunchError,
    NodeSpec,
    Readiness,
    package_share,
    resolve_path,
)
from vel_gripper_bringup.launcher.options import (
    ARGUMENTS,
    Argument,
    add_arguments,
    config_from_args,
    config_from_options,
    main,
)
from vel_gripper_bringup.launcher.readiness import (
    CHILD,
    HEARD_FROM,
    LIFECYCLE,
    POLL_S,
    Expectation,
    GraphProbe,
    expectations,
    open_probe,
)
from vel_gripper_bringup.launcher.supervisor import (
    STOP_TIMEOUT_S,
    Launch,
    NodeProcess,
    run,
)

__all__ = [
    "ACTION_SERVICES",
    "ARGUMENTS",
    "AUTOSTART",
    "BOARDS",
    "BOARD_HELP",
    "CHILD",
    "DEFAULT_CONFIG",
    "GRIPPER_CLOCK_TOPIC",
    "HEARD_FROM",
    "LIFECYCLE",
    "LIFECYCLE_READY",
    "POLL_S",
    "READY_TIMEOUT_S",
    "STOP_TIMEOUT_S",
    "UNCONFIGURED",
    "Argument",
    "Expectation",
    "GraphProbe",
    "GripperSpec",
    "Launch",
    "LaunchConfig",
    "LaunchError",
    "NodeProcess",
    "NodeSpec",
    "Readiness",
    "add_arguments",
    "add_board_argument",
    "board_for",
    "board_overrides",
    "config_from_args",
    "config_from_options",
    "expectations",
    "main",
    "open_probe",
    "package_share",
    "resolve_path",
    "run",
]
