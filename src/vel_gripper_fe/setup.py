"""ament_python package vel_gripper_fe; its version lives only in package.xml."""

import re
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "vel_gripper_fe"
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
    # felupe 11.3 needs tensortrax 0.29 (12.x needs tensortrax >= 0.30; see README).
    install_requires=[
        "numpy",
        "scipy",
        "PyYAML",
        "felupe==11.3.0",
        "tensortrax==0.29.0",
        "gmsh==4.15.2",
        "distributed",
        "tqdm",
        "vel_gripper_model",
    ],
    # MKL PARDISO through pypardiso: 5-10x faster at 50k+ DOFs, but about 900 MB of Intel
    # runtime wheels, so optional (SolverOptions.linear_solver="auto" uses it when present).
    extras_require={"pardiso": ["pypardiso==0.4.7"]},
    zip_safe=True,
    entry_points={"console_scripts": ["vel-gripper-fe-calibrate = vel_gripper_fe.calibrate:main"]},
    description="Finite-element twin of the fold finger (felupe; no ROS).",
    license="Apache-2.0",
    python_requires=">=3.10",
)
