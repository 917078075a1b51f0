"""Stop signals at the moments the review found (D5, D16, D17): mid-motion, doubled at
pressure, during the imports of a process started from a shell; and the controller's
goals at shutdown. Each prints its figures (exit codes, times)."""

from __future__ import annotations

import os
import random
import signal
import threading
import time
from dataclasses import replace

import pytest
from action_msgs.msg import GoalStatus
from harness import call_service, wait_until
from std_srvs.srv import SetBool
from storm import KILL_AFTER_S, READY_LINE, READY_TIMEOUT_S, VENT_LINE, Output, spawn

from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.qos import LATCHED_STATE
from vel_gripper_common.spin import action_ready, spun_node
from vel_gripper_interfaces.action import Grasp
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetPressure

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(300)]

NS = f"/stop_paths_{os.getpid()}"
#: A stepper slow enough that a mode switch runs for seconds (the review: 17.9 s exit).
SLOW_STEPPER = ["-p", "mock.speed_mm_per_s:=2.0", "-p", "mock.homing_speed_mm_per_s:=800.0"]
#: D16: two SIGINTs this far apart, at 60 kPa.
DOUBLE_GAPS_S = (0.0, 0.02, 0.04, 0.06)
#: D17: SIGTERM this long after the catcher of a shell start (the review: -15 for the
#: first 0.3-1.5 s, the imports).
IMPORT_MOMENTS_S = (0.0, 0.3, 0.8)
REPLY_TIMEOUT_S = 10.0
#: What these tests hold a stop to: answered and exited, not hung. The process rule's 2 s
#: is a speed figure (printed here; storm.py enforces it on a quiet machine): beside a
#: second CI run and `make bench` the mode-switch reply once took over 2 s (run B2).
STOP_HANG_S = KILL_AFTER_S


@pytest.fixture
def peer(context):
    with spun_node("stop_paths_peer", context=context) as node:
        yield node


def _exit(proc, t0: float) -> tuple[int, float]:
    code = proc.wait(REPLY_TIMEOUT_S)
    return code, time.monotonic() - t0


def test_sigterm_during_a_mode_switch_answers_it_and_exits_within_the_bound(peer):
    """D5: the caller got no reply and the driver exited after 17.9 s."""
    ns = f"{NS}_motion"
    proc = spawn("driver", ns, *SLOW_STEPPER)
    out = Output(proc)
    assert out.wait_for(READY_LINE, READY_TIMEOUT_S), out.rest()
    statuses: list[GripperStatus] = []
    peer.create_subscription(GripperStatus, f"{ns}/status", statuses.append, LATCHED_STATE)
    client = peer.create_client(SetBool, f"{ns}/set_tip_mode")
    assert client.wait_for_service(timeout_sec=REPLY_TIMEOUT_S)
    replied = threading.Event()
    future = client.call_async(SetBool.Request(data=True))
    future.add_done_callback(lambda _f: replied.set())
    # The moment under test: the motion is under way. A fixed 0.3 s sleep here once sent
    # the SIGTERM before a loaded driver had even taken the request (B1, no reply).
    wait_until(lambda: any(s.tendon_moving for s in statuses), REPLY_TIMEOUT_S, "the lock moving")
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    assert replied.wait(STOP_HANG_S), "no reply to the pending set_tip_mode"
    reply_s = time.monotonic() - t0
    code, exit_s = _exit(proc, t0)
    text = out.rest()
    print(
        f"D5: reply {future.result().message!r} after {reply_s:.2f} s, exit {code} "
        f"after {exit_s:.2f} s"
    )
    assert not future.result().success and "shutting down" in future.result().message
    assert code == 0 and exit_s <= STOP_HANG_S, text
    assert VENT_LINE in text and "Traceback" not in text


