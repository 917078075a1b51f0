"""Every package declares what it imports (package.xml and setup.py), and imports run one way."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "setup.py").is_file())

#: Imported module -> (package.xml key, pip requirement); None where there is none.
THIRD_PARTY = {
    "yaml": ("python3-yaml", "PyYAML"),
    "numpy": ("python3-numpy", "numpy"),
    "scipy": ("python3-scipy", "scipy"),
    "matplotlib": ("python3-matplotlib", "matplotlib"),
    "serial": ("python3-serial", "pyserial"),
    "pymunk": (None, "pymunk"),  # no rosdep key: pip only (see package.xml comment)
    "rosbags": (None, "rosbags"),  # the same
    "numba": (None, "numba"),  # the quasi-static kernels; pip only, pinned in requirements.txt
    "xacro": ("xacro", "xacro"),  # a ROS package on a full install, a PyPI one here
    # vel_gripper_fe: pip only (no rosdep keys; see its package.xml comment).
    "felupe": (None, "felupe==11.3.0"),
    "tensortrax": (None, "tensortrax==0.29.0"),
    "gmsh": (None, "gmsh==4.15.2"),
    "distributed": (None, "distributed"),
    "tqdm": (None, "tqdm"),
    "pypardiso": (None, "pypardiso==0.4.7"),  # optional (extra "pardiso"): a faster solver
    # vel_gripper_live: foxglove-sdk is pip only (no rosdep key; see its package.xml comment).
    "foxglove": (None, "foxglove-sdk==0.30.3"),
    "websockets": ("python3-websockets", "websockets"),
}
#: Optional imports (imported lazily, a setup.py extra; package.xml says so in a comment).
OPTIONAL = {("vel_gripper_model", "matplotlib"), ("vel_gripper_fe", "pypardiso")}
#: ROS packages: declared in package.xml; pip gets them from the ros-jazzy-* wheels or ROS.
ROS = {
    "rclpy", "rcl_interfaces", "std_msgs", "std_srvs", "sensor_msgs", "geometry_msgs",
    "diagnostic_msgs", "visualization_msgs", "rosgraph_msgs", "builtin_interfaces",
    "lifecycle_msgs", "launch", "launch_ros", "ament_index_python", "control_msgs",
    "action_msgs", "tf2_msgs",
    "vel_gripper_interfaces",  # ament_cmake (rosidl): built into the venv, not pip-installable
}  # fmt: skip
#: Which first-party packages each may import (the one-way rule).
MAY_IMPORT = {
    "vel_gripper_common": set(),
    "vel_gripper_model": set(),
    "vel_gripper_driver": {"vel_gripper_common"},
    "vel_gripper_sim": {"vel_gripper_common", "vel_gripper_model"},
    "vel_gripper_controller": {"vel_gripper_common", "vel_gripper_model"},
    "vel_gripper_description": {"vel_gripper_common", "vel_gripper_model"},
    "vel_gripper_bringup": {
        "vel_gripper_common", "vel_gripper_model", "vel_gripper_driver", "vel_gripper_sim",
        "vel_gripper_controller", "vel_gripper_description", "vel_gripper_live",
    },
    # The FE twin: the model only; nothing but benchmarks, tests and the bring-up CLI use it.
    "vel_gripper_fe": {"vel_gripper_model"},
    # The live view: the topics' names and QoS only; it reads the messages, not the sim.
    "vel_gripper_live": {"vel_gripper_common"},
}  # fmt: skip


def imported_roots(package: str) -> set[str]:
    roots = set()
    for path in (SRC / package).rglob("*.py"):
        if path.name == "setup.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                roots |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                roots.add(node.module.split(".")[0])
    return roots - set(sys.stdlib_module_names) - {package}


def package_xml_keys(package: str) -> set[str]:
    text = (SRC / package / "package.xml").read_text()
    return set(re.findall(r"<(?:exec_|build_)?depend>([^<]+)</", text))


def install_requires(package: str) -> set[str]:
    """install_requires plus every extras_require list (an optional import is declared too)."""
    tree = ast.parse((SRC / package / "setup.py").read_text())
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "install_requires":
            found |= {elt.value for elt in node.value.elts}
        if isinstance(node, ast.keyword) and node.arg == "extras_require":
            found |= {elt.value for lst in node.value.values for elt in lst.elts}
    return found


def test_every_package_is_found():
    assert set(PACKAGES) == set(MAY_IMPORT)


@pytest.mark.parametrize("package", PACKAGES)
def test_imports_are_declared_in_package_xml_and_setup_py(package):
    roots = imported_roots(package)
    unknown = roots - set(THIRD_PARTY) - ROS - set(MAY_IMPORT)
    assert not unknown, f"{package} imports modules this test does not know: {unknown}"
    xml, pip = package_xml_keys(package), install_requires(package)
    for root in sorted(roots):
        if root in ROS:
            assert root in xml, f"{package}: imports {root}, not in package.xml"
        elif root in THIRD_PARTY:
            key, requirement = THIRD_PARTY[root]
            optional = (package, root) in OPTIONAL
            assert key is None or optional or key in xml, f"{package}: no {key} in package.xml"
            assert requirement in pip, f"{package}: imports {root}, no {requirement} in setup.py"
        else:
            assert root in xml, f"{package}: imports {root}, not in package.xml"
            assert root in pip, f"{package}: imports {root}, not in setup.py install_requires"


@pytest.mark.parametrize("package", PACKAGES)
def test_first_party_imports_run_one_way(package):
    first_party = imported_roots(package) & set(MAY_IMPORT)
    assert first_party <= MAY_IMPORT[package], (
        f"{package} imports {sorted(first_party - MAY_IMPORT[package])}"
    )


def test_nothing_but_the_bringup_imports_the_fe_twin():
    for package in PACKAGES:
        if package not in {"vel_gripper_fe", "vel_gripper_bringup"}:
            assert "vel_gripper_fe" not in imported_roots(package), package


def test_the_driver_needs_no_numerics():
    assert not imported_roots("vel_gripper_driver") & {"numpy", "scipy", "vel_gripper_model"}
