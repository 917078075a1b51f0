"""``vel-gripper``: the gripper's command line, on rclpy, for machines without ``ros2``.

Exit codes: 0 done, 1 refused by the node (the reason is printed),
2 usage error or the nodes are not reachable within the timeout.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from vel_gripper_bringup import launcher
from vel_gripper_bringup.client import (
    DEFAULT_NAMESPACE,
    LOCK_MOVE_TIMEOUT_S,
    SERVICE_TIMEOUT_S,
    TRANSITION_TIMEOUT_S,
    TRANSITIONS,
    GripperClient,
    GripperState,
    GripperUnavailableError,
    Reply,
)
from vel_gripper_bringup.goal_check import command_rejection
from vel_gripper_bringup.readout import degrees, joints_text, length_reply_text, state_text
from vel_gripper_common import names
from vel_gripper_common.modes import GripperMode
from vel_gripper_common.process import StopSignals, catch_stop_signals
from vel_gripper_common.stats import percentiles

EXIT_OK, EXIT_REFUSED, EXIT_UNAVAILABLE = 0, 1, 2
#: Parameter sets timed by ``vel-gripper bench``.
BENCH_CALLS = 200
#: Refresh period of ``vel-gripper state --watch`` and ``joints --watch``.
WATCH_PERIOD_S = 0.5
#: Between two blocks of ``--watch`` output, as ``ros2 topic echo`` separates messages.
WATCH_SEPARATOR = "---"
#: The parsers' ``add_subparsers()`` object, which each ``_add_<verb>`` adds its parser to.
Subparsers = Any


def seconds(text: str, *, zero_ok: bool = False) -> float:
    """An argparse type: a finite number of seconds, > 0 (or >= 0 with ``zero_ok``); a bad
    one is a usage error naming the value and the limit."""
    value = _number(text, float)
    if not (math.isfinite(value) and (value >= 0.0 if zero_ok else value > 0.0)):
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a finite number of seconds {'>= 0' if zero_ok else '> 0'}"
        )
    return value


def watch_seconds(text: str) -> float:
    """``--watch S``: how long to keep printing, >= 0 s (0: once)."""
    return seconds(text, zero_ok=True)


def count(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be a whole number >= 1")
    return value


def _number(text: str, kind: type[int] | type[float]) -> Any:
    try:
        return kind(text)
    except ValueError:
        word = "whole number" if kind is int else "number"
        raise argparse.ArgumentTypeError(f"{text!r} is not a {word}") from None


def _reply(reply: Reply) -> int:
    print(reply.message or ("ok" if reply.success else "refused"))
    return EXIT_OK if reply.success else EXIT_REFUSED


def cmd_mode(c: GripperClient, a: argparse.Namespace) -> int:
    return _reply(c.set_tip_mode(a.mode == GripperMode.TIP, timeout_s=a.timeout))


def cmd_pressure(c: GripperClient, a: argparse.Namespace) -> int:
    return _reply(c.set_pressure_kpa(a.kpa, timeout_s=a.timeout))


def cmd_lifecycle(c: GripperClient, a: argparse.Namespace) -> int:
    if a.transition == "get":
        print(c.lifecycle_state(timeout_s=a.timeout))
        return EXIT_OK
    # configure connects and homes the lock: longer than one service reply.
    return _reply(c.change_state(a.transition, timeout_s=max(a.timeout, TRANSITION_TIMEOUT_S)))


def cmd_trigger(service: str) -> Callable[[GripperClient, argparse.Namespace], int]:
    def run(c: GripperClient, a: argparse.Namespace) -> int:
        return _reply(c.trigger(service, timeout_s=a.timeout))

    return run


def cmd_length(c: GripperClient, a: argparse.Namespace) -> int:
    """``set_effective_length`` by free folds, or by locked folds with ``--locked``."""
    folds = {"locked_folds" if a.locked else "free_folds": a.folds}
    try:
        reply = c.set_effective_length(**folds, timeout_s=max(a.timeout, LOCK_MOVE_TIMEOUT_S))
    except ValueError as exc:  # what the service cannot carry, named with its limit
        print(f"refused: {exc}")
        return EXIT_REFUSED
    print(length_reply_text(reply))
    return EXIT_OK if reply.success else EXIT_REFUSED


def _watch(show: Callable[[], None], watch_s: float) -> None:
    """``show()`` now, then every WATCH_PERIOD_S (the display's refresh rate) for
    ``watch_s`` seconds, each block after a separator line."""
    show()
    end = time.monotonic() + watch_s
    while time.monotonic() < end:
        time.sleep(WATCH_PERIOD_S)
        print(WATCH_SEPARATOR)
        show()


def _optional(
    c: GripperClient, ready: Callable[[GripperState], bool], what: str, timeout_s: float
) -> bool:
    """Wait for a stream ``state`` can do without; False (said on stderr) if it is absent."""
    try:
        c.wait_for(ready, timeout_s, what)
    except GripperUnavailableError as exc:
        print(f"({exc})", file=sys.stderr)
        return False
    return True


def cmd_state(c: GripperClient, a: argparse.Namespace) -> int:
    c.wait_stream(lambda s: s.pressure_kpa is not None, a.timeout, "driver topic pressure")
    c.wait_stream(lambda s: s.mode is not None, a.timeout, "driver topic mode")
    _optional(c, lambda s: s.status is not None, "driver topic status", a.timeout)
    # Its health too: a latched fault's ERROR, which DDS may deliver after the sim's.
    driver = f"/{names.DRIVER_NODE}: "
    _optional(
        c,
        lambda s: any(driver in n for n in s.diagnostics),
        "the driver's /diagnostics",
        a.timeout,
    )
    # Without the sim's joint states its physics diagnostic will not come either.
    if _optional(c, lambda s: s.joint_state_count > 0, "sim topic joint_states", a.timeout):
        _optional(
            c, lambda s: s.sim_physics() is not None, "the sim's physics diagnostic", a.timeout
        )
    _watch(lambda: print(state_text(c.snapshot()), flush=True), a.watch)
    return EXIT_OK


def cmd_joints(c: GripperClient, a: argparse.Namespace) -> int:
    """The sim's per-fold ``joint_states``: the latest message, then a newer one a block."""
    c.joint_states(a.timeout)  # the first, or GripperUnavailableError naming the topic
    last = [0]

    def show() -> None:
        c.wait_for(lambda s: s.joint_state_count > last[0], a.timeout, "a newer joint_states")
        sample = c.snapshot().joint_sample()
        last[0] = sample.count
        print(joints_text(sample), flush=True)

    _watch(show, a.watch)
    return EXIT_OK


def cmd_grasp(c: GripperClient, a: argparse.Namespace) -> int:
    # The grasp needs the model (scipy): imported here so the other commands start fast.
    from vel_gripper_bringup.grasp import GraspSettings, grasp  # noqa: PLC0415

    if a.object:
        scene: dict[str, str | float] = {"object": a.object}
        if a.opening is not None:
            scene["opening_m"] = a.opening
        reply = c.set_parameters("sim", scene, timeout_s=a.timeout)
        if not reply.success:
            print(f"scene {scene} refused: {reply.message}")
            return EXIT_REFUSED
        c.trigger("reset", timeout_s=a.timeout)
    limits = {"max_pressure_kpa": a.max_kpa, "timeout_s": a.grasp_timeout}
    settings = GraspSettings(
        mode=a.mode,
        object_width_m=a.width,
        **{k: v for k, v in limits.items() if v is not None},
    )
    recorder = None if a.plot is None else _recorder(c)
    result = grasp(c, settings)
    print(
        f"{'grasped' if result.success else 'FAILED'}: {result.reason} "
        f"(tip angles {degrees(result.left_angle_rad)} / {degrees(result.right_angle_rad)} deg, "
        f"{result.elapsed_s:.1f} s)"
    )
    if recorder is not None:
        _plot_grasp(c, recorder, a, result.success)
    if result.success and a.release:
        c.trigger("vent", timeout_s=a.timeout)
    return EXIT_OK if result.success else EXIT_REFUSED


def _recorder(c: GripperClient) -> Any:
    from vel_gripper_bringup.recorder import Recorder  # noqa: PLC0415 - only for --plot

    return Recorder(c)


def _plot_grasp(c: GripperClient, recorder: Any, a: argparse.Namespace, held: bool) -> None:
    """The grasp's final pose beside its pressure and force against time, to ``--plot``."""
    from vel_gripper_bringup.plots import caption_of, chart_grasp  # noqa: PLC0415 - matplotlib

    recorder.stop()
    caption = caption_of(c.snapshot())
    title = f"grasp {a.object or ''} ({a.mode}): {'held' if held else 'failed'}".replace("  ", " ")
    chart_grasp(recorder.markers, recorder.samples, title, caption, a.plot)
    print(f"picture: {a.plot}")


def cmd_command(c: GripperClient, a: argparse.Namespace) -> int:
    """One GripperCommand goal on ``gripper_cmd``: both tip angles to ``angle`` rad."""
    from control_msgs.action import GripperCommand  # noqa: PLC0415

    goal = GripperCommand.Goal()
    goal.command.position = a.angle
    goal.command.max_effort = a.max_effort
    outcome = c.send_goal(
        GripperCommand,
        names.GRIPPER_CMD_ACTION,
        goal,
        result_timeout_s=a.wait,
        server_timeout_s=a.timeout,
    )
    if not outcome.accepted:
        why = command_rejection(c, a.angle, a.max_effort, a.timeout)
        print(f"rejected: position {a.angle!r} rad, max_effort {a.max_effort!r} N*m: {why}")
        return EXIT_REFUSED
    r = outcome.result
    what = "reached_goal" if r.reached_goal else "stalled" if r.stalled else outcome.status
    print(
        f"{outcome.status}: {what} at {r.position:.4f} rad ({degrees(r.position)} deg), "
        f"effort {r.effort:.4f} N*m"
    )
    return EXIT_OK if outcome.status == "succeeded" else EXIT_REFUSED


def cmd_bench(c: GripperClient, a: argparse.Namespace) -> int:
    """Live latency of a pressure_kpa parameter set against the running driver."""
    latencies_ms = []
    for i in range(a.calls):
        t0 = time.perf_counter()
        reply = c.set_pressure_kpa(10.0 * (i % 2), timeout_s=a.timeout)
        latencies_ms.append((time.perf_counter() - t0) * 1e3)
        if not reply.success:
            print(f"refused: {reply.message}")
            return EXIT_REFUSED
    c.trigger("vent", timeout_s=a.timeout)
    q = percentiles(latencies_ms, (50, 99))
    print(
        f"pressure_kpa parameter set, {a.calls} calls: p50 {q['p50']:.2f} ms, p99 {q['p99']:.2f} ms"
    )
    return EXIT_OK


def cmd_record(a: argparse.Namespace, signals: StopSignals) -> int:
    """Record the gripper's streams to a rosbag2 bag until ``--duration`` or a stop signal."""
    from vel_gripper_bringup.bag import BagError, BagRecorder  # noqa: PLC0415

    if not (math.isfinite(a.duration) and a.duration >= 0):
        print(f"--duration {a.duration!r} must be >= 0 s (0: until Ctrl-C)", file=sys.stderr)
        return EXIT_UNAVAILABLE
    signals.arm()
    try:
        with (
            GripperClient(a.namespace, follow=frozenset()) as client,
            BagRecorder(client.node, client.namespace, a.out, paused=client.paused) as recorder,
        ):
            print(f"recording {', '.join(recorder.topics)} to {a.out}", flush=True)
            signals.wait(a.duration or None)
        print(recorder.summary())
        return EXIT_OK
    except BagError as exc:
        print(f"vel-gripper record: {exc}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    finally:
        signals.ignore_from_now()


def cmd_map(a: argparse.Namespace) -> int:
    from vel_gripper_model import demo  # noqa: PLC0415 - matplotlib only for this command

    return demo.main(["--out", str(a.out)])


def _add_launch(sub: Subparsers) -> None:
    p = sub.add_parser(
        "launch", help="start the driver, the sim and the controller and supervise them"
    )
    launcher.add_arguments(p)
    launcher.add_board_argument(p)


def _add_mode(sub: Subparsers) -> None:
    p = sub.add_parser("mode", help="set full mode, or tip mode (the configured tip lock)")
    p.add_argument("mode", choices=[m.value for m in GripperMode])
    p.set_defaults(run=cmd_mode)


def _add_pressure(sub: Subparsers) -> None:
    p = sub.add_parser("pressure", help="set the pressure setpoint")
    p.add_argument("kpa", type=float, help="setpoint in kPa")
    p.set_defaults(run=cmd_pressure)


def _add_length(sub: Subparsers) -> None:
    p = sub.add_parser(
        "length",
        help="set the effective length (set_effective_length): N free folds, or --locked N",
        description="Lock the tendon so that the last N folds bend (N = all folds: full "
        "mode), or with --locked so that the first N folds are held. Vent first: the "
        "driver refuses to move the lock under pressure.",
    )
    p.add_argument("folds", type=int, metavar="N", help="free folds (or locked, with --locked)")
    p.add_argument("--locked", action="store_true", help="N counts the locked proximal folds")
    p.set_defaults(run=cmd_length)


def _add_triggers(sub: Subparsers) -> None:
    for name, service, text in (
        ("vent", "vent", "pressure to 0 now"),
        ("recover", "recover", "clear latched faults once their cause is gone"),
        ("home", "home_tendon", "re-home the tendon lock"),
    ):
        p = sub.add_parser(name, help=text)
        p.set_defaults(run=cmd_trigger(service))


def _add_lifecycle(sub: Subparsers) -> None:
    p = sub.add_parser(
        "lifecycle", help="the managed driver's lifecycle state, or a transition to take"
    )
    p.add_argument(
        "transition",
        choices=["get", *TRANSITIONS],
        help=f"get prints the state; a transition waits up to {TRANSITION_TIMEOUT_S:g} s "
        "(or --timeout, if longer)",
    )
    p.set_defaults(run=cmd_lifecycle)


def _add_watch(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--watch", type=watch_seconds, default=0.0, metavar="S", help="keep printing S seconds"
    )


def _add_state(sub: Subparsers) -> None:
    p = sub.add_parser(
        "state", help="pressure, mode, the lock, tip angles, contacts and faults, live"
    )
    _add_watch(p)
    p.set_defaults(run=cmd_state)


def _add_joints(sub: Subparsers) -> None:
    p = sub.add_parser(
        "joints", help="per-fold joint_states: position (rad, deg), velocity, effort"
    )
    _add_watch(p)
    p.set_defaults(run=cmd_joints)


def _add_grasp(sub: Subparsers) -> None:
    p = sub.add_parser("grasp", help="closed-loop grasp (the grasp action): contact, then hold")
    p.add_argument(
        "object", nargs="?", default=None, help="sim object to load first, e.g. block_202g"
    )
    p.add_argument("--opening", type=float, default=None, metavar="M", help="sim finger gap, m")
    p.add_argument("--mode", choices=["full", "tip", "auto"], default="full")
    p.add_argument(
        "--width", type=float, default=0.0, metavar="M", help="object width for auto mode, m"
    )
    p.add_argument(
        "--max-kpa", type=float, default=None, help="ramp limit, kPa (default: the paper's 130)"
    )
    p.add_argument(
        "--grasp-timeout",
        type=seconds,
        default=None,
        metavar="S",
        help="wait for the result (default 30; the controller's own limit is grasp.timeout_s)",
    )
    p.add_argument("--release", action="store_true", help="vent after a successful grasp")
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the grasp's final pose and its pressure and force against time (PNG)",
    )
    p.set_defaults(run=cmd_grasp)


def _add_command(sub: Subparsers) -> None:
    p = sub.add_parser("command", help="GripperCommand goal (gripper_cmd): tip angles to ANGLE")
    p.add_argument("angle", type=float, help="tip angle of both fingers, rad")
    p.add_argument(
        "--max-effort", type=float, default=0.0, help="contact moment limit, N*m (0: none)"
    )
    p.add_argument(
        "--wait", type=seconds, default=30.0, metavar="S", help="longest wait for the result"
    )
    p.set_defaults(run=cmd_command)


def _add_map(sub: Subparsers) -> None:
    p = sub.add_parser("map", help="the model's pressure-to-angle table and chart")
    p.add_argument("--out", type=Path, default=Path("out"))


def _add_record(sub: Subparsers) -> None:
    p = sub.add_parser(
        "record", help="record joint states, pressure, status, pose and wrench to a bag (MCAP)"
    )
    p.add_argument("out", type=Path, help="the bag's folder (new; never overwritten)")
    p.add_argument(
        "--duration", type=float, default=0.0, metavar="S", help="stop after S s (0: on Ctrl-C)"
    )


def _add_live(sub: Subparsers) -> None:
    p = sub.add_parser(
        "live",
        help="the gripper live in a browser (http://localhost:8780/) and in the Foxglove app",
        description="Serve the live view of the running gripper: a page of its own and a "
        "Foxglove WebSocket (the Foxglove app: Open connection, ws://localhost:8765). Both "
        "bind to 127.0.0.1; --host 0.0.0.0 shows the gripper's state, without any "
        "authentication, to everyone who reaches the ports.",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: this machine)")
    p.add_argument("--port", type=int, default=8780, help="the page's port (0: any free one)")
    p.add_argument("--ws-port", type=int, default=8765, help="the Foxglove WebSocket's port")
    p.add_argument("--frame-rate", type=float, default=50.0, metavar="HZ", help="frames at most")
    p.add_argument(
        "--record", type=Path, default=None, metavar="FILE.mcap", help="also record the frames"
    )


def cmd_live(a: argparse.Namespace) -> int:
    from vel_gripper_live.node import main as live_main  # noqa: PLC0415 - foxglove on demand

    params = {"host": a.host, "port": a.port, "ws_port": a.ws_port, "frame_rate_hz": a.frame_rate}
    if a.record is not None:
        params["record"] = str(a.record)
    args = ["vel-gripper-live", "--ros-args", "-r", f"__ns:={a.namespace}"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    return live_main(args)


def _add_bench(sub: Subparsers) -> None:
    p = sub.add_parser("bench", help="latency of parameter sets against the running driver")
    p.add_argument("--calls", type=count, default=BENCH_CALLS, help="parameter sets to time")
    p.set_defaults(run=cmd_bench)


#: Each verb's parser, in the order ``--help`` lists them: one function a verb.
VERB_PARSERS: tuple[Callable[[Subparsers], None], ...] = (
    _add_launch,
    _add_mode,
    _add_pressure,
    _add_length,
    _add_triggers,
    _add_lifecycle,
    _add_state,
    _add_joints,
    _add_grasp,
    _add_command,
    _add_map,
    _add_record,
    _add_live,
    _add_bench,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vel-gripper", description=__doc__.split("\n")[0])
    parser.add_argument("--namespace", default=DEFAULT_NAMESPACE, help="gripper namespace")
    parser.add_argument(
        "--timeout", type=float, default=SERVICE_TIMEOUT_S, help="seconds to wait for each reply"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in VERB_PARSERS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    signals = catch_stop_signals()
    args = build_parser().parse_args(argv)
    if args.command == "launch":
        try:
            with launcher.board_for(args):
                return launcher.run(launcher.config_from_args(args), mode=args.mode or None)
        except launcher.LaunchError as exc:
            print(f"launch: {exc}", file=sys.stderr)
            return EXIT_UNAVAILABLE
    if args.command == "map":
        return cmd_map(args)
    if args.command == "record":
        return cmd_record(args, signals)
    if args.command == "live":
        return cmd_live(args)
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        print(f"--timeout {args.timeout!r} must be a positive number of seconds", file=sys.stderr)
        return EXIT_UNAVAILABLE
    signals.arm()  # a client node from here on: stop in order
    try:
        with GripperClient(args.namespace) as client:
            # On a thread: a stop signal ends the wait for a reply at once (process rule).
            _thread, outcome = signals.run(lambda: int(args.run(client, args)), "command")
            if signals.received is not None:
                print(f"vel-gripper {args.command}: stopped by {signals.received.name}")
                return EXIT_OK
            try:
                return outcome.result()
            except GripperUnavailableError as exc:
                print(f"vel-gripper {args.command}: {exc}", file=sys.stderr)
                return EXIT_UNAVAILABLE
    finally:
        signals.ignore_from_now()


if __name__ == "__main__":
    raise SystemExit(main())
