"""The controller's parameters come from its config fields: declarations, validation, docs."""

from __future__ import annotations

import pytest
from harness import readme_table
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from vel_gripper_common.fields import param_fields
from vel_gripper_controller import CommandParams, GraspParams
from vel_gripper_controller.node import ControllerNode
from vel_gripper_controller.params import GRASP_PREFIX, NodeConfig, markdown

pytestmark = pytest.mark.node


@pytest.fixture
def node(context):
    n = ControllerNode(context=context)
    yield n
    n.destroy_node()


def _set(node: ControllerNode, name: str, value: object) -> SetParametersResult:
    return node.set_parameters([Parameter(name, value=value)])[0]


def test_the_readme_table_is_the_generated_one_for_the_node(node):
    assert readme_table("vel_gripper_controller") == markdown(node.n_folds)


def test_every_field_is_declared_with_its_default_range_and_flag(node):
    fields = [(f.name, f) for f in (*param_fields(CommandParams), *param_fields(NodeConfig))]
    fields += [(GRASP_PREFIX + f.name, f) for f in param_fields(GraspParams)]
    assert len(fields) == 17
    for name, f in fields:
        assert node.get_parameter(name).value == f.default, name
        d = node.describe_parameters([name])[0]
        assert d.read_only == f.meta.read_only, name
        if f.meta.low is not None and isinstance(f.default, float):
            r = d.floating_point_range[0]
            assert (r.from_value, r.to_value) == (f.meta.low, f.meta.high), name


def test_every_run_time_command_parameter_applies_and_a_bad_one_changes_nothing(node):
    for name, value in (
        ("goal_tolerance_rad", 0.05),
        ("stall_velocity_threshold_rad_s", 0.5),
        ("stall_timeout_s", 2.0),
        ("allow_stalling", True),
        # Was accepted and never applied: the core kept its 0.5 s window.
        ("velocity_window_s", 1.5),
    ):
        assert _set(node, name, value).successful, name
        assert getattr(node.command.params, name) == value, name
    before = node.command.params
    bad = _set(node, "goal_tolerance_rad", 0.9)
    assert not bad.successful and "0.9" in bad.reason and "0.5" in bad.reason
    assert node.command.params == before
    assert not _set(node, "max_pressure_kpa", 100.0).successful  # read-only
