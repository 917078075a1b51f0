"""ament_python package vel_gripper_description; its version lives only in package.xml."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_description"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(),
    # The xacro is package data, so the generator finds it in a pip (editable) install
    # and in a colcon install alike; share/ gets a copy where ROS users look for it.
    package_data={PACKAGE: ["urdf/*.xacro"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/urdf", glob(f"{PACKAGE}/urdf/*.xacro")),
        (f"share/{PACKAGE}/rviz", glob("rviz/*.rviz")),
    ],
    install_requires=["vel_gripper_common", "vel_gripper_model", "xacro", "PyYAML"],
    zip_safe=False,
    description="URDF (xacro) of the VEL soft gripper from the model geometry, and RViz config.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["vel-gripper-urdf = vel_gripper_description.__main__:main"]},
)
