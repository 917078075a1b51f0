"""Integration: two grippers side by side on one domain, through ``vel-gripper launch``.

``vel-gripper launch --gripper left_hand --gripper right_hand`` starts the driver, the sim
and the controller of each in ``/left_hand/vel_gripper`` and ``/right_hand/vel_gripper``.
Each is driven differently (left: tip mode at 60 kPa, right: full mode at 30 kPa) through a
GripperClient of its own, and neither's state may show in the other: status, pressure,
joint states, TF frames, the graph's names (disjoint but for the shared ones, README
"Several grippers"), and a fault on the left.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from xml.etree import ElementTree

import pytest
from harness import wait_until
from rclpy.node import NodeNameNonExistentError

from vel_gripper_bringup.client import GripperClient
from vel_gripper_common import qos
from vel_gripper_common.spin import spun_node
from vel_gripper_description import description_params, render_urdf

pytestmark = [pytest.mark.integration, pytest.mark.timeout(150)]

GRIPPERS = ("left_hand", "right_hand")
NAMESPACES = {g: f"/{g}/vel_gripper" for g in GRIPPERS}
#: Names every gripper shares on purpose (README "Several grippers"): ROS's own global
#: topics, /diagnostics (statuses named "<namespace>/<node>: ...") and TF (frames prefixed).
SHARED = {"/diagnostics", "/tf", "/tf_static", "/parameter_events", "/rosout"}
NODES = ("driver", "sim", "controller")
LEFT_PALM_XYZ = [0.0, 0.15, 0.0]
#: Six node processes on two busy cores: a bound on a hang, not a speed check.
READY_TIMEOUT_S = 75.0
WAIT_S = 15.0
#: Fast simulated hardware, as in test_bringup.
FAST_DRIVER = (
    "driver.mock.tau_s=0.05",
    "driver.mock.speed_mm_per_s=800.0",
    "driver.mock.homing_speed_mm_per_s=800.0",
    "driver.mock.engage_time_s=0.02",
)


class Launcher:
    """``vel-gripper launch`` as a process, its output collected on a thread."""

    def __init__(self, args: list[str]) -> None:
        cmd = [sys.executable, "-m", "vel_gripper_bringup", "launch", *args]
        self.lines: list[str] = []
        self.popen = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self.lines.append(line)

    def output(self) -> str:
        return "".join(self.lines)

    def wait_ready(self, timeout_s: float) -> None:
        def ready() -> bool:
            if self.popen.poll() is not None:
                raise AssertionError(f"the launcher exited early:\n{self.output()[-4000:]}")
            return all(f"launch: ready in {ns} " in self.output() for ns in NAMESPACES.values())

        wait_until(ready, timeout_s, "both grippers ready")

    def stop(self) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
        try:
            return self.popen.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            raise


@pytest.fixture(scope="module")
def two():
    args = [a for g in GRIPPERS for a in ("--gripper", g)]
    sets = [
        *FAST_DRIVER,
        "left_hand:sim.object=plate_22g",
        f"left_hand:sim.palm_xyz_m=[{', '.join(map(str, LEFT_PALM_XYZ))}]",
    ]
    args += [a for s in sets for a in ("--set", s)]
    started = time.monotonic()
    launcher = Launcher(args)
    try:
        launcher.wait_ready(READY_TIMEOUT_S)
        print(f"two grippers ready in {time.monotonic() - started:.1f} s")
        yield launcher
    finally:
        code = launcher.stop()
    # One teardown: SIGINT to the launcher stops all six nodes cleanly.
    assert code == 0, launcher.output()[-4000:]
    assert "all nodes stopped cleanly" in launcher.output()


@pytest.fixture(scope="module")
def clients(two):
    with (
        GripperClient(NAMESPACES["left_hand"]) as left,
        GripperClient(NAMESPACES["right_hand"]) as right,
    ):
        yield {"left_hand": left, "right_hand": right}


class Watcher:
    """Each gripper's status and pressure frame, and the /tf frames, as received."""

    def __init__(self, node) -> None:
        from sensor_msgs.msg import FluidPressure  # noqa: PLC0415
        from tf2_msgs.msg import TFMessage  # noqa: PLC0415

        from vel_gripper_interfaces.msg import GripperStatus  # noqa: PLC0415

        self.lock = threading.Lock()
        self.status: dict[str, object] = {}
        self.pressure_frames: dict[str, set[str]] = {g: set() for g in GRIPPERS}
        self.tf: dict[tuple[str, str], tuple[float, float, float]] = {}
        for g, ns in NAMESPACES.items():
            node.create_subscription(
                GripperStatus, f"{ns}/status", lambda m, g=g: self._set(g, m), qos.LATCHED_STATE
            )
            node.create_subscription(
                FluidPressure,
                f"{ns}/pressure",
                lambda m, g=g: self.pressure_frames[g].add(m.header.frame_id),
                qos.SENSOR_STREAM,
            )
        node.create_subscription(TFMessage, "/tf", self._on_tf, qos.TF)

    def _set(self, gripper: str, msg: object) -> None:
        with self.lock:
            self.status[gripper] = msg

    def _on_tf(self, msg) -> None:
        with self.lock:
            for t in msg.transforms:
                v = t.transform.translation
                self.tf[(t.header.frame_id, t.child_frame_id)] = (v.x, v.y, v.z)


