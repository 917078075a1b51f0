"""The managed driver from another process: every transition through the standard
lifecycle services, and the commands each state without an active controller refuses."""

import contextlib
import signal
import threading
from collections.abc import Iterator

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import PROCESS_READY_S, Proc, call_service, wait_until
from lifecycle_msgs.msg import State, Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common.qos import DIAGNOSTICS, LATCHED_STATE, LATEST_COMMAND
from vel_gripper_common.spin import SpinThread
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

pytestmark = pytest.mark.integration

FAST = ("-p", "mock.speed_mm_per_s:=600.0", "-p", "mock.homing_speed_mm_per_s:=600.0")
VENTED_KPA = 3.0  # the driver's mode-switch limit: "vented"


class Peer:
    """A client node here for the driver in ``ns``: services, status and diagnostics."""

    def __init__(self, context, ns: str) -> None:
        self.ns = ns
        self.spin = SpinThread(context)
        self.node = self.spin.node(f"lifecycle_peer{ns.replace('/', '_')}")
        self.cond = threading.Condition()
        self.statuses: list[GripperStatus] = []
        self.lifecycle: list[DiagnosticStatus] = []
        self.node.create_subscription(GripperStatus, f"{ns}/status", self._on_status, LATCHED_STATE)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, DIAGNOSTICS)
        self.setpoint = self.node.create_publisher(
            Float64, f"{ns}/pressure_setpoint", LATEST_COMMAND
        )

    def _on_status(self, msg: GripperStatus) -> None:
        with self.cond:
            self.statuses.append(msg)
            self.cond.notify_all()

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self.cond:
            self.lifecycle += [s for s in msg.status if s.name == f"{self.ns}/driver: lifecycle"]
            self.cond.notify_all()

    def call(self, srv_type, name: str, request=None):
        request = request if request is not None else srv_type.Request()
        return call_service(self.node, srv_type, f"{self.ns}/{name}", request, PROCESS_READY_S)

    def change_state(self, transition_id: int) -> bool:
        request = ChangeState.Request(transition=Transition(id=transition_id))
        return self.call(ChangeState, "driver/change_state", request).success

    def state(self) -> int:
        return self.call(GetState, "driver/get_state").current_state.id

    def set_pressure(self, kpa: float, settle_s: float = 0.0) -> SetPressure.Response:
        request = SetPressure.Request(pressure_kpa=kpa, settle_timeout_s=settle_s)
        return self.call(SetPressure, "set_pressure", request)

    def set_pressure_parameter(self, kpa: float):
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=kpa)
        request = SetParameters.Request(parameters=[Parameter(name="pressure_kpa", value=value)])
        return self.call(SetParameters, "driver/set_parameters", request).results[0]

    def pressure_parameter(self) -> float:
        request = GetParameters.Request(names=["pressure_kpa"])
        return self.call(GetParameters, "driver/get_parameters", request).values[0].double_value

    def wait_lifecycle(self, predicate, what: str) -> DiagnosticStatus:
        return wait_until(
            lambda: self.lifecycle and predicate(self.lifecycle[-1]) and self.lifecycle[-1],
            PROCESS_READY_S,
            what,
            condition=self.cond,
        )

    def wait_status(self, predicate, what: str) -> GripperStatus:
        return wait_until(
            lambda: self.statuses and predicate(self.statuses[-1]) and self.statuses[-1],
            PROCESS_READY_S,
            what,
            condition=self.cond,
        )

    def assert_commands_refused(self, reason: str) -> None:
        """Every command that pressurises or moves the lock is refused, naming ``reason``."""
        replies = {
            "set_pressure": self.set_pressure(40.0),
            "set_tip_mode": self.call(SetBool, "set_tip_mode", SetBool.Request(data=True)),
            "set_tip_mode full": self.call(SetBool, "set_tip_mode", SetBool.Request(data=False)),
            "home_tendon": self.call(Trigger, "home_tendon"),
            "set_effective_length": self.call(
                SetEffectiveLength, "set_effective_length", SetEffectiveLength.Request(free_folds=4)
            ),
        }
        for what, reply in replies.items():
            assert not reply.success and reason in reply.message, (what, reply.message)
        result = self.set_pressure_parameter(40.0)
        assert not result.successful and reason in result.reason, result.reason
        assert self.pressure_parameter() == 0.0

    def close(self) -> None:
        self.spin.close()


