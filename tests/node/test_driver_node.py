"""Driver node in-process: every service and parameter, bad input, watchdog, diagnostics."""

import math
import threading
from typing import Any

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from driver_helpers import LATCHED, NODE, NS, Harness, level_of
from harness import WAIT_S, wait_until
from rcl_interfaces.srv import DescribeParameters
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool

from vel_gripper_common.modes import GripperMode
from vel_gripper_driver.emulator import Emulator
from vel_gripper_driver.mock import MockConfig, MockFault
from vel_gripper_driver.node import DriverNode, DriverStartupError
from vel_gripper_driver.state import SetpointSource

#: For the drivers built here without the Harness: each is alone in its private context, so
#: the 3 s start-up look for a running twin (driver_helpers.FAST sets the same) is skipped.
ALONE = Parameter("duplicate_check_s", value=0.0)

pytestmark = pytest.mark.node

OK = DiagnosticStatus.OK[0]
ERROR = DiagnosticStatus.ERROR[0]


@pytest.fixture
def h():
    harness = Harness()
    yield harness
    harness.close()


def test_names_types_and_latched_mode(h):
    assert h.node.get_fully_qualified_name() == NODE
    triggers = ("vent", "home_tendon", "recover")
    services = h.discovered(
        h.client.get_service_names_and_types,
        {f"{NS}/{name}" for name in ("set_tip_mode", *triggers)},
    )
    assert services[f"{NS}/set_tip_mode"] == ["std_srvs/srv/SetBool"]
    for name in triggers:
        assert services[f"{NS}/{name}"] == ["std_srvs/srv/Trigger"]
    topics = h.discovered(
        h.node.get_topic_names_and_types,
        {f"{NS}/pressure", f"{NS}/mode", "/diagnostics"},
    )
    assert topics[f"{NS}/pressure"] == ["sensor_msgs/msg/FluidPressure"]
    assert topics[f"{NS}/mode"] == ["std_msgs/msg/String"]
    assert topics["/diagnostics"] == ["diagnostic_msgs/msg/DiagnosticArray"]
    setpoint_sub, *_departing = wait_until(
        lambda: [
            i
            for i in h.node.get_subscriptions_info_by_topic(f"{NS}/pressure_setpoint")
            if (i.node_name, i.node_namespace) == ("driver", NS)
        ],
        what="the driver's pressure_setpoint subscription",
    )
    assert setpoint_sub.topic_type == "std_msgs/msg/Float64"
    # A late subscriber still gets the mode (transient local).
    late: list[str] = []
    h.client.create_subscription(String, f"{NS}/mode", lambda m: late.append(m.data), LATCHED)
    h.wait_for(lambda: late == ["full"], "latched mode")
    # FluidPressure in Pa.
    h.wait_for(lambda: h.pressure, "pressure message")
    assert h.pressure[-1].header.frame_id and abs(h.pressure[-1].fluid_pressure) < 500.0


def test_parameter_descriptors(h):
    req = DescribeParameters.Request(
        names=["pressure_kpa", "max_pressure_kpa", "n_folds", "tip_free_folds", "backend"]
    )
    d = {
        x.name: x
        for x in h.call(DescribeParameters, f"{NODE}/describe_parameters", req).descriptors
    }
    rng = d["pressure_kpa"].floating_point_range[0]
    assert (rng.from_value, rng.to_value) == (0.0, 130.0)
    assert d["max_pressure_kpa"].read_only and d["n_folds"].read_only and d["backend"].read_only
    assert not d["tip_free_folds"].read_only
    assert h.get_param("max_pressure_kpa") == 130.0
    assert h.get_param("n_folds") == 10 and h.get_param("tip_free_folds") == 3


def test_tip_mode_round_trip(h):
    reply = h.set_tip_mode(True)
    assert reply.success and reply.message == "now in tip mode (3 free, 7 locked of 10)"
    h.wait_for(lambda: h.modes[-1:] == ["tip"], "mode tip")
    assert h.device.lock_status().engaged
    reply = h.set_tip_mode(True)
    assert reply.success and "already in tip mode" in reply.message
    reply = h.set_tip_mode(False)
    assert reply.success and reply.message == "now in full mode (10 free, 0 locked of 10)"
    h.wait_for(lambda: h.modes[-1:] == ["full"], "mode full")


