"""``vel_gripper_common.spin``: the one way a client spins its node on a thread."""

from __future__ import annotations

import threading
import time

import pytest
from harness import call_service, wait_until
from rclpy._rclpy_pybind11 import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from vel_gripper_common.spin import SpinThread, spun_node


def test_a_spun_node_serves_while_the_caller_blocks_and_is_destroyed_after(context):
    with spun_node("spin_server", context=context) as server:
        server.create_service(Trigger, "spin_probe", lambda _q, r: setattr(r, "success", True) or r)
        with SpinThread(context) as spin:
            caller = spin.node("spin_caller")
            reply = call_service(caller, Trigger, "/spin_probe", Trigger.Request())
            assert reply.success
        thread = spin._thread
    assert not thread.is_alive()
    with pytest.raises(InvalidHandle):
        server.get_node_names()
    with pytest.raises(InvalidHandle):
        caller.get_node_names()


def test_a_callback_that_raises_is_reported_and_the_spinning_goes_on(context, capfd):
    from std_msgs.msg import Int32  # noqa: PLC0415

    heard: list[int] = []

    def on_msg(msg: Int32) -> None:
        heard.append(msg.data)
        if msg.data == 0:
            raise ValueError("bad message 0")

    with SpinThread(context) as spin:
        node = spin.node("spin_raiser")
        node.create_subscription(Int32, "spin_raise", on_msg, 10)
        pub = node.create_publisher(Int32, "spin_raise", 10)
        wait_until(lambda: pub.get_subscription_count() > 0, what="the subscription matched")
        for i in range(3):
            pub.publish(Int32(data=i))
        wait_until(lambda: len(heard) == 3, what="all three messages, after the error")
        assert spin.callback_errors == 1
    assert "ValueError: bad message 0" in capfd.readouterr().err


def _spin_with_a_slow_callback(context, callback_s: float):
    """A SpinThread whose one timer callback is running, and takes ``callback_s``."""
    spin = SpinThread(context)
    node = spin.node("spin_slow")
    started, finished = threading.Event(), threading.Event()

    def slow() -> None:
        timer.cancel()
        started.set()
        time.sleep(callback_s)  # the slow work itself, not a readiness wait
        finished.set()

    timer = node.create_timer(0.01, slow)
    assert started.wait(5.0), "the timer callback never ran"
    return spin, node, finished


def test_close_returns_only_once_a_running_callback_has_finished(context):
    # A callback that outlasts the executor's shutdown wait: close() used to join for a
    # bounded time and then destroy the node under it.
    spin, node, finished = _spin_with_a_slow_callback(context, callback_s=0.6)
    spin.close(timeout_s=2.0)
    assert finished.is_set()
    assert not spin._thread.is_alive()
    with pytest.raises(InvalidHandle):
        node.get_node_names()


def test_a_stop_that_times_out_says_so_and_leaves_the_node_alive(context):
    spin, node, finished = _spin_with_a_slow_callback(context, callback_s=1.0)
    with pytest.raises(TimeoutError, match=r"still ran 0\.2 s after the stop"):
        spin.close(timeout_s=0.2)
    assert node.get_name() == "spin_slow"  # not destroyed under the callback
    assert finished.wait(5.0)
    spin.close()


class _PausingExecutor(SingleThreadedExecutor):
    """Pauses the spin thread once inside its wait-set rebuild (``can_execute`` runs per
    entity there; on ``target`` only, if given), for up to 1 s, until ``resume`` is set or
    the executor's guard condition is gone: the window of rclpy#968, where a shutdown
    under the thread raised AttributeError."""

    def __init__(self, context, target=None) -> None:
        super().__init__(context=context)
        self.target = target
        self.armed, self.paused, self.resume = (threading.Event() for _ in range(3))

    def can_execute(self, entity) -> bool:
        mine = self.target is None or entity is self.target
        if mine and self.armed.is_set() and not self.paused.is_set():
            self.paused.set()
            deadline = time.monotonic() + 1.0
            while (
                not self.resume.is_set() and self._guard is not None and time.monotonic() < deadline
            ):
                time.sleep(0.001)  # polling the race's window open, not a readiness wait
        return super().can_execute(entity)


def test_a_stop_during_the_wait_set_rebuild_raises_nothing_in_the_spin_thread(context):
    executor = _PausingExecutor(context)
    spin = SpinThread(executor=executor)
    node = spin.node("spin_rebuild")
    node.create_timer(0.001, lambda: None)  # keeps the thread rebuilding its wait set
    executor.armed.set()
    assert executor.paused.wait(5.0), "the spin thread never rebuilt its wait set"
    spin.close()
    assert not spin._thread.is_alive()
    assert spin.callback_errors == 0


