#!/usr/bin/env bash
# Source ROS 2 and the workspace, then run the command (default: the gripper launch).
set -euo pipefail
source /opt/ros/jazzy/setup.bash
source /ws/install/setup.bash
exec "$@"