def test_pressure_parameter_through_the_set_parameters_service(h):
    result = h.set_param("pressure_kpa", 80.0)
    assert result.successful, result.reason
    assert h.wait_pressure(80.0) == pytest.approx(80.0, abs=1.0)
    assert h.get_param("pressure_kpa") == 80.0
    assert h.device.true_pressure_kpa() <= 130.0


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (math.nan, "nan"),
        (math.inf, "inf"),
        (-1.0, "-1.0"),
        (130.5, "130.5"),
        # Inside rclpy's range tolerance (rel 1e-6): rclpy passes it, the driver's check not.
        (130.0001, "130.0001 kPa is above max_pressure_kpa 130.0 kPa"),
        ("eighty", "Wrong parameter type"),
        (80, "Wrong parameter type"),
    ],
)
def test_bad_pressure_values_are_rejected_and_state_unchanged(h, value, words):
    assert h.set_param("pressure_kpa", 40.0).successful
    h.wait_pressure(40.0)
    result = h.set_param("pressure_kpa", value)
    assert not result.successful and words in result.reason
    assert h.get_param("pressure_kpa") == 40.0
    assert h.snapshot.setpoint_kpa == 40.0 and not h.snapshot.faults


@pytest.mark.parametrize(
    ("name", "value"),
    [("max_pressure_kpa", 200.0), ("n_folds", 12), ("backend", "serial"), ("serial_port", "/x")],
)
def test_read_only_parameters_are_refused(h, name, value):
    before = h.get_param(name)
    result = h.set_param(name, value)
    assert not result.successful and "read-only" in result.reason and name in result.reason
    assert h.get_param(name) == before


def test_tip_free_folds_and_other_runtime_parameters(h):
    result = h.set_param("tip_free_folds", 10)
    # The range derives from n_folds 10: tip mode must lock at least one fold.
    assert not result.successful and "tip_free_folds" in result.reason
    assert "Max: 9, value: 10" in result.reason
    assert h.set_param("tip_free_folds", 4).successful
    assert h.set_tip_mode(True).message == "now in tip mode (4 free, 6 locked of 10)"
    result = h.set_param("tip_free_folds", 2)
    assert not result.successful and "switch to full mode first" in result.reason
    assert h.get_param("tip_free_folds") == 4
    assert h.set_param("setpoint_timeout_s", 2.0).successful
    h.wait_for(lambda: h.snapshot.config.setpoint_timeout_s == 2.0, "setpoint_timeout_s applied")
    result = h.set_param("mock_faults", "leek")
    assert not result.successful and "'leek'" in result.reason
    result = h.set_param("publish_rate_hz", 5000.0)
    assert not result.successful and "5000.0" in result.reason


def test_publish_rate_parameter_changes_the_pressure_rate(h):
    assert h.set_param("publish_rate_hz", 200.0).successful
    h.wait_for(lambda: h.pressure, "pressure")
    start = len(h.pressure)
    t0 = h.pressure[-1].header.stamp
    h.wait_for(lambda: len(h.pressure) >= start + 100, "100 messages at 200 Hz")
    t1 = h.pressure[-1].header.stamp
    elapsed = (t1.sec - t0.sec) + (t1.nanosec - t0.nanosec) * 1e-9
    # 100 messages at 200 Hz take 0.5 s, at the old 50 Hz 2 s; the margin is for a loaded box.
    assert 0.3 < elapsed < 1.5


def test_mode_switch_while_pressurised_is_refused(h):
    assert h.set_param("pressure_kpa", 60.0).successful
    h.wait_pressure(60.0)
    reply = h.set_tip_mode(True)
    assert not reply.success
    assert "pressurised" in reply.message and "setpoint 60.0 kPa" in reply.message
    assert "vent" in reply.message
    assert h.snapshot.mode is GripperMode.FULL and h.modes[-1] == "full"
    vent = h.trigger("vent")
    assert vent.success and "venting" in vent.message
    h.wait_pressure(0.0)
    h.wait_for(lambda: h.get_param("pressure_kpa") == 0.0, "pressure_kpa reset by vent")
    assert h.set_tip_mode(True).success


