"""Bring-up without ``ros2 launch``: the driver, the sim and the controller as processes.

``launch_ros`` is not installable from PyPI, so this is the launcher for pip
installs (``docker/`` and ``launch/`` hold the ``ros2 launch`` equivalent). It

- reads one YAML config (``config/gripper.yaml``): namespace, ROS domain,
  readiness timeout, and per node its module, parameters file, parameter
  overrides and what "ready" means (services, topics, action servers, a first message,
  a managed node's lifecycle state);
  optionally ``grippers:`` (or ``--gripper NAME``, repeated): the nodes once per gripper,
  each in its own namespace with its own TF frame prefix and sim clock topic
  (:meth:`LaunchConfig.gripper_configs`), all under one readiness wait and one teardown;
- starts each node as ``python -m <module> --ros-args ...`` in its own
  process group, prefixing its output with ``[name]``;
- waits until every node is ready, or fails naming exactly what is missing;
- forwards SIGINT and SIGTERM, tears everything down (SIGINT to every node at once,
  then SIGTERM, then SIGKILL, each after a timeout), and exits non-zero if a node died
  unexpectedly, saying which;
- ties each child to its own life (``PR_SET_PDEATHSIG``: a SIGKILLed launcher leaves no
  orphans) and counts a node ready only while the child runs and the node of that name
  on the graph is the child's (not a stale one's; :mod:`vel_gripper_common.graph`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import yaml

from vel_gripper_common import graph
from vel_gripper_common.modes import GripperMode
from vel_gripper_common.names import DIAGNOSTICS_TOPIC, DRIVER_NODE, SIM_NODE, service_path
from vel_gripper_common.process import StopSignals, catch_stop_signals, child_preexec

#: Default readiness timeout; the config may override it.
READY_TIMEOUT_S = 30.0
#: A managed node's readiness (``ready.lifecycle``): the state it must report. Its
#: ``autostart`` parameter false (``--autostart false``) leaves it unconfigured, and
#: then that is the state to wait for.
AUTOSTART = "autostart"
UNCONFIGURED = "unconfigured"
LIFECYCLE_READY = ("active", UNCONFIGURED)
#: After SIGINT a node gets this long to vent and exit, then SIGTERM, then SIGKILL
#: (the process rule: every node exits within 2 s).
STOP_TIMEOUT_S = 3.0
#: Graph polling interval while waiting for readiness.
_POLL_S = 0.1


def package_share(package: str) -> Path:
    """The share folder of ``package``: its source folder, the ament index, or the prefix.

    An editable (pip) install runs from the source tree, where ``src/<package>/config``
    sits next to the Python package; a colcon/ROS install has the ament index; a plain
    pip install keeps data files under the interpreter's prefix.
    """
    try:
        module = importlib.import_module(package)
    except ImportError:
        module = None
    if module is not None and module.__file__:
        source = Path(module.__file__).resolve().parent.parent
        if (source / "package.xml").is_file():
            return source
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        return Path(get_package_share_directory(package))
    except (ImportError, LookupError, ValueError, OSError):  # OSError: no AMENT_PREFIX_PATH
        return Path(sys.prefix) / "share" / package


def resolve_path(text: str, base: Path) -> Path:
    """A config path: ``$(find-pkg-share PKG)/...`` (as in ROS launch files) or relative to base."""
    match = _FIND_PKG_SHARE.fullmatch(text)
    if match:
        return package_share(match["package"]) / (match["rest"] or "").lstrip("/")
    return (base / text).resolve()


_FIND_PKG_SHARE = re.compile(r"\$\(find-pkg-share (?P<package>[A-Za-z0-9_]+)\)(?P<rest>/.*)?")
DEFAULT_CONFIG = package_share("vel_gripper_bringup") / "config" / "gripper.yaml"
_NODE_KEYS = {"module", "executable", "params_file", "parameters", "ready", "enabled"}
_READY_KEYS = {"services", "topics", "actions", "first_message", "heard_from", "lifecycle"}
#: The services an rclpy/rclcpp action server offers (hidden, under ``<action>/_action/``);
#: ActionClient.wait_for_server waits for these too.
ACTION_SERVICES = ("send_goal", "cancel_goal", "get_result")
_TOP_KEYS = {"namespace", "ros_domain_id", "ready_timeout_s", "nodes", "grippers"}
_GRIPPER_KEYS = {"name", "namespace", "frame_prefix", "parameters", "disable"}
#: A gripper's name: one ROS name token (it becomes a namespace level and a frame prefix).
_GRIPPER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
#: Where each sim of several grippers publishes its clock (relative: ``<namespace>/clock``).
#: The sims start and reset independently, so their times are unrelated; on one ``/clock``
#: they would interleave, and every ``use_sim_time`` subscriber would see time jump back.
GRIPPER_CLOCK_TOPIC = "clock"


class LaunchError(RuntimeError):
    """The config is invalid, a node failed to start, or it never became ready."""


@dataclass(frozen=True)
class Readiness:
    """What must exist, relative to the namespace, before a node counts as ready."""

    services: tuple[str, ...] = ()
    topics: tuple[str, ...] = ()
    first_message: str | None = None  # a topic whose first message must arrive
    actions: tuple[str, ...] = ()  # action servers: their _action/send_goal etc. services
    # (other node, diagnostic key): while that node runs too, this node's /diagnostics
    # status must report the key above 0. The graph shows a publisher and a subscriber
    # long before DDS has matched them; a counter of messages received proves the link.
    heard_from: tuple[tuple[str, str], ...] = ()
    # A managed node: ready once in this lifecycle state ("active"; "unconfigured" when
    # its autostart parameter is false); None for a plain node.
    lifecycle: str | None = None


@dataclass(frozen=True)
class NodeSpec:
    name: str
    module: str  # run as ``python -m module``; also the ROS package name
    executable: str  # the console script for ``ros2 run`` / ``ros2 launch``
    params_file: Path | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    ready: Readiness = Readiness()
    enabled: bool = True

    def command(self, namespace: str) -> list[str]:
        """The node's command line."""
        cmd = [sys.executable, "-m", self.module, "--ros-args"]
        cmd += ["-r", f"__ns:={namespace}", "-r", f"__node:={self.name}"]
        if self.params_file is not None:
            cmd += ["--params-file", str(self.params_file)]
        for key, value in self.parameters.items():
            cmd += ["-p", f"{key}:={_ros_arg_value(value)}"]
        return cmd


