"""The driver for real hardware: ``config/driver.yaml`` plus a few arguments, and the
gripper controller beside it, so that ``<namespace>/gripper_cmd`` exists whenever the
gripper does.

    ros2 launch vel_gripper_driver driver.launch.py backend:=serial serial_port:=/dev/ttyACM0
    ros2 launch vel_gripper_driver driver.launch.py controller:=false   # the driver alone
    ros2 launch vel_gripper_driver driver.launch.py autostart:=false    # left unconfigured

The controller lives in ``vel_gripper_controller``, which needs the model (numpy, scipy);
the driver must not, so the controller is not a declared dependency: it is started when it
is installed, and a log line says so when it is not. The gripper with its simulation is
``vel_gripper_bringup``'s ``gripper.launch.py``.

The driver is a managed node: ``autostart`` (default true) brings it to active on its
own; false leaves it unconfigured for a lifecycle manager (``<namespace>/driver/change_state``).
"""

from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

PACKAGE = "vel_gripper_driver"
CONTROLLER_PACKAGE = "vel_gripper_controller"
BACKENDS = ["mock", "serial"]


def _controller(context):
    if LaunchConfiguration("controller").perform(context) != "true":
        return []
    try:
        get_package_share_directory(CONTROLLER_PACKAGE)
    except PackageNotFoundError:
        return [LogInfo(msg=f"{CONTROLLER_PACKAGE} is not installed: no gripper_cmd action")]
    return [
        Node(
            package=CONTROLLER_PACKAGE,
            executable="controller",
            name="controller",
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            emulate_tty=True,
        )
    ]


def generate_launch_description():
    params_file = Path(get_package_share_directory(PACKAGE)) / "config" / "driver.yaml"
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="/vel_gripper"),
            DeclareLaunchArgument("backend", default_value="serial", choices=BACKENDS),
            DeclareLaunchArgument("serial_port", default_value="/dev/ttyACM0"),
            DeclareLaunchArgument("controller", default_value="true", choices=["true", "false"]),
            DeclareLaunchArgument("autostart", default_value="true", choices=["true", "false"]),
            Node(
                package=PACKAGE,
                executable="driver",
                name="driver",
                namespace=LaunchConfiguration("namespace"),
                parameters=[
                    str(params_file),
                    {
                        "backend": LaunchConfiguration("backend"),
                        "serial_port": LaunchConfiguration("serial_port"),
                        "autostart": ParameterValue(
                            LaunchConfiguration("autostart"), value_type=bool
                        ),
                    },
                ],
                output="screen",
                emulate_tty=True,
            ),
            OpaqueFunction(function=_controller),
        ]
    )
