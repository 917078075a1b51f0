"""Integration: requests a hostile or buggy peer may send, against the real node processes
(reliability review, issue 12). Each node must refuse with a reason and stay alive."""

from __future__ import annotations

import pytest
import rclpy
from harness import call_service
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically

from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_common.names import CONTROLLER_NODE, DRIVER_NODE, SIM_NODE, service_path
from vel_gripper_common.spin import spun_node

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(120)]

NODES = (DRIVER_NODE, SIM_NODE, CONTROLLER_NODE)
BAD_TYPE = 42  # no ParameterType has this byte (0-9)


@pytest.fixture(scope="module")
def gripper():
    config = LaunchConfig.load(DEFAULT_CONFIG, ["sim.object=none"])
    with Launch(config) as launch:
        yield launch


@pytest.fixture(scope="module")
def peer(gripper):
    context = rclpy.Context()
    rclpy.init(context=context)
    with spun_node("hostile_peer", context=context) as node:
        yield node
    rclpy.try_shutdown(context=context)


def bad_type(name: str) -> Parameter:
    return Parameter(name=name, value=ParameterValue(type=BAD_TYPE))


def good_double(name: str, value: float) -> Parameter:
    return Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    )


@pytest.mark.parametrize("node", NODES)
def test_an_unknown_parameter_type_byte_is_refused_and_the_node_lives(gripper, peer, node):
    """D1: rclpy's parameter service raised ValueError for the byte, killing the node."""
    ns = gripper.config.namespace
    where = service_path(ns, f"{node}/set_parameters")
    request = SetParameters.Request(parameters=[bad_type("x"), bad_type("y")])
    response = call_service(peer, SetParameters, where, request)
    assert [r.successful for r in response.results] == [False, False]
    assert "ParameterValue.type 42 is not a parameter type" in response.results[0].reason
    assert "'x'" in response.results[0].reason and "'y'" in response.results[1].reason
    atomic = service_path(ns, f"{node}/set_parameters_atomically")
    response = call_service(
        peer,
        SetParametersAtomically,
        atomic,
        SetParametersAtomically.Request(parameters=[bad_type("z")]),
    )
    assert not response.result.successful and "'z'" in response.result.reason
    assert gripper.dead() == []
    # Still serving: a valid set of an undeclared name gets rclpy's own refusal.
    response = call_service(
        peer, SetParameters, where, SetParameters.Request(parameters=[good_double("nope", 1.0)])
    )
    assert not response.results[0].successful and gripper.dead() == []


def test_good_parameters_beside_a_bad_one_still_apply(gripper, peer):
    where = service_path(gripper.config.namespace, f"{DRIVER_NODE}/set_parameters")
    request = SetParameters.Request(
        parameters=[bad_type("pressure_kpa"), good_double("pressure_kpa", 0.0)]
    )
    response = call_service(peer, SetParameters, where, request)
    assert [r.successful for r in response.results] == [False, True]


def string_param(name: str, value: str) -> Parameter:
    return Parameter(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    )


@pytest.mark.parametrize(
    ("node", "name", "value", "words"),
    [
        (SIM_NODE, "object", "{a: " * 600 + "1" + "}" * 600, "nested deeper than 3"),  # D3
        (SIM_NODE, "object", "a: &a [x]\nb: [*a, *a]", "aliases are not allowed"),  # D15
        (SIM_NODE, "object", "{shape: " + "q" * 1_000_000 + "}", "longer than 16384"),
        (DRIVER_NODE, "mock_faults", "bogus," * 200_000, "unknown fault"),
    ],
)
def test_hostile_strings_are_refused_briefly_and_the_node_lives(
    gripper, peer, node, name, value, words
):
    where = service_path(gripper.config.namespace, f"{node}/set_parameters")
    request = SetParameters.Request(parameters=[string_param(name, value)])
    (result,) = call_service(peer, SetParameters, where, request).results
    assert not result.successful and words in result.reason, result.reason[:300]
    assert len(result.reason) < 1000  # the review saw 1-2 MB replies and a 39 MB one
    assert gripper.dead() == []


@pytest.mark.parametrize("node", NODES)
def test_use_sim_time_is_refused_with_the_reason(gripper, peer, node):
    """D11: use_sim_time froze the sim for good (its timer waited for its own /clock) and
    made the driver's outputs follow the sim's clock."""
    where = service_path(gripper.config.namespace, f"{node}/set_parameters")
    value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
    request = SetParameters.Request(parameters=[Parameter(name="use_sim_time", value=value)])
    (result,) = call_service(peer, SetParameters, where, request).results
    assert not result.successful
    assert "use_sim_time true is not supported" in result.reason and "wall clock" in result.reason
    assert gripper.dead() == []
