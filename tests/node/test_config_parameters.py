"""Every parameter the shipped YAML files set is declared by its node, with that type."""

from __future__ import annotations

from typing import Any

import pytest
import yaml
from rclpy.parameter import Parameter

from vel_gripper_bringup.launcher import DEFAULT_CONFIG, LaunchConfig
from vel_gripper_controller import GraspGoal
from vel_gripper_controller.node import ControllerNode
from vel_gripper_driver.node import DriverNode
from vel_gripper_sim.node import SimNode

pytestmark = pytest.mark.node

NODE_CLASSES = {"driver": DriverNode, "sim": SimNode, "controller": ControllerNode}


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def configured_parameters(node_name: str) -> dict[str, Any]:
    """What the launch config gives ``node_name``: its params file, then its overrides."""
    spec = LaunchConfig.load(DEFAULT_CONFIG).node(node_name)
    values: dict[str, Any] = {}
    if spec.params_file is not None:
        doc = yaml.safe_load(spec.params_file.read_text())
        for key, section in doc.items():
            if key.split("/")[-1] in (node_name, "**"):
                values.update(flatten(section["ros__parameters"]))
    values.update(flatten(spec.parameters))
    return values


@pytest.mark.parametrize("node_name", sorted(NODE_CLASSES))
def test_every_configured_parameter_is_declared(node_name, context):
    values = configured_parameters(node_name)
    node = NODE_CLASSES[node_name](context=context)
    try:
        undeclared = sorted(k for k in values if not node.has_parameter(k))
        assert not undeclared, f"{node_name}: {undeclared} set in YAML but not declared"
        for name, value in values.items():
            declared = node.get_parameter(name).type_
            assert declared == Parameter.Type.from_parameter_value(value), name
    finally:
        node.destroy_node()


def test_the_configs_set_a_real_set_of_parameters():
    # Guard against the check above passing vacuously.
    assert len(configured_parameters("driver")) > 10
    assert {"object", "opening_m", "tip_free_folds"} <= set(configured_parameters("sim"))
    controller = configured_parameters("controller")
    assert {"goal_tolerance_rad", "stall_timeout_s", "tip_free_folds"} <= set(controller)


def test_the_tip_free_folds_agree_across_the_config():
    # "Tip mode" means one lock for all: the controller asks set_effective_length for its
    # tip_free_folds, the driver's set_tip_mode uses its own, a bare `mode` input to the
    # sim uses the sim's (the sim follows the driver's status when it has one).
    values = {n: configured_parameters(n).get("tip_free_folds", 3) for n in NODE_CLASSES}
    assert len(set(values.values())) == 1, values


def test_the_grasp_placement_error_reaches_the_auto_choice(context):
    """The controller's grasp.placement_error_m is what its auto choice uses (a 55 mm
    object at the 60 mm opening: 6 locked within 1 mm, 5 at the placement alone)."""
    goal = GraspGoal("auto", object_width_m=0.055)
    for error_m, locked in ((None, 6), (0.0, 5)):
        overrides = [] if error_m is None else [Parameter("grasp.placement_error_m", value=error_m)]
        node = ControllerNode(context=context, parameter_overrides=overrides)
        try:
            assert node.grasp.resolve(goal).locked_folds == locked, error_m
        finally:
            node.destroy_node()
