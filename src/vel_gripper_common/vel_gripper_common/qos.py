"""QoS profiles, one per kind of stream (see the ROS API table in the README).

- state streams (pressure, joint states, object pose, wrench): sensor data, best effort;
  a subscriber with the default RELIABLE profile does not match them;
- latched status (mode): reliable, transient local, depth 1 (nav2's ``amcl_pose`` pattern);
- commands (``pressure_setpoint``): reliable, depth 10 (publishers); the driver subscribes
  with depth 1 (:data:`LATEST_COMMAND`): only the newest setpoint matters, and under a
  flood the reader keeps just that one instead of queueing a backlog;
- diagnostics and markers: reliable, depth 10, as ``diagnostic_updater`` does;
- ``/tf``: reliable, volatile, depth 100, tf2_ros's ``DynamicBroadcasterQoS`` (so every
  ``tf2_ros`` listener and RViz match it).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

SENSOR_STREAM: QoSProfile = qos_profile_sensor_data
LATCHED_STATE = QoSProfile(
    depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE
)
COMMAND_STREAM = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
LATEST_COMMAND = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
DIAGNOSTICS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
TF = QoSProfile(
    depth=100, durability=DurabilityPolicy.VOLATILE, reliability=ReliabilityPolicy.RELIABLE
)
