"""ament_python package vel_gripper_sim; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_sim"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=[
        "vel_gripper_common",
        "vel_gripper_model",
        "pymunk",
        "numba",
        "numpy",
        "scipy",
        "PyYAML",
        "matplotlib",
    ],
    zip_safe=True,
    description="Planar pymunk simulation of the two-mode VEL soft gripper and its ROS 2 node.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["sim = vel_gripper_sim.__main__:main"]},
)