def _ros_arg_value(value: Any) -> str:
    """Render a YAML value for ``-p name:=value`` (which is parsed as YAML again)."""
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


@dataclass(frozen=True)
class GripperSpec:
    """One of several grippers: its nodes (the config's) in a namespace of its own.

    ``namespace`` None: ``/<name><the config's namespace>`` (``/left_hand/vel_gripper``);
    ``frame_prefix`` None: ``<name>_``. ``parameters`` maps a node to its overrides for this
    gripper; ``disabled`` names nodes this gripper does not start."""

    name: str
    namespace: str | None = None
    frame_prefix: str | None = None
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    disabled: frozenset[str] = frozenset()

    def resolved_namespace(self, base: str) -> str:
        if self.namespace is not None:
            return self.namespace
        return f"/{self.name}{base}".rstrip("/")

    def resolved_frame_prefix(self) -> str:
        return f"{self.name}_" if self.frame_prefix is None else self.frame_prefix


@dataclass(frozen=True)
class LaunchConfig:
    """One gripper's nodes in ``namespace``; or, with ``grippers``, those nodes once per
    gripper, each in its own namespace (:meth:`gripper_configs`)."""

    namespace: str
    nodes: tuple[NodeSpec, ...]
    ros_domain_id: int | None = None
    ready_timeout_s: float = READY_TIMEOUT_S
    grippers: tuple[GripperSpec, ...] = ()

    @classmethod
    def load(
        cls,
        path: str | Path = DEFAULT_CONFIG,
        overrides: Sequence[str] = (),
        grippers: Sequence[str] | None = None,
    ) -> LaunchConfig:
        """Read a launch config; ``overrides`` are ``node.param=value`` strings (every
        gripper) or ``gripper:node.param=value`` (that one); ``grippers`` selects grippers
        by name: the config's ``grippers:`` entry of that name, else one with the defaults
        (None: the config's list; empty, and the config has none: one gripper)."""
        path = Path(path)
        try:
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise LaunchError(f"cannot read launch config {path}: {exc}") from exc
        if not isinstance(doc, dict):
            raise LaunchError(f"{path}: expected a mapping at the top level")
        _check_keys(doc, _TOP_KEYS, str(path))
        namespace = str(doc.get("namespace", "/vel_gripper"))
        if not namespace.startswith("/"):
            raise LaunchError(f"{path}: namespace {namespace!r} must be absolute (start with /)")
        nodes_doc = doc.get("nodes")
        if not isinstance(nodes_doc, dict) or not nodes_doc:
            raise LaunchError(f"{path}: 'nodes' must map node names to their settings")
        known = {g.name: g for g in _gripper_specs(doc.get("grippers"), set(nodes_doc), path)}
        selected = list(known.values()) if grippers is None else []
        for name in grippers or ():
            _check_gripper_name(name, "gripper")
            selected.append(known.get(name, GripperSpec(name)))
        extra: dict[str, dict[str, Any]] = {}
        per_gripper: dict[str, dict[str, dict[str, Any]]] = {}
        for item in overrides:
            key, sep, raw = item.partition("=")
            gripper, colon, key = key.rpartition(":")
            node, dot, param = key.partition(".")
            if not (sep and dot and param) or (colon and not gripper):
                raise LaunchError(
                    f"override {item!r} is not of the form node.param=value "
                    "(or gripper:node.param=value)"
                )
            if node not in nodes_doc:
                raise LaunchError(f"override {item!r} names unknown node {node!r}")
            if colon and gripper not in {g.name for g in selected}:
                raise LaunchError(
                    f"override {item!r} names unknown gripper {gripper!r}; launched: "
                    f"{sorted(g.name for g in selected) or 'none (one gripper)'}"
                )
            target = per_gripper.setdefault(gripper, {}) if colon else extra
            target.setdefault(node, {})[param] = yaml.safe_load(raw)
        selected = [
            replace(g, parameters=_merge(g.parameters, per_gripper.get(g.name, {})))
            for g in selected
        ]
        nodes = tuple(
            _node_spec(name, spec, path.parent, extra.get(name, {}))
            for name, spec in nodes_doc.items()
        )
        domain = doc.get("ros_domain_id")
        if domain is not None and not (isinstance(domain, int) and 0 <= domain <= 232):
            raise LaunchError(f"{path}: ros_domain_id {domain!r} must be an int in [0, 232]")
        timeout = float(doc.get("ready_timeout_s", READY_TIMEOUT_S))
        if not timeout > 0.0:
            raise LaunchError(f"{path}: ready_timeout_s {timeout!r} must be > 0")
        config = cls(namespace.rstrip("/") or "/", nodes, domain, timeout, tuple(selected))
        config.gripper_configs()  # LaunchError on two grippers sharing a name
        return config

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise LaunchError(f"no node {name!r} in the launch config")

    def gripper_configs(self) -> tuple[tuple[str, LaunchConfig], ...]:
        """(gripper name, its own one-gripper config) for each gripper; ``(("", self),)``
        without ``grippers``. Each gripper's sim and driver get its frame prefix, and its
        sim publishes its clock on ``<namespace>/clock`` (:data:`GRIPPER_CLOCK_TOPIC`);
        then its ``parameters`` apply. LaunchError if two share a namespace or a prefix."""
        if not self.grippers:
            return (("", self),)
        out = []
        for gripper in self.grippers:
            defaults = {
                SIM_NODE: {
                    "frame_prefix": gripper.resolved_frame_prefix(),
                    "clock_topic": GRIPPER_CLOCK_TOPIC,
                },
                DRIVER_NODE: {"frame_prefix": gripper.resolved_frame_prefix()},
            }
            own = _merge(defaults, gripper.parameters)
            nodes = tuple(
                replace(
                    spec,
                    parameters={**spec.parameters, **own.get(spec.name, {})},
                    enabled=spec.enabled and spec.name not in gripper.disabled,
                )
                for spec in self.nodes
            )
            namespace = gripper.resolved_namespace(self.namespace)
            one = LaunchConfig(namespace, nodes, self.ros_domain_id, self.ready_timeout_s)
            out.append((gripper.name, one))
        for what, key in (
            ("name", lambda item: item[0]),
            ("namespace", lambda item: item[1].namespace),
            ("frame prefix", lambda item: _frame_prefix(item[1])),
        ):
            seen: dict[str, str] = {}
            for item in out:
                value = key(item)
                if value in seen:
                    raise LaunchError(
                        f"grippers {seen[value]!r} and {item[0]!r} share the {what} "
                        f"{value!r}; each gripper needs its own"
                    )
                seen[value] = item[0]
        return tuple(out)


