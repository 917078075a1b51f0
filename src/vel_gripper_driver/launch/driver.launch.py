"""The driver alone, for real hardware: ``config/driver.yaml`` plus a few arguments.

    ros2 launch vel_gripper_driver driver.launch.py backend:=serial serial_port:=/dev/ttyACM0

The gripper with its simulation is ``vel_gripper_bringup``'s ``gripper.launch.py``.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "vel_gripper_driver"
BACKENDS = ["mock", "serial"]


def generate_launch_description():
    params_file = Path(get_package_share_directory(PACKAGE)) / "config" / "driver.yaml"
    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="/vel_gripper"),
            DeclareLaunchArgument("backend", default_value="serial", choices=BACKENDS),
            DeclareLaunchArgument("serial_port", default_value="/dev/ttyACM0"),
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
                    },
                ],
                output="screen",
                emulate_tty=True,
            ),
        ]
    )
