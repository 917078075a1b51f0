"""The live node: the gripper's topics in, a Foxglove WebSocket and the page out.

It subscribes to the sim's and the driver's topics (joint states, markers, object pose,
grasp wrench, finger contact, ``/tf``, pressure, mode, status, ``/diagnostics``), keeps
them in a :class:`~vel_gripper_live.scene.LiveScene`, and sends a frame of it as JSON on
the Foxglove channel ``<namespace>/live/scene``: at most ``frame_rate_hz`` frames a second
(the 100 Hz joint states are coalesced: one frame per slot of a fixed grid of frame
periods, :mod:`~vel_gripper_live.pacing`; the newest state wins), and one more when the
data goes stale. The same process serves the page (:mod:`vel_gripper_live.web`). The clients reach
the Foxglove server (loopback only) through :mod:`vel_gripper_live.guard`, which closes a
client that sends garbage.

Both servers bind to ``host`` (default 127.0.0.1: this machine only). Neither has any
authentication: another host (``host:=0.0.0.0``) lets everyone who reaches the port
watch the gripper's state, so the node warns when it binds to anything but loopback.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import foxglove
from diagnostic_msgs.msg import DiagnosticArray
from foxglove.channels import SceneUpdateChannel
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from vel_gripper_common import names, qos
from vel_gripper_common.process import run_node
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_live import inputs
from vel_gripper_live.foxglove_scene import scene_update
from vel_gripper_live.guard import Guard
from vel_gripper_live.pacing import FramePacer
from vel_gripper_live.scene import LiveScene
from vel_gripper_live.web import PageServer

NODE_NAME = "live"
#: The Foxglove channel of the page's frames, under the node's namespace.
SCENE_CHANNEL = "live/scene"
#: Hosts that only this machine reaches; anything else earns the warning.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
FRAME_RATE_RANGE_HZ = (1.0, 120.0)
STALE_RANGE_S = (0.05, 60.0)
#: The server's per-client queue (messages): a slow client loses its oldest frames
#: instead of holding up the others (foxglove-sdk drops the oldest data message).
CLIENT_BACKLOG = 64


#: The node's parameters and their defaults (the README's table is checked against these).
DEFAULTS: dict[str, str | int | float] = {
    "host": "127.0.0.1",
    "port": 8780,
    "ws_port": 8765,
    "frame_rate_hz": 50.0,
    "stale_after_s": 1.0,
    "record": "",
}


class LiveStartupError(RuntimeError):
    """A parameter out of range, or a port that cannot be bound."""


def _check_port(name: str, value: int) -> int:
    if not 0 <= value <= 65535:
        raise LiveStartupError(f"{name} {value} is not a TCP port (0..65535; 0: any free one)")
    return value


def _check_range(name: str, value: float, limits: tuple[float, float]) -> float:
    if not limits[0] <= value <= limits[1]:
        raise LiveStartupError(f"{name} {value} is outside [{limits[0]:g}, {limits[1]:g}]")
    return value


class LiveNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        host = str(self.declare_parameter("host", DEFAULTS["host"]).value)
        port = _check_port("port", int(self.declare_parameter("port", DEFAULTS["port"]).value))
        ws_port = _check_port(
            "ws_port", int(self.declare_parameter("ws_port", DEFAULTS["ws_port"]).value)
        )
        rate = float(self.declare_parameter("frame_rate_hz", DEFAULTS["frame_rate_hz"]).value)
        self._pacer = FramePacer(1.0 / _check_range("frame_rate_hz", rate, FRAME_RATE_RANGE_HZ))
        stale = float(self.declare_parameter("stale_after_s", DEFAULTS["stale_after_s"]).value)
        self.scene = LiveScene(stale_after_s=_check_range("stale_after_s", stale, STALE_RANGE_S))
        record = str(self.declare_parameter("record", DEFAULTS["record"]).value)
        self._fox = foxglove.Context()
        topic = f"{self.get_namespace().rstrip('/')}/{SCENE_CHANNEL}"
        self._channel = foxglove.Channel(topic, message_encoding="json", context=self._fox)
        # The same frame for the Foxglove app's 3D panel, built only while someone listens.
        self._scene3d = SceneUpdateChannel(f"{topic}_3d", context=self._fox)
        try:
            self._mcap = foxglove.open_mcap(record, context=self._fox) if record else None
        except Exception as exc:  # foxglove raises its own (FoxgloveError) for a file that exists
            raise LiveStartupError(f"cannot record to {record!r}: {exc}") from None
        # The SDK's server on loopback only; clients reach it through the guard.
        self._server = foxglove.start_server(
            name=f"vel_gripper live ({self.get_namespace()})",
            host="127.0.0.1",
            port=0,
            context=self._fox,
            message_backlog_size=CLIENT_BACKLOG,
        )
        try:
            self._guard = Guard(host, ws_port, self._server.port)
        except OSError as exc:
            self._server.stop()
            raise LiveStartupError(
                f"cannot serve the Foxglove WebSocket on {host}:{ws_port}: {exc}"
            ) from None
        try:
            self._page = PageServer(host, port, self._guard.port, topic)
        except OSError as exc:
            self._guard.stop()
            self._server.stop()
            raise LiveStartupError(f"cannot serve the page on {host}:{port}: {exc}") from None
        self.frames_sent = 0
        self._was_stale = True
        self._subscribe()
        self.create_timer(self._pacer.period_s, self._on_timer)
        if host not in LOOPBACK_HOSTS:
            self.get_logger().warning(
                f"serving on {host}: not only this machine. The live view has no "
                "authentication; everyone who reaches these ports sees the gripper's state"
            )
        self.get_logger().info(
            f"live view: http://{_url_host(host)}:{self._page.port}/ (Foxglove WebSocket "
            f"ws://{_url_host(host)}:{self._guard.port}, channel {topic}; the SDK's own "
            f"server behind it: ws://127.0.0.1:{self._server.port})"
        )

    def _subscribe(self) -> None:
        sub = self.create_subscription
        sub(JointState, names.JOINT_STATES_TOPIC, self._on_joints, qos.SENSOR_STREAM)
        sub(MarkerArray, names.MARKERS_TOPIC, self._on_markers, qos.DIAGNOSTICS)
        sub(PoseStamped, names.OBJECT_POSE_TOPIC, self._on_pose, qos.SENSOR_STREAM)
        sub(WrenchStamped, names.GRASP_WRENCH_TOPIC, self._on_wrench, qos.SENSOR_STREAM)
        sub(WrenchStamped, names.FINGER_CONTACT_TOPIC, self._on_finger_contact, qos.SENSOR_STREAM)
        sub(TFMessage, names.TF_TOPIC, self._on_tf, qos.TF)
        sub(FluidPressure, names.PRESSURE_TOPIC, self._on_pressure, qos.SENSOR_STREAM)
        sub(String, names.MODE_TOPIC, self._on_mode, qos.LATCHED_STATE)
        sub(GripperStatus, names.STATUS_TOPIC, self._on_status, qos.LATCHED_STATE)
        sub(DiagnosticArray, names.DIAGNOSTICS_TOPIC, self._on_diagnostics, qos.DIAGNOSTICS)

    # -- inputs: each updates the scene and asks for a frame -----------------------
    def _on_joints(self, msg: JointState) -> None:
        folds = inputs.folds_of(msg)
        if folds is not None:
            self.scene.on_joints(inputs.stamp_ns(msg.header.stamp), folds, time.monotonic())
            self._changed()

    def _on_markers(self, msg: MarkerArray) -> None:
        self.scene.on_markers(inputs.marker_scene(msg), time.monotonic())
        self._changed()

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose
        pose = (float(p.position.x), float(p.position.y), inputs.yaw_of(p.orientation))
        self.scene.on_object_pose(inputs.stamp_ns(msg.header.stamp), pose, time.monotonic())
        self._changed()

    def _on_wrench(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        self.scene.grasp_force_n = float((f.x**2 + f.y**2 + f.z**2) ** 0.5)
        self.scene.heard("grasp_wrench", time.monotonic())

    def _on_finger_contact(self, msg: WrenchStamped) -> None:
        f = msg.wrench.force
        self.scene.finger_force_n = float((f.x**2 + f.y**2 + f.z**2) ** 0.5)
        self.scene.heard("finger_contact", time.monotonic())

    def _on_tf(self, msg: TFMessage) -> None:
        for t in msg.transforms:
            tr = t.transform.translation
            yaw = inputs.yaw_of(t.transform.rotation)
            self.scene.frames[t.child_frame_id] = (t.header.frame_id, tr.x, tr.y, yaw)
        self.scene.heard("tf", time.monotonic())

    def _on_pressure(self, msg: FluidPressure) -> None:
        self.scene.pressure_kpa = float(msg.fluid_pressure) / 1000.0
        self.scene.heard("pressure", time.monotonic())
        self._changed()

    def _on_mode(self, msg: String) -> None:
        self.scene.driver.mode = str(msg.data)
        self._changed()

    def _on_status(self, msg: GripperStatus) -> None:
        d = self.scene.driver
        d.mode, d.setpoint_kpa = str(msg.mode), float(msg.setpoint_kpa)
        d.free_folds, d.locked_folds = int(msg.free_folds), int(msg.locked_folds)
        d.tendon_engaged, d.tendon_moving = bool(msg.tendon_engaged), bool(msg.tendon_moving)
        d.faults = tuple(str(f) for f in msg.faults)
        self.scene.heard("status", time.monotonic())
        self._changed()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            level = status.level  # a byte in rclpy (b"\x02"); an int elsewhere
            level = level[0] if isinstance(level, bytes) else int(level)
            self.scene.on_diagnostic(str(status.name), level, str(status.message))
        self._changed()

    # -- output ---------------------------------------------------------------------
    def _changed(self) -> None:
        """Send a frame now if this frame slot has none yet; else the timer sends it."""
        if self._pacer.changed(time.monotonic()):
            self._emit()

    def _on_timer(self) -> None:
        """The trailing frame of a burst (within the rate), and the turn to stale."""
        now = time.monotonic()
        if self._pacer.tick(now) or self.scene.stale(now) != self._was_stale:
            self._emit()

    def _emit(self) -> None:
        now = time.monotonic()
        frame = self.scene.frame(now)
        self._was_stale = frame["stale"]
        self._pacer.sent(now)
        now_ns = time.time_ns()
        self._channel.log(frame, log_time=now_ns)
        if self._scene3d.has_sinks():
            m = self.scene.markers
            frame_id = m.frame_id if m is not None and m.frame_id else names.PALM_FRAME
            self._scene3d.log(scene_update(frame, frame_id, now_ns), log_time=now_ns)
        self.frames_sent += 1

    def close(self) -> None:
        """Stop both servers and finish the recording."""
        self._page.stop()
        self._guard.stop()
        self._server.stop()
        if self._mcap is not None:
            self._mcap.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def _url_host(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_live`` and ``ros2 run vel_gripper_live live``.

    Returns 0 after SIGINT or SIGTERM, 1 on a bad parameter or a port in use.
    """

    def build() -> tuple[LiveNode, SingleThreadedExecutor]:
        node = LiveNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        return node, executor

    return run_node(
        build,
        args=args if args is not None else sys.argv,
        startup_errors=(LiveStartupError,),
        logger_name=NODE_NAME,
    )


if __name__ == "__main__":
    sys.exit(main())
