"""The sim node in-process on real rclpy/Fast DDS: topics, rates, inputs, parameters, services."""

import math
import threading
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from harness import call_service, wait_until
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_common.modes import GripperMode
from vel_gripper_common.spin import SpinThread
from vel_gripper_model import FingerModel
from vel_gripper_sim.node import SimNode, SimStartupError

pytestmark = pytest.mark.node

READY_TIMEOUT_S = 10.0
SETTLE_TIMEOUT_S = 15.0
NS = "/vel_gripper"
MODEL = FingerModel()
FREE = [
    Parameter("gravity_m_s2", value=0.0),
    Parameter("opening_m", value=0.25),
    Parameter("real_time_factor", value=5.0),
]
#: Loose bounds for rates on a shared 2-core machine: the tests check behaviour, the
#: benchmarks measure speed.
#: Share of the ticks (/clock messages) that must have a joint_states message of their own
#: (best effort on one host loses few).
TICK_SHARE = 0.8
#: Ticks (/clock messages) the rate check looks at: 1 s at 100 Hz.
WINDOW_TICKS = 100
MIN_FAST_RTF = 2.0


def _stamp_s(stamp) -> float:
    return round(stamp.sec + 1e-9 * stamp.nanosec, 6)


class Harness:
    """The sim node plus a probe node on one executor in a background thread."""

    def __init__(self, context, overrides):
        self.node = SimNode(context=context, parameter_overrides=overrides)
        self.probe = rclpy.create_node("probe", namespace=NS, context=context)
        self.joints: list[tuple[float, JointState]] = []
        self.clock: list[Clock] = []
        self.lock = threading.Lock()
        self.probe.create_subscription(
            JointState, "joint_states", self._on_js, qos_profile_sensor_data
        )
        self.probe.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.pressure = self.probe.create_publisher(
            FluidPressure, "pressure", qos_profile_sensor_data
        )
        latched = QoSProfile(
            depth=1,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE,
        )
        self.mode = self.probe.create_publisher(String, "mode", latched)
        self.params = AsyncParameterClient(self.probe, f"{NS}/sim")
        self.spin = SpinThread(context)  # after the probe's subscriptions: no tick is missed
        self.spin.add(self.node)
        self.spin.add(self.probe)

    def _on_js(self, msg):
        with self.lock:
            self.joints.append((time.monotonic(), msg))

    def _on_clock(self, msg):
        with self.lock:
            self.clock.append(msg)

    def latest(self) -> JointState:
        wait_until(lambda: self.joints, READY_TIMEOUT_S, "joint_states")
        with self.lock:
            return self.joints[-1][1]

    @staticmethod
    def wait_for(predicate, timeout_s, what="condition"):
        return wait_until(predicate, timeout_s, what)

    def clock_s(self) -> float:
        """The latest /clock reading (s of sim time)."""
        wait_until(lambda: self.clock, READY_TIMEOUT_S, "/clock")
        with self.lock:
            c = self.clock[-1].clock
        return c.sec + c.nanosec * 1e-9

    def send_pressure(self, p_pa):
        self.pressure.publish(FluidPressure(fluid_pressure=float(p_pa)))

    def set_params(self, params):
        """Set atomically through the parameter service (as ros2 param would); one result."""
        assert self.params.wait_for_services(timeout_sec=READY_TIMEOUT_S), "no parameter services"
        future = self.params.set_parameters_atomically(params)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        assert done.wait(READY_TIMEOUT_S), "set_parameters timed out"
        return [future.result().result]

    def call(self, name):
        return call_service(self.probe, Trigger, name, Trigger.Request(), READY_TIMEOUT_S)

    def bend(self, side="left"):
        js = self.latest()
        n = MODEL.geometry.n_folds
        pos = js.position[:n] if side == "left" else js.position[n:]
        return sum(pos), list(pos)

    def close(self):
        self.spin.close()


@pytest.fixture
def sim(context):
    h = Harness(context, FREE)
    yield h
    h.close()