def test_home_tendon(h):
    assert h.set_tip_mode(True).success
    reply = h.trigger("home_tendon")
    assert reply.success and "homed; now in full mode" in reply.message
    h.wait_for(lambda: h.modes[-1:] == ["full"], "full after homing")
    assert h.device.lock_status().homed and not h.device.lock_status().engaged


def test_stream_setpoints_and_the_watchdog(h):
    def stream(values):
        # Distinct values: each wait needs *this* message applied, not an earlier one.
        for value in values:
            h.setpoint_pub.publish(Float64(data=value))
            h.wait_for(
                lambda v=value: (
                    h.snapshot.setpoint_kpa == v
                    and h.snapshot.setpoint_source is SetpointSource.STREAM
                ),
                f"stream {value} kPa applied",
                5.0,
            )

    stream([50.5, 51.0, 50.5, 51.0, 50.0])
    h.wait_for(lambda: h.snapshot.watchdog_armed, "watchdog armed")
    h.setpoint_pub.publish(Float64(data=math.nan))
    h.wait_for(lambda: "nan" in h.snapshot.last_rejection, "nan rejection recorded")
    assert h.snapshot.setpoint_kpa == 50.0
    h.wait_diag_level(ERROR, "watchdog ERROR")  # the stream stopped for > 0.3 s
    status = h.diag_status("setpoint watchdog")
    assert level_of(status) == ERROR and "setpoint_timeout_s 0.3" in status.message
    h.wait_pressure(0.0)
    faults = h.diag_status("faults")
    assert any(kv.key == "last_rejection" and "nan" in kv.value for kv in faults.values)
    reply = h.trigger("recover")
    assert reply.success and "setpoint_watchdog" in reply.message
    h.wait_diag_level(OK, "diagnostics OK after recover")


def test_stream_rejects_above_cap_without_changing_state(h):
    h.setpoint_pub.publish(Float64(data=20.0))
    h.wait_for(lambda: h.snapshot.setpoint_kpa == 20.0, "stream 20 kPa")
    h.setpoint_pub.publish(Float64(data=500.0))
    h.wait_for(lambda: "500.0" in h.snapshot.last_rejection, "500 kPa rejection")
    assert h.snapshot.setpoint_kpa == 20.0


def _trigger_leak(h):
    assert h.set_param("pressure_kpa", 60.0).successful


def _trigger_stuck(h):
    assert h.set_param("pressure_kpa", 60.0).successful
    h.wait_pressure(60.0)
    h.device.inject(MockFault.STUCK_VALVE)
    assert h.set_param("pressure_kpa", 10.0).successful


def _trigger_switch(h):
    reply = h.set_tip_mode(True)
    assert not reply.success and "aborted by fault" in reply.message


FAULTS = {
    "leak": ("regulator", _trigger_leak),
    "stuck_valve": ("regulator", _trigger_stuck),
    "sensor_dropout": ("regulator", None),
    "sensor_nan": ("regulator", None),
    "comm_loss": ("regulator", None),
    "stepper_stall": ("tendon lock", _trigger_switch),
    "missed_steps": ("tendon lock", _trigger_switch),
    "lock_failure": ("tendon lock", _trigger_switch),
}


