"""The ROS-native path as far as it runs here: colcon build, the install tree, the launch file.

``launch_ros`` is not installable from PyPI, so the launch file is only compiled
and its references checked; the install tree's executables are run for real. Neither
are robot_state_publisher and RViz: the URDF the launch file hands the former is rendered
from the install tree here, and the RViz config it opens is checked to be installed and
to name the topics and frames the nodes use, but neither program runs.
"""

from __future__ import annotations

import argparse
import ast
import py_compile
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.launcher import ARGUMENTS, DEFAULT_CONFIG, LaunchConfig, add_arguments

#: The colcon build of the install tree: a bound on a hang, not a speed check. About 60 s
#: alone; it outlasted 120 s on a fresh-clone run beside `make bench`, and 300 s beside
#: `make bench`, a second CI run and two interface builds (load average 13).
COLCON_BUILD_TIMEOUT_S = 900
PROBE_TIMEOUT_S = 60  # one python -c from the install tree
#: Per test: the build (charged to the first test that needs it) plus the test itself.
pytestmark = [pytest.mark.integration, pytest.mark.timeout(COLCON_BUILD_TIMEOUT_S + 120)]

REPO = Path(__file__).resolve().parents[2]
PACKAGES = (
    "vel_gripper_common",
    "vel_gripper_model",
    "vel_gripper_driver",
    "vel_gripper_sim",
    "vel_gripper_controller",
    "vel_gripper_description",
    "vel_gripper_bringup",
    "vel_gripper_live",
    "vel_gripper_interfaces",
)
LAUNCH_FILE = REPO / "src" / "vel_gripper_bringup" / "launch" / "gripper.launch.py"
DRIVER_LAUNCH_FILE = REPO / "src" / "vel_gripper_driver" / "launch" / "driver.launch.py"
VENV = Path(sys.prefix)
#: Runs colcon with the PyPI-wheel fixes the rosidl package needs (AMENT_PREFIX_PATH, CMake args).
BUILD_SCRIPT = REPO / "tools" / "build_interfaces.sh"
#: In the PyPI-wheel venv: colcon through BUILD_SCRIPT; on a full ROS install (the Docker
#: image) plain colcon, as a user would run it.
WHEEL_VENV = (VENV / "share" / "rosidl_default_generators").is_dir() and BUILD_SCRIPT.is_file()
NAMESPACE = "/vel_gripper_colcon"


