"""ament_python package vel_gripper_controller; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import setup

PACKAGE = "vel_gripper_controller"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=[PACKAGE],
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    # rclpy, the message packages, control_msgs and vel_gripper_interfaces come from ROS
    # (package.xml); in the venv from the ros-jazzy-* wheels and tools/build_interfaces.sh.
    install_requires=["vel_gripper_common", "vel_gripper_model"],
    zip_safe=True,
    description="GripperCommand, ParallelGripperCommand and Grasp action servers for vel_gripper.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["controller = vel_gripper_controller.__main__:main"]},
)
