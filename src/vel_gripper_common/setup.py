"""ament_python package vel_gripper_common; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import setup

PACKAGE = "vel_gripper_common"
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
    install_requires=[],  # rclpy and rcl_interfaces come from ROS (package.xml)
    zip_safe=True,
    description="Shared names, QoS profiles, gripper mode and parameter specs for vel_gripper.",
    license="Apache-2.0",
    python_requires=">=3.10",
)