def _frame_prefix(config: LaunchConfig) -> str:
    """The TF frame prefix of a one-gripper config: its sim's (else its driver's)."""
    for name in (SIM_NODE, DRIVER_NODE):
        for spec in config.nodes:
            if spec.name == name and "frame_prefix" in spec.parameters:
                return str(spec.parameters["frame_prefix"])
    return ""


def _merge(
    base: dict[str, dict[str, Any]], top: dict[str, dict[str, Any]]
) -> dict[str, dict[str, Any]]:
    """Per-node parameter mappings, ``top``'s values over ``base``'s."""
    return {n: {**base.get(n, {}), **top.get(n, {})} for n in {*base, *top}}


def _check_gripper_name(name: str, where: str) -> None:
    if not isinstance(name, str) or not _GRIPPER_NAME.fullmatch(name):
        raise LaunchError(
            f"{where}: gripper name {name!r} must be a ROS name token "
            "(a letter, then letters, digits, _), e.g. left_hand"
        )


def _gripper_specs(doc: Any, nodes: set[str], path: Path) -> list[GripperSpec]:
    """The ``grippers:`` list: each a mapping with a name (and optional namespace,
    frame_prefix, per-node parameters, nodes to disable)."""
    if doc is None:
        return []
    if not isinstance(doc, list):
        raise LaunchError(f"{path}: 'grippers' must be a list of mappings with a 'name'")
    specs: list[GripperSpec] = []
    for i, item in enumerate(doc):
        where = f"{path}: grippers[{i}]"
        if not isinstance(item, dict) or "name" not in item:
            raise LaunchError(f"{where}: needs at least 'name'")
        _check_keys(item, _GRIPPER_KEYS, where)
        name = item["name"]
        _check_gripper_name(name, where)
        if any(spec.name == name for spec in specs):
            raise LaunchError(f"{where}: grippers share the name {name!r}; each needs its own")
        namespace = item.get("namespace")
        if namespace is not None and not str(namespace).startswith("/"):
            raise LaunchError(f"{where}: namespace {namespace!r} must be absolute (start with /)")
        parameters = item.get("parameters") or {}
        if not isinstance(parameters, dict) or not all(
            isinstance(v, dict) for v in parameters.values()
        ):
            raise LaunchError(f"{where}: 'parameters' must map node names to parameter mappings")
        disable = item.get("disable") or []
        if not isinstance(disable, list):
            raise LaunchError(f"{where}: 'disable' must be a list of node names")
        for node in [*parameters, *disable]:
            if node not in nodes:
                raise LaunchError(f"{where}: unknown node {node!r}; nodes: {sorted(nodes)}")
        prefix = item.get("frame_prefix")
        specs.append(
            GripperSpec(
                name,
                None if namespace is None else str(namespace).rstrip("/"),
                None if prefix is None else str(prefix),
                {n: dict(v) for n, v in parameters.items()},
                frozenset(disable),
            )
        )
    return specs


