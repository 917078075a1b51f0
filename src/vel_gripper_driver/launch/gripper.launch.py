"""ros2 launch equivalent of ``vel-gripper launch``: the driver and the sim from one YAML.

    ros2 launch vel_gripper_driver gripper.launch.py backend:=sim object:=cylinder mode:=tip

Arguments: ``config`` (default: the installed ``config/gripper.yaml``),
``namespace`` (default: the config's), ``backend`` (sim | serial), ``object``
(the sim's object spec, "" keeps the config's) and ``mode`` (full | tip, set
through the driver's ``set_tip_mode`` service once the driver is up).

Needs launch_ros, i.e. a full ROS 2 Jazzy install (apt or the docker image);
the pip install uses ``vel_gripper_driver.launcher`` instead, from the same YAML.
"""

from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction, TimerAction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "vel_gripper_driver"
#: Delay before the mode request; `ros2 service call` then waits for the service itself.
MODE_REQUEST_DELAY_S = 2.0


def _nodes(context):
    share = Path(get_package_share_directory(PACKAGE))
    config_arg = LaunchConfiguration("config").perform(context)
    config_path = Path(config_arg) if config_arg else share / "config" / "gripper.yaml"
    config = yaml.safe_load(config_path.read_text())
    namespace = LaunchConfiguration("namespace").perform(context) or config["namespace"]
    overrides = {"driver": {"backend": LaunchConfiguration("backend").perform(context)}}
    sim_object = LaunchConfiguration("object").perform(context)
    if sim_object:
        overrides["sim"] = {"object": sim_object}

    actions = []
    for name, spec in config["nodes"].items():
        if not spec.get("enabled", True):
            continue
        parameters = []
        if spec.get("params_file"):
            parameters.append(str(config_path.parent / spec["params_file"]))
        parameters.append({**(spec.get("parameters") or {}), **overrides.get(name, {})})
        actions.append(
            Node(
                package=spec["module"],
                executable=spec.get("executable", name),
                name=name,
                namespace=namespace,
                parameters=parameters,
                output="screen",
                emulate_tty=True,
            )
        )
    tip = LaunchConfiguration("mode").perform(context) == "tip"
    request = "{data: true}" if tip else "{data: false}"
    actions.append(
        TimerAction(
            period=MODE_REQUEST_DELAY_S,
            actions=[
                ExecuteProcess(
                    cmd=[
                        "ros2",
                        "service",
                        "call",
                        f"{namespace}/set_tip_mode",
                        "std_srvs/srv/SetBool",
                        request,
                    ],
                    output="screen",
                )
            ],
        )
    )
    return actions


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument("config", default_value="", description="launch YAML"),
            DeclareLaunchArgument("namespace", default_value="", description="namespace"),
            DeclareLaunchArgument("backend", default_value="sim", choices=["sim", "serial"]),
            DeclareLaunchArgument("object", default_value="", description="sim object spec"),
            DeclareLaunchArgument("mode", default_value="full", choices=["full", "tip"]),
            OpaqueFunction(function=_nodes),
        ]
    )