def _action_pair(spin: SpinThread, name: str):
    from control_msgs.action import GripperCommand  # noqa: PLC0415
    from rclpy.action import ActionClient, ActionServer  # noqa: PLC0415

    node = spin.node(name)
    server = ActionServer(node, GripperCommand, f"{name}_probe", lambda _h: None)
    return node, server, ActionClient(node, GripperCommand, f"{name}_probe")


def test_close_destroys_the_action_servers_and_clients_after_the_stop(context):
    spin = SpinThread(context)
    node, server, client = _action_pair(spin, "spin_actions")
    assert client.wait_for_server(timeout_sec=10.0)
    spin.close()
    assert not spin._thread.is_alive()
    assert server not in node.waitables and client not in node.waitables
    for entity in (server, client):
        with pytest.raises(InvalidHandle):
            entity.__enter__()  # what the executor does with a waitable: gone
    assert spin.callback_errors == 0


def test_rclpy_fails_on_an_action_server_destroyed_under_its_spin(context, capfd):
    """Why only close() destroys them: rclpy 7.1's executor skips a waitable whose handle
    it finds invalid, then adds it to the wait set all the same. If a fixed rclpy makes
    this test fail, close() need no longer do it."""
    executor = _PausingExecutor(context)
    spin = SpinThread(executor=executor)
    _, server, _ = _action_pair(spin, "spin_destroyed")
    executor.target = server
    executor.armed.set()
    assert executor.paused.wait(5.0), "the spin thread never rebuilt its wait set"
    server.destroy()  # the thread has collected the server, not yet waited on it
    executor.resume.set()
    wait_until(lambda: spin.callback_errors, what="the spin thread's error")
    spin.close()
    assert spin.callback_errors == 1
    assert "Failed to add 'rcl_action_server_t' to wait set" in capfd.readouterr().err


def test_paused_holds_the_thread_between_slices_then_lets_it_spin_on(context):
    with SpinThread(context) as spin:
        node = spin.node("spin_paused")
        ticks: list[float] = []
        node.create_timer(0.002, lambda: ticks.append(time.monotonic()))
        wait_until(lambda: len(ticks) > 3, what="the timer ticking")
        with spin.paused():
            held = len(ticks)
            time.sleep(0.2)  # the test's subject: nothing may run while paused
            assert len(ticks) == held
        wait_until(lambda: len(ticks) > held + 3, what="the timer ticking again")
        assert spin.callback_errors == 0


def test_a_pause_that_a_long_callback_outlasts_says_so(context):
    spin, _node, finished = _spin_with_a_slow_callback(context, 1.0)
    with (
        pytest.raises(TimeoutError, match=r"still inside a slice 0\.1 s after a pause"),
        spin.paused(0.1),
    ):
        pass
    assert finished.wait(5.0)
    with spin.paused(5.0):  # and a later pause still works
        pass
    spin.close()


def _errors_from_destroying_a_subscription(context, pause: bool) -> int:
    """Destroy a subscription just after the spin thread collected its event handler (a
    waitable: what rclpy adds after its destruction), inside a pause or not; the spin
    thread's errors."""
    from std_msgs.msg import Int32  # noqa: PLC0415

    executor = _PausingExecutor(context)
    spin = SpinThread(executor=executor)
    node = spin.node(f"spin_sub_{int(pause)}")
    sub = node.create_subscription(Int32, "spin_destroy_sub", lambda _m: None, 10)
    executor.target = sub.event_handlers[0]
    if pause:
        with spin.paused():
            executor.armed.set()
            node.destroy_subscription(sub)  # the next rebuild collects nothing of it
        executor.resume.set()
        time.sleep(0.2)  # rebuilds that would have failed: the test's observation window
    else:
        executor.armed.set()
        assert executor.paused.wait(5.0), "the spin thread never rebuilt its wait set"
        node.destroy_subscription(sub)  # inside the rebuild: rclpy's window
        executor.resume.set()
        wait_until(lambda: spin.callback_errors, what="the spin thread's error")
    spin.close()
    return spin.callback_errors


def test_a_subscription_destroyed_inside_a_pause_never_reaches_the_wait_set(context):
    assert _errors_from_destroying_a_subscription(context, pause=False) == 1  # rclpy's bug
    assert _errors_from_destroying_a_subscription(context, pause=True) == 0