def _check_keys(doc: dict[str, Any], allowed: set[str], where: str) -> None:
    unknown = set(doc) - allowed
    if unknown:
        raise LaunchError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")


def _node_spec(name: str, spec: Any, base: Path, extra: dict[str, Any]) -> NodeSpec:
    where = f"node {name!r}"
    if not isinstance(spec, dict) or "module" not in spec:
        raise LaunchError(f"{where}: needs at least 'module'")
    _check_keys(spec, _NODE_KEYS, where)
    params_file = None
    if spec.get("params_file"):
        params_file = resolve_path(str(spec["params_file"]), base)
        if not params_file.is_file():
            raise LaunchError(f"{where}: params_file {params_file} does not exist")
    ready_doc = spec.get("ready") or {}
    _check_keys(ready_doc, _READY_KEYS, f"{where} ready")
    heard_from = ready_doc.get("heard_from") or {}
    if not isinstance(heard_from, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in heard_from.items()
    ):
        raise LaunchError(
            f"{where} ready.heard_from: {heard_from!r} must map a node name to a "
            f"diagnostic key, e.g. {{driver: pressure_readings}}"
        )
    lifecycle = ready_doc.get("lifecycle")
    if lifecycle not in (None, *LIFECYCLE_READY):
        raise LaunchError(
            f"{where} ready.lifecycle: {lifecycle!r} is not one of {', '.join(LIFECYCLE_READY)}"
        )
    parameters = {**(spec.get("parameters") or {}), **extra}
    if lifecycle and parameters.get(AUTOSTART) is False:
        lifecycle = UNCONFIGURED  # left for the user to configure (--autostart false)
    ready = Readiness(
        tuple(ready_doc.get("services", ())),
        tuple(ready_doc.get("topics", ())),
        ready_doc.get("first_message"),
        tuple(ready_doc.get("actions", ())),
        tuple(heard_from.items()),
        lifecycle,
    )
    return NodeSpec(
        name,
        str(spec["module"]),
        str(spec.get("executable", name)),
        params_file,
        parameters,
        ready,
        bool(spec.get("enabled", True)),
    )


