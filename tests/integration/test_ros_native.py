"""The ROS-native path as far as it runs here: colcon build, the install tree, the launch file.

``launch_ros`` is not installable from PyPI, so the launch file is only compiled
and its references checked; the install tree's executables are run for real.
"""

from __future__ import annotations

import ast
import py_compile
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from vel_gripper_driver.client import GripperClient
from vel_gripper_driver.launcher import DEFAULT_CONFIG, LaunchConfig

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("vel_gripper_model", "vel_gripper_driver", "vel_gripper_sim")
LAUNCH_FILE = REPO / "src" / "vel_gripper_driver" / "launch" / "gripper.launch.py"
COLCON = Path(sys.executable).parent / "colcon"
NAMESPACE = "/vel_gripper_colcon"


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("colcon")
    cmd = [str(COLCON), "--log-base", str(base / "log"), "build", "--base-paths", str(REPO / "src")]
    cmd += ["--build-base", str(base / "build"), "--install-base", str(base / "install")]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False, cwd=base)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return base / "install"


def test_install_tree_holds_every_file_the_launch_paths_reference(install):
    share = install / "vel_gripper_driver" / "share" / "vel_gripper_driver"
    assert (share / "launch" / "gripper.launch.py").is_file()
    config = LaunchConfig.load(share / "config" / "gripper.yaml")  # checks params_file exists
    for node in config.nodes:
        if node.params_file:
            assert node.params_file.is_relative_to(share)
        executable = install / node.module / "lib" / node.module / node.executable
        assert executable.is_file(), f"{node.name}: {executable} not installed"
    for pkg in PACKAGES:
        marker = install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg
        assert marker.is_file()
        assert (install / pkg / "share" / pkg / "package.xml").is_file()


def test_launch_file_compiles_and_names_real_files():
    py_compile.compile(str(LAUNCH_FILE), doraise=True)
    tree = ast.parse(LAUNCH_FILE.read_text())
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)}
    assert "gripper.yaml" in strings
    assert (DEFAULT_CONFIG.parent / "gripper.yaml").is_file()
    # Every launch argument the launcher script also offers.
    declared = {
        n.args[0].value
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "DeclareLaunchArgument"
    }
    assert declared == {"config", "namespace", "backend", "object", "mode"}
    config = yaml.safe_load(DEFAULT_CONFIG.read_text())
    assert {"driver", "sim"} <= set(config["nodes"])


def _answers(package: str, client: GripperClient) -> None:
    if package == "vel_gripper_driver":
        reply = client.trigger("recover", timeout_s=20.0)
        assert reply.success, reply.message
        assert client.wait_for(lambda s: s.mode is not None, 10.0, "mode").mode == "full"
    else:
        reply = client.trigger("reset", timeout_s=20.0)
        assert reply.success, reply.message
        client.wait_for(lambda s: s.joint_state_count > 2, 10.0, "joint_states")


@pytest.mark.parametrize(
    ("package", "executable"), [("vel_gripper_driver", "driver"), ("vel_gripper_sim", "sim")]
)
def test_installed_executable_starts_and_answers(install, package, executable):
    script = (
        f". {install}/setup.sh && exec {install}/{package}/lib/{package}/{executable} "
        f"--ros-args -r __ns:={NAMESPACE}"
    )
    proc = subprocess.Popen(
        ["sh", "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        with GripperClient(NAMESPACE) as client:
            _answers(package, client)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        output = proc.communicate(timeout=5)[0]
    assert f"vel_gripper_colcon.{executable}" in output


def test_installed_launcher_finds_its_config_through_the_ament_index(install):
    probe = "import vel_gripper_driver.launcher as l; print(l.DEFAULT_CONFIG)"
    out = subprocess.run(
        ["sh", "-c", f'. {install}/setup.sh && exec "{sys.executable}" -c "{probe}"'],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    config = Path(out.stdout.strip())
    assert config == install / "vel_gripper_driver" / "share" / "vel_gripper_driver" / "config" / (
        "gripper.yaml"
    )
    assert config.is_file()
