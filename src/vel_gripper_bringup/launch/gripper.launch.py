"""ros2 launch front end of ``vel-gripper launch``: the driver and the sim from one YAML.

    ros2 launch vel_gripper_bringup gripper.launch.py backend:=mock object:=plate_22g mode:=tip

The arguments are the launcher's (``vel_gripper_bringup.launcher.ARGUMENTS``: config,
namespace, domain_id, backend, object, mode, disable, set), and the YAML is read by the
launcher's own loader, so a misspelt key or a bad value is refused by both front ends
alike. Readiness is the launcher's job; here ``ros2 service call`` waits for the
driver's service itself, so the mode request needs no fixed delay.

Needs launch_ros, i.e. a full ROS 2 Jazzy install (apt or the docker image); a pip
install uses ``vel-gripper launch`` instead.
"""

from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    OpaqueFunction,
    SetEnvironmentVariable,
)
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from vel_gripper_bringup.launcher import ARGUMENTS, config_from_options
from vel_gripper_common.names import SET_TIP_MODE_SERVICE, service_path


def _actions(context):
    options = {arg.name: LaunchConfiguration(arg.name).perform(context) for arg in ARGUMENTS}
    config = config_from_options(options)
    actions = []
    if config.ros_domain_id is not None:
        actions.append(SetEnvironmentVariable("ROS_DOMAIN_ID", str(config.ros_domain_id)))
    for spec in config.nodes:
        if not spec.enabled:
            continue
        parameters = [str(spec.params_file)] if spec.params_file else []
        actions.append(
            Node(
                package=spec.module,
                executable=spec.executable,
                name=spec.name,
                namespace=config.namespace,
                parameters=[*parameters, spec.parameters],
                output="screen",
                emulate_tty=True,
            )
        )
    if options["mode"]:
        request = f"{{data: {'true' if options['mode'] == 'tip' else 'false'}}}"
        service = service_path(config.namespace, SET_TIP_MODE_SERVICE)
        actions.append(
            ExecuteProcess(
                cmd=["ros2", "service", "call", service, "std_srvs/srv/SetBool", request],
                output="screen",
            )
        )
    return actions


def generate_launch_description():
    arguments = [
        DeclareLaunchArgument(arg.name, default_value="", description=arg.help, choices=arg.choices)
        for arg in ARGUMENTS
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_actions)])
