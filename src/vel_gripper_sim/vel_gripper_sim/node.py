"""The sim node: a thin rclpy layer over :class:`~vel_gripper_sim.session.SimSession`.

ROS API (DESIGN.md), names relative to the default namespace ``/vel_gripper``:

* in: ``pressure`` (sensor_msgs/FluidPressure, Pa, sensor-data QoS) and ``mode``
  (std_msgs/String ``full`` | ``tip``, transient local depth 1) from the driver;
* out: ``joint_states`` (JointState: ``left_fold_1..N``, ``right_fold_1..N``,
  rad, rad/s, N m), ``object_pose`` (PoseStamped), ``grasp_wrench``
  (WrenchStamped, on the object, N and N m), ``markers`` (MarkerArray), all
  stamped in sim time; ``/clock`` (rosgraph_msgs/Clock); ``/diagnostics``;
* services: ``reset`` (fresh scene, same inputs, clears a latched blow-up) and
  ``release_object`` (take the object's support away, i.e. lift) (Trigger);
* parameters: ``object``, ``opening_m``, ``gravity_m_s2``, ``tip_free_folds``,
  ``inertia_scale`` (rebuild the scene), ``real_time_factor``, and read-only
  ``publish_rate_hz``, ``marker_rate_hz``, ``frame_id``.

The world frame ``frame_id`` is the sim plane: x across the gripper, y up
(the fingers point to -y), z out of the plane.

One timer at ``publish_rate_hz`` advances the physics by the sim time due at
the real-time factor (in whole time steps, within
:data:`TICK_BUDGET_FRACTION` of the period, so a machine too slow for the factor
falls behind and says so on ``/diagnostics``) and publishes; subscriptions and
services run between ticks.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import (
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_common.parameters import descriptor
from vel_gripper_model import FingerModel
from vel_gripper_sim.objects import BOX_SHAPES, ROUND_SHAPES, ObjectSpec, parse_object_spec
from vel_gripper_sim.session import MAX_REAL_TIME_FACTOR, Pacing, SimSession
from vel_gripper_sim.world import MAX_GRAVITY_M_S2, MAX_INERTIA_SCALE, MAX_OPENING_M, SceneConfig

NODE_NAME = "sim"
DEFAULT_NAMESPACE = "/vel_gripper"
DIAGNOSTICS_PERIOD_S = 1.0
LOG_THROTTLE_S = 2.0
#: Sim slower than this fraction of the requested real-time factor is a warning.
RTF_WARN_FRACTION = 0.9
#: Share of a timer period the physics may use, leaving the rest for callbacks.
TICK_BUDGET_FRACTION = 0.7
SCENE_PARAMS = ("object", "opening_m", "gravity_m_s2", "tip_free_folds", "inertia_scale")


def _stamp(sim_s: float) -> Time:
    ns = round(sim_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _yaw_quaternion(angle_rad: float) -> tuple[float, float]:
    """(z, w) of the rotation by ``angle_rad`` about z."""
    return math.sin(angle_rad / 2.0), math.cos(angle_rad / 2.0)


class SimStartupError(RuntimeError):
    """The node's parameters do not make a valid scene; the message says why."""


