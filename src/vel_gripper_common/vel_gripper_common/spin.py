"""Nodes spun on a thread of their own, so that the caller's thread can block on a reply.

Every client of the gripper needs this: the bring-up's ``GripperClient``, the test peers
that call a node in another process, and the benchmarks' clients. A node process uses
``process.run_node`` instead.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.action import ActionClient, ActionServer
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from vel_gripper_common import graph

#: Bound on stopping: joining the spin thread. Generous, because a node destroyed under a
#: callback still running (or a context shut down under a spin still inside rclpy) fails
#: far worse than a slow stop: an AttributeError in a callback, or an abort (rclpy#1484).
STOP_TIMEOUT_S = 10.0
#: How long the spin thread waits for work before it looks at its stop flag again (s):
#: the longest an idle thread takes to stop. The executor is shut down only once the
#: thread has left it: rclpy's ``Executor.shutdown`` destroys the guard condition it
#: waits on without waiting for it (its wait is skipped), so a thread rebuilding its wait
#: set then raised ``AttributeError: 'NoneType' object has no attribute 'handle'``
#: (rclpy#968; seen in ``benchmarks/load.py`` under load).
STOP_POLL_S = 0.05


class SpinThread:
    """One executor (single-threaded unless given) spinning on a daemon thread until
    :meth:`close`, which also destroys the nodes it was given. The context stays the
    caller's to shut down.

    Destroy a subscription, publisher or action entity of a spun node only inside
    :meth:`paused` (or let :meth:`close` do it): rclpy 7.1's executor collects a node's
    waitables (action servers and clients, and every subscription's and publisher's
    event handlers), then adds each to its wait set even after finding its handle
    destroyed, so one destroyed in between raised in the spin thread (``RCLError:
    Failed to add 'rcl_action_server_t' to wait set``, seen in a stress run).
    """

    def __init__(
        self,
        context: Context | None = None,
        *,
        executor: Executor | None = None,
        name: str = "vel_gripper_spin",
    ) -> None:
        self.executor = executor or SingleThreadedExecutor(context=context)
        self._nodes: list[Node] = []
        self.callback_errors = 0  # exceptions raised by callbacks (each printed)
        self._stopping = threading.Event()
        self._slices = threading.Condition()
        self._pauses = 0  # callers inside paused()
        self._between = False  # the thread waits between two slices, outside rclpy
        self._thread = threading.Thread(target=self._spin, name=name, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self._next_slice():
                try:
                    self.executor.spin_once(timeout_sec=STOP_POLL_S)
                except ExternalShutdownException:  # the context was shut down under us
                    return
                except Exception:
                    # rclpy re-raises a callback's exception out of spin_once(): report it
                    # and spin on, so that one bad message does not deafen the client.
                    self.callback_errors += 1
                    traceback.print_exc()
        finally:
            with self._slices:
                self._between = True  # out of rclpy for good
                self._slices.notify_all()

    def _next_slice(self) -> bool:
        """Wait out any pause; whether to spin another slice."""
        with self._slices:
            while self._pauses and not self._stopping.is_set():
                self._between = True
                self._slices.notify_all()
                self._slices.wait()
            self._between = False
        return not self._stopping.is_set() and self.executor.context.ok()

    @contextmanager
    def paused(self, timeout_s: float = STOP_TIMEOUT_S) -> Iterator[None]:
        """Hold the spin thread between two ``spin_once`` slices for the ``with`` block:
        where an entity of a spun node may be destroyed (the class docstring says why).
        The thread first finishes the slice it is in; ``TimeoutError`` if a callback keeps
        it longer than ``timeout_s``. Inside one of this thread's callbacks it is a no-op:
        a single-threaded executor runs callbacks between its wait-set rebuilds."""
        if threading.current_thread() is self._thread:
            yield
            return
        with self._slices:
            self._pauses += 1
            if not self._slices.wait_for(lambda: self._between, timeout_s):
                self._pauses -= 1
                self._slices.notify_all()
                raise TimeoutError(
                    f"{self._thread.name}: still inside a slice {timeout_s:g} s after a "
                    "pause was asked for (a callback still runs)"
                )
        try:
            yield
        finally:
            with self._slices:
                self._pauses -= 1
                self._slices.notify_all()

    def add(self, node: Node) -> Node:
        """Spin ``node`` too (it is destroyed on :meth:`close`); returns it."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def node(self, name: str, namespace: str | None = None, **kwargs: Any) -> Node:
        """A new node in the executor's context, spun from now on."""
        return self.add(
            rclpy.create_node(name, namespace=namespace, context=self.executor.context, **kwargs)
        )

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Stop spinning (idempotent); the nodes still exist.

        Returns only once the thread has left rclpy; raises ``TimeoutError`` if a callback
        still runs after ``timeout_s``.
        """
        self._stopping.set()
        with self._slices:
            self._slices.notify_all()  # a paused thread wakes and leaves
        self._thread.join(timeout=timeout_s)
        if self._thread.is_alive():
            raise TimeoutError(
                f"{self._thread.name}: a callback still ran {timeout_s:g} s after the "
                "stop; its nodes are left alive rather than destroyed under it"
            )
        self.executor.shutdown(timeout_sec=timeout_s)  # nothing waits in it any more

    def close(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Stop spinning and destroy the nodes, with their action servers and clients,
        which ``Node.destroy_node`` leaves to the garbage collector (not if the stop timed
        out)."""
        self.stop(timeout_s)
        for node in self._nodes:
            for waitable in list(node.waitables):
                if isinstance(waitable, ActionServer | ActionClient):
                    waitable.destroy()
            node.destroy_node()
        self._nodes.clear()

    def __enter__(self) -> SpinThread:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


@contextmanager
def spun_node(
    name: str, *, context: Context | None = None, namespace: str | None = None
) -> Iterator[Node]:
    """A node spun on its own thread for the ``with`` block: a test's or benchmark's peer."""
    with SpinThread(context, name=f"spin_{name}") as spin:
        yield spin.node(name, namespace)


def action_ready(node: Node, action_type: Any, name: str, timeout_s: float) -> bool:
    """True once the action server ``name`` answers ``node``, within ``timeout_s``.

    A goal cannot be resent (it would run twice), and on Fast DDS a new client's first
    request can go unanswered while the server still discovers its endpoints: a first
    goal got no reply within 5 s (and once 15 s) on a loaded machine, after
    ``wait_for_server``. So this sends a result request for an unknown goal (answered
    "status unknown", no effect on the server), again every ``graph.REPLY_RESEND_S``, until one
    is answered; the client's action endpoints are announced together.
    """
    deadline = time.monotonic() + timeout_s
    service = action_type.Impl.GetResultService
    client = node.create_client(service, f"{name}/_action/get_result")
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return False
        answered = threading.Event()
        while True:
            client.call_async(service.Request()).add_done_callback(lambda _f: answered.set())
            left = deadline - time.monotonic()
            if answered.wait(max(0.0, min(graph.REPLY_RESEND_S, left))):
                return True
            if time.monotonic() >= deadline:
                return False
    finally:
        node.destroy_client(client)
