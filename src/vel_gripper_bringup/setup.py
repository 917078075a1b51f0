"""ament_python package vel_gripper_bringup; its version lives only in package.xml."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_bringup"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    # launch, launch_ros and ament_index_python come from ROS (package.xml): the
    # launch file needs them, the pip-installed launcher and CLI do not.
    install_requires=[
        "vel_gripper_common",
        "vel_gripper_model",
        "vel_gripper_driver",
        "vel_gripper_sim",
        "vel_gripper_controller",
        "vel_gripper_description",
        "vel_gripper_live",
        "PyYAML",
        "matplotlib",
        "rosbags",
    ],
    zip_safe=True,
    description="Bring-up of the VEL soft gripper: launcher, CLI, client, grasp and demo.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "vel-gripper = vel_gripper_bringup.__main__:main",
        ]
    },
)
