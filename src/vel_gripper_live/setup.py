"""ament_python package vel_gripper_live; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_live"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(),
    # The page (HTML and JS, no build step) ships inside the Python package.
    package_data={PACKAGE: ["web/*.html", "web/*.js", "web/*.css"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["vel_gripper_common", "foxglove-sdk==0.30.3", "websockets"],
    zip_safe=False,
    description="The VEL gripper live in a browser and in the Foxglove app.",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={"console_scripts": ["live = vel_gripper_live.__main__:main"]},
)