@contextlib.contextmanager
def unconfigured_driver(context, ns: str, *params: str) -> Iterator[tuple[Proc, Peer]]:
    """A driver process in ``ns`` started with autostart false and ``params`` (``-p``
    pairs), and a peer for it; on exit it must stop on SIGTERM with 0 and no traceback."""
    args = ("-p", "autostart:=false", *params, "-r", f"__ns:={ns}")
    driver = Proc("-m", "vel_gripper_driver", "--ros-args", *args)
    peer = Peer(context, ns)
    try:
        driver.wait_line("unconfigured (autostart false)")
        yield driver, peer
    finally:
        peer.close()
        code = driver.finish(signal.SIGTERM)
    assert code == 0, driver.output
    assert "Traceback" not in driver.output


def test_every_transition_from_another_process(context):
    with unconfigured_driver(context, "/lifecycle_test", *FAST) as (driver, peer):
        assert peer.state() == State.PRIMARY_STATE_UNCONFIGURED
        peer.wait_lifecycle(
            lambda s: s.level == DiagnosticStatus.WARN and "unconfigured" in s.message,
            "lifecycle WARN unconfigured on /diagnostics",
        )
        peer.assert_commands_refused("unconfigured")
        reply = peer.call(Trigger, "vent")
        assert reply.success and "nothing to vent" in reply.message, reply.message

        # configure: the backend opens, homes, and the driver is inactive.
        assert peer.change_state(Transition.TRANSITION_CONFIGURE)
        assert peer.state() == State.PRIMARY_STATE_INACTIVE
        status = peer.wait_status(lambda s: s.tendon_homed, "a homed lock after configure")
        assert status.measured_kpa < VENTED_KPA
        peer.assert_commands_refused("inactive")
        for _ in range(20):  # a stream is refused too: the pressure stays vented
            peer.setpoint.publish(Float64(data=60.0))
        peer.wait_lifecycle(
            lambda s: s.level == DiagnosticStatus.WARN and s.message.startswith("inactive"),
            "lifecycle WARN inactive",
        )
        high = [(s.measured_kpa, s.setpoint_kpa) for s in peer.statuses if s.measured_kpa >= 3.0]
        assert not high, f"pressurised while inactive (measured, setpoint kPa): {high}"

        # activate: commands run; deactivate vents and refuses them again.
        assert peer.change_state(Transition.TRANSITION_ACTIVATE)
        assert peer.state() == State.PRIMARY_STATE_ACTIVE
        reply = peer.set_pressure(60.0, settle_s=5.0)
        assert reply.success, reply.message
        peer.wait_lifecycle(lambda s: s.level == DiagnosticStatus.OK, "lifecycle OK when active")
        assert peer.change_state(Transition.TRANSITION_DEACTIVATE)
        assert peer.state() == State.PRIMARY_STATE_INACTIVE
        peer.wait_status(lambda s: s.measured_kpa < VENTED_KPA, "vented after deactivate")
        peer.assert_commands_refused("inactive")

        # An unavailable transition is refused and changes nothing.
        assert not peer.change_state(Transition.TRANSITION_CONFIGURE)
        assert peer.state() == State.PRIMARY_STATE_INACTIVE

        # cleanup closes the backend; configure and activate bring it back.
        assert peer.change_state(Transition.TRANSITION_CLEANUP)
        assert peer.state() == State.PRIMARY_STATE_UNCONFIGURED
        peer.assert_commands_refused("unconfigured")
        assert peer.change_state(Transition.TRANSITION_CONFIGURE)
        assert peer.change_state(Transition.TRANSITION_ACTIVATE)
        reply = peer.call(SetBool, "set_tip_mode", SetBool.Request(data=True))
        assert reply.success and reply.message == "now in tip mode (3 free, 7 locked of 10)", (
            reply.message
        )

        # shutdown from active: vented, closed, finalized; the process stays up.
        assert peer.set_pressure(50.0, settle_s=5.0).success
        assert peer.change_state(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert peer.state() == State.PRIMARY_STATE_FINALIZED
        peer.assert_commands_refused("finalized")
        assert driver.popen.poll() is None
    assert "backend closed: shutdown: venting from" in driver.output  # it was pressurised


def test_a_failed_configure_reports_why_and_stays_unconfigured(context):
    serial = ("-p", "backend:=serial", "-p", "serial_port:=/nonexistent/velg")
    with unconfigured_driver(context, "/lifecycle_fail_test", *serial) as (driver, peer):
        assert not peer.change_state(Transition.TRANSITION_CONFIGURE)
        assert peer.state() == State.PRIMARY_STATE_UNCONFIGURED
        status = peer.wait_lifecycle(
            lambda s: s.level == DiagnosticStatus.ERROR, "lifecycle ERROR after configure"
        )
        assert "cannot open serial port" in status.message and "/nonexistent/velg" in status.message
        peer.assert_commands_refused("unconfigured")
        driver.wait_line("lifecycle configure failed")