# -- processes ----------------------------------------------------------------------
class NodeProcess:
    """One running node and the thread that relays its output."""

    def __init__(
        self,
        spec: NodeSpec,
        namespace: str,
        env: dict[str, str],
        out: TextIO,
        label: str = "",
    ) -> None:
        self.spec = spec
        self.namespace = namespace
        self.label = label or spec.name  # "driver", or "left_hand/driver" of several
        self.stopping = False
        self.popen = subprocess.Popen(
            spec.command(namespace),
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            start_new_session=True,  # we forward signals ourselves
            # Dies with us; stop signals held until it catches them. Safe with our relay
            # threads: it only masks signals and calls prctl (no lock, no import).
            preexec_fn=child_preexec(),  # noqa: PLW1509
        )
        self._relay = threading.Thread(target=self._pump, args=(out,), daemon=True)
        self._relay.start()

    def _pump(self, out: TextIO) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            out.write(f"[{self.label}] {line}")
            out.flush()

    @property
    def pid(self) -> int:
        return self.popen.pid

    def exit_code(self) -> int | None:
        return self.popen.poll()

    def signal(self, sig: signal.Signals) -> None:
        """Send ``sig`` unless it has exited (then it is a stop already under way)."""
        self.stopping = True
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def finish(self) -> int:
        """Wait for the exit (it was sent SIGKILL, or has exited); the exit code."""
        code = self.popen.wait()
        self._relay.join(timeout=1.0)
        return code


