"""ament_python package vel_gripper_model; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_model"
HERE = Path(__file__).parent
VERSION = re.search(r"<version>([^<]+)</version>", (HERE / "package.xml").read_text()).group(1)

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["numpy", "scipy", "PyYAML"],
    # The demo's chart only; the model itself does not need it.
    extras_require={"demo": ["matplotlib"]},
    zip_safe=True,
    description="Energy-based bending model of a fold-based NinjaFlex pneumatic finger (no ROS).",
    license="Apache-2.0",
    python_requires=">=3.10",
)