def test_joint_states_names_units_and_rate(context):
    h = Harness(context, [])  # the default scene, real time
    try:
        h.wait_for(lambda: len(h.joints) > 5, READY_TIMEOUT_S)
        n = MODEL.geometry.n_folds
        js = h.latest()
        assert js.name == [f"left_fold_{i}" for i in range(1, n + 1)] + [
            f"right_fold_{i}" for i in range(1, n + 1)
        ]
        assert len(js.position) == len(js.velocity) == len(js.effort) == 2 * n
        with h.lock:
            start, clock_start = len(h.joints), len(h.clock)
        h.wait_for(lambda: len(h.clock) >= clock_start + WINDOW_TICKS, 60.0, "ticks")
        with h.lock:
            stamps = [t for t, _ in h.joints[start:]]
            sim_stamps = {_stamp_s(m.header.stamp) for _, m in h.joints[start:]}
            clocks = h.clock[clock_start:]
        clock_stamps = {_stamp_s(c.clock) for c in clocks}
        # One message per tick of the timer, each stamped with that tick's /clock: how close
        # to 100 Hz that holds under load is a speed figure (benchmarks/load.py), and a
        # wall-clock rate here failed at 43 Hz on a loaded machine. A rate tied to markers
        # or diagnostics would carry a tenth of the /clock stamps or fewer.
        assert len(sim_stamps & clock_stamps) >= TICK_SHARE * len(clock_stamps)
        # Sim time never runs ahead of the wall at real-time factor 1 (behind is allowed: a
        # loaded machine falls behind and says so on /diagnostics).
        sim_dt = _stamp_s(clocks[-1].clock) - _stamp_s(clocks[0].clock)
        assert 0.0 < sim_dt <= 1.05 * (stamps[-1] - stamps[0]) + 0.05
    finally:
        h.close()


def test_pressure_bends_to_the_model_angle(sim):
    sim.send_pressure(80e3)
    target = float(MODEL.angle(80e3))

    def settled():
        sim.send_pressure(80e3)
        at_rest = max(abs(v) for v in sim.latest().velocity) < 1e-3
        return at_rest and abs(sim.bend("left")[0] - target) < 0.01 * target

    sim.wait_for(settled, SETTLE_TIMEOUT_S, f"the left finger at rest at {target:.4f} rad")
    assert sim.bend("right")[0] == pytest.approx(target, rel=0.01)
    js = sim.latest()
    # Free bending at rest: efforts (model moment at the fold angle) near zero.
    assert max(abs(e) for e in js.effort) < 0.02 * float(MODEL.fold_moment(80e3, 0.0))


def test_tip_mode_from_latched_topic(sim):
    sim.mode.publish(String(data="tip"))
    locked = MODEL.geometry.n_folds - 3
    target = float(MODEL.angle(100e3, locked))

    def settled():
        sim.send_pressure(100e3)
        return abs(sim.bend()[0] - target) < 0.01 * target

    # The tendon pulls the proximal folds straight at RELOCK_RATE_RAD_S before it
    # welds them, so wait for the total angle and the straight locked folds both.
    def relocked():
        return settled() and max(abs(f) for f in sim.bend()[1][:locked]) < 1e-3

    sim.wait_for(relocked, SETTLE_TIMEOUT_S)
    total, folds = sim.bend()
    assert total == pytest.approx(target, rel=0.01)
    assert max(abs(f) for f in folds[:locked]) < 1e-3
    assert min(folds[locked:]) > 0.1


def test_bad_inputs_are_ignored(sim, monkeypatch):
    """Bad readings and modes reach the node and change nothing; a sentinel shows they were read.

    Each topic gets a good sentinel after its bad messages, on the same publisher
    (delivered in order), so once the sentinel took effect the bad ones were handled.
    """
    session = sim.node.session
    received, applied = [], []
    for name, log in (("set_measured_pressure", received), ("set_mode", received)):
        original = getattr(session, name)

        def spy(value, *rest, _original=original, _log=log):
            _log.append(value)
            _original(value, *rest)
            applied.append(value)  # only reached if the session accepted it

        monkeypatch.setattr(session, name, spy)
    sentinel_pa = 51e3

    def bad_inputs_arrived():
        # Best-effort pressure may drop a message: resend until each kind was read.
        sim.send_pressure(-20e3)
        sim.send_pressure(math.nan)
        if "half" not in received:
            sim.mode.publish(String(data="half"))
        return (
            -20e3 in received
            and "half" in received
            and any(isinstance(v, float) and math.isnan(v) for v in received)
        )

    sim.wait_for(bad_inputs_arrived, READY_TIMEOUT_S, "the bad inputs to reach the node")
    sim.send_pressure(sentinel_pa)
    sim.mode.publish(String(data="tip"))
    # Wait on the spy's record, which the executor thread appends after the session took
    # the value (the world's pressure alone raced the append).
    sim.wait_for(
        lambda: sentinel_pa in applied and "tip" in applied,
        READY_TIMEOUT_S,
        "the sentinel pressure and mode",
    )
    assert session.world.pressure_pa == sentinel_pa
    assert applied in ([sentinel_pa, "tip"], ["tip", sentinel_pa]), applied
    assert session.world.mode is GripperMode.TIP


