"""The launcher's config half (no ROS): one loader and one argument table for both front ends."""

import argparse
from pathlib import Path

import pytest

from vel_gripper_bringup.launcher import (
    DEFAULT_CONFIG,
    HEARD_FROM,
    LIFECYCLE,
    Expectation,
    LaunchConfig,
    LaunchError,
    add_arguments,
    config_from_args,
    config_from_options,
    expectations,
    package_share,
    resolve_path,
)
from vel_gripper_bringup.launcher.config import GRIPPER_KEYS, GRIPPER_PARAMETERS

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
    assert {n.name for n in config.nodes} == {"driver", "sim", "controller", "live"}
    assert [n.name for n in config.nodes if n.enabled] == ["driver", "sim", "controller"]


@pytest.mark.parametrize(
    ("argv", "enabled"), [([], False), (["--live"], True)], ids=["default", "--live"]
)
def test_the_live_view_starts_with_live_only(argv, enabled):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    config = config_from_args(parser.parse_args(argv))
    live = config.node("live")
    assert live.enabled is enabled
    assert live.module == "vel_gripper_live" and live.executable == "live"
    assert live.parameters["host"] == "127.0.0.1"  # this machine only, unless set
    # The launch file's live:= takes the same words (and false turns it off).
    assert config_from_options({"live": "true"}).node("live").enabled
    assert not config_from_options({"live": "false"}).node("live").enabled
    with pytest.raises(LaunchError, match="live 'yes' is not one of true, false"):
        config_from_options({"live": "yes"})


def test_beside_several_grippers_each_live_view_has_ports_of_its_own():
    config = LaunchConfig.load(DEFAULT_CONFIG, grippers=["left_hand", "right_hand"])
    ports = [
        (c.node("live").parameters["port"], c.node("live").parameters["ws_port"])
        for _, c in config.gripper_configs()
    ]
    assert ports == [(8780, 8765), (8781, 8766)]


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


def test_the_managed_driver_is_ready_once_active_by_default():
    config = LaunchConfig.load(DEFAULT_CONFIG)
    driver = config.node("driver")
    assert driver.ready.lifecycle == "active"
    wanted = expectations(driver, config.namespace, {"driver"})
    assert Expectation(LIFECYCLE, "/vel_gripper/driver", "active") in wanted


@pytest.mark.parametrize(
    "options", [{"autostart": "false"}, {"set": "driver.autostart=false"}], ids=["flag", "set"]
)
def test_autostart_false_waits_for_unconfigured_and_not_to_hear_the_driver(options):
    config = config_from_options(options)
    driver, sim = config.node("driver"), config.node("sim")
    assert driver.parameters["autostart"] is False
    assert driver.ready.lifecycle == "unconfigured"
    assert Expectation(LIFECYCLE, "/vel_gripper/driver", "unconfigured") in expectations(
        driver, config.namespace, {"driver", "sim"}
    )
    # An unconfigured driver reads no pressure, so the sim cannot hear from it.
    wanted = expectations(sim, config.namespace, {"driver", "sim"}, frozenset({"driver"}))
    assert not [e for e in wanted if e.kind == HEARD_FROM]


def test_a_bad_lifecycle_readiness_is_refused(tmp_path: Path):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text("nodes:\n  driver:\n    module: m\n    ready: {lifecycle: inactive}\n")
    with pytest.raises(LaunchError, match=r"ready.lifecycle: 'inactive' is not one of active"):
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
        ({"autostart": "maybe"}, "autostart 'maybe' is not one of true, false"),
        ({"mode": "half"}, "mode 'half' is not one of full, tip"),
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


# -- several grippers ------------------------------------------------------------------
TWO_GRIPPERS = """\
namespace: /vel_gripper
nodes:
  driver: {module: vel_gripper_driver, parameters: {backend: mock}}
  sim: {module: vel_gripper_sim, parameters: {object: none}}
  controller: {module: vel_gripper_controller}
grippers:
  - name: left_hand
    parameters:
      sim: {palm_xyz_m: [0.0, 0.15, 0.0]}
  - name: right_hand
    namespace: /right/gripper
    frame_prefix: r_
    disable: [controller]
"""


def _two(tmp_path: Path, text: str = TWO_GRIPPERS) -> Path:
    cfg = tmp_path / "two.yaml"
    cfg.write_text(text)
    return cfg