class SimNode(Node):
    """The ``sim`` node; ``model`` defaults to the model's placeholder finger."""

    def __init__(self, model: Any | None = None, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **node_kwargs)
        self._model = model or FingerModel()
        self._n_folds = int(self._model.geometry.n_folds)
        self._session: SimSession | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        try:
            self._declare_parameters()
            self._session = SimSession(self._model, self._scene_from_params(), self._pacing())
        except (ParameterException, ValueError) as exc:
            raise SimStartupError(f"invalid parameter: {exc}") from None

        latched = QoSProfile(
            depth=1,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE,
        )
        self.create_subscription(
            FluidPressure, "pressure", self._on_pressure, qos_profile_sensor_data
        )
        self.create_subscription(String, "mode", self._on_mode, latched)
        self._joint_pub = self.create_publisher(JointState, "joint_states", qos_profile_sensor_data)
        self._pose_pub = self.create_publisher(PoseStamped, "object_pose", qos_profile_sensor_data)
        self._wrench_pub = self.create_publisher(
            WrenchStamped, "grasp_wrench", qos_profile_sensor_data
        )
        self._marker_pub = self.create_publisher(MarkerArray, "markers", 10)
        self._clock_pub = self.create_publisher(Clock, "/clock", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_service(Trigger, "reset", self._on_reset)
        self.create_service(Trigger, "release_object", self._on_release)
        self._names = [
            f"{side}_fold_{i + 1}" for side in ("left", "right") for i in range(self._n_folds)
        ]
        rate = self._param("publish_rate_hz")
        self._marker_every = max(1, round(rate / self._param("marker_rate_hz")))
        self._ticks = 0
        self._wall_start = time.monotonic()
        self._sim_start = 0.0
        self._timer_period_s = 1.0 / rate
        self._timer = self.create_timer(self._timer_period_s, self._on_tick)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        res = self._session.world.resolution
        self.get_logger().info(
            f"ready: object {self._param('object')!r}, dt {res.dt_s * 1e3:.3f} ms, "
            f"{res.segments_per_fold} segment(s)/fold, real-time factor "
            f"{self._param('real_time_factor')}"
        )

    @property
    def session(self) -> SimSession:
        assert self._session is not None
        return self._session

    # -- parameters ------------------------------------------------------------
    def _declare_parameters(self) -> None:
        d = self.declare_parameter
        d(
            "object",
            "none",
            descriptor(
                "object spec: none, a preset (plate_22g, knife_78g, block_202g, block_207g, "
                "spray_bottle_435g, ball_60mm, cylinder_40mm) or a YAML mapping like "
                "{shape: cylinder, diameter_m: 0.05, mass_kg: 0.2, friction: 0.8}"
            ),
        )
        d(
            "opening_m",
            0.06,
            descriptor("gap between the finger faces in m", float_range=(0.005, MAX_OPENING_M)),
        )
        d(
            "gravity_m_s2",
            9.81,
            descriptor(
                "gravity along -y (fingers point down) in m/s^2; 0 for a horizontal test",
                float_range=(0.0, MAX_GRAVITY_M_S2),
            ),
        )
        d(
            "tip_free_folds",
            3,
            descriptor(
                "folds left free in tip mode (match the driver's)",
                int_range=(1, self._n_folds),
            ),
        )
        d(
            "inertia_scale",
            0.0,
            descriptor(
                "multiplies the segments' rotational inertia (1: physical); larger allows a "
                "longer time step, statics and gravity unchanged; 0: automatic (the "
                "quasi-static rule: scaled without an object, physical with one)",
                float_range=(0.0, MAX_INERTIA_SCALE),
            ),
        )
        d(
            "real_time_factor",
            1.0,
            descriptor("sim seconds per wall second", float_range=(0.01, MAX_REAL_TIME_FACTOR)),
        )
        d(
            "publish_rate_hz",
            100.0,
            descriptor(
                "rate of stepping and of the state topics in Hz (wall clock)",
                read_only=True,
                float_range=(10.0, 1000.0),
            ),
        )
        d(
            "marker_rate_hz",
            10.0,
            descriptor("rate of the markers topic in Hz", read_only=True, float_range=(0.1, 100.0)),
        )
        d("frame_id", "vel_gripper_palm", descriptor("frame of the sim plane", read_only=True))

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _scene_from_params(self, changes: dict[str, Any] | None = None) -> SceneConfig:
        """SceneConfig from the parameters (with ``changes`` applied); ValueError if invalid."""
        values = {n: self._param(n) for n in SCENE_PARAMS if self.has_parameter(n)}
        values.update(changes or {})
        obj: ObjectSpec | None = parse_object_spec(values.get("object", "none"))
        kwargs = {k: v for k, v in values.items() if k != "object"}
        return SceneConfig(obj=obj, **kwargs)

    def _pacing(self, rtf: float | None = None) -> Pacing:
        return Pacing(rtf if rtf is not None else self._param("real_time_factor"))

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate only: build the candidate scene (a throwaway world) and pacing."""
        changes = {p.name: p.value for p in params if p.name in SCENE_PARAMS}
        try:
            if changes:
                scene = self._scene_from_params(changes)
                if self._session is not None:
                    self._session.check(scene)
            for p in params:
                if p.name == "real_time_factor":
                    self._pacing(p.value)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        """Apply validated values (start-up builds the session from all of them)."""
        if self._session is None:
            return
        names = {p.name for p in params}
        if names & set(SCENE_PARAMS):
            self._session.reconfigure(self._scene_from_params())
            self.get_logger().info(f"scene rebuilt: {sorted(names & set(SCENE_PARAMS))}")
        if "real_time_factor" in names:
            self._session.set_pacing(self._pacing())

    # -- inputs ----------------------------------------------------------------
    def _on_pressure(self, msg: FluidPressure) -> None:
        try:
            self.session.set_measured_pressure(msg.fluid_pressure)
        except ValueError as exc:
            self.get_logger().warning(
                f"ignored pressure: {exc}", throttle_duration_sec=LOG_THROTTLE_S
            )

    def _on_mode(self, msg: String) -> None:
        try:
            self.session.set_mode(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f"ignored mode: {exc}", throttle_duration_sec=LOG_THROTTLE_S)

    def _on_reset(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        self.session.reset()
        resp.success = True
        resp.message = (
            f"scene reset at sim time {self.session.sim_time_s:.3f} s "
            f"(pressure {self.session.world.pressure_pa:.0f} Pa, {self.session.world.mode} mode)"
        )
        return resp

    def _on_release(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success = self.session.release_object()
        resp.message = (
            "object released" if resp.success else "the scene has no object (object:=none)"
        )
        return resp

    # -- output ----------------------------------------------------------------
    def _on_tick(self) -> None:
        session = self.session
        session.tick(time.monotonic(), TICK_BUDGET_FRACTION * self._timer_period_s)
        st = session.state()
        stamp = _stamp(session.sim_time_s)
        frame = self._param("frame_id")
        self._clock_pub.publish(Clock(clock=stamp))
        js = JointState()
        js.header.stamp = stamp
        js.name = self._names
        js.position = [float(x) for f in st.fingers for x in f.fold_angle_rad]
        js.velocity = [float(x) for f in st.fingers for x in f.fold_velocity_rad_s]
        js.effort = [float(x) for f in st.fingers for x in f.fold_effort_nm]
        self._joint_pub.publish(js)
        if st.object_pose is not None:
            pose = PoseStamped()
            pose.header.stamp = stamp
            pose.header.frame_id = frame
            pose.pose.position.x, pose.pose.position.y = st.object_pose[0], st.object_pose[1]
            pose.pose.orientation.z, pose.pose.orientation.w = _yaw_quaternion(st.object_pose[2])
            self._pose_pub.publish(pose)
            wrench = WrenchStamped()
            wrench.header = pose.header
            wrench.wrench.force.x, wrench.wrench.force.y = st.grasp_wrench[0], st.grasp_wrench[1]
            wrench.wrench.torque.z = st.grasp_wrench[2]
            self._wrench_pub.publish(wrench)
        self._ticks += 1
        if self._ticks % self._marker_every == 0:
            self._marker_pub.publish(self._markers(stamp, frame))

    def _markers(self, stamp: Time, frame: str) -> MarkerArray:
        world = self.session.world
        dims = world.dims
        out = MarkerArray()
        for f, i, cx, cy, angle, length in world.segment_boxes():
            m = Marker(ns=("left_finger", "right_finger")[f], id=i, type=Marker.CUBE)
            m.header.stamp, m.header.frame_id = stamp, frame
            m.pose.position.x, m.pose.position.y = cx, cy
            m.pose.orientation.z, m.pose.orientation.w = _yaw_quaternion(angle)
            m.scale.x, m.scale.y, m.scale.z = length, dims.height_m, dims.width_m
            m.color.r, m.color.g, m.color.b, m.color.a = 0.2, 0.5, 0.9, 0.8
            out.markers.append(m)
        spec = world.config.obj
        body = world.object_body
        if spec is not None and body is not None:
            m = Marker(ns="object", id=0)
            m.header.stamp, m.header.frame_id = stamp, frame
            width, height = spec.extent_m
            m.pose.position.x, m.pose.position.y = float(body.position.x), float(body.position.y)
            m.pose.orientation.z, m.pose.orientation.w = _yaw_quaternion(float(body.angle))
            if spec.shape in ROUND_SHAPES:
                m.type = Marker.CYLINDER
                m.scale.x = m.scale.y = width
                m.scale.z = dims.width_m
            elif spec.shape in BOX_SHAPES:
                m.type = Marker.CUBE
                m.scale.x, m.scale.y, m.scale.z = width, height, dims.width_m
            else:
                m.type = Marker.LINE_STRIP
                m.scale.x = 0.002
                m.pose.position.x = m.pose.position.y = 0.0
                m.pose.orientation.z, m.pose.orientation.w = 0.0, 1.0
                for poly in world.object_outline():
                    for x, y in [*poly, poly[0]]:
                        m.points.append(type(m.pose.position)(x=float(x), y=float(y), z=0.0))
            m.color.r, m.color.g, m.color.b, m.color.a = 0.6, 0.4, 0.2, 0.9
            out.markers.append(m)
        return out

    def _publish_diagnostics(self) -> None:
        session = self.session
        world = session.world
        wall = time.monotonic() - self._wall_start
        rtf = (session.sim_time_s - self._sim_start) / wall if wall > 0 else 0.0
        self._wall_start, self._sim_start = time.monotonic(), session.sim_time_s
        status = DiagnosticStatus(
            name=f"{self.get_fully_qualified_name()}: physics", hardware_id="pymunk"
        )
        wanted = session.pacing.real_time_factor
        if session.fault:
            status.level, status.message = (
                DiagnosticStatus.ERROR,
                f"latched: {session.fault} (call reset)",
            )
        elif world.substeps > 1:
            status.level = DiagnosticStatus.WARN
            status.message = f"recovered from {world.instability_events} blow-up(s) by substepping"
        elif rtf < RTF_WARN_FRACTION * wanted:
            status.level = DiagnosticStatus.WARN
            status.message = f"running at {rtf:.2f}x real time, {wanted}x requested"
        else:
            status.level, status.message = DiagnosticStatus.OK, "running"
        status.values = [
            KeyValue(key=k, value=str(v))
            for k, v in (
                ("sim_time_s", f"{session.sim_time_s:.3f}"),
                ("real_time_factor_measured", f"{rtf:.3f}"),
                ("real_time_factor_requested", wanted),
                ("dt_s", world.resolution.dt_s),
                ("segments_per_fold", world.resolution.segments_per_fold),
                ("inertia_scale", world.inertia_scale),
                ("substeps", world.substeps),
                ("instability_events", world.instability_events),
                ("pressure_pa", world.pressure_pa),
                ("mode", world.mode),
                ("object", self._param("object")),
                *(
                    (f"{side}_contact_length_m", f"{finger.contact_length_m:.5f}")
                    for side, finger in zip(("left", "right"), session.state().fingers, strict=True)
                ),
            )
        ]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_sim`` and ``ros2 run vel_gripper_sim sim``.

    Returns 0 after SIGINT, 1 if the parameters do not make a valid scene.
    """
    rclpy.init(args=args if args is not None else sys.argv)
    node: SimNode | None = None
    code = 0
    try:
        node = SimNode()
        rclpy.spin(node)
    except SimStartupError as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(str(exc))
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