@pytest.mark.parametrize("fault", list(FAULTS))
def test_each_injected_fault_reaches_error_and_clears_after_recover(h, fault):
    status_name, trigger = FAULTS[fault]
    h.wait_diag_level(OK, "diagnostics OK at start")
    if fault != "stuck_valve":
        result = h.set_param("mock_faults", fault)
        assert result.successful, result.reason
    if trigger:
        trigger(h)
    h.wait_diag_level(ERROR, f"ERROR for {fault}")
    assert level_of(h.diag_status(status_name)) == ERROR
    # Safe state: vented, setpoints and mode switches refused with the reason.
    h.wait_for(lambda: h.snapshot.setpoint_kpa == 0.0, "setpoint forced to 0")
    result = h.set_param("pressure_kpa", 20.0)
    assert not result.successful and "latched fault" in result.reason
    reply = h.set_tip_mode(True)
    assert not reply.success and "latched fault" in reply.message
    # Recover refuses while the cause is present.
    reply = h.trigger("recover")
    assert not reply.success and "recover refused" in reply.message
    assert h.diag_level() == ERROR
    assert h.set_param("mock_faults", "none").successful
    h.device.clear()
    if fault in ("missed_steps", "stepper_stall"):  # the lock position is lost: re-home
        assert h.trigger("home_tendon").success
    if fault == "stuck_valve":
        assert h.trigger("vent").success
    h.wait_for(lambda: h.device.true_pressure_kpa() < 1.0, "vented")
    h.wait_for(lambda: h.trigger("recover").success, "recover succeeds", 5.0)
    h.wait_diag_level(OK, f"OK after recovering from {fault}")
    assert h.set_param("pressure_kpa", 30.0).successful
    h.wait_pressure(30.0)


def test_startup_failure_is_a_clear_error(context):
    with pytest.raises(DriverStartupError, match="cannot open serial port /nonexistent"):
        DriverNode(
            context=context,
            parameter_overrides=[
                Parameter("backend", value="serial"),
                Parameter("serial_port", value="/nonexistent/tty"),
                ALONE,
            ],
        )


def test_serial_backend_node_against_the_emulator(tmp_path):
    sim = MockConfig(
        tau_s=0.02, speed_mm_per_s=800.0, homing_speed_mm_per_s=800.0, engage_time_s=0.02
    )
    with Emulator(sim, link=str(tmp_path / "velg")) as emu:
        h = Harness(backend="serial", serial_port=emu.port)
        try:
            assert h.set_tip_mode(True).success
            assert h.set_param("pressure_kpa", 70.0).successful
            h.wait_pressure(70.0, tol_kpa=0.5)
            result = h.set_param("mock_faults", "leak")
            assert not result.successful and "needs backend mock" in result.reason
            emu.device.inject(MockFault.COMM_LOSS)
            h.wait_diag_level(ERROR, "comm loss over serial")
            assert "comm_loss" in h.diag_status("regulator").message
            emu.device.clear()
            h.wait_for(lambda: h.trigger("recover").success, "recover over serial", 5.0)
        finally:
            h.close()


def test_driver_executor_supports_spin_until_future_complete(context):
    import rclpy  # noqa: PLC0415

    from vel_gripper_driver.executor import DriverExecutor  # noqa: PLC0415

    node = DriverNode(
        context=context,
        parameter_overrides=[Parameter("mock.homing_speed_mm_per_s", value=500.0), ALONE],
    )
    client_node = rclpy.create_node("executor_test_client", context=context)
    executor = DriverExecutor(node.service_group, context=context)
    executor.add_node(node)
    executor.add_node(client_node)
    try:
        client = client_node.create_client(SetBool, f"{NS}/set_tip_mode")
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(SetBool.Request(data=False))  # offloaded to the pool
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert (
            future.done()
            and future.result().message == "already in full mode (10 free, 0 locked of 10)"
        )
    finally:
        executor.shutdown()
        client_node.destroy_node()
        node.destroy_node()


def test_a_stalled_hardware_loop_is_reported(h):
    h.wait_diag_level(OK, "diagnostics OK")
    release = threading.Event()
    read = h.device.read_pressure_kpa

    def hung_read() -> float:
        release.wait(WAIT_S)
        return read()

    # Block the worker thread inside a device call, as a hung port would.
    h.device.read_pressure_kpa = hung_read  # type: ignore[method-assign]
    try:
        h.wait_for(
            lambda: "hardware loop stalled" in h.diag_status("regulator").message,
            "stale-loop ERROR",
        )
        assert h.diag_level() == ERROR
    finally:
        h.device.read_pressure_kpa = read  # type: ignore[method-assign]
        release.set()
    h.wait_diag_level(OK, "OK once the loop runs again")