class Launch:
    """Start, check and stop the nodes of a :class:`LaunchConfig`: one gripper's, or each
    gripper's of ``config.grippers`` (keys ``"<gripper>/<node>"``), under one readiness
    wait and one teardown."""

    def __init__(self, config: LaunchConfig, out: TextIO = sys.stdout) -> None:
        self.config = config
        self.out = out
        self.grippers = config.gripper_configs()
        self.processes: dict[str, NodeProcess] = {}
        self.env = dict(os.environ, PYTHONUNBUFFERED="1")
        if config.ros_domain_id is not None:
            self.env["ROS_DOMAIN_ID"] = str(config.ros_domain_id)

    @property
    def domain_id(self) -> int:
        return int(self.env.get("ROS_DOMAIN_ID", "0"))

    @staticmethod
    def key(gripper: str, node: str) -> str:
        """The process key of ``node`` of ``gripper`` ("" for a one-gripper launch)."""
        return f"{gripper}/{node}" if gripper else node

    def namespaces(self) -> dict[str, str]:
        """Gripper name ("" for one) -> its namespace."""
        return {name: config.namespace for name, config in self.grippers}

    def start(self, name: str | None = None) -> None:
        """Start every enabled node, or just the one of key ``name`` (e.g. to restart it)."""
        for gripper, config in self.grippers:
            for spec in config.nodes:
                key = self.key(gripper, spec.name)
                if (name is None and spec.enabled) or name == key:
                    self.processes[key] = NodeProcess(
                        spec, config.namespace, self.env, self.out, key
                    )
        if name is not None and name not in self.processes:
            raise LaunchError(f"no node {name!r} in the launch config")

    def dead(self) -> list[tuple[str, int, int]]:
        """(key, pid, exit code) of every node that exited without being told to."""
        return [
            (name, p.pid, code)
            for name, p in self.processes.items()
            if not p.stopping and (code := p.exit_code()) is not None
        ]

    def wait_ready(
        self,
        names: Sequence[str] | None = None,
        timeout_s: float | None = None,
        signals: StopSignals | None = None,
    ) -> None:
        """Block until the nodes (keys, default all started) are ready; LaunchError naming
        what is missing, or who died. Each gripper's nodes are checked in its namespace, a
        ``heard_from`` against its own nodes.

        Returns early, not ready, once ``signals`` has a stop signal."""
        timeout = self.config.ready_timeout_s if timeout_s is None else timeout_s
        keys = list(names or self.processes)
        procs = {k: self.processes[k] for k in keys}
        with _probe(self.domain_id) as probe:
            pending = {}
            for key, proc in procs.items():
                peers = [p.spec for p in self.processes.values() if p.namespace == proc.namespace]
                running = {spec.name for spec in peers}
                silent = frozenset(s.name for s in peers if s.ready.lifecycle == UNCONFIGURED)
                pending[key] = [
                    Expectation(CHILD, service_path(proc.namespace, proc.spec.name)),
                    *expectations(proc.spec, proc.namespace, running, silent),
                ]
            pids = {k: p.pid for k, p in procs.items()}
            deadline = time.monotonic() + timeout
            while signals is None or not signals.stopped:
                # Who died comes first: another process may offer a dead child's services.
                died = [d for d in self.dead() if d[0] in pending]
                if died:
                    raise LaunchError(
                        "; ".join(
                            f"node {n!r} (pid {pid}) exited with code {c}" for n, pid, c in died
                        )
                        + " before it was ready"
                    )
                for name in list(pending):
                    pending[name] = probe.missing(pending[name], pids[name])
                    if not pending[name]:
                        del pending[name]
                if not pending:
                    return
                if time.monotonic() > deadline:
                    missing = "; ".join(
                        f"{n}: {', '.join(map(str, m))}" for n, m in pending.items()
                    )
                    raise LaunchError(f"not ready after {timeout:g} s, missing {missing}")
                probe.wait(_POLL_S)

    def stop(
        self, names: Sequence[str] | None = None, timeout_s: float = STOP_TIMEOUT_S
    ) -> dict[str, int]:
        """Stop nodes (all by default): SIGINT to each (last started first), then SIGTERM,
        then SIGKILL to those still running after ``timeout_s`` each; their exit codes."""
        procs = [self.processes[n] for n in reversed(list(names or self.processes))]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            running = [p for p in procs if p.exit_code() is None]
            for proc in running:
                proc.signal(sig)
            deadline = time.monotonic() + timeout_s
            for proc in running:
                with suppress(subprocess.TimeoutExpired):
                    proc.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
        return {p.label: p.finish() for p in procs}

    def __enter__(self) -> Launch:
        self.start()
        try:
            self.wait_ready()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()


# -- readiness probe (rclpy is imported only here) -----------------------------------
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


