"""A topic's arrival times, counted in a process of its own (``load.py`` runs it).

``python benchmarks/_rate_counter.py TOPIC`` subscribes to the ``sensor_msgs/JointState``
TOPIC (sensor-data QoS), prints ``ready`` once the first message arrived, and records the
``time.monotonic()`` of every arrival (system-wide, so comparable with the parent's) until
its stdin closes; then prints them as one JSON list and exits.

Why a process: in the load generator's own process the counter shares one GIL with the
clients' executors and the setpoint stream, so at 500 Hz it missed messages the sim had
sent (measured: README, "Load"). A consumer of joint_states, a controller, is a process
of its own too.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from vel_gripper_common.spin import SpinThread


def main(topic: str) -> int:
    rclpy.init()
    spin = SpinThread()
    node = spin.node("load_rate_counter", start_parameter_services=False)
    arrivals: list[float] = []

    def on_message(_msg: JointState) -> None:
        arrivals.append(time.monotonic())
        if len(arrivals) == 1:
            print("ready", flush=True)

    node.create_subscription(JointState, topic, on_message, qos_profile_sensor_data)
    sys.stdin.read()  # until the parent closes it
    spin.close()
    rclpy.try_shutdown()
    print(json.dumps(arrivals), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
