"""The sim node: a thin rclpy layer over :class:`~vel_gripper_sim.session.SimSession`.

ROS API (the README's table), names relative to the default namespace ``/vel_gripper``
(``vel_gripper_common.names``):

* in: ``pressure`` (sensor_msgs/FluidPressure, Pa, sensor-data QoS) and ``status``
  (vel_gripper_interfaces/GripperStatus, transient local: ``locked_folds``, the lock at
  any fold) from the driver; ``mode`` (std_msgs/String ``full`` | ``tip``, transient
  local, tip at the ``tip_free_folds`` parameter) for a peer without a status topic,
  ignored once a status has come;
* out: ``joint_states`` (JointState: ``left_fold_1..N``, ``right_fold_1..N``,
  rad, rad/s, N m), ``object_pose`` (PoseStamped), ``grasp_wrench``
  (WrenchStamped, on the object, N and N m), ``finger_contact`` (WrenchStamped: the left
  finger's force on the right one, zero while apart), ``markers`` (MarkerArray), all
  stamped in sim time; ``/tf`` (tf2_msgs/TFMessage: ``world -> palm`` and
  ``palm -> object``, :mod:`vel_gripper_sim.frames`); ``/clock`` (rosgraph_msgs/Clock;
  the ``clock_topic`` parameter, e.g. ``clock`` for ``<namespace>/clock`` beside other sims);
  ``/diagnostics``;
* services: ``reset`` (fresh scene, same inputs, clears a latched blow-up) and
  ``release_object`` (take the object's support away, i.e. lift) (Trigger);
* parameters (:func:`sim_parameters`): ``object``, ``opening_m``, ``gravity_m_s2``,
  ``tip_free_folds``, ``lock_law``, ``inertia_scale`` (rebuild the scene),
  ``real_time_factor``,
  and read-only ``publish_rate_hz``, ``marker_rate_hz``, ``frame_prefix``, ``world_frame``,
  ``palm_xyz_m``, ``palm_yaw_rad``, ``clock_topic``.

The sim plane is the frame ``<frame_prefix>palm``: x across the gripper, y up (the fingers
point to -y), z out of the plane; ``object_pose`` and ``markers`` are in it, and it is the
root link of the URDF (vel_gripper_description). The node publishes on ``/tf`` what the
session computes (:meth:`SimSession.transforms`) and converts nothing but the types.

A tick loop on a thread of its own, at ``publish_rate_hz``, advances the physics by the
sim time due at the real-time factor (in whole time steps, within
:data:`TICK_BUDGET_FRACTION` of the period, so a machine too slow for the factor
falls behind and says so on ``/diagnostics``) and publishes, as ros2_control's
controller manager runs its update loop beside the executor rather than on an executor
timer: rclpy's executor rebuilt its wait set in Python on every wake, about as much CPU as
the tick itself at 500 Hz (README, "Rates"). Subscriptions, services, parameters and
diagnostics run on the executor; every one of them holds the node's ``callback_lock``, as
each tick does, so they run between ticks. Markers are built in :mod:`vel_gripper_sim.markers`,
the diagnostics status in :mod:`vel_gripper_sim.diagnostics`.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from vel_gripper_common import names, qos
from vel_gripper_common.callbacks import GuardedNode, guarded_callback
from vel_gripper_common.lock import Lock
from vel_gripper_common.parameters import declare_all, serve_parameters
from vel_gripper_common.process import run_node
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_model import FingerModel
from vel_gripper_sim import messages
from vel_gripper_sim.diagnostics import physics_status
from vel_gripper_sim.frames import FrameNames, PalmPlacement
from vel_gripper_sim.markers import world_markers
from vel_gripper_sim.objects import ObjectSpec, parse_object_spec
from vel_gripper_sim.params import (
    sim_parameters,
)
from vel_gripper_sim.session import Pacing, SimSession
from vel_gripper_sim.world_types import (
    SceneConfig,
)

DIAGNOSTICS_PERIOD_S = 1.0
LOG_THROTTLE_S = 2.0
#: Share of a tick period the physics may use, leaving the rest for callbacks.
TICK_BUDGET_FRACTION = 0.7
#: Periods a late tick makes up for at most: a loaded machine delays the tick loop (with
#: an rcl timer, which skips the periods it missed, joint_states at 500 Hz fell to 88 % of
#: nominal under the load benchmark). Each missed period is stepped and published on its
#: own (its own sim time and /clock), late; beyond this many the rest are dropped and
#: counted (``dropped_ticks`` on /diagnostics): a stall is not replayed as a burst.
MAX_CATCH_UP_TICKS = 5
#: How long destroy_node waits for the tick loop's current tick (s).
TICK_LOOP_STOP_TIMEOUT_S = 2.0
SCENE_PARAMS = (
    "object",
    "opening_m",
    "gravity_m_s2",
    "tip_free_folds",
    "lock_law",
    "inertia_scale",
)
#: ``/clock``: rclpy's default profile (reliable, volatile, depth 10), which
#: ``use_sim_time`` subscribers use.
CLOCK_QOS = QoSProfile(depth=10)


#: Why the sim refuses use_sim_time (vel_gripper_common.parameters.serve_parameters).
WALL_CLOCK_REASON = (
    "the sim publishes /clock itself and steps on the wall clock at real_time_factor; "
    "its timer would wait for its own clock"
)


class SimStartupError(RuntimeError):
    """The node's parameters do not make a valid scene; the message says why."""


