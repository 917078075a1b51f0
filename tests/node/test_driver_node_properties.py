"""Hypothesis on the node's inputs: parameters and the setpoint topic, through real rclpy."""

import math

import pytest
from driver_helpers import Harness
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.parameter import Parameter

pytestmark = pytest.mark.node
CAP_KPA = 130.0

param_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=140.0),
    st.integers(min_value=-5, max_value=200),
    st.text(max_size=4),
    st.booleans(),
)


@pytest.fixture(scope="module")
def h():
    harness = Harness()
    yield harness
    harness.close()


def _check_invariants(h):
    assert h.node.worker_errors == 0
    snap = h.snapshot
    assert 0.0 <= snap.setpoint_kpa <= CAP_KPA
    assert h.device.true_pressure_kpa() <= CAP_KPA
    value = h.node.get_parameter("pressure_kpa").value
    assert isinstance(value, float) and 0.0 <= value <= CAP_KPA


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.sampled_from(["pressure_kpa", "tip_free_folds", "setpoint_timeout_s"]), param_values)
def test_parameter_inputs_never_break_the_node(h, name, value):
    # In-process set_parameters runs the same callbacks as the SetParameters service.
    (result,) = h.node.set_parameters([Parameter(name, value=value)])
    if not result.successful:
        assert result.reason
    _check_invariants(h)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.floats(allow_nan=True, allow_infinity=True, width=64))
def test_setpoint_topic_inputs_never_break_the_node(h, value):
    snap = h.publish_setpoint(value, 5.0)
    _check_invariants(h)
    if not (math.isfinite(value) and 0.0 <= value <= CAP_KPA):
        # This value's own rejection, not one an earlier example left.
        assert f"pressure setpoint {value!r} kPa" in snap.last_rejection


def test_service_path_for_a_sample_of_values(h):
    # Start from a clean state whatever the random inputs left (a watchdog fault, say).
    assert h.set_param("setpoint_timeout_s", 0.0).successful
    assert h.trigger("vent").success
    h.wait_for(lambda: h.device.true_pressure_kpa() < 1.0, "vented")
    h.wait_for(lambda: h.trigger("recover").success, "recovered", 5.0)
    for value in (math.nan, -0.5, 131.0, 65.0):
        result = h.set_param("pressure_kpa", value)
        assert result.successful == (value == 65.0), (value, result.reason)
    h.wait_pressure(65.0)
    _check_invariants(h)