@pytest.fixture(scope="module")
def install(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("colcon")
    cmd = ["bash", str(BUILD_SCRIPT), "--colcon", str(VENV)] if WHEEL_VENV else ["colcon"]
    cmd += ["--log-base", str(base / "log"), "build", "--base-paths", str(REPO / "src")]
    cmd += ["--build-base", str(base / "build"), "--install-base", str(base / "install")]
    out = subprocess.run(
        cmd, capture_output=True, text=True, timeout=COLCON_BUILD_TIMEOUT_S, check=False, cwd=base
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return base / "install"


def test_install_tree_holds_every_file_the_launch_paths_reference(install, monkeypatch):
    share = install / "vel_gripper_bringup" / "share" / "vel_gripper_bringup"
    assert (share / "launch" / "gripper.launch.py").is_file()
    driver_share = install / "vel_gripper_driver" / "share" / "vel_gripper_driver"
    assert (driver_share / "launch" / "driver.launch.py").is_file()
    assert (driver_share / "config" / "driver.yaml").is_file()
    config = LaunchConfig.load(share / "config" / "gripper.yaml")  # checks params_file exists
    assert any(node.params_file for node in config.nodes)
    for node in config.nodes:
        executable = install / node.module / "lib" / node.module / node.executable
        assert executable.is_file(), f"{node.name}: {executable} not installed"
    for pkg in PACKAGES:
        marker = install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg
        assert marker.is_file()
        assert (install / pkg / "share" / pkg / "package.xml").is_file()


def run_from_install(install: Path, probe: str) -> str:
    """``python -c probe`` with the install tree sourced (as a colcon user runs it); its
    stdout. Fails with the probe's stderr."""
    out = subprocess.run(
        ["sh", "-c", f'. {install}/setup.sh && exec "{sys.executable}" -c "{probe}"'],
        capture_output=True,
        text=True,
        timeout=PROBE_TIMEOUT_S,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.strip()


def test_install_tree_holds_the_interface_package_and_it_loads_from_there(install):
    prefix = install / "vel_gripper_interfaces"
    share = prefix / "share" / "vel_gripper_interfaces"
    for rel in ("msg/GripperStatus.msg", "srv/SetPressure.srv", "srv/SetEffectiveLength.srv"):
        assert (share / rel).is_file(), rel
    assert (share / "action" / "Grasp.action").is_file()
    assert (prefix / "lib" / "libvel_gripper_interfaces__rosidl_typesupport_c.so").is_file()
    # From the install tree, not the venv's copy: its module path and its type support.
    probe = (
        "import vel_gripper_interfaces.msg as m, rclpy.serialization as s; "
        "msg = m.GripperStatus(mode='tip', faults=['leak']); "
        "assert s.deserialize_message(s.serialize_message(msg), m.GripperStatus) == msg; "
        "print(m.__file__)"
    )
    assert Path(run_from_install(install, probe)).is_relative_to(prefix)


def _description_arguments(path: Path) -> set[str]:
    """The names in the launch file's DESCRIPTION_ARGUMENTS table (its own, ROS-only ones)."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == (
            "DESCRIPTION_ARGUMENTS"
        ):
            return {row[0] for row in ast.literal_eval(node.value)}
    return set()


def _declared_launch_arguments(path: Path) -> set[str]:
    """Names of the DeclareLaunchArgument calls, or of ARGUMENTS if declared from the table."""
    tree = ast.parse(path.read_text())
    calls = [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "DeclareLaunchArgument"
    ]
    literal = {c.args[0].value for c in calls if isinstance(c.args[0], ast.Constant)}
    from_table = any(isinstance(c.args[0], ast.Attribute) for c in calls)
    return literal | ({a.name for a in ARGUMENTS} if from_table else set())


def test_launch_file_and_launcher_offer_the_same_arguments():
    py_compile.compile(str(LAUNCH_FILE), doraise=True)
    py_compile.compile(str(DRIVER_LAUNCH_FILE), doraise=True)
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    launcher_options = {a.dest for a in parser._actions if a.dest not in ("help", "no_sim")}
    # The launcher's table, plus robot_state_publisher's and RViz's switches, which the pip
    # launcher cannot offer (neither program is on PyPI).
    assert _description_arguments(LAUNCH_FILE) == {"description", "geometry", "rviz"}
    declared = _declared_launch_arguments(LAUNCH_FILE) | _description_arguments(LAUNCH_FILE)
    assert declared == launcher_options | {"description", "geometry", "rviz"}
    assert "ARGUMENTS" in LAUNCH_FILE.read_text()  # declared from the launcher's own table
    config = yaml.safe_load(DEFAULT_CONFIG.read_text())
    assert {"driver", "sim"} <= set(config["nodes"])


def test_the_driver_launch_file_passes_autostart_to_the_driver_as_a_bool():
    """No launch_ros here to run it: the argument is declared and reaches the node's
    parameters typed (a bare LaunchConfiguration would be the string 'false')."""
    assert {"namespace", "backend", "serial_port", "controller", "autostart"} == (
        _declared_launch_arguments(DRIVER_LAUNCH_FILE)
    )
    tree = ast.parse(DRIVER_LAUNCH_FILE.read_text())
    passed = [
        n.values[n.keys.index(k)]
        for n in ast.walk(tree)
        if isinstance(n, ast.Dict)
        for k in n.keys
        if isinstance(k, ast.Constant) and k.value == "autostart"
    ]
    assert len(passed) == 1
    value = passed[0]
    assert isinstance(value, ast.Call) and value.func.id == "ParameterValue"
    assert {kw.arg: kw.value.id for kw in value.keywords} == {"value_type": "bool"}


def test_the_launch_file_starts_what_the_description_package_ships():
    text = LAUNCH_FILE.read_text()
    for reference in ('"robot_state_publisher"', '"rviz2"', '("rviz", "gripper.rviz")'):
        assert reference in text
    description = REPO / "src" / "vel_gripper_description"
    assert (description / "rviz" / "gripper.rviz").is_file()
    rviz = yaml.safe_load((description / "rviz" / "gripper.rviz").read_text())
    displays = {d["Class"]: d for d in rviz["Visualization Manager"]["Displays"]}
    assert rviz["Visualization Manager"]["Global Options"]["Fixed Frame"] == "world"
    assert "rviz_default_plugins/TF" in displays
    model = displays["rviz_default_plugins/RobotModel"]["Description Topic"]
    assert model["Value"] == "/vel_gripper/robot_description"  # robot_state_publisher's, in ns
    assert model["Durability Policy"] == "Transient Local"
    markers = displays["rviz_default_plugins/MarkerArray"]["Topic"]
    assert markers["Value"] == "/vel_gripper/markers"
    assert markers["Reliability Policy"] == "Reliable"  # qos.DIAGNOSTICS
    pose = displays["rviz_default_plugins/Pose"]["Topic"]
    assert pose["Value"] == "/vel_gripper/object_pose"
    assert pose["Reliability Policy"] == "Best Effort"  # qos.SENSOR_STREAM


def test_installed_description_renders_the_urdf_from_the_install_tree(install):
    share = install / "vel_gripper_description" / "share" / "vel_gripper_description"
    assert (share / "rviz" / "gripper.rviz").is_file()
    assert (share / "urdf" / "vel_gripper.urdf.xacro").is_file()
    probe = (
        "import vel_gripper_description as d; "
        "text = d.render_urdf(d.description_params(prefix='x_')); "
        "assert 'x_left_tip' in text and 'x_palm' in text, text[:300]; "
        "print(d.xacro_path())"
    )
    rendered_from = Path(run_from_install(install, probe))
    assert rendered_from.is_relative_to(install / "vel_gripper_description")
    executable = install / "vel_gripper_description" / "lib" / "vel_gripper_description"
    assert (executable / "vel-gripper-urdf").is_file()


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
        code = proc.wait(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
        output = proc.communicate(timeout=5)[0]
    assert code == 0, output[-3000:]
    assert "Traceback" not in output, output[-3000:]
    assert f"vel_gripper_colcon.{executable}" in output


def test_installed_launcher_finds_its_config_through_the_ament_index(install):
    probe = "import vel_gripper_bringup.launcher as l; print(l.DEFAULT_CONFIG)"
    config = Path(run_from_install(install, probe))
    share = install / "vel_gripper_bringup" / "share" / "vel_gripper_bringup"
    assert config == share / "config" / "gripper.yaml"
    assert config.is_file()
