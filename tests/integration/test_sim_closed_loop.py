"""Closed loop over DDS: the driver (sim backend) and the sim node as real processes.

The driver's ``pressure`` and ``mode`` drive the sim; the sim's joint_states
must show the model's bending, with the locked folds straight in tip mode.
"""

import os
import threading
import time
from dataclasses import replace

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from vel_gripper_driver.client import GripperClient
from vel_gripper_driver.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_model import FingerModel

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]

SETTLE_TIMEOUT_S = 20.0
MODEL = FingerModel()


def test_driver_pressure_and_tip_mode_drive_the_sim(context):
    config = LaunchConfig.load(DEFAULT_CONFIG, ["sim.gravity_m_s2=0.0", "sim.opening_m=0.25"])
    config = replace(config, namespace=f"/closed_loop_{os.getpid()}")
    with Launch(config) as launch, GripperClient(config.namespace) as client:
        assert launch.dead() == []
        probe = rclpy.create_node("closed_loop_probe", namespace=config.namespace, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        latest: dict[str, JointState] = {}
        probe.create_subscription(
            JointState, "joint_states", lambda m: latest.update(js=m), qos_profile_sensor_data
        )
        spin = threading.Thread(target=executor.spin, daemon=True)
        spin.start()
        try:
            reply = client.set_tip_mode(True)
            assert reply.success, reply.message
            client.set_pressure_kpa(80.0)
            locked = MODEL.geometry.n_folds - 3
            target = float(MODEL.angle(80e3, locked))

            def bent() -> bool:
                js = latest.get("js")
                return js is not None and abs(sum(js.position[:10]) - target) < 0.02 * target

            deadline = time.monotonic() + SETTLE_TIMEOUT_S
            while time.monotonic() < deadline and not bent():
                time.sleep(0.05)
            js = latest["js"]
            assert bent(), f"bend {sum(js.position[:10]):.4f} rad, model {target:.4f} rad"
            assert max(abs(x) for x in js.position[:locked]) < 1e-3
        finally:
            executor.shutdown()
            spin.join(timeout=5.0)
            probe.destroy_node()