def test_a_double_ctrl_c_at_pressure_vents_and_exits_0(peer):
    """D16: the second SIGINT landed after the handlers were gone: exit -2."""
    figures = []
    for i, gap_s in enumerate(DOUBLE_GAPS_S):
        ns = f"{NS}_double_{i}"
        proc = spawn("driver", ns)
        out = Output(proc)
        assert out.wait_for(READY_LINE, READY_TIMEOUT_S), out.rest()
        request = SetPressure.Request(pressure_kpa=60.0, settle_timeout_s=5.0)
        reply = call_service(peer, SetPressure, f"{ns}/set_pressure", request, REPLY_TIMEOUT_S)
        assert reply.success, reply.message
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        time.sleep(gap_s)  # the gap under test
        proc.send_signal(signal.SIGINT)
        code, exit_s = _exit(proc, t0)
        text = out.rest()
        figures.append((gap_s, code, round(exit_s, 2), VENT_LINE in text))
        assert code == 0 and VENT_LINE in text and "Traceback" not in text, text
        assert exit_s <= STOP_HANG_S, figures
    print(f"D16: (gap s, exit code, exit s, vented): {figures}")


def _catches_sigterm(pid: int) -> bool:
    """The process has a SIGTERM handler (its catcher): bit 14 of SigCgt."""
    with open(f"/proc/{pid}/status") as f:
        caught = next(line for line in f if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (signal.SIGTERM - 1) & 1)


@pytest.mark.parametrize("node", ["driver", "sim", "controller"])
def test_sigterm_during_the_imports_of_a_shell_start_exits_0(node):
    """D17: before main() the default action ended the process (-15). Now the catcher is
    the first thing the entry module does; before it only the interpreter's own start-up
    runs (measured here as "catcher after"), which no Python code can cover."""
    figures = []
    for i, moment_s in enumerate(IMPORT_MOMENTS_S):
        proc = spawn(node, f"{NS}_imports_{node}_{i}", as_launched=False)
        out = Output(proc)
        t_spawn = time.monotonic()
        wait_until(lambda p=proc.pid: _catches_sigterm(p), REPLY_TIMEOUT_S, "the catcher")
        catcher_s = time.monotonic() - t_spawn
        time.sleep(moment_s)  # the moment under test, in the imports that follow
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code, exit_s = _exit(proc, t0)
        text = out.rest()
        figures.append((round(catcher_s, 2), moment_s, code, round(exit_s, 2), READY_LINE in text))
        assert code == 0 and "Traceback" not in text, (figures, text)
    print(f"D17 {node}: (catcher after s, then moment s, exit code, exit s, was ready): {figures}")


def test_sigterm_during_a_grasp_aborts_it_with_the_reason(context):
    """The controller's rule: active goals end ABORTED "the controller is shutting down",
    their result sent before the process exits (now through run_node's on_stop)."""
    config = LaunchConfig.load(DEFAULT_CONFIG, ["sim.object=none", "sim.opening_m=0.25"])
    with (
        Launch(replace(config, namespace=f"{NS}_grasp")) as launch,
        spun_node("stop_paths_grasp", context=context) as node,
    ):
        client = LockedActionClient(node, Grasp, f"{launch.config.namespace}/grasp")
        assert client.wait_for_server(timeout_sec=REPLY_TIMEOUT_S)
        assert action_ready(node, Grasp, f"{launch.config.namespace}/grasp", REPLY_TIMEOUT_S)
        accepted = threading.Event()
        sent = client.send_goal_async(Grasp.Goal(mode="full", max_pressure_kpa=60.0))
        sent.add_done_callback(lambda _f: accepted.set())
        assert accepted.wait(REPLY_TIMEOUT_S) and sent.result().accepted
        result = sent.result().get_result_async()
        done = threading.Event()
        result.add_done_callback(lambda _f: done.set())
        controller = launch.processes["controller"].popen
        t0 = time.monotonic()
        controller.send_signal(random.choice((signal.SIGTERM, signal.SIGINT)))
        assert done.wait(STOP_HANG_S), "no grasp result before the bound"
        code, exit_s = _exit(controller, t0)
        outcome = result.result()
        print(
            f"grasp at shutdown: status {outcome.status}, {outcome.result.message!r}; "
            f"controller exit {code} after {exit_s:.2f} s"
        )
        assert outcome.status == GoalStatus.STATUS_ABORTED
        assert outcome.result.message == "the controller is shutting down"
        assert code == 0 and exit_s <= STOP_HANG_S
