"""The venv-only control_msgs and tf2_msgs subsets never shadow the distribution's in a ROS
workspace.

A user clones this repository into a workspace's src/ and runs colcon (or rosdep) there;
both search the whole tree, so the subset under interfaces/ must be ignored by them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SRC_PACKAGES = {p.name for p in (REPO / "src").iterdir() if (p / "package.xml").is_file()}


def test_colcon_discovers_the_src_packages_and_not_the_venv_only_subsets():
    discovery = pytest.importorskip("colcon_core.package_discovery")
    from colcon_core.package_identification import (  # noqa: PLC0415
        get_package_identification_extensions,
    )

    parser = argparse.ArgumentParser()
    discovery.add_package_discovery_arguments(parser)
    args = parser.parse_args(["--base-paths", str(REPO)])
    found = discovery.discover_packages(args, get_package_identification_extensions())
    names = {d.name for d in found}
    assert not {"control_msgs", "tf2_msgs"} & names
    assert names == SRC_PACKAGES
    assert "vel_gripper_interfaces" in names


def test_rosdep_style_discovery_skips_the_subset_too():
    packages = pytest.importorskip("catkin_pkg.packages")
    names = {pkg.name for pkg in packages.find_packages(str(REPO)).values()}
    assert names == SRC_PACKAGES


@pytest.mark.parametrize("package", ["control_msgs", "tf2_msgs"])
def test_the_subset_is_where_the_build_script_and_the_makefile_look(package):
    subset = REPO / "interfaces" / "venv_only" / package
    assert (subset / "package.xml").is_file()
    assert f"interfaces/venv_only/{package}" in (REPO / "tools/build_interfaces.sh").read_text()
    assert f"interfaces/venv_only/{package}" in (REPO / "Makefile").read_text()