def test_parameter_validation_names_the_value(sim):
    results = sim.set_params([Parameter("object", value="banana")])
    assert not results[0].successful and "'banana'" in results[0].reason
    results = sim.set_params(
        [Parameter("object", value="{shape: cylinder, mass_kg: 0.1, diameter_m: 2}")]
    )
    assert (
        not results[0].successful and "diameter_m = 2 is outside [0.001, 0.5]" in results[0].reason
    )
    # An object wider than the opening: the combination is checked.
    results = sim.set_params(
        [Parameter("opening_m", value=0.04), Parameter("object", value="spray_bottle_435g")]
    )
    assert not results[0].successful and "does not fit the opening" in results[0].reason
    results = sim.set_params([Parameter("opening_m", value=0.5)])  # descriptor range
    assert not results[0].successful
    results = sim.set_params([Parameter("publish_rate_hz", value=50.0)])  # read-only
    assert not results[0].successful
    results = sim.set_params([Parameter("real_time_factor", value=-1.0)])
    assert not results[0].successful
    # Tip mode must lock a fold: n_folds free folds is refused, as the driver does.
    n = MODEL.geometry.n_folds
    results = sim.set_params([Parameter("tip_free_folds", value=n)])
    assert not results[0].successful
    assert sim.node.get_parameter("tip_free_folds").value == 3
    results = sim.set_params([Parameter("lock_law", value="elastic")])
    assert not results[0].successful and "lock_law = 'elastic' must be one of" in results[0].reason
    assert sim.node.session.world.config.lock_law == "rigid"
    # Nothing changed.
    assert sim.node.get_parameter("object").value == "none"
    assert sim.node.get_parameter("opening_m").value == 0.25
    assert sim.node.session.world.config.obj is None
    # A good spec is applied.
    results = sim.set_params(
        [Parameter("opening_m", value=0.07), Parameter("object", value="spray_bottle_435g")]
    )
    assert results[0].successful
    assert sim.node.session.world.config.obj.mass_kg == pytest.approx(0.435)


def test_startup_rejects_bad_object(context):
    with pytest.raises(SimStartupError, match="'banana'"):
        SimNode(context=context, parameter_overrides=[Parameter("object", value="banana")])


def test_object_pose_wrench_release_and_reset(context):
    overrides = [Parameter("object", value="block_202g"), Parameter("real_time_factor", value=5.0)]
    h = Harness(context, overrides)
    poses: list[PoseStamped] = []
    wrenches: list[WrenchStamped] = []
    markers: list[MarkerArray] = []
    h.probe.create_subscription(MarkerArray, "markers", markers.append, 10)
    h.probe.create_subscription(PoseStamped, "object_pose", poses.append, qos_profile_sensor_data)
    h.probe.create_subscription(
        WrenchStamped, "grasp_wrench", wrenches.append, qos_profile_sensor_data
    )
    try:
        h.wait_for(lambda: poses, READY_TIMEOUT_S, "no object_pose")
        h.wait_for(lambda: markers, READY_TIMEOUT_S, "no markers")
        kinds = [(m.ns, m.type) for m in markers[-1].markers]
        n = MODEL.geometry.n_folds
        assert kinds.count(("left_finger", Marker.CUBE)) == n
        assert kinds.count(("right_finger", Marker.CUBE)) == n
        assert ("object", Marker.CUBE) in kinds
        y0 = poses[-1].pose.position.y
        assert poses[-1].header.frame_id == "palm"

        def squeezed():
            h.send_pressure(100e3)
            return wrenches and wrenches[-1].wrench.force.y > 0.0 and h.bend()[0] > 0.3

        h.wait_for(squeezed, SETTLE_TIMEOUT_S)
        released_at = h.clock_s()
        resp = h.call("release_object")
        assert resp.success

        def streaming(until):
            """``until()``, while the pressure stream stays live, as the driver's does (a
            stale stream relaxes the fingers)."""

            def check():
                h.send_pressure(100e3)
                return until()

            return check

        h.wait_for(
            streaming(lambda: h.clock_s() - released_at >= 5.0),
            3 * READY_TIMEOUT_S,
            "5 s of sim time",
        )
        h.wait_for(
            streaming(
                lambda: (
                    wrenches[-1].header.stamp.sec + 1e-9 * wrenches[-1].header.stamp.nanosec
                    >= released_at + 5.0
                )
            ),
            READY_TIMEOUT_S,
            "a wrench stamped 5 s after release",
        )
        weight = 0.202 * 9.81
        assert wrenches[-1].wrench.force.y == pytest.approx(weight, rel=0.1)
        assert abs(poses[-1].pose.position.y - y0) < 0.01  # held
        resp = h.call("reset")
        assert resp.success and "reset" in resp.message
        h.wait_for(lambda: abs(poses[-1].pose.position.y - y0) < 1e-4, READY_TIMEOUT_S)
    finally:
        h.close()


