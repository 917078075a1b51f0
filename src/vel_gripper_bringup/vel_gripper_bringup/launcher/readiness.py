"""When a launched node counts as ready: its expectations and the graph probe that checks
them (rclpy is imported only here, lazily).
"""

from __future__ import annotations

import importlib
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from typing import Any

from vel_gripper_bringup.launcher.config import ACTION_SERVICES, NodeSpec
from vel_gripper_common import graph
from vel_gripper_common.names import DIAGNOSTICS_TOPIC, service_path

#: Graph polling interval while waiting for readiness.
POLL_S = 0.1


HEARD_FROM = "heard from"
LIFECYCLE = "lifecycle state"
#: The launched child's own node: a node of that name on the graph made by its process.
CHILD = "node of the launched process"


@dataclass(frozen=True)
class Expectation:
    """One thing a ready node provides: a service, a topic, or a first message on a topic."""

    kind: str  # "service", "topic", "action", "first message on", HEARD_FROM or CHILD
    name: str  # absolute
    key: str = ""  # "heard from": the diagnostic counter; name is the hearing node

    def __str__(self) -> str:
        if self.kind == HEARD_FROM:
            return f"{self.name}'s /diagnostics {self.key} > 0"
        if self.kind == LIFECYCLE:
            return f"{self.name} {self.key} (lifecycle get_state)"
        return f"{self.kind} {self.name}"


def expectations(
    spec: NodeSpec, namespace: str, running: set[str], silent: frozenset[str] = frozenset()
) -> list[Expectation]:
    """What ``spec`` must provide before it counts as ready (``running``: the nodes
    started, for ``heard_from``; ``silent``: nodes left unconfigured, which publish
    nothing to hear from)."""
    ready = spec.ready
    wanted = [Expectation("service", service_path(namespace, s)) for s in ready.services]
    wanted += [Expectation("topic", service_path(namespace, t)) for t in ready.topics]
    wanted += [Expectation("action", service_path(namespace, a)) for a in ready.actions]
    if ready.first_message:
        wanted.append(Expectation("first message on", service_path(namespace, ready.first_message)))
    fqn = service_path(namespace, spec.name)
    wanted += [
        Expectation(HEARD_FROM, fqn, key)
        for n, key in ready.heard_from
        if n in running and n not in silent
    ]
    if ready.lifecycle:
        wanted.append(Expectation(LIFECYCLE, fqn, ready.lifecycle))
    return wanted


class GraphProbe:
    def __init__(self, domain_id: int) -> None:
        import rclpy  # noqa: PLC0415 - keep the config half importable without ROS
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(f"vel_gripper_launcher_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._got: set[str] = set()
        self._subscribed: set[str] = set()
        self._diagnostics: object | None = None
        self._counters: dict[tuple[str, str], float] = {}  # (node fqn, key) -> value
        self._state_clients: dict[str, Any] = {}  # node fqn -> lifecycle get_state client
        self._state_calls: dict[str, tuple[Any, float]] = {}  # node fqn -> (future, sent at)
        self._states: dict[str, str] = {}  # node fqn -> its last reported lifecycle state

    def missing(self, wanted: list[Expectation], pid: int) -> list[Expectation]:
        """What of ``wanted`` is not there yet, for the node of process ``pid``."""
        services = {n for n, _ in self.node.get_service_names_and_types()}
        topics = dict(self.node.get_topic_names_and_types())
        left = []

        def by_child(pids: list[int | None]) -> bool:
            return any(graph.pid_matches(p, pid) for p in pids)

        for item in wanted:
            if item.kind == CHILD and by_child(graph.node_processes(self.node, item.name)):
                continue
            if item.kind == "service" and item.name in services:
                continue
            # Topics and action servers (their status topic) must be the child's own: a
            # service name cannot tell whose it is, a publisher's GID can.
            if item.kind == "topic" and by_child(graph.publisher_processes(self.node, item.name)):
                continue
            if (
                item.kind == "action"
                and all(f"{item.name}/_action/{s}" in services for s in ACTION_SERVICES)
                and by_child(graph.publisher_processes(self.node, f"{item.name}/_action/status"))
            ):
                continue
            if item.kind == LIFECYCLE and self._lifecycle_state(item.name) == item.key:
                continue
            if item.kind == HEARD_FROM:
                self._watch_diagnostics()
                if self._counters.get((item.name, item.key), 0.0) > 0.0:
                    continue
            if item.kind == "first message on":
                if item.name in self._got:
                    continue
                if item.name in topics and item.name not in self._subscribed:
                    self._subscribe(item.name, topics[item.name][0])
            left.append(item)
        return left

    def _lifecycle_state(self, node: str) -> str | None:
        """The state ``node`` last reported; asks again (without waiting) once it has
        answered, so a node that passes through a state is seen in the next one, or once
        graph.REPLY_RESEND_S has passed without a reply (asked once, a lost reply made the
        launch wait out its whole readiness timeout: 1 of 2 parallel test runs)."""
        from lifecycle_msgs.srv import GetState  # noqa: PLC0415

        client = self._state_clients.get(node)
        if client is None:
            client = self._state_clients[node] = self.node.create_client(
                GetState, f"{node}/get_state"
            )
        pending = self._state_calls.pop(node, None)
        if pending is not None:
            future, sent_at = pending
            if future.done():
                reply = future.result()
                if reply is not None:
                    self._states[node] = reply.current_state.label
            elif time.monotonic() - sent_at > graph.REPLY_RESEND_S:
                client.remove_pending_request(future)  # lost: ask again (it is idempotent)
            else:
                self._state_calls[node] = pending
        if node not in self._state_calls and client.service_is_ready():
            self._state_calls[node] = (client.call_async(GetState.Request()), time.monotonic())
        return self._states.get(node)

    def _watch_diagnostics(self) -> None:
        if self._diagnostics is not None:
            return
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415

        from vel_gripper_common.qos import DIAGNOSTICS  # noqa: PLC0415

        def on_array(msg: DiagnosticArray) -> None:
            for status in msg.status:
                node = status.name.split(":", 1)[0]  # "<fully qualified node>: <what>"
                for kv in status.values:
                    with suppress(ValueError):  # not a number: never a counter
                        self._counters[(node, kv.key)] = float(kv.value)

        self._diagnostics = self.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, on_array, DIAGNOSTICS
        )

    def _subscribe(self, topic: str, type_name: str) -> None:
        from rclpy.qos import qos_profile_sensor_data  # noqa: PLC0415

        package, _, message = type_name.split("/")
        msg_type = getattr(importlib.import_module(f"{package}.msg"), message)

        def on_message(_msg: object, t: str = topic) -> None:
            self._got.add(t)

        self.node.create_subscription(msg_type, topic, on_message, qos_profile_sensor_data)
        self._subscribed.add(topic)

    def wait(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@contextmanager
def open_probe(domain_id: int) -> Iterator[GraphProbe]:
    probe = GraphProbe(domain_id)
    try:
        yield probe
    finally:
        probe.close()