OLD_NAMES = {  # deprecated override -> (current name, expected value)
    "sim.tau_s": ("mock.tau_s", 0.02),
    "sim.speed_mm_s": ("mock.speed_mm_per_s", 700.0),
    "sim.homing_speed_mm_s": ("mock.homing_speed_mm_per_s", 700.0),
    "mock.speed_mm_s": ("mock.speed_mm_per_s", 700.0),
    "lock.fold_pitch_mm": ("lock.travel_per_fold_mm", 5.0),
    "sim_faults": ("mock_faults", "none"),
}


@pytest.mark.parametrize("old", list(OLD_NAMES))
def test_deprecated_parameter_names_still_work_with_a_warning(old, context, capfd):
    new, value = OLD_NAMES[old]
    overrides = [Parameter("backend", value="sim"), Parameter(old, value=value), ALONE]
    node = DriverNode(context=context, parameter_overrides=overrides)
    try:
        assert node.get_parameter("backend").value == "mock"
        assert node.get_parameter(new).value == value
    finally:
        node.destroy_node()
    log = capfd.readouterr().err
    assert f"parameter '{old}' is deprecated: use '{new}'" in log
    assert "backend 'sim' is deprecated: use backend 'mock'" in log


def test_the_deprecated_fault_parameter_still_injects_at_run_time(h, capfd):
    result = h.set_param("sim_faults", "sensor_nan")
    assert result.successful, result.reason
    h.wait_for(lambda: h.get_param("mock_faults") == "sensor_nan", "mock_faults forwarded")
    h.wait_diag_level(ERROR, "ERROR from the injected fault")
    assert "parameter 'sim_faults' is deprecated: use 'mock_faults'" in capfd.readouterr().err
    result = h.set_param("sim_faults", "leek")
    assert not result.successful and "'leek'" in result.reason


def test_a_parameter_set_is_answered_while_a_mode_switch_is_in_flight():
    # A slow lock: the switch to tip mode takes about 2 s of travel.
    h = Harness(**{"mock.speed_mm_per_s": 20.0, "motion_timeout_s": 10.0})
    try:
        replies: list[Any] = []
        switch = threading.Thread(target=lambda: replies.append(h.set_tip_mode(True)))
        switch.start()
        h.wait_for(lambda: h.snapshot.activity.value == "switching", "switch in flight")
        result = h.set_param("pressure_kpa", 10.0)
        # Answered (refused: busy) while the set_tip_mode call is still waiting.
        assert not result.successful and "busy switching to tip mode" in result.reason
        assert not replies
        switch.join(WAIT_S)
        assert replies and replies[0].success, replies
    finally:
        h.close()


def test_an_old_name_on_top_of_the_params_file_still_takes_effect(context, capfd):
    # driver.yaml sets the new name; the user's old-name override must not be dropped.
    overrides = [
        Parameter("mock.speed_mm_per_s", value=60.0),
        Parameter("sim.speed_mm_s", value=600.0),
        ALONE,
    ]
    node = DriverNode(context=context, parameter_overrides=overrides)
    try:
        assert node.get_parameter("mock.speed_mm_per_s").value == 600.0
    finally:
        node.destroy_node()
    assert "overrides mock.speed_mm_per_s 60.0" in capfd.readouterr().err


def test_a_destroyed_driver_leaves_the_graph_at_once(context):
    """So that a driver started after it in the same domain does not find a twin (D4)."""
    import rclpy  # noqa: PLC0415

    probe = rclpy.create_node("graph_probe", context=context)

    def listed() -> bool:
        return ("driver", NS) in probe.get_node_names_and_namespaces()

    h = Harness()
    try:
        wait_until(listed, WAIT_S, "the driver on the graph")
    finally:
        h.close()
    wait_until(lambda: not listed(), WAIT_S, "the destroyed driver off the graph")
    assert h.node is not None  # still referenced: its going is destroy_node's, not the GC's