def test_fast_real_time_factor_and_diagnostics(context):
    h = Harness(context, [Parameter("real_time_factor", value=8.0)])
    diags: list[DiagnosticArray] = []
    h.probe.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    try:
        h.wait_for(lambda: len(h.clock) > 5, READY_TIMEOUT_S)
        with h.lock:
            c0, t0 = h.clock[-1], time.monotonic()
        time.sleep(1.5)
        with h.lock:
            c1, t1 = h.clock[-1], time.monotonic()
        sim_dt = (c1.clock.sec - c0.clock.sec) + (c1.clock.nanosec - c0.clock.nanosec) * 1e-9
        # 8x requested; the achieved factor is a speed figure (benchmarks/sim.py). Here:
        # the factor is applied (sim time runs clearly faster than the wall).
        assert sim_dt / (t1 - t0) > MIN_FAST_RTF
        h.wait_for(lambda: diags, READY_TIMEOUT_S, "no /diagnostics")
        status = diags[-1].status[0]
        values = {kv.key: kv.value for kv in status.values}
        assert "physics" in status.name
        assert values["real_time_factor_requested"] == "8.0"
        assert float(values["real_time_factor_measured"]) > MIN_FAST_RTF
        assert values["mode"] == "full" and values["object"] == "none"
    finally:
        h.close()


def test_the_tick_loop_runs_beside_the_executor_and_holds_the_callback_lock(context):
    """Ticks come from the node's own thread (no executor spins here), never while an
    executor callback holds ``callback_lock``, and stop with destroy_node."""
    node = SimNode(context=context, parameter_overrides=FREE)
    try:
        wait_until(lambda: node._ticks > 5, READY_TIMEOUT_S, "ticks without an executor")
        with node.callback_lock:  # as a service or subscription callback holds it
            held_at = node._ticks
            time.sleep(0.2)  # twenty periods at 100 Hz in which no tick may run
            assert node._ticks == held_at
        wait_until(lambda: node._ticks > held_at, READY_TIMEOUT_S, "ticks after the lock")
    finally:
        node.destroy_node()
    assert not node._ticker.is_alive()


def test_a_tick_that_raises_is_counted_and_the_loop_keeps_its_period(context):
    """The net under the tick loop: each failure counted and logged, the loop alive and on
    its period grid (a deadline left behind would make it spin)."""
    node = SimNode(context=context, parameter_overrides=FREE)  # 100 Hz
    failures: list[float] = []

    def failing(wall_s: float) -> None:
        failures.append(wall_s)
        raise RuntimeError("tick failed on purpose")

    try:
        node._tick_once = failing
        wait_until(lambda: node.callback_errors >= 10, READY_TIMEOUT_S, "failed ticks counted")
        start = len(failures)
        time.sleep(0.5)  # 50 periods; a spinning loop would fail thousands of times
        assert node._ticker.is_alive()
        assert len(failures) - start < 200
        assert node.callback_errors == len(failures)
    finally:
        node.destroy_node()
