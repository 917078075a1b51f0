"""A separate process serving the built types: GripperCommand, Grasp and SetPressure echoes.

Started by test_interfaces_process.py: the types must load their type support in a fresh
interpreter and talk to another process over Fast DDS. Prints READY once serving; exits 0 on
SIGINT or SIGTERM.
"""

from __future__ import annotations

import sys

import rclpy
from control_msgs.action import GripperCommand
from rclpy.action import ActionServer
from rclpy.executors import SingleThreadedExecutor

from vel_gripper_common.process import run_node
from vel_gripper_interfaces.action import Grasp
from vel_gripper_interfaces.srv import SetPressure


def _gripper_cmd(handle):
    command = handle.request.command
    handle.publish_feedback(GripperCommand.Feedback(position=command.position / 2))
    handle.succeed()
    return GripperCommand.Result(
        position=command.position, effort=command.max_effort, reached_goal=True
    )


def _grasp(handle):
    handle.publish_feedback(Grasp.Feedback(pressure_kpa=30.0, phase="closing"))
    handle.succeed()
    return Grasp.Result(held=True, mode=handle.request.mode, free_folds=8)


def _set_pressure(request, response):
    response.success = True
    response.measured_kpa = request.pressure_kpa
    response.message = f"echo {request.pressure_kpa}"
    return response


def main() -> int:
    # The project's process rule (vel_gripper_common.process): with rclpy's own handler,
    # a SIGINT was once ignored for 20 s under CI load.
    def build():
        node = rclpy.create_node("interface_peer", namespace=sys.argv[1])
        ActionServer(node, GripperCommand, "gripper_cmd", _gripper_cmd)
        ActionServer(node, Grasp, "grasp", _grasp)
        node.create_service(SetPressure, "set_pressure", _set_pressure)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        return node, executor

    return run_node(build, on_ready=lambda: print("READY", flush=True))


if __name__ == "__main__":
    sys.exit(main())