def test_one_gripper_is_itself_with_no_prefix_and_the_global_clock():
    config = LaunchConfig.load(DEFAULT_CONFIG)
    ((name, only),) = config.gripper_configs()
    assert (name, only) == ("", config)
    assert "frame_prefix" not in only.node("sim").parameters  # the sim's default: ""
    assert "clock_topic" not in only.node("sim").parameters  # the sim's default: /clock


def test_the_yaml_grippers_each_get_a_namespace_prefix_clock_and_overrides(tmp_path: Path):
    config = LaunchConfig.load(
        _two(tmp_path), ["sim.opening_m=0.05", "left_hand:sim.object=plate_22g"]
    )
    (left_name, left), (right_name, right) = config.gripper_configs()
    assert (left_name, left.namespace) == ("left_hand", "/left_hand/vel_gripper")
    assert (right_name, right.namespace) == ("right_hand", "/right/gripper")
    assert left.node("sim").parameters == {
        "object": "plate_22g",  # this gripper's --set
        "opening_m": 0.05,  # everyone's --set
        "palm_xyz_m": [0.0, 0.15, 0.0],  # the YAML's for this gripper
        "frame_prefix": "left_hand_",
        "clock_topic": "clock",
    }
    assert right.node("sim").parameters["object"] == "none"
    assert right.node("sim").parameters["frame_prefix"] == "r_"
    assert left.node("driver").parameters["frame_prefix"] == "left_hand_"
    assert right.node("driver").parameters["frame_prefix"] == "r_"
    assert left.node("controller").enabled and not right.node("controller").enabled


def test_gripper_options_select_yaml_entries_or_make_default_ones(tmp_path: Path):
    config = config_from_options(
        {
            "config": str(_two(tmp_path)),
            "gripper": "right_hand extra",
            "namespace": "/g",
            "disable": "extra:sim",
            "set": "extra:driver.publish_rate_hz=20.0",
        }
    )
    (_, right), (_, extra) = config.gripper_configs()
    assert (right.namespace, extra.namespace) == ("/right/gripper", "/extra/g")
    assert extra.node("sim").parameters["frame_prefix"] == "extra_"
    assert not extra.node("sim").enabled and right.node("sim").enabled
    assert extra.node("driver").parameters["publish_rate_hz"] == 20.0
    assert "publish_rate_hz" not in right.node("driver").parameters
    # The default config, grippers from the command line only (as a launch argument too).
    config = config_from_options({"gripper": ["left_hand", "right_hand"]})
    assert [c.namespace for _, c in config.gripper_configs()] == [
        "/left_hand/vel_gripper",
        "/right_hand/vel_gripper",
    ]


@pytest.mark.parametrize(
    ("text", "options", "reason"),
    [
        (
            TWO_GRIPPERS.replace("frame_prefix: r_", "frame_prefx: r_"),
            {},
            r"grippers\[1\]: unknown keys \['frame_prefx'\]",
        ),
        (
            TWO_GRIPPERS.replace("disable: [controller]", "disable: [contoller]"),
            {},
            "unknown node 'contoller'",
        ),
        (
            TWO_GRIPPERS.replace("name: right_hand", "name: left_hand"),
            {},
            "share the name 'left_hand'",
        ),
        (
            TWO_GRIPPERS.replace("frame_prefix: r_", "frame_prefix: left_hand_"),
            {},
            "share the frame prefix 'left_hand_'",
        ),
        (
            TWO_GRIPPERS.replace("/right/gripper", "/left_hand/vel_gripper"),
            {},
            "share the namespace",
        ),
        (
            TWO_GRIPPERS.replace("name: right_hand", "name: right hand"),
            {},
            "must be a ROS name token",
        ),
        (TWO_GRIPPERS, {"set": "lefthand:sim.object=none"}, "unknown gripper 'lefthand'"),
        (TWO_GRIPPERS, {"disable": "lefthand:sim"}, "unknown gripper 'lefthand'"),
        (TWO_GRIPPERS, {"gripper": "left_hand left_hand"}, "share the name"),
        (TWO_GRIPPERS, {"gripper": "left/hand"}, "must be a ROS name token"),
    ],
)
def test_bad_grippers_are_refused_naming_the_culprit(tmp_path: Path, text, options, reason):
    with pytest.raises(LaunchError, match=reason):
        config_from_options({"config": str(_two(tmp_path, text)), **options})


