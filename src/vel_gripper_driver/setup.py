"""ament_python package vel_gripper_driver; its version lives only in package.xml."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_driver"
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
    # launch, launch_ros and ament_index_python (driver.launch.py) come from ROS (package.xml),
    # and so does vel_gripper_interfaces (rosidl; make install builds it into the venv).
    install_requires=["vel_gripper_common", "pyserial"],
    zip_safe=True,
    description="ROS 2 driver for the two-mode VEL soft gripper (regulator and tendon lock HAL).",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            "driver = vel_gripper_driver.__main__:main",
        ]
    },
)
