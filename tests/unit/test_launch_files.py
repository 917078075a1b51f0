"""Every launch file, run under upstream launch's and launch_ros's rules.

``launch`` and ``launch_ros`` are not on PyPI; ``upstream_launch`` applies the checks of
their source (each rule cites its file) so that a launch file that the real ``ros2 launch``
would refuse fails here. The first test shows that the stand-in refuses what the real one
refused on 2026-12-24 (a "" default outside enum choices).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import upstream_launch as up
from ament_index_python.packages import PackageNotFoundError
from upstream_launch import LaunchRuleError

from vel_gripper_bringup.launcher import ARGUMENTS
from vel_gripper_common.modes import GripperMode

REPO = Path(__file__).resolve().parents[2]
GRIPPER_LAUNCH = REPO / "src" / "vel_gripper_bringup" / "launch" / "gripper.launch.py"
DRIVER_LAUNCH = REPO / "src" / "vel_gripper_driver" / "launch" / "driver.launch.py"
#: Package share directories as the install tree lays them out (share/<pkg>/config, rviz).
SHARES = {
    "vel_gripper_driver": REPO / "src" / "vel_gripper_driver",
    "vel_gripper_controller": REPO / "src" / "vel_gripper_controller",
    "vel_gripper_description": REPO / "src" / "vel_gripper_description",
}


def _share(package: str) -> str:
    if package not in SHARES:
        raise PackageNotFoundError(package)
    return str(SHARES[package])


@pytest.fixture
def gripper_launch(monkeypatch):
    module = up.load(GRIPPER_LAUNCH, monkeypatch)
    monkeypatch.setattr(module, "get_package_share_directory", _share)
    return module


@pytest.fixture
def driver_launch(monkeypatch):
    module = up.load(DRIVER_LAUNCH, monkeypatch)
    monkeypatch.setattr(module, "get_package_share_directory", _share)
    return module


def _nodes(actions):
    return {
        (a.performed_namespace, a.performed_name or a.executable): a
        for a in actions
        if isinstance(a, up.Node)
    }


def test_the_stand_in_refuses_what_ros2_launch_refused():
    """The 2026-12-24 failure, reproduced by the rule it broke (DECLARE.__init__)."""
    with pytest.raises(LaunchRuleError, match=r'default_value "" is not in provided choices'):
        up.DeclareLaunchArgument("mode", default_value="", choices=tuple(GripperMode))
    with pytest.raises(LaunchRuleError, match="not plain Text"):
        up.DeclareLaunchArgument("mode", default_value="tip", choices=tuple(GripperMode))
    with pytest.raises(LaunchRuleError, match="choices arg is empty"):
        up.DeclareLaunchArgument("mode", choices=[])


def test_the_stand_in_refuses_bad_node_parameters():
    """NORMALIZE and NODE: a tuple of parameters, a None value, an enum value, a missing file."""
    with pytest.raises(LaunchRuleError, match="is not a list"):
        up.Node(executable="x", parameters=({"a": 1},))
    with pytest.raises(LaunchRuleError, match="Unexpected type"):
        up.Node(executable="x", parameters=[{"a": None}])
    context = up.Context({})
    with pytest.raises(LaunchRuleError, match="plain YAML"):
        up.Node(executable="x", parameters=[{"mode": GripperMode.TIP}]).execute(context)
    with pytest.raises(LaunchRuleError, match="not a file"):
        up.Node(executable="x", parameters=["/no/such/params.yaml"]).execute(context)


def test_the_launchers_choices_are_plain_words():
    for arg in ARGUMENTS:
        if arg.choices is not None:
            assert all(type(c) is str for c in arg.choices), arg
            assert "" in arg.launch_choices()


def test_gripper_launch_by_default_starts_the_nodes_and_the_description(gripper_launch):
    actions = up.run(gripper_launch, {})
    nodes = _nodes(actions)
    assert {("/vel_gripper", "driver"), ("/vel_gripper", "sim")} <= set(nodes)
    assert ("/vel_gripper", "robot_state_publisher") in nodes
    assert not any(isinstance(a, up.ExecuteProcess) and not isinstance(a, up.Node) for a in actions)
    for node in nodes.values():
        assert all(Path(f).is_file() for f in node.parameter_files)
    rsp = nodes["/vel_gripper", "robot_state_publisher"]
    assert "<robot" in rsp.parameter_dicts[0]["robot_description"]


def test_gripper_launch_mode_tip_sends_the_mode_request(gripper_launch):
    """The reported command: ``ros2 launch vel_gripper_bringup gripper.launch.py mode:=tip``."""
    actions = up.run(gripper_launch, {"mode": "tip"})
    calls = [a for a in actions if type(a) is up.ExecuteProcess]
    assert [c.performed_cmd for c in calls] == [
        [
            "ros2",
            "service",
            "call",
            "/vel_gripper/set_tip_mode",
            "std_srvs/srv/SetBool",
            "{data: true}",
        ]
    ]


@pytest.mark.parametrize(
    ("arguments", "refused"),
    [
        ({"mode": "sideways"}, 'Argument "mode" provided value "sideways"'),
        ({"autostart": "yes"}, 'Argument "autostart" provided value "yes"'),
        ({"rviz": "1"}, 'Argument "rviz" provided value "1"'),
    ],
)
def test_gripper_launch_refuses_a_value_outside_the_choices(gripper_launch, arguments, refused):
    with pytest.raises(LaunchRuleError, match=refused):
        up.run(gripper_launch, arguments)


def test_gripper_launch_with_every_switch(gripper_launch):
    actions = up.run(
        gripper_launch,
        {"mode": "full", "autostart": "false", "rviz": "true", "object": "plate_22g"},
    )
    nodes = _nodes(actions)
    rviz = nodes["", "rviz2"]
    assert rviz.cmd[-1].endswith("gripper.rviz") and Path(rviz.cmd[-1]).is_file()
    driver = nodes["/vel_gripper", "driver"]
    assert any(d.get("autostart") is False for d in driver.parameter_dicts)
    assert not any(
        isinstance(a, up.Node) and a.executable == "robot_state_publisher"
        for a in up.run(gripper_launch, {"description": "false"})
    )


def test_gripper_launch_gives_every_node_the_gripper_block(gripper_launch):
    """One ``gripper:`` block, the same value in each node that declares it (issue 28)."""
    nodes = _nodes(up.run(gripper_launch, {"set": "gripper.tip_free_folds=4"}))

    def given(node: str) -> dict:
        return {k: v for d in nodes["/vel_gripper", node].parameter_dicts for k, v in d.items()}

    assert {k: given("driver")[k] for k in ("n_folds", "tip_free_folds", "max_pressure_kpa")} == {
        "n_folds": 10,
        "tip_free_folds": 4,
        "max_pressure_kpa": 130.0,
    }
    assert given("sim")["tip_free_folds"] == 4
    assert (given("controller")["tip_free_folds"], given("controller")["max_pressure_kpa"]) == (
        4,
        130.0,
    )


def test_gripper_launch_with_two_grippers(gripper_launch):
    nodes = _nodes(up.run(gripper_launch, {"gripper": "left_hand right_hand"}))
    for name in ("left_hand", "right_hand"):
        assert (f"/{name}/vel_gripper", "driver") in nodes
        assert (f"/{name}/vel_gripper", "robot_state_publisher") in nodes


def test_driver_launch_by_default_and_with_arguments(driver_launch):
    nodes = _nodes(up.run(driver_launch, {}))
    assert set(nodes) == {("/vel_gripper", "driver"), ("/vel_gripper", "controller")}
    driver = nodes["/vel_gripper", "driver"]
    assert driver.parameter_dicts == [
        {"backend": "serial", "serial_port": "/dev/ttyACM0", "autostart": True}
    ]
    nodes = _nodes(
        up.run(driver_launch, {"backend": "mock", "controller": "false", "autostart": "false"})
    )
    assert set(nodes) == {("/vel_gripper", "driver")}
    assert nodes["/vel_gripper", "driver"].parameter_dicts[0]["autostart"] is False
    with pytest.raises(LaunchRuleError, match='Argument "backend" provided value "can"'):
        up.run(driver_launch, {"backend": "can"})