@pytest.fixture(scope="module")
def watcher(two):
    import rclpy  # noqa: PLC0415

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        with spun_node("multi_gripper_watcher", context=context) as node:
            yield Watcher(node), node
    finally:
        rclpy.try_shutdown(context=context)


#: Joint states a client must receive after both setpoints are in force, before the folds
#: are compared: 1 s at the sim's 100 Hz.
SETTLE_MESSAGES = 100


def test_each_gripper_follows_only_its_own_commands(clients, watcher):
    w, _ = watcher
    left, right = clients["left_hand"], clients["right_hand"]
    started = time.monotonic()
    reply = left.set_tip_mode(True)
    assert reply.success, reply.message
    assert left.set_pressure_kpa(60.0).success
    assert right.set_pressure_kpa(30.0).success  # right stays in full mode
    ls = left.wait_for(
        lambda s: s.mode == "tip" and s.pressure_kpa is not None and abs(s.pressure_kpa - 60) < 3,
        WAIT_S,
        "left: tip mode at 60 kPa",
    )
    rs = right.wait_for(
        lambda s: s.pressure_kpa is not None and abs(s.pressure_kpa - 30) < 3,
        WAIT_S,
        "right: 30 kPa",
    )
    assert rs.mode == "full"
    wait_until(
        lambda: (
            {g: getattr(w.status.get(g), "setpoint_kpa", None) for g in GRIPPERS}
            == {"left_hand": 60.0, "right_hand": 30.0}
        ),
        WAIT_S,
        "each status with its own setpoint",
    )
    with w.lock:
        sl, sr = w.status["left_hand"], w.status["right_hand"]
    assert (sl.mode, sl.locked_folds > 0) == ("tip", True)
    assert (sr.mode, sr.locked_folds) == ("full", 0)
    # Joint states: the left's locked proximal folds stay straight, its free ones bend;
    # the right's folds all bend (less: half the pressure). Wait for the fingers to settle:
    # SETTLE_MESSAGES more joint states on each client (a sleep and a snapshot once found
    # a client with none yet: an empty finger, in a fresh-clone run).
    for c in (left, right):
        n0 = c.snapshot().joint_state_count
        c.wait_for(
            lambda st, n0=n0: st.joint_state_count >= n0 + SETTLE_MESSAGES,
            WAIT_S,
            f"{SETTLE_MESSAGES} more joint states in {c.namespace}",
        )
    ls, rs = left.snapshot(), right.snapshot()
    for finger in ("left", "right"):
        lf, rf = ls.fold_angles_rad(finger), rs.fold_angles_rad(finger)
        locked = sl.locked_folds
        assert all(abs(a) < 0.02 for a in lf[:locked]), (finger, lf)
        assert all(a > 0.05 for a in lf[locked:]), (finger, lf)
        assert all(a > 0.02 for a in rf), (finger, rf)
        assert not any(math.isclose(a, b) for a, b in zip(lf, rf, strict=True))
    assert w.pressure_frames == {
        "left_hand": {"left_hand_vel_gripper_regulator"},
        "right_hand": {"right_hand_vel_gripper_regulator"},
    }
    print(f"drive and check: {time.monotonic() - started:.1f} s")