def test_one_readiness_per_gripper_in_its_own_namespace(tmp_path: Path):
    """Each gripper's nodes wait in their namespace; the sim's heard_from is its driver."""
    left, right = (
        c for _, c in LaunchConfig.load(DEFAULT_CONFIG, grippers=["l", "r"]).gripper_configs()
    )
    for config in (left, right):
        sim = expectations(config.node("sim"), config.namespace, {"driver", "sim"})
        assert Expectation(HEARD_FROM, f"{config.namespace}/sim", "pressure_readings") in sim
        assert all(e.name.startswith(f"{config.namespace}/") for e in sim)


# -- the gripper block -------------------------------------------------------------------
def _declared(module: str) -> set[str]:
    """The parameter names a node module declares, from its own parameter table."""
    if module == "vel_gripper_driver":
        from vel_gripper_driver import params as driver  # noqa: PLC0415

        return {s.name for s in (*driver.LIMITS, *driver.table(130.0, 10))}
    if module == "vel_gripper_sim":
        from vel_gripper_sim.params import sim_parameters  # noqa: PLC0415

        return {s.name for s in sim_parameters(10)}
    from vel_gripper_controller.params import rows  # noqa: PLC0415

    return {name for name, _, _ in rows(10)}


@pytest.mark.parametrize("module", sorted(GRIPPER_PARAMETERS))
def test_the_gripper_block_goes_to_exactly_the_nodes_that_declare_its_parameters(module):
    declared = _declared(module)
    assert set(GRIPPER_PARAMETERS[module]) == declared & set(GRIPPER_KEYS)


def test_the_default_config_states_the_gripper_once_and_every_node_gets_it():
    config = LaunchConfig.load(DEFAULT_CONFIG)
    got = {spec.name: spec.parameters for spec in config.nodes}
    assert {k: got["driver"][k] for k in GRIPPER_KEYS} == {
        "n_folds": 10,
        "tip_free_folds": 3,
        "max_pressure_kpa": 130.0,
    }
    assert got["sim"]["tip_free_folds"] == 3 and "max_pressure_kpa" not in got["sim"]
    assert (got["controller"]["tip_free_folds"], got["controller"]["max_pressure_kpa"]) == (
        3,
        130.0,
    )
    assert not set(got["live"]) & set(GRIPPER_KEYS)
    assert "must match" not in DEFAULT_CONFIG.read_text()


def test_set_gripper_changes_every_node_and_a_node_set_still_wins():
    config = LaunchConfig.load(
        DEFAULT_CONFIG, ["gripper.tip_free_folds=4", "controller.max_pressure_kpa=100.0"]
    )
    assert {s.name: s.parameters.get("tip_free_folds") for s in config.nodes} == {
        "driver": 4,
        "sim": 4,
        "controller": 4,
        "live": None,
    }
    assert config.node("driver").parameters["max_pressure_kpa"] == 130.0
    assert config.node("controller").parameters["max_pressure_kpa"] == 100.0


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("gripper: {n_folds: 10, tip_free_folds: 10}", "tip_free_folds 10 must be in [1, 9]"),
        ("gripper: {n_folds: 1}", "n_folds 1 must be >= 2"),
        ("gripper: {max_pressure_kpa: 0}", "max_pressure_kpa 0 must be a number > 0"),
        ("gripper: {n_fold: 10}", "unknown keys ['n_fold']"),
        ("gripper: 10", "'gripper' must map n_folds, tip_free_folds, max_pressure_kpa"),
        (
            "nodes:\n  sim:\n    module: m\n    parameters: {tip_free_folds: 4}",
            "tip_free_folds belong to the gripper: set them in the config's 'gripper:' block",
        ),
    ],
)
def test_a_bad_gripper_block_or_a_node_restating_it_is_refused(tmp_path: Path, text, reason):
    cfg = tmp_path / "launch.yaml"
    nodes = "" if text.startswith("nodes") else "\nnodes:\n  sim: {module: m}\n"
    cfg.write_text(text + nodes)
    with pytest.raises(LaunchError) as err:
        LaunchConfig.load(cfg)
    assert reason in str(err.value)