class _Probe:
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
def _probe(domain_id: int) -> Iterator[_Probe]:
    probe = _Probe(domain_id)
    try:
        yield probe
    finally:
        probe.close()


# -- command line -------------------------------------------------------------------
@dataclass(frozen=True)
class Argument:
    """One launch option, offered as ``--name`` here and as ``name:=`` by the launch file.

    ``choices`` are plain words (never enum members): argparse and ``ros2 launch`` print
    them to the user, and the launch file compares them with string values.
    """

    name: str
    help: str
    choices: tuple[str, ...] | None = None

    def launch_choices(self) -> list[str] | None:
        """The choices for ``DeclareLaunchArgument``, whose default "" (unset: the config
        decides) must be one of them (upstream's declare_launch_argument.py)."""
        return None if self.choices is None else ["", *self.choices]


#: The launch options of both front ends; "" (the default) keeps the config's value.
ARGUMENTS = (
    Argument("config", "launch YAML (default: the installed config/gripper.yaml)"),
    Argument("namespace", "namespace (default: the config's)"),
    Argument(
        "gripper",
        "launch several grippers: NAME runs the nodes in /NAME<namespace> with TF frames "
        "under NAME_ (repeat --gripper; space-separated as gripper:=); the config's "
        "grippers: entry of that name supplies its settings",
    ),
    Argument("domain_id", "ROS_DOMAIN_ID (default: the config's, else inherited)"),
    Argument("backend", "the driver's hardware backend, e.g. mock or serial"),
    Argument("object", "the sim's object spec: a preset name or a YAML mapping"),
    Argument(
        "mode", "mode to set once the driver is up", choices=tuple(m.value for m in GripperMode)
    ),
    Argument(
        "autostart",
        "true (default): the managed driver comes up active; false: it stays unconfigured "
        "until a lifecycle change_state (configure, activate)",
        choices=("true", "false"),
    ),
    Argument("disable", "comma-separated nodes not to start, e.g. sim or left_hand:sim"),
    Argument(
        "set",
        "NODE.PARAM=VALUE overrides, GRIPPER:NODE.PARAM=VALUE for one gripper "
        "(repeat --set; space-separated as set:=)",
    ),
)
#: Shorthand options: each sets one node parameter.
_SHORTHANDS = {"backend": "driver.backend", "object": "sim.object", "autostart": "driver.autostart"}
#: Options given once per value (``--set A --set B``; ``set:="A B"`` in the launch file).
_REPEATED = {"set": "NODE.PARAM=VALUE", "gripper": "NAME"}


