"""The live benchmark's baseline: a bare rclpy subscriber to the topics the live node hears
most (joint states at 100 Hz, markers at 10 Hz), in a process of its own.

``python benchmarks/_live_bare.py NAMESPACE`` prints ``ready`` at the first joint state,
records each one's age on arrival (ms: the wall clock minus its header stamp, which the
benchmark's publisher sets from the wall clock) until its stdin closes, then prints them
as one JSON list.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from vel_gripper_common import names, qos
from vel_gripper_common.spin import SpinThread


def main(namespace: str) -> int:
    rclpy.init()
    spin = SpinThread()
    node = spin.node("live_bare", namespace=namespace, start_parameter_services=False)
    ages_ms: list[float] = []

    def on_joints(msg: JointState) -> None:
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        ages_ms.append((time.time_ns() - stamp_ns) / 1e6)
        if len(ages_ms) == 1:
            print("ready", flush=True)

    node.create_subscription(JointState, names.JOINT_STATES_TOPIC, on_joints, qos.SENSOR_STREAM)
    node.create_subscription(MarkerArray, names.MARKERS_TOPIC, lambda _m: None, qos.DIAGNOSTICS)
    sys.stdin.read()  # until the parent closes it
    spin.close()
    print(json.dumps(ages_ms), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
