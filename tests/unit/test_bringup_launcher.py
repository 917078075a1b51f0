"""The launcher's config half (no ROS): one loader and one argument table for both front ends."""

from pathlib import Path

import pytest

from vel_gripper_bringup.launcher import (
    DEFAULT_CONFIG,
    HEARD_FROM,
    Expectation,
    LaunchConfig,
    LaunchError,
    config_from_options,
    expectations,
    package_share,
    resolve_path,
)

REPO = Path(__file__).resolve().parents[2]


def test_find_pkg_share_resolves_to_the_package_folder():
    path = resolve_path("$(find-pkg-share vel_gripper_driver)/config/driver.yaml", Path("/x"))
    assert path == REPO / "src" / "vel_gripper_driver" / "config" / "driver.yaml"
    assert package_share("vel_gripper_bringup") == REPO / "src" / "vel_gripper_bringup"
    assert resolve_path("a.yaml", Path("/base")) == Path("/base/a.yaml")


def test_the_shipped_config_loads_with_the_drivers_own_params_file():
    config = LaunchConfig.load(DEFAULT_CONFIG)
    driver = config.node("driver")
    assert driver.params_file == REPO / "src" / "vel_gripper_driver" / "config" / "driver.yaml"
    assert {n.name for n in config.nodes} == {"driver", "sim", "controller"}


def test_the_controller_is_ready_once_its_three_action_servers_are():
    controller = LaunchConfig.load(DEFAULT_CONFIG).node("controller")
    assert controller.enabled
    assert controller.executable == "controller"
    assert controller.ready.actions == ("gripper_cmd", "parallel_gripper_cmd", "grasp")


def test_the_sim_is_ready_once_it_hears_the_driver_if_the_driver_runs():
    config = LaunchConfig.load(DEFAULT_CONFIG)
    sim = config.node("sim")
    heard = Expectation(HEARD_FROM, "/vel_gripper/sim", "pressure_readings")
    assert heard in expectations(sim, config.namespace, {"driver", "sim"})
    assert heard not in expectations(sim, config.namespace, {"sim"})  # sim alone
    assert str(heard) == "/vel_gripper/sim's /diagnostics pressure_readings > 0"


def test_a_bad_heard_from_is_refused(tmp_path: Path):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text("nodes:\n  sim:\n    module: m\n    ready: {heard_from: [driver]}\n")
    with pytest.raises(LaunchError, match=r"heard_from: \['driver'\] must map a node name"):
        LaunchConfig.load(cfg)


def test_options_map_onto_overrides_and_disabled_nodes():
    config = config_from_options(
        {
            "backend": "serial",
            "object": "plate_22g",
            "set": "sim.opening_m=0.03 driver.publish_rate_hz=20.0",
            "disable": "sim",
            "namespace": "/other",
            "domain_id": "7",
        }
    )
    assert config.node("driver").parameters["backend"] == "serial"
    assert config.node("driver").parameters["publish_rate_hz"] == 20.0
    assert config.node("sim").parameters == {
        **LaunchConfig.load(DEFAULT_CONFIG).node("sim").parameters,
        "object": "plate_22g",
        "opening_m": 0.03,
    }
    assert not config.node("sim").enabled
    assert config.node("driver").enabled
    assert (config.namespace, config.ros_domain_id) == ("/other", 7)


@pytest.mark.parametrize(
    ("options", "reason"),
    [
        ({"disable": "simm"}, "no node 'simm'"),
        ({"set": "simm.object=plate_22g"}, "unknown node 'simm'"),
        ({"set": "object=plate_22g"}, "not of the form node.param=value"),
        ({"domain_id": "seven"}, "domain_id 'seven' is not an integer"),
    ],
)
def test_bad_options_are_refused_naming_the_value(options, reason):
    with pytest.raises(LaunchError, match=reason):
        config_from_options(options)


def test_a_misspelt_key_is_refused(tmp_path: Path):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text("namespace: /x\nnodes:\n  driver:\n    module: m\n    paramters: {}\n")
    with pytest.raises(LaunchError, match=r"unknown keys \['paramters'\]"):
        config_from_options({"config": str(cfg)})