def _words(value: Any) -> list[str]:
    """A repeated option's values: a list, or one space-separated string (a launch arg)."""
    return list(value.split() if isinstance(value, str) else value or [])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of :data:`ARGUMENTS`, for ``vel-gripper launch``."""
    for arg in ARGUMENTS:
        flag = f"--{arg.name.replace('_', '-')}"
        if arg.name in _REPEATED:
            parser.add_argument(
                flag, action="append", default=[], metavar=_REPEATED[arg.name], help=arg.help
            )
        else:
            parser.add_argument(flag, default="", choices=arg.choices, help=arg.help)
    parser.add_argument("--no-sim", action="store_true", help="shorthand for --disable sim")


def config_from_options(options: dict[str, Any]) -> LaunchConfig:
    """The config that :data:`ARGUMENTS` values select; LaunchError naming a bad one.

    ``options`` maps argument names to strings ("" for unset); ``set`` and ``gripper`` may
    be a list or one space-separated string (as a launch argument is).
    """
    for arg in ARGUMENTS:
        value = options.get(arg.name)
        if arg.choices and value not in (None, "", *arg.choices):
            raise LaunchError(f"{arg.name} {value!r} is not one of {', '.join(arg.choices)}")
    overrides = _words(options.get("set"))
    for name, target in _SHORTHANDS.items():
        if options.get(name):
            overrides.append(f"{target}={options[name]}")
    grippers = _words(options.get("gripper")) or None
    config = LaunchConfig.load(options.get("config") or DEFAULT_CONFIG, overrides, grippers)
    disabled = {n.strip() for n in str(options.get("disable") or "").split(",") if n.strip()}
    everywhere = set()
    per_gripper: dict[str, set[str]] = {}
    for item in disabled:
        gripper, colon, name = item.rpartition(":")
        config.node(name)  # LaunchError naming an unknown node
        if not colon:
            everywhere.add(name)
        elif gripper in {g.name for g in config.grippers}:
            per_gripper.setdefault(gripper, set()).add(name)
        else:
            raise LaunchError(f"disable {item!r} names unknown gripper {gripper!r}")
    domain = options.get("domain_id")
    if domain not in (None, ""):
        try:
            domain_id: int | None = int(domain)
        except ValueError:
            raise LaunchError(f"domain_id {domain!r} is not an integer") from None
    else:
        domain_id = config.ros_domain_id
    result = LaunchConfig(
        options.get("namespace") or config.namespace,
        tuple(replace(s, enabled=False) if s.name in everywhere else s for s in config.nodes),
        domain_id,
        config.ready_timeout_s,
        tuple(
            replace(g, disabled=g.disabled | per_gripper.get(g.name, set()))
            for g in config.grippers
        ),
    )
    result.gripper_configs()  # LaunchError: a namespace or prefix shared by two
    return result


def config_from_args(args: argparse.Namespace) -> LaunchConfig:
    options = {arg.name: getattr(args, arg.name) for arg in ARGUMENTS}
    if args.no_sim:
        options["disable"] = ",".join(filter(None, [options["disable"], "sim"]))
    return config_from_options(options)


def _set_mode(namespace: str, mode: str) -> str | None:
    """Ask the driver for ``mode``; None if done, else why not."""
    from vel_gripper_bringup.client import GripperClient, GripperUnavailableError  # noqa: PLC0415

    try:
        with GripperClient(namespace) as client:
            reply = client.set_tip_mode(mode == GripperMode.TIP)
    except GripperUnavailableError as exc:
        return str(exc)
    return None if reply.success else reply.message


def run(config: LaunchConfig, out: TextIO = sys.stdout, mode: str | None = None) -> int:
    """Launch, wait until ready, supervise until a signal or a death; the exit code
    (0 after SIGINT/SIGTERM with every node stopped cleanly, at any moment)."""
    signals = catch_stop_signals()
    signals.arm()  # children from here on: a stop signal stops them in order
    launch = Launch(config, out)
    try:
        launch.start()
        try:
            launch.wait_ready(signals=signals)
        except LaunchError as exc:
            if not signals.stopped:
                print(f"launch: {exc}", file=sys.stderr)
                launch.stop()
                return 1
        if not signals.stopped:
            for namespace in launch.namespaces().values():
                names = ", ".join(
                    f"{p.spec.name} (pid {p.pid})"
                    for p in launch.processes.values()
                    if p.namespace == namespace
                )
                print(f"launch: ready in {namespace} on ROS domain {launch.domain_id}: {names}")
            for namespace in launch.namespaces().values():
                if mode is not None and (why := _set_mode(namespace, mode)):
                    print(f"launch: mode {mode} not set in {namespace}: {why}", file=sys.stderr)
                    launch.stop()
                    return 1
        while not signals.wait(_POLL_S):
            died = launch.dead()
            if died:
                for name, pid, code in died:
                    print(
                        f"launch: node {name!r} (pid {pid}) exited unexpectedly with code {code}",
                        file=sys.stderr,
                    )
                launch.stop()
                return 1
        codes = launch.stop()
        why = signals.received.name if signals.received else "stop"
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            print(f"launch: on {why}, nodes exited non-zero: {bad}", file=sys.stderr)
            return 1
        print(f"launch: on {why}, all nodes stopped cleanly")
        return 0
    finally:
        launch.stop()  # whatever ended the run: no child outlives it (no-op once stopped)
        signals.ignore_from_now()


def main(argv: Sequence[str] | None = None) -> int:
    catch_stop_signals()
    parser = argparse.ArgumentParser(prog="vel-gripper launch", description=__doc__.split("\n")[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(config_from_args(args), mode=args.mode or None)
    except LaunchError as exc:
        print(f"launch: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