class SimNode(GuardedNode):
    """The ``sim`` node; ``model`` defaults to the model's placeholder finger."""

    def __init__(self, model: FingerModel | None = None, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", names.DEFAULT_NAMESPACE)
        super().__init__(names.SIM_NODE, start_parameter_services=False, **node_kwargs)
        self.callback_lock = threading.RLock()  # re-entrant: a service sets parameters
        try:
            self._parameter_service = serve_parameters(self, WALL_CLOCK_REASON)
        except ValueError as exc:
            raise SimStartupError(str(exc)) from None
        self._model = model or FingerModel()
        self._n_folds = int(self._model.geometry.n_folds)
        self._session: SimSession | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        try:
            declare_all(self, sim_parameters(self._n_folds))
            self._session = SimSession(
                self._model,
                self._scene_from_params(),
                self._pacing(),
                float(self._param("pressure_timeout_s")),
                self._placement_from_params(),
                FrameNames(str(self._param("frame_prefix")), str(self._param("world_frame"))),
            )
        except (ParameterException, ValueError) as exc:
            raise SimStartupError(f"invalid parameter: {exc}") from None

        self.create_subscription(
            FluidPressure, names.PRESSURE_TOPIC, self._on_pressure, qos.SENSOR_STREAM
        )
        self.create_subscription(String, names.MODE_TOPIC, self._on_mode, qos.LATCHED_STATE)
        self._status_heard = False  # the driver's status, once heard, owns the lock
        self.create_subscription(
            GripperStatus, names.STATUS_TOPIC, self._on_status, qos.LATCHED_STATE
        )
        self._joint_pub = self.create_publisher(
            JointState, names.JOINT_STATES_TOPIC, qos.SENSOR_STREAM
        )
        self._pose_pub = self.create_publisher(
            PoseStamped, names.OBJECT_POSE_TOPIC, qos.SENSOR_STREAM
        )
        self._wrench_pub = self.create_publisher(
            WrenchStamped, names.GRASP_WRENCH_TOPIC, qos.SENSOR_STREAM
        )
        self._finger_contact_pub = self.create_publisher(
            WrenchStamped, names.FINGER_CONTACT_TOPIC, qos.SENSOR_STREAM
        )
        self._marker_pub = self.create_publisher(MarkerArray, names.MARKERS_TOPIC, qos.DIAGNOSTICS)
        self._tf_pub = self.create_publisher(TFMessage, names.TF_TOPIC, qos.TF)
        try:
            self._clock_pub = self.create_publisher(
                Clock, str(self._param("clock_topic")), CLOCK_QOS
            )
        except NameValidationException as exc:
            raise SimStartupError(f"invalid parameter: clock_topic: {exc}") from None
        self._diag_pub = self.create_publisher(
            DiagnosticArray, names.DIAGNOSTICS_TOPIC, qos.DIAGNOSTICS
        )
        self.create_service(Trigger, names.RESET_SERVICE, self._on_reset)
        self.create_service(Trigger, names.RELEASE_OBJECT_SERVICE, self._on_release)
        self._names = names.joint_names(self._n_folds)
        rate = self._param("publish_rate_hz")
        self._marker_every = max(1, round(rate / self._param("marker_rate_hz")))
        self._ticks = 0
        self._dropped_ticks = 0
        self._next_tick_wall_s: float | None = None  # when the next period falls due
        self._wall_start = time.monotonic()
        self._sim_start = 0.0
        self._timer_period_s = 1.0 / rate
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self._stop_ticking = threading.Event()
        self._ticker = threading.Thread(target=self._tick_loop, name="sim_tick", daemon=True)
        self._ticker.start()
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
    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _scene_from_params(self, changes: dict[str, Any] | None = None) -> SceneConfig:
        """SceneConfig from the parameters (with ``changes`` applied); ValueError if invalid."""
        values = {n: self._param(n) for n in SCENE_PARAMS if self.has_parameter(n)}
        values.update(changes or {})
        obj: ObjectSpec | None = parse_object_spec(values.get("object", "none"))
        kwargs = {k: v for k, v in values.items() if k != "object"}
        return SceneConfig(obj=obj, **kwargs)

    def _placement_from_params(self) -> PalmPlacement:
        xyz = [float(v) for v in self._param("palm_xyz_m")]
        if len(xyz) != 3:
            raise ValueError(f"palm_xyz_m = {xyz} must hold three numbers (x, y, z in m)")
        return PalmPlacement((xyz[0], xyz[1], xyz[2]), float(self._param("palm_yaw_rad")))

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
            self.session.set_measured_pressure(msg.fluid_pressure, time.monotonic())
        except ValueError as exc:
            self.get_logger().warning(
                f"ignored pressure: {exc}", throttle_duration_sec=LOG_THROTTLE_S
            )

    def _on_status(self, msg: GripperStatus) -> None:
        self._status_heard = True
        try:
            self.session.set_lock(Lock(self.session.n_folds, int(msg.locked_folds)))
        except ValueError as exc:
            self.get_logger().warning(
                f"ignored status: {exc}", throttle_duration_sec=LOG_THROTTLE_S
            )

    def _on_mode(self, msg: String) -> None:
        if self._status_heard:
            return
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
    def stop_ticking(self) -> None:
        """Stop the tick loop and wait for it (idempotent; destroy_node calls it)."""
        self._stop_ticking.set()
        if self._ticker.is_alive() and self._ticker is not threading.current_thread():
            self._ticker.join(TICK_LOOP_STOP_TIMEOUT_S)

    def destroy_node(self) -> None:
        self.stop_ticking()  # no tick may publish on a node (or a context) being torn down
        super().destroy_node()

    def _tick_loop(self) -> None:
        """Tick at each period's deadline, on the monotonic clock, until stopped."""
        tick = guarded_callback(self, "tick", self._on_tick, None)  # a failure skips a tick
        self._next_tick_wall_s = time.monotonic() + self._timer_period_s
        while not self._stop_ticking.wait(max(0.0, self._next_tick_wall_s - time.monotonic())):
            if not self.context.ok():
                return
            tick()

    def _on_tick(self) -> None:
        """The period due now, and those missed since (at most MAX_CATCH_UP_TICKS)."""
        now = time.monotonic()
        period = self._timer_period_s
        deadline = now if self._next_tick_wall_s is None else self._next_tick_wall_s
        missed = max(0, math.floor((now - deadline) / period))
        # The next deadline first, on the period grid: a tick that raises cannot spin.
        self._next_tick_wall_s = deadline + (missed + 1) * period
        due = 1 + missed
        if due > MAX_CATCH_UP_TICKS:
            self._dropped_ticks += due - MAX_CATCH_UP_TICKS
            due = MAX_CATCH_UP_TICKS
        for i in range(due):
            self._tick_once(now - (due - 1 - i) * period)

    def _tick_once(self, wall_s: float) -> None:
        """Step to the sim time due at ``wall_s`` and publish the state there."""
        session = self.session
        session.tick(wall_s, TICK_BUDGET_FRACTION * self._timer_period_s)
        st = session.state()
        stamp = messages.stamp_of(session.sim_time_s)
        frame = session.frames.palm
        self._clock_pub.publish(Clock(clock=stamp))
        self._joint_pub.publish(messages.joint_state(st, self._names, stamp))
        pose = messages.object_pose(st, stamp, frame)
        if pose is not None:
            self._pose_pub.publish(pose)
            self._wrench_pub.publish(messages.grasp_wrench(st, stamp, frame))
        self._finger_contact_pub.publish(messages.finger_contact(st, stamp, frame))
        self._tf_pub.publish(
            TFMessage(transforms=[messages.transform(t, stamp) for t in session.transforms(st)])
        )
        self._ticks += 1
        if self._ticks % self._marker_every == 0:
            self._marker_pub.publish(world_markers(session.world, stamp, frame, st))

    def _publish_diagnostics(self) -> None:
        session = self.session
        wall = time.monotonic() - self._wall_start
        rtf = (session.sim_time_s - self._sim_start) / wall if wall > 0 else 0.0
        self._wall_start, self._sim_start = time.monotonic(), session.sim_time_s
        status = physics_status(
            f"{self.get_fully_qualified_name()}: physics",
            session,
            rtf,
            self._param("object"),
            self._dropped_ticks,
            self._ticks,
        )
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_sim`` and ``ros2 run vel_gripper_sim sim``.

    Returns 0 after SIGINT or SIGTERM, 1 if the parameters do not make a valid scene.
    """

    # The process rule (vel_gripper_common.process): rclpy's handler shut the context
    # down while a timer callback was publishing (RCLError, exit 1 with a traceback).
    def build() -> tuple[SimNode, SingleThreadedExecutor]:
        node = SimNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        return node, executor

    return run_node(
        build,
        args=args if args is not None else sys.argv,
        startup_errors=(SimStartupError,),
        logger_name=names.SIM_NODE,
    )


if __name__ == "__main__":
    sys.exit(main())