def _names(node, gripper: str) -> set[str]:
    """Every topic and service name a gripper's nodes publish, subscribe to or offer."""
    ns = NAMESPACES[gripper]
    found: set[str] = set()
    for name in NODES:
        for query in (
            node.get_publisher_names_and_types_by_node,
            node.get_subscriber_names_and_types_by_node,
            node.get_service_names_and_types_by_node,
        ):
            found |= {topic for topic, _ in query(name, ns)}
    return found


def test_no_name_collides_but_the_documented_shared_ones(two, watcher):
    w, node = watcher
    expected = {(name, ns) for ns in NAMESPACES.values() for name in NODES}
    wait_until(
        lambda: expected <= set(node.get_node_names_and_namespaces()),
        WAIT_S,
        "the watcher to discover both grippers' nodes",
    )
    # Their endpoints come after the nodes, over discovery: wait for one of each node's.
    markers = {"clock", "joint_states", "set_tip_mode", "status", "grasp/_action/send_goal"}

    def discovered() -> bool:
        try:
            return all(
                {f"{NAMESPACES[g]}/{m}" for m in markers} | SHARED - {"/tf_static"}
                <= _names(node, g)
                for g in GRIPPERS
            )
        except NodeNameNonExistentError:
            return False

    wait_until(discovered, WAIT_S, "the watcher to discover both grippers' endpoints")
    left, right = _names(node, "left_hand"), _names(node, "right_hand")
    assert f"{NAMESPACES['left_hand']}/grasp/_action/send_goal" in left  # the query works
    assert left & right == SHARED & left & right
    assert {"/diagnostics", "/tf", "/rosout", "/parameter_events"} <= left & right
    for gripper, found in (("left_hand", left), ("right_hand", right)):
        own = NAMESPACES[gripper] + "/"
        assert {n for n in found if not n.startswith(own)} <= SHARED, gripper
        assert f"{own}clock" in found  # rule: each sim on its own clock topic, none on /clock
    topics = dict(node.get_topic_names_and_types())
    assert not node.get_publishers_info_by_topic("/clock"), topics.get("/clock")
    # TF: the sims' frames under each gripper's prefix, the world shared; the URDF's links
    # (robot_state_publisher's frames) likewise disjoint.
    wait_until(lambda: len(w.tf) >= 3, WAIT_S, "both sims' /tf")
    with w.lock:
        tf = dict(w.tf)
    assert set(tf) == {
        ("world", "left_hand_palm"),
        ("left_hand_palm", "left_hand_object"),  # only the left has an object
        ("world", "right_hand_palm"),
    }
    assert tf[("world", "left_hand_palm")] == pytest.approx(LEFT_PALM_XYZ)
    assert tf[("world", "right_hand_palm")] == pytest.approx([0.0, 0.0, 0.0])
    links = {
        g: {
            link.get("name")
            for link in ElementTree.fromstring(
                render_urdf(description_params(prefix=f"{g}_"))
            ).iter("link")
        }
        for g in GRIPPERS
    }
    assert not links["left_hand"] & links["right_hand"]
    assert {"left_hand_palm", "left_hand_left_tip"} <= links["left_hand"]


def test_a_fault_on_the_left_stays_on_the_left(clients, watcher):
    w, _ = watcher
    left, right = clients["left_hand"], clients["right_hand"]
    assert left.set_pressure_kpa(60.0).success
    assert right.set_pressure_kpa(30.0).success
    right.wait_for(lambda s: abs((s.pressure_kpa or 0) - 30) < 3, WAIT_S, "right: 30 kPa")
    assert left.set_parameter("driver", "mock_faults", "leak").success
    left.wait_for(lambda s: s.worst_diagnostic_level() == 2, WAIT_S, "the leak fault, left")
    wait_until(
        lambda: "pressure_tracking" in getattr(w.status.get("left_hand"), "faults", []),
        WAIT_S,
        "the fault in the left's status",
    )
    seen = right.snapshot().diagnostic_count
    rs = right.wait_for(
        lambda s: s.diagnostic_count >= seen + 2, WAIT_S, "two more of the right's diagnostics"
    )
    assert rs.worst_diagnostic_level() == 0, rs.diagnostics
    assert rs.diagnostics and all(
        name.startswith(f"{NAMESPACES['right_hand']}/") for name in rs.diagnostics
    )
    assert abs(rs.pressure_kpa - 30.0) < 3.0
    with w.lock:
        assert list(w.status["right_hand"].faults) == []
    assert left.set_parameter("driver", "mock_faults", "none").success
    assert right.trigger("vent").success
